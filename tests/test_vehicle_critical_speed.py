"""The nonlinear critical speed of a described vehicle (railhunt.studies.vehicle_hunting, issue 25):
the lowest speed at which a cycle is sustained, over every cycle followed down (both bogies, one
bogie alone), and the result's own contradictions in its status."""
import math

import numpy as np
import pytest

from railhunt.errors import RailhuntInputError
from railhunt.studies import vehicle_critical_speeds as VC
from railhunt.studies import vehicle_hunting as H
from railhunt.vehicle.model import VehicleModel

#: Lowest fold of the Cooperrider car's branch of cycles from its Hopf point, by continuation
#: (docs/continuation.md, "The branch from the Hopf point through the fold"; slow test
#: tests/test_vehicle_continuation.py::test_branch_from_the_hopf_point_reaches_the_fold).
COOPERRIDER_FOLD = 52.01


@pytest.fixture(scope="module")
def car():
    return VehicleModel("cooperrider")


@pytest.fixture(scope="module")
def cooperrider(car):
    """What `railhunt critical-speed --vehicle cooperrider` computes (its library call)."""
    return VC.critical_speeds(car, continuation=False, onset=False, second_saddle=False)


def test_cooperrider_lowest_cycle_is_the_rear_bogie_at_the_fold(cooperrider):
    nl = cooperrider.nonlinear
    assert cooperrider.status == "ok", cooperrider.message
    # the lowest cycle is the rear bogie's, whose branch turns at the continuation's fold
    assert abs(nl.critical_speed - COOPERRIDER_FOLD) < 0.5, nl.message
    assert nl.bracket[1] - nl.bracket[0] <= VC.NONLINEAR_TOL
    assert set(nl.bodies) == {"wheelset3", "frame2"}
    assert nl.lowest_cycle.verdict == "cycle" and nl.lowest_cycle.oscillation > H.HUNTING_THRESHOLD
    # the cycle of both bogies (the one the descent from above the linear critical speed is on)
    # ends higher: following only that one gave 55 m/s (issue 25)
    both = [b for b in nl.branches if set(b.bodies) == {"wheelset1", "frame1", "wheelset3", "frame2"}
            and b.joins is None]
    assert both and min(b.bracket[0] for b in both) > nl.bracket[1] + 1.0
    assert nl.branches[0].bodies == both[0].bodies
    s = cooperrider.summary()
    assert s["status"] == "ok" and s["nonlinear_critical_speed_m_s"] == pytest.approx(nl.critical_speed)
    # the critical mode is the rear bogie's (frame 2 moves most; the participation names wheelset 4)
    assert s["linear_critical_mode_body"] in {"frame2", "wheelset3", "wheelset4"}
    assert s["linear_critical_speed_m_s"] > s["nonlinear_critical_speed_m_s"]
    assert len(s["branches"]) == len(nl.branches)
    ds = nl.to_xarray()
    assert set(ds["branch_bodies"].values) >= {"wheelset3+frame2", "wheelset1+frame1+wheelset3+frame2"}
    assert float(ds["branch_cycle"][nl.lowest]) == nl.bracket[1]


def test_each_bisection_trial_of_the_lowest_branch_starts_on_a_cycle(cooperrider):
    # every run on a branch starts from the state of a sustained run of that branch above it; the
    # lowest cycle is settled and the highest speed without it comes to rest
    b = cooperrider.nonlinear.branches[cooperrider.nonlinear.lowest]
    assert b.end == "rest"
    below = [tr for tr in b.trials if tr.speed <= b.bracket[0] + 1e-9]
    assert below and all(not tr.sustained for tr in below)
    assert abs(b.lowest.ratio - 1.0) <= H.SETTLED_TOL


@pytest.fixture(scope="module")
def both_bogies(car):
    """The cycle of both bogies alone, followed down from 70 m/s (no perturbed starts)."""
    return H.nonlinear_critical_speed(car, 70.0, 50.0, tol=1.0, probes=False)


def test_a_short_run_is_flagged(car, both_bogies):
    assert both_bogies.status == "ok" and not both_bogies.checks, both_bogies.message
    short = H.nonlinear_critical_speed(car, 70.0, 50.0, tol=1.0, probes=False, duration=3.0, window=2.0)
    assert short.status == "warning"
    assert any("too short" in c for c in short.checks), short.checks
    assert "too short" in short.message


