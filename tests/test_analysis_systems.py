"""railhunt.dynamics.systems: compiled kernels agree with their Python twins; closed forms hold."""
import math

import numpy as np
import pytest

from railhunt.dynamics import systems


@pytest.mark.parametrize("rhs, x, args", [
    (systems.hopf_snlc_rhs, [0.3, -0.4], (0.05, -1e-3, 2.0, 2 * math.pi)),
    (systems.lorenz_rhs, [1.0, 2.0, 3.0], (10.0, 28.0, 8.0 / 3.0)),
    (systems.double_hopf_rhs, [0.3, 0.1, -0.5, 0.9], (1.0, math.sqrt(2.0))),
    (systems.damped_oscillator_rhs, [0.1, -0.2], (2 * math.pi, 0.05, 5.0)),
])
def test_compiled_and_python_rhs_agree(rhs, x, args):
    a, b = np.empty(len(x)), np.empty(len(x))
    rhs(7.0, np.array(x), a, args)
    rhs.py_func(7.0, np.array(x), b, args)
    np.testing.assert_allclose(a, b, rtol=1e-15)


def test_rk4_compiled_and_python_agree():
    x0 = np.array([1.0, 0.0])
    args = (0.1, 0.0, 0.0, 2 * math.pi)
    # the reference systems run on the solver's RK4; compiled and plain-Python paths agree
    from railhunt.solver import integrate

    a = systems.rk4_fixed(systems.hopf_snlc_rhs, x0, 0.0, 0.01, 200, args)
    b = integrate(systems.hopf_snlc_rhs.py_func, x0, (0.0, 2.0), method="rk4", dt=0.01, args=args, compiled=False).x
    np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15)


def test_cycle_radii_are_equilibria_of_the_radial_equation():
    # r' = r(μ + r² − r⁴) = 0 on both cycles; they merge at μ = −1/4, r² = 1/2
    for mu in (-0.2, -0.1, -0.01):
        for stable in (True, False):
            r = systems.hopf_snlc_cycle_radius(mu, stable)
            assert mu + r**2 - r**4 == pytest.approx(0.0, abs=1e-14)
    assert systems.hopf_snlc_cycle_radius(-0.25) == pytest.approx(math.sqrt(0.5))
    assert math.isnan(systems.hopf_snlc_cycle_radius(-0.3))
    assert math.isnan(systems.hopf_snlc_cycle_radius(0.1, stable=False))
