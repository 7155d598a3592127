"""Figures of the studies of any assembled vehicle (:mod:`railhunt.studies.vehicle_hunting`)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from railhunt.plots.vehicle import MIN_FONT, add_kmh_axis, legend_outside  # noqa: E402


def _label(name: str) -> str:
    body, _, coord = name.rpartition("_")
    return f"{body} {coord}"


def plot_vehicle_run(run, names=None):
    """Lateral displacement of the reported coordinates against time [mm]."""
    names = names or [n for n in run.names if n.endswith("_y") and not n.endswith("_rate")]
    fig, ax = plt.subplots(figsize=(9, 4))
    for n in names:
        ax.plot(run.t, 1e3 * run.series(n), lw=0.8, label=_label(n))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("lateral displacement [mm]")
    ax.set_title(f"{run.vehicle} at {run.speed:g} m/s ({3.6 * run.speed:.0f} km/h)", fontsize=10)
    ax.grid(alpha=0.3)
    legend_outside(ax, fontsize=MIN_FONT)
    fig.tight_layout()
    return fig


def plot_limit_cycles(cycles):
    """Limit-cycle amplitude of each reported coordinate and the frequency against speed."""
    fig, (ax, axf) = plt.subplots(2, 1, figsize=(9, 6), sharex=True, height_ratios=(2, 1))
    for j, n in enumerate(cycles.names):
        ax.plot(cycles.speeds, 1e3 * cycles.amplitudes[:, j], "o-", ms=3, lw=1, label=_label(n))
    axf.plot(cycles.speeds, cycles.frequencies, "ko-", ms=3, lw=1)
    ax.set_ylabel("amplitude, max |y| [mm]")
    axf.set_ylabel("frequency [Hz]")
    axf.set_xlabel("speed [m/s]")
    for a in (ax, axf):
        a.grid(alpha=0.3)
    add_kmh_axis(ax)
    ax.set_title(f"{cycles.vehicle}: limit cycles against speed", fontsize=10)
    legend_outside(ax, fontsize=MIN_FONT)
    fig.tight_layout()
    return fig
