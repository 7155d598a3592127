"""The one run and the one sweep of every vehicle (issue 25, items 1-3): ``simulate_vehicle`` in
chunks with checkpoints (railhunt.studies.chunked_run) and ``speed_sweep.limit_cycles`` on Dask's
machinery, tested on the two-axle wagon of tests/data/vehicles/two_axle.toml (written from
docs/vehicles.md alone) and on the Y25."""
from pathlib import Path

import numpy as np
import pytest

from railhunt.errors import RailhuntInputError
from railhunt.studies import chunked_run as C
from railhunt.studies import speed_sweep as SW
from railhunt.studies.simulate import simulate_vehicle
from railhunt.vehicle.model import VehicleModel

TWO_AXLE = Path(__file__).resolve().parent / "data" / "vehicles" / "two_axle.toml"
FINE = 5e-5           # the reference step [s] (the seed's)


@pytest.fixture(scope="module")
def wagon():
    return VehicleModel(TWO_AXLE)


@pytest.mark.parametrize("speed", [
    40.0,               # issue 25's case: from the 5 mm start, on the treads
    100.0,              # into hunting against the flanges
])
def test_the_commands_automatic_step_matches_a_fine_step(wagon, speed):
    """Issue 25 item 3 on the run `railhunt simulate` makes: at the automatic step, the largest
    lateral excursion of every body over the whole run (transients included) is within 2 % of a
    5e-5 s run (relative to 0.1 mm at least: a body that hardly moves)."""
    r = simulate_vehicle(wagon, speed, 2.0)
    ref = simulate_vehicle(wagon, speed, 2.0, dt=FINE)
    assert r.success and ref.status == "ok", r.message     # "warning" where the end check is not met
    assert r.step.rule == "automatic" and r.step.shown and r.dt > FINE, r.step.note()
    for b in r.bodies:
        a, f = np.max(np.abs(r.lateral(b))), np.max(np.abs(ref.lateral(b)))
        assert abs(a - f) / max(f, 1e-4) < 0.02, (b, r.dt, a, f)


def test_an_interrupted_run_resumes_to_the_same_states(wagon, tmp_path):
    """A Ctrl-C between chunks leaves the checkpoint; the run started again resumes from it, keeps
    the step chosen before, and ends with the states of the run made without the interruption."""
    ckpt = tmp_path / "checkpoint.npz"

    def interrupt(t, duration):
        if t >= 1.0:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        simulate_vehicle(wagon, 30.0, 3.0, checkpoint=ckpt, progress=interrupt)
    assert C.checkpoint_time(ckpt) == pytest.approx(1.5)         # the 0.5 s check, then one 1 s chunk
    again = simulate_vehicle(wagon, 30.0, 3.0, checkpoint=ckpt, resume="require")
    whole = simulate_vehicle(wagon, 30.0, 3.0)
    assert again.resumed_from == pytest.approx(1.5) and again.dt == whole.dt and again.step.shown
    np.testing.assert_array_equal(again.states, whole.states)
    # a checkpoint of another run is not resumed
    with pytest.raises(RailhuntInputError, match="cannot resume"):
        simulate_vehicle(wagon, 31.0, 3.0, checkpoint=ckpt, resume="require")


def test_methods_of_the_run(wagon):
    """rk4 on a vehicle without dry friction is the automatic scheme; dopri5 takes no step; a
    given step that is not a whole fraction of the output interval is refused."""
    assert C.scheme(wagon, "auto") == C.scheme(wagon, "rk4") == "rk4"
    r = simulate_vehicle(wagon, 40.0, 0.2, method="dopri5", rtol=1e-6)
    assert r.method == "dopri5" and r.step is None and r.status == "ok"
    with pytest.raises(RailhuntInputError, match="whole number"):
        simulate_vehicle(wagon, 40.0, 0.2, dt=3e-4)
    with pytest.raises(RailhuntInputError, match="dopri5"):
        simulate_vehicle(wagon, 40.0, 0.2, method="dopri5", dt=1e-4)


def test_the_y25s_rk4_needs_a_step():
    from railhunt.vehicle.wagon import WagonModel

    y25 = WagonModel()
    assert C.scheme(y25, "auto") == "rk4_split" and C.scheme(y25, "rk4") == "rk4"
    with pytest.raises(RailhuntInputError, match="dry friction"):
        simulate_vehicle(y25, 25.0, 0.1, method="rk4")


def test_a_worker_builds_the_same_vehicle(wagon):
    """The recipe a sweep sends its workers rebuilds the vehicle the sweep was given: a described one
    with a changed parameter, and the Y25 with one."""
    from railhunt.vehicle.parameters import load_parameters
    from railhunt.vehicle.wagon import WagonModel

    mine = VehicleModel(TWO_AXLE, parameters={"k_lateral": 6e5})
    for model in (wagon, mine, WagonModel(load_parameters().replace(**{"primary.impact_stiffness": 2e8}))):
        SW.model_from_recipe.cache_clear()
        assert SW.model_from_recipe(SW.model_recipe(model)).digest() == model.digest()
    assert mine.digest() != wagon.digest()


