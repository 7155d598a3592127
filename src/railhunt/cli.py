"""The ``railhunt`` command line (typer).

Each command is a small function registered on :data:`app`; computation lives in the
library, this module only parses options, calls it, writes files and prints.

Errors: every :class:`railhunt.errors.RailhuntInputError` and every bad option becomes ONE
line ``railhunt: error: <message>`` on stderr and exit code 2 (:func:`main`), never a
traceback. Ctrl-C is one line ``railhunt: interrupted; <what is saved>`` and exit code 130.

Units on the command line: lengths in mm (as the outputs and the standards give them), speeds in
m/s, times in s. The parameter file and ``--set`` use the file's SI units (lengths in m).
"""
from __future__ import annotations

import os
import signal
import sys
from pathlib import Path
from typing import Optional

import click
import numpy as np
import typer

from railhunt import cli_assess, cli_track, cli_vehicle
from railhunt.cli_parts import output_dir as _out_dir
from railhunt.cli_parts import positive_option as _positive
from railhunt.cli_parts import progress_bar as _sweep_progress
from railhunt.cli_parts import scheduler_option as _scheduler
from railhunt.errors import RailhuntInputError
from railhunt.report.sections import SECTIONS as REPORT_SECTIONS

app = typer.Typer(
    name="railhunt",
    help="Nonlinear dynamics of railway vehicles: contact geometry, creep, hunting. "
         "Units: lengths on the command line in mm, speeds in m/s, times in s; the parameter file "
         "(--params) and --set in its SI units (lengths in m).",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    # plain click help: rich markup would read the units "[mm]", "[m/s]" as style tags and drop them
    rich_markup_mode=None,
    context_settings={"max_content_width": 100},
)


def _version(value: bool):
    if value:
        from railhunt import __version__

        typer.echo(f"railhunt {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")):
    """Nonlinear dynamics of railway vehicles: contact geometry, creep, hunting."""

#: Largest step of the contact table's y grid [mm] (issue 2: "step ≤ 0.05 mm").
MAX_DY = 0.05
#: Amplitudes of the ``conicity`` command [mm]: 1 to 10 by 0.1 (issue 2).
CONICITY_AMPLITUDES = np.round(np.arange(10, 101) * 0.1, 10)
#: Amplitudes of the summary line of ``contact`` [mm].
_SUMMARY_AMPLITUDES = (1.0, 2.0, 3.0, 4.0)


def _fail(message: str, code: int = 2):
    """Print ``railhunt: error: <message>`` as a single line on stderr and exit."""
    line = " ".join(str(message).split())
    sys.stderr.write(f"railhunt: error: {line}\n")
    sys.stderr.flush()
    raise SystemExit(code)


class _Interrupt:
    """What a Ctrl-C has to say: whether one came, and what the running command has saved."""

    seen = False
    note = None                 # callable -> str: "24 of 57 runs saved in …", set by a command
    stderr_fd = None            # the terminal's stderr while fd 2 points to /dev/null
    reported = False


def _on_interrupt(note) -> None:
    """Register ``note()``: the words after ``railhunt: interrupted;`` (what is saved, how to go on)."""
    _Interrupt.note = note


def _report_interrupt() -> None:
    """Print the one interrupt line (once) on the terminal's stderr."""
    if _Interrupt.reported:
        return
    _Interrupt.reported = True
    try:
        extra = _Interrupt.note() if _Interrupt.note is not None else ""
    except Exception:           # the note is a courtesy; the line must come out
        extra = ""
    line = "railhunt: interrupted" + (f"; {' '.join(str(extra).split())}" if extra else "") + "\n"
    if _Interrupt.stderr_fd is not None:
        os.write(_Interrupt.stderr_fd, line.encode())
    else:
        sys.stderr.write(line)
        sys.stderr.flush()


def _sigint(signum, frame):
    """First Ctrl-C: from now on only our line reaches stderr (numba and Dask turn an interrupt
    into tracebacks of their own while they unwind), then interrupt the command. Second Ctrl-C:
    do not wait for the clean-up."""
    if _Interrupt.seen:
        _report_interrupt()
        os._exit(130)
    _Interrupt.seen = True
    try:
        sys.stderr.flush()
        _Interrupt.stderr_fd = os.dup(2)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
        os.close(devnull)
    except OSError:
        _Interrupt.stderr_fd = None
    raise KeyboardInterrupt


def main(argv: Optional[list[str]] = None) -> None:
    """Entry point of the ``railhunt`` script (``pyproject.toml``).

    Runs the typer app without its standalone error handling and turns every input error
    (:class:`RailhuntInputError`, bad or missing options, unknown commands) into one line
    ``railhunt: error: <message>`` on stderr with exit code 2, and a Ctrl-C, whatever it became
    on its way out, into one line ``railhunt: interrupted; …`` with exit code 130.
    """
    _Interrupt.seen = _Interrupt.reported = False
    _Interrupt.note = _Interrupt.stderr_fd = None
    handler = None
    if _in_main_thread():
        handler = signal.signal(signal.SIGINT, _sigint)
    try:
        _main(argv)
    except BaseException as exc:
        if _Interrupt.seen or isinstance(exc, KeyboardInterrupt):
            _report_interrupt()
            raise SystemExit(130) from None
        raise
    finally:
        if handler is not None:
            signal.signal(signal.SIGINT, handler)


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _main(argv: Optional[list[str]]) -> None:
    command = typer.main.get_command(app)
    usage_errors = tuple({typer.TyperException, click.ClickException})
    try:
        rv = command.main(args=argv, prog_name="railhunt", standalone_mode=False)
    except RailhuntInputError as exc:
        _fail(str(exc))
    except typer.Exit as exc:
        raise SystemExit(exc.exit_code) from None
    except typer.Abort:
        _fail("aborted", 130)
    except usage_errors as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # bare `railhunt`: the help, no error
            ctx = getattr(exc, "ctx", None)
            typer.echo(ctx.get_help() if ctx is not None else "railhunt --help")
            raise SystemExit(0) from None
        message = exc.format_message() if hasattr(exc, "format_message") else str(exc)
        _fail(message, 2)
    if rv == 130:               # typer's answer to a KeyboardInterrupt inside a command
        raise KeyboardInterrupt
    raise SystemExit(rv if isinstance(rv, int) else 0)


# -- helpers -------------------------------------------------------------------------------

def _load(name: str, kind: str, z_down: bool = False):
    from railhunt.profiles import builtin_profile

    # rails upright: the geometry inclines them by --inclination (0 = use as given)
    return builtin_profile(name, kind, inclination=0 if kind == "rail" else 40, z_down=z_down)


def _fmt(v: float, digits: int = 4) -> str:
    return "n/a" if not np.isfinite(v) else f"{v:.{digits}f}"


