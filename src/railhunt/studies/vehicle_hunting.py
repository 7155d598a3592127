"""Hunting of any assembled vehicle: time-domain runs, limit cycles against speed, the linear
critical speed from the eigenvalues, and the nonlinear critical speed coming down from a large
cycle. They work on every :class:`~railhunt.vehicle.model.VehicleModel` (the built-in Y25's
:class:`~railhunt.vehicle.wagon.WagonModel` included) by the names of its states.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from railhunt.dynamics.linear import LinearStabilityResult, jacobian, linear_critical_speed
from railhunt.errors import RailhuntInputError
from railhunt.solver import integrate
from railhunt.solver import run_cache as RC
from railhunt.studies import step as S
from railhunt.studies import vehicle_ensemble as E
from railhunt.vehicle import kernel as K
from railhunt.text import body_name, speed_text
from railhunt.vehicle.layout import mode_body, mode_coordinate
from railhunt.vehicle.model import VehicleModel

#: Steps [s] the automatic step chooses from (whole divisors of the 5 ms output interval).
NICE_STEPS = (2.5e-3, 1.25e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5, 1e-5, 5e-6)
#: Fraction of RK4's stability limit 2.78/|λ|max at the stiffest sizing state (railhunt.studies.step)
#: that the automatic step's first candidate uses: on the Cooperrider car's flange cycles |λ|max is
#: up to 10 % above the equilibrium's (measured 1825 against 1673 1/s at 115 m/s, 2097 against
#: 1909 at 52.5 m/s). The step-doubling check then decides.
STEP_SAFETY = 0.8
DEFAULT_DT = None        # automatic
#: A wheelset "hunts" when its oscillation exceeds this [m] (the one threshold of every vehicle).
from railhunt.studies.hunting_threshold import HUNTING_THRESHOLD  # noqa: E402


@dataclass
class VehicleRun:
    """One time-domain run of a vehicle at constant speed.

    Attributes
    ----------
    status, message : str
        "ok", or "stopped" with when, where and why (a wheelset beyond its table). The message
        of an automatic step whose accuracy the check did not show says so.
    t : ndarray (n,)
        Saved times [s].
    states : ndarray (n, n_state)
        Saved states (names and units in ``names``, ``units``).
    dt : float
        The RK4 step [s].
    wall_s : float
        Wall time of the run [s], the automatic step's check included.
    step : StepChoice
        How ``dt`` was chosen (:mod:`railhunt.studies.step`).
    """

    vehicle: str
    speed: float
    status: str
    message: str
    t: np.ndarray
    states: np.ndarray
    names: list
    units: list
    dt: float
    wall_s: float
    status_code: int = 0            # the kernel's stop code (0: reached the end)
    t_stop: float = math.nan        # [s] where a stopped run stopped
    method: str = "rk4"             # "rk4", or "rk4_split" (dry friction solved at the end of each step)
    step: S.StepChoice = None

    def series(self, name: str) -> np.ndarray:
        return self.states[:, self.names.index(name)]

    def amplitude(self, name: str, window: float = 2.0) -> float:
        """max |q| over the last ``window`` seconds [unit of q]."""
        tail = self.t >= self.t[-1] - window
        return float(np.max(np.abs(self.series(name)[tail])))

    def frequency(self, name: str, window: float = 4.0) -> float:
        """Dominant frequency of q over the last ``window`` seconds [Hz] (Welch)."""
        from railhunt.dynamics.spectrum import dominant_frequency     # scipy.signal: only when asked

        tail = self.t >= self.t[-1] - window
        return float(dominant_frequency(self.t[tail], self.series(name)[tail], min_frequency_hz=0.5).frequency_hz)

    @property
    def real_time_factor(self) -> float:
        return float((self.t[-1] - self.t[0]) / self.wall_s) if self.wall_s > 0 else math.inf

    @property
    def step_shown(self) -> bool:
        """The step's accuracy is shown (an automatic step that passed its check)."""
        return self.step is not None and self.step.shown

    def to_xarray(self):
        import xarray as xr
        ds = xr.Dataset({n: ("time", self.states[:, k], {"units": u}) for k, (n, u) in enumerate(zip(self.names, self.units))},
                        coords={"time": ("time", self.t, {"units": "s"})})
        ds.attrs.update(vehicle=self.vehicle, speed_m_s=self.speed, status=self.status, message=self.message,
                        dt_s=self.dt)
        if self.step is not None:
            ds.attrs.update(dt_rule=self.step.rule, dt_note=self.step.note(),
                            dt_check_difference=self.step.difference, dt_checked=int(self.step.checked))
        return ds

    def plot(self, names=None):
        from railhunt.plots.vehicles import plot_vehicle_run
        return plot_vehicle_run(self, names)


def _step_safety(model: VehicleModel) -> float:
    # dry friction and clearances make the motion non-smooth: half the limit there, as the Y25's
    # split scheme takes it (railhunt.studies.simulate)
    return STEP_SAFETY if model.p[K.G_NK] == 0 else 0.5 * STEP_SAFETY


def _sized_step(model: VehicleModel, speed: float, start=None) -> tuple[float, float, float, str]:
    """(candidate [s], sized limit [s], |λ|max [1/s], stiffest state) of :func:`auto_step`.

    Raises
    ------
    RailhuntInputError
        RK4's stability limit at the stiffest state is below the smallest of :data:`NICE_STEPS`:
        a run at that step would diverge, and so would its check at h/2. (Between the limit and
        the limit × the safety the smallest step is used, stable, and the check decides.)
    """
    states = S.sizing_states(model, model.static_equilibrium(speed=speed), start)
    stable, rho, where = S.stable_limit(model, speed, states)
    limit = stable * _step_safety(model)
    if not stable >= NICE_STEPS[-1]:
        raise RailhuntInputError(stiff_message(model, speed, states[where], where, rho, stable, limit))
    return next((h for h in NICE_STEPS if h <= limit), NICE_STEPS[-1]), limit, rho, where


def stiff_message(model: VehicleModel, speed: float, x, where: str, rho: float, stable: float, limit: float) -> str:
    """One line: the vehicle is too stiff for the automatic step at ``speed`` [m/s]: the sizing state
    ``where`` (``x``), its |λ| ``rho`` [1/s] and the state that moves most in that mode, RK4's limit
    ``stable`` [s] and the step within the safety ``limit`` [s]. Most often a description in wrong
    units (a length written in mm as m makes a stiffness's moment a million times larger)."""
    _, _, state = S.stiffest_mode(model, x, speed)
    return (f"{model.description.source}: too stiff for the automatic step at {speed_text(speed)}: "
            f"|λ| {rho:.4g} 1/s at the {where} state (its mode mostly in {state}) gives RK4's stability "
            f"limit {stable:.3g} s, below the smallest automatic step {NICE_STEPS[-1]:g} s; check the units "
            f"and values of the description's parameters, or give --dt (at most {limit:.3g} s)")


def auto_step(model: VehicleModel, speed: float, start=None) -> float:
    """The automatic step's first candidate [s]: the largest of :data:`NICE_STEPS` within
    :data:`STEP_SAFETY` of RK4's stability limit at the stiffest of the static equilibrium,
    every wheelset against either flange and ``start`` (the perturbed equilibrium a run starts
    from, if given), dry friction off (the split scheme solves it implicitly). :func:`run`
    checks it by step doubling (:func:`choose_step`)."""
    return _sized_step(model, speed, start)[0]


