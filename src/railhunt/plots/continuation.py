"""Figures of periodic orbits and branches (:mod:`railhunt.dynamics.periodic`, :mod:`railhunt.dynamics.continuation`).

Bifurcation diagram: amplitude versus parameter, stable orbits solid, unstable dashed, folds marked
with circles, period doublings with squares, tori with diamonds, a Hopf start with a triangle.
"""
from __future__ import annotations

import numpy as np

from railhunt.plots.dynamics import _axes

__all__ = ["plot_branch", "branch_title", "plot_orbit", "plot_branches", "plot_growth"]

_MARKERS = {"fold": ("o", "C3", "fold"), "period_doubling": ("s", "C1", "period doubling"),
            "torus": ("D", "C4", "torus"), "hopf": ("^", "C2", "Hopf"), "branch_point": ("x", "C5", "branch point")}


#: Line style of an orbit's stability verdict (BranchPoint.stability): an undetermined orbit's
#: multipliers do not show it stable or unstable, so it is drawn as neither.
STABILITY_STYLE = {"stable": "-", "unstable": "--", "undetermined": ":"}


def _runs(values):
    """(start, stop) index pairs of the runs of equal values in an array (stop inclusive + 1)."""
    values = np.asarray(values)
    if values.size == 0:
        return []
    edges = np.flatnonzero(values[1:] != values[:-1]) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [values.size]])
    return list(zip(starts, stops))