def test_the_sweep_of_a_described_vehicle(wagon, tmp_path):
    """Every speed is the command's run reduced: the oscillation and offset of every body over the
    last 5 s equal those of simulate_vehicle at that speed; the runs are saved, and the same sweep
    again loads them all."""
    speeds = [30.0, 60.0]
    res = SW.limit_cycles(wagon, speeds, duration=6.0, out_dir=tmp_path / "runs", scheduler="serial")
    assert res.status == "ok" and sorted(res.recomputed) == speeds
    assert res.bodies == ["wheelset1", "wheelset2", "carbody"] and res.wheelsets == ["wheelset1", "wheelset2"]
    for k, v in enumerate(speeds):
        r = simulate_vehicle(wagon, v, 6.0)
        for b in res.bodies:
            assert res.oscillation(b)[k] == r.oscillation_amplitudes(5.0)[b]
            assert res.offset(b)[k] == r.offsets(5.0)[b]
        assert float(res.dataset["dt"][k]) == r.dt and int(res.dataset["dt_shown"][k]) == int(r.step.shown)
    ds = res.to_xarray()
    for v in ("amplitude", "oscillation", "offset", "frequency_hz", "y_over_q_2m_max", "track_shifting_force_2m_max",
              "carbody_acceleration_max", "nadal_limit", "prudhomme_limit", "maxima", "status", "hunting_kind"):
        assert v in ds, v
    again = SW.limit_cycles(wagon, speeds, duration=6.0, out_dir=tmp_path / "runs", scheduler="serial")
    assert again.recomputed == []
    np.testing.assert_array_equal(again.dataset["oscillation"].values, res.dataset["oscillation"].values)
    with pytest.raises(RailhuntInputError, match="perturbation"):
        SW.limit_cycles(wagon, speeds, perturb_y=0.02, scheduler="serial")


def test_the_step_is_checked_again_on_the_flange_cycle():
    """The Y25 at 30 m/s settles on its flange cycle, whose impacts the check at the start does not
    meet: there 0.5 ms passes the start's check, but on the last 0.5 s its largest |ΣY| (2 m mean)
    differs from 0.25 ms's by far more than chunked_run.FORCE_TOLERANCE, so the run is made again at
    0.25 ms, whose ΣY_2m and excursions over the last 5 s are those of a 5e-5 s run (within the
    tolerance; measured 22.0 against 21.9 kN on 25 s runs)."""
    from railhunt.vehicle.wagon import WagonModel

    y25 = WagonModel()
    r = simulate_vehicle(y25, 30.0, 10.0)
    ref = simulate_vehicle(y25, 30.0, 10.0, dt=FINE)
    assert r.status == ref.status == "ok"
    assert r.step.checked and r.step_shown and r.dt == pytest.approx(0.5 * r.step.tried[-1][0])
    assert r.dt == pytest.approx(2.5e-4) and "0.5 ms refused" in r.options["end_check"]
    a, b = r.safety(5.0), ref.safety(5.0)
    assert b["track_shifting_force_2m_max_N"] > 0.5 * b["prudhomme_limit_N"]         # on the flanges
    assert a["track_shifting_force_2m_max_N"] == pytest.approx(b["track_shifting_force_2m_max_N"],
                                                               rel=C.FORCE_TOLERANCE)
    for body, x in r.oscillation_amplitudes(5.0).items():
        assert x == pytest.approx(ref.oscillation_amplitudes(5.0)[body], rel=0.02), body


def test_a_step_the_end_check_refuses_says_so(wagon, monkeypatch):
    """No halving allowed and no tolerance to meet: the run keeps its step and its message and
    step_shown say that the step's accuracy on the settled motion is not shown."""
    monkeypatch.setattr(C, "END_HALVINGS", 0)
    monkeypatch.setattr(C, "FORCE_TOLERANCE", 0.0)
    r = simulate_vehicle(wagon, 100.0, 1.0)
    assert r.status == "warning" and r.success and not r.step_shown
    assert "accuracy on the settled motion is not shown" in r.message


@pytest.mark.parametrize("vehicle", ["two_axle", "y25"])
def test_a_run_from_a_given_state_continues_the_run(wagon, vehicle):
    """``x0``: a run started from the state another run reached at a chunk's end (t = 1 s) repeats
    that run's rest (same vehicle, speed and step; the kernel's scratch is reset at every chunk, so
    a chunk depends on its start state only), to rounding: the last step's length is t1 − t in
    floating point. Its first sample is the given state as the split scheme starts from it (the
    dry-friction states solved at the start, as at every chunk of the run it continues). A
    wrong-sized or non-finite start is a one-line input error."""
    from railhunt.vehicle.wagon import WagonModel

    model, dt = (wagon, 2.5e-4) if vehicle == "two_axle" else (WagonModel(), 5e-4)
    whole = simulate_vehicle(model, 40.0, 2.0, dt=dt)
    k = int(np.searchsorted(whole.t, 1.0))
    rest = simulate_vehicle(model, 40.0, 1.0, dt=dt, x0=whole.states[k])
    assert whole.status == rest.status == "ok", rest.message
    assert np.max(np.abs(whole.lateral("wheelset1"))) > 1e-3            # it moves: the start is not rest
    for b in rest.bodies:
        np.testing.assert_allclose(rest.lateral(b), whole.lateral(b)[k:], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(rest.states[1:], whole.states[k + 1:], rtol=1e-9, atol=1e-12)
    with pytest.raises(RailhuntInputError, match="initial state"):
        simulate_vehicle(model, 40.0, 1.0, x0=whole.states[k][:-1])
    bad = whole.states[k].copy()
    bad[0] = np.nan
    with pytest.raises(RailhuntInputError, match="finite"):
        simulate_vehicle(model, 40.0, 1.0, x0=bad)
