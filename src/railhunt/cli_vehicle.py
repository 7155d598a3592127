"""The commands of ``railhunt`` on the vehicle of ``--vehicle`` (a built-in name or a description
file; default the built-in Y25): one path for every vehicle, which :mod:`railhunt.cli` calls."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer

from railhunt.errors import RailhuntInputError

DEFAULT_VEHICLE = "y25_empty"
VEHICLE_HELP = ("Vehicle: a built-in name (y25_empty, cooperrider, wickens_wheelset) or a description file "
                "(TOML, docs/vehicles.md). Default: the empty Y25 wagon.")


def _settings(settings) -> dict:
    """``--set a.b=value`` → nested {a: {b: value}} (values as numbers where they are)."""
    out = {}
    for item in settings or []:
        if "=" not in item:
            raise RailhuntInputError(f"--set expects key=value, got {item!r}")
        key, value = item.split("=", 1)
        try:
            val = float(value)
        except ValueError:
            val = value.strip()
        node = out
        parts = key.strip().split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = val
    return out


def _parameter_file(params, path) -> dict:
    """The ``[parameters]`` table of a ``--params`` file for a described vehicle: the names of its
    description's ``[parameters]`` (nested tables as there), bare values in SI (the description's
    values are converted to SI from their units); checked against the description like ``--set``."""
    if params is None:
        return {}
    from pathlib import Path

    from railhunt.errors import read_toml

    f = Path(params)
    data = read_toml(f, f"--params {f}")
    other = sorted(k for k in data if k != "parameters")
    if other or not isinstance(data.get("parameters"), dict):
        raise RailhuntInputError(f"--params: {f.name} must hold one [parameters] table (names of {path.name}'s "
                                 f"[parameters], values in SI)" + (f", not {', '.join(other)}" if other else ""))
    return data["parameters"]


def load_model(vehicle, settings=None, params=None, contact=None):
    """The assembled vehicle of ``--vehicle`` (default the Y25) with ``--params``, ``--set`` and
    ``--contact`` applied.

    A description on the Y25's parameter schema (``[vehicle] parameters = "y25"``) takes a Y25
    parameter file (``--params``), its keys by ``--set`` and ``--contact rigid|elastic``, validated
    as the schema validates them; any other description takes a ``--params`` file of its own
    ``[parameters]`` (a ``[parameters]`` table with the description's names, values in SI) and
    ``--set`` on them (in SI), ``--set`` over the file.
    """
    from railhunt.track.flexible import flexible_track_settings

    settings, flexible = flexible_track_settings(settings)     # --set flexible_track... (docs/track.md)
    model = _load_model(vehicle, settings, params, contact)
    if flexible is not None:
        model.set_flexible_track(flexible)
    return model


def _y25_parameters(vehicle, settings, params, contact):
    """(path, [vehicle] table, parameters) of ``--vehicle``: for a description on the Y25's
    parameter schema its :class:`~railhunt.vehicle.parameters.WagonParameters` with ``--params``,
    ``--set`` and ``--contact`` applied and validated; else None. Light: nothing compiled is
    imported, so a bad input is refused fast."""
    from railhunt.errors import read_toml
    from railhunt.vehicle.description import description_path

    path = description_path(DEFAULT_VEHICLE if vehicle is None else vehicle)
    head = read_toml(path).get("vehicle") or {}
    if head.get("parameters", "described") != "y25":
        return path, head, None
    from railhunt.vehicle.parameters import apply_settings, load_parameters

    if contact is not None and contact not in ("rigid", "elastic"):
        raise RailhuntInputError(f"--contact must be rigid or elastic, got {contact!r}")
    extra = [] if contact is None else [f"contact.formulation={contact}"]
    return path, head, apply_settings(load_parameters(params), list(settings or []) + extra)


def _load_model(vehicle, settings, params, contact):
    path, head, p = _y25_parameters(vehicle, settings, params, contact)
    if p is not None:
        from railhunt.vehicle.wagon import WagonModel

        return WagonModel(p, vehicle=path, normal_iterations=int(head.get("normal_iterations", 2)))
    if contact is not None:
        raise RailhuntInputError(f"--contact applies to the Y25's schema; {path.name} names each wheelset's "
                                 "contact formulation")
    from railhunt.vehicle.description import load_description

    from railhunt.vehicle.parameters import merge_tables

    changes = merge_tables(_parameter_file(params, path), _settings(settings))     # --set wins over the file
    description = load_description(path, parameters=changes or None)
    from railhunt.vehicle.model import VehicleModel

    return VehicleModel(description)


#: The Y25 schema's key of the clearance stops' impact stiffness (what ``simulate --kclear`` sets).
KCLEAR_KEY = "primary.impact_stiffness"


def simulate(vehicle, speed, duration, perturb_y_mm, dt, settings, output_interval, curve=None, *, params=None,
             contact=None, kclear=None, method="auto", rtol=None, progress=None, checkpoint=None, resume=False,
             prepare=None):
    """The run of ``simulate`` for every vehicle: a :class:`~railhunt.studies.simulate.SimulationResult`
    (the command saves and prints it). ``--kclear`` is ``--set primary.impact_stiffness=`` on a
    description of the Y25's parameter schema; on any other it is an error that says to give the
    description's own key by ``--set``. ``prepare()`` runs once the vehicle and the options are
    checked, before the run (the command creates its directory there)."""
    settings = list(settings or [])
    if kclear is not None:
        if not (np.isfinite(kclear) and kclear > 0):
            raise RailhuntInputError(f"--kclear must be > 0 [N/m], got {kclear:g}")
        path, _, p = _y25_parameters(vehicle, None, params, contact)     # the schema; --set is checked below
        if p is None:
            raise RailhuntInputError(f"--kclear is the Y25 schema's {KCLEAR_KEY}; {path.name} names its own "
                                     "parameters: give its stop stiffness as --set KEY=VALUE [N/m]")
        settings.append(f"{KCLEAR_KEY}={kclear!r}")
    model = load_model(vehicle, settings, params, contact)   # a bad description fails before the heavy imports

    from railhunt.studies.simulate import simulate_vehicle

    resume_mode = "require" if resume else "auto"
    try:
        run = dict(perturb_y=1e-3 * perturb_y_mm, method=method, dt=dt, rtol=rtol, output_interval=output_interval,
                   curve=curve, progress=progress, checkpoint=checkpoint, resume=resume_mode)
        if prepare is not None:
            _check_perturbation(model, perturb_y_mm)
            prepare()
        return simulate_vehicle(model, speed, duration, **run)
    except RailhuntInputError as exc:
        if "perturbation" in str(exc):
            raise RailhuntInputError(f"--perturb-y: {exc}") from None
        raise


def _check_perturbation(model, perturb_y_mm) -> None:
    """``--perturb-y`` [mm] inside every wheelset's contact table, before anything is written."""
    lim = min(model.derailment_limit(i) for i in range(model.n_wheelsets))
    if not (np.isfinite(perturb_y_mm) and abs(1e-3 * perturb_y_mm) < lim):
        raise RailhuntInputError(f"--perturb-y must be smaller than {1e3 * lim:g} mm in size (the contact table's "
                                 f"half range), got {perturb_y_mm:g} mm")


def sweep(vehicle, out: Path, speeds, duration, perturb_y_mm, settings, dt=None, *, params=None, contact=None,
          start=None, progress=None, n_workers=None):
    """The sweep of ``sweep`` for every vehicle: a :class:`~railhunt.studies.speed_sweep.LimitCycleResult`
    whose runs are saved in ``out/runs``. ``start()`` runs once the vehicle and ``--perturb-y`` are
    checked and returns the scheduler (the command creates its directory and connects there)."""
    model = load_model(vehicle, settings, params, contact)   # a bad description fails before the heavy imports
    _check_perturbation(model, perturb_y_mm)
    scheduler = start() if start is not None else "serial"

    from railhunt.studies.speed_sweep import limit_cycles

    return limit_cycles(model, [float(v) for v in speeds], duration=duration, perturb_y=1e-3 * perturb_y_mm, dt=dt,
                        out_dir=out / "runs", scheduler=scheduler, n_workers=n_workers, progress=progress)


def critical_speed(vehicle, out: Path, settings, json_out, quick, continuation: bool = False, dt=None, curve=None,
                   bands=None, params=None, contact=None):
    """``railhunt critical-speed`` on any vehicle (the Y25 by default): the one chain
    :func:`railhunt.studies.vehicle_critical_speeds.critical_speeds`, its critical_speed.json,
    branches.nc and figures, the same for every vehicle."""
    model = load_model(vehicle, settings, params, contact)   # a bad description fails before the heavy imports
    v_range = (10.0, 250.0)
    if curve is not None:        # in a curve: up to the highest speed with a steady state (docs/curves.md)
        from railhunt.studies.curving import highest_steady_speed

        model.set_track(curve_radius=curve[0], cant=curve[1])
        v_range = (10.0, highest_steady_speed(model, 10.0, 250.0))
        if not np.isfinite(v_range[1]):
            raise RailhuntInputError(f"{model.name}: no steady state in the curve R = {curve[0]:g} m at 10 m/s")

    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from railhunt.fileio import jsonable, write_netcdf_atomic, write_text_atomic
    from railhunt.plots.vehicle import save_figure
    from railhunt.studies import vehicle_critical_speeds as VC

    console = Console(stderr=True)
    bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.fields[run]}"),
                   TimeElapsedColumn(), console=console, transient=True, disable=not console.is_terminal)
    task = bar.add_task("critical speeds", total=None, run="")

    def on_stage(name, k, n):      # the stage now running, k of n done (make run shows it)
        bar.update(task, description=f"critical speeds, stage {k + 1}/{n}: {name}", completed=k, total=n)

    with bar:
        res = VC.critical_speeds(model, v_range=v_range, quick=quick, continuation=continuation, dt=dt,
                                 progress=lambda label: bar.update(task, run=label), stage=on_stage)
    s = res.summary()
    s["dt_s"] = dt if dt is not None else "automatic"
    if bands:
        from railhunt.studies.bands import with_bands

        s = with_bands(s, bands)
    lin, nl = res.linear, res.nonlinear
    write_text_atomic(out / "critical_speed.json", json.dumps(jsonable(s), indent=2))
    write_netcdf_atomic(res.to_xarray(), out / "branches.nc")
    figures = [("eigenvalues.png", lin), ("branch_down.png", nl), ("onset.png", res.onset)]
    for name, part in figures:
        if part is None:
            continue
        try:
            save_figure(part.plot(), out / name)
        except Exception as exc:    # a result without what its figure needs leaves the figure out, and says so
            typer.echo(f"  (figure {name} not drawn: {exc})", err=True)
    if json_out:
        typer.echo(json.dumps(jsonable({k: s[k] for k in (
            "linear_critical_speed_m_s", "nonlinear_critical_speed_m_s", "nonlinear_critical_speed_uncertainty_m_s",
            "hunting_onset_m_s", "saddle_node_upper_m_s", "linear_frequency_hz", "hunting_frequency_hz",
            "status", "message")})))
        return
    typer.echo(f"railhunt critical-speed: {model.name}: {res.status}")
    typer.echo(f"  linear critical speed (friction sticking where the vehicle has dry friction): "
               f"{lin.critical_speed:.2f} m/s ({3.6 * lin.critical_speed:.0f} km/h), "
               f"{lin.frequency_hz:.2f} Hz, mode dominated by {res.linear_mode_body} "
               f"(its coordinate that moves most: {lin.dominant_state})")
    found = (f"{nl.critical_speed:.2f} ± {nl.uncertainty:.2f} m/s ({nl.bracket[0]:.2f}–{nl.bracket[1]:.2f}), "
             f"{'+'.join(nl.bodies)} hunting, {nl.frequency_hz:.2f} Hz" if np.isfinite(nl.critical_speed)
             else nl.message)
    typer.echo(f"  nonlinear critical speed (lowest speed with a sustained cycle, every cycle met followed down "
               f"from {res.start_speed:.1f} m/s): {found}")
    for b in nl.branches:
        typer.echo(f"    {b.describe()}")
    typer.echo(f"  onset of hunting: {res.onset.message if res.onset is not None else s['hunting_onset_message']}")
    typer.echo(f"  second saddle node: {res.upper.message if res.upper is not None else s['saddle_node_upper_message']}")
    if res.fold is not None:
        typer.echo(f"  continuation from the lowest cycle: {res.fold.message}")
    if res.status != "ok":
        typer.echo(f"  {res.message}")
    for q in ("linear", "nonlinear", "onset"):
        if isinstance(s.get(q), dict) and "band" in s[q]:
            typer.echo(f"  {q} with its band: {s[q]['text']}")
    counts = res.run_counts()
    typer.echo(f"  {sum(n for n, _ in counts.values())} runs, {sum(t for _, t in counts.values()):.0f} s simulated ("
               + ", ".join(f"{k} {n} runs, {t:.0f} s" for k, (n, t) in counts.items()) + f"), {res.wall_s:.0f} s")
    beside = set(s.get("concurrent_stages", ()))
    typer.echo("  wall time: " + ", ".join(f"{k} {v:.1f} s" + (" (in a thread beside the others)" if k in beside else "")
                                         for k, v in s["stage_wall_s"].items()))
    drawn = ", ".join(n for n, part in figures if part is not None and (out / n).is_file())
    typer.echo(f"  wrote {out / 'critical_speed.json'}, branches.nc, {drawn}")


