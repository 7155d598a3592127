"""railhunt.dynamics.chaos: Lyapunov exponents, Poincaré sections and the classification of motion."""
import math

import numpy as np
import pytest

from railhunt.dynamics.chaos import (classify_motion, count_distinct_points, largest_lyapunov,
                                     lyapunov_dopri5, lyapunov_rk4, poincare_section, rk4_step)
from railhunt.dynamics.systems import (double_hopf_rhs, hopf_snlc_cycle_radius, hopf_snlc_rhs,
                                       lorenz_rhs, rk4_fixed)
from railhunt.dynamics.systems_periodic import IMPACT_VAN_DER_POL, impact_van_der_pol_rhs
from railhunt.solver import integrate

LORENZ = (10.0, 28.0, 8.0 / 3.0)
OMEGA = 2 * math.pi
DT = 0.01


@pytest.fixture(scope="module")
def lorenz_lyapunov():
    step = rk4_step(lorenz_rhs, LORENZ)
    return largest_lyapunov(step, [1.0, 1.0, 1.0], dt=DT, t_total=200.0, t_transient=20.0)


def test_lorenz_largest_lyapunov_exponent(lorenz_lyapunov):
    # Sprott, "Chaos and Time-Series Analysis" (Oxford 2003), Appendix A (Lorenz attractor,
    # σ = 10, ρ = 28, β = 8/3): λ = 0.9056, 0, −14.5723.
    # Tolerance ±0.1: a 200-time-unit run has a batch-means standard error of ≈ 0.03 (measured
    # 0.031; three other initial conditions gave 0.891 … 0.918), so ±0.1 is ≈ 3σ.
    res = lorenz_lyapunov
    assert res.status == "ok", res.message
    assert res.exponent == pytest.approx(0.9056, abs=0.1)
    assert res.standard_error < 0.05


def test_limit_cycle_exponent_is_zero():
    # On a limit cycle λ_max = 0 exactly (the direction along the orbit is neutral); the stable cycle
    # of r' = μr + r³ − r⁵ at μ = 0.1. The finite-time bias is ~ln(c)/T with c the initial
    # alignment (≈ 0.7 → −0.002 for T = 200), so |λ| < 0.02 has a wide margin.
    step = rk4_step(hopf_snlc_rhs, (0.1, 0.0, 0.0, OMEGA))
    res = largest_lyapunov(step, [1.0, 0.0], dt=DT, t_total=200.0, t_transient=20.0)
    assert abs(res.exponent) < 0.02, res.message


def test_stable_fixed_point_exponent_is_its_real_part():
    # The origin at μ = −0.5: eigenvalues μ ± iω, so λ_max = −0.5 exactly (linearisation).
    # d0 = 1e-8 keeps the companion in the linear range (r² ~ 1e-16 ≪ |μ|).
    step = rk4_step(hopf_snlc_rhs, (-0.5, 0.0, 0.0, OMEGA))
    res = largest_lyapunov(step, [0.1, 0.0], dt=DT, t_total=100.0, t_transient=10.0)
    assert res.exponent == pytest.approx(-0.5, abs=1e-3)


def test_compiled_and_python_rhs_give_the_same_step():
    x = np.array([1.0, 2.0, 3.0])
    a = rk4_step(lorenz_rhs, LORENZ)(0.0, x, DT)
    b = rk4_step(lorenz_rhs.py_func, LORENZ)(0.0, x, DT)
    np.testing.assert_allclose(a, b, rtol=1e-14)


def _hopf_run(mu, x0, t_end):
    n = int(t_end / DT)
    x = rk4_fixed(hopf_snlc_rhs, np.asarray(x0, float), 0.0, DT, n, (mu, 0.0, 0.0, OMEGA))
    return np.arange(n + 1) * DT, x


def test_poincare_section_of_a_limit_cycle():
    t, x = _hopf_run(0.1, [1.0, 0.0], 60.0)
    sec = poincare_section(t, x, coordinate=0, value=0.0, direction=-1, t_min=20.0)
    # crossing x = 0 downwards happens at θ = π/2 (y = r) once per period 2π/ω = 1 s
    r = hopf_snlc_cycle_radius(0.1)
    assert sec.times.size == 40
    np.testing.assert_allclose(np.diff(sec.times), 1.0, atol=1e-6)
    # linear interpolation error of y near its maximum: ≤ r(ω dt)²/8 = 5.4e-4 (argued bound)
    np.testing.assert_allclose(sec.points[:, 1], r, atol=r * (OMEGA * DT) ** 2 / 8)
    np.testing.assert_allclose(sec.points[:, 0], 0.0, atol=1e-12)
    up = poincare_section(t, x, coordinate=0, value=0.0, direction=1, t_min=20.0)
    np.testing.assert_allclose(up.points[:, 1], -r, atol=r * (OMEGA * DT) ** 2 / 8)


