"""Shooting, Floquet multipliers, pseudo-arclength continuation and Hopf branch switching on
reference systems with known answers (railhunt.dynamics.periodic, .continuation, .hopf)."""
import math
from types import SimpleNamespace

import numba
import numpy as np
import pytest

from railhunt.dynamics.continuation import Branch, continue_branch, continue_periodic_orbits
from railhunt.dynamics.hopf import continue_from_hopf, hopf_point
from railhunt.dynamics.periodic import (ShootingProblem, coordinate_section, find_periodic_orbit,
                                        floquet_split, orbit_from_trajectory)
from railhunt.dynamics.systems import hopf_snlc_cycle_radius, hopf_snlc_rhs, wheelset_matrix
from railhunt.dynamics.systems_periodic import (CUBIC_WHEELSET, coupled_van_der_pol_antiphase_period,
                                                coupled_van_der_pol_rhs, cubic_wheelset_args, cubic_wheelset_jac,
                                                cubic_wheelset_rhs, floquet_test_multipliers, floquet_test_rhs,
                                                hopf_snlc_jac, van_der_pol_jac, van_der_pol_period_large,
                                                van_der_pol_period_small, van_der_pol_rhs)
from railhunt.solver import integrate


def vdp_problem(n_steps, jac=None, fd="central", compiled=True):
    return ShootingProblem(van_der_pol_rhs, lambda mu: (mu,), 2, coordinate_section(2, 1, 0.0), n_steps=n_steps,
                           jac=jac, fd=fd, parameter_name="mu", compiled=compiled)


# --- Van der Pol ------------------------------------------------------------------------------
@pytest.mark.parametrize("mu", [0.1, 0.2])
def test_van_der_pol_period_small_mu(mu):
    # Poincaré–Lindstedt: T = 2π(1 + μ²/16 − 5μ⁴/3072) + O(μ⁶); the μ⁶ coefficient of the series
    # (ω = 1 − μ²/16 + 17μ⁴/3072 + 35μ⁶/884736, Nayfeh & Mook 1979 §4.1) gives a term below
    # 2π·μ⁶·1e-3 ≤ 4e-7 here; RK4 with 2000 steps adds ~dt⁴ ≈ 1e-10.
    orb = find_periodic_orbit(vdp_problem(2000, van_der_pol_jac), np.array([2.0, 0.0]), 2 * math.pi, mu)
    assert orb.status == "ok", orb.message
    assert abs(orb.period - van_der_pol_period_small(mu)) < 2 * math.pi * mu ** 6 * 1e-3 + 1e-9
    # the start point lies on the section v = 0, and the amplitude is ≈ 2
    assert abs(orb.state[1]) < 1e-10
    assert abs(abs(orb.state[0]) - 2.0) < mu ** 2


@pytest.mark.parametrize("mu", [20.0, 50.0, 100.0])
def test_van_der_pol_period_large_mu(mu):
    # Dorodnitsyn: T = (3 − 2 ln 2)μ + 3α μ^(−1/3) − (2/3) ln(μ)/μ + O(1/μ), α = 2.33811 (7.014 μ^(−1/3)),
    # the O(1/μ) constant quoted as ≈ −1.32/μ. So the two-term series T₂ is off by at most
    # ((2/3) ln μ + 2)/μ, and with the log term by at most 2/μ. Steps dt = 0.1/μ resolve the fast
    # jumps (time scale 1/μ); the section x = 1.5 lies on the slow branch.
    t2 = van_der_pol_period_large(mu)
    n = int(math.ceil(t2 * mu / 0.1))
    pb = ShootingProblem(van_der_pol_rhs, lambda m: (m,), 2, coordinate_section(2, 0, 1.5), n_steps=n,
                         jac=van_der_pol_jac)
    orb = find_periodic_orbit(pb, np.array([1.5, -1.5 / (mu * 1.25)]), t2, mu, max_iter=30, measure=False)
    assert orb.status == "ok", orb.message
    err = orb.period - t2
    assert abs(err) <= ((2.0 / 3.0) * math.log(mu) + 2.0) / mu
    assert abs(err + (2.0 / 3.0) * math.log(mu) / mu) <= 2.0 / mu
    assert err < 0           # the next term −(2/3) ln μ/μ dominates and is negative


def test_van_der_pol_multipliers():
    # Liouville: det M = exp(∮ tr J dt), tr J = μ(1 − x²); one multiplier is 1 (autonomous), so the
    # other is exp(∮ μ(1 − x²) dt). The integral by Simpson's rule over the RK4 nodes (h⁴ error).
    mu, n = 1.0, 4000
    for jac, fd in ((van_der_pol_jac, "central"), (None, "central")):
        pb = vdp_problem(n, jac, fd)
        orb = find_periodic_orbit(pb, np.array([2.0, 0.0]), 6.66, mu)
        assert orb.status == "ok"
        x = orb.x[:, 0]
        integral = _simpson(mu * (1.0 - x ** 2), orb.period / n)
        mus = np.sort(orb.multipliers.real)
        assert abs(orb.trivial_multiplier - 1.0) < 1e-6
        assert abs(mus[0] - math.exp(integral)) < 1e-6 * math.exp(integral) + 1e-9
        assert orb.stable
    # VdP at μ = 1: T = 6.6632868593 (e.g. Strogatz 2015 Fig. 7.5.x; many numerical studies)
    assert abs(orb.period - 6.6632868593) < 1e-7


def _simpson(f, h):
    n = f.size - 1
    assert n % 2 == 0
    return h / 3.0 * (f[0] + f[-1] + 4.0 * f[1:-1:2].sum() + 2.0 * f[2:-1:2].sum())


def test_monodromy_finite_differences_match_variational_equations_and_plain_python():
    # forward and central differences of the compiled flow, and the plain-Python integrator,
    # against the variational equations (the exact derivative of the same discrete map)
    x0, period, mu = np.array([1.5, 0.3]), 6.5, 1.3
    ref = vdp_problem(500, van_der_pol_jac)
    u = ref.pack(x0, period)
    exact = ref.linearize(u, mu)
    for fd, tol in (("central", 1e-7), ("forward", 1e-4)):
        lin = vdp_problem(500, fd=fd).linearize(u, mu)
        assert np.allclose(lin.monodromy, exact.monodromy, rtol=tol, atol=tol)
        assert np.allclose(lin.f_u, exact.f_u, rtol=tol, atol=tol)
    py = vdp_problem(500, fd="central", compiled=False)
    py.pack(x0, period)
    lin_py = py.linearize(u, mu)
    assert np.allclose(lin_py.monodromy, exact.monodromy, rtol=1e-7, atol=1e-7)


def test_newton_failure_says_residual_and_condition():
    # two Newton iterations from a poor guess cannot converge: the message names residual and condition
    orb = find_periodic_orbit(vdp_problem(500), np.array([3.0, 0.5]), 5.0, 1.0, max_iter=2)
    assert orb.status == "failed"
    assert "residual" in orb.message and "condition number" in orb.message
    assert "least smooth state" in orb.message
    assert np.all(np.isnan(orb.amplitude))


@numba.njit(cache=True)
def _hopf_with_a_one_sided_state(t, x, dxdt, args):
    # the normal form (x0, x1) and a state x2 that decays only while positive (rate 20 1/s): at
    # x2 = 0 a perturbation up is wiped out within the period, one down is kept, as a dry-friction
    # state at its limit
    hopf_snlc_rhs(t, x[:2], dxdt[:2], args)
    dxdt[2] = -20.0 * max(x[2], 0.0)