def plot_branch(branch, ax=None, observable: str | None = None, scale: float | None = None, label: str = "",
                color: str = "C0"):
    """Bifurcation diagram of a :class:`~railhunt.dynamics.continuation.Branch`.

    Parameters
    ----------
    branch : Branch
    ax : matplotlib Axes, optional
    observable : str, optional
        Which amplitude to draw (default: the one with the largest amplitude).
    scale : float, optional
        Factor for the amplitude axis (default 1000 for metres, drawn in mm).
    """
    fig, ax = _axes(ax, figsize=(7, 4.5))
    p = branch.parameter
    if p.size == 0:
        ax.set_title(branch.message, fontsize="small")
        return fig
    if "amplitude" in branch.points[0].data:
        amp = branch.data("amplitude")
        names = list(branch.observables)
        k = names.index(observable) if observable in names else int(np.nanargmax(np.nanmax(amp, axis=0)))
        y = amp[:, k]
        unit = branch.observable_units[k] if branch.observable_units else "-"
        name = names[k] if names else "amplitude"
    else:
        y = np.array([np.max(np.abs(pt.u[:-1])) for pt in branch.points])
        unit, name, k = "-", "max |u|", None
    if scale is None:
        scale = 1e3 if unit == "m" else 1.0
    shown_unit = "mm" if (unit == "m" and scale == 1e3) else unit
    verdict = branch.stability
    for a, b in _runs(verdict):
        lo, hi = max(a - 1, 0), b          # overlap by one point so the line is unbroken
        ax.plot(p[lo:hi], scale * y[lo:hi], ls=STABILITY_STYLE.get(verdict[a], ":"), color=color,
                label=(label or "orbits") + f" ({verdict[a]})")
    seen = set()
    for s in branch.special:
        marker, c, text = _MARKERS.get(s.kind, ("*", "k", s.kind))
        if s.kind == "hopf" and s.index < 0:
            ys = 0.0
        elif "amplitude" in s.data and k is not None:
            ys = float(np.atleast_1d(s.data["amplitude"])[k])
        else:
            j = min(s.index + 1, len(branch.points) - 1)
            ys = float(np.interp(s.parameter, p[[max(j - 1, 0), j]], y[[max(j - 1, 0), j]])) if j > 0 else y[0]
        ax.plot([s.parameter], [scale * ys], marker, color=c, ms=8, mfc="none" if not s.located else c,
                label=f"{text}" if text not in seen else None)
        if s.kind in ("fold", "hopf", "period_doubling", "torus") and s.located or s.kind == "fold":
            ax.annotate(f"{s.parameter:.2f}", (s.parameter, scale * ys), textcoords="offset points",
                        xytext=(4, 4), fontsize="x-small")
        seen.add(text)
    # one legend entry per kind of line
    handles, labels = ax.get_legend_handles_labels()
    uniq = {}
    for h, lab in zip(handles, labels):
        uniq.setdefault(lab, h)
    ax.legend(uniq.values(), uniq.keys(), fontsize="small")
    ax.set_xlabel(f"{branch.parameter_name} [{branch.parameter_unit}]")
    ax.set_ylabel(f"amplitude {name} [{shown_unit}]")
    ax.set_title(branch_title(branch), fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def branch_title(branch) -> str:
    """What a bifurcation diagram shows, in words: the branch, its range and its folds; the status
    only where the branch did not end "ok" (the message itself is in summary.json)."""
    p, unit = branch.parameter, branch.parameter_unit
    n = branch.stability_counts()
    # an undetermined orbit is counted as such, never among the stable ones
    counts = f"{n['stable']} stable" + (f", {n['undetermined']} undetermined" if n["undetermined"] else "")
    lines = [f"Limit cycles by continuation in {branch.parameter_name}: {p.size} orbits "
             f"({counts}) from {np.min(p):.4g} to {np.max(p):.4g} {unit}"]
    folds = [s.parameter for s in branch.special if s.kind == "fold"]
    if folds:
        lines.append("folds at " + ", ".join(f"{v:.4g}" for v in sorted(folds)) + f" {unit}")
    if branch.status != "ok":
        lines.append(f"branch status: {branch.status} (its message is in summary.json)")
    return "\n".join(lines)


def plot_branches(branches, ax=None, observable: str | None = None, labels=None):
    """Several branches on one diagram (e.g. the continuation beside a ramp)."""
    fig, ax = _axes(ax, figsize=(7, 4.5))
    for i, br in enumerate(branches):
        plot_branch(br, ax=ax, observable=observable, label=(labels or [""] * len(branches))[i], color=f"C{i}")
    return fig


def plot_orbit(orbit, ax=None, i: int = 0, j: int | None = None):
    """A :class:`~railhunt.dynamics.periodic.PeriodicOrbit`: state i against state j (default its rate)."""
    fig, ax = _axes(ax, figsize=(5, 4.5))
    if orbit.x is None:
        ax.set_title(orbit.message, fontsize="small")
        return fig
    n = orbit.x.shape[1]
    if j is None:
        j = (i + n // 2) % n if n > 1 else 0
    ax.plot(orbit.x[:, i], orbit.x[:, j], "-")
    ax.plot([orbit.state[i]], [orbit.state[j]], "o", color="C3", label="section point")
    names = orbit.state_names or [f"x{k}" for k in range(n)]
    ax.set_xlabel(names[i])
    ax.set_ylabel(names[j])
    ax.set_title(f"T = {orbit.period:.5g} s, {'stable' if orbit.stable else 'unstable'}", fontsize="small")
    ax.legend(fontsize="small")
    return fig


def plot_growth(growth, ax=None):
    """A :class:`~railhunt.dynamics.growth.PerturbationGrowth`: distance per return (log scale) for
    both signs, beside the growth |μ|^k that the linearisation's multiplier predicts."""
    fig, ax = _axes(ax, figsize=(6, 4))
    k = np.arange(1, growth.distances.shape[1] + 1)
    for row, (sign, color) in enumerate(((+1, "C0"), (-1, "C1"))):
        ax.semilogy(k, growth.distances[row], "o-", color=color, ms=3,
                    label=f"{'+' if sign > 0 else '−'}v, fitted {growth.rates[row]:.3g} per period")
    mu = abs(growth.multiplier)
    if np.isfinite(mu):
        ax.semilogy(k, mu ** k, "k--", lw=1, label=f"|μ|^k, |μ| = {mu:.3g} (linearisation)")
    ax.set_xlabel("return to the section")
    ax.set_ylabel("distance / start distance")
    ax.set_title(f"{growth.parameter_name} = {growth.parameter:.6g}: {growth.status}", fontsize="small")
    ax.legend(fontsize="small")
    return fig
