"""The commands that run the wagon, as a new user meets them (issue 8, items 4–7 and 11):
a run that stops, lengths in mm, Ctrl-C, Dask errors, parameter files and ``--set``."""
import json
import math
import os
import signal
import socket
import subprocess
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import typer
import xarray as xr

from railhunt.cli import app, main
from railhunt.vehicle.parameters import default_parameter_text, load_parameters
from test_cli_contact import RAILHUNT, assert_one_line_error, run

REPO = Path(__file__).resolve().parents[1]


def cli(capsys, *args):
    """Run the CLI's main() in this process (no start-up cost): (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as exit_:
        main([str(a) for a in args])
    out = capsys.readouterr()
    return exit_.value.code, out.out, out.err


def refused(capsys, *args, words=()):
    """Exit code 2 and one line ``railhunt: error: …`` naming ``words``, no traceback."""
    code, _, err = cli(capsys, *args)
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("railhunt: error: "), err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


# -- item 4: a run that stops keeps what it computed and says why ------------------------------------

def test_a_stopped_run_writes_its_results_and_says_when_where_why(capsys, tmp_path):
    out = tmp_path / "s200"
    # the rigid formulation stops where a wheel unloads (the elastic one lets it lift)
    code, stdout, stderr = cli(capsys, "simulate", "--speed", 200, "--duration", 2, "--contact", "rigid", "--out", out)
    assert code == 1, stderr
    for f in ("result.nc", "summary.json", "lateral.png", "phase_portrait.png", "primary_loops.png"):
        assert (out / f).is_file(), f
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] in ("wheel_unloaded", "derailed")
    stop = s["stop"]
    assert 0 < stop["time_s"] < 2 and stop["body"].startswith("wheelset") and stop["quantity"]
    assert s["simulated_s"] == pytest.approx(stop["time_s"])
    # the figures and data reach the stop, no further
    ds = xr.load_dataset(out / "result.nc")
    assert float(ds["time"][-1]) == pytest.approx(stop["time_s"]) and ds.attrs["status"] == s["status"]
    assert np.all(np.isfinite(ds["wheelset1_y"].values))
    # one line on stderr with the time, the body and the quantity
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("railhunt: run stopped: ")
    assert f"t = {stop['time_s']:.4f} s" in lines[0] and stop["quantity"] in lines[0]
    assert f"wheelset {stop['body'][-1]}" in lines[0]
    assert "dominant frequency of bogie 2: n/a" in stdout


def test_a_sweep_records_a_stopped_run(capsys, tmp_path):
    out = tmp_path / "sw"
    with warnings.catch_warnings():
        warnings.simplefilter("error")      # e.g. numpy's "All-NaN slice" when every wheelset run stopped
        code, stdout, stderr = cli(capsys, "sweep", "--speeds", "20,200", "--duration", 1, "--scheduler", "serial",
                                   "--contact", "rigid", "--out", out)
    assert code == 0, stderr
    ds = xr.load_dataset(out / "sweep.nc")
    status = dict(zip(ds["speed"].values.tolist(), ds["status"].values.tolist()))
    assert status[20.0] == "ok" and status[200.0] in ("wheel_unloaded", "derailed")
    message = str(ds["message"].sel(speed=200.0).values)
    assert f"stopped at 200 m/s: {message}" in stdout
    assert "1 run stopped" in stdout


# -- item 5: lengths on the command line in mm -------------------------------------------------------

def test_perturb_y_is_in_mm(capsys, tmp_path):
    out = tmp_path / "p3"
    code, _, stderr = cli(capsys, "simulate", "--speed", 20, "--duration", 0.05, "--perturb-y", 3, "--no-plots",
                          "--out", out)
    assert code == 0, stderr
    ds = xr.load_dataset(out / "result.nc")
    # the settled wagon is centred (symmetric track), so the first sample is the perturbation
    for i in range(1, 5):
        assert float(ds[f"wheelset{i}_y"][0]) == pytest.approx(0.003, abs=1e-6)


@pytest.mark.parametrize("command", [["simulate"], ["sweep", "--scheduler", "serial"]])
@pytest.mark.parametrize("value", ["13", "-12", "nan"])
def test_perturb_y_outside_the_contact_table_is_refused_before_running(capsys, tmp_path, command, value):
    # contact.y_max = 0.012 m in the default file: the table covers ±12 mm, and a wheelset leaves it one
    # grid step (0.05 mm) before its end (VehicleModel.derailment_limit, the limit of every vehicle)
    refused(capsys, *command, "--perturb-y", value, "--out", tmp_path / "x", words=["--perturb-y", "11.95 mm"])
    assert not (tmp_path / "x" / "result.nc").exists() and not (tmp_path / "x" / "runs").exists()


def test_every_length_option_says_mm_and_the_rule_is_in_the_help():
    command = typer.main.get_command(app)
    lengths = {"simulate": ["perturb_y"], "sweep": ["perturb_y"],
               "contact": ["gauge", "tcd", "diameter_left", "diameter_right", "y_max", "dy"]}
    for name, options in lengths.items():
        params = {p.name: p for p in command.commands[name].params}
        for option in options:
            assert "[mm]" in params[option].help, (name, option)
    rule = command.help
    assert "mm" in rule and "SI" in rule and "--set" in rule


# -- item 6: Ctrl-C ------------------------------------------------------------------------------------

def _interrupt_when(args, ready, timeout=120.0):
    """Start railhunt in its own session, wait until ``ready()``, send SIGINT to the whole session
    (as a terminal's Ctrl-C does: workers included) and return the finished process."""
    proc = subprocess.Popen([RAILHUNT, *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    t0 = time.monotonic()
    while not ready():
        if proc.poll() is not None:
            pytest.fail(f"finished before the interrupt: {proc.stdout.read()} {proc.stderr.read()}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            pytest.fail("never ready to interrupt")
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    return proc, stdout, stderr


def _session_gone(pgid, wait=20.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < wait:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.2)
    return False


@pytest.mark.parametrize("vehicle", [[], ["--vehicle", Path(__file__).resolve().parent / "data" / "vehicles" / "two_axle.toml"]])
def test_ctrl_c_in_simulate_is_one_line_and_resume_continues(tmp_path, vehicle):
    """Every vehicle's run (the Y25 and the two-axle test wagon, at their automatic steps) keeps a
    checkpoint that --resume continues, to the same states as the run without the interruption."""
    out = tmp_path / "run"
    duration = 6
    args = ["simulate", *vehicle, "--speed", 25, "--duration", duration, "--no-plots", "--out", out]
    ckpt = out / "checkpoint.npz"
    proc, stdout, stderr = _interrupt_when(args, ckpt.is_file)
    assert proc.returncode == 130, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("railhunt: interrupted; "), stderr
    assert "--resume" in lines[0] and str(ckpt) in lines[0] and stdout == ""
    with np.load(ckpt) as z:
        t_saved = float(z["t"][-1])
    # t_saved = duration: the interrupt came during the automatic step's check on the settled
    # motion, which runs after the last chunk is saved (a fast run on a loaded machine)
    assert 0 < t_saved <= duration and f"{t_saved:g} of {duration} s" in lines[0]

    again = run(*args, "--resume")
    assert again.returncode == 0, again.stderr
    assert f"resumed from the checkpoint at t = {t_saved:g} s" in again.stdout
    assert not ckpt.exists()
    ds = xr.load_dataset(out / "result.nc")
    t = ds["time"].values
    assert t[0] == 0 and t[-1] == pytest.approx(duration) and np.allclose(np.diff(t), 5e-3)
    # the same run without the interruption: identical states (the chunks restart where they ended,
    # the step chosen before the interruption is kept in the checkpoint)
    from railhunt.studies.simulate import simulate_vehicle
    from railhunt.vehicle.wagon import WagonModel
    from railhunt.vehicle.model import VehicleModel

    model = VehicleModel(vehicle[1]) if vehicle else WagonModel()
    whole = simulate_vehicle(model, 25.0, float(duration), perturb_y=0.005)
    np.testing.assert_array_equal(ds["wheelset1_y"].values, whole.lateral("wheelset1"))
    assert json.loads((out / "summary.json").read_text())["dt_s"] == whole.dt
    assert again.returncode == 0 and "Traceback" not in again.stderr


def test_resume_without_a_checkpoint_is_an_input_error(capsys, tmp_path):
    refused(capsys, "simulate", "--duration", 0.1, "--resume", "--out", tmp_path / "none",
            words=["--resume", "no checkpoint"])


def test_ctrl_c_in_a_dask_sweep_is_one_line_and_the_sweep_resumes(tmp_path):
    out = tmp_path / "sweep"
    runs = out / "runs"
    args = ["sweep", "--speeds", "10:14:2", "--duration", 25, "--workers", 2, "--out", out]
    proc, stdout, stderr = _interrupt_when(args, lambda: any(runs.glob("run_*.nc")))
    assert proc.returncode == 130, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr                  # no CancelledError, CommClosedError, KeyboardInterrupt
    saved = len(list(runs.glob("run_*.nc")))
    assert lines[0] == f"railhunt: interrupted; {saved} of 3 runs saved in {runs}; the same command resumes"
    assert _session_gone(proc.pid), "worker processes outlived the interrupt"
    again = run(*args[:-4], "--scheduler", "serial", "--out", out)
    assert again.returncode == 0, again.stderr
    assert f"{3 - saved} computed, {saved} loaded" in again.stdout


def test_ctrl_c_in_a_serial_sweep_stops_it_and_the_sweep_resumes(tmp_path):
    # in this process the interrupt mostly lands inside a compiled run, which numba turns into a
    # SystemError: it must stop the sweep, not be recorded as a failed run
    out = tmp_path / "sweep"
    runs = out / "runs"
    args = ["sweep", "--speeds", "10:16:2", "--duration", 25, "--scheduler", "serial", "--no-cache", "--out", out]
    seen = []

    def into_the_second_run():      # past its set-up (Python) and into its integration (compiled)
        if not seen and any(runs.glob("run_*.nc")):
            seen.append(time.monotonic())
        return bool(seen) and time.monotonic() - seen[0] > 0.8

    proc, stdout, stderr = _interrupt_when(args, into_the_second_run)
    assert proc.returncode == 130, stderr
    saved = len(list(runs.glob("run_*.nc")))
    assert 1 <= saved < 4
    assert stderr.splitlines() == [f"railhunt: interrupted; {saved} of 4 runs saved in {runs}; the same command resumes"]
    assert stdout == "" and not (out / "sweep.nc").exists()     # the sweep did not carry on
    again = run(*args)
    assert again.returncode == 0, again.stderr
    assert f"({4 - saved} computed, {saved} loaded)" in again.stdout and "failed" not in again.stdout


def test_ctrl_c_in_contact_is_one_line(tmp_path):
    proc, stdout, stderr = _interrupt_when(["contact", "--dy", 0.01, "--out", tmp_path / "c"],
                                           lambda: time.sleep(2.0) is None)
    assert proc.returncode == 130 and stderr == "railhunt: interrupted\n", stderr


# -- item 7: Dask errors ---------------------------------------------------------------------------

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_is_one_line_after_the_timeout(capsys, tmp_path):
    address = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.monotonic()
    refused(capsys, "sweep", "--speeds", 20, "--duration", 1, "--scheduler", address, "--connect-timeout", 1,
            "--out", tmp_path / "x", words=[address, "1 s"])
    assert time.monotonic() - t0 < 15           # Dask's default would wait 30 s before failing
    assert not (tmp_path / "x" / "runs").exists()


@pytest.mark.parametrize("address, words, seconds", [
    ("foo", ["'foo' is not a Dask scheduler address"], 0),
    ("tcp://127.0.0.1:{port}", ["no Dask scheduler answered", "within 1 s"], 1),
])
def test_a_bad_scheduler_is_one_line_to_the_end_of_the_process(tmp_path, address, words, seconds):
    # in a process of its own: a half-made Client left to its __del__ at the exit waited 10 s and
    # printed a TimeoutError traceback after the error line
    address = address.format(port=_free_port())
    t0 = time.monotonic()
    proc = run("sweep", "--vehicle", REPO / "tests" / "data" / "vehicles" / "two_axle.toml", "--speeds", "10,20",
               "--duration", 1, "--scheduler", address, "--connect-timeout", 1, "--out", tmp_path / "x")
    assert_one_line_error(proc, *words)
    assert time.monotonic() - t0 < seconds + 8          # start-up and the timeout; no 10 s close
    assert proc.stdout == ""


@pytest.mark.parametrize("args, words", [
    (["--scheduler", "nonsense"], ["'nonsense' is not a Dask scheduler address"]),
    (["--scheduler", "foo://host:1"], ["not a Dask scheduler address"]),
    (["--workers", "0"], ["--workers", "at least 1"]),
    (["--workers", "-3"], ["--workers"]),
    (["--scheduler", "serial", "--workers", "2"], ["--workers"]),
    (["--connect-timeout", "0"], ["--connect-timeout"]),
    (["--duration", "-1"], ["--duration"]),
])
def test_bad_dask_options(capsys, tmp_path, args, words):
    refused(capsys, "sweep", "--speeds", 20, *args, "--out", tmp_path / "x", words=words)
    assert not (tmp_path / "x" / "runs").exists()


def test_critical_speed_refuses_a_bad_scheduler_before_running(capsys, tmp_path):
    # the one chain runs in this process: an address is refused before anything runs or is written
    refused(capsys, "critical-speed", "--scheduler", "nonsense", "--out", tmp_path / "x", words=["nonsense"])
    refused(capsys, "critical-speed", "--scheduler", "tcp://127.0.0.1:1", "--out", tmp_path / "x",
            words=["tcp://127.0.0.1:1", "serial"])
    refused(capsys, "critical-speed", "--connect-timeout", "0", "--out", tmp_path / "x", words=["--connect-timeout"])
    assert not (tmp_path / "x").exists()


def test_a_local_cluster_keeps_dask_warnings_out_of_the_output(tmp_path):
    # the dashboard's port taken (Dask would warn "Port 8787 is already in use")
    with socket.socket() as busy:
        try:
            busy.bind(("127.0.0.1", 8787))
            busy.listen()
        except OSError:
            pass                                # taken already: the same situation
        proc = run("sweep", "--speeds", 20, "--duration", 1, "--workers", 1, "--out", tmp_path / "o")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert "railhunt sweep:" in proc.stdout


# -- item 11: parameter files and --set ------------------------------------------------------------

def test_params_writes_the_default_file(capsys, tmp_path):
    f = tmp_path / "wagon.toml"
    assert cli(capsys, "params", "--write", f)[0] == 0
    assert f.read_text() == default_parameter_text()
    refused(capsys, "params", "--write", f, words=["exists", "--force"])
    f.write_text("changed")
    assert cli(capsys, "params", "--write", f, "--force")[0] == 0
    assert f.read_text() == default_parameter_text()


def test_params_lists_the_values_in_effect_as_a_usable_file(capsys, tmp_path):
    partial = tmp_path / "p.toml"
    partial.write_text("[primary]\nimpact_stiffness = 3.0e8\n")
    code, stdout, stderr = cli(capsys, "params", "--params", partial, "--set", "carbody.mass=12000")
    assert code == 0, stderr
    listed = tmp_path / "listed.toml"
    listed.write_text(stdout)
    p = load_parameters(listed)
    assert p.primary.impact_stiffness == 3.0e8 and p.carbody.mass == 12000.0
    assert p.geometry.wheel_radius == load_parameters().geometry.wheel_radius


def test_a_partial_parameter_file_and_set_reach_the_run(capsys, tmp_path):
    partial = tmp_path / "p.toml"
    partial.write_text("[primary]\nimpact_stiffness = 3.0e8\n")
    out = tmp_path / "run"
    code, _, stderr = cli(capsys, "simulate", "--duration", 0.05, "--no-plots", "--params", partial,
                          "--set", "side_bearer.damping=2000", "--set", "pivot.friction_coefficient=0.25",
                          "--out", out)
    assert code == 0, stderr
    used = json.loads(xr.load_dataset(out / "result.nc").attrs["parameters"])
    assert used["primary"]["impact_stiffness"] == 3.0e8
    assert used["side_bearer"]["damping"] == 2000.0 and used["pivot"]["friction_coefficient"] == 0.25
    assert used["carbody"]["mass"] == load_parameters().carbody.mass


@pytest.mark.parametrize("command", [["simulate"], ["sweep"], ["critical-speed"], ["report"], ["params"]])
def test_bad_set_is_an_input_error(capsys, tmp_path, command):
    out = [] if command == ["params"] else ["--out", tmp_path / "x"]
    refused(capsys, *command, "--set", "primary.foo=1", *out, words=["--set", "primary.foo"])


@pytest.mark.parametrize("setting, words", [
    ("carbody.mass=heavy", ["carbody.mass", "expected a number"]),
    ("carbody.mass=-1", ["carbody.mass", "out of range"]),
    ("carbody", ["section.key=value"]),
])
def test_set_is_type_checked(capsys, tmp_path, setting, words):
    refused(capsys, "simulate", "--set", setting, "--out", tmp_path / "x", words=words)


def test_profile_paths_in_a_parameter_file_are_relative_to_the_file(capsys, tmp_path, monkeypatch):
    folder = tmp_path / "wagons"
    folder.mkdir()
    (folder / "p.toml").write_text('[contact]\nwheel = "worn_wheel.txt"\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    code, stdout, stderr = cli(capsys, "params", "--params", Path("..") / "wagons" / "p.toml")
    assert code == 0, stderr
    assert f'contact.wheel = "{(folder / "worn_wheel.txt").resolve()}"' in stdout


# -- docs ----------------------------------------------------------------------------------------------

def test_no_developer_machine_paths_in_docs_or_sources():
    files = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")), *sorted((REPO / "src").rglob("*.py")),
             *sorted((REPO / "src").rglob("*.toml"))]
    for f in files:
        text = f.read_text(encoding="utf-8")
        for bad in ("/work/", "../shared", "shared/reference", "/home/", "/root/"):
            assert bad not in text, f"{f.relative_to(REPO)} names {bad}"


# -- --dt reaches every run of the critical speeds and report, on the Y25 -----------------------------

class _Still:
    """A run that stays centred (what the studies read of a VehicleRun), or, from ``jump`` [m/s] up,
    sits 6 mm off centre (on the flange)."""

    def __init__(self, model, speed, duration, dt, jump=math.inf):
        self.status, self.message, self.dt, self.step = "ok", "ok", dt, None
        self.t = np.linspace(0.0, duration, 21)
        self.states = np.zeros((self.t.size, model.n_state))
        if speed >= jump:
            for w in model.description.wheelsets:
                self.states[:, model.index(f"{w.name}_y")] = 6e-3


def test_the_refinements_run_at_the_given_step(monkeypatch):
    """dt reaches every run of the second saddle node (the small start, the walk up, the escape runs
    and their bisection) and of the onset's scan, on the WagonModel (the runs are stubbed: only the
    plumbing is under test)."""
    from railhunt.studies import vehicle_hunting as H
    from railhunt.studies import vehicle_onset as O
    from railhunt.studies import vehicle_saddle as U
    from railhunt.vehicle.wagon import WagonModel

    model = WagonModel()
    steps, speeds = [], []

    def fake(m, speed, duration, *, dt=None, **kw):
        steps.append(dt)
        speeds.append(speed)
        return _Still(m, speed, duration, dt, jump=42.0)

    monkeypatch.setattr(U, "run", fake)
    monkeypatch.setattr(H, "run", fake)
    r = U.second_saddle_node(model, 40.0, v_max=43.0, duration=1.0, settle=1.0, escape_duration=2.0, tol=0.2,
                             dt=2.5e-4)
    assert r.jump_speed == 42.0 and r.status == "ok", r.message
    assert any(41.0 < v < 42.0 for v in speeds)          # the escape runs below the jump
    n = len(steps)
    O.hunting_onset(model, 25.0, 26.0, step=1.0, tol=0.5, duration=1.0, window=0.25, dt=2.5e-4)
    assert len(steps) >= n + 2 and n >= 4 and set(steps) == {2.5e-4}, steps


def test_critical_speed_and_report_pass_dt_to_the_studies(capsys, tmp_path, monkeypatch):
    from railhunt.errors import RailhuntInputError
    from railhunt.studies import vehicle_critical_speeds as VC

    def stop(*a, dt=None, **kw):
        raise RailhuntInputError(f"reached with dt={dt!r}")

    # critical-speed runs the one chain on the Y25 (its dt reaches every study: test_vehicle_critical_speed)
    monkeypatch.setattr(VC, "critical_speeds", stop)
    refused(capsys, "critical-speed", "--out", tmp_path / "c", "--dt", "2.5e-4", words=["dt=0.00025"])
    from railhunt.report import builder as B
    from railhunt.studies import vehicle_critical_speeds as VC
    from railhunt.vehicle.wagon import WagonModel

    monkeypatch.setattr(VC, "critical_speeds", stop)      # the report runs the studies of every vehicle
    res = B.build_report(WagonModel(), tmp_path / "r", sections=["critical"], dt=2.5e-4)
    assert "dt=0.00025" in res.sections[0].error and res.numbers["dt_s"] == 2.5e-4
    for bad in ("0", "nan", "-1e-4"):
        refused(capsys, "critical-speed", "--out", tmp_path / "c", "--dt", bad, words=["--dt"])
        refused(capsys, "report", "--out", tmp_path / "r", "--dt", bad, words=["--dt"])


def test_critical_speed_without_vehicle_runs_the_one_chain_on_the_y25(capsys, tmp_path, monkeypatch):
    """`railhunt critical-speed` (make run) is the chain of every vehicle on the built-in Y25, with
    --params, --set, --contact, --quick, --dt and --continuation reaching it as they reach any vehicle."""
    from railhunt.errors import RailhuntInputError
    from railhunt.studies import vehicle_critical_speeds as VC
    from railhunt.vehicle.wagon import WagonModel

    seen = {}

    def stop(model, **kw):
        seen.update(kw, model=model)
        raise RailhuntInputError("stopped before running")

    monkeypatch.setattr(VC, "critical_speeds", stop)
    pfile = tmp_path / "p.toml"
    pfile.write_text(default_parameter_text().replace("mass = 11400.0", "mass = 11500.0", 1))
    refused(capsys, "critical-speed", "--params", pfile, "--set", "pivot.friction_coefficient=0.25", "--contact",
            "rigid", "--quick", "--dt", "5e-4", "--continuation", "--out", tmp_path / "c", words=["stopped"])
    m = seen["model"]
    assert isinstance(m, WagonModel) and m.formulation == "rigid"
    assert m.params.pivot.friction_coefficient == 0.25 and m.params.carbody.mass == 11500.0
    assert load_parameters().carbody.mass == 11400.0
    assert seen["quick"] is True and seen["dt"] == 5e-4 and seen["continuation"] is True
    assert callable(seen["stage"])
    # the same call as for a described vehicle, with the same model class of the same loader
    refused(capsys, "critical-speed", "--vehicle", "y25_empty", "--out", tmp_path / "d", words=["stopped"])
    assert isinstance(seen["model"], WagonModel) and seen["quick"] is False and seen["continuation"] is False
