"""railhunt.studies.vehicle_saddle.second_saddle_node on the Y25: the second saddle node (the jump
from the small cycle to the large one).

On the corrected Y25 the perturbed wagon (5 mm) is at rest up to 25 m/s and on the flange cycle
(6.3 mm) from 26 m/s: there is no small cycle in a sweep to jump from. The large cycle is the
flange cycle (seed §4.1: wheelsets at about 6 mm), and the small cycle is searched where it is
born, at the linear critical speed, and walked up until a wheelset reaches its flange.
"""
import math

import numpy as np
import pytest

from railhunt.studies import vehicle_saddle as U
from railhunt.vehicle.wagon import WagonModel


@pytest.fixture(scope="module")
def model():
    return WagonModel()


class _Run:
    """What the study reads of a VehicleRun: at rest, on the flange (6 mm after the first sample) from
    ``flange`` [m/s], or stopped (a wheel unloaded, a derailment) from ``stop`` [m/s]."""

    def __init__(self, model, speed, duration, flange=math.inf, stop=math.inf):
        self.t = np.linspace(0.0, duration, 11)
        self.states = np.zeros((self.t.size, model.n_state))
        self.status, self.message = ("stopped", "stopped: wheelset1 beyond its table") if speed >= stop else ("ok", "ok")
        if speed >= flange:
            for w in model.description.wheelsets:
                self.states[1:, model.index(f"{w.name}_y")] = 6e-3


def _stub(monkeypatch, **where):
    speeds = []

    def run(m, speed, duration, **kw):
        speeds.append(float(speed))
        return _Run(m, speed, duration, **where)

    monkeypatch.setattr(U, "run", run)
    return speeds


def test_the_flange_of_the_y25_is_its_large_cycle(model):
    # the walk's jump is a wheelset reaching its flange: S1002 on UIC60 from 4.85 mm (a 10° contact
    # angle), below the 6.1–6.3 mm of the Y25's large cycle and above its 0.15–0.2 mm small one
    assert 4.5e-3 < U.flange_reach(model) < 6.1e-3


def test_a_stopped_run_is_on_the_large_cycle(model, monkeypatch):
    # the rigid formulation unloads a wheel at the flange and stops: that run reached the flange,
    # the walk's jump is there, and escape runs that stop have escaped
    speeds = _stub(monkeypatch, stop=42.0)
    r = U.second_saddle_node(model, 40.0, v_max=44.0, duration=1.0, settle=1.0, escape_duration=2.0, tol=0.1)
    assert r.jump_speed == 42.0 and r.walk[-1] == (42.0, math.inf)
    assert r.status == "ok" and 41.0 < r.bracket[0] < r.bracket[1] <= 42.0, r.message
    assert max(speeds) == 42.0         # no run above the jump


def test_no_small_cycle_when_the_centred_run_is_stable(model, monkeypatch):
    # no Hopf point below v_max: no second saddle node to search; an honest "none", no run
    speeds = _stub(monkeypatch)
    r = U.second_saddle_node(model, 50.0, v_max=50.5)
    assert r.status == "none" and math.isnan(r.speed) and "stable up to 50.5" in r.message
    r = U.second_saddle_node(model, math.nan)
    assert r.status == "none" and math.isnan(r.speed) and "no linear critical speed" in r.message
    ds = r.to_xarray()
    assert ds.attrs["saddle_node_upper_status"] == "none" and ds.sizes["walk_speed"] == 0
    assert speeds == []


def test_a_small_start_on_the_flange_at_once_is_no_small_cycle(model, monkeypatch):
    # a subcritical Hopf point: the small start just above the linear critical speed goes to the flange
    _stub(monkeypatch, flange=0.0)
    r = U.second_saddle_node(model, 40.0, settle=1.0)
    assert r.status == "none" and "at once" in r.message and len(r.walk) == 1


def test_a_small_cycle_below_the_flange_up_to_v_max_is_no_jump(model, monkeypatch):
    speeds = _stub(monkeypatch)
    r = U.second_saddle_node(model, 40.0, v_max=43.0, duration=1.0, settle=1.0)
    assert r.status == "none" and "stays below the flange" in r.message and math.isnan(r.jump_speed)
    assert speeds == pytest.approx(np.arange(41.0, 43.0 + 1e-9, 0.5))