def test_above_the_linear_critical_speed_is_flagged(both_bogies):
    assert not H.result_checks(both_bogies, 109.0)
    # a constructed linear critical speed below the end of the cycle: above it the equilibrium
    # would be unstable, so the vehicle could not come to rest where the search found rest
    checks = H.result_checks(both_bogies, 40.0)
    assert len(checks) == 1 and "above the linear one" in checks[0]


def test_a_collapsing_cycle_is_continued_until_it_is_decided(car, both_bogies):
    # just below the end of the cycle of both bogies a run from the cycle above is still
    # collapsing after 6 s; continued, it comes to rest; not continued, it is unsettled
    b = both_bogies.branches[0]
    lo, hi = b.bracket
    start = b.lowest.state
    names = both_bogies.names
    cut = H.cycle_trial(car, lo, names, x0=start, duration=6.0, max_duration=6.0)
    assert cut.verdict == "unsettled" and cut.ratio < 1.0 - H.SETTLED_TOL, cut
    assert cut.sustained
    full = H.cycle_trial(car, lo, names, x0=start, duration=6.0)
    assert full.verdict == "rest" and full.duration > 6.0, full
    # the same unsettled run as the lowest cycle of a result: its status says it is decaying
    res = H.NonlinearCriticalSpeed(car.name, "ok", "", 0.5 * (lo + hi), (lo - 1.0, lo),
                                   [H.CycleBranch(0, "constructed", [cut], (lo - 1.0, lo), "rest", (), cut)],
                                   names, lowest=0, settings=dict(both_bogies.settings))
    checks = H.result_checks(res)
    assert len(checks) == 1 and "still decaying" in checks[0], checks


def test_a_cycle_below_the_hunting_threshold_is_flagged(both_bogies):
    # a search with a lower threshold than HUNTING_THRESHOLD whose lowest "cycle" moves less than
    # HUNTING_THRESHOLD (constructed from the real lowest cycle, scaled down)
    real = both_bogies.lowest_cycle
    small = H.CycleTrial(real.speed, "cycle", 0.5 * H.HUNTING_THRESHOLD * real.amplitudes / real.oscillation,
                         0.5 * H.HUNTING_THRESHOLD, real.ratio, real.frequency, real.duration, real.state)
    settings = dict(both_bogies.settings, threshold_m=0.1 * H.HUNTING_THRESHOLD)
    res = H.NonlinearCriticalSpeed("constructed", "ok", "", real.speed - 0.1, (real.speed - 0.2, real.speed),
                                   [H.CycleBranch(0, "constructed", [small], (real.speed - 0.2, real.speed), "rest",
                                                  (), small)], both_bogies.names, lowest=0, settings=settings)
    checks = H.result_checks(res)
    assert len(checks) == 1 and "less than the hunting threshold" in checks[0], checks
    assert not H.result_checks(both_bogies)


def test_bad_search_input_is_one_line(car):
    with pytest.raises(RailhuntInputError, match="v_stop must be below"):
        H.nonlinear_critical_speed(car, 50.0, 60.0)
    with pytest.raises(RailhuntInputError, match="window must be positive"):
        H.nonlinear_critical_speed(car, 60.0, 50.0, window=0.0)


def test_perturbed_starts_cover_each_bogie(car):
    starts = H.perturbed_starts(car)
    assert set(starts) == {"every wheelset", "frame1 only", "frame2 only", "bogies opposite"}
    assert starts["frame2 only"] == {"wheelset3_y": 5e-3, "wheelset4_y": 5e-3}
    assert starts["bogies opposite"]["wheelset1_y"] == -starts["bogies opposite"]["wheelset4_y"]
    assert set(H.perturbed_starts(VehicleModel("wickens_wheelset"))) == {"every wheelset"}
    assert math.isclose(sum(starts["every wheelset"].values()), 4 * 5e-3)
    assert np.all([n.endswith("_y") for s in starts.values() for n in s])