def test_distinct_points_do_not_chain_along_a_dense_curve():
    # 2000 points densely on a unit circle (spacing 0.003) with tol 0.01: a chaining (single-linkage)
    # count would give 1; the leader count gives about circumference/tol ≈ 300–630
    ang = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    pts = np.column_stack([np.cos(ang), np.sin(ang)])
    assert count_distinct_points(pts, 0.01) > 100
    assert count_distinct_points(np.repeat([[0.0, 1.0], [1.0, 0.0]], 50, axis=0), 0.01) == 2


def test_classification_of_four_known_motions(lorenz_lyapunov):
    # chaotic: Lorenz, section z = ρ − 1 = 27 upward, amplitude = max |x| on the attractor
    n = 20000
    x = rk4_fixed(lorenz_rhs, lorenz_lyapunov.final_state, 0.0, DT, n, LORENZ)
    t = np.arange(n + 1) * DT
    sec = poincare_section(t, x, coordinate=2, value=27.0, direction=1)
    c = classify_motion(np.max(np.abs(x[:, 0])), lorenz_lyapunov.exponent, sec.points[:, :2],
                        amplitude_tol=1e-6,
                        lyapunov_standard_error=lorenz_lyapunov.standard_error)
    assert c.label == "chaotic", c.message

    # periodic: the stable cycle at μ = 0.1 (a single section point)
    step = rk4_step(hopf_snlc_rhs, (0.1, 0.0, 0.0, OMEGA))
    lyap = largest_lyapunov(step, [1.0, 0.0], dt=DT, t_total=100.0, t_transient=20.0)
    t, x = _hopf_run(0.1, [1.0, 0.0], 100.0)
    sec = poincare_section(t, x, coordinate=0, direction=1, t_min=40.0)
    amp = np.max(np.abs(x[t >= 40.0, 0]))
    c = classify_motion(amp, lyap.exponent, sec.points[:, 1:], amplitude_tol=1e-6)
    assert c.label == "periodic" and c.n_distinct == 1, c.message

    # stationary: the origin at μ = −0.5 from r = 0.1: amplitude e^{−0.5·60}·0.1 ≈ 1e-14
    t, x = _hopf_run(-0.5, [0.1, 0.0], 80.0)
    amp = np.max(np.abs(x[t >= 60.0, 0]))
    sec = poincare_section(t, x, coordinate=0, direction=1, t_min=60.0)
    c = classify_motion(amp, -0.5, sec.points[:, 1:], amplitude_tol=1e-6)
    assert c.label == "stationary", c.message

    # quasi-periodic: two oscillators with frequency ratio sqrt(2) (a 2-torus); section x1 = 0
    # upward; the points (x2, y2) fill the unit circle without repeating
    w = (OMEGA, OMEGA * math.sqrt(2.0))
    step = rk4_step(double_hopf_rhs, w)
    lyap = largest_lyapunov(step, [1.0, 0.0, 1.0, 0.0], dt=DT, t_total=100.0, t_transient=10.0)
    n = 12000
    x = rk4_fixed(double_hopf_rhs, np.array([1.0, 0.0, 1.0, 0.0]), 0.0, DT, n, w)
    t = np.arange(n + 1) * DT
    sec = poincare_section(t, x, coordinate=0, direction=1, t_min=20.0)
    c = classify_motion(1.0, lyap.exponent, sec.points[:, 2:], amplitude_tol=1e-6)
    assert c.label == "quasi-periodic", c.message
    assert c.n_distinct > 16


def test_too_few_section_points_is_uncertain():
    pts = np.array([[0.1], [0.5], [0.9]])
    c = classify_motion(1.0, 0.0, pts, amplitude_tol=1e-6)
    assert c.label == "uncertain"


def test_diverging_trajectory_is_reported():
    def step(t, x, dt):
        return x * 1e200
    res = largest_lyapunov(step, [1.0], dt=0.1, t_total=10.0, renormalise_every=1)
    assert res.status == "diverged"


def test_plots(lorenz_lyapunov):
    assert lorenz_lyapunov.plot().axes
    t, x = _hopf_run(0.1, [1.0, 0.0], 10.0)
    sec = poincare_section(t, x, coordinate=0, state_names=["x", "y"])
    assert sec.plot(0, 1).axes
    assert sec.to_xarray()["points"].shape == sec.points.shape


