"""Reference systems with known periodic orbits, for shooting, continuation and Floquet analysis.

Like :mod:`railhunt.dynamics.systems` (where the subcritical Hopf normal form
:func:`~railhunt.dynamics.systems.hopf_snlc_rhs` with its fold of cycles lives): right-hand sides in
the solver contract ``rhs(t, x, dxdt, args)``, numba kernels with ``.py_func`` twins, each with its
Jacobian ``jac(t, x, J, args)`` for the variational equations.

Systems
-------
* :func:`van_der_pol_rhs` — x'' − μ(1 − x²)x' + x = 0; periods by the small- and large-μ series.
* :func:`coupled_van_der_pol_rhs` — two identical Van der Pol oscillators on a coupling spring k:
  exchanging them is a symmetry (a permutation, not a sign), whose symmetric orbits are the
  in-phase and anti-phase cycles, each a Van der Pol cycle in closed form.
* :func:`hopf_snlc_jac` — the Jacobian of :func:`railhunt.dynamics.systems.hopf_snlc_rhs`.
* :func:`floquet_test_rhs` — a circle cycle carrying two transverse blocks whose Floquet
  multipliers are known in closed form: a real one through −1 (period doubling) and a complex pair
  through the unit circle (torus) at chosen parameter values.
* :func:`cubic_wheelset_rhs` — the Wickens wheelset on lateral and yaw springs with a cubic
  flange spring k3·y³: a Hopf bifurcation at the linear critical speed and a branch of hunting
  cycles.
* :func:`impact_van_der_pol_rhs` — Van der Pol with a one-sided Kelvin–Voigt stop (a "flange"
  of Hertz stiffness and viscous damping): a stable limit cycle with impacts, λ_max = 0, whose
  force jumps when the contact closes. No Jacobian: the variational equations of a jumping
  vector field need the saltation at each impact (it is the test case of
  :mod:`railhunt.dynamics.chaos` for the Lyapunov estimate of non-smooth models).
"""
from __future__ import annotations

import math

import numba
import numpy as np


# ---------------------------------------------------------------------------------------------
# Van der Pol
# ---------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def van_der_pol_rhs(t, x, dxdt, args):
    """Van der Pol oscillator x' = v, v' = μ(1 − x²)v − x.

    Parameters
    ----------
    t : float
        Time [-].
    x : ndarray (2,)
        (x, v) [-].
    dxdt : ndarray (2,)
        Output.
    args : tuple (mu,)
        μ > 0 [-].
    """
    mu = args[0]
    dxdt[0] = x[1]
    dxdt[1] = mu * (1.0 - x[0] * x[0]) * x[1] - x[0]


@numba.njit(cache=True)
def van_der_pol_jac(t, x, jm, args):
    """Jacobian of :func:`van_der_pol_rhs`; trace μ(1 − x²)."""
    mu = args[0]
    jm[0, 0] = 0.0
    jm[0, 1] = 1.0
    jm[1, 0] = -2.0 * mu * x[0] * x[1] - 1.0
    jm[1, 1] = mu * (1.0 - x[0] * x[0])


def van_der_pol_period_small(mu):
    """Period for small μ: 2π(1 + μ²/16 − 5μ⁴/3072) + O(μ⁶) [-].

    Poincaré–Lindstedt expansion (e.g. Nayfeh & Mook, "Nonlinear Oscillations", 1979, §4.1;
    Strogatz 2015, exercise 7.6.x gives the μ² term).
    """
    return 2.0 * math.pi * (1.0 + mu ** 2 / 16.0 - 5.0 * mu ** 4 / 3072.0)


#: First zero of the Airy function Ai(−α) = 0 [-] (Abramowitz & Stegun, Table 10.13).
AIRY_FIRST_ZERO = 2.338107410459767


def van_der_pol_period_large(mu):
    """Period for large μ: (3 − 2 ln 2)μ + 3α μ^(−1/3) [-], α = 2.33811 (so 3α = 7.014).

    Relaxation-oscillation asymptotics (Dorodnitsyn 1947; e.g. Grasman, "Asymptotic Methods for
    Relaxation Oscillations and Applications", 1987, §2.2). The next terms are
    −(2/3) ln(μ)/μ + O(1/μ).
    """
    return (3.0 - 2.0 * math.log(2.0)) * mu + 3.0 * AIRY_FIRST_ZERO * mu ** (-1.0 / 3.0)


