"""The branch of hunting cycles of any assembled vehicle by shooting and pseudo-arclength
continuation in the speed (issue 10), on :class:`~railhunt.vehicle.model.VehicleModel` by the names
of its states. The Y25 wagon's own study, with its dry friction, is
:mod:`railhunt.studies.wagon_continuation`.
"""
from __future__ import annotations

import json
import math

import numba
import numpy as np

from railhunt.dynamics.continuation import Branch, continue_periodic_orbits
from railhunt.dynamics.periodic import ShootingProblem, coordinate_section, find_periodic_orbit, orbit_from_trajectory
from railhunt.errors import RailhuntInputError
from railhunt.studies import vehicle_hunting as H
from railhunt.vehicle import kernel as K
from railhunt.vehicle.model import VehicleModel

#: Speed unit of the arclength [m/s] (as the wagon's: away from folds a step is mostly speed).
SPEED_SCALE = 0.05


@numba.njit(cache=True)
def split_start(t, x, args):
    """Set the split scheme's references from a state, independently of the previous run.

    The start reads the joint (pivot) loads of its *previous* evaluation (they are known only
    after the accelerations) to clip the load-dependent friction states; a second call sees the
    loads of this state, so that every run of the flow map starts the same way whatever ran
    before (the finite-difference columns of the monodromy matrix would otherwise differ by the
    history).
    """
    K.vehicle_friction_start(t, x, args)
    K.vehicle_friction_start(t, x, args)


def observables(model: VehicleModel, names=None):
    """(C, names, units): the reported lateral coordinates as y = C x."""
    names = names or H.leading_bodies(model)
    c = np.zeros((len(names), model.n_state))
    for j, n in enumerate(names):
        c[j, model.index(n)] = 1.0
    return c, list(names), ["m"] * len(names)


def vehicle_shooting(model: VehicleModel, *, period: float, section_state: str, scale, dt: float,
                     stability_tol: float = 0.01, fd: str = "central", workers: int = 1) -> ShootingProblem:
    """The shooting problem of a vehicle's hunting cycles, parameter the speed V [m/s].

    ``stability_tol``: multipliers within this of the unit circle count as neutral. Measured on the
    Cooperrider car: its frames' pitch modes are undamped (the primary dampers are zero) and come
    out of the finite-difference monodromy of the RK4 map at |μ| = 1.0009–1.0014 (angle ±2.77 rad
    at 90 m/s = 7.93 Hz × the period), which 1e-3 would call unstable.
    """
    n = model.n_state
    table = model.state_table()
    names = [r[0] for r in table]
    section = coordinate_section(n, names.index(section_state), 0.0, f"{section_state} = 0")
    split = model.p[K.G_NK] > 0 and model.friction
    fixed = [int(model.assembly.iw[i, K.IW_PITCH]) for i in range(model.n_wheelsets) if model.assembly.iw[i, K.IW_PITCH] >= 0]

    def args_of(v):
        return model.args([0.0], [float(v)])

    return ShootingProblem(K.vehicle_rhs, args_of, n, section, n_steps=int(math.ceil(period / dt)),
                           hook=K.vehicle_friction_hook if split else None,
                           start=split_start if split else K.vehicle_rate_start, check=K.vehicle_check,
                           fixed=fixed, scale=scale, parameter_scale=SPEED_SCALE, fd=fd, state_names=names,
                           state_units=[r[1] for r in table], workers=workers, parameter_name="speed",
                           parameter_unit="m/s", observables=observables(model), stability_tol=stability_tol)


def vehicle_branch(model: VehicleModel, *, from_speed: float, to_speed: float, settle: float = 10.0,
                   dt: float | None = None, ds: float = 10.0, ds_max: float = 40.0, ds_min: float = 0.05,
                   max_points: int = 80, tol: float = 1e-6, checkpoint=None, progress=None,
                   p_min: float | None = None, p_max: float | None = None, workers: int = 1) -> Branch:
    """The branch of hunting cycles from the large cycle settled at ``from_speed``, first towards
    ``to_speed``; it turns at folds and stops when the speed leaves [p_min, p_max] (default: the
    two speeds) or after ``max_points``.
    """
    for name, v in (("from_speed", from_speed), ("to_speed", to_speed)):
        if not (np.isfinite(v) and v > 0):
            raise RailhuntInputError(f"{name} must be a positive speed [m/s], got {v!r}")
    r = H.run(model, from_speed, settle, dt=dt)
    if r.status != "ok":
        raise RailhuntInputError(f"cannot start the branch at {from_speed:g} m/s: {r.message}")
    names = H.leading_bodies(model)
    amps = [r.amplitude(n) for n in names]
    top = names[int(np.argmax(amps))]
    if max(amps) < H.HUNTING_THRESHOLD:
        raise RailhuntInputError(f"no hunting cycle at {from_speed:g} m/s to start from (the vehicle settles)")
    section_state = f"{top}_rate"
    last = r.t >= r.t[-1] - 0.5 * settle
    sec = coordinate_section(model.n_state, model.index(section_state), 0.0)
    x0, period = orbit_from_trajectory(r.t[last], r.states[last], sec, direction=1)
    half = 0.5 * np.ptp(r.states[last], axis=0)
    scale = np.maximum(half, 1e-4)
    sh = vehicle_shooting(model, period=period, section_state=section_state, scale=scale, dt=r.dt, workers=workers)
    orbit = find_periodic_orbit(sh, x0, period, float(from_speed), tol=tol, max_iter=25)
    if orbit.status != "ok":
        return Branch(status="failed", message=f"failed: the start orbit at {from_speed:g} m/s did not converge: "
                                               f"{orbit.message}", parameter_name="speed", parameter_unit="m/s")
    signature = json.dumps({"vehicle": model.description.source, "from": from_speed, "to": to_speed, "tol": tol,
                            "dt": r.dt}, sort_keys=True)
    lo = p_min if p_min is not None else min(from_speed, to_speed)
    hi = p_max if p_max is not None else max(from_speed, to_speed)
    br = continue_periodic_orbits(sh, orbit, checkpoint=checkpoint, signature=signature,
                                  extra={"section": section_state, "dt": r.dt, "period0": period},
                                  direction=1 if to_speed > from_speed else -1, ds=ds, ds_max=ds_max, ds_min=ds_min,
                                  p_min=lo, p_max=hi, max_points=max_points, tol=tol, progress=progress)
    n = br.drop_isolated_crossings()       # as the wagon's branch: a crossing undone at the next point is noise
    if n:
        br.message += f"; {n} multiplier crossing(s) undone at the next point dropped as noise"
    return br
