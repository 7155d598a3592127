"""Hunting analyses of the Y25 on the chain of every vehicle (issue 4): sweeps on Dask, critical
speeds, report."""
import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from railhunt.studies.hunting_threshold import HUNTING_THRESHOLD
from railhunt.studies.speed_sweep import LimitCycleResult, limit_cycles
from railhunt.vehicle.layout import BODIES

ROLES = ["wheelset"] * 4 + ["frame"] * 2 + ["carbody"]      # of the Y25's BODIES


def _synthetic(speeds, osc_by_body, status=None):
    """A sweep of the Y25's bodies with the given oscillations [m] (body → one value per speed)."""
    n = len(speeds)
    osc = np.array([[osc_by_body[b][k] for b in BODIES] for k in range(n)])
    ds = xr.Dataset({"amplitude": (("speed", "body"), osc), "oscillation": (("speed", "body"), osc),
                     "frequency_hz": ("speed", np.full(n, 3.0)),
                     "status": ("speed", status or ["ok"] * n), "message": ("speed", [""] * n)},
                    coords={"speed": speeds, "body": list(BODIES), "role": ("body", ROLES)})
    return LimitCycleResult(ds)


def test_hunting_kind_and_onset_from_amplitudes():
    # primary hunting = a bogie frame carries the largest oscillation, secondary = a wheelset (seed §4.2)
    speeds = [10.0, 20.0, 30.0, 50.0]
    small, big = 1e-5, 8e-3
    amp = {b: [small, 3e-3, 4e-3, 6e-3] for b in BODIES if b.startswith("wheelset")}
    amp.update({"bogie1": [small, 5e-3, big, 4e-3], "bogie2": [small, 4e-3, 7e-3, 3e-3], "carbody": [small] * 4})
    r = _synthetic(speeds, amp, status=["ok", "ok", "ok", "derailed"])
    assert r.hunting_kind() == ["stationary", "primary", "primary", "diverged"]
    assert r.onset_speed() == 20.0
    amp["wheelset1"][2] = 9e-3
    assert _synthetic(speeds, amp).hunting_kind()[2] == "secondary"
    assert np.isnan(_synthetic([5.0], {b: [small] for b in BODIES}).onset_speed())


def test_one_hunting_threshold_for_every_vehicle():
    """Every study judges hunting by the same amplitude: an oscillation of 0.05 mm is rest on the
    Y25's sweep and on a described vehicle, and 0.19 mm (the Y25's small cycle at 42 m/s) hunts."""
    from railhunt.studies import perturbed_sweep, speed_sweep, vehicle_hunting
    from railhunt.vehicle.model import VehicleModel

    assert HUNTING_THRESHOLD == speed_sweep.HUNTING_THRESHOLD == perturbed_sweep.HUNTING_THRESHOLD \
        == vehicle_hunting.HUNTING_THRESHOLD == 1e-4
    mid = 5e-5
    y25 = _synthetic([20.0, 30.0], {b: [mid, 8e-3] for b in BODIES})
    assert y25.onset_speed() == 30.0 and y25.hunting_kind()[0] == "stationary"
    car = VehicleModel(Path(__file__).resolve().parent / "data" / "vehicles" / "two_axle.toml")
    names = [f"{w.name}_y" for w in car.description.wheelsets]
    assert not vehicle_hunting.hunts(car, names, [mid] * len(names))
    assert vehicle_hunting.hunts(car, names, [8e-3] * len(names))
    assert vehicle_hunting.hunts(car, names, [1.9e-4] * len(names))


def test_linear_stability_of_the_wagon():
    # the centred wagon, friction sticking: stable at low speed, a hunting mode of a few Hz loses
    # stability at a finite speed (docs/one-chain.md: 39.69 m/s; the seed computed no eigenvalues),
    # from the eigenvalues of the WagonModel's own right-hand side
    from railhunt.studies.vehicle_hunting import linear_stability
    from railhunt.vehicle.wagon import WagonModel

    r = linear_stability(WagonModel(), 5.0, 60.0, n_grid=12)
    assert r.status == "ok"
    assert 5.0 < r.critical_speed < 60.0
    assert 1.0 < r.frequency_hz < 10.0
    assert r.max_real[0] < 0


def test_wagon_sweep_dask_equals_serial_and_resumes(tmp_path):
    # issue 4: a sweep on a local Dask cluster equals the serial sweep; resuming recomputes nothing
    from railhunt.vehicle.wagon import WagonModel

    model = WagonModel()
    speeds = [10.0, 30.0]
    serial = limit_cycles(model, speeds, duration=10.0, scheduler="serial", out_dir=tmp_path / "serial")
    dask = limit_cycles(model, speeds, duration=10.0, n_workers=2, out_dir=tmp_path / "dask")
    # the same numbers; each run's real-time factor is its wall time's, so not compared
    xr.testing.assert_identical(serial.dataset.drop_vars("realtime_factor"), dask.dataset.drop_vars("realtime_factor"))
    assert sorted(dask.recomputed) == speeds
    again = limit_cycles(model, speeds, duration=10.0, scheduler="serial", out_dir=tmp_path / "dask")
    assert again.recomputed == []
    xr.testing.assert_identical(again.dataset, dask.dataset)       # loaded: the saved runs, timing included
    # 10 m/s decays, 30 m/s hunts (seed §4)
    osc = serial.wheelset_oscillation()
    assert osc[0] < HUNTING_THRESHOLD < osc[1]