@numba.njit(cache=True)
def coupled_van_der_pol_rhs(t, x, dxdt, args):
    """Two Van der Pol oscillators on a spring: x_i'' − μ(1 − x_i²)x_i' + x_i = k(x_j − x_i).

    Parameters
    ----------
    t : float
        Time [-].
    x : ndarray (4,)
        (x1, v1, x2, v2) [-].
    dxdt : ndarray (4,)
        Output.
    args : tuple (mu, k)
        μ > 0 and the coupling k [-].

    Notes
    -----
    Exchanging the oscillators, R(x1, v1, x2, v2) = (x2, v2, x1, v1), maps solutions onto
    solutions. Its symmetric orbits x(t + T/2) = R x(t) are the anti-phase cycle x2 = −x1 (the Van
    der Pol cycle's own x(t + T/2) = −x(t)), on which x1'' − μ(1 − x1²)x1' + (1 + 2k)x1 = 0: with
    ω² = 1 + 2k and τ = ωt a Van der Pol oscillator of parameter μ/ω, period
    T = T_vdp(μ/ω)/ω. Those of −R are the in-phase cycle x2 = x1, period T_vdp(μ).
    """
    mu = args[0]
    k = args[1]
    dxdt[0] = x[1]
    dxdt[1] = mu * (1.0 - x[0] * x[0]) * x[1] - x[0] + k * (x[2] - x[0])
    dxdt[2] = x[3]
    dxdt[3] = mu * (1.0 - x[2] * x[2]) * x[3] - x[2] + k * (x[0] - x[2])


def coupled_van_der_pol_antiphase_period(mu, k):
    """Period of the anti-phase cycle of :func:`coupled_van_der_pol_rhs` by the small-μ series [-]."""
    omega = math.sqrt(1.0 + 2.0 * k)
    return van_der_pol_period_small(mu / omega) / omega


# ---------------------------------------------------------------------------------------------
# Jacobian of the subcritical Hopf normal form of railhunt.dynamics.systems
# ---------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def hopf_snlc_jac(t, x, jm, args):
    """Jacobian of :func:`railhunt.dynamics.systems.hopf_snlc_rhs` at constant μ (rate 0)."""
    mu0, rate, t_ramp, omega = args
    mu = mu0 + rate * max(0.0, t - t_ramp)
    r2 = x[0] * x[0] + x[1] * x[1]
    g = mu + r2 - r2 * r2
    dg = 1.0 - 2.0 * r2          # ∂g/∂(r²)
    jm[0, 0] = g + 2.0 * x[0] * x[0] * dg
    jm[0, 1] = 2.0 * x[0] * x[1] * dg - omega
    jm[1, 0] = 2.0 * x[0] * x[1] * dg + omega
    jm[1, 1] = g + 2.0 * x[1] * x[1] * dg


