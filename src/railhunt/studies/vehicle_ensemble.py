"""Runs of one described vehicle as one ensemble (:func:`railhunt.solver.ensemble.integrate_ensemble`).

:func:`member_args` gives every member its own copies of the arrays the kernel writes (the
global reals with the friction mode switch, the auxiliary outputs, the work array and the split
scheme's references) and shares the read-only ones (contact tables, mass matrix, layout).
:func:`segments` is the ensemble form of one RK4 run per member of
:func:`railhunt.studies.vehicle_hunting.run` (dry friction by the split scheme where the vehicle
has it): each member's result is bit-identical to the run made alone.

:func:`run_key` is a run's key in the run cache (:mod:`railhunt.solver.run_cache`): the content
of the vehicle as its kernel sees it (every array of the assembly, the global reals without the
friction mode switch the integrators set), not its file name or description's name, and the
speed, start, start time, step, save interval and scheme. Both :func:`segments` and
``vehicle_hunting._segment`` look runs up there first.
"""
from __future__ import annotations

import numpy as np

from railhunt.solver import run_cache as RC
from railhunt.solver.ensemble import EnsembleResult, integrate_ensemble
from railhunt.vehicle import kernel as K
from railhunt.vehicle.model import WRITTEN_ARGS, VehicleModel


def member_args(model: VehicleModel, speed_t, speed_v) -> tuple:
    """The kernel's ``args`` for one ensemble member at a speed profile (knots [s], [m/s]), with
    its own copies of the arrays the kernel writes."""
    a = list(model.args(speed_t, speed_v))
    for i in WRITTEN_ARGS:
        a[i] = a[i].copy()
    return tuple(a)


def run_key(model: VehicleModel, speed: float, x0, t0: float, dt: float, save_every: int) -> str:
    """The run cache's key of a constant-speed RK4 run of ``model`` (module docstring)."""
    return RC.run_key({"kind": "vehicle constant-speed rk4", "vehicle": model.digest(),
                       "speed": float(speed), "x0": np.asarray(x0, dtype=float), "t0": float(t0), "dt": float(dt),
                       "save_every": int(save_every), "split_scheme": split_scheme(model),
                       "check": "vehicle_check"})


def split_scheme(model: VehicleModel) -> bool:
    """The vehicle's dry friction is solved by the split scheme (as :func:`vehicle_hunting.run` does)."""
    return bool(model.p[K.G_NK] > 0 and model.friction)


def segments(model: VehicleModel, speeds, x0s, t0s, t1s, dts, output_interval: float, *, backend: str = "prange",
             n_threads=None, stop_reasons=None):
    """RK4 runs of ``model``, member i at constant ``speeds[i]`` [m/s] from ``x0s[i]`` at ``t0s[i]`` to
    ``t1s[i]`` [s] with step ``dts[i]`` [s], saving every ``output_interval`` [s]: one
    :class:`railhunt.solver.ensemble.EnsembleResult` whose members equal
    ``vehicle_hunting._segment`` of each alone."""
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    n = speeds.size
    x0s = np.array(x0s, dtype=float).reshape(n, -1)
    t0s = np.broadcast_to(np.asarray(t0s, dtype=float), (n,))
    t1s = np.broadcast_to(np.asarray(t1s, dtype=float), (n,))
    dts = np.broadcast_to(np.asarray(dts, dtype=float), (n,))
    saves = np.array([max(1, int(round(output_interval / h))) for h in dts], dtype=np.int64)
    members, keys = [None] * n, [None] * n
    if RC.enabled():
        for i in range(n):
            keys[i] = run_key(model, speeds[i], x0s[i], t0s[i], dts[i], saves[i])
            members[i] = RC.lookup(keys[i], float(t0s[i]), float(t1s[i]), float(dts[i]), int(saves[i]), stop_reasons)
    todo = [i for i in range(n) if members[i] is None]
    if not todo:
        return EnsembleResult(members=members, backend=backend, n_threads=0, wall_s=0.0)
    ens = _integrate(model, speeds[todo], x0s[todo], t0s[todo], t1s[todo], dts[todo], saves[todo], backend,
                     n_threads, stop_reasons)
    for i, r in zip(todo, ens.members):
        members[i] = r
        if keys[i] is not None:
            RC.store(keys[i], r, float(t0s[i]), float(t1s[i]), float(dts[i]), int(saves[i]))
    return EnsembleResult(members=members, backend=ens.backend, n_threads=ens.n_threads, wall_s=ens.wall_s)


def _integrate(model, speeds, x0s, t0s, t1s, dts, saves, backend, n_threads, stop_reasons):
    args_list = [member_args(model, [0.0], [v]) for v in speeds]
    hook = None
    for i, a in enumerate(args_list):
        if split_scheme(model):
            K.vehicle_friction_start(float(t0s[i]), x0s[i], a)
        else:
            a[0][K.P_FRICTION_MODE] = K.FRICTION_RATE
    if split_scheme(model):
        hook = K.vehicle_friction_hook
    return integrate_ensemble(K.vehicle_rhs, x0s, (t0s, t1s), args_list, method="rk4", dt=dts, save_every=saves,
                              hook=hook, check=K.vehicle_check, backend=backend, n_threads=n_threads,
                              stop_reasons=stop_reasons)
