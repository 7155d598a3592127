"""The one chain of continuation (railhunt.studies.vehicle_continuation) and the edge orbit
(railhunt.studies.edge_orbit) on the Y25 wagon, the vehicle with dry friction and elastic wheels:
its start orbit and multipliers, its mirror image, the map step, a branch in a parameter, the
torus bifurcation of its small cycle, the fold of its large cycle and the unstable cycle between
rest and the large cycle.

`railhunt continue` runs the same chain; its options, start and corners are tested in
tests/test_continue_command.py, the Cooperrider car's branches in tests/test_vehicle_continuation.py.

The orbit at V0 = 29 m/s (a 20 s settling run, Newton's method on 97 unknowns, one linearisation and
a 20 s simulation: ~40 s) runs by default; the branch is marked slow.
"""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from railhunt.studies import vehicle_continuation as VC

#: The speed of the start cycle [m/s]. Until issue 25 it was 30 m/s; with the creep coefficients of
#: the elastic normal force the motion settled there does not repeat well enough for Newton's method
#: (period scatter 2.5e-4 s over 20 s, measured; also at 28 m/s), while at 29 m/s it repeats to
#: 4.5e-6 s (and at 27 m/s to 7.6e-6 s).
V0 = 29.0
#: Start data of the tests below (tests/data/README.md): orbits of the Y25's branches, computed
#: with the section of bogie 1 through the track centre, which their checkpoints do not name.
DATA = Path(__file__).parent / "data" / "y25"
DATA_SECTION = "bogie1_y"


@pytest.fixture(scope="module")
def wagon():
    # the default Y25 (Hunt–Crossley contact, which the branch of cycles needs: docs/continuation.md)
    from railhunt.cli_vehicle import load_model

    return load_model(None)


@pytest.fixture(scope="module")
def settings(wagon):
    return VC.branch_settings(wagon)


@pytest.fixture(scope="module")
def start_cycle(wagon, settings):
    return VC.start_orbit(wagon, V0, settings)


def test_the_start_settings_are_the_branch_of_the_y25(wagon, settings):
    # the map of the cycles below: RK4 with the rate law at 0.14 ms, tolerance 1e-4, 20 s settling
    assert (settings.method, settings.dt, settings.tol, settings.settle) == ("rk4", 1.4e-4, 1e-4, 20.0)
    assert wagon.params.contact.normal_damping_law == "hunt_crossley"


def test_wagon_orbit_at_the_start_speed(wagon, start_cycle):
    # The elastic wagon's hunting cycle at V0 (Hunt–Crossley contact), settled and converged by
    # Newton on the shooting map (RK4 at 0.14 ms, section: bogie 1 through the track centre).
    from railhunt.dynamics.periodic import section_crossings
    from railhunt.studies.simulate import simulate_vehicle

    st = start_cycle
    orb, sh = st.orbit, st.shooting
    assert orb.status == "ok", orb.message
    assert st.section == "bogie1_y" and st.dt == 1.4e-4
    # the residual, recomputed from the orbit's state with a fresh run of the flow map, is below the
    # tolerance on the equation scales (residual_scales: tol of each state's half amplitude or 5 σ of
    # its scatter on the settled motion)
    r = sh.residual(sh.pack(orb.state, orb.period), V0)
    assert np.max(np.abs(r / sh.f_scale())) < 1e-4
    # Newton's method goes on to 1e-5 on the same map, and then every body's lateral displacement
    # repeats after one period to 1 µm (its motion: 6–9 mm). (At 1e-4 it need not: wheelsets 2 and
    # 4 may keep 5 σ of their settled scatter, up to 4 µm; measured 2 µm at the 0.14 ms map step.)
    from railhunt.dynamics.periodic import find_periodic_orbit

    sh.workers = 2
    fine = find_periodic_orbit(sh, orb.state, orb.period, V0, tol=1e-5, measure=False)
    sh.workers = 1
    assert fine.status == "ok", fine.message
    closure = sh.obs_matrix @ (sh.flow(fine.state[None, :], fine.period, V0)[0][0] - fine.state)
    assert np.max(np.abs(closure)) < 1e-6, closure
    # the reported bodies (the leading wheelset and the frame of each bogie) on the flange cycle
    assert sh.obs_names == ["wheelset1_y", "bogie1_y", "wheelset3_y", "bogie2_y"]
    assert np.all(orb.oscillation > 5e-3)
    # the period against the production integrator (split scheme at its automatic step): the
    # spacing of bogie 1's centre crossings over the last 10 s of a separate 20 s run, within 1 %
    run = simulate_vehicle(wagon, V0, 20.0)
    last = run.t >= 10.0
    tc, _ = section_crossings(run.t[last], run.states[last], sh.section, direction=1)
    assert abs(orb.period - np.mean(np.diff(tc))) < 0.01 * orb.period


