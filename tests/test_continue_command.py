"""`railhunt continue`: one chain for every vehicle (issue 25, items 1 and 5), the Y25 included
(railhunt.studies.vehicle_continuation). What the map and the corrector are follows from one
property of the model, its dry-friction states (`dry_friction`), never from its name.

The Y25's branch through its fold and the command's checkpoint on the Y25 are marked slow."""
import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from railhunt.errors import RailhuntInputError
from railhunt.studies import vehicle_continuation as VC
from railhunt.vehicle.model import VehicleModel
from test_cli_contact import assert_one_line_error, run

TWO_AXLE = str(Path(__file__).parent / "data" / "vehicles" / "two_axle.toml")
#: The Y25's nonlinear critical speed by ramp and bisection, 17.16 ± 0.04 m/s (`railhunt
#: critical-speed`, docs/one-chain.md), and the issue's tolerance for the continuation's fold.
Y25_RAMP = 17.16
FOLD_TOLERANCE = 0.2


@pytest.mark.parametrize("args, words", [
    (["--from-speed", "0"], ["--from-speed"]),
    (["--to", "-3"], ["--to"]),
    (["--from-speed", "20", "--to", "20"], ["must differ"]),
    (["--max-points", "1"], ["--max-points"]),
    (["--method", "euler"], ["--method"]),
    (["--dt", "nan"], ["--dt"]),
    (["--settle", "-1"], ["--settle"]),
    (["--enter-at", "-1"], ["--enter-at"]),
    (["--perturb-y", "0"], ["--perturb-y"]),
    (["--stability-tol", "-0.1"], ["--stability-tol"]),
    (["--threads", "0"], ["--threads", "at least 1"]),
    (["--predictor", "euler"], ["--predictor", "tangent or secant"]),
    # decided by the model's dry-friction states, on every vehicle alike
    (["--from-hopf"], ["--from-hopf", "dry-friction states", "Y25 empty wagon"]),
    (["--from-hopf", "--vehicle", "src/railhunt/data/vehicles/y25_empty.toml"], ["--from-hopf", "dry-friction"]),
    (["--method", "rk4_split", "--vehicle", "cooperrider"], ["--method", "rk4_split", "Cooperrider full car (DYTSI) has none"]),
    (["--method", "rk4_split", "--vehicle", TWO_AXLE], ["--method", "rk4_split", "two-axle wagon (test) has none"]),
    # the start of a settled cycle is not the start at a Hopf point
    (["--from-hopf", "--vehicle", "cooperrider", "--perturb-y", "0.1"], ["--perturb-y", "Hopf"]),
    (["--from-hopf", "--vehicle", "cooperrider", "--enter-at", "100"], ["--enter-at", "Hopf"]),
    # the perturbation must stay on the contact table, of the Y25 and of any vehicle
    (["--perturb-y", "13"], ["--perturb-y", "contact table", "Y25 empty wagon"]),
    (["--perturb-y", "40", "--vehicle", "cooperrider"], ["--perturb-y", "contact table", "Cooperrider"]),
])
def test_continue_bad_options(tmp_path, args, words):
    assert_one_line_error(run("continue", *args, "--out", tmp_path / "x"), *words)