def test_smoothness_report_names_a_one_sided_state_apart():
    pb = ShootingProblem(_hopf_with_a_one_sided_state, lambda mu: (mu, 0.0, 0.0, 1.0), 3,
                         coordinate_section(3, 1, 0.0), n_steps=400, fd_eps=1e-4,
                         state_names=("x", "y", "z"), parameter_name="mu")
    r = math.sqrt(0.5 * (1 + math.sqrt(1 + 4 * 0.1)))      # the stable cycle at μ = 0.1 (module docstring)
    u = pb.pack(np.array([r, 0.0, 0.0]), 2 * math.pi)
    defect, ratio = pb.smoothness_measures(u, 0.1)
    assert np.array_equal(pb.smoothness_defect(u, 0.1), defect)
    names = [pb.state_names[j] for j in pb.active]
    z = names.index("z")
    assert ratio[z] < 1e-6 and defect[z] > 1.99                # forward wiped out, backward kept
    others = [j for j in range(len(names)) if j != z]
    assert np.all(ratio[others] > 0.9) and np.all(defect[others] < 0.05)
    text = pb.smoothness_report(u, 0.1)
    assert "1 state(s) one-sided" in text and text.endswith(": z")
    assert text.startswith("least smooth state x (") or text.startswith("least smooth state y (")


def test_newton_onto_a_stationary_solution_is_not_an_orbit():
    # the normal form has no cycle at μ = −0.5 (< −1/4); from r = 0.7 Newton lands on the origin,
    # which solves the shooting equations for any period
    pb = ShootingProblem(hopf_snlc_rhs, lambda mu: (mu, 0.0, 0.0, 1.0), 2, coordinate_section(2, 1, 0.0),
                         n_steps=200, jac=hopf_snlc_jac)
    orb = find_periodic_orbit(pb, np.array([0.7, 0.0]), 2 * math.pi, -0.5)
    assert orb.status == "stationary", orb.message
    with pytest.raises(Exception, match="stationary"):
        continue_periodic_orbits(pb, orb)


# --- subcritical Hopf normal form: fold of cycles -------------------------------------------------
def hopf_problem(n_steps=1000):
    return ShootingProblem(hopf_snlc_rhs, lambda mu: (mu, 0.0, 0.0, 1.0), 2, coordinate_section(2, 1, 0.0),
                           n_steps=n_steps, jac=hopf_snlc_jac, parameter_name="mu")


@pytest.fixture(scope="module")
def hopf_branch():
    pb = hopf_problem()
    r = hopf_snlc_cycle_radius(-0.1, stable=True)
    orb = find_periodic_orbit(pb, np.array([r + 0.01, 0.0]), 6.0, -0.1)
    assert orb.status == "ok"
    return pb, orb, continue_periodic_orbits(pb, orb, direction=-1, ds=0.05, ds_max=0.1, p_min=-0.3,
                                             p_max=0.05, max_points=80)


def test_hopf_normal_form_fold_of_cycles(hopf_branch):
    # r' = μr + r³ − r⁵ (railhunt.dynamics.systems): the stable and unstable cycles meet at
    # μ = −1/4, r² = 1/2 (1 + 4μ = 0); the bordered Newton solve must find it within 1e-6.
    _, _, br = hopf_branch
    folds = br.folds()
    assert len(folds) == 1
    f = folds[0]
    assert f.located
    assert abs(f.parameter - (-0.25)) < 1e-6
    assert abs(abs(f.u[0]) - math.sqrt(0.5)) < 1e-5


def test_hopf_normal_form_branch_radius_period_and_multiplier(hopf_branch):
    # every point: radius r² = (1 ± sqrt(1 + 4μ))/2 (stable "+", unstable "−"), period 2π/ω, and the
    # nontrivial multiplier exp((2r² − 4r⁴)T) (linearisation of r' = g(r)r at g = 0)
    _, _, br = hopf_branch
    unstable = [pt for pt in br.points if not pt.stable]
    stable = [pt for pt in br.points if pt.stable]
    assert len(unstable) >= 5 and len(stable) >= 2
    for pt in br.points:
        r = abs(pt.u[0])
        want = hopf_snlc_cycle_radius(pt.parameter, stable=r * r > 0.5)
        # a residual ≤ tol = 1e-8 leaves the radius uncertain by tol/|μ − 1| (μ the radial
        # multiplier, near 1 where the cycle is tiny or at the fold)
        assert abs(r - want) < 1e-7 + 1e-8 / abs(pt.spectrum[0].real - 1.0)
        # ... and the period by tol/(ωr) (a residual along the flow, whose speed is ωr)
        assert abs(pt.data["period"] - 2 * math.pi) < 1e-9 + 1e-8 / r
        if abs(r * r - 0.5) > 0.02:
            assert pt.stable == (r * r > 0.5)
            mu_exact = math.exp((2 * r * r - 4 * r ** 4) * 2 * math.pi)
            assert abs(pt.spectrum[0].real - mu_exact) < 1e-6 * max(1.0, mu_exact)
    # the branch ends where the unstable cycle shrinks onto the origin: the subcritical Hopf point μ = 0
    end = br.special[-1]
    assert end.kind == "hopf"
    assert abs(end.parameter) < 1e-6


def test_branch_resumes_from_checkpoint(tmp_path, hopf_branch):
    pb, orb, full = hopf_branch
    ck = tmp_path / "branch.npz"
    kw = dict(direction=-1, ds=0.05, ds_max=0.1, p_min=-0.3, p_max=0.05)
    part = continue_periodic_orbits(pb, orb, checkpoint=ck, signature="nf", max_points=6, **kw)
    assert len(part.points) == 6 and ck.is_file()
    resumed = continue_periodic_orbits(pb, orb, checkpoint=ck, signature="nf", max_points=80, **kw)
    assert len(resumed.points) == len(full.points)
    assert np.allclose(resumed.parameter, full.parameter, atol=1e-10)
    assert [s.kind for s in resumed.special] == [s.kind for s in full.special]
    # another signature does not resume
    other = continue_periodic_orbits(pb, orb, checkpoint=ck, signature="other", max_points=3, **kw)
    assert len(other.points) == 3


def test_branch_outputs(tmp_path, hopf_branch):
    _, _, br = hopf_branch
    ds = br.to_xarray()
    for name in ("mu", "period", "amplitude", "multiplier_real", "stable", "special_kind", "special_mu"):
        assert name in ds
    assert ds["stable"].values.sum() == br.stable.sum()
    br.to_csv(tmp_path / "b.csv")
    br.special_to_csv(tmp_path / "s.csv")
    rows = (tmp_path / "b.csv").read_text().splitlines()
    assert len(rows) == len(br.points) + 1
    assert "fold" in (tmp_path / "s.csv").read_text()
    fig = br.plot()
    styles = {ln.get_linestyle() for ln in fig.axes[0].get_lines()}
    assert "-" in styles and "--" in styles
    # the title says what is drawn (the branch, its range and its fold at μ = −1/4), not the status
    title = fig.axes[0].get_title()
    assert br.message not in title and title.startswith("Limit cycles by continuation in mu:")
    assert f"{len(br.points)} orbits ({int(br.stable.sum())} stable)" in title
    assert "folds at -0.25 " in title and "status" not in title


