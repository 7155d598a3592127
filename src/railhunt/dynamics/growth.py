"""Stability of a periodic orbit by simulation: the growth of a small perturbation, return by return.

The Floquet multipliers of :mod:`railhunt.dynamics.periodic` come from a finite-difference
monodromy matrix, and stability is read from those of the return map of the section
(:func:`~railhunt.dynamics.periodic.poincare_jacobian`), which contain no trivial multiplier. On a
map with dry friction and impacts the trivial multiplier itself is poorly resolved: on the Y25
wagon's large cycle it comes out 0.90–1.31 instead of 1, depending on the map step, the difference
step and the point of the orbit, while the others converge (docs/continuation.md, "Which
multipliers converge in the map step?"). :func:`perturbation_growth` is a second opinion that
does not rest on the linearisation: it displaces the orbit's point along the eigenvector of the
largest multiplier of its return map (on the section, both signs), runs the same fixed-step
integrator for a number of periods, and measures how far each return to the section lies from
the unperturbed run's return. A real multiplier
|μ| > 1 shows as growth by about |μ| per period until the motion leaves the orbit; a neutral
direction (a sticking friction state shifted) stays bounded; a stable orbit's perturbation decays.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from railhunt.dynamics.periodic import flow_alignment, poincare_jacobian, section_crossings
from railhunt.errors import RailhuntInputError

__all__ = ["PerturbationGrowth", "perturbation_growth", "GROWN_FACTOR"]

#: A perturbation that has grown by this factor has left the orbit's linear neighbourhood; the
#: growth rate is fitted on the returns before it, and the orbit counts as unstable [-].
GROWN_FACTOR = 10.0


@dataclass
class PerturbationGrowth:
    """Result of :func:`perturbation_growth`.

    Attributes
    ----------
    parameter : float
        Parameter value of the orbit [parameter unit].
    period : float
        The orbit's period T [s].
    size : float
        Start distance from the orbit, max-norm in scaled states [-].
    distances : ndarray (2, k)
        Scaled distance of the perturbed run's return j + 1 from the unperturbed run's, for the
        perturbation along +v and −v [-] (NaN after a run stopped or left the section).
    rates : ndarray (2,)
        Growth per period fitted to log distance up to the first return beyond
        :data:`GROWN_FACTOR` times ``size`` (all returns if none is) [-].
    multiplier : complex
        The linearisation's multiplier whose eigenvector v was perturbed: the largest of the return
        map (:func:`~railhunt.dynamics.periodic.poincare_jacobian`; NaN when ``direction`` was given).
    direction : ndarray (n,)
        The start perturbation along +v [state units].
    status : str
        "growing": some perturbation exceeded :data:`GROWN_FACTOR` × ``size``, or its run stopped
        or missed a return (unstable at this amplitude); "decaying": both rates below 1 − ``tol``; "bounded": neither (no growth
        seen in ``periods`` periods, as along a neutral direction).
    message : str
    """

    parameter: float
    period: float
    size: float
    distances: np.ndarray
    rates: np.ndarray
    multiplier: complex
    direction: np.ndarray
    status: str
    message: str
    parameter_name: str = "p"
    state_names: list = field(default_factory=list, repr=False)

    def to_xarray(self):
        """Distances per return and sign, with the rates, the multiplier and the verdict as attributes."""
        import xarray as xr

        ds = xr.Dataset(
            {"distance": (("sign", "return"), self.distances,
                          {"long_name": "scaled distance from the unperturbed run at the section", "units": "1"}),
             "rate": ("sign", self.rates, {"long_name": "fitted growth per period", "units": "1"})},
            coords={"sign": [1, -1], "return": np.arange(1, self.distances.shape[1] + 1)},
            attrs={"parameter": self.parameter, "parameter_name": self.parameter_name, "period_s": self.period,
                   "size": self.size, "multiplier_real": self.multiplier.real,
                   "multiplier_imag": self.multiplier.imag, "status": self.status, "message": self.message})
        if self.state_names:
            ds["direction"] = ("state", self.direction)
            ds = ds.assign_coords(state=list(self.state_names))
        return ds

    def plot(self, ax=None):
        """Distance per return on a log scale, with the linearisation's |μ|^k (see :mod:`railhunt.plots.continuation`)."""
        from railhunt.plots.continuation import plot_growth

        return plot_growth(self, ax=ax)


def _fitted_rate(dist, grown: float) -> float:
    """exp of the least-squares slope of log(distance) against the return number (with the start,
    distance 1 at return 0), up to the first return beyond ``grown`` or the last finite one."""
    d = np.concatenate([[1.0], dist])
    bad = ~(np.isfinite(d) & (d > 0))
    stop = np.nonzero(bad | (d > grown))[0]
    last = int(stop[0]) + 1 if stop.size else d.size
    keep = ~bad[:last]
    if keep.sum() < 2:
        return math.nan
    return float(np.exp(np.polyfit(np.arange(last)[keep], np.log(d[:last][keep]), 1)[0]))