# ---------------------------------------------------------------------------------------------
# a cycle with known multipliers: period doubling and torus
# ---------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def floquet_test_rhs(t, x, dxdt, args):
    """A unit-circle cycle with two transverse blocks of closed-form Floquet multipliers.

    Parameters
    ----------
    x : ndarray (6,)
        (x, y) the cycle's plane, (u1, u2) the period-doubling block, (v1, v2) the torus block [-].
    args : tuple (mu, mu_pd, mu_ns, nu, omega)
        Parameter μ, its period-doubling and torus values, the torus block's rotation rate ν and
        the cycle's angular frequency ω [rad/s].

    Notes
    -----
    (x, y): r' = r(1 − r²), θ' = ω, the cycle r = 1 of period T = 2π/ω, multipliers 1 and
    e^(−2T). (u1, u2) is ξ' = diag(α1, α2)ξ, α1 = μ − μ_pd, α2 = −1, seen in a frame turning at
    half the cycle's phase, u = R(θ/2)ξ: u' = (ω/2)Ju + R(θ/2)diag(α)R(θ/2)ᵀu, and
    R diag(α) Rᵀ = a I + b[[cos θ, sin θ], [sin θ, −cos θ]] with a = (α1 + α2)/2, b = (α1 − α2)/2,
    cos θ = x, sin θ = y on the cycle. R(π) = −I after one period: multipliers −e^(α1 T), −e^(α2 T)
    (one real multiplier passes −1 at μ = μ_pd). (v1, v2): v' = (μ − μ_ns)v + νJv, multipliers
    e^((μ − μ_ns)T ± iνT) (a complex pair leaves the unit circle at μ = μ_ns). Cubic terms −|u|²u,
    −|v|²v keep the motion bounded and vanish in the linearisation about the cycle (u = v = 0).
    """
    mu, mu_pd, mu_ns, nu, omega = args
    r2 = x[0] * x[0] + x[1] * x[1]
    dxdt[0] = (1.0 - r2) * x[0] - omega * x[1]
    dxdt[1] = (1.0 - r2) * x[1] + omega * x[0]
    a1 = mu - mu_pd
    a2 = -1.0
    a = 0.5 * (a1 + a2)
    b = 0.5 * (a1 - a2)
    u1, u2 = x[2], x[3]
    nu2 = u1 * u1 + u2 * u2
    dxdt[2] = -0.5 * omega * u2 + a * u1 + b * (x[0] * u1 + x[1] * u2) - nu2 * u1
    dxdt[3] = 0.5 * omega * u1 + a * u2 + b * (x[1] * u1 - x[0] * u2) - nu2 * u2
    v1, v2 = x[4], x[5]
    nv2 = v1 * v1 + v2 * v2
    dxdt[4] = (mu - mu_ns) * v1 - nu * v2 - nv2 * v1
    dxdt[5] = (mu - mu_ns) * v2 + nu * v1 - nv2 * v2


def floquet_test_multipliers(mu, mu_pd, mu_ns, nu, omega):
    """The five nontrivial multipliers of :func:`floquet_test_rhs` on its cycle (closed form)."""
    T = 2.0 * math.pi / omega
    return np.array([math.exp(-2.0 * T), -math.exp((mu - mu_pd) * T), -math.exp(-T),
                     np.exp(((mu - mu_ns) + 1j * nu) * T), np.exp(((mu - mu_ns) - 1j * nu) * T)])


# ---------------------------------------------------------------------------------------------
# sprung wheelset with a cubic flange spring
# ---------------------------------------------------------------------------------------------
#: Default parameters of :func:`cubic_wheelset_rhs` (wheelset of railhunt.dynamics.systems.wheelset_matrix,
#: springs of a stiff primary suspension; the flange spring is an assumption that makes the wheelset
#: hunt with a few millimetres of amplitude).
CUBIC_WHEELSET = dict(mass=1380.0, yaw_inertia=906.0, r0=0.46, b0=0.75, conicity=0.2, f11=1.0e7, f22=1.0e7,
                      k_y=1.0e6, k_psi=1.0e6, k3=5.0e10)


def cubic_wheelset_args(speed, **overrides):
    """``args`` of :func:`cubic_wheelset_rhs`: (V [m/s], m [kg], I [kg m²], r0 [m], b0 [m], λ [-],
    f11 [N], f22 [N], k_y [N/m], k_ψ [N m/rad], k3 [N/m³])."""
    p = dict(CUBIC_WHEELSET)
    unknown = set(overrides) - set(p)
    if unknown:
        from railhunt.errors import RailhuntInputError

        raise RailhuntInputError(f"unknown wheelset parameter(s): {', '.join(sorted(unknown))}")
    p.update(overrides)
    return (float(speed), p["mass"], p["yaw_inertia"], p["r0"], p["b0"], p["conicity"], p["f11"], p["f22"],
            p["k_y"], p["k_psi"], p["k3"])