# --- period doubling and torus with closed-form multipliers ---------------------------------------
def test_period_doubling_and_torus_located():
    # railhunt.dynamics.systems_periodic.floquet_test_rhs: multipliers −e^((μ − μ_pd)T) and
    # e^((μ − μ_ns)T ± iνT) exactly: period doubling at μ_pd, torus at μ_ns with angle νT.
    mu_pd, mu_ns, nu, omega = 0.5, 1.0, 0.3, 1.0
    pb = ShootingProblem(floquet_test_rhs, lambda mu: (mu, mu_pd, mu_ns, nu, omega), 6,
                         coordinate_section(6, 1, 0.0), n_steps=1000, fd="central", parameter_name="mu")
    orb = find_periodic_orbit(pb, np.array([1.0, 0.01, 0.0, 0.0, 0.0, 0.0]), 6.0, 0.0)
    assert orb.status == "ok"
    rest, _, _ = floquet_split(pb.linearize(pb.pack(orb.state, orb.period), 0.0), pb.scale[pb.active])
    want = floquet_test_multipliers(0.0, mu_pd, mu_ns, nu, omega)
    for w in want:
        assert np.min(np.abs(rest - w)) < 1e-6
    br = continue_periodic_orbits(pb, orb, direction=1, ds=0.05, ds_max=0.3, p_min=-0.1, p_max=1.5, max_points=60)
    kinds = {s.kind: s for s in br.special}
    assert set(kinds) == {"period_doubling", "torus"}
    pd, ns = kinds["period_doubling"], kinds["torus"]
    assert pd.located and abs(pd.parameter - mu_pd) < 1e-6 and abs(pd.multiplier + 1.0) < 1e-6
    assert ns.located and abs(ns.parameter - mu_ns) < 1e-6
    assert abs(abs(ns.multiplier) - 1.0) < 1e-6
    assert abs(abs(np.angle(ns.multiplier)) - nu * 2 * math.pi / omega) < 1e-6
    # stability changes at the first of them
    assert all(pt.stable == (pt.parameter < mu_pd) for pt in br.points if abs(pt.parameter - mu_pd) > 1e-3)


# --- sprung wheelset with a cubic flange spring, from the Hopf point --------------------------------
@pytest.fixture(scope="module")
def wheelset_branch():
    def args_of(v):
        return cubic_wheelset_args(v)

    pb = ShootingProblem(cubic_wheelset_rhs, args_of, 4, coordinate_section(4, 2, 0.0), n_steps=400,
                         jac=cubic_wheelset_jac, scale=[1e-3, 1e-3, 1e-2, 1e-2], parameter_name="speed",
                         parameter_unit="m/s", state_names=["y", "yaw", "y_rate", "yaw_rate"])
    hopf = hopf_point(cubic_wheelset_rhs, args_of, lambda v: np.zeros(4), 5.0, 100.0)
    br = continue_from_hopf(pb, hopf, ds=0.1, ds_max=5.0, p_min=1.0, p_max=75.0, max_points=80)
    return pb, hopf, br


def test_wheelset_hopf_point_is_the_linear_critical_speed(wheelset_branch):
    # the Jacobian at y = 0 is the Wickens matrix: its eigenvalues cross at the linear critical speed
    _, hopf, br = wheelset_branch
    p = {k: CUBIC_WHEELSET[k] for k in ("mass", "yaw_inertia", "r0", "b0", "conicity", "f11", "f22", "k_y", "k_psi")}
    lam = np.linalg.eigvals(wheelset_matrix(hopf.parameter, **p))
    k = int(np.argmax(lam.real))
    assert abs(lam[k].real) < 1e-6
    assert abs(abs(lam[k].imag) - hopf.omega) < 1e-6
    assert br.special[0].kind == "hopf"
    first = br.points[0]
    assert abs(first.parameter - hopf.parameter) < 0.05
    assert abs(first.data["period"] - hopf.period) < 1e-3 * hopf.period


def test_wheelset_branch_against_long_simulations(wheelset_branch):
    # Ten orbits of the branch against constant-speed runs from a small perturbation that have
    # settled: the run lasts until the leading multiplier of the branch has damped the transient
    # by 1e-9. Amplitude = max |y| on samples every T/400 (the branch) and every 1 ms (the run):
    # sampling a sine at ≥ 150 points per period misses its peak by ≤ 1 − cos(π/150) = 2.2e-4.
    pb, hopf, br = wheelset_branch
    assert br.status == "ok", br.message
    assert br.parameter.max() > 70.0
    assert all(br.stable)          # supercritical: a hardening flange spring
    pts = [pt for pt in br.points if pt.parameter > hopf.parameter + 2.0]
    pick = [pts[int(i)] for i in np.linspace(0, len(pts) - 1, 10)]
    for pt in pick:
        mu_max = float(np.max(np.abs(pt.spectrum)))
        n_periods = math.log(1e-9) / math.log(mu_max)
        duration = max(20.0, n_periods * pt.data["period"])
        r = integrate(cubic_wheelset_rhs, np.array([1e-3, 0.0, 0.0, 0.0]), (0.0, duration), dt=1e-3,
                      args=cubic_wheelset_args(pt.parameter))
        last = r.t > duration - 3 * pt.data["period"]
        amp = float(np.max(np.abs(r.x[last, 0])))
        assert abs(amp - pt.data["amplitude"][0]) < 2.5e-4 * amp
        # and the period from the run's upward crossings of y' = 0
        x0, period = orbit_from_trajectory(r.t[last], r.x[last], pb.section)
        assert abs(period - pt.data["period"]) < 2e-3 * period


def test_orbit_result_outputs():
    orb = find_periodic_orbit(vdp_problem(400, van_der_pol_jac), np.array([2.0, 0.0]), 6.6, 1.0)
    ds = orb.to_xarray()
    assert ds.attrs["status"] == "ok" and ds.attrs["period_s"] == orb.period
    assert ds["x0"].shape == (401,) and ds["time"].values[-1] == pytest.approx(orb.period)
    # the sampled orbit closes on itself
    assert abs(ds["x0"].values[-1] - ds["x0"].values[0]) < 1e-8
    fig = orb.plot()
    assert fig.axes[0].get_xlabel() == "x0"


def test_bad_inputs_are_one_line_errors():
    from railhunt.errors import RailhuntInputError

    with pytest.raises(RailhuntInputError, match="section index"):
        coordinate_section(2, 5)
    with pytest.raises(RailhuntInputError, match="fd"):
        ShootingProblem(van_der_pol_rhs, lambda m: (m,), 2, coordinate_section(2, 1), fd="backward")
    with pytest.raises(RailhuntInputError, match="fixed"):
        ShootingProblem(van_der_pol_rhs, lambda m: (m,), 2, coordinate_section(2, 1), fixed=[7])
    with pytest.raises(RailhuntInputError, match="predictor"):
        continue_branch(None, np.zeros(2), 0.0, predictor="magic")
    with pytest.raises(RailhuntInputError, match="fewer than twice"):
        orbit_from_trajectory(np.arange(3.0), np.zeros((3, 2)), coordinate_section(2, 1))


@pytest.mark.parametrize("fd", ["forward", "central"])
def test_threaded_columns_give_the_same_linearisation(fd):
    # the columns and the runs with T and p moved, shared out over two threads (each with its own
    # copy of the args), equal the serial ones exactly, and every run is counted once
    def problem(workers):
        return ShootingProblem(floquet_test_rhs, lambda mu: (mu, 0.5, 1.0, 0.3, 1.0), 6, coordinate_section(6, 1, 0.0),
                               n_steps=300, workers=workers, fd=fd)
    x0 = np.array([1.0, 0.0, 0.1, 0.0, 0.1, 0.0])
    one, two = problem(1), problem(2)
    a = one.linearize(one.pack(x0, 6.2), 0.3)
    b = two.linearize(two.pack(x0, 6.2), 0.3)
    assert np.array_equal(a.f_u, b.f_u) and np.array_equal(a.f_p, b.f_p) and np.array_equal(a.residual, b.residual)
    assert one.n_runs == two.n_runs == (6 + 1 + 2 if fd == "forward" else 2 * 6 + 1 + 4)
    # a batch with an impossible period stops without a run and says why; the others run
    (_, st0), (end1, st1) = two.flows([(x0[None, :], -1.0, 0.3), (np.vstack([x0, x0]), 6.2, 0.3)])
    assert np.all(st0 == -1) and np.all(st1 == 0) and np.array_equal(end1[0], end1[1])
    assert "trial period" in two.stop_text()