def test_wagon_orbit_multipliers_are_resolved(start_cycle):
    # With the Hunt–Crossley contact the shooting map of the flange cycle has no expanding
    # direction: the cycle the simulation settled on has every multiplier inside the unit circle
    # (difference step 1e-6), and at a step 100 times larger none is outside by more than the
    # Kolsch elements' kinks allow (measured 1.028, a primary friction state; 0.989 at 1e-6). (With
    # the default Kelvin–Voigt law "multipliers" of 20-60 that change with the step: the slow test below.)
    # The multipliers are the return map's (floquet_split with the section, as the orbits count
    # them): the monodromy's own trivial multiplier is not resolved on this map (0.90 at the
    # 0.1 ms step, 1.31 at 0.14 ms; docs/continuation.md).
    from railhunt.dynamics.periodic import floquet_split

    orb, sh = start_cycle.orbit, start_cycle.shooting
    u = sh.pack(orb.state, orb.period)
    top = []
    for eps in (1e-6, 1e-4):
        sh.fd_eps = eps
        rest, _, _ = floquet_split(sh.linearize(u, V0), sh.scale[sh.active], sh.section.normal[sh.active])
        top.append(np.abs(rest)[:4])
    sh.fd_eps = 1e-6
    assert np.all(top[0] < 1.0), top[0]
    assert np.all(top[1] < 1.05), top[1]
    # the two largest, the pivots' pitch friction (~0.99), at both steps
    assert all(np.min(np.abs(top[1] - m)) < 0.01 for m in top[0][:2]), top


def test_the_wagon_is_its_own_mirror_image(wagon, start_cycle):
    # The symmetric orbits rest on φ(Rx) = R φ(x) for the compiled flow map itself, not only on the
    # right-hand side that mirror_symmetry checks at one state: R flips the lateral states and exchanges
    # left and right friction states, and over a whole period on the flange cycle at V0 (contact
    # on both flanges, friction elements slipping and sticking) the map commutes with it to
    # round-off. The cycle is itself symmetric: half a period on, the wagon is its mirror image.
    r = VC.branch_mirror(wagon, True)
    names = [row[0] for row in wagon.state_table()]
    assert np.array_equal(r @ r, np.eye(len(names)))
    left, right = names.index("K_primary_ws1_left_y"), names.index("K_primary_ws1_right_y")
    assert r[left, right] == -1.0 and r[right, left] == -1.0      # exchanged, and along y: flipped
    left_x, right_x = names.index("K_primary_ws1_left_x"), names.index("K_primary_ws1_right_x")
    assert r[left_x, right_x] == 1.0
    assert r[names.index("wheelset1_y"), names.index("wheelset1_y")] == -1.0
    assert r[names.index("wheelset1_z"), names.index("wheelset1_z")] == 1.0
    orb, sh = start_cycle.orbit, start_cycle.shooting
    x = np.stack([orb.state, r @ orb.state])
    end, status = sh.flow(x, orb.period, V0)
    assert np.all(status == 0)
    assert np.max(np.abs(end[1] - r @ end[0]) / sh.scale) < 1e-9
    assert np.max(np.abs(end[1] - end[0]) / sh.scale) > 1.0          # and the two runs differ
    sym = VC.branch_shooting(wagon, VC.branch_settings(wagon), period=orb.period, section=start_cycle.section,
                             scale=sh.scale, dt=start_cycle.dt, residual_scale=sh.residual_scale, n_steps=sh.n_steps,
                             symmetry=r)
    # the full orbit converged to 1e-4 of its half amplitudes; on the half map its residual was
    # 3e-5–8e-5 at 17.25–19 m/s (2026-12-22); an asymmetric cycle's is of order 1
    assert np.max(np.abs(sym.residual(sym.pack(orb.state, orb.period), V0) / sym.f_scale())) < 1e-3


