"""railhunt.dynamics.bifurcation on r' = μr + r³ − r⁵: coexisting origin and large cycle for
−1/4 < μ < 0 (closed form: cycles r² = (1 ± sqrt(1 + 4μ))/2; Strogatz 2015 §8.2)."""
import math

import numpy as np
import pytest

from railhunt.dynamics.bifurcation import (BifurcationDiagram, attractor_levels, bifurcation_diagram,
                                           local_maxima)
from railhunt.dynamics.systems import hopf_snlc_cycle_radius, hopf_snlc_rhs, rk4_fixed

OMEGA = 2 * math.pi
DT = 0.01


def test_local_maxima_of_a_sine():
    # y = A sin(ωt): maxima A at t = (1/4 + k)/f. The 3-point parabola at 100 samples per period
    # leaves an error ~A(ωΔt)⁴/48 ≈ 3e-7 A in the value (Taylor expansion of cos).
    t = np.arange(0, 10, DT)
    tm, ym = local_maxima(t, 2.0 * np.sin(OMEGA * t))
    assert tm.size == 10
    np.testing.assert_allclose(ym, 2.0, rtol=1e-5)
    np.testing.assert_allclose(tm, 0.25 + np.arange(10), atol=1e-3)
    _, raw = local_maxima(t, 2.0 * np.sin(OMEGA * t + 0.3), refine=False)
    assert np.all(raw <= 2.0)
    # a monotone decay has no interior maximum: its last value stands for the equilibrium
    tm, ym = local_maxima(t, np.exp(-t))
    assert ym.size == 1 and ym[0] == pytest.approx(math.exp(-t[-1]))


def simulate(mu, x0, t_end=150.0):
    n = int(t_end / DT)
    x = rk4_fixed(hopf_snlc_rhs, np.asarray(x0, float), 0.0, DT, n, (mu, 0.0, 0.0, OMEGA))
    return np.arange(n + 1) * DT, x[:, 0]


MUS = [-0.35, -0.2, -0.1, -0.05, 0.05, 0.1]
STARTS = {"on cycle": [1.2, 0.0], "off cycle": [0.01, 0.0]}


@pytest.fixture(scope="module")
def diagram():
    return bifurcation_diagram(simulate, MUS, STARTS, t_min=120.0, parameter_name="mu",
                               coordinate_name="x")


def test_coexisting_attractors_between_saddle_node_and_hopf(diagram):
    assert diagram.status == "ok", diagram.message
    # Tolerances: after 120 s the slowest transient (μ = −0.05, origin, e^{−0.05·120} of 0.01 =
    # 2.5e-5; cycle branch contracts at rate ≥ 0.5) is below 1e-3; RK4 and the parabolic peak
    # refinement add < 1e-6.
    for i, mu in enumerate(MUS):
        on = diagram.levels(i, "on cycle")
        off = diagram.levels(i, "off cycle")
        r_big = hopf_snlc_cycle_radius(mu)
        if mu < -0.25:       # only the origin
            assert on.max() < 1e-3 and off.max() < 1e-3
        elif mu < 0:         # origin and large cycle coexist: two attractors
            assert on.size == 1 and on[0] == pytest.approx(r_big, abs=1e-3)
            assert off.max() < 1e-3
        else:                # the origin is unstable: both starts end on the large cycle
            assert on[0] == pytest.approx(r_big, abs=1e-3)
            assert off[0] == pytest.approx(r_big, abs=1e-3)


def test_diagram_dataset_and_plot(diagram):
    ds = diagram.to_xarray()
    assert ds["maxima"].dims == ("parameter", "start", "k")
    assert list(ds["start"].values) == list(STARTS)
    assert ds["maxima"].sizes["k"] >= 30  # one maximum per second over the last 30 s
    fig = diagram.plot(classes={-0.2: "periodic"})
    assert fig.axes


def test_from_runs_pads_with_nan_and_levels():
    d = BifurcationDiagram.from_runs([1.0, 2.0], ["a"], [[np.array([1.0])], [np.array([2.0, 3.0])]])
    assert d.maxima.shape == (2, 1, 2) and np.isnan(d.maxima[0, 0, 1])
    np.testing.assert_allclose(attractor_levels([1.0, 1.001, 2.0, 2.002]), [1.0005, 2.001])