def test_the_threaded_flow_releases_the_gil():
    # the columns' kernel once loaded its GIL-holding twin's compilation from numba's cache (both
    # under one name), and the threads ran one at a time: while it runs in a thread, this thread
    # must go on running Python
    import threading
    import time

    from railhunt.dynamics.periodic import flow_end_states, flow_end_states_nogil, no_start
    from railhunt.solver.rk4 import no_check, plain_hook

    def run(n_steps, box=None, kernel=flow_end_states_nogil):
        x0s, out, status = np.array([[2.0, 0.0]]), np.empty((1, 2)), np.zeros(1, dtype=np.int64)
        t0 = time.perf_counter()
        # args (μ, 0): a signature of this test's own, compiled by the GIL-holding kernel first
        kernel(van_der_pol_rhs, plain_hook, no_start, no_check, x0s, 1e3, n_steps, (1.0, 0), out, status)
        if box is not None:
            box.extend([t0, time.perf_counter()])

    run(10, kernel=flow_end_states)
    run(10)                                                    # compiled (or loaded) before the clock runs
    span, stamps = [], []
    worker = threading.Thread(target=run, args=(4_000_000, span))
    worker.start()
    while worker.is_alive():
        stamps.append(time.perf_counter())
    worker.join()
    t0, t1 = span
    inside = np.array([s for s in stamps if t0 < s < t1])
    assert t1 - t0 > 0.05, "the kernel's run is too short to tell"
    assert inside.size > 100, f"this thread ran {inside.size} times during the kernel's {t1 - t0:.2f} s"
    assert np.max(np.diff(np.concatenate([[t0], inside, [t1]]))) < 0.5 * (t1 - t0)


@pytest.mark.parametrize("broyden_iter, predictor", [(0, "tangent"), (-1, "secant"), (-1, "tangent")])
def test_newton_and_chord_correctors_find_the_same_fold(broyden_iter, predictor):
    # the correctors the wagon uses (Newton with fresh Jacobians; chord with a secant predictor, and
    # since 2026-12-22 by default with a tangent one)
    # on the normal form: the fold μ = −1/4 again within 1e-6
    pb = hopf_problem(600)
    orb = find_periodic_orbit(pb, np.array([0.95, 0.0]), 6.0, -0.1)
    br = continue_periodic_orbits(pb, orb, direction=-1, ds=0.05, ds_max=0.1, p_min=-0.3, p_max=0.05, max_points=80,
                                  broyden_iter=broyden_iter, predictor=predictor, max_corrector=60, fast_iter=10,
                                  slow_iter=30)
    first = br.special[0]
    assert first.kind == "fold" and first.located
    assert abs(first.parameter + 0.25) < 1e-6
    if predictor == "tangent":
        assert len(br.folds()) == 1 and br.special[-1].kind == "hopf"
    # (the secant steps through the vanishing orbit at μ = 0 onto the same orbits half a period
    # on; its Hopf end is then only a detected fold)


class CornerProblem:
    """F(u, p) = (p − 1 + 3|u₁| + u₁/10, u₂ − u₁²): the branch p = 1 − 3|u₁| − u₁/10 turns at a corner
    (u₁ = 0, p = 1) through 143°, as a branch of a piecewise-smooth model does where a stick–slip
    transition enters its orbit; no pseudo-arclength step of any size turns it."""

    m = 2
    parameter_scale = 1.0
    parameter_name, parameter_unit = "p", "-"

    def residual(self, u, p):
        return np.array([p - 1.0 + 3.0 * abs(u[0]) + 0.1 * u[0], u[1] - u[0] ** 2])

    def linearize(self, u, p):
        f_u = np.array([[3.0 * np.sign(u[0]) + 0.1, 0.0], [-2.0 * u[0], 1.0]])
        return SimpleNamespace(residual=self.residual(u, p), f_u=f_u, f_p=np.array([1.0, 0.0]), ok=True)

    def u_scale(self, period_scale):
        return np.ones(2)

    def f_scale(self):
        return np.ones(2)


@pytest.mark.parametrize("broyden_iter", [6, -1])
def test_a_corner_of_the_branch_is_passed_by_a_jump(broyden_iter):
    kw = dict(direction=1, ds=0.1, ds_min=1e-3, ds_max=0.2, p_min=-0.5, p_max=2.0, max_points=80, tol=1e-11,
              broyden_iter=broyden_iter, max_corrector=20)
    u0 = np.array([-0.5, 0.25])
    p0 = 1.0 - 1.5 + 0.05
    stuck = continue_branch(CornerProblem(), u0, p0, jump_corners=False, **kw)
    assert stuck.status == "failed" and "smallest step" in stuck.message
    assert 0.99 < stuck.points[-1].parameter < 1.0
    br = continue_branch(CornerProblem(), u0, p0, **kw)
    assert br.status == "ok" and "left the range" in br.message, br.message
    (fold,) = br.folds()
    assert "passed by a jump" in fold.message
    before, after = br.points[fold.index], br.points[fold.index + 1]
    assert before.u[0] < 0 < after.u[0]
    assert abs(fold.parameter - 1.0) < 0.01          # the corner, from the two legs' tangents
    beyond = br.points[fold.index + 1:]
    assert len(beyond) > 5 and beyond[-1].parameter < -0.5
    for pt in beyond:                                 # the other leg, not the first one again
        assert pt.u[0] > 0 and abs(pt.parameter - (1.0 - 3.1 * pt.u[0])) < 1e-9


def test_the_fold_solve_gives_up_where_the_linearisation_is_not_smooth():
    # At the corner of CornerProblem F_u is regular on either side (det 3.1 and −2.9) and never
    # singular: the bordered Newton solve has no root and its residual grows; it stops once the
    # residual fails to halve twice (two linearisations per iteration: 7), instead of 15 iterations
    # (31 linearisations) that end far away.
    from railhunt.dynamics.continuation import locate_fold

    class Counted(CornerProblem):
        n_lin = 0

        def linearize(self, u, p):
            Counted.n_lin += 1
            return super().linearize(u, p)

    for u1 in (-0.01, -0.001, 0.002):
        Counted.n_lin = 0
        _, _, ok, _, msg = locate_fold(Counted(), np.array([u1, u1 ** 2]), 1 - 3 * abs(u1) - 0.1 * u1)
        assert not ok and "not smooth" in msg, msg
        assert Counted.n_lin == 7
    # on the smooth fold of the normal form the same solve converges (test_hopf_normal_form_fold_of_cycles)