def test_wagon_branch_in_the_creep_friction_coefficient(wagon, start_cycle):
    # Continuation in a parameter at a fixed speed (the same code as in the speed): from the V0
    # cycle, the wheel–rail friction coefficient μ = 0.3 → 0.29. The orbit it reaches is periodic on
    # the wagon assembled anew with that μ (its own shooting map, the branch's step count and
    # scales), and not on the wagon at μ = 0.3.
    from railhunt.vehicle.wagon import WagonModel

    key = "contact.friction_coefficient"
    br = VC.vehicle_parameter_branch(wagon, parameter=key, to_value=0.29, speed=V0, x0=start_cycle.orbit.state,
                                     settle=4.0, max_points=2)
    assert br.status == "ok", br.message
    assert br.parameter_name == key and br.parameter_unit == "-" and br.extra["speed"] == V0
    last = br.points[-1]
    assert 0.29 <= last.parameter < 0.3

    def closure(model):
        sh = VC.resumed_shooting(model, VC.branch_settings(model), br.extra)
        sh.base = br.base.copy()
        return float(np.max(np.abs(sh.residual(last.u, V0) / sh.f_scale())))

    assert closure(WagonModel(wagon.params.replace(**{key: float(last.parameter)}))) < 1e-4
    assert closure(wagon) > 1e-3


@pytest.mark.skip(reason="start data of the model before issue 25 (creep coefficients with the whole normal force): "
                         "its orbits are not orbits of today's map (the branch stops at once); to regenerate on "
                         "today's model with the command in the data file's source (the jump itself: "
                         "tests/test_continuation.py::test_a_corner_of_the_branch_is_passed_by_a_jump)")
def test_the_second_fold_is_passed_by_a_jump(wagon):
    # At 17.5185 m/s the wagon's unstable branch turns at a fold that no pseudo-arclength step
    # turns (docs/continuation.md). Resumed from the last two orbits before it (the checkpoint of
    # the command in the data file's source), the continuation fails at the smallest step, finds
    # the other leg at a speed just before the turn, and it is a fold: the one real multiplier
    # outside the unit circle (1.3) is inside on the other leg.
    from railhunt.dynamics.continuation import Branch, continue_periodic_orbits

    saved = Branch.load_checkpoint(DATA / "orbits_before_the_second_fold.npz")
    ex = saved.extra
    settings = VC.branch_settings(wagon, dt=1e-4)        # the data's map: RK4 at 0.1 ms
    sh = VC.resumed_shooting(wagon, settings, ex, section=DATA_SECTION)
    a, b = saved.points
    br = continue_periodic_orbits(sh, None, restored=saved, ds_min=0.05, ds_max=20.0, p_min=15.0, p_max=20.0,
                                  max_points=3, tol=1e-4, predictor="secant", **settings.corrector(), locate=False,
                                  locate_floquet=False, period_scale=ex["period_scale"])
    assert len(br.points) == 3, br.message
    (fold,) = br.folds()
    assert "passed by a jump" in fold.message and fold.index == 1
    far = br.points[2]
    assert far.parameter < b.parameter
    # a periodic orbit of the map that runs: the residual recomputed by a fresh run
    assert np.max(np.abs(sh.residual(far.u, far.parameter) / sh.f_scale())) < 1e-4
    # not the orbit the branch came from at that speed, and near the turn
    d = lambda x, y: np.max(np.abs((x - y)[:-1] / sh.u_scale(x[-1])[:-1]))
    assert d(far.u, a.u) > 0.2 * d(b.u, a.u) and d(far.u, b.u) < 4 * d(b.u, a.u)
    assert b.n_unstable == 1 and abs(b.spectrum).max() > 1.1
    # no multiplier outside the circle; the sticking friction states sit on it (1 ± 1e-4), so the
    # verdict is "undetermined", not "stable" (dynamics.periodic.stability_class)
    assert far.n_unstable == 0 and far.stability == "undetermined"