@pytest.mark.slow
def test_the_continuation_fold_from_the_lowest_cycle_agrees(car, cooperrider):
    # the project's continuation from the lowest cycle found (60 orbits, about 100 s of CPU):
    # the branch turns at folds within FOLD_TOL of the nonlinear critical speed
    from railhunt.studies.vehicle_continuation import fold_below_cycle

    nl = cooperrider.nonlinear
    fold = fold_below_cycle(car, nl.branches[nl.lowest], below=nl.bracket[0] - 5.0)
    assert fold.status == "ok", fold.message
    assert abs(fold.fold_speed - nl.critical_speed) <= nl.uncertainty + VC.FOLD_TOL
    assert abs(fold.fold_speed - COOPERRIDER_FOLD) < 0.5


# -- the onset of hunting of a given start, for any vehicle (railhunt.studies.vehicle_onset) ---------

TWO_AXLE = __import__("pathlib").Path(__file__).resolve().parent / "data" / "vehicles" / "two_axle.toml"


@pytest.fixture(scope="module")
def two_axle():
    return VehicleModel(TWO_AXLE)


def test_the_onset_is_bracketed_by_a_run_at_rest_and_a_hunting_one(two_axle):
    # the user-written two-axle wagon: its linear critical speed is 62.07 m/s, so a 5 mm start
    # comes to rest at 58 m/s and hunts at 66 m/s (the centred motion is unstable there)
    from railhunt.studies.vehicle_onset import hunting_onset

    r = hunting_onset(two_axle, 58.0, 66.0, step=4.0, tol=1.0, duration=15.0)
    lo, hi = r.bracket
    assert r.status in ("ok", "warning") and hi - lo <= 1.0 and r.speed == pytest.approx(0.5 * (lo + hi))
    by_speed = {tr.speed: tr for tr in r.trials}
    assert by_speed[lo].verdict == "rest" and by_speed[hi].sustained
    assert all(not tr.sustained for tr in r.trials if tr.speed < lo)
    assert all(tr.sustained for tr in r.trials if tr.speed > hi)
    assert 58.0 < r.speed < 66.0
    ds = r.to_xarray()
    assert ds.attrs["hunting_onset_m_s"] == r.speed and ds["oscillation"].attrs["units"] == "m"
    r.plot()


def test_an_onset_not_in_the_range_fails_and_says_why(two_axle):
    from railhunt.studies.vehicle_onset import hunting_onset

    r = hunting_onset(two_axle, 40.0, 44.0, step=4.0, duration=5.0)
    assert r.status == "failed" and "comes to rest at every speed" in r.message and math.isnan(r.speed)
    with pytest.raises(RailhuntInputError, match="v_lo < v_hi"):
        hunting_onset(two_axle, 50.0, 40.0)


@pytest.mark.slow
def test_the_y25_on_the_general_chain_gives_the_y25_numbers():
    # `railhunt critical-speed` (the one chain, here on the built-in Y25: rk4_split at the automatic,
    # checked step) against the Y25's own former chain (ramp and bisection, docs/readme_numbers.json
    # before the chains were joined: linear 39.69 m/s; nonlinear 17.16 +- 0.04 m/s, its bisection
    # bracket 17.129-17.192 m/s; onset of the 5 mm start 26.09 +- 0.05 m/s; second saddle node
    # 52.82 +- 0.16 m/s) and the continuation's non-smooth fold (docs/one-chain.md: a stable orbit at
    # 17.1566 m/s, rest at 17.1066 m/s). Measured (2 cores, loaded): 39.69; 17.18 +- 0.04
    # (17.14-17.22); 26.11 +- 0.03; 52.70 +- 0.05 m/s; 111 s.
    from railhunt.vehicle.wagon import WagonModel

    res = VC.critical_speeds(WagonModel())
    assert res.status == "ok", res.message
    assert res.linear.critical_speed == pytest.approx(39.69, abs=0.01)
    lo, hi = res.nonlinear.bracket
    assert hi - lo <= VC.NONLINEAR_TOL and res.nonlinear.uncertainty <= 0.04
    assert lo <= 17.192 and hi >= 17.129, res.message          # overlaps the former chain's bracket
    assert lo <= 17.1566 and hi >= 17.1066, res.message        # and the continuation's fold bracket
    olo, ohi = res.onset.bracket
    assert olo <= 26.09 + 0.05 and ohi >= 26.09 - 0.05, res.onset.message
    up = res.upper
    assert up.status == "ok" and abs(up.speed - 52.82) <= up.uncertainty + 0.16, up.message