def test_the_settings_follow_from_the_dry_friction_states():
    # The Y25 (dry friction, elastic Hunt–Crossley contact): RK4 with the rate law at 0.14 ms, the
    # tolerance 1e-4, multipliers to 0.02, 20 s of settling, forward differences, the chord
    # corrector; the same description without its friction (VehicleModel(friction=False)) and
    # the Cooperrider car and the two-axle wagon (no Kolsch elements) get the smooth map's.
    from railhunt.cli_vehicle import load_model

    y25 = load_model(None)
    s = VC.branch_settings(y25)
    assert VC.dry_friction(y25) and VC.contact_law(y25) == "hunt_crossley"
    assert (s.method, s.dt, s.tol, s.stability_tol, s.settle, s.fd) == ("rk4", 1.4e-4, 1e-4, 0.02, 20.0, "forward")
    assert s.corrector()["broyden_iter"] == -1
    assert "0.14 ms" in s.describe() and "automatic" in s.describe()
    kv = load_model(None, ["contact.normal_damping_law=kelvin_voigt"])
    assert VC.branch_settings(kv).tol == 2e-3
    rigid = load_model(None, contact="rigid")
    assert VC.contact_law(rigid) == "rigid"
    assert (VC.branch_settings(rigid).method, VC.branch_settings(rigid).dt) == ("rk4_split", 8e-4)
    assert VC.branch_settings(y25, method="rk4_split").dt == 8e-4     # the split scheme's own step
    for model in (VehicleModel("y25_empty", friction=False), VehicleModel("cooperrider"), VehicleModel(TWO_AXLE)):
        assert not VC.dry_friction(model)
        s = VC.branch_settings(model)
        assert (s.method, s.dt, s.tol, s.stability_tol, s.fd) == ("rk4", None, 1e-6, 0.01, "central")
        assert s.corrector() == {}
        with pytest.raises(RailhuntInputError, match="has none"):
            VC.branch_settings(model, method="rk4_split")
    # what is given is kept and not called automatic
    s = VC.branch_settings(y25, tol=3e-4, stability_tol=2e-3, settle=60.0, predictor="secant", dt=1e-4)
    assert (s.tol, s.stability_tol, s.settle, s.predictor, s.dt, s.chosen) == (3e-4, 2e-3, 60.0, "secant", 1e-4,
                                                                              ["rk4 for the elastic contact with dry "
                                                                               "friction"])


def test_the_general_set_up_finds_the_y25_layout():
    # What the Y25's layout fixes (railhunt.vehicle.layout), the general chain finds from the state
    # names and units: the fixed spin angles, the scale floors (0.1 mm, 0.1 mrad, … and 100 N for
    # the friction states, which follow the mechanical states), the section (bogie 1 through the
    # track centre, the front frame crossing it).
    from railhunt.cli_vehicle import load_model
    from railhunt.vehicle import layout as L

    y25 = load_model(None)
    assert VC.fixed_states(y25) == [L.ws(i, 2) for i in range(4)]
    rng = np.random.default_rng(3)
    friction = (np.arange(y25.n_state) >= L.N_MECH) & (np.arange(y25.n_state) < L.N_STATE)
    states = rng.normal(size=(50, y25.n_state)) * np.where(friction, 50.0, 1e-5)
    half = 0.5 * np.ptp(states, axis=0)
    assert np.array_equal(VC.state_scales(y25, states), np.maximum(half, np.where(friction, 100.0, 1e-4)))
    assert np.any(half[friction] < 100.0) and np.any(half[~friction] < 1e-4)     # both floors act
    both = np.zeros((4, y25.n_state))
    both[:, y25.index("bogie1_y")] = [-5e-3, 5e-3, 0, 0]
    both[:, y25.index("bogie2_y")] = [-5.1e-3, 5.1e-3, 0, 0]       # both bogies hunt: the front one
    assert VC.section_state(y25, both, True) == "bogie1_y"
    rear = both.copy()
    rear[:, y25.index("bogie1_y")] = 0.0                            # only the rear bogie hunts
    assert VC.section_state(y25, rear, True) == "bogie2_y"
    assert VC.section_state(y25, both, False) == "bogie2_y_rate"


