"""The assembled Y25 (railhunt/data/vehicles/y25_empty.toml through the generic kernel) against the
hand-written model it replaces (tests/reference/y25_kernel.py, y25_handwritten.py: the kernel as
it was in git before the assembler, kept only as this reference).

Issue 9: the same static loads (1e-9 relative), the same right-hand side at a thousand sampled
states (1e-10 relative; floating-point sums are ordered differently, so stick–slip trajectories
are not compared point by point), the same 25 s limit-cycle amplitudes (0.1 %).
"""
import numpy as np
import pytest

from railhunt.solver import integrate
from railhunt.vehicle import kernel as K
from railhunt.vehicle import layout as L
from railhunt.vehicle.wagon import WagonModel
from reference import y25_kernel as RK
from reference.y25_handwritten import HandWrittenWagon

N_SAMPLES = 500          # per formulation: 1000 states in all


@pytest.fixture(scope="module", params=["rigid", "elastic"])
def pair(request):
    return WagonModel(formulation=request.param), HandWrittenWagon(formulation=request.param)


def _random_states(model, x0, n, seed):
    """States around equilibrium: positions within the table (|y| ≤ 8 mm), rates, friction states
    anywhere in their range, elastic wheelsets lifted or pressed by up to ±40 µm."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x = x0.copy()
        x[:L.N_DOF] += rng.normal(0, 1, L.N_DOF) * np.r_[[1e-3, 3e-3, 1e-2, 3e-3] * 4, [3e-3, 1e-3, 3e-3, 3e-3] * 2, 3e-3]
        for i in range(4):
            x[L.ws(i, 1)] = np.clip(x[L.ws(i, 1)], -8e-3, 8e-3)
        x[L.N_DOF:L.N_MECH] += rng.normal(0, 0.05, L.N_DOF)
        x[L.K_PRIMARY:L.N_STATE] += rng.normal(0, 1, L.N_STATE - L.K_PRIMARY) * 800.0
        if model.formulation == "elastic":
            x = model.place_wheelsets(x, 0.0)
            x[L.E_Q:L.E_QD] += rng.normal(0, 1, 8) * np.tile([2e-5, 2e-5], 4)
            x[L.E_QD:] += rng.normal(0, 1, 8) * 1e-3
        out.append(x)
    return out


def test_static_loads_agree(pair):
    new, old = pair
    xn, xo = new.static_equilibrium(), old.static_equilibrium()
    an, ao = new.auxiliary(0.0, xn, 10.0), old.auxiliary(0.0, xo, 10.0)
    for k in range(8):
        j = L.AUX_WHEEL + k * L.AUX_PER_WHEEL
        assert an[j] == pytest.approx(ao[j], rel=1e-9)
    np.testing.assert_allclose(an[L.AUX_PIVOT_LOAD:L.AUX_PIVOT_LOAD + 6], ao[L.AUX_PIVOT_LOAD:L.AUX_PIVOT_LOAD + 6],
                               rtol=1e-9)


def test_state_names_and_outputs_are_the_hand_written_ones(pair):
    new, old = pair
    assert [s[0] for s in new.state_table()] == [s[0] for s in old.state_table()]
    assert len(new.aux) == L.N_AUX
    assert new.assembly.aux_names[L.AUX_PRIMARY] == ("primary_ws1_left_x_displacement", "m")
    assert new.assembly.aux_names[L.AUX_PIVOT_LOAD] == ("pivot_bogie1_load", "N")
    assert new.assembly.aux_names[L.AUX_BEARER_LOAD + 3] == ("bearer_bogie2_right_load", "N")


def test_right_hand_side_agrees_at_sampled_states(pair):
    """|Δ| ≤ 1e-10 (|f| + 1e-3 max|f|) per component: relative, with a floor at a thousandth of
    the largest component (a component that cancels to near zero has no relative precision)."""
    new, old = pair
    x0 = new.static_equilibrium()
    worst = worst_aux = 0.0
    for speed, states in ((25.0, _random_states(new, x0, N_SAMPLES // 2, 1)),
                          (45.0, _random_states(new, x0, N_SAMPLES // 2, 2))):
        for x in states:
            fo = old.rhs(0.0, x, speed)
            ao = old.aux.copy()
            fn = new.rhs(0.0, x, speed)
            scale = np.abs(fo) + 1e-3 * np.max(np.abs(fo))
            worst = max(worst, np.max(np.abs(fn - fo) / scale))
            ascale = np.abs(ao) + 1e-3 * np.max(np.abs(ao))
            worst_aux = max(worst_aux, np.max(np.abs(new.aux - ao)[:-1] / ascale[:-1]))
    assert worst < 1e-10
    assert worst_aux < 1e-10


def _step_split(rhs, hook, start, args, x, dt, n):
    start(0.0, x, args)
    r = integrate(rhs, x, (0.0, n * dt), method="rk4", dt=dt, save_every=n, args=args, hook=hook)
    return r.x[-1]


def test_split_friction_step_agrees(pair):
    """The split scheme's stage, finish and start modes: 20 steps from the same state."""
    new, old = pair
    x = _random_states(new, new.static_equilibrium(), 1, 3)[0]
    dt = 1e-4
    xn = _step_split(K.vehicle_rhs, K.vehicle_friction_hook, K.vehicle_friction_start, new.args([0.0], [30.0]), x, dt, 20)
    xo = _step_split(RK.wagon_rhs, RK.wagon_friction_hook, RK.wagon_friction_start, old.args([0.0], [30.0]), x, dt, 20)
    scale = np.abs(xo - x) + 1e-3 * np.max(np.abs(xo - x))
    assert np.max(np.abs(xn - xo) / scale) < 1e-8