def _read_delta_r(path: Path):
    """y [mm], Δr [mm] and the nominal radius r0 [mm] (None if not in the file) of a Δr file.

    Two numeric columns (``#`` comments, an optional header line, whitespace, commas or
    semicolons), or a contact table CSV of ``railhunt contact`` (its ``y_mm`` and
    ``delta_r_mm`` columns, r0 the mean of its ``nominal_radius_mm_*``).
    """
    from railhunt.profiles.io import read_columns

    names = ("y_mm", "delta_r_mm", "nominal_radius_mm_left", "nominal_radius_mm_right")
    columns, picked = read_columns(path, "delta_r", labels=("y", "delta_r"), names=names)
    x, v = columns[0], columns[1]
    r0 = float(np.nanmean(np.concatenate(columns[2:]))) if picked else None
    if x.size < 5:
        raise RailhuntInputError(f"{path}: delta_r needs at least 5 points, got {x.size}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
        raise RailhuntInputError(f"{path}: delta_r contains non-finite values")
    if np.all(np.diff(x) < 0):
        x, v = x[::-1], v[::-1]
    if not np.all(np.diff(x) > 0):
        raise RailhuntInputError(f"{path}: y must be strictly monotonic")
    return x, v, r0


# -- commands ------------------------------------------------------------------------------

#: Options of `contact` that describe profiles and track; they do not apply to --rsgeo.
_PROFILE_OPTIONS = ("wheel", "wheel_left", "wheel_right", "rail", "inclination", "gauge", "tcd",
                    "diameter_left", "diameter_right", "roll", "wheel_z_down", "rail_z_down")


@app.command("contact")
def contact_command(
    ctx: typer.Context,
    out: Path = typer.Option(..., "--out", help="Output directory (created if missing)."),
    wheel: str = typer.Option("s1002", "--wheel", help="Wheel profile of both sides: a file or 's1002'."),
    wheel_left: Optional[str] = typer.Option(None, "--wheel-left", help="Left wheel profile file (overrides --wheel)."),
    wheel_right: Optional[str] = typer.Option(None, "--wheel-right", help="Right wheel profile file (overrides --wheel)."),
    rail: str = typer.Option("uic60", "--rail", help="Rail profile of both sides: a file or 'uic60' (upright)."),
    inclination: float = typer.Option(40.0, "--inclination", help="Rail inclination 1:N as N [-], N >= 10 (20, 40 usual); 0 = none (profile already inclined)."),
    gauge: float = typer.Option(1435.0, "--gauge", help="Track gauge 14 mm below the running surface [mm]."),
    tcd: float = typer.Option(1500.0, "--tcd", help="Tape-circle distance [mm]."),
    diameter_left: float = typer.Option(920.0, "--diameter-left", help="Left wheel diameter at the tape circle [mm]."),
    diameter_right: float = typer.Option(920.0, "--diameter-right", help="Right wheel diameter at the tape circle [mm]."),
    y_max: Optional[float] = typer.Option(None, "--y-max", help="Largest wheelset lateral displacement [mm] (default 12; an RSGEO table's own range)."),
    dy: Optional[float] = typer.Option(None, "--dy", help=f"Step of the y grid [mm], 0 < dy <= {MAX_DY} (default 0.05; an RSGEO table's own step)."),
    roll: bool = typer.Option(True, "--roll/--no-roll", help="Solve wheelset roll (default) or not (EN 15302 Annex E)."),
    wheel_z_down: bool = typer.Option(False, "--wheel-z-down", help="Wheel files give z downwards (radius increase)."),
    rail_z_down: bool = typer.Option(False, "--rail-z-down", help="Rail files give z downwards (depth)."),
    rsgeo: Optional[Path] = typer.Option(None, "--rsgeo", help="A DTU RSGEO contact table (DYTSI format) instead of profiles."),
):
    """Contact geometry table, conicity and creep coefficients of a wheelset on straight track."""
    from railhunt.contact.geometry import TrackGeometry
    from railhunt.contact.table import contact_table

    if dy is not None and not (np.isfinite(dy) and 0 < dy <= MAX_DY):
        raise RailhuntInputError(f"--dy must be in (0, {MAX_DY}] mm, got {dy:g}")
    if y_max is not None and not (np.isfinite(y_max) and 0 < y_max <= 40):
        raise RailhuntInputError(f"--y-max must be in (0, 40] mm, got {y_max:g}")
    if rsgeo is not None:
        from railhunt.contact.rsgeo import rsgeo_table

        # typer may bring its own click: compare the source by name
        given = [name for name in _PROFILE_OPTIONS
                 if getattr(ctx.get_parameter_source(name), "name", "") == "COMMANDLINE"]
        if given:
            flags = {p.name: "/".join(p.opts + p.secondary_opts) for p in ctx.command.params}
            raise RailhuntInputError("--rsgeo takes the contact geometry from the file; "
                                     + ", ".join(flags[g] for g in given) + " do not apply")
        table = rsgeo_table(rsgeo, y_max=y_max, dy=dy)
        out = _out_dir(out)
        heading = [f"railhunt contact: RSGEO table {rsgeo} (one wheel, mirrored for the other)",
                   f"  nominal radius r(0) {table.nominal_radius:.3f} mm, creep coefficients at "
                   f"N0(0) = {1e-3 * table.attrs['normal_load_N']:.2f} kN, rolled wheelset (roll from "
                   f"the contact kinematics); y = ±{table.y[-1]:g} mm, {table.y.size} rows"]
    else:
        y_max = 12.0 if y_max is None else y_max
        geometry = TrackGeometry(gauge=gauge, inclination=inclination, tape_circle_distance=tcd,
                                 diameter_left=diameter_left, diameter_right=diameter_right)
        w_left = _load(wheel_left or wheel, "wheel", wheel_z_down)
        w_right = _load(wheel_right or wheel, "wheel", wheel_z_down)
        r = _load(rail, "rail", rail_z_down)
        out = _out_dir(out)

        from rich.console import Console
        from rich.progress import Progress

        console = Console(stderr=True)
        with Progress(console=console, transient=True, disable=not console.is_terminal) as progress:
            task = progress.add_task("contact table", total=None)
            table = contact_table(w_left, r, geometry, wheel_right=w_right, y_max=y_max,
                                  dy=0.05 if dy is None else dy, roll=roll,
                                  progress=lambda k, n: progress.update(task, completed=k, total=n))
        mode = "rolled wheelset" if roll else "wheelset not rolled (EN 15302)"
        heading = [f"railhunt contact: {w_left.name}/{w_right.name} on {r.name} 1:{inclination:g}"
                   if inclination else f"railhunt contact: {w_left.name}/{w_right.name} on {r.name}",
                   f"  gauge {gauge:g} mm, tape circles {tcd:g} mm, D {diameter_left:g}/{diameter_right:g} mm, "
                   f"free play {_fmt(table.attrs['free_play_mm'], 1)} mm, {mode}; y = ±{y_max:g} mm, "
                   f"{table.y.size} rows"]
    _write_contact_outputs(table, out, heading)


def _write_contact_outputs(table, out: Path, heading: list[str]):
    """The four files of `contact` (table as CSV and netCDF, conicity, figure) and the summary."""
    from railhunt.fileio import write_text_atomic

    amplitudes = np.round(np.arange(1, int(np.floor(float(np.max(table.y)) * 10 + 1e-9)) + 1) * 0.1, 10)
    conicity_note = ""
    try:
        tan_ge, ratio = table.conicity(amplitudes)
    except RailhuntInputError as exc:  # e.g. no Δr = 0 inside the table: the table still stands
        tan_ge = ratio = np.full(amplitudes.size, np.nan)
        conicity_note = f" (not available: {exc})"

    files = {"csv": out / "contact_table.csv", "nc": out / "contact_table.nc",
             "conicity": out / "conicity.csv", "png": out / "contact.png"}
    table.to_csv(files["csv"])
    table.save_netcdf(files["nc"])
    write_text_atomic(files["conicity"], "amplitude_mm,tan_gamma_e,delta_r_over_2y\n" + "".join(
        f"{amp:.1f},{'' if not np.isfinite(t) else f'{t:.6f}'},{'' if not np.isfinite(q) else f'{q:.6f}'}\n"
        for amp, t, q in zip(amplitudes, tan_ge, ratio)))
    _save_fig(table.plot(), files["png"])

    for line in heading:
        typer.echo(line)
    idx = [int(np.argmin(np.abs(amplitudes - a))) for a in _SUMMARY_AMPLITUDES if a <= amplitudes[-1] + 1e-9]
    typer.echo("  equivalent conicity (EN 15302): "
               + ", ".join(f"A = {amplitudes[i]:g} mm: {_fmt(tan_ge[i], 3)}" for i in idx if i < amplitudes.size)
               + conicity_note)
    ranges = table.two_point_ranges
    if ranges:
        typer.echo(f"  two-point contact (second point within {table.attrs.get('two_point_gap_mm', 0.1):g} mm) at y = "
                   + ", ".join(f"[{a:+.2f}, {b:+.2f}]" for a, b in ranges) + " mm")
    else:
        typer.echo("  two-point contact: none")
    typer.echo("  wrote " + ", ".join(str(p) for p in files.values()))


@app.command("conicity")
def conicity_command(
    delta_r: Path = typer.Option(..., "--delta-r", help="Δr(y) file: two columns y [mm], delta_r [mm] "
                                 "(a header line allowed), or the contact_table.csv of railhunt contact."),
    r0: Optional[float] = typer.Option(None, "--r0", help="Nominal rolling radius [mm] for the wavelength "
                                       "(default: the table's, else 460); the conicity does not depend on it."),
    e0: float = typer.Option(750.0, "--e0", help="Half the distance between the contact points [mm], "
                             "for the wavelength only."),
):
    """Equivalent conicity (EN 15302) and kinematic wavelength of a Δr(y) function, as CSV on stdout.

    tan γe depends on Δr(y) alone: r0 and e0 cancel between the wheelset's equation and
    Klingel's formula (EN 15302 Annex B); they set the wavelength λ = 2π √(r0 e0 / tan γe).
    """
    from railhunt.contact.conicity import equivalent_conicity

    y, dr, r0_file = _read_delta_r(delta_r)
    r0 = r0 if r0 is not None else (r0_file if r0_file is not None else 460.0)
    for name, v in (("--r0", r0), ("--e0", e0)):
        if not (np.isfinite(v) and v > 0):
            raise RailhuntInputError(f"{name} must be positive, got {v:g}")
    tan_ge = np.asarray(equivalent_conicity(y, dr, CONICITY_AMPLITUDES, r0, e0), dtype=float)
    with np.errstate(divide="ignore"):
        lam = 2.0 * np.pi * np.sqrt(r0 * e0 / tan_ge)          # Klingel [mm]; inf where tan γe = 0
    typer.echo("amplitude_mm,tan_gamma_e,wavelength_m")
    for amp, t, w in zip(CONICITY_AMPLITUDES, tan_ge, lam):
        if not np.isfinite(t):
            break
        typer.echo(f"{amp:.1f},{t:.6f},{'inf' if not np.isfinite(w) else f'{1e-3 * w:.3f}'}")


if __name__ == "__main__":  # pragma: no cover
    main()


# -- the wagon ---------------------------------------------------------------------------------

def _progress_bar(label: str, total: float):
    """A rich progress bar on stderr (hidden when stderr is not a terminal) and its callback."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    console = Console(stderr=True)
    progress = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                        TextColumn("{task.completed:.1f}/{task.total:.1f}"), TimeRemainingColumn(),
                        console=console, transient=True, disable=not console.is_terminal)
    task = progress.add_task(label, total=total)
    return progress, (lambda done, tot: progress.update(task, completed=done, total=tot))


#: Help of the options shared by the commands that run the wagon.
_PARAMS_HELP = ("Parameter file (TOML): only the keys to change; the others keep the defaults. The Y25: its parameter "
                "file in SI units (railhunt params); a described vehicle: one [parameters] table in its description's names, values in SI (the description's units converted to SI).")
_SET_HELP = ("Change one parameter, section.key=value in SI units (a described vehicle: in SI whatever unit its "
             "file gives), e.g. primary.impact_stiffness=1e8; repeatable.")
_SCHEDULER_HELP = "Dask scheduler address, e.g. tcp://host:8786 (default: a local cluster over all cores; 'serial': in-process)."
_TIMEOUT_HELP = "Seconds to wait for the scheduler given by --scheduler [s]."


_CONTACT_HELP = ("Wheel-rail contact formulation: elastic (Hertz at up to two points per wheel, the default) or "
                 "rigid (the paper's constraint formulation); the same as --set contact.formulation=...")


_VEHICLE_HELP = cli_vehicle.VEHICLE_HELP


def _parameters(params: Optional[Path], settings: Optional[list[str]], contact: Optional[str] = None):
    """The wagon's parameters: the defaults, a parameter file over them, then ``--set``, ``--contact``."""
    from railhunt.vehicle.parameters import apply_settings, load_parameters

    extra = [] if contact is None else [f"contact.formulation={contact}"]
    if any(str(x).split("=", 1)[0].strip().split(".")[0] == "flexible_track" for x in settings or []):
        raise RailhuntInputError("--set flexible_track runs on a vehicle loaded by --vehicle; for the Y25 give "
                                 "--vehicle with the path of a copy of y25_empty.toml and --contact elastic (docs/track.md)")
    if contact is not None and contact not in ("rigid", "elastic"):
        raise RailhuntInputError(f"--contact must be rigid or elastic, got {contact!r}")
    return apply_settings(load_parameters(params), list(settings or []) + extra)




_NO_CACHE_HELP = ("Compute every run, neither reading nor writing the run cache (RAILHUNT_CACHE_DIR, default "
                  "~/.cache/railhunt; same as RAILHUNT_NO_CACHE=1).")


def _no_cache(flag: bool) -> None:
    """--no-cache: switch the run cache off here and in the workers this process starts."""
    if flag:
        import os
        os.environ["RAILHUNT_NO_CACHE"] = "1"


def _check_dt(dt: Optional[float]) -> None:
    """--dt checked (a finite step > 0 [s]); every vehicle's studies take it."""
    if dt is not None:
        _positive("--dt", dt, "s")


def _runs_saved(where: Path, what: str = "runs", resumes: str = "the same command resumes"):
    """A progress callback for a sweep, and the interrupt note that says how many runs are saved:
    those the sweep loaded when it started, plus the run files written since (counted on disk: an
    interrupt can fall between a run's file and its progress report)."""
    import time

    state = {"loaded": None, "total": None, "since": time.time()}

    def note():
        if state["total"] is None:
            return "no run finished"
        written = sum(1 for f in where.glob("run_*.nc") if f.stat().st_mtime >= state["since"])
        return f"{state['loaded'] + written} of {state['total']} {what} saved in {where}; {resumes}"

    def count(done, total):
        if state["loaded"] is None:         # the first call: the runs loaded from earlier
            state["loaded"] = done
        state["total"] = total

    return count, note


@app.command("params")
def params_command(
    write: Optional[Path] = typer.Option(None, "--write", help="Write the default parameter file (every value with its unit and source) to FILE."),
    force: bool = typer.Option(False, "--force", help="With --write: overwrite an existing file."),
    params: Optional[Path] = typer.Option(None, "--params", help=_PARAMS_HELP),
    settings: Optional[list[str]] = typer.Option(None, "--set", help=_SET_HELP),
    contact: Optional[str] = typer.Option(None, "--contact", help=_CONTACT_HELP),
):
    """Write the default parameter file, or list the parameters in effect.

    The list is the defaults with --params and --set applied, as TOML that --params accepts.
    """
    import json

    from railhunt.fileio import write_text_atomic
    from railhunt.vehicle.parameters import default_parameter_text, describe

    if write is not None:
        if params is not None or settings:
            raise RailhuntInputError("--write writes the default file; give --params/--set to the command that runs")
        if write.exists() and not force:
            raise RailhuntInputError(f"{write} exists; add --force to overwrite it")
        if not write.parent.is_dir():
            raise RailhuntInputError(f"{write.parent}: no such directory")
        write_text_atomic(write, default_parameter_text())
        typer.echo(f"railhunt params: wrote {write} (the empty Y25 wagon; keep only the keys you change)")
        return
    p = _parameters(params, settings, contact)
    typer.echo("# railhunt parameters in effect (TOML: usable as a --params file); SI units")
    for key, value, unit, doc in describe(p):
        shown = json.dumps(value) if isinstance(value, str) else repr(float(value))
        note = ", ".join(w for w in (unit, doc) if w)
        typer.echo(f"{key} = {shown}" + (f"  # {note}" if note else ""))


@app.command("simulate")
def simulate_command(
    out: Path = typer.Option(..., "--out", help="Output directory (created if missing)."),
    speed: float = typer.Option(25.0, "--speed", help="Vehicle speed [m/s]."),
    duration: float = typer.Option(20.0, "--duration", help="Simulated time [s]."),
    perturb_y: float = typer.Option(5.0, "--perturb-y", help="Initial lateral displacement of every wheelset [mm], within the contact table's range."),
    kclear: Optional[float] = typer.Option(None, "--kclear", help="Impact stiffness of the clearance stops [N/m]: on a vehicle of the Y25's parameter schema the same as --set primary.impact_stiffness=...; other descriptions name their own key (--set KEY=...)."),
    dt: Optional[float] = typer.Option(None, "--dt", help="Fixed step [s], a whole fraction of 1/--output-rate (default: automatic, sized and checked by step doubling)."),
    rtol: Optional[float] = typer.Option(None, "--rtol", help="Adaptive, error-controlled Dormand-Prince 5(4) with this relative tolerance [-] (--method dopri5)."),
    method: Optional[str] = typer.Option(None, "--method", help="auto (default: RK4, dry friction solved at the end of each step; = rk4_split), rk4 (RK4 on everything, dry friction by its rate law: needs --dt), dopri5 (adaptive, default with --rtol)."),
    params: Optional[Path] = typer.Option(None, "--params", help=_PARAMS_HELP),
    settings: Optional[list[str]] = typer.Option(None, "--set", help=_SET_HELP),
    output_rate: float = typer.Option(200.0, "--output-rate", help="Sampling of the saved time history [Hz]; 1/rate a whole number of --dt steps."),
    contact: Optional[str] = typer.Option(None, "--contact", help=_CONTACT_HELP),
    resume: bool = typer.Option(False, "--resume", help="Continue the run that a Ctrl-C interrupted, from its checkpoint in --out."),
    no_plots: bool = typer.Option(False, "--no-plots", help="Skip the figures."),
    vehicle: Optional[str] = typer.Option(None, "--vehicle", help=_VEHICLE_HELP),
    curve_radius: Optional[float] = typer.Option(None, "--curve-radius", help=cli_track.CURVE_RADIUS_HELP),
    cant: Optional[float] = typer.Option(None, "--cant", help=cli_track.CANT_HELP),
):
    """Time-domain run of a vehicle (default the empty Y25 wagon): result.nc, result.csv, summary.json
    and figures in --out.

    A run that stops (derailment, an unloaded wheel, a non-finite state) writes what it computed
    up to the stop, says when, where and why, and exits with code 1. Ctrl-C keeps a checkpoint
    in --out; --resume continues from it.
    """
    if not (np.isfinite(output_rate) and output_rate > 0):
        raise RailhuntInputError(f"--output-rate must be > 0 [Hz], got {output_rate:g}")
    curve = cli_track.curve_options(curve_radius, cant)
    if dt is not None and rtol is not None:
        raise RailhuntInputError("give either --dt (fixed step) or --rtol (adaptive), not both")
    if method is None:
        method = "dopri5" if rtol is not None else "auto"
    if method not in ("auto", "rk4", "rk4_split", "dopri5"):
        raise RailhuntInputError(f"--method must be auto, rk4_split, rk4 or dopri5, got {method!r}")
    if method == "dopri5" and dt is not None:
        raise RailhuntInputError("--dt does not apply to --method dopri5; give --rtol")
    if method != "dopri5" and rtol is not None:
        raise RailhuntInputError(f"--rtol does not apply to --method {method}; give --dt")
    if dt is not None:
        _positive("--dt", dt, "s")
    if rtol is not None:
        _positive("--rtol", rtol, "-")
    out_dir = out
    checkpoint = out_dir / "checkpoint.npz"
    if resume and not checkpoint.is_file():
        raise RailhuntInputError(f"--resume: no checkpoint in {out_dir} (an interrupted run leaves {checkpoint.name})")
    _on_interrupt(lambda: _checkpoint_note(checkpoint, duration))
    bar, callback = _progress_bar(f"simulate {speed:g} m/s", duration)

    def prepare():
        # the checks of the vehicle and its options have passed: the directory and the checkpoint
        _out_dir(out_dir)
        if not resume:
            checkpoint.unlink(missing_ok=True)

    with bar:
        result = cli_vehicle.simulate(vehicle, _positive("--speed", speed, "m/s"), _positive("--duration", duration, "s"),
                                      perturb_y, dt, settings, 1.0 / output_rate, curve=curve, params=params,
                                      contact=contact, kclear=kclear, method=method, rtol=rtol, progress=callback,
                                      checkpoint=checkpoint, resume=resume, prepare=prepare)
    result.save(out_dir, plots=not no_plots)
    checkpoint.unlink(missing_ok=True)      # the result is the record now
    _simulation_report(result, out_dir, no_plots)


def _simulation_report(result, out: Path, no_plots: bool) -> None:
    """What ``simulate`` prints about a run (any vehicle); a run that stopped exits with code 1."""
    import re

    from railhunt.text import plain, speed_text

    s = result.summary()
    sf = s["safety_whole_run"]
    speed = s["start_speed_m_s"]

    def num(v, fmt, scale=1.0):
        return "n/a" if v is None or not np.isfinite(v) else format(scale * v, fmt)

    typer.echo(f"railhunt simulate: {s['vehicle']}, {speed_text(speed)}, {plain(s['message'])}")
    if result.resumed_from > 0:
        typer.echo(f"  resumed from the checkpoint at t = {result.resumed_from:g} s")
    typer.echo("  oscillation amplitude (half peak-to-peak) over the last 5 s [mm]: " + ", ".join(
        f"{k} {1e3 * v:.2f}" for k, v in s["oscillation_last5s_m"].items()))
    typer.echo("  offset (centre of the motion) [mm]: " + ", ".join(
        f"{k} {1e3 * v:+.2f}" for k, v in s["offset_last5s_m"].items()))
    f = s["dominant_frequency_hz"]
    body = re.sub(r"(\D)(\d+)$", r"\1 \2", s["dominant_frequency_body"])      # "bogie2" → "bogie 2"
    typer.echo(f"  dominant frequency of {body}: " + (
        "n/a (the run stopped)" if not result.success else "none (no oscillation)" if f is None else f"{f:.2f} Hz"))
    nadal = (f"Nadal limit {sf['nadal_limit']:.2f} at {sf['flange_angle_deg']:.1f}°, μ {sf['nadal_mu']:g}"
             if np.isfinite(sf["nadal_limit"]) else "no Nadal limit: no flange angle")
    typer.echo(f"  largest Y/Q {num(sf['y_over_q_max'], '.2f')} (2 m mean {num(sf['y_over_q_2m_max'], '.2f')}; {nadal}); "
               f"largest |ΣY| 2 m {num(sf['track_shifting_force_2m_max_N'], '.1f', 1e-3)} kN (Prud'homme limit "
               f"{1e-3 * sf['prudhomme_limit_N']:.1f} kN, α {sf['prudhomme_alpha']:g}); lateral acceleration bogie frames "
               f"{num(sf['bogie_lateral_acceleration_max_m_s2'], '.2f')}, carbody "
               f"{num(sf['carbody_lateral_acceleration_max_m_s2'], '.2f')} m/s²")
    from railhunt.studies.safety import limits_exceeded

    for note in [*limits_exceeded(sf), *sf["notes"]]:
        typer.echo(f"  note: {note}")
    opts = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in s["options"].items())
    typer.echo(f"  {s['simulated_s'] - result.resumed_from:g} s simulated in {s['wall_s']:.2f} s wall: real-time factor "
               f"{s['realtime_factor']:.1f} ({s['method']}, {opts})")
    rate = s["output_rate_hz"]
    typer.echo(f"  wrote {out / 'result.nc'}, result.csv" + (f" ({rate:g} Hz)" if rate else "") + ", summary.json"
               + ("" if no_plots else ", " + ", ".join(result.figures().values())))
    if not result.success:
        # the message says when, which body and which quantity; summary.json has them as "stop"
        from railhunt.text import stopped

        sys.stderr.write(f"railhunt: run {stopped(result.message)}; results up to the stop are in {out}\n")
        raise SystemExit(1)