def test_the_small_cycle_loses_its_stability_at_a_torus_bifurcation(wagon):
    # The small (tread) cycle born at the linear critical speed: on the shooting map its
    # multipliers are resolved to ~5e-4, and a complex pair leaves the unit circle at ~52.4 m/s
    # (docs/continuation.md, "The small cycle"; the ramp's second saddle node 52.62 ± 0.33 m/s on
    # this model). Resumed from the orbits at 51.28 and 52.1995 m/s (|μ| = 0.983 and 0.9968 at
    # ±0.39 and ±0.33 rad), one step of the continuation crosses it: a torus bifurcation between the two orbits, and none of the 31
    # multipliers of sticking friction states at 1 ± 1e-4 counted as a crossing.
    from railhunt.dynamics.continuation import Branch, continue_periodic_orbits

    saved = Branch.load_checkpoint(DATA / "small_cycle_before_the_torus.npz")
    ex = saved.extra
    # the problem as a resumed branch rebuilds it, with the arclength scales of the run it resumes, on
    # the data's map (RK4 at 0.1 ms) with the small cycle's multipliers resolved to 2e-3
    # (`railhunt continue --perturb-y 0.1 --settle 60 --stability-tol 2e-3`, docs/continuation.md)
    settings = VC.branch_settings(wagon, dt=1e-4, stability_tol=2e-3)
    sh = VC.resumed_shooting(wagon, settings, ex, section=DATA_SECTION)
    assert np.array_equal(sh.arclength_scale, ex["arclength_scale"])
    a = saved.points[-1]
    br = continue_periodic_orbits(sh, None, restored=saved, ds_min=0.05, ds_max=20.0, p_min=48.0, p_max=60.0,
                                  max_points=3, tol=1e-4, predictor="secant", **settings.corrector(),
                                  locate_floquet=False, period_scale=ex["period_scale"])
    assert len(br.points) == 3, br.message
    b = br.points[2]
    assert b.parameter > a.parameter + 0.2
    # a periodic orbit of the map that runs: the residual recomputed by a fresh run
    assert np.max(np.abs(sh.residual(b.u, b.parameter) / sh.f_scale())) < 1e-4

    def pair(pt):       # the complex pair of largest modulus away from the neutral multipliers
        mu = pt.spectrum[(np.abs(pt.spectrum - 1) > 1e-3) & (np.abs(pt.spectrum.imag) > 1e-3)]
        return mu[np.argmax(np.abs(mu))]
    assert a.n_unstable == 0 and abs(pair(a)) < 1.0 and b.stability == "unstable" and b.n_unstable == 2
    assert abs(pair(b)) > 1.002
    assert 0.2 < abs(np.angle(pair(b))) < 0.45
    assert np.sum(np.abs(np.abs(b.spectrum) - 1) < 1e-3) >= 20          # the sticking friction states
    kinds = [s.kind for s in br.special]
    assert kinds == ["torus"], kinds
    assert a.parameter < br.special[0].parameter < b.parameter