def _amplitudes(rhs, hook, start, check, args, x0, duration=25.0, dt=2e-4):
    t_now, x = 0.0, x0.copy()
    tail = []
    while t_now < duration - 1e-9:
        start(t_now, x, args)
        r = integrate(rhs, x, (t_now, t_now + 1.0), method="rk4", dt=dt, save_every=25, args=args, hook=hook,
                      check=check)
        assert r.status == "ok"
        t_now, x = float(r.t[-1]), r.x[-1].copy()
        if t_now > duration - 5.0 + 1e-9:
            tail.append(r.x[1:, [L.ws(0, 1), L.bogie(0, 0)]])
    y = np.concatenate(tail)
    # amplitude: the mean of the local maxima (the trajectories of two codes whose sums are
    # ordered differently part on an attractor with impacts; its peaks do not)
    return np.array([np.mean([y[k, j] for k in range(1, len(y) - 1) if y[k - 1, j] < y[k, j] >= y[k + 1, j]])
                     for j in range(2)])


def test_limit_cycle_amplitudes_agree():
    """25 s at 30 m/s (elastic, the large cycle) from the same perturbed state, split scheme:
    amplitudes of wheelset 1 and bogie 1 over the last 5 s within 0.1 %."""
    new, old = WagonModel(formulation="elastic"), HandWrittenWagon(formulation="elastic")
    x0 = new.place_wheelsets(new.static_equilibrium(), 5e-3)
    an = _amplitudes(K.vehicle_rhs, K.vehicle_friction_hook, K.vehicle_friction_start, K.vehicle_check,
                     new.args([0.0], [30.0]), x0)
    ao = _amplitudes(RK.wagon_rhs, RK.wagon_friction_hook, RK.wagon_friction_start, RK.wagon_check,
                     old.args([0.0], [30.0]), x0)
    assert an[0] > 4e-3                     # a flange cycle, not a decayed motion
    np.testing.assert_allclose(an, ao, rtol=1e-3)


def test_centred_symmetric_vehicle_stays_exactly_centred():
    # The rigid kernel's left and right terms cancel exactly at any symmetric state (measured: at 20
    # of 20 states x·(1 + k·1e-13)). The elastic kernel's cancel to rounding only: at 18 of those 20
    # states its wheelsets' lateral accelerations are ~2e-17 m/s², the plain-Python kernel's too,
    # and on 2026-12-21 (numpy 2.4.6, numba 0.68.1, the kernel unchanged) at the static equilibrium
    # as well, where they had been exactly 0 before. Which of its sums is not symmetric is not
    # found. A physical asymmetry of 1 N on a wheelset gives 7e-4 m/s².
    lateral = [L.N_DOF + L.ws(i, 1) for i in range(4)] + [L.N_DOF + L.bogie(b, c) for b in range(2) for c in (0, 2, 3)]
    for form, bound in (("rigid", 0.0), ("elastic", 1e-12)):
        m = WagonModel(formulation=form)
        x = m.static_equilibrium()
        for k in (0, 3, 7):
            d = m.rhs(0.0, x * (1 + 1e-13 * k), 40.0)       # symmetric: lateral, roll and yaw stay 0
            assert np.all(np.abs(d[lateral]) <= bound), (form, k, d[lateral])


def test_static_equilibrium_is_solved_again_after_the_model_changes():
    """static_equilibrium keeps its solutions by everything the right-hand side reads: asked again it
    gives the same state, and after a change in place (gravity, a speed, a spring) it solves again,
    the same state as a solve from scratch, not the one kept from before."""
    from pathlib import Path

    from railhunt.vehicle.model import VehicleModel

    m = VehicleModel(Path(__file__).parent / "data" / "vehicles" / "two_axle.toml")
    x1 = m.static_equilibrium(25.0)
    np.testing.assert_array_equal(m.static_equilibrium(25.0), x1)
    x1[:] = 0.0                                   # the caller's copy, not the kept one
    assert np.any(m.static_equilibrium(25.0) != 0.0)
    m.p[K.G_GRAVITY] *= 1.1
    x2 = m.static_equilibrium(25.0)
    np.testing.assert_array_equal(x2, m._solve_static_equilibrium(25.0, 1e-9, None))
    m.p[K.G_GRAVITY] /= 1.1
    z = [k for k, row in enumerate(m.state_table()) if row[0].endswith("_z")]
    assert np.max(np.abs(x2[z] - m.static_equilibrium(25.0)[z])) > 1e-6      # heavier: lower
