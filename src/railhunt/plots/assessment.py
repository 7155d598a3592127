"""Figures of irregular tracks and of the EN 14363 assessment (:mod:`railhunt.track.irregularities`,
:mod:`railhunt.studies.assessment`)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from railhunt.plots.vehicle import MIN_FONT, add_kmh_axis, legend_outside  # noqa: E402

_CHANNEL_LABEL = {"alignment": "alignment", "vertical": "longitudinal level", "cross_level": "cross level",
                  "gauge": "gauge deviation"}


def plot_irregularities(track):
    """The four channels against distance [mm]."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 7), sharex=True)
    for ax, name in zip(axes, _CHANNEL_LABEL):
        ax.plot(track.distance, 1e3 * track.channel(name), lw=0.6, color="k")
        ax.set_ylabel(f"{_CHANNEL_LABEL[name]}\n[mm]", fontsize=MIN_FONT)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("distance [m]")
    axes[0].set_title(track.source, fontsize=MIN_FONT)
    fig.tight_layout()
    return fig


def plot_criterion(result, name: str):
    """One assessed quantity of every bogie against speed, with its limit, failed speeds marked."""
    spec = result.criterion_spec(name)
    fig, ax = plt.subplots(figsize=(8, 4))
    v = result.speeds
    scale = spec["scale"]
    for j, b in enumerate(result.bogies):
        val = result.values[:, j, result.criteria.index(name)]
        lim = result.limits[:, j, result.criteria.index(name)]
        line, = ax.plot(v, scale * val, "o-", ms=4, lw=1, label=b)
        bad = np.isfinite(val) & (val > lim)
        ax.plot(v[bad], scale * val[bad], "x", ms=9, mew=2, color="crimson")
        if j == 0 or not np.allclose(lim, result.limits[:, 0, result.criteria.index(name)], equal_nan=True):
            ax.plot(v, scale * lim, "--", lw=1.2, color=line.get_color() if j else "crimson",
                    label=f"limit ({b})" if j else "limit")
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel(f"{spec['label']} [{spec['unit']}]")
    ax.set_title(f"{result.vehicle}: {spec['label']} against speed ({result.track_label})", fontsize=MIN_FONT)
    ax.grid(alpha=0.3)
    ax.set_ylim(bottom=0)
    add_kmh_axis(ax)
    legend_outside(ax, fontsize=MIN_FONT)
    fig.tight_layout()
    return fig


def plot_assessment(result) -> dict:
    """One figure per assessed quantity that has a value (a vehicle without bogie frames has no
    frame acceleration): name → figure."""
    return {name: plot_criterion(result, name) for name in result.quantities()}