@pytest.mark.slow
def test_wagon_branch_in_mu_meets_the_ramp(wagon):
    # Two ways to the edge of the large cycle in the (μ, V) plane: at 18 m/s the branch in the
    # creep law's μ, followed down from 0.3, is stable to some μ_end and then loses its stability;
    # the nonlinear critical speed (every cycle followed down in speed and its end bisected) at
    # μ_end must find the cycle's end at 18 m/s (within the 0.2 m/s). Measured with the
    # Y25's former ramp and bisection: stable to μ = 0.2229, a complex pair through the unit
    # circle at 0.2222; ramp and bisection at μ = 0.222: 18.01 ± 0.04 m/s (docs/continuation.md).
    from railhunt.studies.vehicle_hunting import nonlinear_critical_speed
    from railhunt.vehicle.wagon import WagonModel

    key = "contact.friction_coefficient"
    br = VC.vehicle_parameter_branch(wagon, parameter=key, to_value=0.15, speed=18.0, enter_speed=30.0,
                                     max_points=40)
    # no multiplier shown outside the circle (the sticking friction states keep the verdict at
    # "undetermined", dynamics.periodic.stability_class)
    stable = [pt.parameter for pt in br.points if pt.n_unstable == 0]
    assert br.points[0].n_unstable == 0 and not all(pt.n_unstable == 0 for pt in br.points), br.message
    mu_end = min(stable)
    assert 0.15 < mu_end < 0.29
    ncs = nonlinear_critical_speed(WagonModel(wagon.params.replace(**{key: mu_end})), 30.0, 10.0, tol=0.1)
    assert abs(ncs.critical_speed - 18.0) < 0.2, (mu_end, ncs.message)


@pytest.mark.slow
def test_kelvin_voigt_contact_breaks_the_map(wagon):
    # The evidence for the damping law (docs/continuation.md): the same cycle with N = C δ^1.5 + c δ̇
    # (which the simulation settles on) has finite-difference "multipliers" far outside the unit
    # circle that change with the difference step; on the Hunt–Crossley map they are below 1.05
    # and agree (test_wagon_orbit_multipliers_are_resolved). Measured 2026-12-22, the three largest
    # |μ| at steps 1e-6, 1e-5, 1e-4: (63.3, 1.07, 1.07), (68.0, 47.8, 5.2), (63.8, 20.1, 3.7) on the
    # 0.14 ms map; (86.7, 8.7, 1.5), (50.9, 14.2, 1.8), (23.5, 14.9, 14.9) on the 0.1 ms map.
    from railhunt.cli_vehicle import load_model

    kv = load_model(None, ["contact.normal_damping_law=kelvin_voigt"])
    settings = VC.branch_settings(kv)
    assert settings.tol == 2e-3                             # the Kelvin–Voigt contact's corrector tolerance
    st = VC.start_orbit(kv, 30.0, settings, workers=2)
    sh = st.shooting
    u = sh.pack(st.orbit.state, st.orbit.period)
    top = []
    for eps in (1e-6, 1e-5, 1e-4):
        sh.fd_eps = eps
        top.append(np.sort(np.abs(np.linalg.eigvals(sh.linearize(u, 30.0).monodromy)))[::-1][:3])
    top = np.array(top)
    assert np.all(top[:, 0] > 5.0), top
    spread = max(np.max(np.abs(a - b)) for a in top for b in top)
    assert spread > 1.0, top


#: The map steps of the convergence tests: the default (FRICTION_FLOW), the small cycle's 0.1 ms and
#: two finer ones [s].
MAP_STEPS = (VC.FRICTION_FLOW["elastic"][1], 1e-4, 5e-5, 2.5e-5)


@pytest.fixture(scope="module")
def orbits_by_step(wagon, settings):
    # the cycle at V0, settled and converged on the shooting map at each of MAP_STEPS
    return {dt: VC.start_orbit(wagon, V0, replace(settings, dt=dt), workers=2) for dt in MAP_STEPS}