@pytest.mark.slow
def test_the_small_cycle_of_the_corrected_wagon_ends_above_the_linear_critical_speed(model):
    # The default wagon: the small (0.15–0.18 mm) cycle born at the linear critical speed ends (a
    # torus bifurcation by continuation, docs/continuation.md; read here as a fold), found from the
    # escape times of runs started on it (docs/one-chain.md: 52.70 ± 0.05 m/s, the walk up jumps at
    # 53.69 m/s; 237 s on 2 loaded cores).
    from railhunt.studies.vehicle_hunting import linear_stability

    lin = linear_stability(model, 10.0, 60.0, n_grid=15)
    res = U.second_saddle_node(model, lin.critical_speed)
    assert res.status == "ok", res.message
    # the fold lies above where the cycle is born and below where the walk (which lags it) jumped
    assert lin.critical_speed + 1.0 < res.speed - res.uncertainty < res.speed + res.uncertainty <= res.jump_speed
    # the walk is on the tread before the fold and on the flange at its jump
    onset = U.flange_reach(model)
    assert all(y < 0.5e-3 for v, y in res.walk if v < res.speed) and res.walk[-1][1] >= onset
    # every run that escaped to the flange did so above the fold
    assert len(res.escapes) >= 3 and min(res.escapes) > res.speed - res.uncertainty


def _onset(model, speed, y):
    """An onset study whose start rests at ``speed`` − 0.1 and hunts at ``speed`` with every wheelset's
    max |y| = ``y`` [m] (its end state moved as much)."""
    from railhunt.studies.vehicle_hunting import CycleTrial, leading_bodies
    from railhunt.studies.vehicle_onset import HuntingOnset

    x = model.static_equilibrium(speed=speed)
    for w in model.description.wheelsets:
        x[model.index(f"{w.name}_y")] = y
    names = leading_bodies(model)
    hunts = CycleTrial(speed, "cycle", np.full(len(names), y), y, 1.0, 3.0, 25.0, x)
    rests = CycleTrial(speed - 0.1, "rest", np.zeros(len(names)), 0.0, 0.5, math.nan, 25.0, x)
    return HuntingOnset(model.name, speed - 0.05, 0.05, (speed - 0.1, speed), [rests, hunts], "5 mm")


def test_a_start_that_hunts_below_the_flange_is_walked_up_from_its_small_cycle(model, monkeypatch):
    """The seed's picture (§4.1): the 5 mm start hunts on a small cycle from 20.9 m/s and jumps to the
    large one at 24.1 m/s. Where the onset's start hunts below the flange, the jump is searched from
    that cycle (walked up from the onset, not from the linear critical speed); where it reaches the
    flange at once (the corrected Y25 from 26 m/s), there is no small cycle to start from."""
    assert U.small_cycle_start(model, _onset(model, 26.0, 6.3e-3)) is None
    start = U.small_cycle_start(model, _onset(model, 21.0, 0.5e-3))
    assert start is not None and start[0] == 21.0 and "5 mm" in start[2]
    speeds = _stub(monkeypatch, flange=24.0)
    r = U.second_saddle_node(model, 39.69, start=start, duration=1.0, escape_duration=2.0, tol=0.1)
    assert speeds[0] == 21.5 and r.walk[0] == (21.0, pytest.approx(0.5e-3)) and r.jump_speed == 24.0
    assert r.status == "ok" and 23.5 < r.bracket[0] < r.bracket[1] <= 24.0, r.message
    assert "hunts on at 21.00 m/s" in r.message


def test_critical_speeds_fall_back_on_the_onset_s_small_cycle(model, monkeypatch):
    """Where the cycle born at the linear critical speed gives no jump (here it reaches the flange at
    once: the seed's picture, whose small cycle from 20.9 m/s jumps at 24.1 m/s, below the Hopf
    point) and the onset's start hunts below the flange, critical_speeds reports that cycle's jump,
    and says what the Hopf point's gave (the linear and nonlinear searches and the onset are stubbed;
    the second saddle node is the function above on stubbed runs)."""
    from railhunt.studies import vehicle_critical_speeds as VC
    from railhunt.studies import vehicle_hunting as H
    from railhunt.studies import vehicle_onset as O

    lin = type("Lin", (), {"critical_speed": 30.0, "frequency_hz": 3.0, "dominant_body": "bogie2",
                           "dominant_state": "wheelset3_y", "status": "ok", "message": "ok"})()
    nl = H.NonlinearCriticalSpeed(model.name, "ok", "ok", 17.15, (17.1, 17.2), [], [], uncertainty=0.05)
    monkeypatch.setattr(VC, "linear_stability", lambda *a, **kw: lin)
    monkeypatch.setattr(VC, "nonlinear_critical_speed", lambda *a, **kw: nl)
    monkeypatch.setattr(O, "hunting_onset", lambda *a, **kw: _onset(model, 21.0, 0.5e-3))
    # on the flange from 24 m/s; the Hopf point's small start at 31 m/s is there at once
    _stub(monkeypatch, flange=24.0)
    res = VC.critical_speeds(model, quick=True, threads=1)
    assert res.upper.status == "ok" and res.upper.jump_speed == 24.0 and res.upper.walk[0][0] == 21.0
    assert "the cycle born at the linear critical speed: none" in res.upper.message and "at once" in res.upper.message
    assert res.summary()["saddle_node_upper_m_s"] == pytest.approx(res.upper.speed) and 23.5 < res.upper.speed <= 24.0
