"""Critical speeds of any assembled vehicle in one call: the linear critical speed, the nonlinear
one from every cycle met (:mod:`railhunt.studies.vehicle_hunting`), the onset of hunting of a 5 mm
start, the second saddle node and, where asked, the fold of the branch of cycles beside it
(:mod:`railhunt.studies.vehicle_continuation`). The command ``railhunt critical-speed`` (every
vehicle, the built-in Y25 included) and the vehicle report make this call, so that they agree.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from railhunt.dynamics.linear import LinearStabilityResult
from railhunt.solver.threads import default_threads
from railhunt.studies.vehicle_hunting import (DEFAULT_DT, NonlinearCriticalSpeed, linear_stability,
                                              nonlinear_critical_speed)
from railhunt.vehicle.model import VehicleModel


#: The continuation's fold and the end of the lowest sustained cycle agree when they differ by at
#: most half the end bracket plus this [m/s]: the simulation cannot see a cycle that lingers, nor
#: an unstable stretch of the branch next to its fold. Measured on the Cooperrider car: its lowest
#: fold 52.01 m/s (continuation from the Hopf point), the simulation's end 52.11–52.19 m/s.
FOLD_TOL = 0.5

#: Bisection tolerance of the nonlinear critical speed's end bracket [m/s], and with ``quick``: the
#: bracket is at most this wide, so the speed is given to ± half of it. The grid's fine step (5 m/s /
#: vehicle_hunting.REFINE = 1.25 m/s) halved four times is 0.078 m/s (± 0.039), three times 0.156.
NONLINEAR_TOL = 0.08
NONLINEAR_TOL_QUICK = 0.25

#: The stages of :func:`critical_speeds`, in order (its ``stage`` callback and ``stage_wall_s``);
#: "continuation" only with ``continuation``, "onset" and "second saddle node" only where asked.
CRITICAL_SPEED_STAGES = ("linear stability", "nonlinear critical speed", "continuation", "onset",
                         "second saddle node")

#: The keys of the onset's, the second saddle node's and the continuation's results in
#: :meth:`VehicleCriticalSpeeds.summary`, present (None, status "not computed") where the study did
#: not run, so that every vehicle's critical_speed.json has the same keys.
ONSET_KEYS = ("hunting_onset_m_s", "hunting_onset_uncertainty_m_s", "hunting_onset_bracket_m_s",
              "hunting_onset_start", "hunting_onset_runs")
UPPER_KEYS = ("saddle_node_upper_m_s", "saddle_node_upper_uncertainty_m_s", "saddle_node_upper_jump_m_s",
              "saddle_node_upper_runs", "saddle_node_upper_simulated_s")


@dataclass
class VehicleCriticalSpeeds:
    """Linear and nonlinear critical speeds of a vehicle, and the continuation's fold beside them."""

    vehicle: str
    linear: LinearStabilityResult
    nonlinear: NonlinearCriticalSpeed
    linear_mode_body: str | None = None
    fold: object = None             # vehicle_continuation.FoldCheck, or None (not computed)
    onset: object = None            # vehicle_onset.HuntingOnset, or None (not computed)
    upper: object = None            # vehicle_saddle.SecondSaddleNode, or None (not computed)
    start_speed: float = math.nan
    status: str = "ok"
    message: str = ""
    wall_s: float = 0.0
    stage_wall_s: dict = field(default_factory=dict)     # stage → wall time [s]
    not_computed: dict = field(default_factory=dict)     # stage → why it did not run
    concurrent: list = field(default_factory=list)       # stages run in a thread beside the others

    def run_counts(self) -> dict:
        """The simulation runs of every stage that ran: {stage: (runs, simulated time [s])}, the
        nonlinear critical speed first; the continuation's shooting runs (one period each) are not
        among them."""
        out = {"nonlinear critical speed": (int(self.nonlinear.n_runs), float(self.nonlinear.simulated_s))}
        if self.onset is not None:
            out["onset"] = (len(self.onset.trials), float(sum(tr.duration for tr in self.onset.trials)))
        if self.upper is not None:
            out["second saddle node"] = (int(self.upper.n_runs), float(self.upper.simulated_s))
        return out

    def summary(self) -> dict:
        """The numbers of ``critical_speed.json``, the same keys for every vehicle."""
        def num(v):
            return float(v) if v is not None and np.isfinite(v) else None

        nl, lin, fold = self.nonlinear, self.linear, self.fold
        counts = self.run_counts()
        out = {
            "vehicle": self.vehicle,
            "status": self.status,
            "message": self.message,
            "linear_critical_speed_m_s": num(lin.critical_speed),
            "linear_critical_frequency_hz": num(lin.frequency_hz),
            "linear_critical_mode_body": self.linear_mode_body,
            "linear_mode": lin.dominant_state,          # the state dominating the mode
            "linear_frequency_hz": num(lin.frequency_hz),  # the name before linear_critical_frequency_hz
            "linear_status": lin.status,
            "nonlinear_critical_speed_m_s": num(nl.critical_speed),
            "nonlinear_critical_speed_uncertainty_m_s": num(nl.uncertainty),
            "nonlinear_bracket_m_s": [num(v) for v in nl.bracket],
            "nonlinear_bodies": list(nl.bodies),
            "nonlinear_status": nl.status,
            "nonlinear_message": nl.message,
            "nonlinear_checks": list(nl.checks),
            "hunting_frequency_hz": num(nl.frequency_hz),
            "started_at_m_s": num(self.start_speed),
            "branches": [{"index": b.index, "origin": b.origin, "bodies": list(b.bodies), "end": b.end,
                          "no_cycle_m_s": num(b.bracket[0]), "cycle_m_s": num(b.bracket[1]),
                          "joins": b.joins, "frequency_hz": num(b.lowest.frequency) if b.lowest else None,
                          "runs": len(b.trials)} for b in nl.branches],
            "settings": dict(nl.settings),
            "runs": nl.n_runs,                  # the nonlinear critical speed's
            "simulated_s": nl.simulated_s,
            "runs_total": sum(n for n, _ in counts.values()),     # every stage's
            "simulated_total_s": sum(t for _, t in counts.values()),
            "runs_by_stage": {k: {"runs": n, "simulated_s": t} for k, (n, t) in counts.items()},
            "wall_s": self.wall_s,
            "stage_wall_s": dict(self.stage_wall_s),
            "concurrent_stages": list(self.concurrent),
        }
        not_run = self.not_computed
        if self.onset is not None:
            out.update(self.onset.summary())
        else:
            out.update({k: None for k in ONSET_KEYS}, hunting_onset_status="not computed",
                       hunting_onset_message=not_run.get("onset", "not computed"))
        if self.upper is not None:
            out.update(self.upper.summary())
        else:
            out.update({k: None for k in UPPER_KEYS}, saddle_node_upper_status="not computed",
                       saddle_node_upper_message=not_run.get("second saddle node", "not computed"))
        if fold is not None:
            out.update(continuation_fold_m_s=num(fold.fold_speed), continuation_status=fold.status,
                       continuation_message=fold.message, continuation_tolerance_m_s=FOLD_TOL)
        else:
            out.update(continuation_fold_m_s=None, continuation_status="not computed",
                       continuation_message=not_run.get("continuation", "not computed"),
                       continuation_tolerance_m_s=FOLD_TOL)
        return out

    def to_xarray(self):
        ds = self.nonlinear.to_xarray()
        s = self.summary()
        ds.attrs.update({k: ("" if v is None else v) for k, v in s.items()
                         if isinstance(v, (str, int, float)) or v is None})
        return ds


