"""Edge tracking (railhunt.dynamics.edge) on the subcritical Hopf normal form, whose unstable cycle
between the stable origin and the stable large cycle is known in closed form."""
import math

import numpy as np
import pytest

from railhunt.dynamics.edge import track_edge
from railhunt.dynamics.periodic import (ShootingProblem, coordinate_section, find_periodic_orbit,
                                        orbit_from_trajectory)
from railhunt.dynamics.systems import hopf_snlc_cycle_radius, hopf_snlc_rhs
from railhunt.dynamics.systems_periodic import hopf_snlc_jac
from railhunt.errors import RailhuntInputError
from railhunt.solver import integrate

MU = -0.1                      # r' = μr + r³ − r⁵: origin, unstable cycle r₋ and stable cycle r₊ coexist
ARGS = (MU, 0.0, 0.0, 1.0)     # constant μ, θ' = 1
DT = 1e-2


def flow(x0, duration):
    r = integrate(hopf_snlc_rhs, np.asarray(x0, dtype=float), (0.0, duration), dt=DT, args=ARGS)
    return r.t, r.x


def upper(x0):
    # 150 s carry a start 1e-10 off the unstable cycle to either attractor (radial growth rate 0.17 1/s)
    _, x = flow(x0, 150.0)
    return bool(np.hypot(*x[-1]) > hopf_snlc_cycle_radius(MU, stable=False))


def test_edge_tracking_lands_on_the_unstable_cycle():
    r_minus = hopf_snlc_cycle_radius(MU, stable=False)
    # a bracket off any circle: from near the origin to near the large cycle, along a slanted line
    lo, hi = np.array([0.05, 0.10]), np.array([0.60, 0.55])
    tr = track_edge(flow, upper, lo, hi, t_advance=3.0, rounds=4, tol=1e-10)
    assert tr.status == "ok", tr.message
    assert tr.rounds == 4 and tr.width.size == 4 and np.all(tr.width < 1e-10)
    r = np.hypot(tr.states[:, 0], tr.states[:, 1])
    # the edge trajectory stays on the unstable cycle, which no forward run from either side settles on
    assert np.max(np.abs(r - r_minus)) < 1e-6
    assert upper(tr.upper) and not upper(tr.lower)
    ds = tr.to_xarray()
    assert ds.sizes["time"] == tr.t.size and ds["x0"].size == tr.t.size
    assert ds.attrs["status"] == "ok"
    fig = tr.plot(0)
    assert fig.axes

    # Newton's method from the edge trajectory: the unstable cycle, its radius and its multiplier
    # exp(2π λ), λ = μ + 3r² − 5r⁴ at r₋ (the radial equation's slope there)
    pb = ShootingProblem(hopf_snlc_rhs, lambda mu: (mu, 0.0, 0.0, 1.0), 2, coordinate_section(2, 1, 0.0),
                         n_steps=2000, jac=hopf_snlc_jac, parameter_name="mu")
    x0, period = orbit_from_trajectory(tr.t, tr.states, pb.section)
    orb = find_periodic_orbit(pb, x0, period, MU)
    assert orb.status == "ok", orb.message
    assert abs(math.hypot(*orb.state) - r_minus) < 1e-8
    assert abs(orb.period - 2 * math.pi) < 1e-6
    lam = MU + 3 * r_minus ** 2 - 5 * r_minus ** 4
    mu = orb.multipliers[np.argmax(np.abs(orb.multipliers))]
    assert abs(mu - math.exp(2 * math.pi * lam)) < 1e-4 * math.exp(2 * math.pi * lam)
    assert not orb.stable


def test_starts_that_do_not_bracket_the_boundary_are_reported():
    both_low = track_edge(flow, upper, np.array([0.05, 0.0]), np.array([0.1, 0.0]), t_advance=1.0)
    assert both_low.status == "failed" and "x_upper does not end on the upper attractor" in both_low.message
    assert both_low.t.size == 0 and both_low.n_runs == 2
    swapped = track_edge(flow, upper, np.array([0.6, 0.0]), np.array([0.05, 0.0]), t_advance=1.0)
    assert swapped.status == "failed" and "x_lower ends on the upper attractor" in swapped.message


def test_a_bisection_that_cannot_reach_the_tolerance_keeps_its_rounds():
    # 10 bisections narrow a bracket of 0.55 to 5e-4 only: round 1 fails and says how wide it is
    tr = track_edge(flow, upper, np.array([0.05, 0.0]), np.array([0.60, 0.0]), t_advance=1.0, tol=1e-9,
                    max_bisections=10)
    assert tr.status == "failed" and "round 1" in tr.message and "wide" in tr.message
    assert tr.rounds == 0 and 1e-4 < tr.width[0] < 1e-3


def test_a_test_that_does_not_tell_the_attractors_apart_is_caught():
    # "upper" read from where a start lies (x > 0.3), not from where its run ends: bisection meets
    # at x = 0.3, but one time unit later both ends have turned by 1 rad to x = 0.16, and the upper
    # end has changed sides
    def by_position(x0):
        return bool(x0[0] > 0.3)

    tr = track_edge(flow, by_position, np.array([0.1, 0.0]), np.array([0.5, 0.0]), t_advance=1.0, tol=1e-8)
    assert tr.status == "failed" and "the upper end changed sides" in tr.message, tr.message
    assert tr.rounds == 0 and tr.t.size > 0        # the advanced stretch is kept


def test_bad_arguments_are_input_errors():
    with pytest.raises(RailhuntInputError, match="t_advance"):
        track_edge(flow, upper, np.zeros(2), np.ones(2), t_advance=0.0)
    with pytest.raises(RailhuntInputError, match="one length"):
        track_edge(flow, upper, np.zeros(2), np.ones(3), t_advance=1.0)
