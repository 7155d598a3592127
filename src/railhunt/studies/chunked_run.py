"""One constant-speed run of any assembled vehicle, integrated in chunks of simulated time: the
engine of :func:`railhunt.studies.simulate.simulate_vehicle` (``railhunt simulate`` and every run of
``railhunt sweep``, for the Y25 as for any description).

Between chunks the run calls its progress callback and writes its checkpoint, so that a run
interrupted by Ctrl-C resumes from where it was (:func:`run_in_chunks`, ``checkpoint`` and
``resume``). The integration schemes (:data:`METHODS`):

* ``"auto"`` (the default): fixed-step RK4, the dry-friction states (if the vehicle has any)
  solved implicitly at the end of every step (the split scheme, docs/equations.md §N2). The
  step is given, or automatic: sized at the stiffest of rest, the start and both flanges and
  checked by step doubling from the run's own start (:func:`railhunt.studies.vehicle_hunting.choose_step`,
  :mod:`railhunt.studies.step`); a step whose accuracy the check does not show says so in the
  run's message.
* ``"rk4_split"``: the same (the name of the Y25's former option).
* ``"rk4"``: fixed-step RK4 on the whole right-hand side, dry friction by its rate law (seed
  eq. (6)). With dry friction that law is stiff: the step must be given (the seed's is 5e-5 s).
* ``"dopri5"``: adaptive Dormand–Prince 5(4) with error control (``rtol``, ``atol``).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railhunt.errors import RailhuntInputError
from railhunt.fileio import atomic_path
from railhunt.solver import integrate
from railhunt.solver import run_cache as RC
from railhunt.studies import step as S
from railhunt.vehicle import kernel as K

#: Integration schemes of :func:`run_in_chunks` (module docstring).
METHODS = ("auto", "rk4_split", "rk4", "dopri5")
#: Default tolerances of "dopri5" [-], [state units].
RTOL, ATOL = 1e-6, 1e-9
#: The automatic step is checked again on the last :data:`END_WINDOW` seconds of the run (the
#: settled motion, a flange cycle's impacts, which the check at the start may not meet) [s].
END_WINDOW = 0.5
#: Agreement asked there of h and h/2 of the largest |ΣY| (2 m sliding mean, EN 14363) of every
#: wheelset, relative to at least :data:`FORCE_FLOOR` of the mean wheel load [-]. Measured on the
#: Y25 at 30 m/s on its flange cycle (25 s from 5 mm): at the step the start's check accepts
#: (0.5 ms) the largest ΣY_2m of the last 5 s is 27.8 kN against 21.9 kN at 5e-5 s, while every
#: body's excursion is within 0.7 %; 22.0 kN at 0.25 ms, 21.1 kN at 1e-4 s. The end check finds
#: 0.5 ms and 0.25 ms 33.6 % apart, 0.25 ms and 0.125 ms 2.5 %. The flange impacts make the
#: motion sensitive: the fine steps themselves scatter by about 4 % (1e-4 against 5e-5 s), so the
#: tolerance is above that and far below the error of the refused step.
FORCE_TOLERANCE = 0.05
#: Forces are compared relative to at least this fraction of the static wheel load [-].
FORCE_FLOOR = 0.1
#: Halvings the end check may make [-] (each one runs the whole run again).
END_HALVINGS = 2


def has_dry_friction(model) -> bool:
    """The vehicle has dry-friction states (Kolsch elements) and they are switched on."""
    return bool(model.p[K.G_NK] > 0 and model.friction)


def scheme(model, method: str) -> str:
    """What ``method`` integrates on this vehicle: "rk4_split" (RK4, dry friction implicit at the
    end of each step), "rk4" (RK4 on everything) or "dopri5"."""
    if method not in METHODS:
        raise RailhuntInputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if method in ("auto", "rk4_split"):
        return "rk4_split" if has_dry_friction(model) else "rk4"
    return method


@dataclass
class ChunkedRun:
    """The states of a run and how it went (:func:`run_in_chunks`).

    ``status`` is "ok", or the integrator's ("stopped", "nonfinite", ...) with ``status_code``
    (positive: the kernel's stop code) and ``t_stop`` [s]; ``step`` the
    :class:`~railhunt.studies.step.StepChoice` of a fixed-step scheme (None for "dopri5");
    ``resumed_from`` the simulated time [s] taken over from a checkpoint; ``wall_s`` the wall
    time of what this call computed [s]."""

    t: np.ndarray
    x: np.ndarray
    method: str
    status: str
    message: str
    status_code: int
    t_stop: float
    step: S.StepChoice | None
    options: dict
    n_steps: int
    n_rhs: int
    wall_s: float
    resumed_from: float = 0.0
    ended: str = ""
    extra: dict = field(default_factory=dict)


def _choice_from_dict(d: dict) -> S.StepChoice:
    return S.StepChoice(dt=d["dt_s"], rule=d["rule"], limit=d["limit_s"], rho=d["rho_per_s"],
                        stiffest=d["stiffest_state"], checked=d["checked"], difference=d["difference"],
                        tolerance=d["tolerance"], window=d["window_s"], tried=[tuple(p) for p in d["tried"]],
                        why=d.get("why", ""), until=math.nan if d.get("until_s") is None else d["until_s"])


def _fixed_segment(model, args, x, t0: float, t1: float, h: float, output_interval: float, split: bool,
                   stop_reasons):
    """RK4 from ``x`` at ``t0`` to ``t1`` [s] at step ``h``, saving every ``output_interval``."""
    extra = {}
    # the kernel's scratch (references, work arrays) as a fresh model has it: a segment then depends
    # on its start state only, so that a run resumed from a checkpoint repeats the uninterrupted one
    model.reset_scratch()
    if split:
        K.vehicle_friction_start(t0, x, args)
        extra["hook"] = K.vehicle_friction_hook
    else:
        model.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
    return integrate(K.vehicle_rhs, x, (t0, t1), method="rk4", dt=h, save_every=max(1, int(round(output_interval / h))),
                     check=K.vehicle_check, args=args, stop_reasons=stop_reasons, **extra)


def track_shifting_peaks(model, args, speed: float, t, x) -> tuple[np.ndarray, float]:
    """Largest |ΣY| of every wheelset over the samples (2 m sliding mean, EN 14363) [N], and the
    mean vertical wheel force there [N]."""
    from railhunt.studies import safety
    from railhunt.studies.outputs import from_model
    from railhunt.vehicle import layout as L

    aux = np.empty((t.size, len(model.assembly.aux_names)))
    model.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
    K.auxiliary_history(t, np.ascontiguousarray(x), args, aux)
    lay = from_model(model)
    y = aux[:, lay.wheel_aux[:, L.WHEEL_AUX.index("lateral_force")]]
    q = aux[:, lay.wheel_aux[:, L.WHEEL_AUX.index("vertical_force")]]
    sy = safety.sliding_mean_over_distance(t, np.full(t.size, speed), safety.axle_sum(y), safety.SLIDING_LENGTH)
    return np.nanmax(np.abs(sy), axis=0), float(np.mean(q))


def end_check(model, args, speed: float, x, h: float, output_interval: float, split: bool, stop_reasons,
              window: float = END_WINDOW, t0: float = 0.0) -> dict:
    """Step doubling on the settled motion: ``window`` seconds from ``x`` (the state that far
    before the end of the run) at ``h`` and ``h``/2. Compared: the largest lateral excursion of
    every body (:func:`railhunt.studies.step.excursion_difference`, tolerance
    :data:`~railhunt.studies.step.CHECK_TOLERANCE`) and the largest |ΣY| of every wheelset (2 m
    mean, :data:`FORCE_TOLERANCE`). ``t0`` [s] is the time of ``x`` in the run: on a track that
    varies along its length (irregularities, transitions) the check runs over the same stretch.
    Returns ``difference`` (excursions), ``force_difference`` and ``passed``."""
    from railhunt.studies import vehicle_hunting as H

    lat = H.lateral_indices(model)
    runs = [_fixed_segment(model, args, x, t0, t0 + window, hh, output_interval, split, stop_reasons)
            for hh in (h, 0.5 * h)]
    if any(r.status != "ok" for r in runs) or runs[0].t.size != runs[1].t.size:
        return {"h_s": h, "difference": math.inf, "force_difference": math.inf, "passed": False}
    d = S.excursion_difference(runs[0].x[:, lat], runs[1].x[:, lat])
    (fa, q), (fb, _) = (track_shifting_peaks(model, args, speed, r.t, r.x) for r in runs)
    df = float(np.max(np.abs(fa - fb) / np.maximum(np.abs(fb), FORCE_FLOOR * abs(q)))) if fa.size else 0.0
    return {"h_s": h, "difference": float(d), "force_difference": df,
            "passed": bool(d <= S.CHECK_TOLERANCE and df <= FORCE_TOLERANCE)}


def _end_note(checks: list, window: float) -> str:
    last = checks[-1]
    words = (f"on the last {window:g} s, dt and dt/2 agree within {100 * last['difference']:.2f} % in the excursions "
             f"and {100 * last['force_difference']:.2f} % in the largest |ΣY| 2 m (tolerances "
             f"{100 * S.CHECK_TOLERANCE:g} %, {100 * FORCE_TOLERANCE:g} %)")
    if len(checks) > 1:
        words = (", ".join(f"{1e3 * c['h_s']:.4g} ms refused ({100 * c['force_difference']:.2f} % in |ΣY|, "
                           f"{100 * c['difference']:.2f} % in the excursions)" for c in checks[:-1])
                 + f"; then {words}")
    return words


def _divides(interval: float, dt: float) -> bool:
    ratio = interval / dt
    return abs(ratio - round(ratio)) <= 1e-6 * ratio


def run_in_chunks(model, speed: float, duration: float, x0, *, method: str = "auto", dt: float | None = None,
                  rtol: float | None = None, atol: float | None = None, output_interval: float = 5e-3,
                  chunk: float = 1.0, progress=None, checkpoint=None, resume: str = "auto",
                  check_step: bool = True, stop_reasons=None, size_at_start: bool = True) -> ChunkedRun:
    """Integrate ``model`` at constant ``speed`` [m/s] from ``x0`` over ``duration`` [s].

    Parameters
    ----------
    method : {"auto", "rk4_split", "rk4", "dopri5"}
        The scheme (module docstring).
    dt : float, optional
        Fixed step [s], a whole fraction of ``output_interval``; default automatic (sized and
        checked). Refused above RK4's stability limit at the static equilibrium when ``check_step``.
    rtol, atol : float, optional
        Tolerances of "dopri5" [-], [state units] (default :data:`RTOL`, :data:`ATOL`).
    output_interval : float
        Spacing of the saved samples [s].
    chunk : float
        Simulated time between progress calls and checkpoints [s].
    progress : callable, optional
        ``progress(t_done, duration)`` after every chunk.
    checkpoint : path, optional
        Written after every chunk (atomically); a run with the same vehicle, start and options
        resumes from it (the automatic step's choice is kept in it, not checked again).
    resume : {"auto", "require"}
        "require": a missing or non-matching checkpoint is an input error, raised before anything
        is integrated.
    size_at_start : bool
        The automatic step is sized also at ``x0`` (the perturbed start); False for a start on a
        cycle, which is only checked from.
    """
    from railhunt.studies import vehicle_hunting as H

    if resume not in ("auto", "require"):
        raise RailhuntInputError(f"resume must be 'auto' or 'require', not {resume!r}")
    if resume == "require" and not checkpoint:
        raise RailhuntInputError("resume='require' needs a checkpoint file")
    kind = scheme(model, method)
    split = kind == "rk4_split"
    if kind == "dopri5":
        if dt is not None:
            raise RailhuntInputError("a fixed step dt does not apply to the adaptive method dopri5; give rtol")
        rtol = RTOL if rtol is None else float(rtol)
        atol = ATOL if atol is None else float(atol)
        for name, v in (("rtol", rtol), ("atol", atol)):
            if not (math.isfinite(v) and v > 0):
                raise RailhuntInputError(f"{name} must be finite and > 0, got {v:g}")
    elif rtol is not None:
        raise RailhuntInputError(f"rtol applies to the adaptive method dopri5, not to {method}; give dt")
    elif dt is None and kind == "rk4" and has_dry_friction(model):
        raise RailhuntInputError(f"{model.name} has dry friction: method rk4 integrates its rate law explicitly and "
                                 "needs a given step dt (the paper's 5e-5 s), or leave the method automatic")
    args = model.args([0.0], [speed])
    x0 = np.asarray(x0, dtype=float)
    if dt is not None:
        dt = H.positive_step(dt)
        if check_step:
            static = model.static_equilibrium(speed=speed)
            rho = S.spectral_radius(model, static, speed, friction=not split)
            from railhunt.solver import rk4_stable_step

            if dt > rk4_stable_step(rho):
                raise RailhuntInputError(
                    f"time step dt = {dt:g} s is too large to be stable: the stiffest mode at {speed:g} m/s has "
                    f"|λ| = {rho:.4g} 1/s, RK4 needs dt <= {rk4_stable_step(rho):.3g} s")
        if dt > output_interval * (1 + 1e-9) or not _divides(output_interval, dt):
            raise RailhuntInputError(f"the output interval {output_interval:g} s (output rate {1 / output_interval:g} Hz) "
                                     f"is not a whole number of time steps dt = {dt:g} s")
    options = ({"rtol": rtol, "atol": atol} if kind == "dopri5" else {"dt": "auto" if dt is None else float(dt)})
    signature = RC.run_key({"kind": "railhunt simulate checkpoint", "vehicle": model.digest(),
                            "speed": float(speed), "duration": float(duration), "x0": x0, "method": kind,
                            "options": json.dumps(options, sort_keys=True), "output_interval": float(output_interval),
                            "chunk": float(chunk)})
    ckpt = Path(checkpoint) if checkpoint else None
    t_parts, x_parts, n_steps, n_rhs, t_now, x_now, choice = [], [], 0, 0, 0.0, x0, None
    if ckpt is not None:
        saved, why = read_checkpoint(ckpt, signature)
        if saved is not None:
            t_saved, x_saved, n_steps, n_rhs, step = saved
            t_parts, x_parts = [t_saved], [x_saved]
            t_now, x_now = float(t_saved[-1]), x_saved[-1].copy()
            choice = _choice_from_dict(step) if step else None
        elif resume == "require":
            raise RailhuntInputError(f"cannot resume: {why}")
    resumed_from = t_now
    wall0 = time.perf_counter()
    status, message, code, t_stop = "ok", "", 0, math.nan

    def keep(r):
        first = 1 if t_parts else 0           # a chunk's first sample repeats the last one
        t_parts.append(r.t[first:])
        x_parts.append(r.x[first:])
        return r.n_steps, r.n_rhs

    def save():
        if ckpt is not None:
            write_checkpoint(ckpt, signature, np.concatenate(t_parts), np.concatenate(x_parts), n_steps, n_rhs,
                             None if choice is None else choice.to_dict())
        if progress is not None:
            progress(t_now, duration)

    last = None
    if kind != "dopri5" and choice is None:
        if dt is None:
            # the check's candidate: the sized step made a whole fraction of the output interval,
            # so that its halvings stay one and the samples uniform
            sized = H.auto_step(model, speed, x0 if size_at_start else None)
            candidate = output_interval / math.ceil(output_interval / sized - 1e-9)
            choice, head = H.choose_step(model, speed, x0, duration, output_interval=output_interval,
                                         candidate=candidate)
            a, b = keep(head)
            n_steps, n_rhs = n_steps + a, n_rhs + b
            last = head
            if head.status == "ok":
                t_now, x_now = float(head.t[-1]), head.x[-1].copy()
                save()
        else:
            choice = S.StepChoice.given(dt)
    h = None if choice is None else choice.dt
    ends = []
    while True:
        while (last is None or last.status == "ok") and t_now < duration - 1e-12:
            t_end = min(duration, t_now + max(1, int(round(chunk / output_interval))) * output_interval)
            if kind == "dopri5":
                n_out = int(round((t_end - t_now) / output_interval))
                t_eval = t_now + output_interval * np.arange(n_out + 1)
                t_eval[-1] = t_end
                model.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
                r = integrate(K.vehicle_rhs, x_now, (t_now, t_end), method="dopri5", rtol=rtol, atol=atol,
                              t_eval=t_eval, check=K.vehicle_check, args=args, stop_reasons=stop_reasons)
            else:
                r = _fixed_segment(model, args, x_now, t_now, t_end, h, output_interval, split, stop_reasons)
            a, b = keep(r)
            n_steps, n_rhs = n_steps + a, n_rhs + b
            last = r
            if r.status != "ok":
                break
            t_now, x_now = float(r.t[-1]), r.x[-1].copy()
            save()
        if ((last is None or last.status == "ok") and choice is not None and choice.rule == "automatic"
                and duration >= 2 * END_WINDOW):
            # the automatic step again on the settled motion (also for a run resumed at its end);
            # refused: the whole run again at h/2
            t_all = np.concatenate(t_parts)
            k = int(np.searchsorted(t_all, duration - END_WINDOW - 1e-9))
            ends.append(end_check(model, args, speed, np.concatenate(x_parts)[k], h, output_interval, split,
                                  stop_reasons, t0=float(t_all[k])))
            gain = len(ends) < 2 or ends[-1]["force_difference"] * S.MIN_GAIN <= ends[-2]["force_difference"]
            if not ends[-1]["passed"] and len(ends) <= END_HALVINGS and gain:
                h *= 0.5
                choice = S.StepChoice(**{**choice.__dict__, "dt": h})
                t_parts, x_parts, t_now, x_now, last = [], [], 0.0, x0, None
                resumed_from = 0.0
                continue
        break
    if last is not None and last.status != "ok":
        status, message, code, t_stop = last.status, last.message, int(last.status_code), float(last.t_stop)
    t_all = np.concatenate(t_parts) if t_parts else np.array([0.0])
    x_all = np.concatenate(x_parts) if x_parts else x0[None, :]
    extra = {}
    if choice is not None:
        options = {"dt": float(choice.dt), "step": choice.note()}
        if ends:
            options["end_check"] = _end_note(ends, END_WINDOW)
            extra["end_checks"] = ends
            extra["end_check_passed"] = ends[-1]["passed"]
    return ChunkedRun(t=t_all, x=x_all, method=kind, status=status, message=message, status_code=code, t_stop=t_stop,
                      step=choice, options=options, n_steps=n_steps, n_rhs=n_rhs,
                      wall_s=time.perf_counter() - wall0, resumed_from=resumed_from, extra=extra)


def write_checkpoint(path: Path, signature: str, t, x, n_steps: int, n_rhs: int, step: dict | None) -> None:
    """The run so far, atomically (a Ctrl-C during the write leaves the previous checkpoint)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path, ".tmp.npz") as tmp:
        np.savez(tmp, signature=np.array(signature), t=t, x=x, n_steps=n_steps, n_rhs=n_rhs,
                 step=np.array(json.dumps(step)))


def read_checkpoint(path: Path, signature: str):
    """((t, x, n_steps, n_rhs, step dict or None), "") of a checkpoint written with ``signature``,
    or (None, why not)."""
    if not path.is_file():
        return None, f"no checkpoint {path}"
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["signature"]) != signature:
                return None, f"checkpoint {path} was written by a run with another vehicle, start or options"
            return (z["t"], z["x"], int(z["n_steps"]), int(z["n_rhs"]), json.loads(str(z["step"]))), ""
    except (OSError, KeyError, ValueError) as exc:
        return None, f"checkpoint {path} is unreadable ({type(exc).__name__})"


def checkpoint_time(path: Path) -> float:
    """Simulated time [s] a checkpoint has reached (NaN if there is none)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return float(z["t"][-1])
    except (OSError, KeyError, ValueError):
        return math.nan
