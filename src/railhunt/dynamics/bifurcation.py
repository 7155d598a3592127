"""Bifurcation diagrams from simulations: local maxima of a coordinate versus a parameter.

Runs are started from several initial conditions (e.g. on and off the limit cycle) at every
parameter value, so that coexisting attractors appear as separate branches.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

__all__ = ["local_maxima", "BifurcationDiagram", "bifurcation_diagram", "attractor_levels"]


def local_maxima(t, y, *, t_min: float | None = None, refine: bool = True):
    """Local maxima of a sampled signal, refined by a parabola through three samples.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times [s].
    y : array_like, shape (N,)
        Signal (any unit).
    t_min : float, optional
        Ignore samples before this time (the transient) [s].
    refine : bool
        Fit a parabola through each maximum sample and its neighbours (uniform sampling assumed
        locally): the error of the peak value falls from O(Δt²·ÿ) to O(Δt³).

    Returns
    -------
    times, values : ndarray
        Times [s] and values of the maxima, in time order. A signal without an interior maximum
        (an equilibrium reached monotonically) returns its last sample as the single "maximum", so
        that stationary runs still appear on the diagram.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t_min is not None:
        keep = t >= t_min
        t, y = t[keep], y[keep]
    if y.size == 0:
        return np.empty(0), np.empty(0)
    if y.size < 3:
        return t[-1:].copy(), y[-1:].copy()
    a, b, c = y[:-2], y[1:-1], y[2:]
    i = np.flatnonzero((b > a) & (b >= c)) + 1
    if i.size == 0:
        return t[-1:].copy(), y[-1:].copy()
    if not refine:
        return t[i], y[i]
    ya, yb, yc = y[i - 1], y[i], y[i + 1]
    den = ya - 2.0 * yb + yc
    with np.errstate(invalid="ignore", divide="ignore"):
        delta = np.where(den < 0, 0.5 * (ya - yc) / den, 0.0)
    delta = np.clip(delta, -0.5, 0.5)
    h = 0.5 * (t[i + 1] - t[i - 1])
    return t[i] + delta * h, yb - 0.25 * (ya - yc) * delta


@dataclass
class BifurcationDiagram:
    """Local maxima of a coordinate versus a parameter, per initial condition.

    Attributes
    ----------
    parameter : ndarray, shape (p,)
        Parameter values (e.g. speeds [m/s]).
    starts : list of str
        Labels of the initial conditions (e.g. "on cycle", "off cycle").
    maxima : ndarray, shape (p, s, k)
        Local maxima after the transient, NaN-padded to the longest run.
    parameter_name, coordinate_name : str
    parameter_units, coordinate_units : str
    run_status : ndarray of str, shape (p, s)
        Status of each run ("ok", or the simulation's failure).
    status, message : str
    """

    parameter: np.ndarray
    starts: list
    maxima: np.ndarray
    parameter_name: str = "parameter"
    coordinate_name: str = "y"
    parameter_units: str = ""
    coordinate_units: str = ""
    run_status: np.ndarray | None = None
    status: str = "ok"
    message: str = "ok"

    @classmethod
    def from_runs(cls, parameter, starts, maxima_lists, **kwargs) -> "BifurcationDiagram":
        """Assemble from ``maxima_lists[i][j]`` = 1-D maxima of run (parameter i, start j)."""
        parameter = np.asarray(parameter, dtype=float)
        k = max((len(m) for row in maxima_lists for m in row), default=0)
        arr = np.full((parameter.size, len(starts), max(k, 1)), np.nan)
        for i, row in enumerate(maxima_lists):
            for j, m in enumerate(row):
                arr[i, j, :len(m)] = m
        return cls(parameter, list(starts), arr, **kwargs)

    def levels(self, index: int, start: int | str, rel_tol: float = 1e-2):
        """Distinct maximum levels of one run (see :func:`attractor_levels`)."""
        j = self.starts.index(start) if isinstance(start, str) else start
        return attractor_levels(self.maxima[index, j], rel_tol=rel_tol)

    def to_xarray(self):
        import xarray as xr

        ds = xr.Dataset(
            {"maxima": (("parameter", "start", "k"), self.maxima,
                        {"long_name": f"local maxima of {self.coordinate_name}",
                         "units": self.coordinate_units})},
            coords={"parameter": ("parameter", self.parameter,
                                  {"long_name": self.parameter_name,
                                   "units": self.parameter_units}),
                    "start": np.asarray(self.starts, dtype=str)},
            attrs={"status": self.status, "message": self.message},
        )
        if self.run_status is not None:
            ds["run_status"] = (("parameter", "start"), np.asarray(self.run_status, dtype=str))
        return ds

    def plot(self, ax=None, **kwargs):
        from railhunt.plots.dynamics import plot_bifurcation_diagram

        return plot_bifurcation_diagram(self, ax=ax, **kwargs)