def test_crossing_states_reintegrate_between_samples():
    # On the stable cycle of the normal form at μ = −0.1 (radius hopf_snlc_cycle_radius, angular
    # speed 1) sampled every 0.4 s, the crossings of y = 0 upwards are at x = r. Interpolating
    # between samples cuts the circle's chord (x = r·cos 0.2 … r, error up to 2 %); re-integrating
    # from the sample before each crossing at the step 1e-3 s finds r to 1e-6.
    from railhunt.dynamics.periodic import crossing_states, section_crossings

    pb = hopf_problem(600)
    r = hopf_snlc_cycle_radius(-0.1)
    t = np.arange(0.0, 20.0, 0.4) + 0.13
    x = np.column_stack([r * np.cos(t), r * np.sin(t)])
    _, xc_lin = section_crossings(t, x, pb.section, direction=1)
    tc, xc = crossing_states(pb, t, x, -0.1, 1e-3, direction=1)
    assert tc.size == xc_lin.shape[0] == 3
    assert np.max(np.abs(xc_lin[:, 0] - r)) > 1e-3 * r         # what interpolation misses
    assert np.max(np.abs(xc[:, 0] - r)) < 1e-6 and np.max(np.abs(xc[:, 1])) < 1e-6
    assert np.allclose(tc, 2 * np.pi * np.arange(1, 4), atol=1e-6)


def test_residual_scale_sets_the_equation_scales_and_the_arclength():
    # A state given a residual scale 10× its scale: its periodicity equation and its unknown are
    # measured in that size; the section's equation keeps the state scale.
    pb = ShootingProblem(van_der_pol_rhs, lambda mu: (mu,), 2, coordinate_section(2, 1, 0.0), n_steps=100,
                         scale=[1.0, 2.0], residual_scale=[10.0, 2.0])
    assert np.allclose(pb.f_scale(), [10.0, 2.0, 2.0])
    assert np.allclose(pb.u_scale(6.0), [10.0, 2.0, 6.0])


# --- symmetric orbits by the half-period map -------------------------------------------------------
@pytest.mark.parametrize("jac", [None, cubic_wheelset_jac])
def test_symmetric_orbit_by_the_half_period_map(jac):
    # The cubic-spring wheelset is odd, f(−x) = −f(x), so its cycles satisfy x(t + T/2) = −x(t):
    # the fixed point of x0 ↦ R φ(x0, T/2) with R = −I is the orbit of the full-period map, and the
    # full period's multipliers are the squares of the half map's (μ = ν²). Both maps run the same
    # RK4 steps (400 per period), so orbit and period agree to the Newton tolerance and the
    # multipliers to the finite differences' accuracy (central, ε = 1e-6: ~1e-9).
    v = 60.0
    kw = dict(n_steps=400, jac=jac, fd="central", scale=[1e-3, 1e-3, 1e-2, 1e-2], parameter_name="speed")
    full = ShootingProblem(cubic_wheelset_rhs, cubic_wheelset_args, 4, coordinate_section(4, 2, 0.0), **kw)
    half = ShootingProblem(cubic_wheelset_rhs, cubic_wheelset_args, 4, coordinate_section(4, 2, 0.0),
                           symmetry=[-1, -1, -1, -1], **kw)
    r = integrate(cubic_wheelset_rhs, np.array([1e-3, 0.0, 0.0, 0.0]), (0.0, 30.0), dt=1e-3,
                  args=cubic_wheelset_args(v))
    last = r.t > 27.0
    x0, period = orbit_from_trajectory(r.t[last], r.x[last], full.section)
    a = find_periodic_orbit(full, x0, period, v, tol=1e-10)
    b = find_periodic_orbit(half, x0, period, v, tol=1e-10)
    assert a.status == b.status == "ok", (a.message, b.message)
    assert abs(a.period - b.period) < 1e-9 * a.period
    assert np.max(np.abs((a.state - b.state) / full.scale)) < 1e-7
    ma = np.sort_complex(a.multipliers)
    mb = np.sort_complex(b.multipliers)
    assert np.max(np.abs(ma - mb)) < 1e-7
    assert abs(b.trivial_multiplier - 1.0) < 1e-6
    # half the integration per run: the half map's orbit closes after T/2 on the reflected start
    t, x = half.run(b.state, 0.5 * b.period, v, b.period / 400)
    assert np.max(np.abs((x[-1] + b.state) / full.scale)) < 1e-8


def test_symmetric_orbits_under_an_exchange_of_two_oscillators():
    # R exchanges two coupled Van der Pol oscillators (a permutation, not a sign, as the wagon's
    # mirror image exchanges its left and right friction states). The half map finds R's symmetric
    # orbit, the anti-phase cycle, and −R's, the in-phase cycle: each a Van der Pol cycle whose
    # period the small-μ series gives (error O(μ⁶) ≈ 1e-6 here; RK4 at T/2000: ~1e-10).
    mu, k = 0.1, 0.2
    swap = np.zeros((4, 4))
    swap[[0, 1, 2, 3], [2, 3, 0, 1]] = 1.0
    kw = dict(n_steps=2000, parameter_name="mu", fd="central")
    sec = coordinate_section(4, 1, 0.0)

    def args(m):
        return (m, k)

    anti = ShootingProblem(coupled_van_der_pol_rhs, args, 4, sec, symmetry=swap, **kw)
    a = find_periodic_orbit(anti, np.array([2.1, 0.0, -1.8, 0.05]), 5.5, mu, tol=1e-11)
    assert a.status == "ok", a.message
    assert abs(a.period - coupled_van_der_pol_antiphase_period(mu, k)) < 1e-5
    assert np.max(np.abs(a.state[2:] + a.state[:2])) < 1e-9
    inphase = ShootingProblem(coupled_van_der_pol_rhs, args, 4, sec, symmetry=-swap, **kw)
    b = find_periodic_orbit(inphase, np.array([2.1, 0.0, 1.8, 0.05]), 6.2, mu, tol=1e-11)
    assert b.status == "ok", b.message
    assert abs(b.period - van_der_pol_period_small(mu)) < 1e-5
    assert np.max(np.abs(b.state[2:] - b.state[:2])) < 1e-9
    assert abs(a.period - b.period) > 0.5       # two different cycles
    # the whole period's multipliers, μ = ν² of the half map, equal those of the full map
    full = ShootingProblem(coupled_van_der_pol_rhs, args, 4, sec, **kw)
    c = find_periodic_orbit(full, a.state, a.period, mu, tol=1e-11)
    assert c.status == "ok" and abs(c.period - a.period) < 1e-9
    assert np.max(np.abs(np.sort_complex(a.multipliers) - np.sort_complex(c.multipliers))) < 1e-6
    # the symmetric problem's whole period: the symmetric orbit is its root, its monodromy the half
    # map's squared; the symmetric problem itself is left as it was
    whole = anti.whole_period()
    u = anti.pack(a.state, a.period)
    assert whole.symmetry is None and anti.symmetry is not None and whole.n_steps == anti.n_steps
    assert np.max(np.abs(whole.residual(u, mu))) < 1e-9
    assert np.max(np.abs(whole.linearize(u, mu).monodromy - anti.linearize(u, mu).monodromy)) < 1e-5
    assert anti.map_fraction == 0.5 and whole.map_fraction == 1.0


class TwoUnknowns:
    """Two unknowns and a parameter p, unit scales, runs counted (the test problems below)."""

    m = 2
    parameter_scale = 1.0
    parameter_name, parameter_unit = "p", "-"
    n_runs = 0

    def u_scale(self, period_scale):
        return np.ones(2)

    def f_scale(self):
        return np.ones(2)


