"""``--vehicle`` on the commands (issue 9): any description runs through simulate, sweep,
critical-speed and report; mistakes are one-line errors."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from railhunt.vehicle.description import description_path
from test_cli_wagon import cli, refused


def test_simulate_a_described_vehicle(capsys, tmp_path):
    code, out, err = cli(capsys, "simulate", "--vehicle", "wickens_wheelset", "--speed", "20", "--duration", "2",
                         "--perturb-y", "2", "--out", tmp_path)
    assert code in (0, None), err
    ds = xr.open_dataset(tmp_path / "result.nc")
    assert ds["wheelset1_y"].attrs["units"] == "m"
    assert abs(float(ds["wheelset1_y"][0]) - 2e-3) < 1e-12
    # below the critical speed (48 m/s for this wheelset) the motion decays
    assert abs(float(ds["wheelset1_y"][-1])) < 1e-3
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "ok" and s["realtime_factor"] > 0
    assert (tmp_path / "lateral.png").is_file() and (tmp_path / "result.csv").is_file()
    assert "real-time factor" in out


def test_description_file_with_set(capsys, tmp_path):
    mine = tmp_path / "mine.toml"
    shutil.copy(description_path("wickens_wheelset"), mine)
    code, out, err = cli(capsys, "critical-speed", "--vehicle", mine, "--set", "k_lateral=2e6", "--quick",
                         "--json", "--out", tmp_path / "cs")
    assert code in (0, None), err
    a = json.loads(out.strip().splitlines()[-1])
    code, out, err = cli(capsys, "critical-speed", "--vehicle", mine, "--quick", "--json", "--out", tmp_path / "cs0")
    b = json.loads(out.strip().splitlines()[-1])
    assert a["linear_critical_speed_m_s"] != pytest.approx(b["linear_critical_speed_m_s"], rel=1e-3)


def test_a_parameter_file_for_a_described_vehicle(capsys, tmp_path):
    """--params FILE for any vehicle: its [parameters] table, in the description's names, values in SI,
    is what the same --set gives; --set wins over the file; mistakes are one line."""
    from railhunt.cli_vehicle import load_model

    mine = tmp_path / "changes.toml"
    mine.write_text("[parameters]\nk_lateral = 2e6\nconicity = 0.25\n")
    by_file = load_model("wickens_wheelset", None, mine)
    by_set = load_model("wickens_wheelset", ["k_lateral=2e6", "conicity=0.25"])
    assert by_file.description.parameters == by_set.description.parameters
    assert by_file.description.parameters["k_lateral"] == 2e6
    both = load_model("wickens_wheelset", ["conicity=0.3"], mine)
    assert both.description.parameters["conicity"] == 0.3 and both.description.parameters["k_lateral"] == 2e6
    for text, words in (("[parameters]\nk_latral = 1\n", ["unknown parameter 'k_latral'"]),
                        ("k_lateral = 1\n", ["one [parameters] table", "not k_lateral"]),
                        ("[parameters\n", ["--params", "not valid TOML"])):
        mine.write_text(text)
        refused(capsys, "critical-speed", "--vehicle", "wickens_wheelset", "--params", mine, "--out", tmp_path / "o",
                words=words)


@pytest.mark.parametrize("args, words", [
    (["--vehicle", "tram"], ["'tram'", "neither a file"]),
    (["--vehicle", "wickens_wheelset", "--set", "k_lateralx=1"], ["unknown parameter 'k_lateralx'"]),
    (["--vehicle", "wickens_wheelset", "--contact", "rigid"], ["--contact"]),
    (["--vehicle", "cooperrider", "--params", "p.toml"], ["--params", "p.toml: no such file"]),
    (["--scheduler", "tcp://127.0.0.1:8786"], ["--scheduler", "serial"]),
])
def test_vehicle_mistakes_are_one_line(capsys, tmp_path, args, words):
    refused(capsys, "critical-speed", "--out", tmp_path, *args, words=words)


def test_broken_description_is_one_line(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(description_path("wickens_wheelset").read_text().replace('mass = "mass"', 'mass = "-mass"'))
    refused(capsys, "simulate", "--vehicle", bad, "--out", tmp_path / "o", words=["mass must be positive"])


def test_cooperrider_critical_speeds(capsys, tmp_path):
    """The Cooperrider car through the command a user runs: the linear critical speed from the
    eigenvalues (a hunting mode of a wheelset, not an undamped frame mode) and the large cycle
    coming down to its end below it."""
    code, out, err = cli(capsys, "critical-speed", "--vehicle", "cooperrider", "--quick", "--out", tmp_path)
    assert code in (0, None), err
    s = json.loads((tmp_path / "critical_speed.json").read_text())
    assert s["linear_mode"].endswith(("_y", "_yaw"))           # lateral or yaw: not the undamped frame pitch
    assert 2.0 < s["linear_frequency_hz"] < 10.0
    assert 20.0 < s["nonlinear_critical_speed_m_s"] < s["linear_critical_speed_m_s"]
    # a status and message, and the Y25's critical_speed.json keys for the same quantities
    assert s["status"] == "ok" and s["message"].startswith("ok: ")
    assert s["linear_critical_frequency_hz"] == s["linear_frequency_hz"]
    assert s["linear_critical_mode_body"] in {"frame2", "wheelset3", "wheelset4"}
    assert s["nonlinear_critical_speed_uncertainty_m_s"] <= 0.125       # --quick: bisection to 0.25 m/s
    assert s["hunting_frequency_hz"] > 0 and s["nonlinear_bodies"] == ["wheelset3", "frame2"]
    lo, hi = s["nonlinear_bracket_m_s"]
    assert any(b["no_cycle_m_s"] == lo and b["cycle_m_s"] == hi for b in s["branches"])
    # --continuation is off by default: its keys are there, as for every vehicle, and say so
    assert s["continuation_fold_m_s"] is None and s["continuation_status"] == "not computed"
    assert set(s["stage_wall_s"]) == {"linear stability", "nonlinear critical speed", "onset", "second saddle node"}
    # the studies the Y25 has, for this car too: a 5 mm start hunts between the two critical speeds,
    # and the small cycle born at the linear one ends above it (measured: 66.73 and 116.75 m/s)
    assert s["nonlinear_critical_speed_m_s"] <= s["hunting_onset_m_s"] <= s["linear_critical_speed_m_s"]
    assert s["saddle_node_upper_m_s"] > s["linear_critical_speed_m_s"] and s["saddle_node_upper_status"] == "ok"
    assert "onset of hunting" in out and "second saddle node" in out
    # stages in sequence add up to at most the whole; one run in a thread beside them only fits in it
    beside = set(s["concurrent_stages"])
    assert beside <= {"second saddle node"}
    assert 0 < sum(v for k, v in s["stage_wall_s"].items() if k not in beside) <= s["wall_s"] + 1e-6
    assert all(s["stage_wall_s"][k] <= s["wall_s"] + 1e-6 for k in beside)
    assert "branch 0" in out and (tmp_path / "branches.nc").is_file()
    # the figures of every vehicle (the Y25's: test_hunting.test_critical_speed_json_default_wagon)
    assert all((tmp_path / f).is_file() for f in ("eigenvalues.png", "branch_down.png", "onset.png"))


def test_continue_a_described_vehicle(capsys, tmp_path):
    """Three orbits of the Cooperrider car's cycle from 90 m/s: converged, with the period of the
    settled simulation (5.09 Hz: its limit-cycle table, README)."""
    code, out, err = cli(capsys, "continue", "--vehicle", "cooperrider", "--from-speed", "90", "--to", "80",
                         "--max-points", "3", "--tol", "1e-5", "--settle", "10", "--no-plots", "--out", tmp_path)
    assert code in (0, None), err
    ds = xr.open_dataset(tmp_path / "branch.nc")
    assert ds.sizes["point"] == 3
    assert float(ds["residual"].max()) < 1e-5
    assert float(ds["speed"][0]) == 90.0 and float(ds["speed"][-1]) < 90.0
    assert 1.0 / float(ds["period"][0]) == pytest.approx(5.09, rel=0.01)


def test_cooperrider_report(capsys, tmp_path):
    """The report of a described vehicle (issue 9): linear critical speed with frequency and mode,
    the nonlinear one coming down, the limit cycles at the description's four speeds, the branch
    of cycles (issue 10); every figure the page names is a file beside it. The one report's
    sections that carry these (issue 25)."""
    import re

    code, out, err = cli(capsys, "report", "--vehicle", "cooperrider", "--quick", "--sections",
                         "critical,continuation,run", "--out", tmp_path)
    assert code in (0, None), err
    n = json.loads((tmp_path / "numbers.json").read_text())
    assert n["linear_critical_speed_m_s"] == pytest.approx(109.0, abs=0.5)        # MODEL.md transcription: 109.01
    assert n["linear_mode"].endswith(("_y", "_yaw"))
    assert 45.0 < n["nonlinear_critical_speed_m_s"] < 60.0
    assert set(n["limit_cycles"]) == {"115", "90", "60", "52.5"}
    assert n["limit_cycles"]["90"]["wheelset1_y"] == pytest.approx(6.319e-3, rel=0.01)   # the transcription, BDF
    assert n["branch"]["orbits"] >= 2
    # the onset and the second saddle node every vehicle's critical speeds now have, between and
    # above the critical speeds
    assert n["nonlinear_critical_speed_m_s"] < n["hunting_onset_m_s"] < n["linear_critical_speed_m_s"]
    assert n["saddle_node_upper_m_s"] > n["linear_critical_speed_m_s"]
    html = (tmp_path / "report.html").read_text()
    assert "Onset of hunting of the perturbed vehicle" in html and "Second saddle node" in html
    for name in re.findall(r'src="([^"]+)"', html):
        assert (tmp_path / name).is_file(), name


def test_sweep_a_described_vehicle_as_the_y25(capsys, tmp_path):
    """`railhunt sweep --vehicle FILE`: the Y25's sweep (runs saved in OUT/runs and reused, the sweep
    table, sweep.nc and limit_cycles.png) with the vehicle's own bodies."""
    two_axle = Path(__file__).resolve().parent / "data" / "vehicles" / "two_axle.toml"
    args = ("sweep", "--vehicle", two_axle, "--speeds", "30,60", "--duration", "2", "--scheduler", "serial",
            "--out", tmp_path)
    code, out, err = cli(capsys, *args)
    assert code in (0, None), err
    assert "(2 computed, 0 loaded)" in out and "wheelset2 [mm]" in out and "Nadal" in out
    assert (tmp_path / "limit_cycles.png").is_file() and len(list((tmp_path / "runs").glob("run_*.nc"))) == 2
    ds = xr.open_dataset(tmp_path / "sweep.nc")
    assert list(ds["body"].values) == ["wheelset1", "wheelset2", "carbody"]
    assert list(ds["role"].values) == ["wheelset", "wheelset", "carbody"]
    assert "hunting_kind" in ds and ds["oscillation"].attrs["units"] == "m"
    # every variable and coordinate that has a unit says it; what differs from run to run is data
    assert ds["speed"].attrs["units"] == "m/s" and ds["realtime_factor"].dims == ("speed",)
    assert set(ds["dominant_body"].values) <= {"wheelset1", "wheelset2", "carbody"}
    assert "dominant_body" not in ds.attrs and "realtime_factor" not in ds.attrs
    code, out, err = cli(capsys, *args)
    assert code in (0, None) and "(0 computed, 2 loaded)" in out, err


