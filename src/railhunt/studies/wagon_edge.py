"""The wagon's unstable hunting cycle between rest and the large cycle, by edge tracking.

Below the linear critical speed the wagon at rest and its large (flange) cycle are both stable;
the unstable cycle between their basins is what a ramp cannot see and what continuation from the
large cycle's fold reaches only through the non-smooth stretch near it. Edge tracking
(:func:`railhunt.dynamics.edge.track_edge`) finds it at one speed by simulation: bisection between
the wagon at rest and a state on the large cycle, with the shooting map's own integrator; Newton's
method on the shooting map then converges on the cycle from the edge trajectory, and
:func:`railhunt.dynamics.continuation.continue_periodic_orbits` follows it.

Measured at 30 m/s (Hunt–Crossley wagon, docs/continuation.md): a saddle cycle, one real multiplier
of 2.15 outside the unit circle, the front bogie hunting on the tread (wheelsets 1.1–1.7 mm) and the
rear nearly still.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railhunt.dynamics.edge import EdgeTrack, track_edge
from railhunt.dynamics.periodic import PeriodicOrbit, ShootingProblem, find_periodic_orbit, orbit_from_trajectory
from railhunt.errors import RailhuntInputError
from railhunt.studies.simulate import simulate
from railhunt.studies.wagon_continuation import (TOL_DEFAULTS, _scale_from, _settle, _state_table, continuation_wagon,
                                                 default_tolerance_key, flow_defaults, wagon_section, wagon_shooting)
from railhunt.vehicle import layout as L
from railhunt.vehicle.wagon import WagonModel

__all__ = ["WagonEdge", "wagon_edge_orbit"]

#: A wheelset this far from the track centre [m] is at the flange, on the large cycle (6.2–6.3 mm).
FLANGE_REACHED = 5.0e-3


@dataclass
class WagonEdge:
    """The edge trajectory at one speed and the periodic orbit Newton's method finds from it.

    ``orbit`` is None when the edge tracking failed; ``shooting`` is the problem the orbit solves
    (for :func:`~railhunt.dynamics.continuation.continue_periodic_orbits`).
    """

    speed: float
    track: EdgeTrack
    orbit: PeriodicOrbit | None
    shooting: ShootingProblem | None
    status: str
    message: str


def wagon_edge_orbit(model: WagonModel | None = None, speed: float = 30.0, *, classify_time: float = 20.0,
                     rounds: int = 3, advance: float = 1.0, bracket_tol: float = 1e-7, settle: float = 20.0,
                     perturb_y: float = 0.005, tol: float | None = None, workers: int = 1,
                     progress=None) -> WagonEdge:
    """The unstable cycle between the wagon at rest and its large cycle at ``speed``.

    Parameters
    ----------
    model : WagonModel, optional
        Default :func:`~railhunt.studies.wagon_continuation.continuation_wagon` (Hunt–Crossley).
    speed : float
        [m/s]; below the linear critical speed, where rest is stable.
    classify_time : float
        A run from a state is on the large cycle's side if a wheelset reaches
        :data:`FLANGE_REACHED` within this time [s]. Measured at 30 m/s: with 8 s the advanced
        lower end reached the flange later (the test did not tell the basins apart); 20 s holds.
    rounds, advance : int, float
        Rounds of bisection and the time both ends advance per round [s].
    bracket_tol : float
        Width of the bisected bracket in the large cycle's state scales [-].
    settle : float
        Run on the large cycle (from ``perturb_y`` [m]) that gives its state and scales [s].
    tol : float, optional
        Newton tolerance (default the continuation's for the contact law).
    workers : int
        Threads for the linearisation.
    progress : callable, optional
        ``progress(dict)`` after every round of the edge tracking.
    """
    model = model or continuation_wagon()
    if not (math.isfinite(speed) and speed > 0):
        raise RailhuntInputError(f"speed must be a positive speed [m/s], got {speed!r}")
    if not (math.isfinite(classify_time) and classify_time > advance > 0):
        raise RailhuntInputError(f"classify_time must exceed advance > 0 [s], got {classify_time!r} and {advance!r}")
    method, dt = flow_defaults(model)
    every = dt * max(1, round(5e-3 / dt))
    wheelsets = [L.ws(i, 1) for i in range(4)]

    def flow(x0, duration):
        r = simulate(model=model, speed=float(speed), duration=float(duration), x0=x0, method=method, dt=dt,
                     output_interval=every)
        return r.t, r.states

    def upper(x0):
        t, x = flow(x0, classify_time)
        # a run that stops (a wheelset off its table) has left rest behind
        return bool(t[-1] < classify_time - 1e-9 or np.max(np.abs(x[:, wheelsets])) > FLANGE_REACHED)

    rest = model.static_equilibrium(float(speed))       # what an unperturbed simulation starts from
    cyc = _settle(model, speed, settle, method, dt, perturb_y=perturb_y, what="settle on the large cycle")
    last = cyc.t >= cyc.t[-1] - 0.25 * settle
    if np.max(np.abs(cyc.states[last][:, wheelsets])) < FLANGE_REACHED:
        raise RailhuntInputError(f"no large cycle at {speed:g} m/s to bracket the edge with (the wagon settles)")
    scale = _scale_from(cyc.states[last])
    table = _state_table(model)
    names, units = [row[0] for row in table], [row[1] for row in table]
    track = track_edge(flow, upper, rest, cyc.states[-1], t_advance=advance, rounds=rounds, tol=bracket_tol,
                       scale=scale, progress=progress, state_names=names, state_units=units)
    if track.status != "ok":
        return WagonEdge(float(speed), track, None, None, "failed", track.message)
    tail = track.t >= track.t[-1] - 2.0
    try:
        x0, period = orbit_from_trajectory(track.t[tail], track.states[tail], wagon_section(model))
    except RailhuntInputError as exc:
        return WagonEdge(float(speed), track, None, None, "failed", f"failed: the edge trajectory: {exc}")
    sh = wagon_shooting(model, period=period, scale=scale, workers=workers)
    tol = float(tol if tol is not None else TOL_DEFAULTS[default_tolerance_key(model)])
    orbit = find_periodic_orbit(sh, x0, period, float(speed), tol=tol, max_iter=25)
    if orbit.status != "ok":
        return WagonEdge(float(speed), track, orbit, sh, "failed", f"failed: Newton from the edge: {orbit.message}")
    n_out = int(np.sum(np.abs(orbit.multipliers) > 1.0 + sh.stability_tol))
    return WagonEdge(float(speed), track, orbit, sh, "ok",
                     f"ok: an orbit with period {orbit.period:.6g} s and {n_out} multiplier(s) outside the unit "
                     f"circle at {speed:g} m/s ({track.message})")