class WrongSlopeProblem(TwoUnknowns):
    """F(u, p) = (u₁ − p², u₂ − sin p) with its Jacobian's u-block given as −0.2 I instead of I
    (``wrong``): the chord iteration from any predictor then multiplies its error by 6 and fails, as
    the half-period map's chord does in the wagon's friction states. With ``wrong=False`` the same
    roots and the right Jacobian."""

    def __init__(self, wrong):
        self.wrong = wrong
        self.n_runs = 0

    def residual(self, u, p):
        self.n_runs += 1
        return np.array([u[0] - p * p, u[1] - math.sin(p)])

    def linearize(self, u, p):
        f_u = (-0.2 if self.wrong else 1.0) * np.eye(2)
        return SimpleNamespace(residual=self.residual(u, p), f_u=f_u, f_p=np.array([-2 * p, -math.cos(p)]), ok=True)


def test_a_failed_step_is_retried_on_a_problem_with_the_same_roots():
    kw = dict(direction=1, ds=0.1, ds_min=1e-3, ds_max=0.2, p_min=0.0, p_max=1.0, max_points=40, tol=1e-10,
              broyden_iter=-1, max_corrector=30, jump_corners=False, predictor="secant")
    u0, p0 = np.array([0.04, math.sin(0.2)]), 0.2
    alone = continue_branch(WrongSlopeProblem(True), u0, p0, **kw)
    assert alone.status == "failed" and len(alone.points) == 1
    other = WrongSlopeProblem(False)
    br = continue_branch(WrongSlopeProblem(True), u0, p0, retry_problem=other, **kw)
    assert br.status == "ok" and "left the range" in br.message, br.message
    assert f"{len(br.points) - 1} step(s) converged on the whole period" in br.message     # every step
    for pt in br.points:            # roots of the branch's own problem, along the curve
        assert abs(pt.u[0] - pt.parameter ** 2) < 1e-10 and abs(pt.u[1] - math.sin(pt.parameter)) < 1e-10
    assert br.points[-1].parameter > 0.5
    assert br.n_runs >= other.n_runs > 0          # the retry problem's runs are counted


class OffsetSlopeProblem(TwoUnknowns):
    """F(u, p) = (u₁² + p, u₂ − 5 u₁): a fold at p = 0, u = 0, the multiplier exp(u₁ + shift)
    through +1 at u₁ = −shift. The linearisation reports ∂F₁/∂u₁ = 2 u₁ + 2 (2 u₁ the true one), so
    the tangent's parameter component −(2 u₁ + 2) keeps its sign for u₁ > −1 (as on the wagon's
    half-period map, whose tangents miss the fold); the chord corrector still converges."""

    def __init__(self, shift):
        self.shift = shift
        self.n_runs = 0

    def residual(self, u, p):
        self.n_runs += 1
        return np.array([u[0] ** 2 + p, u[1] - 5.0 * u[0]])

    def linearize(self, u, p):
        return SimpleNamespace(residual=self.residual(u, p), f_u=np.array([[2.0 * u[0] + 2.0, 0.0], [-5.0, 1.0]]),
                               f_p=np.array([1.0, 0.0]), ok=True, mu=math.exp(u[0] + self.shift))

    def spectrum(self, lin):
        return np.array([lin.mu])


def test_a_fold_is_found_where_a_multiplier_crosses_one_as_the_parameter_turns():
    from railhunt.dynamics.continuation import FOLD_BY_TURN

    kw = dict(direction=-1, ds=0.1, ds_max=0.3, ds_min=1e-4, p_min=-1.5, p_max=1.0, max_points=40, tol=1e-10,
              jump_corners=False)
    u0 = np.array([-0.5, -2.5])
    br = continue_branch(OffsetSlopeProblem(0.0), u0, -0.25, **kw)
    assert br.status == "ok", br.message
    us = np.array([pt.u[0] for pt in br.points])
    assert us[0] < 0 < us[-1]                                       # the branch went round the fold
    assert all(pt.tangent[-1] < 0 for pt in br.points)              # and the tangents did not see it
    assert [s.kind for s in br.special] == ["fold"], br.special
    fold = br.special[0]
    assert fold.message.startswith(FOLD_BY_TURN) and abs(fold.parameter) < 1e-4
    assert br.points[fold.index].parameter < 0 and not br.points[fold.index + 1].stable
    # the multiplier through +1 away from the turn stays a branch point
    other = continue_branch(OffsetSlopeProblem(0.3), u0, -0.25, **kw)
    kinds = [s.kind for s in other.special]
    assert kinds == ["branch_point"], kinds
    assert abs(other.special[0].parameter + 0.09) < 0.03            # p = −u₁² at u₁ = −0.3


def test_a_crossing_undone_at_the_next_point_is_dropped_with_its_undoing():
    from railhunt.dynamics.continuation import BranchPoint, SpecialPoint

    def branch(counts, crossings):
        br = Branch(parameter_name="p", parameter_unit="-")
        for k, n in enumerate(counts):
            br.points.append(BranchPoint(float(k), np.zeros(1), np.zeros(2), 1.0, 1, 0.0, 1.0, np.zeros(0), n == 0, n))
        br.special = [SpecialPoint(kind, k, k + 0.5, np.zeros(1), False, math.nan) for kind, k in crossings]
        return br

    # one orbit with a multiplier outside: both crossings are noise; a real loss of stability stays
    br = branch([0, 0, 1, 0, 0, 0, 1, 1, 1], [("branch_point", 1), ("branch_point", 2), ("torus", 5)])
    assert br.drop_isolated_crossings() == 2
    assert [(s.kind, s.index) for s in br.special] == [("torus", 5)]
    # a fold from the tangents stays even where the count flickers
    br = branch([0, 0, 1, 0, 0], [("fold", 1), ("branch_point", 2)])
    assert br.drop_isolated_crossings() == 1 and [s.kind for s in br.special] == ["fold"]

def test_symmetry_input_errors():
    from railhunt.errors import RailhuntInputError

    with pytest.raises(RailhuntInputError, match="symmetry"):
        ShootingProblem(cubic_wheelset_rhs, cubic_wheelset_args, 4, coordinate_section(4, 2), symmetry=[1, -1])
    with pytest.raises(RailhuntInputError, match="symmetry"):
        ShootingProblem(cubic_wheelset_rhs, cubic_wheelset_args, 4, coordinate_section(4, 2), symmetry=[1, -1, 0.5, 1])
    cycle = np.zeros((4, 4))
    cycle[[0, 1, 2, 3], [1, 2, 0, 3]] = 1.0          # a permutation, but R² ≠ I
    with pytest.raises(RailhuntInputError, match="signed permutation"):
        ShootingProblem(cubic_wheelset_rhs, cubic_wheelset_args, 4, coordinate_section(4, 2), symmetry=cycle)
    with pytest.raises(RailhuntInputError, match="exchanges a fixed state"):
        ShootingProblem(coupled_van_der_pol_rhs, lambda m: (m, 0.2), 4, coordinate_section(4, 1),
                        symmetry=np.eye(4)[[2, 3, 0, 1]], fixed=[0])


def test_a_crossing_counts_only_beyond_the_stability_tolerance():
    # Multipliers of sticking friction states lie at 1 ± rounding (the Y25's small cycle: 30 of
    # them, 1 ± 1e-9): their passing of |μ| = 1 is no crossing. A complex pair from 0.990 to
    # 1.0038 (the small cycle's torus bifurcation, tolerance 2e-3) is one.
    from railhunt.dynamics.continuation import _classify

    pair_a, pair_b = 0.990 * np.exp(0.37j), 1.0038 * np.exp(0.32j)
    mu_a = np.array([1 + 1e-9, 1 - 1e-9, pair_a, np.conj(pair_a), 0.5])
    mu_b = np.array([1 - 1e-9, 1 + 1e-9, pair_b, np.conj(pair_b), 0.5])
    assert _classify(mu_a, mu_b, 2e-3) == [("torus", 2)]
    # without a tolerance the rounding counts, as it did before
    assert [k for k, _ in _classify(mu_a, mu_b, 0.0)] == ["branch_point", "branch_point", "torus"]
    # a real multiplier from just inside the tolerance to beyond it crosses
    assert _classify(np.array([1.001]), np.array([1.01]), 2e-3) == [("branch_point", 0)]


