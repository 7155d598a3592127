"""Branch switching at a Hopf point: start a branch of periodic orbits at a stationary solution.

At a Hopf point p_H the stationary solution x_e has a pair of eigenvalues ±iω; the periodic orbits
born there are, to first order, x_e + ε Re(q e^(iωt)) with period 2π/ω (q the eigenvector). In the
shooting unknowns (x0, T) and the parameter, the branch of orbits leaves the (trivial) family of
equilibria along the tangent (Re q, 0, 0), with the phase of q turned so that the start point lies
on the section (Kuznetsov 2004, §3.4–3.5; Seydel 2010, §7.6.1). :func:`continue_from_hopf`
corrects the first orbit at arclength ε along that tangent and continues from there.

The Hopf point comes from the existing eigenvalue analysis
(:func:`railhunt.dynamics.linear.linear_critical_speed` on Jacobians by
:func:`railhunt.dynamics.linear.jacobian`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from railhunt.dynamics.continuation import Branch, PeriodicBranchProblem, SpecialPoint, continue_branch
from railhunt.dynamics.linear import jacobian, linear_critical_speed

__all__ = ["HopfPoint", "hopf_point", "hopf_tangent", "continue_from_hopf"]


@dataclass
class HopfPoint:
    """A Hopf point of a stationary solution.

    Attributes
    ----------
    parameter : float
        p_H [parameter unit].
    omega : float
        Angular frequency of the critical pair [rad/s].
    eigenvalue : complex
        The critical eigenvalue (Re ≈ 0, Im = ω > 0) [1/s].
    equilibrium : ndarray (n,)
        x_e at p_H [state units].
    mode : ndarray (n,), complex
        Right eigenvector of the critical eigenvalue.
    status, message : str
        From the eigenvalue analysis ("ok" when a crossing was found).
    linear : LinearStabilityResult
    """

    parameter: float
    omega: float
    eigenvalue: complex
    equilibrium: np.ndarray
    mode: np.ndarray
    status: str
    message: str
    linear: object = None

    @property
    def period(self) -> float:
        """2π/ω [s]."""
        return 2.0 * math.pi / self.omega if self.omega > 0 else math.nan


def hopf_point(rhs, args_of: Callable, equilibrium_of: Callable, p_lo: float, p_hi: float, *, scale=None,
               n_grid: int = 41, min_frequency_hz: float = 0.0, max_frequency_hz: float = np.inf,
               neutral_tol: float = 0.0, state_names=None) -> HopfPoint:
    """The first Hopf point of the stationary solution in [p_lo, p_hi].

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x, dxdt, args)``.
    args_of : callable
        ``args_of(p) -> args``.
    equilibrium_of : callable
        ``equilibrium_of(p) -> x_e`` (n,).
    p_lo, p_hi : float
        Parameter range searched.
    scale : array_like, optional
        State scales for the finite-difference Jacobian (:func:`railhunt.dynamics.linear.jacobian`).
    n_grid, min_frequency_hz, max_frequency_hz, neutral_tol
        As for :func:`railhunt.dynamics.linear.linear_critical_speed`.
    state_names : sequence of str, optional

    Returns
    -------
    HopfPoint
    """
    def jac(p):
        return jacobian(rhs, equilibrium_of(p), args_of(p), scale=scale)

    lin = linear_critical_speed(jac, p_lo, p_hi, n_grid=n_grid, min_frequency_hz=min_frequency_hz,
                                max_frequency_hz=max_frequency_hz, neutral_tol=neutral_tol,
                                state_names=state_names)
    if lin.status != "ok":
        n = len(equilibrium_of(p_lo))
        return HopfPoint(math.nan, math.nan, complex("nan"), np.full(n, np.nan), np.full(n, np.nan + 0j),
                         lin.status, f"no Hopf point: {lin.message}", lin)
    p = lin.critical_speed
    lam = lin.critical_eigenvalue
    return HopfPoint(float(p), float(abs(lam.imag)), complex(lam), np.asarray(equilibrium_of(p), dtype=float),
                     np.asarray(lin.mode), "ok", f"Hopf point at {p:.6g}: ω = {abs(lam.imag):.6g} rad/s", lin)


def hopf_tangent(shooting, hopf: HopfPoint, period_scale: float | None = None):
    """Base point (u_H, p_H) and unit tangent (scaled) of the branch of orbits born at a Hopf point.

    The eigenvector is turned by a phase so that the section's value does not change along Re q
    (the first orbit's start point stays on the section).
    """
    q = np.asarray(hopf.mode, dtype=complex)
    c = complex(shooting.section.normal @ q)
    if abs(c) > 0:
        q = q * np.exp(1j * (0.5 * math.pi - np.angle(c)))
    u_h = shooting.pack(hopf.equilibrium, hopf.period)
    su = shooting.u_scale(period_scale or hopf.period)
    t = np.concatenate([q.real[shooting.active] / su[:-1], [0.0, 0.0]])
    return u_h, hopf.parameter, t / np.linalg.norm(t)


def continue_from_hopf(shooting, hopf: HopfPoint, *, ds: float = 0.05, measure_every: int = 1,
                       **kwargs) -> Branch:
    """Follow the branch of periodic orbits that starts at a Hopf point.

    Parameters
    ----------
    shooting : ShootingProblem
        Its section should pass through the equilibrium (e.g. a velocity = 0).
    hopf : HopfPoint
    ds : float
        Scaled arclength of the first step: roughly the first orbit's amplitude in units of the
        state scales.
    **kwargs
        Passed to :func:`railhunt.dynamics.continuation.continue_branch` (ds_max, p_min, p_max,
        max_points, ...).

    Returns
    -------
    Branch
        Its first special point is the Hopf point.
    """
    if hopf.status != "ok":
        return Branch(status="failed", message=f"failed: {hopf.message}")
    period_scale = kwargs.pop("period_scale", hopf.period)
    u_h, p_h, t = hopf_tangent(shooting, hopf, period_scale)
    first = SpecialPoint("hopf", -1, hopf.parameter, u_h, True, 0.0, complex(hopf.eigenvalue),
                         f"start: Hopf point of the stationary solution, ω = {hopf.omega:.6g} rad/s",
                         {"period": hopf.period})
    pb = PeriodicBranchProblem(shooting, measure_every)
    return continue_branch(pb, u_h, p_h, tangent=t, ds=ds, period_scale=period_scale, first_special=first,
                           **kwargs)