def test_report_contact_section(tmp_path):
    from railhunt.report import build_report
    from railhunt.vehicle.wagon import WagonModel

    res = build_report(WagonModel(), tmp_path / "rep", quick=True, sections=["contact"])
    assert res.status == "ok"
    for f in ("report.md", "report.html", "contact.png", "numbers.json"):
        assert (tmp_path / "rep" / f).is_file()
    md = (tmp_path / "rep" / "report.md").read_text()
    # a partial report compares only what it computed (issue 8, item 9)
    assert "| equivalent conicity at 2 mm" in md and "nonlinear critical speed" not in md
    numbers = json.loads((tmp_path / "rep" / "numbers.json").read_text())
    assert 0.1 < numbers["conicity"]["2.0"] < 0.4


@pytest.mark.slow
def test_critical_speed_json_default_wagon(tmp_path):
    # issue 4: `railhunt critical-speed --json` returns finite speeds with linear ≥ nonlinear
    from test_cli_contact import run

    proc = run("critical-speed", "--quick", "--json", "--out", tmp_path / "cs")
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout.strip().splitlines()[-1])
    for key in ("linear_critical_speed_m_s", "nonlinear_critical_speed_m_s", "saddle_node_upper_m_s",
                "hunting_frequency_hz", "hunting_onset_m_s"):
        assert s[key] is not None and np.isfinite(s[key]), key
    assert s["linear_critical_speed_m_s"] >= s["nonlinear_critical_speed_m_s"]
    # the one chain of every vehicle: its critical_speed.json keys (with a status) and its figures
    full = json.loads((tmp_path / "cs" / "critical_speed.json").read_text())
    assert full["status"] == s["status"] and full["message"] == s["message"] and full["vehicle"].startswith("Y25")
    assert {"nonlinear_bracket_m_s", "branches", "hunting_onset_status", "saddle_node_upper_status",
            "continuation_status", "stage_wall_s", "dt_s"} <= set(full)
    assert all((tmp_path / "cs" / f).is_file() for f in ("eigenvalues.png", "branch_down.png", "onset.png"))


@pytest.mark.slow
def test_quick_report(tmp_path):
    import subprocess

    from test_cli_contact import RAILHUNT

    # the quick report takes about 4–5 minutes on 2 cores (more with a cold numba cache)
    proc = subprocess.run([RAILHUNT, "report", "--quick", "--out", str(tmp_path / "rep")], capture_output=True,
                          text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr
    assert "FAILED" not in proc.stdout, proc.stdout
    page = tmp_path / "rep" / "report.html"
    assert page.is_file()
    from railhunt.report.check import image_sources, missing_images

    assert len(image_sources(page)) >= 12 and missing_images(page) == []


def test_a_cycle_on_which_one_bogie_rests_is_told_apart():
    """Which bodies hunt on a cycle (a branch's ``bodies``): on the Y25 with bogie 2's wheelsets at
    6 mm and bogie 1's at 0.6 mm (its one-bogie flange cycle), bogie 1's leading wheelset and frame
    are above the threshold but do not hunt; with both bogies at 6 mm, every body; at rest, none.
    The two-axle wagon has one group (both wheelsets on the carbody): no bogie is quiet, and its
    wheelset at 0.6 mm beside the carbody at 6 mm still hunts."""
    from railhunt.studies.vehicle_hunting import hunting_bodies, leading_bodies, quiet_bogies
    from railhunt.vehicle.model import VehicleModel
    from railhunt.vehicle.wagon import WagonModel

    y25 = WagonModel()
    names = leading_bodies(y25)
    assert names == ["wheelset1_y", "bogie1_y", "wheelset3_y", "bogie2_y"]
    rear = [6e-4, 9e-4, 6e-3, 4e-3]
    assert quiet_bogies(y25, names, rear) == ["bogie1"]
    assert hunting_bodies(y25, names, rear) == ("wheelset3", "bogie2")
    assert quiet_bogies(y25, names, [6e-3, 4e-3, 6e-3, 4e-3]) == []
    assert hunting_bodies(y25, names, [6e-3, 4e-3, 6e-3, 4e-3]) == ("wheelset1", "bogie1", "wheelset3", "bogie2")
    assert quiet_bogies(y25, names, [6e-5, 9e-5, 6e-5, 4e-5]) == [] and hunting_bodies(y25, names, [6e-5] * 4) == ()
    car = VehicleModel(Path(__file__).resolve().parent / "data" / "vehicles" / "two_axle.toml")
    two = leading_bodies(car)
    assert quiet_bogies(car, two, [6e-4, 6e-3]) == [] and len(hunting_bodies(car, two, [6e-4, 6e-3])) == 2