def _second_saddle(model, lin, quick, dt, say, start=None):
    """(the second saddle node, its wall time [s]) of :func:`critical_speeds` (from the small cycle
    ``start``, :func:`railhunt.studies.vehicle_saddle.small_cycle_start`, if given)."""
    from railhunt.studies.vehicle_saddle import second_saddle_node

    t0 = time.perf_counter()
    r = second_saddle_node(model, float(lin.critical_speed), escape_duration=60.0 if quick else 120.0,
                           tol=0.25 if quick else 0.1, dt=dt, start=start, progress=say)
    return r, time.perf_counter() - t0


def critical_speeds(model: VehicleModel, *, v_range=(10.0, 250.0), quick: bool = False, continuation: bool = False,
                    onset: bool = True, second_saddle: bool = True, duration: float = 10.0,
                    dt: float | None = DEFAULT_DT, tol: float | None = None,
                    progress=None, stage=None, threads: int | None = None) -> VehicleCriticalSpeeds:
    """The linear critical speed (:func:`linear_stability`), the nonlinear one
    (:func:`nonlinear_critical_speed` from 1.05 × the linear one, or the top of ``v_range``, down
    to its bottom; its end bracket bisected to ``tol`` [m/s], default :data:`NONLINEAR_TOL`,
    :data:`NONLINEAR_TOL_QUICK` with ``quick``), and, with ``continuation``, the fold of the branch
    of cycles followed down from the lowest cycle found
    (:func:`railhunt.studies.vehicle_continuation.fold_below_cycle`); with ``onset``, the onset of
    hunting of the vehicle started 5 mm off centre
    (:func:`railhunt.studies.vehicle_onset.hunting_onset` from the bottom of the nonlinear critical
    speed's bracket up to the linear critical speed or the lowest sustained cycle, whichever is
    higher; 2 m/s scan and 0.1 m/s bisection, 4 m/s and 0.25 m/s with ``quick``); with
    ``second_saddle``, where the small cycle ends and the vehicle jumps to its flange
    (:func:`railhunt.studies.vehicle_saddle.second_saddle_node`; escape runs of 120 s, 60 s with
    ``quick``) of the small cycle born at the linear critical speed; where that gives no jump
    ("none") and the onset's start hunts on a small cycle below the flange
    (:func:`~railhunt.studies.vehicle_saddle.small_cycle_start`), that cycle's.

    status "warning" where the result contradicts itself (:func:`result_checks`) or the fold and
    the nonlinear critical speed differ by more than half its bracket plus :data:`FOLD_TOL`.
    ``dt`` [s] fixes the step of every run (default automatic, :func:`run`); ``progress(label)`` is
    called with what is running; ``stage(name, k, n)`` as each of the n stages asked for begins
    (k from 0; names from :data:`CRITICAL_SPEED_STAGES`). ``threads`` (default 2 where the machine
    has two cores): with 2, the second saddle node runs beside the nonlinear critical speed and the
    onset, on a copy of the model (:meth:`~railhunt.vehicle.model.VehicleModel.thread_copy`; the
    same runs, so the same answer as with 1); its wall time is its own, and ``concurrent`` names it.
    """
    import threading

    cancel = threading.Event()
    try:
        return _critical_speeds(model, v_range=v_range, quick=quick, continuation=continuation, onset=onset,
                                second_saddle=second_saddle, duration=duration, dt=dt, tol=tol, progress=progress,
                                stage=stage, threads=threads, cancel=cancel)
    finally:
        cancel.set()       # a stage that raised (Ctrl-C) stops the thread at its next run, not at exit