def _segment(model: VehicleModel, speed: float, x0, t0: float, t1: float, dt: float, output_interval: float):
    """RK4 (dry friction by the split scheme) from ``x0`` at ``t0`` to ``t1`` [s]."""
    args = model.args([0.0], [speed])
    extra = {}
    if model.p[K.G_NK] > 0 and model.friction:
        K.vehicle_friction_start(t0, x0, args)
        extra["hook"] = K.vehicle_friction_hook
    else:
        model.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
    save = max(1, int(round(output_interval / dt)))
    key = E.run_key(model, speed, x0, t0, dt, save) if RC.enabled() else None
    if key is not None:
        hit = RC.lookup(key, float(t0), float(t1), float(dt), save, stop_reasons(model))
        if hit is not None:
            return hit
    r = integrate(K.vehicle_rhs, x0, (t0, t1), method="rk4", dt=dt, save_every=save, args=args,
                  check=K.vehicle_check, stop_reasons=stop_reasons(model), **extra)
    if key is not None:
        RC.store(key, r, float(t0), float(t1), float(dt), save)
    return r


def lateral_indices(model: VehicleModel) -> list[int]:
    """State indices of the lateral coordinate of every body that has one (wheelsets first)."""
    names = [s[0] for s in model.state_table()]
    desc = model.description
    return [names.index(f"{b.name}_y") for b in desc.wheelsets + desc.bodies if f"{b.name}_y" in names]


def choose_step(model: VehicleModel, speed: float, x0, duration: float, *, output_interval: float = 5e-3,
                size_at_start: bool = True, candidate: float | None = None, window: float | None = None,
                tolerance: float | None = None, max_halvings: int | None = None):
    """The automatic step of a run from ``x0``: sized (:func:`auto_step`, with ``x0`` among the
    sizing states if ``size_at_start``; or ``candidate`` [s]), then checked by step doubling over
    the first ``window`` seconds (:mod:`railhunt.studies.step`; ``window``, ``tolerance`` and
    ``max_halvings`` default to its ``CHECK_WINDOW``, ``CHECK_TOLERANCE`` and ``MAX_HALVINGS``).

    A run continuing from a given state (on a cycle) is not sized at that state: one instant of a
    cycle says little of the step it needs (on the Y25 wagon at 40 m/s, dry friction off, |λ| is
    1500 1/s at rest, up to 2300 along its settled flange cycle and up to 9500 during its
    transient, and 0.83 ms stays as accurate as 0.5 ms: benchmarks/run.py); the check runs over
    the cycle.

    Returns
    -------
    (StepChoice, IntegrationResult)
        The choice, and the run over the check's window at the chosen step (the start of the run).
    """
    sized, limit, rho, where = _sized_step(model, speed, x0 if size_at_start else None)
    h0 = sized if candidate is None else float(candidate)
    window = S.CHECK_WINDOW if window is None else window
    tolerance = S.CHECK_TOLERANCE if tolerance is None else tolerance
    max_halvings = S.MAX_HALVINGS if max_halvings is None else max_halvings
    window = min(duration, output_interval * max(1, round(min(window, duration) / output_interval)))
    lat = lateral_indices(model)

    def segment(h):
        r = _segment(model, speed, x0, 0.0, window, h, output_interval)
        if r.status == "ok":
            return r, r.x[:, lat], None
        # the model's check stops a run at a physical event (positive code); anything else failed
        return r, r.x[:, lat], S.Stop(r.message, r.status_code if r.status == "stopped" and r.status_code > 0 else 0)

    h, ok, d, tried, why, head = S.doubling_check(segment, h0, window=window, tolerance=tolerance,
                                                   max_halvings=max_halvings)
    until = float(head.t[-1]) if ok and head.status != "ok" else math.nan
    choice = S.StepChoice(dt=h, rule="automatic", limit=limit, rho=rho, stiffest=where, checked=ok, difference=d,
                          tolerance=tolerance, window=window, tried=tried, why=why, until=until)
    return choice, head


def run(model: VehicleModel, speed: float, duration: float, *, x0=None, perturbation=None, dt: float | None = DEFAULT_DT,
        output_interval: float = 5e-3) -> VehicleRun:
    """Run a vehicle at constant speed by fixed-step RK4 (dry friction by the split scheme).

    Parameters
    ----------
    model : VehicleModel
    speed : float
        Forward speed [m/s] (> 0).
    duration : float
        Simulated time [s].
    x0 : ndarray, optional
        Initial state; default the static equilibrium with ``perturbation`` added.
    perturbation : dict, optional
        State name → value added to the initial state (default: every wheelset 5 mm to the left); a
        wheelset's lateral coordinate is moved on its rails (:meth:`VehicleModel.place_wheelset`).
    dt : float, optional
        RK4 step [s] (a whole fraction of ``output_interval``); default automatic
        (:func:`choose_step`: sized at the stiffest state, checked by step doubling over the
        first 0.5 s; ``VehicleRun.step`` says how, and the message when its accuracy is not shown).
    output_interval : float
        Spacing of saved samples [s] (a multiple of ``dt``).
    """
    plan = plan_run(model, speed, duration, x0=x0, perturbation=perturbation, dt=dt, output_interval=output_interval)
    if plan.tail is None:
        last = None
    else:
        last = _segment(model, speed, plan.tail[0].copy(), plan.tail[1], duration, plan.dt, output_interval)
    return finish_run(model, plan, last)


@dataclass
class RunPlan:
    """A run of :func:`run` up to its main integration: the start, the step and its check's run.

    ``tail`` is (state, time) the main RK4 segment starts from, to ``duration``, or None when the
    check's run (``head``) already is the whole run."""

    speed: float
    duration: float
    x0: np.ndarray
    dt: float
    choice: S.StepChoice
    head: object
    tail: tuple | None
    wall_start: float
    head_wall: float = 0.0          # [s] of the step's check


def plan_run(model: VehicleModel, speed: float, duration: float, *, x0=None, perturbation=None,
             dt: float | None = DEFAULT_DT, output_interval: float = 5e-3) -> RunPlan:
    """Everything of :func:`run` before its main RK4 segment (arguments as there): the start
    state, the step (the automatic one's check runs the start of the run)."""
    if not speed > 0.0 or not duration > 0.0:
        raise RailhuntInputError(f"speed and duration must be positive, got {speed} m/s, {duration} s")
    if dt is not None:
        dt = positive_step(dt)
    built = x0 is None
    if x0 is None:
        x0 = model.static_equilibrium(speed=speed)
        if perturbation is None:
            perturbation = {f"{ws.name}_y": 5e-3 for ws in model.description.wheelsets}
        # a wheelset's lateral perturbation moves it on its rails (its z and roll follow the rigid pose),
        # so that an elastic wheel neither lifts nor starts dug in (5 mm of y alone: 1424 kN on one wheel)
        lateral = {f"{ws.name}_y": i for i, ws in enumerate(model.description.wheelsets)}
        for name, value in perturbation.items():
            if name in lateral:
                x0 = model.place_wheelset(x0, lateral[name], value)
            else:
                x0[model.index(name)] += value
    x0 = np.asarray(x0, dtype=float)
    t0 = time.perf_counter()
    if dt is None:
        choice, head = choose_step(model, speed, x0, duration, output_interval=output_interval,
                                   size_at_start=built)
        dt = choice.dt
    else:
        choice, head = S.StepChoice.given(dt), None
    if head is None:
        tail = (x0, 0.0)
    elif head.status != "ok" or head.t[-1] >= duration - 1e-12:
        tail = None
    else:       # the check's run at the chosen step is the start of this one
        tail = (head.x[-1].copy(), float(head.t[-1]))
    return RunPlan(speed=float(speed), duration=float(duration), x0=x0, dt=dt, choice=choice, head=head, tail=tail,
                   wall_start=t0, head_wall=time.perf_counter() - t0)