@pytest.mark.slow
def test_the_wagon_orbit_converges_in_the_map_step(wagon, orbits_by_step):
    # FRICTION_FLOW's claim for its map (0.14 ms) and the 0.1 ms one: period and amplitudes within
    # 0.05 % of RK4 at 25 µs (measured 2026-12-22: period 5e-6 and 3e-7, wheelset amplitudes 2e-5
    # and 1e-5 apart, relative).
    wheelsets = [wagon.index(f"wheelset{i}_y") for i in range(1, 5)]

    def period_and_amplitudes(st):
        assert st.orbit.status == "ok", st.orbit.message
        _, xs = st.shooting.trajectory(st.orbit.state, st.orbit.period, V0)
        return st.orbit.period, np.array([0.5 * np.ptp(xs[:, k]) for k in wheelsets])

    t_ref, a_ref = period_and_amplitudes(orbits_by_step[2.5e-5])
    for dt in MAP_STEPS[:2]:
        t, a = period_and_amplitudes(orbits_by_step[dt])
        assert abs(t / t_ref - 1.0) < 5e-4 and np.max(np.abs(a / a_ref - 1.0)) < 5e-4, (dt, t, t_ref, a, a_ref)
    assert np.all(a_ref > 5e-3)            # the large (flange) cycle: ~6 mm


@pytest.mark.slow
def test_the_wagon_multipliers_converge_in_the_map_step(orbits_by_step):
    # The nontrivial multipliers converge in the map step; the trivial one (exactly 1 for the flow)
    # does not, and stability is read from the return map of the section, which has none
    # (floquet_split with the section normal, as the orbits and branches use it). Measured
    # 2026-12-22: largest nontrivial |μ| 0.9891, 0.9890, 0.9893, 0.9893 at 0.14 ms, 0.1 ms, 50 µs,
    # 25 µs; the trivial one 1.313, 0.899, 1.063, 1.086 (docs/continuation.md, "Which multipliers
    # converge").
    from railhunt.dynamics.periodic import floquet_split

    lead = {}
    for dt, st in orbits_by_step.items():
        sh, o = st.shooting, st.orbit
        assert o.stable, (dt, o.message)
        rest, _, _ = floquet_split(sh.linearize(sh.pack(o.state, o.period), V0), sh.scale[sh.active],
                                   sh.section.normal[sh.active])
        lead[dt] = abs(rest[0])
    assert all(abs(v - lead[2.5e-5]) < 2e-3 for v in lead.values()), lead
    assert 0.9 < lead[2.5e-5] < 1.0


@pytest.mark.slow
def test_perturbations_of_the_wagon_orbits_grow_only_between_the_folds(start_cycle, wagon, settings):
    # A second opinion by simulation on the wagon's own map (railhunt.dynamics.growth): the orbits
    # between the folds (tests/data, linearisation 1.95 and 1.30) are unstable, a perturbation
    # growing more than tenfold within 12 periods; the cycle at V0 is stable (decays, or stays
    # bounded along a sticking friction state: its fitted growth per period within the map's
    # resolution of multipliers, ±0.02, of 1). Measured 2026-12-22: growth 2.1–3.3 and 1.6–1.7 per
    # period between the folds; 0.9896 per period at 30 m/s before issue 25; at V0 on today's model
    # "bounded", 1.00013 per period along a sticking friction state (|μ| = 1), 1.00033 by the Y25's
    # former study (whose assertion of a rate below 1 failed there).
    from railhunt.dynamics.continuation import Branch
    from railhunt.dynamics.growth import perturbation_growth

    saved = Branch.load_checkpoint(DATA / "orbits_before_the_second_fold.npz")
    sh = VC.resumed_shooting(wagon, settings, saved.extra, section=DATA_SECTION)
    for pt in saved.points:
        g = perturbation_growth(sh, pt.u, pt.parameter, periods=12)
        assert g.status == "growing" and np.nanmax(g.rates) > 1.2, g.message
    sh, o = start_cycle.shooting, start_cycle.orbit
    g = perturbation_growth(sh, sh.pack(o.state, o.period), V0, periods=12)
    assert g.status in ("decaying", "bounded") and np.all(g.rates < 1.0 + sh.stability_tol), g.message


