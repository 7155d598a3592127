"""The report's section on a branch of cycles by continuation (issue 10), for any vehicle: what
the branch covers, why it stopped, its residuals, its special points, and its lowest fold beside
the simulation's nonlinear critical speed. One piece of code for the report of every
vehicle (:mod:`railhunt.report.builder`)."""
from __future__ import annotations

import math

import numpy as np

from railhunt.text import plain

TITLE = "Branch of cycles (continuation)"
#: Orbits listed one by one (a longer branch gets its residual range).
MAX_LISTED = 12

_KIND_NOTE = {
    "branch_point": "a real multiplier through +1",
    "period_doubling": "a real multiplier through −1",
    "torus": "a complex pair through the unit circle",
    "fold": "the branch turns in speed",
    "hopf": "the orbits shrink onto the stationary run",
}


def _map_step(br) -> str:
    """", RK4 at … ms" when the branch kept its map step: on a flange stretch the folds move with it
    (docs/continuation.md: the Cooperrider car's both-bogie fold 76.86, 76.05 and 72.89 m/s at 1.25,
    0.625 and 0.3125 ms)."""
    dt = (br.extra or {}).get("dt")
    return f", RK4 at {1e3 * float(dt):.4g} ms" if dt else ""


def branch_section(br, *, start: str, reference=None, note: str = "") -> dict:
    """Paragraphs, tables and numbers of a :class:`~railhunt.dynamics.continuation.Branch`.

    Parameters
    ----------
    br : Branch
    start : str
        Where the branch started, e.g. "the cycle settled at 30 m/s".
    reference : (float, str), optional
        The nonlinear critical speed by simulation [m/s] and where it comes from, compared with
        the branch's lowest fold.
    note : str, optional
        A paragraph on what the multipliers of this vehicle's map can tell (after the stop reason).

    Returns
    -------
    dict
        ``text`` (markdown paragraphs), ``tables`` ([(header, rows)]), ``numbers`` (for
        numbers.json) and ``figure`` (the branch has points to draw).
    """
    pts = br.points
    v = br.parameter if pts else np.array([math.nan])
    res = np.array([p.residual for p in pts]) if pts else np.array([math.nan])
    folds = [s for s in br.special if s.kind == "fold"]
    lowest = min(folds, key=lambda s: s.parameter) if folds else None
    changes = [s for s in br.special if s.kind in ("fold", "branch_point", "period_doubling", "torus")]
    symmetric = bool(br.extra.get("symmetric")) if br.extra else False
    numbers = {"status": br.status, "message": br.message, "orbits": len(pts),
               "speed_min_m_s": float(np.min(v)), "speed_max_m_s": float(np.max(v)),
               "folds_m_s": [s.parameter for s in folds], "lowest_fold_m_s": lowest.parameter if lowest else None,
               "residual_max": float(np.max(res)), "residual_median": float(np.median(res)),
               "stability_changes_m_s": [s.parameter for s in changes], "wall_s": float(br.wall_s),
               "runs": int(br.n_runs), "symmetric_orbits": symmetric}
    text = [f"Periodic orbits by shooting from {start}, followed in the speed by pseudo-arclength continuation "
            f"(docs/continuation.md){' as symmetric orbits x(t + T/2) = R x(t) (the half-period map)' if symmetric else ''}: "
            f"{len(pts)} orbits from {np.min(v):.2f} to {np.max(v):.2f} m/s in {br.wall_s:.0f} s "
            f"({br.n_runs} runs of the map{_map_step(br)}). "
            + (f"{plain(br.message)}." if br.status == "ok" else f"It stopped: {plain(br.message)}.")]
    if note:
        text.append(note)
    if pts:
        text.append(f"Scaled residuals of the converged orbits: {np.min(res):.2g} to {np.max(res):.2g} "
                    f"(median {np.median(res):.2g}).")
    if reference is not None and np.isfinite(reference[0]):
        ref, src = reference
        numbers["reference_m_s"] = float(ref)
        if lowest is not None:
            numbers["fold_minus_reference_m_s"] = lowest.parameter - ref
            text.append(f"Lowest fold {lowest.parameter:.2f} m/s ({'located' if lowest.located else 'detected'}) "
                        f"against the nonlinear critical speed by simulation, {ref:.2f} m/s ({src}): "
                        f"{lowest.parameter - ref:+.2f} m/s.")
        else:
            text.append(f"The branch has no fold: it stops at {np.min(v):.2f} m/s, above the nonlinear critical "
                        f"speed by simulation, {ref:.2f} m/s ({src}).")
    tables = []
    if 0 < len(pts) <= MAX_LISTED:
        tables.append((["speed [m/s]", "period [s]", "residual", "Newton iterations", "stability"],
                       [[f"{p.parameter:.4f}", f"{p.data.get('period', math.nan):.6f}", f"{p.residual:.2g}",
                         str(p.iterations), p.stability + (f" ({p.n_unstable} outside)" if p.n_unstable else "")] for p in pts]))
    if br.special:
        rows = []
        for s in br.special:
            mu = complex(s.multiplier)
            rows.append([s.kind, f"{s.parameter:.3f}", _KIND_NOTE.get(s.kind, ""),
                         "–" if not np.isfinite(mu.real) else f"{abs(mu):.4f} ∠ {math.degrees(math.atan2(mu.imag, mu.real)):.0f}°",
                         plain(s.message)])
        tables.append((["kind", "speed [m/s]", "meaning", "multiplier", "note"], rows))
        if any(s.kind == "branch_point" for s in br.special):
            text.append("A branch point is a real multiplier crossing +1 away from a fold." + (
                " On symmetric orbits it is a symmetry-breaking bifurcation (a multiplier of the half-period map "
                "through −1), where orbits without the symmetry branch off; they are not followed here."
                if symmetric else " On this map the trivial multiplier sits at 1 only within the error of its "
                "finite differences, so these points are not confirmed."))
    return {"text": text, "tables": tables, "numbers": numbers, "figure": bool(pts)}