def report(vehicle, out: Path, settings, quick, sections=None, dt=None, bands=None, params=None, contact=None,
           scheduler=None, on_interrupt=None):
    """``railhunt report``: the one report (:func:`railhunt.report.builder.build_report`) on the
    vehicle of ``--vehicle`` (default the Y25) as :func:`load_model` builds it."""
    from railhunt.report.sections import report_sections

    wanted = sections.split(",") if sections is not None else None
    report_sections(wanted)             # an unknown section is an error before anything runs
    model = load_model(vehicle, settings, params, contact)   # a bad description fails before the heavy imports

    from rich.console import Console

    from railhunt.report.builder import build_report
    from railhunt.text import plain

    if on_interrupt is not None:
        on_interrupt(lambda: f"the data of the sections finished so far are in {out / 'data'}")
    sched = scheduler       # a callable that connects (cli._scheduler) when the chaos section asks for it
    console = Console(stderr=True)
    with console.status("report", spinner="dots") as status:
        res = build_report(model, out, quick=quick, sections=wanted, dt=dt, bands=bands, scheduler=sched,
                           params_file=params, progress=lambda label: status.update(f"report: {label}"))
    typer.echo(f"railhunt report: {model.name}: {plain(res.message)}")
    for s in res.sections:
        typer.echo(f"  {s.title:34s} {s.wall_s:7.1f} s" + (f"  FAILED: {s.error}" if s.error else ""))
    n = res.numbers
    if n.get("linear_critical_speed_m_s") is not None:
        typer.echo(f"  linear critical speed {n['linear_critical_speed_m_s']:.2f} m/s")
    if n.get("nonlinear_critical_speed_m_s") is not None:
        typer.echo(f"  nonlinear critical speed {n['nonlinear_critical_speed_m_s']:.2f} m/s")
    typer.echo(f"  wrote {out / 'report.html'} and {out / 'report.md'}")
