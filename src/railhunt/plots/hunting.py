"""Plots of the hunting analyses (seed Figs. 11–13): limit cycles and eigenvalues versus speed; only this layer draws."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402, F401
import matplotlib.transforms  # noqa: E402, F401
import numpy as np  # noqa: E402

from railhunt.plots.vehicle import BODY_STYLE, add_kmh_axis, body_name, legend_outside  # noqa: E402
from railhunt.text import speed_pm  # noqa: E402
from railhunt.run_status import reached_end  # noqa: E402


def plot_limit_cycles(result, bodies=None):
    """Limit cycles versus speed (seed Fig. 11): the oscillation amplitude of every body (half its
    peak-to-peak lateral motion over the last 5 s) and, below, the offset at which dry friction holds
    it (the centre of the motion): a body stuck off-centre does not oscillate."""
    from railhunt.vehicle.layout import BODIES

    fig, (ax, ax_o) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, height_ratios=(2, 1))
    v = result.speeds
    for k, b in enumerate(bodies or getattr(result, "bodies", BODIES)):
        colour = BODY_STYLE.get(b, f"C{k % 10}")      # a described vehicle's bodies: the colour cycle
        ax.plot(v, 1e3 * result.oscillation(b), "o-", ms=3, lw=1, color=colour, label=body_name(b))
        ax_o.plot(v, 1e3 * result.offset(b), "o-", ms=2.5, lw=0.8, color=colour, label=body_name(b))
    st = np.array([str(s) for s in result.dataset["status"].values])
    stopped = np.array([not reached_end(s) for s in st], dtype=bool)     # "warning" reached its end
    if stopped.any():
        ax.plot(v[stopped], np.zeros(stopped.sum()), "rx", ms=7, mew=1.5, label="run stopped (derailed / unloaded)")
    unshown = st == "warning"
    if unshown.any():
        ax.plot(v[unshown], np.zeros(unshown.sum()), "^", ms=5, mfc="none", mec="0.4",
                label="step's accuracy not shown")
    hunting = result.hunting_mask()
    if hunting.any():
        lo, hi = v[hunting].min(), v[hunting].max()
        if hi == lo:        # one speed hunts: a band of half the spacing each side, so that it shows
            half = 0.5 * (float(np.min(np.diff(np.unique(v)))) if np.unique(v).size > 1 else 1.0)
            lo, hi = lo - half, hi + half
        ax.axvspan(lo, hi, color="0.92", zorder=0, label="hunting")
    return _speed_panels(fig, ax, ax_o, "oscillation amplitude,\nhalf peak-to-peak [mm]",
                         "offset (centre\nof the motion) [mm]",
                         f"Limit cycles of the perturbed {getattr(result, 'vehicle', '') or 'wagon'} versus speed, "
                         "last 5 s of each run")


def _speed_panels(fig, top, bottom, top_label: str, bottom_label: str, title: str):
    """Finish two panels over a shared speed axis: labels, km/h on top, grids, legend beside the top."""
    top.set_ylabel(top_label)
    bottom.set_ylabel(bottom_label)
    bottom.set_xlabel("speed [m/s]")
    add_kmh_axis(top)
    for a in (top, bottom):
        a.grid(alpha=0.3)
    legend_outside(top)
    fig.suptitle(title, fontsize=10)
    return fig


#: A branch whose damping ratio stays below this at every grid speed is an undamped mode (a sticking
#: dry-friction element is an undamped spring), not a hunting mode, however small its ζ [-].
NEUTRAL_DAMPING = 1e-4


def hunting_branches(result, n_modes: int = 3) -> list[int]:
    """Branches of a linear-stability result that are, at some grid speed, among the ``n_modes``
    least-damped eligible oscillatory hunting modes, least damped first.

    A hunting mode is one whose largest coordinate is a lateral displacement or a yaw
    (:func:`railhunt.vehicle.layout.is_hunting_mode`, at each grid speed, where the result has
    its modes and state names); undamped branches (|ζ| < :data:`NEUTRAL_DAMPING` at every speed)
    are left out. Measured on a passenger coach: without the first test, its four wheelsets'
    250 Hz vertical modes on the contact springs (ζ 0.045) were among the least damped.
    """
    from railhunt.vehicle.layout import is_hunting_mode

    shown = result.eligible & (result.eigenvalues.imag > 0)
    if result.modes is not None and result.state_names:
        kinds = getattr(result, "state_kinds", None)
        for i, k in zip(*np.nonzero(shown)):
            shown[i, k] = is_hunting_mode(result.modes[i, :, k], result.state_names, kinds)
    zeta = np.where(shown, result.damping_ratio, np.inf)
    neutral = np.all(~shown | (np.abs(result.damping_ratio) < NEUTRAL_DAMPING), axis=0)
    zeta[:, neutral] = np.inf
    chosen = set()
    for row in zeta:
        order = np.argsort(row)[:n_modes]
        chosen.update(int(k) for k in order if np.isfinite(row[k]))
    return sorted(chosen, key=lambda k: float(np.min(zeta[:, k])))


def plot_eigenvalues(result, n_modes: int = 3,
                     title: str = "Hunting modes of the linearised vehicle, least damped first"):
    """Linear stability: damping ratio and frequency of the hunting modes versus speed, each mode named
    by the body that moves most in it; the linear critical speed where a damping ratio reaches zero."""
    from railhunt.vehicle.layout import mode_body

    fig, (ax_z, ax_f) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    v = result.speeds
    zeta, freq = result.damping_ratio, result.frequencies_hz
    ok = result.eligible & (result.eigenvalues.imag > 0)
    kinds = getattr(result, "state_kinds", None)
    for j, k in enumerate(hunting_branches(result, n_modes)):
        m = ok[:, k]
        i_best = int(np.argmin(np.where(m, zeta[:, k], np.inf)))
        body = mode_body(result.modes[i_best, :, k], result.state_names, kinds) if result.modes is not None else None
        label = f"mode {j + 1}: {body_name(body) if body else 'mode'}"
        style = dict(color=f"C{j}", lw=1.8 if j == 0 else 1.0, ms=3, marker="o")
        ax_z.plot(np.where(m, v, np.nan), np.where(m, zeta[:, k], np.nan), label=label, **style)
        ax_f.plot(np.where(m, v, np.nan), np.where(m, freq[:, k], np.nan), label=label, **style)
    ax_z.axhline(0.0, color="k", lw=0.8)
    if np.isfinite(result.critical_speed):
        crit = (f"linear critical speed {speed_pm(result.critical_speed)}, {result.frequency_hz:.2f} Hz"
                + (f", {body_name(result.dominant_body)}" if result.dominant_body else ""))
        for a in (ax_z, ax_f):
            a.axvline(result.critical_speed, color="r", ls="--", lw=1.2, label=crit if a is ax_z else None)
    return _speed_panels(fig, ax_z, ax_f, "damping ratio ζ [-]", "frequency [Hz]", title)