@pytest.mark.parametrize("stable", [True, False])
def test_perturbation_growth_gives_the_closed_form_multipliers(stable):
    # r' = μr + r³ − r⁵ at μ = −0.24: the cycles r² = 0.6 (stable) and 0.4 (unstable) have the radial
    # multipliers exp((2r² − 4r⁴)2π) = 0.2214 and 2.733. A perturbation of 1e-6 along the nontrivial
    # eigenvector, followed return by return on the shooting map, decays or grows by that factor.
    from railhunt.dynamics.growth import GROWN_FACTOR, perturbation_growth

    pb, mu = hopf_problem(), -0.24
    r = hopf_snlc_cycle_radius(mu, stable=stable)
    orb = find_periodic_orbit(pb, np.array([r, 0.0]), 2 * math.pi, mu)
    assert orb.status == "ok", orb.message
    exact = math.exp((2 * r * r - 4 * r ** 4) * 2 * math.pi)
    g = perturbation_growth(pb, pb.pack(orb.state, orb.period), mu, size=1e-6, periods=8)
    assert abs(abs(g.multiplier) - exact) < 1e-6 * exact
    assert np.all(np.abs(g.rates - exact) < 1e-4 * exact), (g.rates, exact)
    assert g.status == ("decaying" if stable else "growing"), g.message
    if not stable:                                  # the fit stops where the motion left the orbit
        assert np.nanmax(g.distances) > GROWN_FACTOR
    ds = g.to_xarray()
    assert ds["distance"].shape == (2, 8) and ds.attrs["status"] == g.status
    fig = g.plot()
    assert fig.axes[0].get_yscale() == "log"


def test_perturbation_growth_bad_inputs_are_one_line_errors():
    from railhunt.dynamics.growth import perturbation_growth
    from railhunt.errors import RailhuntInputError

    pb, mu = hopf_problem(), -0.24
    u = np.array([math.sqrt(0.6), 0.0, 2 * math.pi])
    for kw, words in (({"size": 0.0}, "size"), ({"periods": 1}, "periods"),
                      ({"direction": np.zeros(2)}, "direction"), ({"direction": np.array([0.0, 1.0])}, "section")):
        with pytest.raises(RailhuntInputError, match=words):
            perturbation_growth(pb, u, mu, **kw)
    # a point that is not on an orbit of the map (the origin is a stationary point: no returns)
    with pytest.raises(RailhuntInputError, match="not a periodic orbit"):
        perturbation_growth(pb, np.array([0.0, 0.0, 2 * math.pi]), mu, direction=np.array([1.0, 0.0]))


def test_the_return_map_multipliers_ignore_errors_along_the_flow():
    # A monodromy with multipliers 1 (along f), 0.9 and 0.5, and the same matrix with an error
    # along the flow's image, M + δ f gᵀ: its trivial multiplier moves to 1 + δ gᵀf = 1.3 (as on the
    # wagon's dry-friction map, docs/continuation.md) and can be counted; the return map of the
    # section, (I − f nᵀ/(nᵀf)) M on nᵀx = 0, is the same for both: 0.9 and 0.5.
    from railhunt.dynamics.periodic import Linearization, floquet_split, poincare_jacobian

    rng = np.random.default_rng(3)
    f = np.array([0.3, 1.0, -0.2])
    basis = np.column_stack([f, rng.normal(size=3), rng.normal(size=3)])
    m = basis @ np.diag([1.0, 0.9, 0.5]) @ np.linalg.inv(basis)
    g = rng.normal(size=3)
    bad = m + (0.3 / (g @ f)) * np.outer(f, g)
    normal = np.array([0.0, 1.0, 0.0])          # a coordinate section the flow crosses (f·n = 1)
    assert np.max(np.abs(np.linalg.eigvals(bad))) > 1.29
    for mono in (m, bad):
        q, pr = poincare_jacobian(mono, f, normal)
        assert q.shape == (3, 2) and np.allclose(normal @ q, 0.0)
        assert np.allclose(np.sort(np.linalg.eigvals(pr).real), [0.5, 0.9], atol=1e-12)
        lin = Linearization(np.zeros(4), np.zeros((4, 4)), np.zeros(4), mono, np.zeros(3), vector_field=f)
        rest, _, _ = floquet_split(lin, np.ones(3), normal)
        assert np.allclose(np.abs(rest), [0.9, 0.5], atol=1e-12)
    assert poincare_jacobian(m, np.array([1.0, 0.0, 0.0]), normal) is None     # the flow along the section


# --- the quality of a finished branch (issue 25: a branch at the map's noise must not end "ok") ----------
def test_a_branch_that_barely_advances_ends_with_a_warning(hopf_branch):
    # The normal form's branch from μ = −0.1 towards −0.3 in steps of 1e-4: three points cover
    # 2e-4 of the 0.2 requested (0.1 %), so the branch ends with a warning that says so; the same
    # branch in ordinary steps (the fixture: through the fold to the Hopf point) ends "ok".
    pb, orb, full = hopf_branch
    assert full.status == "ok", full.message
    br = continue_periodic_orbits(pb, orb, direction=-1, ds=1e-4, ds_max=1e-4, p_min=-0.3, p_max=0.05,
                                  max_points=3)
    assert br.status == "warning", br.message
    assert br.message.startswith("warning: 3 points") and "of the 0.2 requested" in br.message, br.message


def _impact_vdp_branch(c, max_points=4):
    """Van der Pol against a one-sided stop with viscous damping c (IMPACT_VAN_DER_POL): the cycle
    an error-controlled simulation settles on, converged on the fixed-step RK4 map and followed in
    μ from 1."""
    from railhunt.dynamics.periodic import section_crossings
    from railhunt.dynamics.systems_periodic import IMPACT_VAN_DER_POL, impact_van_der_pol_rhs

    mu0, gap, k, _ = IMPACT_VAN_DER_POL
    pb = ShootingProblem(impact_van_der_pol_rhs, lambda mu: (mu, gap, k, c), 2, coordinate_section(2, 1, 0.0),
                         n_steps=2000, parameter_name="mu")
    r = integrate(impact_van_der_pol_rhs, np.array([0.5, 0.0]), (0.0, 200.0), method="dopri5", rtol=1e-10,
                  atol=1e-12, args=(mu0, gap, k, c), t_eval=np.arange(150.0, 200.0, 1e-3))
    # an attractor of the true system: the error-controlled run's crossings repeat to 1e-6 (its
    # Lyapunov exponent with error control is 0: tests/test_analysis_chaos.py)
    _, xc = section_crossings(r.t, r.x, pb.section, direction=1)
    assert np.max(np.ptp(xc[-5:], axis=0)) < 1e-6
    x0, t0 = orbit_from_trajectory(r.t, r.x, pb.section)
    orb = find_periodic_orbit(pb, x0, t0, mu0, tol=1e-6)
    assert orb.status == "ok", orb.message
    assert np.max(np.abs(orb.state - xc[-1])) < 1e-3          # the map's orbit is that cycle
    return continue_periodic_orbits(pb, orb, direction=1, ds=0.05, ds_max=0.2, p_min=0.5, p_max=3.0,
                                    max_points=max_points, tol=1e-6, attractor_start=True)


