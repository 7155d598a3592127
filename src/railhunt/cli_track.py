"""The track commands of ``railhunt`` (docs/curves.md): ``curving``. Registered on the command line's
app by :func:`register` (one line in :mod:`railhunt.cli`)."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Optional

import typer

from railhunt.errors import RailhuntInputError

CURVE_RADIUS_HELP = "Curve radius [m] (> 0 a right-hand curve, < 0 left-hand); default straight track."
CANT_HELP = "Cant angle [rad] raising the outer rail (0.0734 rad = 110 mm on the 1500 mm base)."
CANT_HEIGHT_HELP = "Cant height [mm] over the 1500 mm base (instead of --cant)."


def parse_speeds(text: str, option: str = "--speeds"):
    """'60:120:10' (start:stop:step, inclusive) or '60,80' → the values (unit as given); each
    mistake is a one-line error that says what is wrong."""
    import numpy as np

    try:
        parts = [float(v) for v in text.split(":" if ":" in text else ",")]
    except ValueError:
        raise RailhuntInputError(f"{option} must be start:stop:step or a comma list of numbers, got {text!r}") from None
    if ":" not in text:
        return np.array(parts)
    if len(parts) != 3:
        raise RailhuntInputError(f"{option} start:stop:step needs three numbers, got {text!r}")
    a, b, c = parts
    if not c > 0:
        raise RailhuntInputError(f"{option} {text}: the step must be > 0, got {c:g}")
    if not b >= a:
        raise RailhuntInputError(f"{option} {text}: the stop {b:g} is below the start {a:g}")
    return np.round(np.arange(a, b + 0.5 * c, c), 10)


def curve_options(curve_radius: Optional[float], cant: Optional[float], cant_height: Optional[float] = None):
    """(radius [m], cant [rad]) from the options, or None for straight track; bad values are one-line errors."""
    from railhunt.track.geometry import cant_angle

    if cant is not None and cant_height is not None:
        raise RailhuntInputError("give --cant [rad] or --cant-height [mm], not both")
    if cant_height is not None:
        if not math.isfinite(cant_height):
            raise RailhuntInputError("--cant-height must be finite [mm]")
        cant = cant_angle(1e-3 * cant_height)
    if cant is not None and not (math.isfinite(cant) and abs(cant) < 0.3):
        raise RailhuntInputError(f"--cant must be an angle below 0.3 rad, got {cant:g}")
    if curve_radius is None:
        if cant:
            raise RailhuntInputError("--cant needs --curve-radius (a cant on straight track is not a curve)")
        return None
    if not (math.isfinite(curve_radius) and curve_radius != 0 and abs(curve_radius) >= 10.0):
        raise RailhuntInputError(f"--curve-radius must be finite with |R| >= 10 [m], got {curve_radius:g}")
    return float(curve_radius), float(cant or 0.0)


def curving(vehicle, out: Path, curve_radius: float, cant: float, speeds, settings=None, no_plots=False,
            friction="stuck"):
    """The run of ``railhunt curving``: steady curving at each speed; curving.nc, curving.json and a figure."""
    from railhunt import cli_vehicle

    model = cli_vehicle.load_model(vehicle, settings)

    import xarray as xr

    from railhunt.fileio import atomic_path, write_netcdf_atomic
    from railhunt.studies.curving import steady_curving
    from railhunt.text import plain

    results = [steady_curving(model, curve_radius, cant, float(v), friction=friction) for v in speeds]
    ds = xr.concat([r.to_xarray().expand_dims(speed=[r.speed]) for r in results], dim="speed")
    ds["speed"].attrs["units"] = "m/s"
    ds.attrs["status"] = ("failed" if any(r.status == "failed" for r in results) else
                          "warning" if any(r.status == "warning" for r in results) else "ok")
    ds.attrs["message"] = " | ".join(r.message for r in results)
    files = [write_netcdf_atomic(ds, out / "curving.nc")]
    doc = {"vehicle": model.name, "curve_radius_m": curve_radius, "cant_rad": cant,
           "runs": [{"speed_m_s": r.speed, "cant_deficiency_m": r.cant_deficiency, "status": r.status,
                     "message": r.message, "wheels": r.table()} for r in results]}
    with atomic_path(out / "curving.json", ".json") as tmp:
        Path(tmp).write_text(json.dumps(doc, indent=2), encoding="utf-8")
    files.append(out / "curving.json")
    if not no_plots:
        from railhunt.plots.vehicle import save_figure
        for r in results:
            files.append(save_figure(r.plot(), out / f"curving_{r.speed:g}ms.png"))
    for r in results:
        typer.echo(f"railhunt curving: {model.name}, {plain(r.message)} [{r.status}]")
        typer.echo(f"  {'wheel':18s} {'y [mm]':>8s} {'aoa [mrad]':>10s} {'Y [kN]':>8s} {'Q [kN]':>8s} {'Y/Q':>6s}  flange")
        for row in r.table():
            typer.echo(f"  {row['wheelset'] + ' ' + row['side']:18s} {1e3 * row['lateral_offset_m']:8.2f} "
                       f"{1e3 * row['angle_of_attack_rad']:10.2f} {1e-3 * row['Y_N']:8.2f} {1e-3 * row['Q_N']:8.2f} "
                       f"{row['Y_over_Q']:6.3f}  {'yes' if row['flange_contact'] else 'no'}")
    typer.echo("  wrote " + ", ".join(str(f) for f in files))
    if any(r.status == "failed" for r in results):
        raise SystemExit(1)


def register(app):
    """Add the track commands to the ``railhunt`` app."""

    @app.command("curving")
    def curving_command(
        out: Path = typer.Option(..., "--out", help="Output directory (created if missing)."),
        curve_radius: float = typer.Option(..., "--curve-radius", help=CURVE_RADIUS_HELP),
        cant: Optional[float] = typer.Option(None, "--cant", help=CANT_HELP),
        cant_height: Optional[float] = typer.Option(None, "--cant-height", help=CANT_HEIGHT_HELP),
        speeds: Optional[list[float]] = typer.Option(None, "--speed", help="Speed [m/s]; repeat for several."),
        balance: bool = typer.Option(False, "--balance", help="Add the balance speed (zero cant deficiency)."),
        deficiency: Optional[list[float]] = typer.Option(None, "--deficiency", help="Add the speed of this cant deficiency [mm]; repeat for several."),
        vehicle: Optional[str] = typer.Option(None, "--vehicle", help="Vehicle: a built-in name or a description file (default the empty Y25)."),
        settings: Optional[list[str]] = typer.Option(None, "--set", help="Change a description value: key=value (SI)."),
        no_plots: bool = typer.Option(False, "--no-plots", help="Skip the figures."),
        friction: str = typer.Option("stuck", "--friction", help="Dry friction in the steady state: stuck (since "
                                     "straight track, slipping at its limits) or free (held at zero)."),
    ):
        """Steady curving in a curve without end: per wheelset lateral offset and angle of attack, per wheel
        Y, Q, Y/Q and flange contact (curving.nc, curving.json, a figure per speed in --out)."""
        from railhunt.track.geometry import balance_speed, speed_for_deficiency

        radius, c = curve_options(curve_radius, cant, cant_height)
        v = [float(s) for s in speeds or []]
        if balance:
            if c == 0.0:
                raise RailhuntInputError("--balance needs a cant (the balance speed of an uncanted curve is 0)")
            v.append(balance_speed(radius, c))
        for d in deficiency or []:
            v.append(speed_for_deficiency(1e-3 * d, radius, c))
        if not v:
            raise RailhuntInputError("give --speed, --balance or --deficiency")
        if not all(math.isfinite(s) and s > 0 for s in v):
            raise RailhuntInputError("every speed must be finite and > 0 [m/s]")
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RailhuntInputError(f"{out}: cannot create output directory ({exc.strerror})") from None
        if friction not in ("stuck", "free"):
            raise RailhuntInputError(f"--friction must be stuck or free, not {friction!r}")
        curving(vehicle or "y25_empty", out, radius, c, v, settings, no_plots, friction)
