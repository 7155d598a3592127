"""Plots of the hunting frequency, the bifurcation diagram and the formulation comparison (seed Figs. 15, 17): only this layer draws.

Every function takes a result object and returns a :class:`matplotlib.figure.Figure` (Agg backend).
"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402, F401
import numpy as np  # noqa: E402

from railhunt.plots.vehicle import BODY_STYLE, MIN_FONT, add_kmh_axis, body_name, legend  # noqa: E402
from railhunt.text import speed_g  # noqa: E402


def plot_frequency_versus_speed(result, ax=None):
    """Hunting frequency versus speed with Klingel's kinematic frequency (seed Fig. 17, right).

    Parameters
    ----------
    result : railhunt.studies.perturbed_sweep.FrequencyResult
    ax : matplotlib Axes, optional
    """
    fig, ax = (plt.subplots(figsize=(7.5, 4.5)) if ax is None else (ax.figure, ax))
    v = result.speeds
    who = body_name(result.frequency_body) if result.frequency_body else "dominant body"
    ax.plot(v, result.frequency_hz, "o-", ms=4, lw=1.2, color="C5", label=f"{who}, Welch peak (simulation)")
    ax.plot(v, result.klingel_hz, "s--", ms=3, lw=1, color="C0",
            label="Klingel, λ at the wheelsets' amplitude")
    ax.plot(v, result.klingel_reference_hz, ":", lw=1.2, color="0.3",
            label=f"Klingel, λ = {result.conicity_reference:.3f} at {result.reference_amplitude_mm:g} mm")
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_ylim(bottom=0)
    add_kmh_axis(ax)
    ax.grid(alpha=0.3)
    legend(ax)
    ax.set_title("Hunting frequency versus speed, with Klingel's kinematic frequency", fontsize=9)
    return fig


def bifurcation_axes(ax, result, off_label: str, ylabel: str, scale: float = 1e3) -> None:
    """Draw a bifurcation result on ``ax``: the local maxima of the runs off and on the cycle
    against speed (``result.speeds`` [m/s], ``result.maxima(branch)`` [m] times ``scale``), and the
    speeds where both attractors coexist shaded."""
    v = result.speeds
    styles = {"off": dict(marker="o", s=10, facecolors="none", edgecolors="C0", label=off_label),
              "on": dict(marker="x", s=12, color="C3", label=f"on the cycle (from {result.on_cycle_speed:g} m/s)")}
    for branch, st in styles.items():
        m = result.maxima(branch)
        vv = np.repeat(v[:, None], m.shape[1], axis=1)
        ok = np.isfinite(m)
        ax.scatter(vv[ok], scale * m[ok], linewidths=0.8, **st)
    lo, hi = result.coexistence_range()
    if np.isfinite(lo):
        ax.axvspan(lo - 0.25, hi + 0.25, color="0.85", zorder=0, label=f"two attractors {lo:g}–{hi:g} m/s")
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel(ylabel)
    add_kmh_axis(ax)


def plot_formulation_comparison(result, bodies=("wheelset1", "bogie2")):
    """Lateral motion of both contact formulations at one speed, over the compared window.

    Parameters
    ----------
    result : railhunt.studies.formulations.FormulationComparison
    bodies : sequence of str
        Bodies drawn, one panel each.
    """
    ds = result.dataset
    fig, axes = plt.subplots(len(bodies), 1, figsize=(7.5, 2.2 + 1.8 * len(bodies)), sharex=True, squeeze=False)
    t = ds["time"].values
    for ax, body in zip(axes[:, 0], bodies):
        for form, style in (("rigid", "-"), ("elastic", "--")):
            y = ds["lateral"].sel(formulation=form, body=body).values
            f = float(ds["frequency_hz"].sel(formulation=form).values)
            lab = f"{form}" + (f", {f:.2f} Hz" if np.isfinite(f) else "")
            ax.plot(t, 1e3 * y, style, lw=1.2, color=BODY_STYLE.get(body, "k"), alpha=1.0 if form == "rigid" else 0.8,
                    label=lab)
        yf = 1e3 * ds.attrs["flange_contact_onset_m"]
        if body.startswith("wheelset") and np.isfinite(yf):
            lim = max(1.2 * float(np.nanmax(np.abs(1e3 * ds["lateral"].sel(body=body).values), initial=0.0)), 1e-3)
            if yf < 2 * lim:
                for s in (1, -1):
                    ax.axhline(s * yf, color="0.5", lw=0.8, ls=":")
                ax.text(t[0] if t.size else 0.0, yf, " flange contact", fontsize=MIN_FONT, va="bottom", color="0.4")
        ax.set_ylabel(f"{body_name(body)}\nlateral [mm]")
        ax.grid(alpha=0.3)
        legend(ax, loc="upper right")
    axes[-1, 0].set_xlabel("time in the compared window [s]")
    fig.suptitle(f"Rigid and elastic contact at {speed_g(result.speed)}", fontsize=9)
    fig.tight_layout()
    return fig
