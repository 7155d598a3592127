"""The unstable hunting cycle between rest and the large cycle of any vehicle, by edge tracking.

Below the linear critical speed a vehicle at rest and on its large (flange) cycle may both be
stable; the unstable cycle between their basins is what a ramp cannot see and what continuation
from the large cycle's fold reaches only through the non-smooth stretch near it. Edge tracking
(:func:`railhunt.dynamics.edge.track_edge`) finds it at one speed by simulation: bisection between
the vehicle at rest and a state on its large cycle, on the shooting map's own integrator and step
(:func:`~railhunt.studies.vehicle_continuation.flow_run`); Newton's method on the shooting map
(:func:`~railhunt.studies.vehicle_continuation.branch_shooting`) then converges on the cycle from
the edge trajectory, and :func:`railhunt.dynamics.continuation.continue_periodic_orbits` can
follow it. The map, its step and the corrector's tolerance are the branch's
(:func:`~railhunt.studies.vehicle_continuation.branch_settings`).

Measured on the Y25 at 30 m/s (Hunt–Crossley contact, docs/continuation.md): a saddle cycle, one
real multiplier of 3.53 outside the unit circle, the rear bogie hunting on the tread (wheelsets
1.3–1.5 mm) and the front nearly still (0.26–0.37 mm); on the Cooperrider car at 90 m/s a saddle
cycle with its front bogie hunting (wheelset 1 2.8 mm).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railhunt.dynamics.edge import EdgeTrack, track_edge
from railhunt.dynamics.periodic import (PeriodicOrbit, ShootingProblem, coordinate_section, find_periodic_orbit,
                                        orbit_from_trajectory)
from railhunt.errors import RailhuntInputError
from railhunt.studies import vehicle_continuation as VC
from railhunt.vehicle import kernel as K
from railhunt.vehicle.model import VehicleModel

__all__ = ["EdgeOrbit", "edge_orbit", "UPPER_FRACTION"]

#: A run counts as on the large cycle's side when a wheelset gets this fraction of the large
#: cycle's largest lateral excursion from the track centre [-]. On the Y25 the large cycle reaches
#: 6.2–6.3 mm (its flanges) and the unstable tread cycle between the basins at most 1.5 mm
#: (measured at 30 m/s); 0.8 puts the line at 5 mm. A doubt: on a vehicle whose unstable cycle
#: comes within 0.8 of the large one this test would not tell the basins apart (the bisection
#: then fails and says so).
UPPER_FRACTION = 0.8
#: The stretch of the edge trajectory that gives Newton's start [s]: its last crossings.
TAIL = 2.0


@dataclass
class EdgeOrbit:
    """The edge trajectory at one speed and the periodic orbit Newton's method finds from it.

    Attributes
    ----------
    speed : float
        [m/s]
    track : EdgeTrack
        The edge trajectory and the last bracket.
    orbit : PeriodicOrbit or None
        None when the edge tracking failed.
    shooting : ShootingProblem or None
        The problem the orbit solves (for
        :func:`~railhunt.dynamics.continuation.continue_periodic_orbits`).
    threshold : float
        The lateral excursion of a wheelset that tells the large cycle's side [m]
        (:data:`UPPER_FRACTION` of the large cycle's).
    dt : float
        The step of the runs and of the shooting map [s].
    section : str
        The section state of the orbit.
    status, message : str
    """

    speed: float
    track: EdgeTrack
    orbit: PeriodicOrbit | None
    shooting: ShootingProblem | None
    threshold: float
    dt: float
    section: str
    status: str
    message: str

    def to_xarray(self):
        """The edge trajectory (:meth:`EdgeTrack.to_xarray`) with the speed, the threshold and the
        orbit's period and multipliers' moduli as attributes."""
        ds = self.track.to_xarray()
        ds.attrs.update(status=self.status, message=self.message, speed_m_s=self.speed, threshold_m=self.threshold,
                        dt_s=self.dt, section=self.section)
        if self.orbit is not None and self.orbit.status == "ok":
            ds.attrs.update(period_s=float(self.orbit.period),
                            multiplier_moduli=np.abs(np.asarray(self.orbit.multipliers)).tolist())
        return ds

    def plot(self, state: int | str = 0, ax=None, **kwargs):
        """The edge trajectory of one state (:meth:`EdgeTrack.plot`)."""
        return self.track.plot(state, ax=ax, **kwargs)


def edge_orbit(model: VehicleModel, speed: float, *, settings: VC.BranchSettings | None = None,
               classify_time: float = 20.0, rounds: int = 3, advance: float = 1.0, bracket_tol: float = 1e-7,
               settle: float | None = None, perturb_y: float = 5e-3, workers: int = 1, progress=None) -> EdgeOrbit:
    """The unstable cycle between the vehicle at rest and its large cycle at ``speed``.

    Parameters
    ----------
    model : VehicleModel
        Any assembled vehicle, the Y25's :class:`~railhunt.vehicle.wagon.WagonModel` included.
    speed : float
        [m/s]; below the linear critical speed, where rest is stable, and above the nonlinear
        one, where the large cycle exists.
    settings : BranchSettings, optional
        The map and the corrector (default :func:`~railhunt.studies.vehicle_continuation.branch_settings`).
    classify_time : float
        A run from a state is on the large cycle's side if a wheelset gets
        :data:`UPPER_FRACTION` of the large cycle's excursion within this time [s], or the run
        stops (a wheelset off its contact table). Measured on the Y25 at 30 m/s: with 8 s the
        advanced lower end reached the flange later (the test did not tell the basins apart); 20 s
        holds.
    rounds, advance : int, float
        Rounds of bisection and the time both ends advance per round [s].
    bracket_tol : float
        Width of the bisected bracket in the large cycle's state scales [-].
    settle : float, optional
        Run on the large cycle (from ``perturb_y`` [m]) that gives its state, excursion and scales
        [s] (default the settings' settling time).
    workers : int
        Threads for the linearisation.
    progress : callable, optional
        ``progress(dict)`` after every round of the edge tracking.
    """
    if not (math.isfinite(speed) and speed > 0):
        raise RailhuntInputError(f"speed must be a positive speed [m/s], got {speed!r}")
    if not (math.isfinite(classify_time) and classify_time > advance > 0):
        raise RailhuntInputError(f"classify_time must exceed advance > 0 [s], got {classify_time!r} and {advance!r}")
    settings = settings or VC.branch_settings(model)
    settle = float(settle if settle is not None else settings.settle)
    wheelsets = [int(model.assembly.iw[i, K.IW_Y]) for i in range(model.n_wheelsets)]
    cyc = VC.settle_run(model, speed, settle, settings, perturb_y=perturb_y, what="settle on the large cycle")
    dt = cyc.dt                     # the map's step (the settling run's, where the settings leave it free)
    last = cyc.t >= cyc.t[-1] - 0.25 * settle
    if not cyc.hunts(model, 0.25 * settle):
        raise RailhuntInputError(f"no large cycle at {speed:g} m/s to bracket the edge with (the vehicle settles)")
    threshold = UPPER_FRACTION * float(np.max(np.abs(cyc.states[last][:, wheelsets])))

    def flow(x0, duration):
        r = VC.flow_run(model, speed, duration, settings, x0=x0, dt=dt)
        return r.t, r.states

    def upper(x0):
        t, x = flow(x0, classify_time)
        # a run that stops (a wheelset off its table) has left rest behind
        return bool(t[-1] < classify_time - 1e-9 or np.max(np.abs(x[:, wheelsets])) > threshold)

    rest = model.static_equilibrium(speed=float(speed))     # what an unperturbed run starts from
    scale = VC.state_scales(model, cyc.states[last])
    table = model.state_table()
    names, units = [row[0] for row in table], [row[1] for row in table]
    track = track_edge(flow, upper, rest, cyc.states[-1], t_advance=advance, rounds=rounds, tol=bracket_tol,
                       scale=scale, progress=progress, state_names=names, state_units=units)
    if track.status != "ok":
        return EdgeOrbit(float(speed), track, None, None, threshold, dt, "", "failed", track.message)
    tail = track.t >= track.t[-1] - TAIL
    section = VC.section_state(model, track.states[tail], settings.friction)
    sec = coordinate_section(model.n_state, model.index(section), 0.0, f"{section} = 0")
    try:
        x0, period = orbit_from_trajectory(track.t[tail], track.states[tail], sec)
    except RailhuntInputError as exc:
        return EdgeOrbit(float(speed), track, None, None, threshold, dt, section, "failed",
                         f"failed: the edge trajectory: {exc}")
    sh = VC.branch_shooting(model, settings, period=period, section=section, scale=scale, dt=dt, workers=workers)
    orbit = find_periodic_orbit(sh, x0, period, float(speed), tol=settings.tol, max_iter=25)
    if orbit.status != "ok":
        return EdgeOrbit(float(speed), track, orbit, sh, threshold, dt, section, "failed",
                         f"failed: Newton from the edge: {orbit.message}")
    n_out = int(np.sum(np.abs(orbit.multipliers) > 1.0 + sh.stability_tol))
    status, message = "ok", (f"ok: an orbit with period {orbit.period:.6g} s and {n_out} multiplier(s) outside the "
                             f"unit circle at {speed:g} m/s ({track.message})")
    if cyc.step_doubt:          # the map's step is the settling run's, whose accuracy is not shown
        status, message = "warning", "warning: " + message.removeprefix("ok: ") + f"; the map's step: {cyc.step_doubt}"
    return EdgeOrbit(float(speed), track, orbit, sh, threshold, dt, section, status, message)