def test_a_failed_run_of_the_sweep_is_neither_computed_nor_loaded(capsys, tmp_path, monkeypatch):
    import functools

    from railhunt.studies import speed_sweep

    task = speed_sweep.run_summary_task

    @functools.wraps(task)
    def fails_at_60(speed, **kwargs):
        if speed == 60.0:
            raise RuntimeError("no static equilibrium")
        return task(speed, **kwargs)

    two_axle = Path(__file__).resolve().parent / "data" / "vehicles" / "two_axle.toml"
    args = ("sweep", "--vehicle", two_axle, "--speeds", "30,60", "--duration", "1", "--scheduler", "serial",
            "--out", tmp_path)
    monkeypatch.setattr(speed_sweep, "run_summary_task", fails_at_60)
    code, out, err = cli(capsys, *args)
    assert code == 1, err
    assert "1 failed: 60 m/s: RuntimeError: no static equilibrium (1 computed, 0 loaded)" in out
    monkeypatch.setattr(speed_sweep, "run_summary_task", task)
    code, out, err = cli(capsys, *args)
    assert code in (0, None) and "(1 computed, 1 loaded)" in out, err


def test_a_sweep_whose_every_run_fails_says_why_in_one_line(capsys, tmp_path, monkeypatch):
    from railhunt.studies import speed_sweep

    def fails(speed, **kwargs):
        raise RuntimeError("no static equilibrium")

    fails.__module__, fails.__qualname__ = speed_sweep.run_summary_task.__module__, "run_summary_task"
    monkeypatch.setattr(speed_sweep, "run_summary_task", fails)
    two_axle = Path(__file__).resolve().parent / "data" / "vehicles" / "two_axle.toml"
    code, out, err = cli(capsys, "sweep", "--vehicle", two_axle, "--speeds", "30,60", "--duration", "1",
                         "--scheduler", "serial", "--out", tmp_path)
    assert code == 1 and "Traceback" not in err, err
    assert out.strip() == ("railhunt sweep: failed: two-axle wagon (test), none of the 2 runs gave a result; "
                           "the first, at 30 m/s: RuntimeError: no static equilibrium")
    assert not (tmp_path / "sweep.nc").exists()


def test_read_toml_names_the_file_and_the_problem(tmp_path):
    from railhunt.errors import RailhuntInputError, read_toml

    f = tmp_path / "b.toml"
    with pytest.raises(RailhuntInputError, match=r"b\.toml: no such file$"):
        read_toml(f)
    f.write_bytes(b"\xff\xfe[")
    with pytest.raises(RailhuntInputError, match=r"^--params b\.toml: not a TOML file \(not UTF-8 text\)$"):
        read_toml(f, "--params b.toml")
    f.write_text("a = [\n")
    with pytest.raises(RailhuntInputError, match=r"b\.toml: not valid TOML \(Invalid value") as err:
        read_toml(f)
    assert "\n" not in str(err.value)
    f.write_text("[parameters]\nk = 2.0\n")
    assert read_toml(f) == {"parameters": {"k": 2.0}}