@pytest.mark.slow
def test_wagon_branch_through_the_fold(wagon):
    # The aim: the branch of the large cycle down through the fold, within 0.2 m/s of the
    # nonlinear critical speed on the same model (railhunt critical-speed). The perturbed wagon comes
    # to rest below ~26 m/s, so the cycle is entered at 30 m/s and carried to 20 m/s by a simulation.
    # Measured with the Y25's former study: a non-smooth fold at 17.1316 ± 0.025 m/s (19 orbits,
    # 810 s), ramp and bisection 17.16 ± 0.04; by the one chain from 30 m/s (docs/one-chain.md): a
    # smooth fold between the stable orbit at 17.1614 and the unstable one at 17.1564 m/s.
    from railhunt.studies.vehicle_hunting import nonlinear_critical_speed

    br = VC.vehicle_branch(wagon, from_speed=20.0, enter_speed=30.0, to_speed=15.0, max_points=40)
    folds = br.folds()
    ncs = nonlinear_critical_speed(wagon, 30.0, 10.0, tol=0.1)
    assert br.status in ("ok", "warning") and folds, br.message
    fold = min(folds, key=lambda f: f.parameter)
    assert abs(fold.parameter - ncs.critical_speed) < 0.2, (br.message, fold.parameter, ncs.message)
    # the fold resolved to 0.05 m/s: bracketed by simulation (non-smooth), or between two orbits
    if fold.data.get("by") == "simulation":
        lo, hi = fold.data["bracket"]
        assert not fold.located and hi - lo <= 0.05 + 1e-9 and "non-smooth fold" in fold.message
    else:
        k = fold.index
        assert abs(br.points[k + 1].parameter - br.points[k].parameter) <= 0.05, fold.message
    # stable down to the fold (the leg before it; a smooth fold is followed by the unstable leg),
    # apart from the orbits at corners the branch was carried across
    corners = [sp.parameter for sp in br.special if sp.kind in (VC.REENTRY_KIND, "branch_point")]
    unstable = [(round(float(pt.parameter), 4), int(pt.n_unstable), round(float(np.max(np.abs(pt.spectrum))), 3))
                for pt in br.points[:fold.index + 1] if pt.n_unstable > 0 and pt.parameter > fold.parameter + 0.05
                and not any(abs(pt.parameter - c) < 0.05 for c in corners)]
    assert not unstable, (unstable, [(sp.kind, round(float(sp.parameter), 4)) for sp in br.special], br.message)


