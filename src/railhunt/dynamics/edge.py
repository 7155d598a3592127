"""Edge tracking: the unstable motion on the boundary between two attractors, by simulation alone.

Where two attractors coexist at one parameter value (a vehicle at rest and hunting on its large
cycle, below the linear critical speed), the boundary between their basins holds an unstable
motion with one unstable direction, here the unstable hunting cycle between them. No forward
simulation settles on it, but bisection between a start that ends on one attractor and a start
that ends on the other keeps a trajectory close to the boundary, and a trajectory held there long
enough lands on that unstable motion, the *edge state* (Skufca, Yorke & Eckhardt, "Edge of chaos
in a parallel shear flow", Phys. Rev. Lett. 96, 174101, 2006; Schneider, Eckhardt & Yorke,
"Turbulence transition and the edge of chaos in pipe flow", Phys. Rev. Lett. 99, 034502, 2007).

The algorithm, with a flow φ and a test ``upper`` that says which attractor a run reached:

1. bisect on the segment between ``x_lower`` and ``x_upper`` until the bracket is ``tol`` wide
   (in the state scales);
2. advance both ends by ``t_advance`` (shorter than the time they take to part) and keep the lower
   end's trajectory as the next stretch of the edge trajectory; check that the advanced ends
   still go their ways (else ``upper`` does not tell the attractors apart, and the run says so);
3. repeat from the two advanced ends.

The edge trajectory then gives a start for Newton's method (:func:`railhunt.dynamics.periodic.
orbit_from_trajectory`, :func:`~railhunt.dynamics.periodic.find_periodic_orbit`), which converges
on unstable orbits as well as on stable ones, and continuation follows its branch.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from railhunt.errors import RailhuntInputError

__all__ = ["EdgeTrack", "track_edge"]


@dataclass
class EdgeTrack:
    """A trajectory held on the boundary between two basins (:func:`track_edge`).

    Attributes
    ----------
    t : ndarray (K,)
        Time along the edge trajectory [s] (the rounds' stretches put end to end).
    states : ndarray (K, n)
        The edge trajectory [state units].
    lower, upper : ndarray (n,)
        The last bracket: a state whose run ends on the lower attractor and one on the upper
        [state units].
    width : ndarray (R,)
        Width of the bracket after each round's bisection (largest scaled difference) [-].
    rounds : int
        Rounds completed.
    n_runs : int
        Runs of the flow, classification runs and advances.
    state_names, state_units : list of str
    status, message : str
    """

    t: np.ndarray
    states: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    width: np.ndarray
    rounds: int
    n_runs: int
    state_names: list = field(default_factory=list)
    state_units: list = field(default_factory=list)
    status: str = "ok"
    message: str = "ok"

    def to_xarray(self):
        import xarray as xr

        n = self.states.shape[1] if self.states.ndim == 2 else self.lower.size
        names = self.state_names or [f"x{i}" for i in range(n)]
        units = self.state_units or ["-"] * n
        ds = xr.Dataset({name: ("time", self.states[:, i], {"units": units[i]}) for i, name in enumerate(names)},
                        coords={"time": ("time", self.t, {"units": "s"})},
                        attrs={"status": self.status, "message": self.message, "rounds": self.rounds,
                               "n_runs": self.n_runs})
        ds["bracket_width"] = ("round", self.width, {"units": "-", "long_name": "bracket width (state scales)"})
        return ds

    def plot(self, state: int | str = 0, ax=None, **kwargs):
        from railhunt.plots.dynamics import plot_edge_track

        return plot_edge_track(self, state, ax=ax, **kwargs)


def track_edge(flow: Callable, upper: Callable, x_lower, x_upper, *, t_advance: float, rounds: int = 8,
               tol: float = 1e-6, scale=None, max_bisections: int = 60, progress: Callable | None = None,
               state_names=None, state_units=None) -> EdgeTrack:
    """Hold a trajectory on the boundary between two basins by bisection (module docstring).

    Parameters
    ----------
    flow : callable
        ``flow(x0, duration) -> (t, states)``: a run from ``x0`` sampled from t = 0 (``states[0]``
        is ``x0``) to ``duration`` [s]; a run that stops early returns what it computed.
    upper : callable
        ``upper(x0) -> bool``: whether the run from ``x0`` ends on the upper attractor (the test
        runs the flow itself, as long as it needs to decide).
    x_lower, x_upper : array_like (n,)
        Starts whose runs end on the lower and on the upper attractor [state units].
    t_advance : float
        Time both ends are advanced per round [s]; shorter than the time they take to part.
    rounds : int
        Rounds of bisection and advance.
    tol : float
        Bisection ends when the bracket is this wide in the state scales [-].
    scale : array_like (n,), optional
        State scales (default 1).
    max_bisections : int
        Bisections per round at most.
    progress : callable, optional
        ``progress(dict)`` after every round (round, bracket width, runs).

    Returns
    -------
    EdgeTrack
        status "ok", or "failed" when the starts do not bracket the boundary (nothing computed)
        or a bisection does not reach ``tol`` (what was computed is kept).
    """
    lo = np.array(x_lower, dtype=float)
    hi = np.array(x_upper, dtype=float)
    if lo.shape != hi.shape or lo.ndim != 1:
        raise RailhuntInputError(f"x_lower and x_upper must be states of one length, got {lo.shape} and {hi.shape}")
    if not (t_advance > 0 and math.isfinite(t_advance)):
        raise RailhuntInputError(f"t_advance must be a positive time [s], got {t_advance!r}")
    sc = np.ones(lo.size) if scale is None else np.asarray(scale, dtype=float)
    n_runs = 0

    def width(a, b):
        return float(np.max(np.abs(a - b) / sc))

    def wrong_end(a, b):
        """None if a's run ends below and b's above the boundary, else the end that does not
        (two runs)."""
        up_a, up_b = upper(a), upper(b)
        return "lower" if up_a else (None if up_b else "upper")

    names, units = list(state_names or []), list(state_units or [])
    empty = np.zeros((0, lo.size))
    wrong = wrong_end(lo, hi)
    n_runs += 2
    if wrong:
        which = ("x_lower ends on the upper attractor" if wrong == "lower"
                 else "x_upper does not end on the upper attractor")
        return EdgeTrack(np.zeros(0), empty, lo, hi, np.zeros(0), 0, n_runs, names, units, "failed",
                         f"failed: the starts do not bracket the boundary ({which})")
    ts, xs, widths = [], [], []
    t_off = 0.0
    done_rounds = 0
    status, message = "ok", f"ok: {rounds} rounds"
    for rnd in range(rounds):
        for _ in range(max_bisections):
            if width(lo, hi) < tol:
                break
            mid = 0.5 * (lo + hi)
            n_runs += 1
            if upper(mid):
                hi = mid
            else:
                lo = mid
        widths.append(width(lo, hi))
        if widths[-1] >= tol:
            status = "failed"
            message = (f"failed: round {rnd + 1}: the bracket is still {widths[-1]:.3g} wide after "
                       f"{max_bisections} bisections (tol {tol:g})")
            break
        t_l, x_l = flow(lo, t_advance)
        t_h, x_h = flow(hi, t_advance)
        n_runs += 2
        done = min(float(t_l[-1]), float(t_h[-1]))
        ts.append(np.asarray(t_l) + t_off)
        xs.append(np.asarray(x_l))
        if done < t_advance * (1 - 1e-9):
            status = "failed"
            message = f"failed: round {rnd + 1}: a run stopped at {done:.4g} s of {t_advance:g} s"
            break
        t_off += t_advance
        lo, hi = np.array(x_l[-1], dtype=float), np.array(x_h[-1], dtype=float)
        # the advanced ends must still bracket the boundary: they do if ``upper`` tells the
        # attractors apart, not if it only reads where a run is after a fixed time (a slow decay
        # read as "upper" at that time is "lower" a little later)
        wrong = wrong_end(lo, hi)
        n_runs += 2
        if wrong:
            status = "failed"
            message = (f"failed: round {rnd + 1}: after the advance the {wrong} end changed sides: ``upper`` "
                       f"does not tell the attractors apart (run it longer, or test for the attractor itself)")
            break
        done_rounds += 1
        if progress:
            progress({"round": done_rounds, "width": widths[-1], "runs": n_runs})
    t = np.concatenate(ts) if ts else np.zeros(0)
    x = np.concatenate(xs) if xs else empty
    return EdgeTrack(t, x, lo, hi, np.asarray(widths), done_rounds, n_runs, names, units, status, message)