class _Cancelled(Exception):
    """The thread's stage is stopped: the stages beside it raised."""


def _critical_speeds(model, *, v_range, quick, continuation, onset, second_saddle, duration, dt, tol, progress,
                     stage, threads, cancel):
    t0 = time.perf_counter()
    say = progress or (lambda s: None)
    tol = (NONLINEAR_TOL_QUICK if quick else NONLINEAR_TOL) if tol is None else float(tol)
    planned = [name for name in CRITICAL_SPEED_STAGES
               if {"continuation": continuation, "onset": onset, "second saddle node": second_saddle}.get(name, True)]
    stages, not_run = {}, {}
    clock = {"t": t0}

    def begin(name):
        if stage is not None:
            stage(name, planned.index(name), len(planned))

    def done(name):
        now = time.perf_counter()
        stages[name] = now - clock["t"]
        clock["t"] = now

    lo, hi = v_range
    begin("linear stability")
    say("eigenvalues")
    lin = linear_stability(model, lo, hi, n_grid=25 if quick else 49)
    done("linear stability")
    v0 = 1.05 * lin.critical_speed if np.isfinite(lin.critical_speed) else hi
    counter = {"n": 0}

    def each(v, tr):
        counter["n"] += 1
        say(f"nonlinear critical speed: run {counter['n']}, {v:.2f} m/s, {tr.verdict}")

    # the second saddle node needs only the linear critical speed: with a core to spare it runs in
    # a thread of its own on a copy of the model (its own scratch; the integrator releases the GIL)
    saddle = None
    if second_saddle and np.isfinite(lin.critical_speed) and default_threads(threads) > 1:
        import concurrent.futures

        def thread_say(label):
            if cancel.is_set():
                raise _Cancelled
            say(label)

        pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)
        saddle = pool.submit(_second_saddle, model.thread_copy(), lin, quick, dt, thread_say)
        pool.shutdown(wait=False)
    begin("nonlinear critical speed")
    nl = nonlinear_critical_speed(model, v0, lo, step=5.0, tol=tol, duration=duration, dt=dt,
                                  linear_speed=lin.critical_speed, progress=each)
    done("nonlinear critical speed")
    res = VehicleCriticalSpeeds(model.name, lin, nl, linear_mode_body=lin.dominant_body or None, start_speed=v0)
    res.stage_wall_s, res.not_computed = stages, not_run
    notes = []
    if lin.status not in ("ok", "stable"):
        notes.append(f"linear stability: {lin.message}")
    found = nl.lowest is not None and np.isfinite(nl.critical_speed)
    if not continuation:
        not_run["continuation"] = "not asked for (critical-speed --continuation)"
    elif not found:
        not_run["continuation"] = "no lowest cycle to start the branch from"
        begin("continuation")
        done("continuation")
    else:
        from railhunt.studies.vehicle_continuation import fold_below_cycle

        begin("continuation")
        say("continuation from the lowest cycle")
        b = nl.branches[nl.lowest]
        res.fold = fold_below_cycle(model, b, below=max(lo, b.bracket[0] - 5.0),
                                    progress=lambda d: say(f"continuation: {d['parameter']:.2f} m/s, "
                                                           f"{d['points']} orbits"))
        done("continuation")
        f = res.fold.fold_speed
        if np.isfinite(f) and abs(f - nl.critical_speed) > nl.uncertainty + FOLD_TOL:
            notes.append(f"the continuation's fold {f:.2f} m/s and the nonlinear critical speed "
                         f"{nl.critical_speed:.2f} ± {nl.uncertainty:.2f} m/s differ by more than "
                         f"{FOLD_TOL:g} m/s beyond the bracket")
    if not onset:
        not_run["onset"] = "not asked for"
    elif not (np.isfinite(nl.critical_speed) and np.isfinite(nl.bracket[0])):
        not_run["onset"] = "no nonlinear critical speed to search from"
        begin("onset")
        done("onset")
    else:
        from railhunt.studies.vehicle_onset import hunting_onset

        begin("onset")
        # from the highest speed without a cycle (nothing hunts below it) to where the centred motion
        # is unstable or, if higher, the lowest sustained cycle (a start hunts there, if at all)
        v_top = max(lin.critical_speed if np.isfinite(lin.critical_speed) else -np.inf, nl.bracket[1])
        res.onset = hunting_onset(model, float(nl.bracket[0]), float(v_top), step=4.0 if quick else 2.0,
                                  tol=0.25 if quick else 0.1, dt=dt,
                                  progress=lambda v, tr: say(f"onset of hunting: {v:.2f} m/s, {tr.verdict}"))
        done("onset")
        if res.onset.status != "ok":
            notes.append(f"onset of hunting: {res.onset.message}")
    if not second_saddle:
        not_run["second saddle node"] = "not asked for"
    elif not np.isfinite(lin.critical_speed):
        not_run["second saddle node"] = "no linear critical speed in the range searched"
        begin("second saddle node")
        done("second saddle node")
    else:
        from railhunt.studies.vehicle_saddle import small_cycle_start

        begin("second saddle node")
        if saddle is None:
            res.upper, _ = _second_saddle(model, lin, quick, dt, say)
            done("second saddle node")
        else:       # its own time, from when it began beside the other stages
            res.upper, stages["second saddle node"] = saddle.result()
            clock["t"] = time.perf_counter()
            res.concurrent = ["second saddle node"]
        start = small_cycle_start(model, res.onset) if res.upper.status == "none" else None
        if start is not None:
            # no jump of the cycle born at the Hopf point, but the onset's start hunts on a small cycle
            # below the flange (the seed's picture, §4.1): that cycle is walked up to its jump
            hopf = res.upper
            res.upper, wall = _second_saddle(model, lin, quick, dt, say, start)
            res.upper.message += f" (the cycle born at the linear critical speed: {hopf.message})"
            res.upper.n_runs += hopf.n_runs             # both searches' runs were made
            res.upper.simulated_s += hopf.simulated_s
            stages["second saddle node"] += wall
            clock["t"] = time.perf_counter()
        if res.upper.status not in ("ok", "none"):
            notes.append(f"second saddle node: {res.upper.message}")
    bad = nl.status != "ok" or notes
    res.status = "failed" if nl.status == "failed" else ("warning" if bad else "ok")
    fold_text = ""
    if res.fold is not None:
        fold_text = (f"; continuation fold {res.fold.fold_speed:.2f} m/s" if np.isfinite(res.fold.fold_speed)
                     else f"; continuation: {res.fold.message}")
    nonlinear = (f"nonlinear {nl.critical_speed:.2f} ± {nl.uncertainty:.2f} m/s ({nl.bracket[0]:.2f}–"
                 f"{nl.bracket[1]:.2f}, {'+'.join(nl.bodies)})" if np.isfinite(nl.critical_speed)
                 else "no nonlinear critical speed")
    onset_text = ""
    if res.onset is not None and np.isfinite(res.onset.speed):
        onset_text = f", onset of hunting from 5 mm {res.onset.speed:.2f} ± {res.onset.uncertainty:.2f} m/s"
    if res.upper is not None and np.isfinite(res.upper.speed) and res.upper.status == "ok":
        onset_text += f", second saddle node {res.upper.speed:.2f} ± {res.upper.uncertainty:.2f} m/s"
    res.message = f"{res.status}: linear {lin.critical_speed:.2f} m/s, {nonlinear}{onset_text}{fold_text}"
    for part in (nl.checks if nl.status == "warning" else [] if nl.status == "ok" else [nl.message]) + notes:
        res.message += f". {part}"
    res.wall_s = time.perf_counter() - t0
    return res