def finish_run(model: VehicleModel, plan: RunPlan, last, wall_s: float | None = None) -> VehicleRun:
    """The :class:`VehicleRun` of a :class:`RunPlan` and its main segment ``last`` (an
    IntegrationResult; None when the plan's head is the whole run)."""
    head, choice = plan.head, plan.choice
    if last is None:
        t, x, last = head.t, head.x, head
    elif head is None:
        t, x = last.t, last.x
    else:
        t, x = np.concatenate([head.t, last.t[1:]]), np.concatenate([head.x, last.x[1:]])
    status, message = last.status, last.message
    wall = time.perf_counter() - plan.wall_start if wall_s is None else wall_s
    if choice.rule == "automatic" and not choice.checked and status == "ok":
        message = f"{message}; {choice.note()}"
    names = [s[0] for s in model.state_table()]
    units = [s[1] for s in model.state_table()]
    return VehicleRun(vehicle=model.name, speed=plan.speed, status=status, message=message, t=t,
                      states=x, names=names, units=units, dt=plan.dt, wall_s=wall, step=choice,
                      status_code=last.status_code, t_stop=last.t_stop,
                      method="rk4_split" if model.p[K.G_NK] > 0 and model.friction else "rk4")


#: Members per ensemble call of :func:`run_many` (bounds the memory of the saved states).
ENSEMBLE_BATCH = 16


def run_many(model: VehicleModel, speeds, duration: float, *, x0s=None, perturbation=None, perturbations=None,
             dt: float | None = DEFAULT_DT, output_interval: float = 5e-3, backend: str = "prange",
             n_threads: int | None = None, progress=None) -> list[VehicleRun]:
    """:func:`run` at every speed, the main segments as ensembles (:mod:`railhunt.studies.vehicle_ensemble`)
    of up to :data:`ENSEMBLE_BATCH` members on numba's threads: each result is bit-identical to
    :func:`run` alone. The automatic step's checks run one speed at a time. ``perturbations``: one
    per speed instead of the common ``perturbation``. ``progress(speed, run)`` is called for every
    run, in order."""
    speeds = [float(v) for v in speeds]
    x0s = [None] * len(speeds) if x0s is None else list(x0s)
    perts = [perturbation] * len(speeds) if perturbations is None else list(perturbations)
    reasons = stop_reasons(model)
    out = []
    for lo in range(0, len(speeds), ENSEMBLE_BATCH):
        hi = lo + ENSEMBLE_BATCH
        plans = [plan_run(model, v, duration, x0=x, perturbation=p, dt=dt, output_interval=output_interval)
                 for v, x, p in zip(speeds[lo:hi], x0s[lo:hi], perts[lo:hi])]
        todo = [p for p in plans if p.tail is not None]
        lasts, share = {}, 0.0
        if todo:
            ens = E.segments(model, [p.speed for p in todo], [p.tail[0] for p in todo], [p.tail[1] for p in todo],
                             duration, [p.dt for p in todo], output_interval, backend=backend, n_threads=n_threads,
                             stop_reasons=reasons)
            lasts = {id(p): r for p, r in zip(todo, ens.members)}
            share = ens.wall_s * ens.n_threads / len(todo)
        for p in plans:
            # wall time: the step's check, and the run's share of the ensemble's core-seconds
            r = finish_run(model, p, lasts.get(id(p)), wall_s=p.head_wall + (share if id(p) in lasts else 0.0))
            out.append(r)
            if progress:
                progress(p.speed, r)
    return out


