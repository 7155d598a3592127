"""Figures of railhunt's result objects (the only module besides the CLI and report that draws).

Every function takes a result object and returns a :class:`matplotlib.figure.Figure`, drawn
with the non-interactive Agg canvas; saving is the caller's (``fig.savefig(path)``).
"""
from __future__ import annotations

import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def _new_figure(**kwargs) -> Figure:
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _profile_in_track(table, side, k, n_points=1500):
    """Wheel and rail curves of one side in track coordinates at row ``k``.

    The wheel is placed so that its contact point coincides with the tabulated contact point
    on the rail and it is turned by the tabulated roll (``docs/CONVENTIONS.md``).
    """
    sgn = 1.0 if side == "left" else -1.0
    rail = table.profiles[f"rail_{side}"]
    wheel = table.profiles[f"wheel_{side}"]
    shift = table.attrs[f"rail_shift_{side}_mm"]
    top = table.attrs[f"rail_top_{side}_mm"]
    yr = np.linspace(rail.y_min, rail.y_max, n_points)
    rail_Y, rail_Z = sgn * (yr + shift), rail.height(yr) - top
    phi = float(table["roll"][k])
    sw = np.linspace(wheel.y_min, wheel.y_max, n_points)
    zw = wheel.height(sw)
    s0 = float(table[f"wheel_contact_y_{side}"][k])
    z0 = float(wheel.height(s0))
    dY, dZ = sgn * (sw - s0), zw - z0           # wheelset-frame offsets from the contact point
    c, s = math.cos(phi), math.sin(phi)
    Y0, Z0 = float(table[f"contact_Y_{side}"][k]), float(table[f"contact_Z_{side}"][k])
    wheel_Y = Y0 + dY * c - dZ * s
    wheel_Z = Z0 + dY * s + dZ * c
    return (rail_Y, rail_Z), (wheel_Y, wheel_Z), (Y0, Z0)


def plot_contact_table(table, y_values=None, title=None) -> Figure:
    """Contact geometry table: Δr, contact angles, roll, a and b, f11 versus y, and profiles.

    Parameters
    ----------
    table : railhunt.contact.table.ContactTable
        The table to draw.
    y_values : sequence of float, optional
        Wheelset displacements [mm] at which the profiles are drawn with their contact points
        (default: 0, ±y_max/4 and ±y_max/2, rounded to the grid).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Five panels of table columns versus y and, when the table holds its profiles, two
        panels (left and right side) of wheel and rail in track coordinates with the contact
        points marked (two-point contacts with an open marker).
    """
    y = table.y
    has_profiles = all(f"{w}_{s}" in table.profiles for w in ("wheel", "rail") for s in ("left", "right")) \
        and "rail_shift_left_mm" in table.attrs
    fig = _new_figure(figsize=(13, 10 if has_profiles else 7), layout="constrained")
    grid = fig.add_gridspec(3 if has_profiles else 2, 6)
    ax_dr = fig.add_subplot(grid[0, 0:2])
    ax_ang = fig.add_subplot(grid[0, 2:4])
    ax_roll = fig.add_subplot(grid[0, 4:6])
    ax_ab = fig.add_subplot(grid[1, 0:3])
    ax_f = fig.add_subplot(grid[1, 3:6])

    ax_dr.plot(y, table.delta_r, color="k")
    ax_dr.set(xlabel="wheelset lateral displacement y [mm]", ylabel="Δr = r_left − r_right [mm]")
    for side, col in (("left", "C0"), ("right", "C3")):
        ax_ang.plot(y, np.degrees(table[f"contact_angle_{side}"]), color=col, label=side)
        ax_ab.plot(y, table[f"a_{side}"], color=col, label=f"a {side}")
        ax_ab.plot(y, table[f"b_{side}"], color=col, ls="--", label=f"b {side}")
        ax_f.plot(y, table[f"f11_{side}"] * 1e-6, color=col, label=side)
        tp = table[f"two_point_{side}"] > 0
        if np.any(tp):
            ax_ang.plot(y[tp], np.degrees(table[f"second_contact_angle_{side}"][tp]), ".", ms=3,
                        color=col, label=f"{side}, 2nd point")
    ax_ang.set(xlabel="y [mm]", ylabel="contact angle δ [deg]")
    ax_ang.legend(fontsize="small")
    ax_roll.plot(y, table["roll"] * 1e3, color="k", label="roll")
    ax_roll.set(xlabel="y [mm]", ylabel="wheelset roll [mrad]")
    ax_lift = ax_roll.twinx()
    ax_lift.plot(y, table["lift"], color="C2", ls=":", label="lift")
    ax_lift.set_ylabel("lift [mm]", color="C2")
    ax_ab.set(xlabel="y [mm]", ylabel="Hertz semi-axes [mm]")
    ax_ab.legend(fontsize="small", ncol=2)
    ax_f.set(xlabel="y [mm]", ylabel="f11 [MN]")
    ax_f.legend(fontsize="small")
    for ax in (ax_dr, ax_ang, ax_roll, ax_ab, ax_f):
        ax.grid(True, lw=0.3)

    if has_profiles:
        if y_values is None:
            ym = float(np.max(np.abs(y)))
            y_values = (-0.5 * ym, -0.25 * ym, 0.0, 0.25 * ym, 0.5 * ym)
        rows = sorted({int(np.argmin(np.abs(y - v))) for v in y_values})
        for j, side in enumerate(("right", "left")):
            ax = fig.add_subplot(grid[2, 3 * j:3 * j + 3])
            for n, k in enumerate(rows):
                (rY, rZ), (wY, wZ), (cY, cZ) = _profile_in_track(table, side, k)
                col = f"C{n}"
                if n == 0:
                    ax.plot(rY, rZ, color="0.3", lw=1.2, label="rail")
                ax.plot(wY, wZ, color=col, lw=0.8, label=f"wheel, y = {y[k]:.2f} mm")
                ax.plot([cY], [cZ], "o", color=col, ms=5)
                if table[f"two_point_{side}"][k] > 0:
                    ax.plot([table[f"second_Y_{side}"][k]], [table[f"second_Z_{side}"][k]], "o",
                            mfc="none", color=col, ms=7)
            sgn = 1 if side == "left" else -1
            gauge = float(table.attrs.get("gauge_mm", 1435.0))
            lo, hi = sorted((sgn * (0.5 * gauge - 20), sgn * (0.5 * gauge + 60)))
            ax.set(xlim=(lo, hi), ylim=(-25, 8), xlabel="track Y [mm] (towards the left rail)",
                   ylabel="Z [mm]", title=f"{side} wheel and rail")
            ax.set_aspect("equal", adjustable="box")
            ax.grid(True, lw=0.3)
            ax.legend(fontsize="x-small", loc="lower center", ncol=2)
    mode = "rolled wheelset" if int(table.attrs.get("rolled", 1)) else "wheelset not rolled (EN 15302)"
    names = f"{table.attrs.get('wheel_left_name', '')} / {table.attrs.get('rail_left_name', '')}"
    fig.suptitle(title or f"Contact geometry: {names}, {mode}")
    return fig