@pytest.mark.slow
def test_edge_tracking_finds_the_unstable_tread_cycle_at_30_m_s(wagon):
    # At 30 m/s rest and the large cycle are both stable. Bisection between them (edge tracking)
    # and Newton's method from the edge trajectory give the unstable cycle between their basins: a
    # saddle, one bogie hunting on the tread and the other nearly still. Measured on today's model
    # (creep coefficients of the elastic normal force, issue 25): T = 0.3252 s, one real multiplier
    # 3.53, the rear bogie hunting (wheelset 3 1.46 mm), the front nearly still (wheelset 1 0.37
    # mm), 445 s on loaded cores; the Y25's former study on the same model found the same cycle
    # (T = 0.325193 s, multiplier 3.530, the same amplitudes to 1 µm). (On the model before issue
    # 25: T = 0.3442 s, multiplier 2.15, the front bogie hunting with wheelset 1 at 1.68 mm.)
    from railhunt.studies.edge_orbit import edge_orbit

    edge = edge_orbit(wagon, 30.0, workers=2)
    assert edge.status == "ok", edge.message
    assert 4.5e-3 < edge.threshold < 5.5e-3        # 0.8 of the large cycle's 6.2–6.3 mm
    orb, sh = edge.orbit, edge.shooting
    assert orb.residual < 1e-4
    out = orb.multipliers[np.abs(orb.multipliers) > 1.0 + sh.stability_tol]
    assert out.size == 1 and abs(out[0].imag) < 1e-9 and out[0].real > 1.5     # a saddle: the edge state
    _, xs = sh.trajectory(orb.state, orb.period, 30.0)
    amp = {i: 0.5 * float(np.ptp(xs[:, wagon.index(f"wheelset{i}_y")])) for i in range(1, 5)}
    bogies = sorted([max(amp[1], amp[2]), max(amp[3], amp[4])])
    assert 1e-3 < bogies[1] < 3e-3                                # one bogie hunts on the tread
    assert bogies[0] < 0.5 * bogies[1]                            # the other nearly still
    assert max(np.max(np.abs(xs[:, wagon.index(f"wheelset{i}_y")])) for i in range(1, 5)) < edge.threshold
    ds = edge.to_xarray()
    assert ds.attrs["status"] == "ok" and ds["wheelset1_y"].attrs["units"] == "m"


def test_edge_tracking_finds_the_unstable_cycle_of_the_cooperrider_car():
    # The same study on a vehicle without dry friction (rigid contact, the smooth map and its
    # automatic step): at 90 m/s, between its nonlinear critical speed (52.15 m/s) and its linear
    # one (109.00 m/s, docs/one-chain.md), rest and the large cycle are both stable. The orbit
    # found from the edge trajectory is periodic on a fresh run of the map, a saddle (one real
    # multiplier outside the unit circle), smaller than the large cycle, and it is the edge: the
    # runs from rest + (1 ± 5 %) (x* − rest) go to rest and to the large cycle. Measured: T =
    # 0.2137 s, multiplier 2.28, the front bogie hunting (wheelset 1 2.8 mm) and the rear nearly
    # still (0.17 mm), ~10 s; the two runs: 1e-8 m and 6.6 mm over their last 2 s.
    from railhunt.studies.edge_orbit import edge_orbit
    from railhunt.vehicle.model import VehicleModel

    car = VehicleModel("cooperrider")
    v = 90.0
    edge = edge_orbit(car, v, classify_time=10.0, rounds=2, bracket_tol=1e-6)
    assert edge.status == "ok", edge.message
    orb, sh = edge.orbit, edge.shooting
    assert np.max(np.abs(sh.residual(sh.pack(orb.state, orb.period), v) / sh.f_scale())) < 1e-6
    out = orb.multipliers[np.abs(orb.multipliers) > 1.0 + sh.stability_tol]
    assert out.size == 1 and abs(out[0].imag) < 1e-9 and out[0].real > 1.5
    wheelsets = [car.index(f"wheelset{i}_y") for i in range(1, 5)]
    _, xs = sh.trajectory(orb.state, orb.period, v)
    assert 1e-3 < np.max(np.abs(xs[:, wheelsets])) < edge.threshold
    settings = VC.branch_settings(car)
    rest = car.static_equilibrium(speed=v)
    ends = []          # each run's largest wheelset excursion, over the run and over its last 2 s [m]
    for f in (0.95, 1.05):
        r = VC.flow_run(car, v, 10.0, settings, x0=rest + f * (orb.state - rest), dt=edge.dt)
        ends.append((float(np.max(np.abs(r.states[:, wheelsets]))),
                     float(np.max(np.abs(r.states[r.t >= 8.0][:, wheelsets])))))
    lower, upper = ends
    assert lower[0] < edge.threshold and lower[1] < 1e-4, ends     # to rest (below the hunting threshold)
    assert upper[1] > edge.threshold, ends                         # on the large cycle