@pytest.mark.slow
def test_critical_speed_of_the_cooperrider_car_agrees_with_its_continuation(capsys, tmp_path):
    # issue 25, item 4: `railhunt critical-speed --vehicle cooperrider --continuation`, the command of
    # every vehicle: its nonlinear critical speed and the fold of the branch continued from its lowest
    # cycle within 0.5 m/s of each other (FOLD_TOL) and of the fold from the Hopf point (52.01 m/s).
    # Measured (2 cores, loaded; 383 s): nonlinear 52.15 +- 0.04 m/s, continuation fold 52.41 m/s (from
    # the cycle at 53.21 m/s: Newton does not converge at 52.19 m/s, next to the cycle's end)
    import json

    from test_cli_wagon import cli

    code, out, err = cli(capsys, "critical-speed", "--vehicle", "cooperrider", "--continuation", "--out", tmp_path)
    assert code in (0, None), err
    s = json.loads((tmp_path / "critical_speed.json").read_text())
    assert s["status"] == "ok", s["message"]
    assert s["continuation_status"] == "ok", s["continuation_message"]
    v, fold = s["nonlinear_critical_speed_m_s"], s["continuation_fold_m_s"]
    assert abs(v - fold) <= VC.FOLD_TOL and abs(v - COOPERRIDER_FOLD) < 0.5 and abs(fold - COOPERRIDER_FOLD) < 0.5
    assert s["nonlinear_bodies"] == ["wheelset3", "frame2"]
    assert "continuation from the lowest cycle" in out


# -- the second saddle node for any vehicle (railhunt.studies.vehicle_saddle) ------------------------

def test_the_flange_is_met_between_the_y25_flange_onset_and_its_flange_contact():
    # S1002 on UIC60: the contact angle passes 10° between the Y25's own flange onset (a flange point
    # within its Hertz approach, formulations.flange_contact_onset) and full flange contact (half the
    # table's largest angle, step.flange_offset)
    from railhunt.studies import step as S
    from railhunt.studies.formulations import flange_contact_onset
    from railhunt.studies.vehicle_saddle import flange_reach
    from railhunt.vehicle.wagon import WagonModel

    y25 = WagonModel()
    assert flange_contact_onset(y25) <= flange_reach(y25) < S.flange_offset(y25, 0)


def test_a_small_cycle_below_the_flange_up_to_v_max_is_no_jump(two_axle):
    from railhunt.studies.vehicle_saddle import second_saddle_node

    lin = 62.07       # the two-axle wagon's linear critical speed (measured, critical-speed --quick)
    r = second_saddle_node(two_axle, lin, v_max=lin + 2.0, step=0.5, duration=5.0, settle=10.0)
    speeds = [v for v, _ in r.walk]
    assert r.status == "none" and "stays below the flange" in r.message, r.message
    assert speeds == pytest.approx(np.arange(lin + 1.0, lin + 2.0 + 1e-9, 0.5))
    assert all(0.0 < y < 4.85e-3 for _, y in r.walk)
    assert r.to_xarray().attrs["saddle_node_upper_status"] == "none"
    # below v_max + 1 there is nothing to search
    assert second_saddle_node(two_axle, lin, v_max=lin + 0.5).status == "none"


@pytest.mark.slow
def test_the_y25_second_saddle_node_on_the_general_chain():
    # against the Y25 chain's 52.82 +- 0.16 m/s (railhunt critical-speed, README); measured on the
    # general one: 52.70 +- 0.05 m/s (walk up jumped at 53.69 m/s; 237 s on 2 loaded cores)
    from railhunt.studies.vehicle_saddle import second_saddle_node
    from railhunt.vehicle.wagon import WagonModel

    r = second_saddle_node(WagonModel(), 39.69)
    assert r.status == "ok", r.message
    assert r.bracket[0] <= 52.82 + 0.16 and r.bracket[1] >= 52.82 - 0.16, r.message