def test_a_user_written_vehicle_gets_the_same_command(tmp_path):
    # The two-axle test wagon (no frames, no dry friction) hunts above its nonlinear critical
    # speed (62.98 m/s, docs/one-chain.md): from 70 m/s the command follows its cycle down, prints
    # the start and the map it chose and writes the files of the Y25's branch.
    out = tmp_path / "two"
    proc = run("continue", "--vehicle", TWO_AXLE, "--from-speed", 70, "--to", 60, "--max-points", 3, "--no-plots",
               "--threads", 1, "--out", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    text = proc.stdout
    assert "start: 70 m/s: converged" in text
    # the map's step is the settling run's, sized and checked by step doubling (printed as chosen)
    assert "map rk4 at " in text and "step sized and checked by the settling run" in text
    assert "no dry friction" in text and "tolerance 1e-06" in text
    with xr.open_dataset(out / "branch.nc") as ds:
        assert ds.sizes["point"] == 3 and float(ds["residual"].max()) < 1e-6
        assert float(ds["speed"][0]) == 70.0 and float(ds["speed"][-1]) < 70.0
    s = json.loads((out / "summary.json").read_text())
    assert s["n_points"] == 3
    assert (out / "branch.csv").read_text().splitlines()[0].startswith("speed_m_s,period_s,stable")


def test_a_failed_start_writes_every_file_with_what_it_computed(tmp_path):
    # At 3 m/s, far below its nonlinear critical speed (62.98 m/s), the two-axle wagon settles at
    # rest: Newton's method finds the stationary solution, the start orbit does not converge and
    # the command fails (exit 1). It still writes every file the docs name: the branch with its
    # columns and no orbits, and in summary.json why it stopped, what the start tried, the options.
    out = tmp_path / "failed"
    proc = run("continue", "--vehicle", TWO_AXLE, "--from-speed", 3, "--to", 2, "--max-points", 3, "--settle", 2,
               "--threads", 1, "--out", out)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "failed: the start orbit at 3 m/s did not converge" in proc.stdout
    for name in ("branch.nc", "branch.csv", "special_points.csv", "summary.json", "bifurcation.png"):
        assert (out / name).is_file(), name
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and s["n_points"] == 0 and "did not converge" in s["message"]
    assert s["start_speed"] == 3.0 and s["start"].startswith("3 m/s: no orbit")
    assert s["options"]["from_speed_m_s"] == 3.0 and s["options"]["max_points"] == 3
    assert s["stability"] == {"stable": 0, "unstable": 0, "undetermined": 0}
    rows = (out / "branch.csv").read_text().splitlines()
    assert len(rows) == 1 and "stability" in rows[0].split(",") and "amplitude_wheelset1_y_m" in rows[0]
    with xr.open_dataset(out / "branch.nc") as ds:
        assert ds.sizes["point"] == 0 and ds.attrs["status"] == "failed"


def test_auto_start_enters_and_moves_the_start_as_stated(monkeypatch):
    # The start's automatic choices (auto_start), on a stand-in: the perturbed vehicle comes to rest
    # below 26 m/s, and the start orbit converges only at the speeds in `good`. From 30 m/s towards
    # 10 m/s it moves 1 m/s at a time, from the motion settled before, to the first speed that
    # converges (at most 3 moves); below the onset it is entered at ENTER_FACTOR × the start
    # speed (again where that is at rest too); without a direction (toward None) it stays; every
    # choice is one line of the notes.
    from types import SimpleNamespace

    calls, settled = [], []

    def fake_start(model, speed, settings, *, x0=None, **kw):
        calls.append((speed, None if x0 is None else float(x0[0])))
        if x0 is None and speed < 26.0:
            raise RailhuntInputError(f"no hunting cycle at {speed:g} m/s to start from (the vehicle settles)")
        ok = speed in good
        orbit = SimpleNamespace(status="ok" if ok else "failed", message="ok: period 0.3 s" if ok else "failed: stalled")
        return VC.StartOrbit(orbit, None, "", 1e-5 if ok else 1e-3, 0.3, 1e-6, np.array([speed]))

    def fake_settle(model, v, duration, settings, **kw):
        settled.append(v)
        return SimpleNamespace(states=np.array([[100.0 + v]]), hunts=lambda model, last: v >= 26.0)

    monkeypatch.setattr(VC, "start_orbit", fake_start)
    monkeypatch.setattr(VC, "settle_run", fake_settle)
    settings = SimpleNamespace(settle=20.0)

    good = {29.0}
    st, v, notes = VC.auto_start(None, 30.0, settings, 10.0)
    assert v == 29.0 and st.orbit.status == "ok"
    assert calls == [(30.0, None), (29.0, 30.0)]              # 29 m/s from the motion settled at 30
    assert notes[0].startswith("30 m/s: no orbit") and notes[1].startswith("29 m/s: converged")
    assert "from the motion settled at 30 m/s" in notes[1]

    calls.clear()
    good = {20.0}
    st, v, notes = VC.auto_start(None, 20.0, settings, 10.0)
    assert v == 20.0 and st.orbit.status == "ok"
    assert calls == [(20.0, None), (20.0, 130.0)] and settled == [30.0]
    assert notes[0].startswith("the perturbed vehicle comes to rest at 20 m/s: entered on the large cycle at 30 m/s")

    calls.clear()
    settled.clear()
    good = {12.0}
    st, v, notes = VC.auto_start(None, 12.0, settings, 10.0)   # 18 m/s at rest too: 27 m/s
    assert settled == [18.0, 27.0] and calls[-1] == (12.0, 127.0) and "27 m/s" in notes[0]
    with pytest.raises(RailhuntInputError, match="--enter-at"):
        VC.auto_start(None, 8.0, settings, 5.0)               # 12 and 18 m/s at rest

    calls.clear()
    good = set()
    st, v, notes = VC.auto_start(None, 30.0, settings, 10.0)
    assert st.orbit.status == "failed" and v == 27.0 and len(calls) == 1 + VC.START_TRIES
    st, v, notes = VC.auto_start(None, 30.0, settings, None)
    assert st.orbit.status == "failed" and v == 30.0 and len(notes) == 1
    st, v, notes = VC.auto_start(None, 30.0, settings, 29.5)  # a move would pass the branch's end
    assert v == 30.0
    # an enter speed given: settled there first, whatever the start speed
    settled.clear()
    good = {20.0}
    st, v, notes = VC.auto_start(None, 20.0, settings, 10.0, enter_speed=33.0)
    assert settled == [33.0] and notes[0].startswith("entered on the large cycle at 33 m/s")


def test_a_stable_branch_is_followed_by_simulation_to_its_end(monkeypatch):
    # follow_by_simulation on a stand-in: the cycle exists down to END; its orbits converge except
    # in (GAP_LO, GAP_HI), where the motion hunts but Newton stalls. The branch whose corrector
    # failed at a stable orbit at 28 m/s is carried across the gap (widening steps from the
    # motion settled before), followed on to 17.3 m/s, and its end is bisected by simulation to
    # REENTRY_STEP: a non-smooth fold bracketing END, status ok.
    from types import SimpleNamespace

    from railhunt.dynamics.continuation import Branch, BranchPoint

    GAP_LO, GAP_HI = 27.0, 27.97
    end = {"v": 17.2137}

    def point(v, stable=True):
        return BranchPoint(v, np.array([v, 0.3]), np.zeros(3), 0.1, 3, 1e-5, 1e3, np.array([0.9, 0.5]),
                           stable, 0 if stable else 1)

    def failed_branch(speeds):
        return Branch(points=[point(v) for v in speeds], status="failed", message="failed: the corrector did not "
                      "converge", base=np.zeros(2), extra={"dt": 1.4e-4})

    def fake_start(model, speed, settings, *, x0=None, **kw):
        assert settings.settle >= VC.REENTRY_SETTLE and settings.dt == 1.4e-4    # the map's own step
        if speed < end["v"]:
            raise RailhuntInputError(f"no hunting cycle at {speed:g} m/s to start from (the vehicle settles)")
        ok = not (GAP_LO < speed < GAP_HI)
        orbit = SimpleNamespace(status="ok" if ok else "failed", message="ok" if ok else "failed: stalled",
                                parameter=speed, period=0.3)
        return VC.StartOrbit(orbit, None, "", 1e-5, 0.3, 1e-6, np.array([speed, 0.0]))

    def fake_settle(model, v, duration, settings, **kw):
        return SimpleNamespace(states=np.array([[v, 0.0]]), hunts=lambda model, last: v >= end["v"])

    segments = []

    def fake_continue(shooting, orbit, **kw):
        segments.append(orbit.parameter)
        v = orbit.parameter     # each segment fails at 17.3 m/s, or at once below it
        return failed_branch(np.arange(v, 17.29, -0.5).tolist() + [17.3] if v > 17.3 else [v])

    monkeypatch.setattr(VC, "start_orbit", fake_start)
    monkeypatch.setattr(VC, "settle_run", fake_settle)
    monkeypatch.setattr(VC, "continue_periodic_orbits", fake_continue)
    monkeypatch.setattr(VC, "_orbit_state", lambda model, br, pt: np.array([pt.parameter, 0.0]))
    steps = {"tol": 1e-4, "p_min": 10.0, "p_max": 29.0}
    settings = VC.BranchSettings("rk4", 1.4e-4, 1e-4, 0.02, 20.0, "tangent", "forward", True, "hunt_crossley")
    br = VC.follow_by_simulation(None, failed_branch([29.0, 28.0]), 10.0, steps, settings, max_points=60)
    assert br.status == "ok", br.message
    corner = [s for s in br.special if s.kind == VC.REENTRY_KIND]
    assert len(corner) == 2 and corner[0].parameter < GAP_LO and segments == [c.parameter for c in corner]
    assert "where its orbit does not converge" in corner[0].message
    assert corner[1].parameter == pytest.approx(17.3 - VC.REENTRY_STEP)
    fold = br.folds()
    assert len(fold) == 1 and not fold[0].located
    lo, hi = fold[0].data["bracket"]
    assert lo <= end["v"] <= hi and hi - lo <= VC.REENTRY_STEP + 1e-9, (lo, hi)
    assert "non-smooth fold" in br.message and f"{fold[0].parameter:.4f}" in br.message
    # an unstable last orbit is left as it was
    unstable = failed_branch([29.0])
    unstable.points[-1] = point(28.0, stable=False)
    assert VC.follow_by_simulation(None, unstable, 10.0, steps, settings, max_points=60).status == "failed"
    # the cycle ends inside the stretch where no orbit converges: found by the widening steps and
    # bisected by simulation from the motion that still hunts
    end["v"] = 27.5
    br = VC.follow_by_simulation(None, failed_branch([29.0, 28.0]), 10.0, steps, settings, max_points=60)
    (fold,) = br.folds()
    lo, hi = fold.data["bracket"]
    assert br.status == "ok" and lo <= 27.5 <= hi and hi - lo <= VC.REENTRY_STEP + 1e-9, (br.message, lo, hi)
    assert not [s for s in br.special if s.kind == VC.REENTRY_KIND] and "27.95, 27.75" in fold.message


def test_a_branch_at_noise_level_is_not_ok(monkeypatch):
    # On the general path a start whose multipliers say the attractor a simulation settled on is
    # unstable (a map that does not resolve its linearisation, as the Kelvin–Voigt Y25's 9–35)
    # makes the branch a "warning" even where every step converged: branch_quality runs on it.
    from railhunt.dynamics import continuation as C

    seen = {}
    real = C.continue_branch

    def spy(*a, **kw):
        seen.update(kw)
        return real(*a, **kw)

    monkeypatch.setattr(C, "continue_branch", spy)
    car = VehicleModel(TWO_AXLE)
    br = VC.vehicle_branch(car, from_speed=70.0, to_speed=60.0, max_points=2)
    assert seen["attractor_start"] is True and br.status == "ok", br.message
    pt = br.points[0]
    pt.spectrum = np.array([9.0 + 0j, 0.5])
    doubts = C.branch_quality(br, p0=70.0, direction=-1, p_min=60.0, p_max=70.0, attractor_start=True,
                              stability_tol=0.01)
    assert any("outside the unit circle" in d for d in doubts)


@pytest.mark.slow
def test_continue_command_writes_branch_and_resumes_on_the_y25(tmp_path):
    # The default vehicle by the general chain: the command writes what it computed, says where
    # and why it stopped, and a rerun resumes from the checkpoint with the orbits kept; --symmetric
    # starts afresh (another signature) on the half-period map.
    out = tmp_path / "cont"
    proc = run("continue", "--from-speed", 30, "--to", 25, "--max-points", 3, "--out", out)
    assert proc.returncode in (0, 1), proc.stderr
    assert "map rk4 at 0.14 ms, settled 20 s, corrector tolerance 0.0001" in proc.stdout
    for f in ("branch.nc", "branch.csv", "special_points.csv", "summary.json", "bifurcation.png", "checkpoint.npz"):
        assert (out / f).is_file(), f
    s = json.loads((out / "summary.json").read_text())
    assert s["n_points"] >= 1
    rows = (out / "branch.csv").read_text().splitlines()
    assert rows[0].startswith("speed_m_s,period_s,stable")
    assert "amplitude_bogie1_m" in rows[0]
    proc = run("continue", "--from-speed", 30, "--to", 25, "--max-points", 4, "--out", out)
    assert proc.returncode in (0, 1), proc.stderr
    rows2 = (out / "branch.csv").read_text().splitlines()
    assert rows2[1:len(rows)] == rows[1:]
    assert json.loads((out / "summary.json").read_text())["symmetric_orbits"] is False
    proc = run("continue", "--from-speed", 30, "--to", 25, "--max-points", 2, "--symmetric", "--out", out)
    assert proc.returncode in (0, 1), proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["symmetric_orbits"] is True
    with xr.open_dataset(out / "branch.nc") as ds:
        assert ds.attrs["symmetric_orbits"] == 1
        assert abs(float(ds["period"][0]) - float(rows[1].split(",")[1])) < 1e-4


@pytest.mark.slow
def test_the_default_vehicle_is_followed_through_its_fold(tmp_path):
    # Issue 25, item 5: `railhunt continue --from-speed 30 --to 10` on the default vehicle, with no
    # other flag, follows the branch through its fold within 0.2 m/s of ramp and bisection. The
    # fold is non-smooth (a stick–slip transition): bracketed by simulation to 0.05 m/s.
    import subprocess

    from test_cli_contact import RAILHUNT

    out = tmp_path / "y25"
    proc = subprocess.run([RAILHUNT, "continue", "--from-speed", "30", "--to", "10", "--no-plots", "--out", str(out)],
                          capture_output=True, text=True, timeout=3600)        # 494 s on 2 idle cores
    assert proc.returncode in (0, 1), proc.stderr
    assert "start: " in proc.stdout and "map rk4 at 0.14 ms" in proc.stdout
    rows = (out / "special_points.csv").read_text().splitlines()
    head = rows[0].split(",")
    folds = [dict(zip(head, r.split(","))) for r in rows[1:] if r.split(",")[head.index("kind")] == "fold"]
    lowest = min(float(f[[h for h in head if h.startswith("speed")][0]]) for f in folds)
    assert abs(lowest - Y25_RAMP) < FOLD_TOLERANCE, proc.stdout


def test_a_stable_branch_that_turns_unstable_at_a_corner_is_stopped_for_its_attractor():
    # On a non-smooth map (dry friction) a stable orbit followed by an unstable one at a branch
    # point (a real multiplier through +1, the speed not turning) stops the branch, which is then
    # carried on by simulation from the stable orbit (the Y25 at 27.95 m/s: docs/continuation.md);
    # a torus, or a branch point at a fold, does not stop it.
    from railhunt.dynamics.continuation import Branch, BranchPoint, SpecialPoint

    def pt(v, stable):
        return BranchPoint(v, np.array([v, 0.3]), np.zeros(3), 0.1, 3, 1e-5, 1e3, np.array([0.9]), stable,
                           0 if stable else 1)

    def sp(kind, k):
        return SpecialPoint(kind, k, 27.95, np.zeros(2), False, np.nan)

    watch = VC._AttractorWatch()
    br = Branch(points=[pt(28.0, True), pt(27.96, True), pt(27.94, False)], special=[sp("branch_point", 1)])
    with pytest.raises(VC._LeftAttractor):
        watch(br)
    out = watch.stopped({"dt": 1.4e-4})
    assert out.status == "failed" and "branch point at 27.95" in out.message and out.extra["dt"] == 1.4e-4
    for special in ([sp("torus", 1)], [sp("branch_point", 1), sp("fold", 1)], [sp("branch_point", 0)]):
        VC._AttractorWatch()(Branch(points=br.points, special=special))        # not stopped
    VC._AttractorWatch()(Branch(points=br.points[:2] + [pt(27.94, True)], special=[sp("branch_point", 1)]))