def _checkpoint_note(checkpoint: Path, duration: float) -> str:
    """What an interrupted ``simulate`` has kept: the checkpoint's simulated time."""
    try:
        with np.load(checkpoint, allow_pickle=False) as z:
            t = float(z["t"][-1])
    except (OSError, KeyError, ValueError):
        return "nothing saved yet"
    return f"{t:g} of {duration:g} s simulated, saved in {checkpoint}; continue with the same command and --resume"


def _save_fig(fig, path: Path):
    from railhunt.plots.vehicle import save_figure

    save_figure(fig, path)


@app.command("sweep", short_help="Limit cycles versus speed: perturbed runs over a range of speeds.")
def sweep_command(
    out: Path = typer.Option(..., "--out", help="Output directory; finished runs are kept there, a rerun resumes."),
    speeds: str = typer.Option("1:57:1", "--speeds", help="Speeds [m/s]: start:stop:step (inclusive) or a comma list."),
    duration: float = typer.Option(25.0, "--duration", help="Simulated time per run [s]; amplitudes over the last 5 s."),
    perturb_y: float = typer.Option(5.0, "--perturb-y", help="Initial lateral displacement of every wheelset [mm], within the contact table's range."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help=_SCHEDULER_HELP),
    workers: Optional[int] = typer.Option(None, "--workers", help="Workers of the local cluster, at least 1 (default: all cores)."),
    connect_timeout: float = typer.Option(5.0, "--connect-timeout", help=_TIMEOUT_HELP),
    params: Optional[Path] = typer.Option(None, "--params", help=_PARAMS_HELP),
    settings: Optional[list[str]] = typer.Option(None, "--set", help=_SET_HELP),
    contact: Optional[str] = typer.Option(None, "--contact", help=_CONTACT_HELP),
    vehicle: Optional[str] = typer.Option(None, "--vehicle", help=_VEHICLE_HELP),
    dt: Optional[float] = typer.Option(None, "--dt", help="Fixed step of every run [s] (default: automatic)."),
    no_cache: bool = typer.Option(False, "--no-cache", help=_NO_CACHE_HELP),
):
    """Limit cycles versus speed (seed Fig. 11) of a vehicle (default the empty Y25 wagon): perturbed
    runs, the amplitude of every body per speed. Each run is saved in OUT/runs as it finishes; the
    same command run again loads them (after a Ctrl-C, say).

    A run that stops (derailment, an unloaded wheel) is recorded with its status and message.
    """
    import contextlib

    _no_cache(no_cache)

    from railhunt.errors import positive_values

    v = np.asarray(positive_values("--speeds", cli_track.parse_speeds(speeds), "m/s"))
    _positive("--duration", duration, "s")
    if dt is not None:
        _positive("--dt", dt, "s")
    _positive("--connect-timeout", connect_timeout, "s")
    if workers is not None and workers < 1:
        raise RailhuntInputError(f"--workers must be at least 1, got {workers}")
    bar, callback = _sweep_progress(f"sweep {v.size} speeds")
    count, note = _runs_saved(out / "runs")
    _on_interrupt(note)
    with contextlib.ExitStack() as stack:

        def start():
            # the vehicle and the options are checked: the directory, then the scheduler
            _out_dir(out)
            return _scheduler(stack, scheduler, connect_timeout, workers)

        with bar:
            res = cli_vehicle.sweep(vehicle, out, v, duration, perturb_y, settings, dt, params=params, contact=contact,
                                    start=start, progress=lambda d, t: (count(d, t), callback(d, t)), n_workers=workers)
    if res.status == "failed":            # no run gave a result: nothing to tabulate or draw
        typer.echo(f"railhunt sweep: {res.message}")
        raise SystemExit(1)
    from railhunt.fileio import write_netcdf_atomic

    write_netcdf_atomic(res.to_xarray(), out / "sweep.nc")
    _save_fig(res.plot(), out / "limit_cycles.png")
    from railhunt.report.tables import sweep_table
    from railhunt.text import plain

    typer.echo(f"railhunt sweep: {plain(res.message)} ({len(res.recomputed)} computed, "
               f"{len(res.loaded)} loaded)")
    header, rows = sweep_table(res)
    widths = [max(len(c) for c in col) for col in zip(header, *rows)]
    for line in [header] + rows:
        typer.echo("  " + "  ".join(c.rjust(w) for c, w in zip(line, widths)))
    typer.echo("  per body: oscillation amplitude, half the peak-to-peak lateral motion over the last 5 s [mm]; "
               "offset: the centre of that motion; safety maxima over the last 5 s")
    for speed, step_note in res.steps_not_shown().items():
        typer.echo(f"  {speed:g} m/s: {step_note}")
    typer.echo(f"  wrote {out / 'sweep.nc'}, {out / 'limit_cycles.png'}")
    for speed, message in res.stopped().items():
        typer.echo(f"  stopped at {speed:g} m/s: {message}")
    if res.status != "ok":      # a run raised (not a stop, which is a result): say so in the exit code
        raise SystemExit(1)