def test_compiled_benettin_equals_the_generic_estimator(lorenz_lyapunov):
    # same RK4 arithmetic, same renormalisations: the compiled loop reproduces the step-function
    # estimator (to round-off; on the chaotic Lorenz flow round-off grows, so compare the start of
    # the running estimate and the final value loosely)
    fast = lyapunov_rk4(lorenz_rhs, [1.0, 1.0, 1.0], LORENZ, dt=DT, t_total=200.0,
                        t_transient=20.0)
    np.testing.assert_allclose(fast.running_estimate[:100], lorenz_lyapunov.running_estimate[:100],
                               rtol=1e-9)
    assert fast.exponent == pytest.approx(0.9056, abs=0.1)
    args = (0.1, 0.0, 0.0, OMEGA)
    a = lyapunov_rk4(hopf_snlc_rhs, [1.0, 0.0], args, dt=DT, t_total=20.0)
    b = lyapunov_rk4(hopf_snlc_rhs.py_func, [1.0, 0.0], args, dt=DT, t_total=20.0, compiled=False)
    c = largest_lyapunov(rk4_step(hopf_snlc_rhs, args), [1.0, 0.0], dt=DT, t_total=20.0)
    assert a.exponent == pytest.approx(b.exponent, rel=1e-12)
    assert a.exponent == pytest.approx(c.exponent, rel=1e-12)


def test_error_controlled_estimate_of_lorenz():
    # lyapunov_dopri5 is the same estimator with another integrator: Sprott's 0.9056 (see
    # test_lorenz_largest_lyapunov_exponent) within the same ±0.1 (≈ 3 standard errors of 200 time units).
    res = lyapunov_dopri5(lorenz_rhs, [1.0, 1.0, 1.0], LORENZ, interval=0.05, t_total=200.0, d0=1e-8,
                          rtol=1e-9, atol=1e-12)
    assert res.status == "ok", res.message
    assert res.exponent == pytest.approx(0.9056, abs=0.1)


@pytest.fixture(scope="module")
def impact_cycle():
    """A state on the impact Van der Pol limit cycle (200 time units from (0.5, 0)), for c = 20 and 0."""
    out = {}
    for c in (IMPACT_VAN_DER_POL[3], 0.0):
        args = IMPACT_VAN_DER_POL[:3] + (c,)
        r = integrate(impact_van_der_pol_rhs, np.array([0.5, 0.0]), (0.0, 200.0), method="dopri5", rtol=1e-10,
                      atol=1e-12, args=args)
        assert r.status == "ok" and r.x[-1, 0] < IMPACT_VAN_DER_POL[1]
        out[c] = (r.x[-1], args)
    return out


def test_fixed_step_misses_the_saltation_of_a_jumping_contact_force(impact_cycle):
    # A stable limit cycle with one impact per period: λ_max = 0 exactly (autonomous). With the
    # Kelvin–Voigt damper the contact force jumps by c·v when the contact closes, and a fixed step
    # with a separation (1e-6) far below the distance travelled per step (v·dt ≥ 1e-3) does not see
    # the saltation of that jump: RK4 gives the same wrong value, +0.38 (measured), at every step
    # from 1e-2 to 1e-3 — a step study does not reveal it. The error-controlled estimate resolves
    # each trajectory's impact and gives 0 within the O(1/T) bias of 400 time units (|λ| < 0.05).
    x0, args = impact_cycle[IMPACT_VAN_DER_POL[3]]
    fixed = [lyapunov_rk4(impact_van_der_pol_rhs, x0, args, dt=dt, t_total=400.0, d0=1e-6,
                          renormalise_every=int(round(0.01 / dt))).exponent for dt in (1e-2, 1e-3)]
    assert min(fixed) > 0.2 and abs(fixed[0] - fixed[1]) < 0.05
    ctrl = lyapunov_dopri5(impact_van_der_pol_rhs, x0, args, interval=0.05, t_total=400.0, d0=1e-6,
                           rtol=1e-9, atol=1e-12)
    assert ctrl.status == "ok", ctrl.message
    assert abs(ctrl.exponent) < 0.05, ctrl.message
    classes = [classify_motion(1.0, lam, np.zeros((40, 1)), amplitude_tol=1e-3, lyapunov_tol=0.1).label
               for lam in (fixed[0], ctrl.exponent)]
    assert classes == ["chaotic", "periodic"]


def test_fixed_step_is_right_when_the_contact_force_is_continuous(impact_cycle):
    # Without the damper the force k·(x − gap)^1.5 is continuous (saltation = identity): fixed step
    # and error control agree on λ_max = 0.
    x0, args = impact_cycle[0.0]
    fixed = lyapunov_rk4(impact_van_der_pol_rhs, x0, args, dt=1e-3, t_total=400.0, d0=1e-6, renormalise_every=10)
    ctrl = lyapunov_dopri5(impact_van_der_pol_rhs, x0, args, interval=0.05, t_total=400.0, d0=1e-6,
                           rtol=1e-9, atol=1e-12)
    assert abs(fixed.exponent) < 0.05 and abs(ctrl.exponent) < 0.05


def test_error_controlled_estimate_reports_a_stop():
    # a state that runs off to infinity in finite time: x' = x², from x = 1 (blow-up at t = 1)
    import numba

    @numba.njit
    def blowup(t, x, dxdt, args):
        dxdt[0] = x[0] * x[0]

    res = lyapunov_dopri5(blowup, [1.0], (), interval=0.1, t_total=2.0, d0=1e-8)
    assert res.status == "diverged" and "diverged" in res.message
