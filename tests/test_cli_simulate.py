"""The `railhunt simulate` command: files, summary keys, one-line errors with exit code 2. One path
for every vehicle: the Y25 (no --vehicle) and the two-axle wagon of tests/data/vehicles/two_axle.toml
get the same files, keys and options."""
import json
from pathlib import Path

import numpy as np
import pytest

from test_cli_contact import assert_one_line_error, run


def test_simulate_writes_results(tmp_path):
    out = tmp_path / "sim"
    proc = run("simulate", "--speed", 30, "--duration", 2, "--method", "rk4_split", "--output-rate", 100,
               "--out", out)
    assert proc.returncode == 0, proc.stderr
    for f in ("result.nc", "result.csv", "summary.json", "lateral.png", "phase_portrait.png", "primary_loops.png",
              "safety.png"):
        assert (out / f).is_file(), f
    # the time history as CSV, sampled at --output-rate, each column with its unit, equal to result.nc
    import numpy as np
    import xarray as xr

    header = (out / "result.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "result.csv", delimiter=",", skiprows=1)
    assert header[0] == "time [s]" and "wheelset1_y [m]" in header and "speed [m/s]" in header
    assert "lateral_force_wheelset1_left [N]" in header and "y_over_q_2m_wheelset1_left [1]" in header
    assert "carbody_lateral_acceleration [m/s2]" in header
    assert table.shape == (201, len(header))
    np.testing.assert_allclose(np.diff(table[:, 0]), 0.01, atol=1e-9)
    with xr.open_dataset(out / "result.nc") as ds:
        np.testing.assert_allclose(table[:, header.index("wheelset1_y [m]")], ds["wheelset1_y"].values, rtol=1e-8)
        assert "sign_convention" in ds["lateral_force"].attrs and "nadal_limit" in ds["y_over_q"].attrs
        assert ds["track_shifting_force_2m"].attrs["prudhomme_alpha"] == 0.85
    assert "30.0 m/s (108 km/h)" in proc.stdout and "Nadal limit" in proc.stdout and "Prud'homme" in proc.stdout
    s = json.loads((out / "summary.json").read_text())
    for key in ("status", "message", "max_abs_y_last5s_m", "dominant_frequency_hz", "static_wheel_loads_N",
                "simulated_s", "wall_s", "realtime_factor"):
        assert key in s
    assert set(s["max_abs_y_last5s_m"]) == {"wheelset1", "wheelset2", "wheelset3", "wheelset4",
                                            "bogie1", "bogie2", "carbody"}
    assert s["status"] == "ok" and s["simulated_s"] == pytest.approx(2.0)
    assert s["output_rate_hz"] == pytest.approx(100.0) and s["start_speed_km_h"] == pytest.approx(108.0)
    sf = s["safety_whole_run"]
    assert 1.1 < sf["nadal_limit"] < 1.3 and sf["prudhomme_limit_N"] == pytest.approx(
        0.85 * (10e3 + 2 * sf["static_wheel_load_N"] / 3))
    assert "real-time factor" in proc.stdout
    # the automatic step, sized and checked by step doubling, recorded with its check
    assert s["method"] == "rk4_split" and s["step"]["rule"] == "automatic" and s["step"]["checked"]
    assert s["dt_s"] == s["step"]["dt_s"] and "dt and dt/2 agree" in s["step"]["note"]


@pytest.mark.parametrize("args, words", [
    (["--speed", "0"], ["speed"]),
    (["--speed", "-5"], ["speed"]),
    (["--duration", "nan"], ["duration"]),
    (["--dt", "0.004"], ["too large to be stable"]),
    (["--dt", "1e-4", "--rtol", "1e-6"], ["--dt", "--rtol"]),
    (["--kclear", "-1e7"], ["kclear"]),
    (["--output-rate", "0"], ["--output-rate"]),
    (["--dt", "5e-5", "--output-rate", "300"], ["output rate 300 Hz", "dt"]),
    (["--method", "rk4"], ["dry friction", "rk4", "dt"]),       # the Y25's Kolsch elements: rk4 needs a step
    (["--method", "euler"], ["--method"]),
    (["--method", "dopri5", "--dt", "1e-4"], ["--dt", "dopri5"]),
    (["--rtol", "-1"], ["--rtol"]),
])
def test_simulate_bad_options(tmp_path, args, words):
    assert_one_line_error(run("simulate", "--duration", 0.5, *args, "--out", tmp_path / "x"), *words)


def test_simulate_bad_parameter_files(tmp_path):
    from importlib import resources

    text = (resources.files("railhunt.data") / "y25_empty.toml").read_text()
    for content, words in [(text.replace("[gravity]\n", "[gravity]\nfoo = 1\n"), ["unknown parameter key", "gravity.foo"]),
                           (text.replace("mass = 11400.0", "mass = -11400.0"), ["carbody.mass"]),
                           ("this is = not [toml", ["not valid TOML"])]:
        f = tmp_path / "p.toml"
        f.write_text(content)
        assert_one_line_error(run("simulate", "--params", f, "--out", tmp_path / "x"), *words)
    assert_one_line_error(run("simulate", "--params", tmp_path / "missing.toml", "--out", tmp_path / "x"),
                          "missing.toml")


TWO_AXLE = Path(__file__).resolve().parent / "data" / "vehicles" / "two_axle.toml"


def test_a_described_vehicle_gets_the_same_outputs(tmp_path):
    """The two-axle wagon through the same command: the same files and figures (safety.png), the
    same summary keys with a status, and result.nc with the wheel forces, Y/Q, ΣY, accelerations and
    suspension forces; the figure of the primary loops only where there are Kolsch elements."""
    y25 = tmp_path / "y25"
    mine = tmp_path / "mine"
    a = run("simulate", "--speed", 30, "--duration", 1, "--out", y25)
    b = run("simulate", "--vehicle", TWO_AXLE, "--speed", 30, "--duration", 1, "--out", mine)
    assert a.returncode == 0 and b.returncode == 0, (a.stderr, b.stderr)
    for f in ("result.nc", "result.csv", "summary.json", "lateral.png", "phase_portrait.png", "safety.png"):
        assert (mine / f).is_file(), f
    assert (y25 / "primary_loops.png").is_file() and not (mine / "primary_loops.png").exists()
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (y25, mine))
    assert set(sa) == set(sb) and sb["status"] == "ok" and sb["step"]["checked"]
    assert set(sb["max_abs_y_last5s_m"]) == {"wheelset1", "wheelset2", "carbody"}
    import xarray as xr

    with xr.open_dataset(mine / "result.nc") as ds:
        for v in ("normal_force", "lateral_force", "y_over_q", "y_over_q_2m", "track_shifting_force_2m",
                  "carbody_lateral_acceleration", "primary_force", "primary_displacement"):
            assert v in ds, v
        assert ds["y_over_q"].shape == (ds.sizes["time"], 4) and ds["track_shifting_force"].shape[1] == 2
        assert ds["track_shifting_force_2m"].attrs["prudhomme_alpha"] == 0.85      # a freight wagon
    assert "Nadal limit" in b.stdout and "Prud'homme" in b.stdout