def stability_loss_section(br, *, start: str, reference=None) -> dict:
    """Paragraph and numbers of a branch followed from a stable cycle: where it first loses its
    stability (the first torus, period doubling, branch point or fold), beside a simulation's
    estimate of where the cycle stops being an attractor, and its folds.

    Parameters
    ----------
    br : Branch
    start : str
        Where the branch started.
    reference : (float, float, str), optional
        The simulation's estimate [m/s], its uncertainty [m/s] and where it comes from.

    Returns
    -------
    dict
        ``text`` (markdown paragraphs), ``numbers`` and ``figure`` (the branch has points to draw).
    """
    pts = br.points
    v = br.parameter if pts else np.array([math.nan])
    # the first special point between an orbit with no multiplier shown outside the unit circle and
    # one with some (an orbit with a multiplier within the tolerance of the circle, e.g. a sticking
    # friction state's, is not shown stable, but it is where a multiplier leaves that counts)
    k_loss = next((k for k in range(len(pts) - 1) if pts[k].n_unstable == 0 < pts[k + 1].n_unstable), None)
    losses = [s for s in br.special if s.index == k_loss
              and s.kind in ("torus", "period_doubling", "branch_point", "fold")]
    first = losses[0] if losses else None
    fold_points = [s for s in br.special if s.kind == "fold"]
    folds = [s.parameter for s in fold_points]

    def saddle_node(s):         # a real multiplier through +1: the count of unstable ones changes
        return s.index + 1 < len(pts) and pts[s.index].n_unstable != pts[s.index + 1].n_unstable
    numbers = {"status": br.status, "message": br.message, "orbits": len(pts),
               "speed_min_m_s": float(np.min(v)), "speed_max_m_s": float(np.max(v)),
               "stability_lost_m_s": first.parameter if first else None, "stability_lost_by": first.kind if first else None,
               "folds_m_s": folds, "wall_s": float(br.wall_s), "runs": int(br.n_runs)}
    text = [f"From {start}: {len(pts)} orbits from {np.min(v):.2f} to {np.max(v):.2f} m/s in {br.wall_s:.0f} s "
            f"({br.n_runs} runs of the map{_map_step(br)})."]
    if first is None and k_loss is None:
        text.append("The branch keeps its stability over that range.")
    elif first is None:
        text.append(f"It loses its stability between {pts[k_loss].parameter:.2f} and {pts[k_loss + 1].parameter:.2f} m/s.")
    else:
        mu = complex(first.multiplier)
        text.append(f"It loses its stability at {first.parameter:.2f} m/s: {_KIND_NOTE[first.kind]}"
                    + (f" at ±{abs(math.degrees(math.atan2(mu.imag, mu.real))):.0f}°" if first.kind == "torus" else "")
                    + f" ({'located' if first.located else 'interpolated between two orbits'}).")
        if reference is not None and np.isfinite(reference[0]):
            ref, unc, src = reference
            numbers["reference_m_s"] = float(ref)
            text.append(f"Beside it, {src}: {ref:.2f} ± {unc:.2f} m/s ({first.parameter - ref:+.2f} m/s).")
    if folds:
        text.append("Folds of the branch: " + ", ".join(
            f"{f.parameter:.3f}" + ("" if saddle_node(f) else " (no multiplier through +1: a turn within a family "
                                                              "of orbits, not a saddle node)")
            for f in fold_points) + " m/s.")
    text.append(f"{'Continuation' if br.status == 'ok' else 'It stopped'}: {plain(br.message)}.")
    return {"text": text, "numbers": numbers, "figure": bool(pts)}
