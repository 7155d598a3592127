"""Fill the on-disk caches once after installing, so that no later command waits for them.

The first run of a vehicle compiles its kernel and integrators (numba ``cache=True``: the compiled
code lands in ``__pycache__`` beside the sources, or in ``NUMBA_CACHE_DIR``) and rolls the Y25's
contact table (``RAILHUNT_CACHE``, default ``~/.cache/railhunt``); a command that finds them loads
them in a second. :func:`warm_up` makes those first runs: a few steps of the Y25 wagon with each
integration method of ``railhunt simulate``, and of a described vehicle (the same kernel, so it
only loads). The caches follow the sources: an edited kernel compiles again on its next run.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from railhunt.errors import reraise_interrupt

#: The runs of :func:`warm_up`: label → keywords of :func:`railhunt.studies.simulate.simulate_vehicle`
#: on the Y25. The automatic scheme (RK4, dry friction solved at the end of each step) is
#: ``railhunt simulate``'s default; rk4 on the whole right-hand side and dopri5 compile integrators
#: of their own.
Y25_RUNS = {"Y25 wagon, automatic step (the default)": dict(method="auto"),
            "Y25 wagon, rk4": dict(method="rk4", dt=5e-5),
            "Y25 wagon, dopri5": dict(method="dopri5", rtol=1e-6)}
#: Simulated time of each run [s]: a few output samples, enough to call every compiled function.
DURATION = 0.02


@dataclass
class WarmUpStep:
    label: str
    status: str
    message: str
    wall_s: float


@dataclass
class WarmUpResult:
    """The runs made (each with its status and wall time [s]); status "ok" when every run was."""

    steps: list = field(default_factory=list)
    status: str = "ok"
    message: str = ""


def warm_up(progress=None) -> WarmUpResult:
    """Run every kernel and integrator a command starts with once, so that their caches are filled.

    Parameters
    ----------
    progress : callable, optional
        ``progress(label)`` before each run.

    Returns
    -------
    WarmUpResult
        One step per run; a run that fails is recorded with its error and the others still run.
    """
    from railhunt.studies import vehicle_hunting as H
    from railhunt.studies.simulate import simulate_vehicle
    from railhunt.vehicle.description import load_description
    from railhunt.vehicle.model import VehicleModel
    from railhunt.vehicle.wagon import WagonModel

    wagon = []                          # built by the first run (rolling the contact table is timed there)

    def described():
        r = H.run(VehicleModel(load_description("wickens_wheelset")), 30.0, DURATION)
        return r.status, r.message

    def y25(kwargs):
        if not wagon:
            wagon.append(WagonModel())
        r = simulate_vehicle(wagon[0], 25.0, DURATION, **kwargs)
        # a "warning" (the step's accuracy not shown over a few samples) still filled the caches
        return ("ok" if r.success else r.status), r.message

    runs = [(label, (lambda kw=kw: y25(kw))) for label, kw in Y25_RUNS.items()]
    runs.append(("described vehicle (wickens_wheelset)", described))
    res = WarmUpResult()
    t_all = time.perf_counter()
    for label, run in runs:
        if progress is not None:
            progress(label)
        t0 = time.perf_counter()
        try:
            status, message = run()
        except Exception as exc:        # one failed run leaves the others' caches filled
            reraise_interrupt(exc)
            status, message = "failed", f"{type(exc).__name__}: {exc}"
        res.steps.append(WarmUpStep(label, status, message, time.perf_counter() - t0))
    failed = [s.label for s in res.steps if s.status != "ok"]
    res.status = "ok" if not failed else "partial"
    res.message = (f"{res.status}: {len(res.steps)} runs in {time.perf_counter() - t_all:.0f} s; the caches are filled"
                   + (f" except for: {', '.join(failed)}" if failed else ""))
    return res