def test_an_attractor_with_multipliers_outside_the_unit_circle_ends_with_a_warning():
    # The Kelvin–Voigt stop's force jumps by c·x' when the contact closes, and the fixed-step map
    # then misses the jump's saltation: the cycle the simulation settled on (stable) comes out with
    # a multiplier of ~9 (measured: 9.05 at every difference step from 1e-8 to 1e-6), the branch
    # counts it unstable and would end "ok". With c = 0 the force is continuous: every multiplier
    # inside the unit circle, "ok".
    kv = _impact_vdp_branch(20.0)
    assert np.max(np.abs(kv.points[0].spectrum)) > 5.0
    assert kv.status == "warning", kv.message
    assert "attractor" in kv.message and "outside the unit circle" in kv.message, kv.message
    smooth = _impact_vdp_branch(0.0)
    assert np.max(np.abs(smooth.points[0].spectrum)) < 1.0
    assert smooth.status == "ok", smooth.message


class NoisySpectrumLine:
    """F(u, p) = u − p (the branch u = p), with a "spectrum" that is a smooth function of p or, with
    ``noisy``, noise of 5–40 (pseudo-random in p), as the Kelvin–Voigt wagon's map gave its orbits."""

    m = 1
    parameter_scale = 1.0
    parameter_name, parameter_unit = "p", "-"
    stability_tol = 0.02

    def __init__(self, noisy):
        self.noisy = noisy

    def residual(self, u, p):
        return np.array([u[0] - p])

    def linearize(self, u, p):
        return SimpleNamespace(residual=self.residual(u, p), f_u=np.eye(1), f_p=np.array([-1.0]), ok=True, p=p)

    def spectrum(self, lin):
        p = lin.p
        level = 5.0 + 35.0 * ((math.sin(1e5 * p) + 1.0) / 2.0) if self.noisy else 10.0 + 5.0 * p
        return np.array([complex(level)])

    def u_scale(self, period_scale):
        return np.ones(1)

    def f_scale(self):
        return np.ones(1)


def test_huge_scattered_multipliers_end_with_a_warning():
    # 30 points 5e-4 apart on a range of 1: multipliers that jump between 5 and 40 from one point
    # to the next are no resolved spectrum (warning, naming them); the same steps with a smooth
    # spectrum of 10–10.1 end "ok". (The branch covers 1.5 % of the range: no warning for that.)
    kw = dict(direction=1, ds=5e-4, ds_min=1e-4, ds_max=5e-4, p_min=-1.0, p_max=1.0, max_points=30, tol=1e-12)
    calm = continue_branch(NoisySpectrumLine(False), np.array([0.0]), 0.0, **kw)
    assert calm.status == "ok", calm.message
    noisy = continue_branch(NoisySpectrumLine(True), np.array([0.0]), 0.0, **kw)
    assert noisy.status == "warning", noisy.message
    assert "not resolved: huge and scattered" in noisy.message, noisy.message


def test_a_cluster_of_folds_is_not_ok():
    # the Y25's branch from 30 m/s turned 8 times between 19.00 and 19.11 m/s (a zig-zag across a
    # non-smooth stretch) and went on, stable, to 17.17 m/s: such folds are not resolved
    from railhunt.dynamics.continuation import Branch, BranchPoint, SpecialPoint, branch_quality

    pts = [BranchPoint(v, np.zeros(2), np.zeros(3), 0.1, 3, 1e-5, 1e3, np.array([0.9]), True, 0)
           for v in np.linspace(29.0, 17.2, 30)]

    def quality(fold_speeds):
        br = Branch(points=pts, special=[SpecialPoint("fold", 1, v, np.zeros(2), True, 1e-8) for v in fold_speeds])
        return branch_quality(br, p0=29.0, direction=-1, p_min=10.0, p_max=29.0)

    doubts = quality([19.0, 19.05, 19.1, 19.11])
    assert len(doubts) == 1 and "4 folds within" in doubts[0] and "zig-zag" in doubts[0]
    assert quality([19.0, 25.0, 28.0]) == [] and quality([19.0, 19.05]) == []


def test_an_orbit_within_the_tolerance_of_the_unit_circle_is_undetermined(tmp_path):
    # The normal form's nontrivial multiplier is exp((2r² − 4r⁴)T) exactly: 1 at the fold (r² = 1/2)
    # and at the Hopf point (r = 0). With the multipliers resolved to ±0.05 the orbits whose exact
    # multiplier lies within 0.05 of 1 are neither stable nor unstable, and every output says so.
    from railhunt.dynamics.periodic import stability_class

    pb = hopf_problem(400)
    pb.stability_tol = 0.05
    r = hopf_snlc_cycle_radius(-0.1, stable=True)
    orb = find_periodic_orbit(pb, np.array([r + 0.01, 0.0]), 6.0, -0.1)
    br = continue_periodic_orbits(pb, orb, direction=-1, ds=0.05, ds_max=0.1, p_min=-0.3, p_max=0.05, max_points=60)
    seen = set()
    for pt in br.points:
        rr = abs(pt.u[0])
        mu = math.exp((2 * rr * rr - 4 * rr ** 4) * 2 * math.pi)
        if abs(abs(mu) - 1.0) < 0.05 - 1e-3:
            assert pt.stability == "undetermined" and not pt.stable, (pt.parameter, mu)
        elif mu < 0.95 - 1e-3:
            assert pt.stability == "stable" and pt.stable and pt.n_unstable == 0
        elif mu > 1.05 + 1e-3:
            assert pt.stability == "unstable" and not pt.stable and pt.n_unstable == 1
        seen.add(pt.stability)
    assert seen == {"stable", "unstable", "undetermined"}
    n = br.stability_counts()
    assert n["undetermined"] >= 1 and sum(n.values()) == len(br.points)
    assert br.summary()["stability"] == n and br.summary()["stability_tol"] == 0.05
    ds = br.to_xarray()
    assert list(ds["stability"].values) == [pt.stability for pt in br.points]
    assert int(ds["stable"].sum()) == n["stable"]
    br.to_csv(tmp_path / "b.csv")
    rows = [ln.split(",") for ln in (tmp_path / "b.csv").read_text().splitlines()]
    col = rows[0].index("stability")
    assert [r[col] for r in rows[1:]] == [pt.stability for pt in br.points]
    assert all(r[rows[0].index("stable")] == "0" for r in rows[1:] if r[col] == "undetermined")
    fig = br.plot()
    assert f"({n['stable']} stable, {n['undetermined']} undetermined)" in fig.axes[0].get_title()
    assert any(t.get_text() == "orbits (undetermined)" for t in fig.axes[0].get_legend().get_texts())
    # kept through a checkpoint
    br.save_checkpoint(tmp_path / "ck.npz", "s")
    back = Branch.load_checkpoint(tmp_path / "ck.npz", "s")
    assert [pt.stability for pt in back.points] == [pt.stability for pt in br.points]
    assert back.stability_tol == 0.05
    # the verdict itself, the trivial multiplier already removed
    assert stability_class(np.array([0.9, 0.2]), 0.05) == "stable"
    assert stability_class(np.array([1.0014, 0.2]), 0.01) == "undetermined"
    assert stability_class(np.array([0.991, 0.2]), 0.01) == "undetermined"
    assert stability_class(np.array([1.011, 0.2]), 0.01) == "unstable"
    assert stability_class(np.array([np.nan, 0.2]), 0.01) == "undetermined"
    assert stability_class(np.zeros(0), 0.01) == "undetermined"