def _leading_direction(lin, normal, scale):
    """The largest multiplier of the return map and its eigenvector on the active states (real
    part; the imaginary part for a vector with none): :func:`~railhunt.dynamics.periodic.poincare_jacobian`,
    which needs no trivial multiplier told apart; without f(x0), the largest multiplier of the
    monodromy matrix but the one whose eigenvector is the most nearly parallel to the flow
    (:func:`~railhunt.dynamics.periodic.flow_alignment`)."""
    f0 = getattr(lin, "vector_field", None)
    pj = poincare_jacobian(lin.monodromy, f0, normal) if f0 is not None else None
    if pj is not None:
        q, pr = pj
        mu, w = np.linalg.eig(pr)
        i = int(np.argmax(np.abs(mu)))
        vec = q @ w[:, i]
    else:
        mu, vecs = np.linalg.eig(lin.monodromy)
        order = np.argsort(-np.abs(mu), kind="stable")
        cos = flow_alignment(lin, vecs, scale) if mu.size > 1 else None
        i = int(order[0]) if cos is None else int(next(k for k in order if k != int(np.argmax(cos))))
        vec = vecs[:, i]
    v = np.real(vec) if np.any(np.real(vec)) else np.imag(vec)
    return complex(mu[i]), v


def perturbation_growth(problem, u, p: float, *, size: float = 1e-3, periods: int = 16, lin=None,
                        direction=None, tol: float | None = None) -> PerturbationGrowth:
    """How a small perturbation of a periodic orbit evolves on the problem's own map.

    Parameters
    ----------
    problem : ShootingProblem
        Its integrator, steps per period, section and state scales are used.
    u : ndarray (m,)
        The orbit's unknowns (active states, then the period T [s]), e.g. ``BranchPoint.u``.
    p : float
        Its parameter [parameter unit].
    size : float
        Start distance, max-norm in the problem's state scales [-].
    periods : int
        Returns to the section followed [-].
    lin : Linearization, optional
        The orbit's linearisation (default: computed, one run per unknown).
    direction : ndarray (n,), optional
        The perturbation [state units] instead of the eigenvector (its real part) of the return map's
        largest multiplier.
    tol : float, optional
        Rates within this of 1 count as bounded (default: the problem's ``stability_tol``).

    Returns
    -------
    PerturbationGrowth

    Notes
    -----
    The perturbation is projected onto the section (so both runs start on it) and its returns are
    compared with those of an unperturbed run from the same point, not with the point itself: the
    linear interpolation of a crossing between two steps then errs alike in both runs.
    """
    if not (math.isfinite(size) and size > 0):
        raise RailhuntInputError(f"perturbation_growth: size must be a positive number, got {size!r}")
    if int(periods) < 2:
        raise RailhuntInputError(f"perturbation_growth: periods must be at least 2, got {periods!r}")
    periods = int(periods)
    tol = float(problem.stability_tol if tol is None else tol)
    x0 = problem.state(u)
    period = float(u[-1])
    dt = period / problem.n_steps
    scale = np.asarray(problem.scale, dtype=float)
    mu_v = complex("nan")
    if direction is None:
        lin = lin if lin is not None else problem.linearize(u, p)
        mu_v, v = _leading_direction(lin, problem.section.normal[problem.active], scale[problem.active])
        d = np.zeros(problem.n)
        d[problem.active] = v
    else:
        d = np.asarray(direction, dtype=float).copy()
        if d.shape != (problem.n,) or not np.all(np.isfinite(d)) or not np.any(d):
            raise RailhuntInputError(f"perturbation_growth: direction must be {problem.n} finite numbers, not all 0")
    nrm = problem.section.normal
    d -= nrm * (nrm @ d) / (nrm @ nrm)
    big = float(np.max(np.abs(d / scale)))
    if not big > 0:
        raise RailhuntInputError("perturbation_growth: the direction lies across the section (nothing left on it)")
    d *= size / big
    duration = (periods + 0.5) * period
    t_r, x_r = problem.run(x0, duration, p, dt)
    _, xc_r = section_crossings(t_r, x_r, problem.section, 1)
    if xc_r.shape[0] < periods:
        raise RailhuntInputError(f"perturbation_growth: the unperturbed run returns {xc_r.shape[0]} times in "
                                 f"{periods} periods: not a periodic orbit of this map")
    dist = np.full((2, periods), np.nan)
    for row, sign in enumerate((1.0, -1.0)):
        t_p, x_p = problem.run(x0 + sign * d, duration, p, dt)
        _, xc_p = section_crossings(t_p, x_p, problem.section, 1)
        m = min(periods, xc_p.shape[0])
        if m:
            dist[row, :m] = np.max(np.abs((xc_p[:m] - xc_r[:m]) / scale)[:, problem.active], axis=1) / size
    rates = np.array([_fitted_rate(dist[r], GROWN_FACTOR) for r in range(2)])
    grown = bool(np.any(dist > GROWN_FACTOR)) or bool(np.any(np.isnan(dist)))
    if grown:
        status = "growing"
    elif np.all(rates < 1.0 - tol):
        status = "decaying"
    else:
        status = "bounded"
    word = {"growing": "grows beyond", "decaying": "decays", "bounded": "stays bounded, below"}[status]
    bound = f" {GROWN_FACTOR:g}× its start" if status != "decaying" else ""
    lead = f"; the linearisation's |μ| = {abs(mu_v):.4g}" if math.isfinite(abs(mu_v)) else ""
    message = (f"{status}: a perturbation of {size:g} (scaled) {word}{bound} within {periods} periods "
               f"(fitted growth per period {rates[0]:.4g} and {rates[1]:.4g}{lead})")
    return PerturbationGrowth(float(p), period, float(size), dist, rates, mu_v, d, status, message,
                              getattr(problem, "parameter_name", "p"), list(getattr(problem, "state_names", [])))