# -- the one chain's plumbing (railhunt critical-speed on every vehicle) -----------------------------

def test_critical_speeds_announce_each_stage_and_pass_dt_and_tol(monkeypatch):
    """``make run``'s progress: :func:`VC.critical_speeds` calls ``stage(name, k, n)`` as each stage
    asked for begins, in the order of CRITICAL_SPEED_STAGES, runs each study after its stage was
    announced, records its wall time under the same name, and hands ``dt`` to every study and the
    bisection tolerance NONLINEAR_TOL to the nonlinear search (the studies are stubbed: only the
    plumbing is under test; the studies themselves are tested above and below)."""
    import railhunt.studies.vehicle_continuation as C
    import railhunt.studies.vehicle_onset as O
    import railhunt.studies.vehicle_saddle as U

    seen, ran, dts = [], [], {}
    lin = type("Lin", (), {"critical_speed": 40.0, "frequency_hz": 3.0, "dominant_body": "bogie2",
                           "dominant_state": "wheelset3_y", "status": "ok", "message": "ok"})()
    branch = H.CycleBranch(0, "stub", [], (17.1, 17.2), "rest", ("wheelset1",), None)
    nl = H.NonlinearCriticalSpeed("stub", "ok", "ok", 17.15, (17.1, 17.2), [branch], ["wheelset1_y"], lowest=0,
                                  uncertainty=0.05)

    def stub(name, value):
        def f(*a, dt="unset", tol=None, **kw):
            ran.append((name, len(seen)))
            dts[name] = dt
            if name == "nonlinear critical speed":
                dts["tol"] = tol
            return value
        return f

    class Onset:
        speed, uncertainty, status, message, bracket, trials, start = 26.1, 0.05, "ok", "ok", (26.0, 26.2), [], "5 mm"

        def summary(self):
            return O.HuntingOnset.summary(self)

    class Upper:
        speed, uncertainty, jump_speed, status, message = 52.8, 0.1, 53.0, "ok", "ok"
        n_runs, simulated_s = 3, 60.0

        def summary(self):
            return U.SecondSaddleNode.summary(self)

    fold = C.FoldCheck("ok", "ok", fold_speed=17.13)
    monkeypatch.setattr(VC, "linear_stability", stub("linear stability", lin))
    monkeypatch.setattr(VC, "nonlinear_critical_speed", stub("nonlinear critical speed", nl))
    monkeypatch.setattr(C, "fold_below_cycle", stub("continuation", fold))
    monkeypatch.setattr(O, "hunting_onset", stub("onset", Onset()))
    monkeypatch.setattr(U, "second_saddle_node", stub("second saddle node", Upper()))
    model = type("M", (), {"name": "stub"})()
    res = VC.critical_speeds(model, continuation=True, dt=2.5e-4, threads=1, stage=lambda name, k, n: seen.append((name, k, n)))
    names = list(VC.CRITICAL_SPEED_STAGES)
    assert seen == [(name, k, len(names)) for k, name in enumerate(names)]
    assert ran == [(name, k + 1) for k, name in enumerate(names)]
    assert list(res.stage_wall_s) == names
    assert dts.pop("tol") == VC.NONLINEAR_TOL and VC.NONLINEAR_TOL / 2 <= 0.04
    assert {k: v for k, v in dts.items() if k != "linear stability" and k != "continuation"} == {
        "nonlinear critical speed": 2.5e-4, "onset": 2.5e-4, "second saddle node": 2.5e-4}
    full = res.summary()
    assert res.status == "ok", res.message
    # without the optional studies: the stages not asked for are not announced, and the summary has the
    # same keys, the missing results None with status "not computed" and why
    seen.clear()
    bare = VC.critical_speeds(model, quick=True, onset=False, second_saddle=False,
                              stage=lambda name, k, n: seen.append((name, k, n)))
    assert seen == [("linear stability", 0, 2), ("nonlinear critical speed", 1, 2)]
    assert dts["tol"] == VC.NONLINEAR_TOL_QUICK
    s = bare.summary()
    assert set(s) == set(full)
    assert s["hunting_onset_m_s"] is None and s["hunting_onset_status"] == "not computed"
    assert s["saddle_node_upper_m_s"] is None and s["saddle_node_upper_status"] == "not computed"
    assert s["continuation_fold_m_s"] is None and "--continuation" in s["continuation_message"]
    assert full["continuation_fold_m_s"] == 17.13 and full["hunting_onset_m_s"] == 26.1