@numba.njit(cache=True)
def cubic_wheelset_rhs(t, x, dxdt, args):
    """Wickens wheelset on lateral and yaw springs with a cubic flange spring.

    Parameters
    ----------
    x : ndarray (4,)
        (y [m], ψ [rad], y' [m/s], ψ' [rad/s]).
    args : tuple
        :func:`cubic_wheelset_args`.

    Notes
    -----
    The linear wheelset of :func:`railhunt.dynamics.systems.wheelset_matrix` (Wickens 1965; linear
    Kalker creep, no spin, no gravitational stiffness) plus a hardening lateral force k3·y³, a
    smooth stand-in for flange contact::

        m y'' = −2 f22 (y'/V − ψ) − k_y y − k3 y³
        I ψ'' = −2 f11 b0 (b0 ψ'/V + λ y/r0) − k_ψ ψ

    Its Jacobian at y = 0 is ``wheelset_matrix``; the Hopf bifurcation is at the linear critical
    speed of that matrix.
    """
    V, m, I, r0, b0, lam, f11, f22, ky, kpsi, k3 = args
    y, psi, yd, psid = x[0], x[1], x[2], x[3]
    dxdt[0] = yd
    dxdt[1] = psid
    dxdt[2] = (-2.0 * f22 * (yd / V - psi) - ky * y - k3 * y * y * y) / m
    dxdt[3] = (-2.0 * f11 * b0 * (b0 * psid / V + lam * y / r0) - kpsi * psi) / I


@numba.njit(cache=True)
def cubic_wheelset_jac(t, x, jm, args):
    """Jacobian of :func:`cubic_wheelset_rhs`."""
    V, m, I, r0, b0, lam, f11, f22, ky, kpsi, k3 = args
    for i in range(4):
        for j in range(4):
            jm[i, j] = 0.0
    jm[0, 2] = 1.0
    jm[1, 3] = 1.0
    jm[2, 0] = (-ky - 3.0 * k3 * x[0] * x[0]) / m
    jm[2, 1] = 2.0 * f22 / m
    jm[2, 2] = -2.0 * f22 / (m * V)
    jm[3, 0] = -2.0 * f11 * b0 * lam / (r0 * I)
    jm[3, 1] = -kpsi / I
    jm[3, 3] = -2.0 * f11 * b0 * b0 / (I * V)


CUBIC_WHEELSET_STATES = (("y", "m"), ("yaw", "rad"), ("y_rate", "m/s"), ("yaw_rate", "rad/s"))


# ---------------------------------------------------------------------------------------------
# Van der Pol against a one-sided Kelvin–Voigt stop
# ---------------------------------------------------------------------------------------------
#: Default (μ [-], gap [-], k [-], c [-]) of :func:`impact_van_der_pol_rhs`: the free cycle's
#: amplitude is 2, so the stop at 1.2 is hit once per period.
IMPACT_VAN_DER_POL = (1.0, 1.2, 1.0e4, 20.0)


@numba.njit(cache=True)
def impact_van_der_pol_rhs(t, x, dxdt, args):
    """Van der Pol oscillator against a one-sided Kelvin–Voigt stop.

    Parameters
    ----------
    t, x, dxdt
        As for :func:`van_der_pol_rhs` (time [-], state (x, v) [-], output).
    args : tuple (mu, gap, k, c)
        μ > 0 [-]; the stop's position [-], stiffness [-] and viscous damping [-].

    Notes
    -----
    x'' − μ(1 − x²)x' + x + F = 0 with F = max(0, k (x − gap)^1.5 + c x') for x > gap, else 0:
    Hertz with a viscous part, as the wagon's elastic wheel–rail contact (docs/equations.md §W7).
    F jumps from 0 to c·x' when the contact closes (x = gap, x' > 0); with c = 0 it is continuous.
    The motion settles on a limit cycle that hits the stop once per period; being autonomous, its
    largest Lyapunov exponent is 0 (the direction along the orbit).
    """
    gap, k, c = args[1], args[2], args[3]
    van_der_pol_rhs(t, x, dxdt, args)            # reads μ = args[0]
    pen = x[0] - gap
    if pen > 0.0:
        f = k * pen * math.sqrt(pen) + c * x[1]
        if f > 0.0:             # the damper cannot pull the mass onto the stop
            dxdt[1] -= f
