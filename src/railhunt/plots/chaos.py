"""Figures of a vehicle's chaos analysis (:mod:`railhunt.studies.vehicle_chaos`); only this layer draws.

Every function takes a result object and returns a :class:`matplotlib.figure.Figure` on the
non-interactive Agg canvas; saving is the caller's (``railhunt.plots.vehicle.save_figure``).
"""
from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from railhunt.plots.vehicle import MIN_FONT, add_kmh_axis, legend, legend_outside, state_words
from railhunt.text import speed_g

__all__ = ["CLASS_COLOURS", "plot_motion", "plot_chaos_scan", "plot_divergence"]

#: Colour of each class of motion.
CLASS_COLOURS = {"stationary": "0.5", "periodic": "C0", "quasi-periodic": "C2", "chaotic": "C3",
                 "uncertain": "C1", "stopped": "k"}


def _figure(**kwargs):
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def plot_motion(result, last: float = 5.0):
    """One speed: recorded coordinates over the last ``last`` seconds with the section crossings,
    the Poincaré points (wheelset 1 y against the other coordinate), and the running λ_max."""
    fig = _figure(figsize=(11, 3.6), layout="constrained")
    ax_t, ax_p, ax_l = fig.subplots(1, 3, width_ratios=(2.2, 1.2, 1.4))
    t = result.t
    colour = CLASS_COLOURS.get(result.label, "C1")
    if t.size:
        w = t >= t[-1] - last
        for j, name in enumerate(result.section_names):
            ax_t.plot(t[w], 1e3 * result.series[w, j], lw=0.8, color=f"C{j}", label=state_words(name))
        ws = result.section_times >= t[-1] - last
        for j in range(len(result.section_names)):
            ax_t.plot(result.section_times[ws], 1e3 * result.section_points[ws, j], "o", ms=3,
                      mfc="none", color=f"C{j}")
        legend(ax_t)
    ax_t.set_xlabel("time [s]")
    ax_t.set_ylabel("lateral displacement [mm]")
    ax_t.set_title(f"{speed_g(result.speed)}: {result.label}", fontsize="small")
    pts = result.section_points
    if pts.shape[0]:
        if pts.shape[1] >= 2:
            ax_p.plot(1e3 * pts[:, 1], 1e3 * pts[:, 0], ".", ms=3, color=colour)
            ax_p.set_xlabel(f"{state_words(result.section_names[1])} [mm]")
            ax_p.set_ylabel(f"{state_words(result.section_names[0])} [mm]")
        else:
            ax_p.plot(np.arange(pts.shape[0]), 1e3 * pts[:, 0], ".", ms=3, color=colour)
            ax_p.set_xlabel("crossing")
            ax_p.set_ylabel(f"{state_words(result.section_names[0])} [mm]")
    ax_p.set_title(f"Poincaré section ({pts.shape[0]} points)", fontsize="small")
    lyap = result.lyapunov
    if lyap is not None and lyap.times.size:
        ax_l.plot(lyap.times, lyap.running_estimate, lw=0.8, color=colour)
        ax_l.axhline(result.lyapunov_exponent, color="k", ls="--", lw=0.8,
                     label=f"λ = {result.lyapunov_exponent:.3g} ± {result.lyapunov_standard_error:.2g} 1/s")
        ax_l.axhline(0.0, color="0.5", lw=0.6)
        tail = lyap.running_estimate[lyap.times >= lyap.times[0] + result.options.get("lyapunov_align", 0.0)]
        tail = tail[np.isfinite(tail)]
        if tail.size > 10:               # the first renormalisations (alignment) go off the scale
            lo, hi = np.percentile(tail, [1, 99])
            pad = 0.2 * max(hi - lo, 0.05)
            ax_l.set_ylim(min(lo, 0.0) - pad, max(hi, 0.0) + pad)
        legend(ax_l)
    ax_l.set_xlabel("time [s]")
    ax_l.set_ylabel("largest Lyapunov exponent,\nrunning estimate [1/s]")
    fig.suptitle(f"Class of motion at {result.speed:g} m/s: time history, Poincaré section, Lyapunov exponent",
                 fontsize="small")
    return fig


def plot_chaos_scan(result, coordinate: str | None = None, section: str | None = None):
    """Poincaré values of a coordinate versus speed coloured by class (a bifurcation-like diagram),
    and the largest Lyapunov exponent versus speed, labelled in words (``section``: default the
    result's section state)."""
    fig = _figure(figsize=(9, 6), layout="constrained")
    ax, ax_l = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    v = result.speeds
    vals = result.section_values(coordinate)
    labels = result.labels
    seen = set()
    for k, lab in enumerate(labels):
        y = vals[k][np.isfinite(vals[k])]
        colour = CLASS_COLOURS.get(lab, "C1")
        ax.plot(np.full(y.size, v[k]), 1e3 * y, ".", ms=2, color=colour,
                label=None if lab in seen else lab)
        if y.size == 0:
            ax.plot([v[k]], [0.0], "x", color=colour, label=None if lab in seen else lab)
        seen.add(lab)
    ax.set_ylabel(f"{state_words(coordinate or result.coordinate)}\nwhere the section is crossed [mm]")
    legend(ax, title="class of motion", title_fontsize=MIN_FONT, markerscale=3,
              loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title(f"Poincaré section: {state_words(section or result.section)} through zero", fontsize="small")
    add_kmh_axis(ax)
    lam = result.lyapunov_exponents
    se = np.asarray(result.dataset["lyapunov_standard_error"].values, dtype=float)
    ax_l.errorbar(v, lam, yerr=se, fmt="none", ecolor="0.6", lw=0.8)
    for k, lab in enumerate(labels):
        ax_l.plot(v[k], lam[k], "o", ms=4, color=CLASS_COLOURS.get(lab, "C1"))
    ax_l.axhline(0.0, color="0.5", lw=0.6)
    ax_l.set_xlabel("speed [m/s]")
    ax_l.set_ylabel("largest Lyapunov\nexponent [1/s]")
    ax_l.set_title("finite-size estimate; about zero: periodic, clearly positive: chaotic", fontsize="small")
    fig.suptitle("Class of motion of the vehicle versus speed", fontsize=10)
    return fig


def plot_divergence(result):
    """Per time step: how far each run went (t_stop) versus speed, stops marked by kind."""
    fig = _figure(figsize=(8, 4), layout="constrained")
    ax = fig.add_subplot()
    ds = result.dataset
    marks = {"ok": "o", "derailed": "x", "wheel_unloaded": "v", "diverged": "s"}
    words = {"ok": "ran to the end", "derailed": "derailed", "wheel_unloaded": "wheel unloaded",
             "diverged": "diverged"}
    for j, d in enumerate(result.dts):
        t_stop = ds["t_stop"].sel(dt=d).values
        st = [str(s) for s in ds["status"].sel(dt=d).values]
        for s in sorted(set(st)):
            sel = np.array([x == s for x in st])
            ax.plot(result.speeds[sel], t_stop[sel], marks.get(s, "d"), color=f"C{j}", ms=5,
                    label=f"RK4 step {d:g} s: {words.get(s, s)}")
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("simulated time reached [s]")
    add_kmh_axis(ax)
    legend_outside(ax)
    ax.set_title("How far each run went before it stopped, per time step", fontsize="small")
    return fig