def test_adaptive_run_of_a_described_vehicle(tmp_path):
    """--rtol (Dormand–Prince 5(4), error-controlled) for a described vehicle as for the Y25: at
    40 m/s from 5 mm, the two-axle wagon's largest excursions agree with the automatic fixed step's
    within 1 % (both error-controlled or checked; two independent schemes)."""
    out, ref = tmp_path / "dopri", tmp_path / "rk4"
    a = run("simulate", "--vehicle", TWO_AXLE, "--speed", 40, "--duration", 1, "--rtol", "1e-7", "--no-plots",
            "--out", out)
    b = run("simulate", "--vehicle", TWO_AXLE, "--speed", 40, "--duration", 1, "--no-plots", "--out", ref)
    assert a.returncode == 0 and b.returncode == 0, (a.stderr, b.stderr)
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (out, ref))
    assert sa["method"] == "dopri5" and sa["options"]["rtol"] == 1e-7 and sa["step"] is None
    import xarray as xr

    with xr.open_dataset(out / "result.nc") as da, xr.open_dataset(ref / "result.nc") as db:
        for body in ("wheelset1", "wheelset2", "carbody_y"):
            name = body if body.endswith("_y") else f"{body}_y"
            ma, mb = float(np.max(np.abs(da[name]))), float(np.max(np.abs(db[name])))
            assert ma == pytest.approx(mb, rel=1e-2), (name, ma, mb)


@pytest.mark.parametrize("args, words", [
    (["--kclear", "1e8"], ["--kclear", "primary.impact_stiffness", "--set"]),
    (["--params", "p.toml"], ["--params", "p.toml: no such file"]),
    (["--contact", "rigid"], ["--contact"]),
])
def test_y25_options_on_a_described_vehicle_say_what_to_do(tmp_path, args, words):
    assert_one_line_error(run("simulate", "--vehicle", TWO_AXLE, "--duration", 0.5, *args, "--out", tmp_path / "x"),
                          *words)
    assert not (tmp_path / "x").exists()


def test_kclear_is_the_y25_schemas_impact_stiffness(tmp_path):
    """--kclear on the Y25 is --set primary.impact_stiffness=..., applied after --set."""
    out = tmp_path / "k"
    proc = run("simulate", "--duration", 0.05, "--no-plots", "--set", "primary.impact_stiffness=2e8",
               "--kclear", "3e8", "--out", out)
    assert proc.returncode == 0, proc.stderr
    import xarray as xr

    with xr.open_dataset(out / "result.nc") as ds:
        assert json.loads(ds.attrs["parameters"])["primary"]["impact_stiffness"] == 3e8


def test_simulate_and_sweep_do_not_branch_on_the_default_vehicle():
    """Issue 25 item 1: one code path for every vehicle; the Y25 is the default description, not a
    branch of the commands (their behaviour on both vehicles is tested above and in test_cli_wagon)."""
    import inspect

    from railhunt import cli, cli_vehicle

    for f in (cli.simulate_command, cli.sweep_command, cli_vehicle.simulate, cli_vehicle.sweep):
        src = inspect.getsource(f)
        assert "is_default" not in src and "WagonParameters" not in src and "load_parameters" not in src, f.__name__