def attractor_levels(maxima, rel_tol: float = 1e-2):
    """Distinct levels among the maxima of one run (1 for a limit cycle, k for period-k).

    Parameters
    ----------
    maxima : array_like
        Maxima of one run (NaNs ignored).
    rel_tol : float
        Maxima within rel_tol·max|maxima| of each other are one level [-].

    Returns
    -------
    ndarray
        The sorted distinct levels (mean of each group).
    """
    m = np.sort(np.asarray(maxima, dtype=float)[np.isfinite(maxima)])
    if m.size == 0:
        return m
    tol = rel_tol * max(np.max(np.abs(m)), np.finfo(float).tiny)
    groups = np.split(m, np.flatnonzero(np.diff(m) > tol) + 1)
    return np.array([g.mean() for g in groups])


def bifurcation_diagram(run: Callable, values: Sequence[float], starts: Mapping[str, object], *,
                        t_min: float, parameter_name: str = "parameter",
                        coordinate_name: str = "y", parameter_units: str = "",
                        coordinate_units: str = "", map_function: Callable | None = None
                        ) -> BifurcationDiagram:
    """Run ``run(value, start)`` for every value and start, and collect the local maxima.

    Parameters
    ----------
    run : callable
        ``run(value, initial_state) -> (t, y)`` or ``(t, y, status)``: one run at a constant
        parameter from the given initial state, returning times [s] and the chosen coordinate.
    values : sequence of float
        Parameter values.
    starts : mapping of str to initial state
        Labelled initial conditions, e.g. ``{"on cycle": x_big, "off cycle": x_small}``.
    t_min : float
        Transient discarded before the maxima are taken [s].
    parameter_name, coordinate_name, parameter_units, coordinate_units : str
        Labels for the Dataset and the plot.
    map_function : callable, optional
        ``map_function(func, items) -> list`` to run the runs (default: the built-in serial
        ``map``); for many long runs, use :func:`railhunt.dynamics.sweep.run_sweep` with a task that
        returns the maxima instead.

    Returns
    -------
    BifurcationDiagram
    """
    labels = list(starts)
    items = [(v, lab) for v in values for lab in labels]

    def one(item):
        v, lab = item
        out = run(v, starts[lab])
        t, y = out[0], out[1]
        st = out[2] if len(out) > 2 else "ok"
        return local_maxima(t, y, t_min=t_min)[1], st

    mapped = list((map_function or map)(one, items))
    maxima = [[mapped[i * len(labels) + j][0] for j in range(len(labels))]
              for i in range(len(values))]
    run_status = np.array([[str(mapped[i * len(labels) + j][1]) for j in range(len(labels))]
                           for i in range(len(values))], dtype=object)
    bad = int(np.sum(run_status != "ok"))
    status = "ok" if bad == 0 else "partial"
    message = f"{status}: {len(items)} runs" + (f", {bad} not ok" if bad else "")
    return BifurcationDiagram.from_runs(values, labels, maxima, parameter_name=parameter_name,
                                        coordinate_name=coordinate_name,
                                        parameter_units=parameter_units,
                                        coordinate_units=coordinate_units,
                                        run_status=run_status.astype(str), status=status,
                                        message=message)