def positive_step(dt) -> float:
    """``dt`` as a finite step > 0 [s], else a one-line input error."""
    try:
        v = float(dt)
    except (TypeError, ValueError):
        raise RailhuntInputError(f"the time step dt must be a number [s], got {dt!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise RailhuntInputError(f"the time step dt must be finite and > 0 [s], got {dt!r}")
    return v


def stop_reasons(model: VehicleModel) -> dict:
    """The kernel's stop codes in words."""
    out = {}
    for i, ws in enumerate(model.description.wheelsets):
        out[K.STOP_DERAILED + i] = (f"{ws.name} beyond its contact table "
                                    f"(|y| > {1e3 * model.derailment_limit(i):.2f} mm): derailment")
        for s, side in enumerate(("left", "right")):
            out[K.STOP_WHEEL_UNLOADED + 2 * i + s] = f"{ws.name} {side} wheel unloaded (rigid contact)"
    return out


def leading_bodies(model: VehicleModel) -> list[str]:
    """Lateral coordinates reported for a vehicle: the leading wheelset of each bogie and the
    bogie frame it runs in (for a vehicle without frames, every wheelset)."""
    desc = model.description
    names = []
    frames = [b for b in desc.bodies if any(e.bodies[1] == b.name and e.bodies[0] in [w.name for w in desc.wheelsets]
                                             for e in desc.elements if len(e.bodies) == 2)]
    for f in frames:
        mine = [w for w in desc.wheelsets if any(e.bodies == (w.name, f.name) for e in desc.elements)]
        if mine:
            lead = max(mine, key=lambda w: w.position[0])
            names += [f"{lead.name}_y", f"{f.name}_y"]
    return names or [f"{w.name}_y" for w in desc.wheelsets]


@dataclass
class LimitCycles:
    """Limit cycles against speed: amplitude [m] of each reported coordinate and frequency [Hz]."""

    vehicle: str
    speeds: np.ndarray
    names: list
    amplitudes: np.ndarray          # (n_speeds, n_names)
    frequencies: np.ndarray         # (n_speeds,)
    status: list
    runs: list = field(default_factory=list, repr=False)

    def steps_not_shown(self) -> dict:
        """Speed [m/s] → note, for the runs whose automatic step's accuracy the check did not show."""
        return {float(r.speed): r.step.note() for r in self.runs
                if _step_not_shown(r)}

    def to_xarray(self):
        import xarray as xr
        dt = [r.dt for r in self.runs] + [math.nan] * (len(self.speeds) - len(self.runs))
        shown = [int(r.step_shown) for r in self.runs] + [0] * (len(self.speeds) - len(self.runs))
        return xr.Dataset({"amplitude": (("speed", "coordinate"), self.amplitudes, {"units": "m"}),
                           "frequency": ("speed", self.frequencies, {"units": "Hz"}),
                           "status": ("speed", np.array(self.status, dtype=object)),
                           "dt": ("speed", np.array(dt, dtype=float), {"units": "s"}),
                           "dt_shown": ("speed", np.array(shown), {"units": "1", "description":
                                        "1: an automatic step whose check showed its accuracy"})},
                          coords={"speed": ("speed", self.speeds, {"units": "m/s"}), "coordinate": self.names},
                          attrs={"vehicle": self.vehicle})

    def plot(self):
        from railhunt.plots.vehicles import plot_limit_cycles
        return plot_limit_cycles(self)


def cycle_row(r: VehicleRun, names, window: float = 2.0):
    """Amplitudes (max |q| over the last ``window`` s) of ``names`` and the frequency of the one
    moving most (NaN when nothing hunts), from a run; NaN everywhere for a run that stopped."""
    if r.status != "ok":
        return [math.nan] * len(names), math.nan
    amps = [r.amplitude(n, window) for n in names]
    top = int(np.argmax(amps))
    return amps, (r.frequency(names[top]) if amps[top] > HUNTING_THRESHOLD else math.nan)


def hunts(model: VehicleModel, names, amps, status: str = "ok") -> bool:
    """A wheelset among ``names`` moves more than :data:`HUNTING_THRESHOLD` (and the run went on)."""
    wheelsets = tuple(w.name + "_" for w in model.description.wheelsets)
    return status == "ok" and max(a for n, a in zip(names, amps) if n.startswith(wheelsets)) > HUNTING_THRESHOLD


def limit_cycles(model: VehicleModel, speeds, *, duration: float = 10.0, window: float = 2.0, x0=None,
                 names=None, dt: float = DEFAULT_DT, max_step: float | None = None, stop_when_dead: bool = False,
                 restart: bool = False, perturbation=None, progress=None) -> LimitCycles:
    """Settle at each speed (in the order given), each run continuing from the last state.

    Starting high on a large cycle and going down follows the cycle's branch to where it ends.
    With ``max_step`` [m/s], runs at intermediate speeds keep each change of speed that small
    (several cycles coexist: a big jump in speed can land on another one); only the speeds
    given are reported. With ``stop_when_dead``, the first speed without hunting is the last.
    With ``restart``, every speed starts from the perturbed equilibrium instead (:func:`run`'s
    ``perturbation``).
    """
    names = names or leading_bodies(model)
    amps, freqs, status, runs = [], [], [], []
    if restart and not max_step and not stop_when_dead and len(speeds) > 1:
        # independent runs: one ensemble (bit-identical to the loop below)
        runs = run_many(model, speeds, duration, perturbation=perturbation, dt=dt, progress=progress)
        for r in runs:
            a, f = cycle_row(r, names, window)
            amps.append(a)
            freqs.append(f)
            status.append(r.status)
        return LimitCycles(vehicle=model.name, speeds=np.asarray(list(speeds), dtype=float), names=list(names),
                           amplitudes=np.array(amps), frequencies=np.array(freqs), status=status, runs=runs)
    x = x0
    v_prev = None
    for v in speeds:
        if restart:
            x = None
        if max_step and v_prev is not None and x is not None:
            n_mid = int(math.ceil(abs(v - v_prev) / max_step - 1e-9)) - 1
            for k in range(1, n_mid + 1):
                mid = v_prev + (v - v_prev) * k / (n_mid + 1)
                r = run(model, float(mid), duration, x0=x, dt=dt)
                x = r.states[-1].copy() if r.status == "ok" else None
                if progress:
                    progress(float(mid), r)
                if x is None:
                    break
        v_prev = v
        r = run(model, float(v), duration, x0=x, perturbation=perturbation, dt=dt)
        runs.append(r)
        status.append(r.status)
        a, f = cycle_row(r, names, window)
        amps.append(a)
        freqs.append(f)
        x = r.states[-1].copy() if r.status == "ok" else None
        if progress:
            progress(float(v), r)
        if stop_when_dead and not hunts(model, names, a, r.status):
            break
    speeds = list(speeds)[:len(runs)]
    return LimitCycles(vehicle=model.name, speeds=np.asarray(speeds, dtype=float), names=list(names),
                       amplitudes=np.array(amps), frequencies=np.array(freqs), status=status, runs=runs)


# --- the nonlinear critical speed: every cycle met, followed down ---------------------------------
#: A run's cycle is settled when the largest wheelset oscillation (half the peak-to-peak lateral
#: motion) over the last window is within this fraction of that over the window before [-].
#: Measured on the Cooperrider car (2 s windows): settled cycles 0.997–1.002 after a 0.5 m/s step,
#: 0.989–1.014 twenty seconds after a perturbed start; a cycle collapsing past its end 0.14–0.8.
SETTLED_TOL = 0.02
#: A run continues the cycle it started from when none of the reported amplitudes moved by more
#: than this fraction of the larger of the two cycles' largest amplitude [-]. Measured on the
#: Cooperrider car: at most 0.06 for a 5 m/s step along a cycle; 0.73 where the cycle of both
#: bogies falls onto that of the rear bogie alone.
SAME_CYCLE_TOL = 0.25
#: Two runs at the same speed are on one cycle (one branch meets another) within this [-].
MATCH_TOL = 0.05
#: A run whose cycle has not settled is continued, up to this many times its duration in all.
MAX_DURATION_FACTOR = 4.0
#: A branch is followed down in steps of ``step``, and from the last cycle before a step that
#: lost it in steps of ``step / REFINE``; the last of these is bisected.
REFINE = 4
#: Perturbed starts look for other cycles at every PROBE_EVERY-th speed of the descent's grid.
PROBE_EVERY = 4
#: The averaging window should hold at least this many periods of the cycle [-].
MIN_PERIODS = 3.0
#: Lateral displacement of the perturbed starts [m] (that of :func:`run`).
PROBE_SIZE = 5e-3
#: A bogie whose wheelsets move by less than this fraction of the most moving bogie's does not hunt
#: on that cycle [-], though above the threshold: the Y25's one-bogie flange cycle has 0.5–0.75 mm
#: at the quiet bogie's wheelsets against 6.3 mm at the other's, its both-bogie cycle 6.3 mm at
#: every wheelset.
QUIET_BOGIE_FRACTION = 0.25


def hunting_bodies(model: VehicleModel, names, amplitudes, threshold: float = HUNTING_THRESHOLD) -> tuple:
    """The bodies among ``names`` (state names, "<body>_y") that hunt on a cycle whose lateral
    amplitudes are ``amplitudes`` [m]: above ``threshold`` [m], and not in a bogie (:func:`bogie_groups`)
    whose wheelsets among ``names`` move by less than :data:`QUIET_BOGIE_FRACTION` of the most
    moving bogie's (:func:`quiet_bogies`)."""
    groups = dict(bogie_groups(model))
    quiet = {f"{b}_y" for g in quiet_bogies(model, names, amplitudes) for b in [g, *groups[g]]}
    return tuple(n[:-2] if n.endswith("_y") else n for n, a in zip(names, amplitudes)
                 if a > threshold and n not in quiet)


def quiet_bogies(model: VehicleModel, names, amplitudes) -> list[str]:
    """The frames of the bogies (:func:`bogie_groups`) whose wheelsets among ``names`` move by less
    than :data:`QUIET_BOGIE_FRACTION` of the most moving bogie's, where that one moves by more than
    :data:`HUNTING_THRESHOLD` ([] where the bogies move alike, nothing hunts, or the vehicle has
    fewer than two bogies)."""
    groups = [(g, ws) for g, ws in bogie_groups(model) if g not in ws]      # frames, not lone wheelsets
    amp = dict(zip(names, amplitudes))
    per = {g: max((float(amp[f"{w}_y"]) for w in ws if f"{w}_y" in amp), default=math.nan) for g, ws in groups}
    per = {g: a for g, a in per.items() if np.isfinite(a)}
    if len(per) < 2 or max(per.values()) <= HUNTING_THRESHOLD:
        return []
    top = max(per.values())
    return [g for g, a in per.items() if a < QUIET_BOGIE_FRACTION * top]


def bogie_groups(model: VehicleModel) -> list[tuple[str, list[str]]]:
    """(frame, wheelsets) of each bogie: the wheelsets joined by an element to a frame (as
    :func:`leading_bodies` finds them); without frames, every wheelset alone."""
    desc = model.description
    ws_names = [w.name for w in desc.wheelsets]
    groups = []
    for b in desc.bodies:
        mine = [w for w in ws_names if any(e.bodies == (w, b.name) for e in desc.elements)]
        if mine:
            groups.append((b.name, mine))
    return groups or [(w, [w]) for w in ws_names]


def perturbed_starts(model: VehicleModel, size: float = PROBE_SIZE) -> dict[str, dict]:
    """Label → perturbation (state name → value [m]) of the starts that look for coexisting cycles:
    every wheelset ``size`` to the left (:func:`run`'s default), each bogie's wheelsets alone, and
    the bogies in turn to the left and right. On the Cooperrider car at 70–100 m/s these settle on
    three different cycles: both bogies, the front bogie alone, the rear bogie alone."""
    groups = bogie_groups(model)
    starts = {"every wheelset": {f"{w.name}_y": size for w in model.description.wheelsets}}
    if len(groups) > 1:
        for g, ws in groups:
            starts[f"{g} only"] = {f"{w}_y": size for w in ws}
        starts["bogies opposite"] = {f"{w}_y": size * (-1.0) ** k for k, (_, ws) in enumerate(groups) for w in ws}
    return starts


@dataclass
class CycleTrial:
    """One constant-speed run and its verdict on the cycle it ends on.

    Attributes
    ----------
    speed : float
        [m/s].
    verdict : str
        "cycle" (a wheelset oscillates by more than the threshold, settled), "unsettled" (above the
        threshold, but its oscillation still decays or grows by more than :data:`SETTLED_TOL` per
        window at the end of the longest run allowed), "rest" (below the threshold) or "stopped"
        (the run stopped: ``message``).
    amplitudes : ndarray
        max |q| of each reported coordinate over the last window [m].
    oscillation : float
        Largest half peak-to-peak lateral motion of a wheelset over the last window [m].
    ratio : float
        ``oscillation`` over that of the window before [-].
    frequency : float
        Dominant frequency of the coordinate moving most [Hz] (NaN below the threshold).
    duration : float
        Simulated time, continuations included [s].
    """

    speed: float
    verdict: str
    amplitudes: np.ndarray
    oscillation: float
    ratio: float
    frequency: float
    duration: float
    state: np.ndarray = field(default=None, repr=False)
    message: str = ""
    step: object = field(default=None, repr=False)       # the first run's step (studies.step.StepChoice)

    @property
    def sustained(self) -> bool:
        """Counts as a cycle: settled, or still unsettled at the end (a safety margin: a vehicle that
        may still hunt there is taken to hunt)."""
        return self.verdict in ("cycle", "unsettled")


def _oscillation(t, y, window: float) -> tuple[float, float]:
    """Largest half peak-to-peak of the columns of ``y`` over the last ``window`` [s] and over the
    window before (NaN where the run is shorter)."""
    def half(mask):
        return float(np.max(0.5 * np.ptp(y[mask], axis=0))) if np.count_nonzero(mask) > 1 else math.nan

    last = t >= t[-1] - window
    if t[-1] - t[0] < 2.0 * window - 1e-9:      # no whole window before the last
        return half(last), math.nan
    return half(last), half((t >= t[-1] - 2.0 * window) & ~last)


def cycle_trial(model: VehicleModel, speed: float, names, *, x0=None, perturbation=None, duration: float = 10.0,
                window: float = 2.0, threshold: float = HUNTING_THRESHOLD, max_duration: float | None = None,
                dt: float | None = DEFAULT_DT) -> CycleTrial:
    """Run at constant ``speed`` from ``x0`` (or the equilibrium with ``perturbation``) and judge the
    cycle at the end: a wheelset's oscillation over the last ``window`` [s] above ``threshold`` [m]
    is a cycle, settled when it is within :data:`SETTLED_TOL` of that over the window before; a
    run above the threshold and not settled is continued by ``duration`` [s] at a time, up to
    ``max_duration`` [s] in all (default :data:`MAX_DURATION_FACTOR` × ``duration``)."""
    max_duration = MAX_DURATION_FACTOR * duration if max_duration is None else max_duration
    lateral = [model.index(f"{w.name}_y") for w in model.description.wheelsets]
    cols = [model.index(n) for n in names]
    r = first = run(model, speed, duration, x0=x0, perturbation=perturbation, dt=dt)
    t, x = r.t, r.states
    while True:
        if r.status != "ok":
            return CycleTrial(float(speed), "stopped", np.full(len(cols), math.nan), math.nan, math.nan, math.nan,
                              float(t[-1]), None, r.message, step=first.step)
        osc, prev = _oscillation(t, x[:, lateral], window)
        ratio = osc / prev if prev > 0 else math.nan
        if not osc > threshold:
            verdict = "rest"
        elif abs(ratio - 1.0) <= SETTLED_TOL:
            verdict = "cycle"
        elif t[-1] + duration <= max_duration + 1e-9:
            r = run(model, speed, duration, x0=x[-1], dt=r.dt)
            t, x = np.concatenate([t, t[-1] + r.t[1:]]), np.vstack([x, r.states[1:]])
            continue
        else:
            verdict = "unsettled"
        break
    tail = t >= t[-1] - window
    amps = np.max(np.abs(x[tail][:, cols]), axis=0)
    freq = math.nan
    if osc > threshold:
        k = cols[int(np.argmax(amps))]
        last = t >= t[-1] - min(4.0, t[-1] - t[0])
        from railhunt.dynamics.spectrum import dominant_frequency

        freq = float(dominant_frequency(t[last], x[last, k], min_frequency_hz=0.5).frequency_hz)
    return CycleTrial(float(speed), verdict, amps, osc, float(ratio), freq, float(t[-1]), x[-1].copy(), step=first.step)


def _same_cycle(a, b, tol: float) -> bool:
    scale = max(float(np.max(a)), float(np.max(b)))
    return bool(np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.max(np.abs(a - b)) <= tol * scale)


@dataclass
class CycleBranch:
    """One cycle followed down in speed until it ends.

    Attributes
    ----------
    index : int
    origin : str
        How the cycle was found (the descent's start, a perturbed start, a step or a bisection
        trial of another branch landing on it).
    trials : list of CycleTrial
        Every run on it, in the order run (grid steps, then the bisection).
    bracket : (float, float)
        (highest speed without this cycle, lowest speed with it) [m/s]; NaN where the branch joins
        another one (``joins``) or survives to the search's lower end (lo).
    end : str
        How it ends: "rest", "another cycle", "stopped: …", "joins branch k", "survives".
    bodies : tuple of str
        Bodies whose reported lateral amplitude exceeds the threshold on its lowest cycle.
    lowest : CycleTrial
        Its run at the lowest speed with the cycle (``bracket[1]``).
    """

    index: int
    origin: str
    trials: list = field(default_factory=list)
    bracket: tuple = (math.nan, math.nan)
    end: str = ""
    bodies: tuple = ()
    lowest: CycleTrial | None = None
    joins: int | None = None

    @property
    def end_speed(self) -> float:
        """Midpoint of the end bracket [m/s]."""
        return 0.5 * (self.bracket[0] + self.bracket[1])

    def describe(self) -> str:
        who = "+".join(self.bodies) or "no body above the threshold"
        if self.joins is not None:
            return f"branch {self.index} ({who}, {self.origin}): {self.end}"
        if self.end == "survives":
            return f"branch {self.index} ({who}, {self.origin}): survives down to {self.bracket[1]:.2f} m/s"
        return (f"branch {self.index} ({who}, {self.origin}): ends between {self.bracket[0]:.2f} and "
                f"{self.bracket[1]:.2f} m/s ({self.end})")


class _BranchSearch:
    """Follows every cycle met down in speed (:func:`nonlinear_critical_speed`)."""

    def __init__(self, model, names, *, v_start, v_stop, step, tol, settings, max_branches, progress):
        self.model, self.names, self.settings = model, names, settings
        self.v_start, self.v_stop, self.step, self.fine, self.tol = v_start, v_stop, step, step / REFINE, tol
        self.max_branches, self.progress = max_branches, progress
        self.branches: list[CycleBranch] = []
        self.queue: list = []
        self.seen: dict = {}           # speed key → [(branch, trial)] of the grid runs
        self.n_runs, self.simulated_s, self.not_followed = 0, 0.0, 0
        self.stopped: list[CycleTrial] = []
        self.trials: list[CycleTrial] = []

    def trial(self, speed: float, **start) -> CycleTrial:
        tr = cycle_trial(self.model, speed, self.names, **start, **self.settings)
        self.trials.append(tr)
        self.n_runs += 1
        self.simulated_s += tr.duration
        if tr.verdict == "stopped":
            self.stopped.append(tr)
        if self.progress:
            self.progress(float(speed), tr)
        return tr

    @staticmethod
    def _key(speed):
        return round(float(speed), 6)

    def known(self, speed, tr):
        """The branch whose grid run at ``speed`` is on the cycle of ``tr``, or None."""
        return next((b for b, other in self.seen.get(self._key(speed), [])
                     if other.sustained and _same_cycle(other.amplitudes, tr.amplitudes, MATCH_TOL)), None)

    def _below(self, v, h):
        """The next speed below ``v`` on the grid of spacing ``h`` from the start speed [m/s]."""
        k = math.floor((self.v_start - v) / h + 1e-6) + 1
        return self.v_start - k * h

    def start(self, speed, tr, origin):
        """Follow the cycle of ``tr`` at ``speed`` down, unless it is not one or known already."""
        if not tr.sustained or self.known(speed, tr) is not None:
            return
        if len(self.branches) >= self.max_branches:
            self.not_followed += 1
            return
        b = CycleBranch(len(self.branches), origin, [tr])
        self.branches.append(b)
        self.seen.setdefault(self._key(speed), []).append((b.index, tr))
        self._follow(b, speed, tr)

    def drain(self):
        while self.queue:
            self.start(*self.queue.pop(0))

    def _follow(self, b, v, tr):
        h = self.step
        while True:
            w = self._below(v, h)
            if w < self.v_stop - 1e-9:
                if h > self.fine * (1 + 1e-9):
                    h = self.fine
                    continue
                self._close(b, (math.nan, v), tr, "survives")
                return
            nxt = self.trial(w, x0=tr.state)
            b.trials.append(nxt)
            if nxt.sustained and _same_cycle(tr.amplitudes, nxt.amplitudes, SAME_CYCLE_TOL):
                other = self.known(w, nxt)
                self.seen.setdefault(self._key(w), []).append((b.index, nxt))
                if other is not None:
                    b.joins = other
                    self._close(b, (math.nan, math.nan), nxt, f"joins branch {other} at {w:.2f} m/s")
                    return
                v, tr = w, nxt
                continue
            if nxt.sustained:          # the step landed on another cycle: followed later
                self.queue.append((w, nxt, f"branch {b.index} stepping from {v:.2f} to {w:.2f} m/s"))
            if h > self.fine * (1 + 1e-9):
                h = self.fine          # back to the last cycle, smaller steps
                continue
            self._bisect(b, w, nxt, v, tr)
            return

    def _bisect(self, b, lo, tr_lo, hi, tr_hi):
        from railhunt.dynamics.ramp import bisect_saddle_node

        end = {"hi": tr_hi, "lo": tr_lo}

        def lives(s):
            if s == lo or s == hi:
                return s == hi
            tr = self.trial(s, x0=end["hi"].state)       # from the cycle at the speed above
            b.trials.append(tr)
            ok = tr.sustained and _same_cycle(end["hi"].amplitudes, tr.amplitudes, SAME_CYCLE_TOL)
            if ok:
                end["hi"] = tr
            else:
                end["lo"] = tr
                if tr.sustained:
                    self.queue.append((s, tr, f"branch {b.index} bisecting at {s:.2f} m/s"))
            return ok

        res = bisect_saddle_node(lives, lo, hi, self.tol)
        last = end["lo"]
        how = ("another cycle" if last.sustained else "rest" if last.verdict == "rest" else f"stopped: {last.message}")
        self._close(b, tuple(float(v) for v in res.bracket), end["hi"], how)

    def _close(self, b, bracket, lowest, end):
        b.bracket, b.lowest, b.end = bracket, lowest, end
        b.bodies = hunting_bodies(self.model, self.names, lowest.amplitudes, self.settings["threshold"])


@dataclass
class NonlinearCriticalSpeed:
    """The lowest speed at which a cycle is sustained, over every cycle followed down.

    Attributes
    ----------
    status, message : str
        "ok", "warning" (the result contradicts itself: ``checks``) or "failed".
    critical_speed : float
        Midpoint of the lowest branch's end bracket [m/s].
    bracket : (float, float)
        (no cycle, cycle) [m/s] of that branch.
    uncertainty : float
        Half the bracket [m/s] (a run that lingers on a cycle just past its end is not counted:
        see :func:`nonlinear_critical_speed`).
    branches : list of CycleBranch
        Every cycle followed; ``lowest`` the index of the one ending lowest.
    checks : list of str
        What contradicts the result (empty when ``status`` is "ok").
    """

    vehicle: str
    status: str
    message: str
    critical_speed: float
    bracket: tuple
    branches: list
    names: list
    lowest: int | None = None
    uncertainty: float = math.nan
    checks: list = field(default_factory=list)
    settings: dict = field(default_factory=dict)
    n_runs: int = 0
    simulated_s: float = 0.0
    wall_s: float = 0.0

    @property
    def lowest_cycle(self) -> CycleTrial | None:
        """The run at the lowest speed with a sustained cycle."""
        return None if self.lowest is None else self.branches[self.lowest].lowest

    @property
    def bodies(self) -> tuple:
        """Bodies hunting on the lowest cycle."""
        return () if self.lowest is None else self.branches[self.lowest].bodies

    @property
    def frequency_hz(self) -> float:
        """Frequency of the lowest cycle [Hz]."""
        c = self.lowest_cycle
        return c.frequency if c is not None else math.nan

    def to_xarray(self):
        import xarray as xr

        trials = [(b.index, tr) for b in self.branches for tr in b.trials]
        n = len(self.names)
        amp = np.array([tr.amplitudes for _, tr in trials]).reshape(len(trials), n)
        ds = xr.Dataset(
            {"speed": ("trial", [tr.speed for _, tr in trials], {"units": "m/s"}),
             "branch": ("trial", np.array([k for k, _ in trials], dtype=int)),
             "amplitude": (("trial", "coordinate"), amp, {"units": "m", "long_name": "max |y| over the last window"}),
             "oscillation": ("trial", [tr.oscillation for _, tr in trials],
                             {"units": "m", "long_name": "largest wheelset half peak-to-peak over the last window"}),
             "window_ratio": ("trial", [tr.ratio for _, tr in trials],
                              {"units": "1", "long_name": "oscillation over the last window / the window before"}),
             "frequency": ("trial", [tr.frequency for _, tr in trials], {"units": "Hz"}),
             "simulated": ("trial", [tr.duration for _, tr in trials], {"units": "s"}),
             "verdict": ("trial", np.array([tr.verdict for _, tr in trials], dtype=object)),
             "branch_no_cycle": ("branch_index", [b.bracket[0] for b in self.branches],
                                 {"units": "m/s", "long_name": "end bracket: highest speed without the cycle"}),
             "branch_cycle": ("branch_index", [b.bracket[1] for b in self.branches],
                              {"units": "m/s", "long_name": "end bracket: lowest speed with the cycle"}),
             "branch_end": ("branch_index", np.array([b.end for b in self.branches], dtype=object)),
             "branch_bodies": ("branch_index", np.array(["+".join(b.bodies) for b in self.branches], dtype=object)),
             "branch_origin": ("branch_index", np.array([b.origin for b in self.branches], dtype=object))},
            coords={"coordinate": list(self.names), "branch_index": np.arange(len(self.branches))},
            attrs={"vehicle": self.vehicle, "status": self.status, "message": self.message,
                   "critical_speed_m_s": self.critical_speed, "bracket_m_s": list(self.bracket),
                   "uncertainty_m_s": self.uncertainty, "lowest_branch": -1 if self.lowest is None else self.lowest,
                   "bodies": "+".join(self.bodies), "checks": "; ".join(self.checks),
                   **{f"{k}": v for k, v in self.settings.items()}})
        return ds

    def plot(self):
        from railhunt.plots.vehicles import plot_cycle_branches
        return plot_cycle_branches(self)


def result_checks(result: NonlinearCriticalSpeed, linear_speed: float | None = None) -> list[str]:
    """What contradicts a nonlinear critical speed: above the linear one; a lowest "cycle" whose
    wheelsets move less than :data:`HUNTING_THRESHOLD`; runs too short for their window, or a
    window holding fewer than :data:`MIN_PERIODS` periods; the lowest cycle still decaying (or
    growing) at the end of its run."""
    out = []
    st = result.settings
    duration, window = st.get("duration_s", math.nan), st.get("window_s", math.nan)
    if duration < 3.0 * window:
        out.append(f"runs of {duration:g} s are too short for the {window:g} s window (the two windows compared "
                   f"need {2 * window:g} s after at least one window of settling: {3 * window:g} s)")
    c = result.lowest_cycle
    if c is None:
        return out
    if linear_speed is not None and np.isfinite(linear_speed) and result.bracket[0] > linear_speed:
        out.append(f"the nonlinear critical speed {result.critical_speed:.2f} m/s lies above the linear one "
                   f"{linear_speed:.2f} m/s (above that the equilibrium is unstable: the vehicle cannot rest there)")
    if not c.oscillation > HUNTING_THRESHOLD:
        out.append(f"the lowest cycle moves its wheelsets by {1e3 * c.oscillation:.3g} mm, less than the hunting "
                   f"threshold {1e3 * HUNTING_THRESHOLD:g} mm: not hunting (threshold used "
                   f"{1e3 * st.get('threshold_m', math.nan):g} mm)")
    if np.isfinite(c.frequency) and c.frequency * window < MIN_PERIODS:
        out.append(f"the {window:g} s window holds {c.frequency * window:.1f} periods of the lowest cycle "
                   f"({c.frequency:.2f} Hz), fewer than {MIN_PERIODS:g}")
    if c.verdict == "unsettled":
        how = "decaying" if c.ratio < 1.0 else "growing"
        out.append(f"the lowest cycle is still {how} at the end of its {c.duration:g} s run (oscillation over the "
                   f"last window / the one before = {c.ratio:.3f}; settled within ±{SETTLED_TOL:g})")
    return out


def nonlinear_critical_speed(model: VehicleModel, v_start: float, v_stop: float, *, step: float = 5.0,
                             tol: float = 0.25, duration: float = 10.0, window: float = 2.0,
                             threshold: float = HUNTING_THRESHOLD, max_duration: float | None = None,
                             dt: float = DEFAULT_DT, x0=None, probes: bool = True, linear_speed: float | None = None,
                             max_branches: int = 12, progress=None) -> NonlinearCriticalSpeed:
    """The lowest speed at which a periodic motion (a cycle) is sustained, from every cycle met.

    The algorithm:

    1. **A branch followed down.** From a cycle at speed v, a run at the next speed of a grid of
       spacing ``step`` below, started from the state at the end of the run at v: the stable
       periodic solution followed down in speed until it disappears (seed §4; True 2013, "Multiple
       attractors and critical parameters and how to find them numerically: the right, the wrong
       and the gambling way", Vehicle System Dynamics 51(3), 443–459, who warns that each
       coexisting attractor must be followed). A run *keeps
       the cycle* when it is sustained (below) and its reported amplitudes moved by less than
       :data:`SAME_CYCLE_TOL` of the cycle's largest; the branch then goes on from it.
    2. **Smaller steps, then bisection.** Where a step loses the cycle, the branch goes back to
       the last cycle and comes down in steps of ``step / REFINE`` (:data:`REFINE`); where one of
       those loses it, the last step is bisected to ``tol`` [m/s], each trial started from the
       cycle at the lowest speed that kept it (:func:`railhunt.dynamics.ramp.bisect_saddle_node`,
       the seed's refinement of a ramp's estimate). The end bracket is (highest speed
       without the cycle, lowest with it).
    3. **Every cycle met.** A step or a trial that lost the cycle but is sustained has landed on
       another one (on the Cooperrider car, both bogies' cycle on the rear bogie's): it starts a
       branch of its own. So does every sustained cycle of the perturbed starts
       (:func:`perturbed_starts`: every wheelset, each bogie alone, the bogies opposite) at every
       :data:`PROBE_EVERY`-th speed of the grid from ``v_start`` down to ``v_stop`` (coexisting
       attractors, as :func:`railhunt.dynamics.bifurcation.bifurcation_diagram` starts its runs
       on and off the cycle). A cycle that a branch's run at the same speed already has (within
       :data:`MATCH_TOL`) is not followed again; a branch that meets another one at a grid speed
       stops there ("joins"). At most ``max_branches`` are followed.
    4. **The answer**: the lowest end over the branches; its midpoint, the bracket, which bodies
       hunt on that cycle, and every branch's end bracket.

    **Sustained** means: a wheelset's oscillation (half the peak-to-peak lateral motion) over the
    last ``window`` [s] exceeds ``threshold`` [m] (:data:`HUNTING_THRESHOLD`, 0.1 mm) and is
    *settled*, within :data:`SETTLED_TOL` (2 %) of that over the window before. A run above the
    threshold that has not settled is continued by ``duration`` at a time, up to ``max_duration``
    (default :data:`MAX_DURATION_FACTOR` × ``duration``); one still unsettled then counts as a
    cycle (a vehicle that may still hunt is taken to hunt) and, if it is the lowest, the result
    says so. Just past the end of a cycle (a fold) the motion lingers for ~π/sqrt(c δ) at a
    distance δ from it (Strogatz 2015, §4.3); measured on the Cooperrider car, runs started on the
    cycle 0.05–0.1 m/s below its end collapse within 4–8 s, well inside the 10–40 s runs.

    Parameters
    ----------
    model : VehicleModel
    v_start, v_stop : float
        Highest and lowest speed of the search [m/s]; ``v_start`` above the linear critical speed
        starts on the large cycle.
    step, tol : float
        Grid step and bisection tolerance [m/s].
    duration, window : float
        Length of a run and of its averaging window [s].
    threshold : float
        Oscillation amplitude of a wheelset above which it hunts [m].
    x0 : ndarray, optional
        Start of the first branch at ``v_start`` (default the perturbed equilibrium).
    probes : bool
        Look for other cycles by perturbed starts (False: only the branch from ``v_start`` and the
        cycles its runs land on).
    linear_speed : float, optional
        The linear critical speed [m/s], to check the result against.
    progress : callable, optional
        ``progress(speed, trial)`` after each run.

    Returns
    -------
    NonlinearCriticalSpeed
        status "ok", "warning" (:func:`result_checks`: the result contradicts itself) or "failed".
    """
    for name, v in (("v_start", v_start), ("v_stop", v_stop), ("step", step), ("tol", tol), ("duration", duration),
                    ("window", window), ("threshold", threshold)):
        if not (np.isfinite(v) and v > 0):
            raise RailhuntInputError(f"{name} must be positive, got {v!r}")
    if not v_stop < v_start:
        raise RailhuntInputError(f"v_stop must be below v_start, got {v_stop:g} and {v_start:g} m/s")
    t0 = time.perf_counter()
    names = leading_bodies(model)
    settings = dict(duration=float(duration), window=float(window), threshold=float(threshold),
                    max_duration=max_duration, dt=dt)
    search = _BranchSearch(model, names, v_start=float(v_start), v_stop=float(v_stop), step=float(step),
                           tol=float(tol), settings=settings, max_branches=max_branches, progress=progress)
    starts = perturbed_starts(model)
    first = "every wheelset"
    if probes and x0 is None and RC.enabled():
        # the first runs of every trial from a perturbed start are independent of the search: one
        # ensemble computes them into the run cache, where the trials below find them (bit-identical)
        grid = v_start - step * PROBE_EVERY * np.arange(int((v_start - v_stop) // (step * PROBE_EVERY)) + 1)
        pairs = [(float(u), pert) for u in grid for pert in starts.values()]
        run_many(model, [u for u, _ in pairs], float(duration), perturbations=[p for _, p in pairs], dt=dt)
    tr = search.trial(v_start, x0=x0) if x0 is not None else search.trial(v_start, perturbation=starts[first])
    search.start(v_start, tr, f"{'the given state' if x0 is not None else 'perturbed start ' + repr(first)} at "
                              f"{v_start:.2f} m/s")
    search.drain()
    if probes:
        grid = v_start - step * PROBE_EVERY * np.arange(int((v_start - v_stop) // (step * PROBE_EVERY)) + 1)
        for u in grid:
            for label, pert in starts.items():
                if u == v_start and label == first and x0 is None:
                    continue
                tr = search.trial(float(u), perturbation=pert)
                search.start(float(u), tr, f"perturbed start {label!r} at {u:.2f} m/s")
                search.drain()
    used = dict(duration_s=float(duration), window_s=float(window), threshold_m=float(threshold),
                max_duration_s=float(MAX_DURATION_FACTOR * duration if max_duration is None else max_duration),
                step_m_s=float(step), tol_m_s=float(tol), v_start_m_s=float(v_start), v_stop_m_s=float(v_stop),
                settled_tol=SETTLED_TOL, same_cycle_tol=SAME_CYCLE_TOL)
    res = NonlinearCriticalSpeed(model.name, "ok", "", math.nan, (math.nan, math.nan), search.branches, names,
                                 settings=used, n_runs=search.n_runs, simulated_s=search.simulated_s)
    ended = [b for b in search.branches if b.joins is None]
    listed = "; ".join(b.describe() for b in search.branches)
    more = (f"; {search.not_followed} more cycle(s) not followed (max_branches {max_branches})"
            if search.not_followed else "")
    survivors = [b for b in ended if b.end == "survives"]
    if not ended:
        res.status, res.message = "failed", (f"failed: no sustained cycle at {v_start:g} m/s"
                                             + (" nor from the perturbed starts" if probes else ""))
        if search.stopped:
            first = max(search.stopped, key=lambda tr: tr.speed)
            res.message += (f"; {len(search.stopped)} of {search.n_runs} runs stopped (at {first.speed:.2f} m/s: "
                            f"{first.message})")
    elif survivors:
        b = min(survivors, key=lambda b: b.bracket[1])
        res.status, res.lowest, res.bracket = "failed", b.index, b.bracket
        res.message = (f"failed: the cycle of branch {b.index} survives down to {b.bracket[1]:.2f} m/s, the lower "
                       f"end of the search: the nonlinear critical speed lies below it; {listed}{more}")
    else:
        b = min(ended, key=lambda b: b.bracket[1])
        res.lowest, res.bracket = b.index, b.bracket
        res.critical_speed, res.uncertainty = b.end_speed, 0.5 * (b.bracket[1] - b.bracket[0])
        res.message = (f"the lowest sustained cycle ({'+'.join(b.bodies)} hunting) ends between "
                       f"{b.bracket[0]:.2f} and {b.bracket[1]:.2f} m/s ({b.end} below); {len(search.branches)} "
                       f"branch(es): {listed}{more}")
    res.checks = result_checks(res, linear_speed)
    if np.isfinite(res.critical_speed):
        res.checks += bracket_steps_not_shown(search.trials, res.bracket)
    if res.status != "failed":
        res.status = "warning" if res.checks else "ok"
        res.message = f"{res.status}: {res.message}"
    if res.checks:
        res.message += ". Contradictions: " + "; ".join(res.checks)
    res.message += steps_not_shown_note(search.trials)
    res.wall_s = time.perf_counter() - t0
    return res


def _step_not_shown(run) -> bool:
    return run.step is not None and run.step.unshown


def bracket_steps_not_shown(runs, bracket) -> list[str]:
    """The contradiction of a speed bracketed by runs whose automatic step's accuracy is not shown:
    the bracket's two ends are the runs the answer rests on (a run elsewhere only starts the next
    one, whose own settling forgets its error), so their steps must be shown."""
    ends = [r for r in runs if any(abs(r.speed - b) < 1e-9 for b in bracket) and _step_not_shown(r)]
    if not ends:
        return []
    return ["the automatic step's accuracy is not shown at the bracket's end(s) "
            + ", ".join(f"{v:.2f}" for v in sorted({r.speed for r in ends})) + " m/s (give --dt, or check with a "
            "smaller one)"]


def steps_not_shown_note(runs) -> str:
    """The note a study's message ends with when some of its runs' automatic steps failed their
    check ("" when none did)."""
    bad = sorted({r.speed for r in runs if _step_not_shown(r)})
    if not bad:
        return ""
    return (f"; the automatic step's accuracy is not shown at {len(bad)} speed(s) ("
            + ", ".join(f"{v:g}" for v in bad) + " m/s: dt and dt/2 disagree beyond the check's tolerance)")


#: Which eigenvalues count for the linear critical speed of a vehicle (and its Hopf point, in
#: studies/vehicle_continuation.py): |Re λ| ≤ neutral_tol·|λ| [-] is an undamped mode (a sticking
#: friction element, the Cooperrider frames' pitch), and modes below min_frequency_hz [Hz] are not
#: hunting (dynamics.linear.linear_critical_speed).
LINEAR_MODE_FILTER = {"neutral_tol": 1e-6, "min_frequency_hz": 0.5}


def linear_stability(model: VehicleModel, v_lo: float, v_hi: float, *, n_grid: int = 31,
                     xtol: float = 1e-3) -> LinearStabilityResult:
    """Linear critical speed: eigenvalues of the assembled right-hand side at the static
    equilibrium (friction states sticking), undamped modes ignored."""
    names = [s[0] for s in model.state_table()]
    x_lo = model.static_equilibrium(speed=v_lo)

    def jac(v):
        x0 = model.static_equilibrium(speed=v, start=x_lo)     # the same start at every speed: order-free
        return jacobian(K.vehicle_rhs, x0, model.args([0.0], [v]))

    res = linear_critical_speed(jac, v_lo, v_hi, n_grid=n_grid, xtol=xtol, state_names=names, **LINEAR_MODE_FILTER)
    res.state_kinds = model.state_kinds()
    if res.mode is not None and np.size(res.mode):
        # the body and the state by one criterion, the coordinate that moves most: the largest
        # participation factor may be another body's (the coach: wheelset2 moves most, wheelset1_yaw
        # participates most) or a friction state's (the Y25: K_primary_ws4_left_y) [N]
        res.dominant_body = mode_body(res.mode, names, res.state_kinds) or ""
        res.dominant_state = mode_coordinate(res.mode, names, res.state_kinds) or res.dominant_state
    if res.status == "ok":
        res.message = (f"ok: critical speed {speed_text(res.critical_speed, 2)}, {res.frequency_hz:.2f} Hz, "
                       f"mode dominated by {body_name(res.dominant_body) if res.dominant_body else 'no body'}"
                       + (f" ({res.dominant_state}, the coordinate that moves most)" if res.dominant_state else ""))
    return res