def test_a_contradiction_reaches_the_status_of_the_critical_speeds(monkeypatch):
    # the nonlinear search's own checks (nonlinear above linear, below the threshold, runs too short)
    # make the whole result a warning that names them
    lin = type("Lin", (), {"critical_speed": 60.0, "frequency_hz": 3.0, "dominant_body": "wheelset1",
                           "dominant_state": "wheelset1_y", "status": "ok", "message": "ok"})()
    branch = H.CycleBranch(0, "stub", [], (62.9, 63.1), "rest", ("wheelset1",), None)
    why = "the nonlinear critical speed 63.00 m/s lies above the linear one 60.00 m/s"
    nl = H.NonlinearCriticalSpeed("stub", "warning", "warning: …", 63.0, (62.9, 63.1), [branch], ["wheelset1_y"],
                                  lowest=0, uncertainty=0.1, checks=[why])
    monkeypatch.setattr(VC, "linear_stability", lambda *a, **kw: lin)
    monkeypatch.setattr(VC, "nonlinear_critical_speed", lambda *a, **kw: nl)
    res = VC.critical_speeds(type("M", (), {"name": "stub"})(), onset=False, second_saddle=False)
    assert res.status == "warning" and why in res.message
    s = res.summary()
    assert s["status"] == "warning" and s["nonlinear_checks"] == [why] and why in s["message"]


def test_the_second_saddle_node_in_a_thread_gives_the_serial_answer(two_axle):
    """threads=2 runs the second saddle node beside the other stages on a copy of the model; every
    number and message is the serial run's (two models, one kernel: no scratch is shared)."""
    serial = VC.critical_speeds(two_axle, quick=True, threads=1).summary()
    threaded = VC.critical_speeds(two_axle, quick=True, threads=2).summary()
    assert serial["concurrent_stages"] == [] and threaded["concurrent_stages"] == ["second saddle node"]
    assert np.isfinite(threaded["saddle_node_upper_m_s"])
    timing = ("wall_s", "stage_wall_s", "concurrent_stages")
    assert {k: v for k, v in serial.items() if k not in timing} == {k: v for k, v in threaded.items() if k not in timing}
    twin = two_axle.thread_copy()
    assert twin.assembly is two_axle.assembly
    assert all(getattr(twin, a) is not getattr(two_axle, a) for a in ("p", "aux", "work", "ref", "track"))


def test_a_stage_that_raises_stops_the_second_saddle_node_in_its_thread(monkeypatch, two_axle):
    """Ctrl-C in the nonlinear stage: the second saddle node, running beside it, stops at its next
    run instead of keeping the process alive until it ends (the studies are stubbed)."""
    import threading
    import time as _time

    import railhunt.studies.vehicle_saddle as U

    lin = type("Lin", (), {"critical_speed": 40.0, "frequency_hz": 3.0, "dominant_body": "bogie1",
                           "dominant_state": "wheelset1_y", "status": "ok", "message": "ok"})()
    runs, ended = [], threading.Event()

    def endless_saddle(model, v, *, progress=None, **kw):       # one "run" every 10 ms, for ever
        try:
            while True:
                progress(f"second saddle node: run {len(runs)}")
                runs.append(1)
                _time.sleep(0.01)
        finally:
            ended.set()

    def interrupted(*a, **kw):
        while len(runs) < 3:
            _time.sleep(0.01)
        raise KeyboardInterrupt

    monkeypatch.setattr(VC, "linear_stability", lambda *a, **kw: lin)
    monkeypatch.setattr(VC, "nonlinear_critical_speed", interrupted)
    monkeypatch.setattr(U, "second_saddle_node", endless_saddle)
    with pytest.raises(KeyboardInterrupt):
        VC.critical_speeds(two_axle, threads=2)
    assert ended.wait(1.0) and len(runs) >= 3
