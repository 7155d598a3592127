"""``railhunt assess``: the EN 14363 stability and safety assessment of a vehicle over an irregular
track (:mod:`railhunt.studies.assessment`). Registered on the command line by :mod:`railhunt.cli`."""
from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import Optional

import numpy as np
import typer

from railhunt.cli_parts import output_dir, positive_option, progress_bar, scheduler_option
from railhunt.cli_track import curve_options, parse_speeds
from railhunt.errors import RailhuntInputError

SPECTRA_NAMES = ("erri-low", "erri-high", "fra-5", "fra-6")


def _speeds(text: str, unit: str) -> list[float]:
    """'60:120:10' (start:stop:step, inclusive) or '60,80' in ``unit`` → m/s."""
    if unit not in ("m/s", "km/h"):
        raise RailhuntInputError(f"--unit must be m/s or km/h, got {unit!r}")
    vals = parse_speeds(text)
    if vals.size == 0 or not np.all(np.isfinite(vals) & (vals > 0)):
        raise RailhuntInputError(f"--speeds must be finite and > 0 [{unit}]")
    return [float(v) / 3.6 if unit == "km/h" else float(v) for v in vals]


def assess_command(
    out: Path = typer.Option(..., "--out", help="Output directory: assessment.nc, assessment.csv, plots/, track.csv; "
                                                "the runs are kept in runs/, a rerun resumes."),
    vehicle: Optional[str] = typer.Option(None, "--vehicle", help="Vehicle: a built-in name (y25_empty, cooperrider, "
                                          "wickens_wheelset) or a description file. Default: the empty Y25 wagon."),
    psd: Optional[str] = typer.Option(None, "--psd", help="Generate the track from a spectrum: erri-low (default), "
                                      "erri-high, fra-5, fra-6 (EN 13848 bands D1 and D2, 3-70 m)."),
    track: Optional[Path] = typer.Option(None, "--track", help="Read the track from a CSV file: distance [m] and "
                                         "alignment, vertical, cross_level, gauge with units in the header."),
    seed: int = typer.Option(0, "--seed", help="Seed of the generated track (>= 0)."),
    length: float = typer.Option(1000.0, "--length", help="Length of the generated track [m]."),
    speeds: str = typer.Option("20", "--speeds", help="Speeds: start:stop:step (inclusive) or a comma list, in --unit."),
    unit: str = typer.Option("m/s", "--unit", help="Unit of --speeds: m/s or km/h."),
    curve_radius: Optional[float] = typer.Option(None, "--curve-radius", help="Curve radius [m] (> 0 right-hand); "
                                                 "default straight track."),
    cant: float = typer.Option(0.0, "--cant", help="Cant angle of the curve [rad]."),
    f0: Optional[float] = typer.Option(None, "--f0", help="Centre of the stability band-pass [Hz] (default: each "
                                       "signal's largest spectral peak in 0.5-15 Hz)."),
    dt: Optional[float] = typer.Option(None, "--dt", help="Fixed RK4 step [s] (default: automatic)."),
    check_step: bool = typer.Option(False, "--check-step", help="Repeat every run at half its step and say where "
                                    "an assessed value changes by more than 5 % (three times the work)."),
    settings: Optional[list[str]] = typer.Option(None, "--set", help="Change one parameter of the description, "
                                                 "name=value in SI; repeatable."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address (default: a local "
                                            "cluster over all cores; 'serial': in-process)."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Workers of the local cluster, at least 1."),
    connect_timeout: float = typer.Option(5.0, "--connect-timeout", help="Seconds to wait for --scheduler [s]."),
):
    """EN 14363 running stability and safety over an irregular track, per speed and per bogie:
    ΣY rms and bogie-frame acceleration rms (stability), (Y/Q) 2 m, |ΣY| 2 m and ΔQ/Q0, each against
    its limit, with pass or fail."""
    from railhunt.cli_vehicle import _settings

    if psd is not None and track is not None:
        raise RailhuntInputError("give either --psd or --track, not both")
    if psd is not None and psd not in SPECTRA_NAMES:
        raise RailhuntInputError(f"--psd must be one of {', '.join(SPECTRA_NAMES)}, got {psd!r}")
    if track is not None and not track.is_file():
        raise RailhuntInputError(f"--track: no file {track}")
    if seed < 0:
        raise RailhuntInputError(f"--seed must be >= 0, got {seed}")
    positive_option("--length", length, "m")
    if dt is not None:
        positive_option("--dt", dt, "s")
    if f0 is not None:
        positive_option("--f0", f0, "Hz")
    # the checks of every command that runs in a curve (simulate, curving, critical-speed)
    curve = curve_options(curve_radius, cant if cant != 0.0 else None)
    radius, cant = curve if curve is not None else (math.inf, 0.0)
    v = _speeds(speeds, unit)
    from railhunt.vehicle.description import description_path, load_description

    # a bad description or --set fails here, before the studies and the kernels are imported
    load_description(description_path(vehicle or "y25_empty"), parameters=_settings(settings) or None)

    from railhunt.studies.assessment import TrackSpec, assess

    spec = TrackSpec(psd=None if track is not None else (psd or "erri-low"), seed=seed, length=length,
                     file=str(track) if track is not None else None, curve_radius=radius, cant=cant)
    irr = spec.irregularities()                 # a bad file or setting fails before anything runs
    out = output_dir(out)
    with contextlib.ExitStack() as stack:
        sched = scheduler_option(stack, scheduler, connect_timeout, workers)
        # the bar of the other sweeps: on stderr, and only on a terminal, so stdout is the results
        bar, progress = progress_bar(f"assess {len(v)} speeds")
        with bar:
            res = assess(vehicle or "y25_empty", v, spec, parameters=_settings(settings) or None, dt=dt, f0=f0,
                         scheduler=sched, n_workers=workers, out_dir=out / "runs", progress=progress,
                         check_step=check_step)
    files = res.save(out)
    if res.comparison is not None:
        files += res.comparison.save(out / "straight")
    files.append(irr.write_csv(out / "track.csv"))
    from railhunt.plots.vehicle import save_figure

    files.append(save_figure(irr.plot(), out / "plots" / "track.png"))
    _print(res)
    if res.comparison is not None:
        typer.echo("  on straight track:")
        _print(res.comparison, indent="    ")
    typer.echo("  wrote " + ", ".join(str(f) for f in files if f.suffix != ".png") +
               f" and {sum(f.suffix == '.png' for f in files)} figures in {out / 'plots'}")
    if res.status == "failed":
        raise SystemExit(1)


def _print(res, indent: str = "  ") -> None:
    from railhunt.text import plain

    typer.echo(f"railhunt assess: {plain(res.message)}" if indent == "  " else f"{indent}{plain(res.message)}")
    head, rows, notes = res.rows()
    widths = [max(len(r[n]) for r in [head] + rows) for n in range(len(head))]
    for r in [head] + rows:
        typer.echo(indent + "  ".join(c.rjust(w) for c, w in zip(r, widths)))
    for n in notes:
        typer.echo(indent + n)
    typer.echo(f"{indent}value/limit per bogie; stability rms over 100 m in 10 m steps, band-pass f0 +- 2 Hz; "
               "safety 2 m means, low-pass 20 Hz (EN 14363 / UIC 518, railhunt.standards.en14363)")