@app.command("critical-speed")
def critical_speed_command(
    out: Path = typer.Option(..., "--out", help="Output directory (created if missing)."),
    params: Optional[Path] = typer.Option(None, "--params", help=_PARAMS_HELP),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object with the speeds."),
    quick: bool = typer.Option(False, "--quick", help="Coarser: eigenvalues on a coarser grid, bisections to 0.25 m/s, shorter escape runs."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Only 'serial' (the default): the search runs in this process, each run from the one before, independent runs as ensembles on numba's threads."),
    settings: Optional[list[str]] = typer.Option(None, "--set", help=_SET_HELP),
    contact: Optional[str] = typer.Option(None, "--contact", help=_CONTACT_HELP),
    vehicle: Optional[str] = typer.Option(None, "--vehicle", help=_VEHICLE_HELP),
    dt: Optional[float] = typer.Option(None, "--dt", help="Fixed step of every run [s] (default: automatic, sized and checked by step doubling)."),
    bands: Optional[list[Path]] = typer.Option(None, "--bands", help="The summary.json of a `railhunt uncertainty` run (or its directory): each speed is written with its 5-95 % band (docs/uncertainty.md); repeatable, a later file's quantities replacing an earlier one's."),
    continuation: bool = typer.Option(False, "--continuation/--no-continuation", help=(
        "Also continue the branch of cycles from the lowest cycle found and compare its lowest fold with the "
        "nonlinear critical speed (several minutes more: off by default; docs/vehicles.md gives its time).")),
    no_cache: bool = typer.Option(False, "--no-cache", help=_NO_CACHE_HELP),
    curve_radius: Optional[float] = typer.Option(None, "--curve-radius", help=cli_track.CURVE_RADIUS_HELP),
    cant: Optional[float] = typer.Option(None, "--cant", help=cli_track.CANT_HELP),
):
    """Linear and nonlinear critical speeds, the onset of hunting, the second saddle node and the
    hunting frequency: one chain for every vehicle (docs/critical-speeds.md)."""
    _no_cache(no_cache)
    _check_dt(dt)
    band_set = None
    if bands:
        from railhunt.studies.bands import load_band_files

        band_set = load_band_files(bands)     # a bad bands file is an error before anything runs
    curve = cli_track.curve_options(curve_radius, cant)
    if scheduler is not None and scheduler != "serial":
        raise RailhuntInputError(f"--scheduler {scheduler}: critical-speed runs in this process (each run of its "
                                 "search starts from the one before, the independent ones as ensembles on "
                                 "numba's threads); only 'serial' applies")
    out = _out_dir(out)

    def note():                   # imported here: a bad vehicle file is refused before numba loads
        from railhunt.solver import run_cache

        return (f"finished runs are kept in the run cache ({run_cache.cache_dir()}); the same command reuses "
                "them") if run_cache.enabled() else ""

    _on_interrupt(note)
    return cli_vehicle.critical_speed(vehicle, out, settings, json_out, quick, continuation, dt,
                                      bands=band_set, curve=curve, params=params, contact=contact)


@app.command("report")
def report_command(
    out: Path = typer.Option(..., "--out", help="Output directory: report.html, report.md, figures, data/."),
    quick: bool = typer.Option(False, "--quick", help="Coarser and faster: shorter runs and looser tolerances (each section's wall time is at the report's foot and in numbers.json)."),
    params: Optional[Path] = typer.Option(None, "--params", help=_PARAMS_HELP),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address for the chaos section's speeds, e.g. tcp://host:8786, or 'serial' (one after the other); default: the report's own threads (the sections after the critical speeds and the sweep run side by side on the cores)."),
    sections: Optional[str] = typer.Option(None, "--sections", help="Comma list of sections (default: all): " + ", ".join(REPORT_SECTIONS) + "."),
    connect_timeout: float = typer.Option(5.0, "--connect-timeout", help=_TIMEOUT_HELP),
    settings: Optional[list[str]] = typer.Option(None, "--set", help=_SET_HELP),
    contact: Optional[str] = typer.Option(None, "--contact", help=_CONTACT_HELP),
    vehicle: Optional[str] = typer.Option(None, "--vehicle", help=_VEHICLE_HELP),
    dt: Optional[float] = typer.Option(None, "--dt", help="Fixed step of the critical speeds' and the sweep's runs [s] (default: automatic)."),
    bands: Optional[list[Path]] = typer.Option(None, "--bands", help="The summary.json of a `railhunt uncertainty` run (or its directory): a table of the headline numbers with their 5-95 % bands (docs/uncertainty.md); repeatable."),
    no_cache: bool = typer.Option(False, "--no-cache", help=_NO_CACHE_HELP),
):
    """Every study of the vehicle (default the Y25) in one page: contact, critical speeds, limit cycles,
    frequency, continuation, chaos, impact stiffness, sensitivity, a run; beside the seed's numbers for
    the seed's wagon."""
    import contextlib

    _no_cache(no_cache)

    _check_dt(dt)
    band_set = None
    if bands:
        from railhunt.studies.bands import load_band_files

        band_set = load_band_files(bands)     # a bad bands file is an error before anything runs
    from railhunt.report.sections import report_sections

    report_sections(sections.split(",") if sections is not None else None)   # before the folder is made
    with contextlib.ExitStack() as stack:
        return cli_vehicle.report(vehicle, _out_dir(out), settings, quick, sections, dt, bands=band_set,
                                  params=params, contact=contact,
                                  scheduler=lambda: _scheduler(stack, scheduler, connect_timeout),
                                  on_interrupt=_on_interrupt)


@app.command("continue")
def continue_command(
    out: Path = typer.Option(..., "--out", help="Output directory; a checkpoint there lets an interrupted run resume."),
    from_speed: float = typer.Option(30.0, "--from-speed", help="Start speed [m/s]: the vehicle settles on its large cycle there."),
    to: float = typer.Option(10.0, "--to", help="Speed towards which the branch is followed first [m/s]; with --parameter, the value of the parameter [its unit]."),
    parameter: Optional[str] = typer.Option(None, "--parameter", help="Continue in this parameter at the fixed speed --from-speed instead of the speed: a key of the Y25's parameter file (e.g. primary.impact_stiffness) or a name of the description's [parameters]; from its value (file, --set) towards --to."),
    log: bool = typer.Option(False, "--log", help="With --parameter: follow log10 of the parameter, for one spanning decades (e.g. primary.impact_stiffness from 1e7 to 1e9); --to stays in the parameter's unit."),
    params: Optional[Path] = typer.Option(None, "--params", help=_PARAMS_HELP),
    settings: Optional[list[str]] = typer.Option(None, "--set", help=_SET_HELP),
    contact: Optional[str] = typer.Option(None, "--contact", help=_CONTACT_HELP),
    max_points: int = typer.Option(100, "--max-points", help="Orbits on the branch (the Y25 from 30 m/s reaches its fold at 17.13 m/s in 63)."),
    method: Optional[str] = typer.Option(None, "--method", help="Flow map: rk4_split (dry friction implicit) or rk4 (rate law); default rk4 for the elastic contact, rk4_split for the rigid one with dry friction, rk4 without; printed."),
    dt: Optional[float] = typer.Option(None, "--dt", help="Target step of the flow map [s] (default with dry friction 1.4e-4 rk4 elastic, 8e-4 rk4_split rigid; without, sized and checked by the settling run; printed)."),
    ds_max: float = typer.Option(20.0, "--ds-max", help="Largest arclength step (state scales; speed in units of 0.05 m/s)."),
    tol: Optional[float] = typer.Option(None, "--tol", help="Corrector tolerance on the scaled residual (default with dry friction 1e-4, 2e-3 with the Kelvin–Voigt contact; without, 1e-6); printed."),
    settle: Optional[float] = typer.Option(None, "--settle", help="Simulated time before the first orbit [s] (default 20 with dry friction, 10 without; printed)."),
    enter_at: Optional[float] = typer.Option(None, "--enter-at", help="Settle the perturbed vehicle on its large cycle at this speed [m/s] first and carry its state to --from-speed (default: only where the perturbed vehicle comes to rest at --from-speed, below the onset of hunting: then at 1.5 times --from-speed; printed)."),
    perturb_y: Optional[float] = typer.Option(None, "--perturb-y", help="Initial lateral displacement of every wheelset [mm] of the settling run (default 5: the large cycle; on the Y25, 0.1 above the linear critical speed, with --settle 60: the small cycle on the tread)."),
    stability_tol: Optional[float] = typer.Option(None, "--stability-tol", help="Multipliers within this of the unit circle count as on it (default 0.02 with dry friction, the resolution of the Y25's large cycle; 0.01 without; 2e-3 resolves the Y25's small tread cycle's)."),
    no_plots: bool = typer.Option(False, "--no-plots", help="Skip the figure."),
    vehicle: Optional[str] = typer.Option(None, "--vehicle", help=_VEHICLE_HELP),
    from_hopf: bool = typer.Option(False, "--from-hopf", help="Start at the Hopf point of the stationary run (the linear critical speed, searched from --to up to 250 m/s) instead of a settled cycle; --from-speed is then not used. Not for a vehicle with dry friction (its stationary run sticks)."),
    predictor: Optional[str] = typer.Option(None, "--predictor", help="The step's predictor, tangent (default: the null vector of the last orbit's Jacobian) or secant (through the last two orbits; the Y25's small tread cycle's branch was measured with it)."),
    threads: Optional[int] = typer.Option(None, "--threads", help="Threads over which the runs of a linearisation are spread, at least 1 (default: all cores)."),
    symmetric: Optional[bool] = typer.Option(None, "--symmetric/--full-period", help="Follow the symmetric cycles x(t + T/2) = R x(t) (R the mirror image) by the half-period map, half the integration per orbit; the settled cycle must be symmetric. --full-period: the whole period, on which a symmetry-breaking bifurcation can be turned at. Default: symmetric where the vehicle and its settled cycle are and it has no dry-friction states that the mirror image exchanges (the Y25 keeps the full period)."),
):
    """Branch of hunting cycles by shooting and pseudo-arclength continuation in the speed, or in
    one parameter at a fixed speed (--parameter), for any vehicle.

    The start, the map's step, the settling and the tolerances are chosen automatically and
    printed: below the onset of hunting the vehicle is entered on its large cycle at 1.5 times
    --from-speed, and where the cycle settled at --from-speed does not repeat well enough for
    Newton's method the start moves 1 m/s towards --to (up to 3 times). Where the corrector fails
    at a stable orbit (a stick–slip corner), the branch is carried on by simulation; where the
    simulated motion comes to rest, the branch ends at a non-smooth fold bisected to 0.05 m/s. A
    branch whose multipliers are not resolved, that covers almost none of the range or zig-zags
    through a cluster of folds ends with status "warning" (exit code 1).
    """
    import json

    if parameter is not None and not np.isfinite(to):
        raise RailhuntInputError(f"--to must be a finite value of {parameter}, got {to:g}")
    speeds = [("--from-speed", from_speed)] + ([("--to", to)] if parameter is None else [])
    for name, v in speeds:
        if not (np.isfinite(v) and v > 0):
            raise RailhuntInputError(f"{name} must be a positive speed [m/s], got {v:g}")
    if log and parameter is None:
        raise RailhuntInputError("--log needs --parameter (the speed is followed as it is)")
    if parameter is not None and from_hopf:
        raise RailhuntInputError("--parameter starts from a settled cycle at --from-speed, not from a Hopf point")
    if from_speed == to and not from_hopf and parameter is None:
        raise RailhuntInputError("--from-speed and --to must differ")
    if max_points < 2:
        raise RailhuntInputError(f"--max-points must be at least 2, got {max_points}")
    if threads is not None and threads < 1:
        raise RailhuntInputError(f"--threads must be at least 1, got {threads}")
    workers = threads if threads is not None else -1
    if method is not None and method not in ("rk4_split", "rk4"):
        raise RailhuntInputError(f"--method must be rk4_split or rk4, got {method!r}")
    if predictor is not None and predictor not in ("tangent", "secant"):
        raise RailhuntInputError(f"--predictor must be tangent or secant, got {predictor!r}")
    for name, v in (("--dt", dt), ("--ds-max", ds_max), ("--tol", tol), ("--settle", settle), ("--enter-at", enter_at),
                    ("--perturb-y", perturb_y), ("--stability-tol", stability_tol)):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise RailhuntInputError(f"{name} must be a positive number, got {v:g}")
    if from_hopf:
        for name, v in (("--enter-at", enter_at), ("--perturb-y", perturb_y), ("--settle", settle),
                        ("--method", method), ("--stability-tol", stability_tol), ("--predictor", predictor)):
            if v is not None:
                raise RailhuntInputError(f"{name} sets up a branch from a settled cycle; --from-hopf starts at the "
                                         "Hopf point of the stationary run, on its own map and predictor")
    model = cli_vehicle.load_model(vehicle, settings, params, contact)
    from railhunt.studies import vehicle_continuation as VC

    if from_hopf and VC.dry_friction(model):
        raise RailhuntInputError(f"--from-hopf: {model.name} has dry-friction states, and its stationary run sticks in "
                                 "them (its eigenvalues are those of a locked suspension): start from a settled cycle")
    lim_mm = 1e3 * min(model.derailment_limit(i) for i in range(model.n_wheelsets))
    if perturb_y is not None and not perturb_y < lim_mm:
        raise RailhuntInputError(f"--perturb-y must be smaller than {lim_mm:.3g} mm (the contact table of {model.name}), "
                                 f"got {perturb_y:g} mm")
    try:
        chosen = VC.branch_settings(model, method=method, dt=dt, tol=tol, stability_tol=stability_tol, settle=settle,
                                    predictor=predictor)
    except RailhuntInputError as exc:
        raise RailhuntInputError(f"--{exc}") from None
    from railhunt.fileio import write_netcdf_atomic, write_text_atomic

    out = _out_dir(out)
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    console = Console(stderr=True)
    bar = Progress(TextColumn("[bold]continue"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.description}"),
                   TimeElapsedColumn(), console=console, transient=True, disable=not console.is_terminal)
    task = bar.add_task("settling", total=max_points)

    label = "V" if parameter is None else (f"log10({parameter})" if log else parameter)
    unit = "m/s" if parameter is None else ""

    def progress(d):
        bar.update(task, completed=d["points"], description=(f"{label} {d['parameter']:.6g} {unit}  step {d['step']:.3g}  "
                                                             f"residual {d['residual']:.2g}"))

    start = {"enter_speed": enter_at, "perturb_y": 5e-3 if perturb_y is None else 1e-3 * perturb_y}
    common = dict(ds_max=ds_max, max_points=max_points, checkpoint=out / "checkpoint.npz", progress=progress,
                  workers=workers, symmetric=symmetric)
    with bar:
        if parameter is not None:
            br = VC.vehicle_parameter_branch(model, parameter=parameter, to_value=to, speed=from_speed, log=log,
                                             settings=chosen, **start, **common)
        elif from_hopf:
            br = VC.vehicle_hopf_branch(model, to_speed=to, dt=dt, tol=1e-5 if tol is None else tol, **common)
        else:
            br = VC.vehicle_branch(model, from_speed=from_speed, to_speed=to, settings=chosen, **start, **common)
    files = [out / "branch.nc", out / "branch.csv", out / "special_points.csv", out / "summary.json"]
    # every file, also for a branch that failed at its start: its columns with no rows, and in
    # summary.json why it stopped, the start's attempts and the options it ran with
    summary = br.summary()
    summary["options"] = {"vehicle": vehicle or "y25_empty", "from_speed_m_s": None if from_hopf else from_speed,
                          "to": to, "parameter": parameter, "log": log, "from_hopf": from_hopf,
                          "max_points": max_points, "set": list(settings or []),
                          "settings": br.extra.get("settings") or chosen.describe()}
    write_netcdf_atomic(br.to_xarray(), files[0])
    br.to_csv(files[1])
    br.special_to_csv(files[2])
    write_text_atomic(files[3], json.dumps(summary, indent=2, default=float))
    if not no_plots:
        _save_fig(br.plot(), out / "bifurcation.png")
        files.append(out / "bifurcation.png")
    if br.extra.get("start"):
        typer.echo(f"railhunt continue: start: {br.extra['start']}")
    typer.echo(f"railhunt continue: {br.extra.get('settings') or chosen.describe()}")
    typer.echo(f"railhunt continue: {br.message}")
    unit = br.parameter_unit
    for s in br.special:
        typer.echo(f"  {s.kind:16s} {s.parameter:10.6g} {unit}  {s.message}")
    if br.points:
        v = br.parameter
        where = "" if parameter is None else f" of {parameter} at {from_speed:g} m/s"
        n = br.stability_counts()
        typer.echo(f"  {len(br.points)} orbits ({n['stable']} stable, {n['unstable']} unstable, {n['undetermined']} "
                   f"undetermined: within ±{br.stability_tol:g} of the unit circle) from {v.min():.6g} to "
                   f"{v.max():.6g} {unit}{where} in {br.wall_s:.1f} s ({br.n_runs} runs of one period)")
    typer.echo("  wrote " + ", ".join(str(f) for f in files) + ("" if br.points else " (no orbits)"))
    if br.status != "ok":
        raise SystemExit(1)


# -- uncertainty (issue 27) ------------------------------------------------------------------------

def _speed_range(text: str):
    """'LO:HI' [m/s] → (lo, hi)."""
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise RailhuntInputError(f"--speeds must be LO:HI in m/s, got {text!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise RailhuntInputError(f"--speeds must satisfy 0 < LO < HI [m/s], got {text!r}")
    return lo, hi


@app.command("uncertainty", short_help="Mean, quantiles and Sobol' indices of critical speeds over uncertain parameters.")
def uncertainty_command(
    out: Path = typer.Option(..., "--out", help="Output directory; each sample's run is kept in OUT/runs, a rerun resumes."),
    vehicle: str = typer.Option(..., "--vehicle", help="Vehicle: a built-in name (cooperrider, wickens_wheelset, y25_empty) or a description file (TOML, docs/vehicles.md)."),
    vary: Optional[list[str]] = typer.Option(None, "--vary", help="KEY=LO:HI: the description's parameter KEY (a name of its [parameters], dotted for nested tables) uniform between LO and HI, in SI (as --set); repeatable."),
    uncertain: Optional[Path] = typer.Option(None, "--uncertain", help="A TOML file of [uncertain.<name>] tables: distribution = \"uniform\" with low, high, or \"normal\" with mean, sd and optional low, high (truncated); optional unit, which must be the description's (docs/uncertainty.md)."),
    qoi: str = typer.Option("linear", "--qoi", help="Quantities of interest, a comma list: linear (critical speed from the eigenvalues; seconds per sample on the Cooperrider car), nonlinear (the large cycle followed down to where it ends; a few times as long), onset (the lowest speed from which the start grows into a cycle, bisected between the two)."),
    start_amplitude: float = typer.Option(5.0, "--start-amplitude", help="The onset's start: every wheelset this far to the left [mm]; make it uncertain with --vary start.amplitude=LO:HI [m]."),
    nonlinear_start: Optional[float] = typer.Option(None, "--nonlinear-start", help="Speed [m/s] the nonlinear search starts from in every sample (default: 1.05 x the sample's linear critical speed)."),
    probes: bool = typer.Option(True, "--probes/--no-probes", help="The nonlinear search also follows the cycles of perturbed starts (every cycle met); --no-probes follows only the one it starts on (faster; it may miss a lower cycle)."),
    samples: int = typer.Option(64, "--samples", help="--method pce: runs (points of the Sobol' sequence); saltelli: base samples, a power of 2, N (D + 2) runs for D parameters. At least 8."),
    method: str = typer.Option("pce", "--method", help="pce: polynomial chaos on a Sobol' sequence (chaospy); saltelli: Saltelli's design and SALib's indices, beside the polynomial chaos fitted on the same runs."),
    order: int = typer.Option(4, "--order", help="Largest order of the polynomial chaos (lower where the runs are too few: 2 per term)."),
    speeds: str = typer.Option("10:250", "--speeds", help="LO:HI [m/s]: the range searched for the linear critical speed; the nonlinear one is followed down to LO."),
    settings: Optional[list[str]] = typer.Option(None, "--set", help="Fix another parameter of the description, key=value in SI; repeatable."),
    dt: Optional[float] = typer.Option(None, "--dt", help="Fixed step of the nonlinear critical speed's and the onset's runs [s] (default: automatic, sized and checked by step doubling)."),
    warm_start: bool = typer.Option(False, "--warm-start/--cold-start", help="Start every sample's nonlinear critical speed and onset from the nominal sample's (computed first, cold): its cycles continued into the sample, the onset bisected from a bracket about the nominal's, each checked and widened, cold where not accepted (docs/uncertainty.md)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help=_SCHEDULER_HELP),
    workers: Optional[int] = typer.Option(None, "--workers", help="Workers of the local cluster, at least 1 (default: all cores)."),
    connect_timeout: float = typer.Option(5.0, "--connect-timeout", help=_TIMEOUT_HELP),
    no_plots: bool = typer.Option(False, "--no-plots", help="Skip the figure."),
    no_cache: bool = typer.Option(False, "--no-cache", help=_NO_CACHE_HELP + " The samples already in OUT/runs are still resumed."),
):
    """Uncertainty of the critical speeds of a described vehicle: mean, 5/50/95 % quantiles,
    first-order and total Sobol' indices over uncertain parameters, and how they converge with the
    number of runs (docs/uncertainty.md)."""
    import contextlib
    import json

    from railhunt.dynamics.uncertainty import parse_vary, read_uncertain_toml
    from railhunt.fileio import jsonable, write_csv_atomic, write_netcdf_atomic, write_text_atomic
    from railhunt.studies import uncertainty as UQ
    from railhunt.text import plain

    _no_cache(no_cache)
    inputs = [parse_vary(v) for v in vary or []]
    if uncertain is not None:
        inputs += read_uncertain_toml(uncertain)
    lo, hi = _speed_range(speeds)
    options = UQ.QoIOptions(v_lo=lo, v_hi=hi, onset_amplitude=1e-3 * start_amplitude, nonlinear_start=nonlinear_start,
                            nonlinear_probes=probes, dt=dt, warm_start=warm_start)
    fixed = cli_vehicle._settings(settings) or None
    qois = UQ.check_design(qoi, samples, method, order)      # mistakes are errors before anything runs
    _, checked = UQ.check_inputs(vehicle, inputs, fixed)
    UQ.check_sampled_values(vehicle, checked, samples, method, fixed)
    out = _out_dir(out)
    bar, callback = _sweep_progress("uncertainty samples")
    count, note = _runs_saved(out / "runs", what="samples")
    _on_interrupt(note)
    with contextlib.ExitStack() as stack:
        sched = _scheduler(stack, scheduler, connect_timeout, workers)
        with bar:
            res = UQ.uncertainty_study(vehicle, inputs, qois=qois, samples=samples, method=method, order=order,
                                       options=options, settings=fixed, out_dir=out / "runs", scheduler=sched,
                                       n_workers=workers, progress=lambda d, t: (count(d, t), callback(d, t)))
    files = [out / "uncertainty.nc", out / "samples.csv", out / "statistics.csv", out / "convergence.csv",
             out / "summary.json"]
    write_netcdf_atomic(res.to_xarray(), files[0])
    write_csv_atomic(res.samples_dataset(), files[1], dim="sample")
    write_text_atomic(files[2], UQ.statistics_csv(res))
    write_text_atomic(files[3], UQ.convergence_csv(res))
    write_text_atomic(files[4], json.dumps(jsonable(UQ.summary(res)), indent=2))
    if not no_plots:
        _save_fig(res.plot(), out / "uncertainty.png")
        files.append(out / "uncertainty.png")
    runs = res.x.shape[0]
    typer.echo(f"railhunt uncertainty: {res.vehicle}, {runs} runs ({res.method}; {res.computed} computed, "
               f"{res.loaded} loaded) in {res.wall_s:.1f} s: {plain(res.message)}")
    for u in res.inputs:
        typer.echo(f"  {u.name}: {u.describe()}")
    for q in res.qois:
        s = res.statistics[q]
        unit = UQ.QOIS[q].unit
        typer.echo(f"  {UQ.QOIS[q].label} [{unit}]: mean {_fmt(s.mean, 3)}, sd {_fmt(s.sd, 3)}, 5/50/95 % "
                   + " / ".join(_fmt(v, 3) for v in s.quantiles) + f" ({s.n_used} of {s.n_runs} runs with a value)")
        for j, name in enumerate(s.parameters):
            line = f"    {name}: total index {_fmt(s.total[j], 3)}, first order {_fmt(s.first_order[j], 3)}"
            if s.salib_total is not None:
                line += (f"; Saltelli (SALib) {_fmt(s.salib_total[j], 3)} ± {_fmt(s.salib_total_conf[j], 3)}, "
                         f"{_fmt(s.salib_first_order[j], 3)} ± {_fmt(s.salib_first_order_conf[j], 3)}")
            typer.echo(line)
        levels = [f"{int(n)} runs {_fmt(m, 3)}" for n, m, p in zip(s.levels, s.level_mean, s.level_order) if p > 0]
        if levels:
            typer.echo("    mean at " + ", ".join(levels))
        typer.echo(f"    {plain(s.message)}")
    typer.echo("  wrote " + ", ".join(str(f) for f in files))
    if res.status == "failed":
        raise SystemExit(1)


app.command("assess", short_help="EN 14363 stability and safety over an irregular track, per speed and bogie.")(cli_assess.assess_command)


@app.command("warm-up")
def warm_up_command():
    """Compile the kernels and integrators of a run and build the Y25's contact table, once after
    installing (make does it): later commands load them from the caches instead of compiling."""
    from railhunt.studies.warm_up import warm_up

    res = warm_up(progress=lambda label: typer.echo(f"railhunt warm-up: {label} …", err=True))
    typer.echo(f"railhunt warm-up: {res.message}")
    for s in res.steps:
        typer.echo(f"  {s.label:40s} {s.wall_s:7.1f} s  {s.status}" + ("" if s.status == "ok" else f": {s.message}"))
    if res.status != "ok":
        raise SystemExit(1)


cli_track.register(app)      # railhunt curving (docs/curves.md)
