"""The second saddle node of any assembled vehicle: where the small cycle born at the linear
critical speed ends and the vehicle jumps to its large (flange) cycle (seed §4.1).

The small cycle is entered from a small perturbation just above the linear critical speed and
carried up in speed by constant-speed runs, each from the state the one before ended in (a ramp in
steps), until a wheelset reaches its flange: the jump. The walk passes the fold late (the cycle
lingers past it), so the fold behind the jump is then bracketed by escape times: runs started on the small cycle (the state the walk had at a lower speed, before
the jump) escape to the flange or stay within ``escape_duration``; the highest speed that stays and
the lowest that escapes are bisected, and the bracket is widened by the resolution of a survival of
that length, from the escape times T (past a fold 1/T² grows linearly with the speed: Strogatz
2015, §4.3).

Why escape times and not survival runs of fixed length: just past a fold the cycle lingers for
T ≈ π/sqrt(c (V − V_fold)) (Strogatz 2015, §4.3), and c can be small. On the Y25 (measured: from
a ramp's states the small cycle escapes after 29, 34, 42 and 150 s at 54.8, 54.5, 54.0 and
53.0 m/s, c ≈ 0.004 1/(s² m/s)) a constant-speed run of 25 s cannot tell a cycle from one
lingering 2 m/s past its fold.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from railhunt.dynamics.ramp import escape_resolution
from railhunt.studies import step as S
from railhunt.studies.vehicle_hunting import DEFAULT_DT, leading_bodies, run
from railhunt.vehicle.model import VehicleModel

#: A wheelset is on its flange where the contact angle of its table exceeds this [rad]: S1002 on
#: UIC60 (the Y25, the two-axle wagon) from 4.85 mm, the Cooperrider car's profiles from 7.47 mm;
#: the tread's angles are a few degrees, the flange's up to 70°.
#: railhunt.studies.formulations.flange_contact_onset puts the Y25's flange contact from 4.5 mm; its
#: large cycle reaches 6.1-6.3 mm.
FLANGE_ROOT_ANGLE = math.radians(10.0)
#: The walk's speed steps [m/s] and run length [s]: 0.5 m/s per 10 s, a ramp of 0.05 m/s². A ramp
#: lags a fold by about 2.3 (rate²/c)^(1/3) (Haberman 1979): on the Y25 (c ≈ 0.0035 1/(s² m/s))
#: 2–3 m/s at 0.05 m/s², so the walk still jumps below 1.5 × its linear critical speed.
WALK_STEP = 0.5
WALK_DURATION = 10.0
#: Settling of the small start just above the linear critical speed [s] (the seed's runs: 25 s).
WALK_SETTLE = 25.0
#: The escape runs start from the walk's state at least this long before the jump [s] (near its
#: end the small cycle's basin is thin).
BEFORE_JUMP = 2.0


def flange_reach(model: VehicleModel) -> float | None:
    """Smallest |y| [m] at which a wheel of any wheelset meets its flange (contact angle at least
    :data:`FLANGE_ROOT_ANGLE`, either side); None where no table has a flange."""
    out = []
    for i in range(model.n_wheelsets):
        for side in (0, 1):
            y, angle = S.contact_angles(model, i, side)
            towards = (y > 0.0) if side == 0 else (y < 0.0)
            hit = np.nonzero(towards & (np.abs(angle) >= FLANGE_ROOT_ANGLE))[0]
            if hit.size:
                out.append(float(np.min(np.abs(y[hit]))))
    return min(out) if out else None


@dataclass
class SecondSaddleNode:
    """Where the small cycle ends (the second saddle node) and the vehicle jumps to the large one.

    ``status``: "ok" (bracketed), "none" (no jump below ``v_max``, or no small cycle: the small start
    reaches the flange at once, or the centred motion is stable below ``v_max``), "unrefined" (the
    jump was seen, the escape runs did not bracket it).
    """

    vehicle: str
    speed: float
    uncertainty: float
    jump_speed: float                 # [m/s] where the walk up reached the flange
    bracket: tuple = (math.nan, math.nan)
    escapes: dict = field(default_factory=dict)     # speed [m/s] → escape time [s]
    walk: list = field(default_factory=list)        # (speed [m/s], largest wheelset |y| [m]) of the walk up
    status: str = "ok"
    message: str = ""
    wall_s: float = 0.0
    n_runs: int = 0                   # runs made: the small start, the walk up and the escape runs
    simulated_s: float = 0.0          # their simulated time [s]

    def summary(self) -> dict:
        def num(v):
            return float(v) if v is not None and np.isfinite(v) else None

        return {"saddle_node_upper_runs": self.n_runs, "saddle_node_upper_simulated_s": self.simulated_s,
                "saddle_node_upper_m_s": num(self.speed), "saddle_node_upper_uncertainty_m_s": num(self.uncertainty),
                "saddle_node_upper_jump_m_s": num(self.jump_speed), "saddle_node_upper_status": self.status,
                "saddle_node_upper_message": self.message}

    def to_xarray(self):
        import xarray as xr

        v = np.array([w[0] for w in self.walk], dtype=float)
        y = np.array([w[1] for w in self.walk], dtype=float)
        return xr.Dataset({"walk_max_y": ("walk_speed", y, {"units": "m", "long_name": "largest wheelset |y| per run"})},
                          coords={"walk_speed": ("walk_speed", v, {"units": "m/s"})},
                          attrs={k: ("" if val is None else val) for k, val in self.summary().items()}
                          | {"vehicle": self.vehicle})


def small_cycle_start(model: VehicleModel, onset) -> tuple | None:
    """Where a perturbed start hunts on a small cycle below the flange, from the runs of an onset
    study (:class:`railhunt.studies.vehicle_onset.HuntingOnset`): (speed [m/s], state, words) of its
    lowest hunting run if that one's wheelsets stay below :func:`flange_reach` (the seed §4.1: a
    5 mm start hunts on a small cycle from 20.9 m/s and jumps to the large one at 24.1 m/s); None
    where it reaches the flange or stops there (the start goes from rest straight to the large
    cycle, as the corrected Y25's does from 26 m/s), or nothing hunts."""
    if onset is None or not np.isfinite(onset.bracket[1]):
        return None
    hi = [tr for tr in onset.trials if tr.speed == onset.bracket[1] and tr.sustained and tr.state is not None]
    reach = flange_reach(model) if hi else None
    if reach is None:
        return None
    tr = hi[0]
    cols = [model.index(f"{w.name}_y") for w in model.description.wheelsets]
    # the reported amplitudes (max |y| over the last window, the onset's names) and the end state
    ws = {f"{w.name}_y" for w in model.description.wheelsets}
    amps = [float(a) for n, a in zip(leading_bodies(model), tr.amplitudes) if n in ws]
    y = max(amps + [float(np.max(np.abs(tr.state[cols])))])
    if not y < reach:
        return None
    return float(tr.speed), tr.state.copy(), f"the start {onset.start} hunts on"


def _max_wheelset_y(model, r) -> float:
    cols = [model.index(f"{w.name}_y") for w in model.description.wheelsets]
    return float(np.max(np.abs(r.states[:, cols]))) if r.status == "ok" else math.inf


def second_saddle_node(model: VehicleModel, linear_speed: float, *, v_max: float | None = None,
                       small: float = 1e-4, step: float = WALK_STEP, duration: float = WALK_DURATION,
                       settle: float = WALK_SETTLE, escape_duration: float = 120.0, tol: float = 0.1,
                       dt: float | None = DEFAULT_DT, start=None, progress=None) -> SecondSaddleNode:
    """The second saddle node of ``model`` above its linear critical speed ``linear_speed`` [m/s].

    Parameters
    ----------
    v_max : float, optional
        Highest speed searched [m/s] (default 1.5 × ``linear_speed``; the Y25: 59.5 m/s, above
        the seed's sweep, which ends at 57 m/s).
    small : float
        Lateral displacement of every wheelset of the small start [m] (on the tread), at
        ``linear_speed`` + 1 m/s.
    step, duration, settle : float
        The walk up: speed step [m/s], run length [s], settling of the small start [s].
    escape_duration, tol : float
        Longest escape run [s]; width of the bisection [m/s].
    dt : float, optional
        Fixed step of every run [s] (default automatic).
    start : (float, ndarray, str), optional
        (speed [m/s], state, words) of a small cycle to walk up from instead of the small start at
        ``linear_speed`` + 1 m/s: where a perturbed start hunts below the flange (the seed's
        picture, :func:`small_cycle_start`; the Y25's corrected wagon goes from rest straight to
        the flange instead).
    progress : callable, optional
        ``progress(label)``.
    """
    t0 = time.perf_counter()
    say = progress or (lambda s: None)
    if v_max is None:
        v_max = (1.5 * linear_speed if np.isfinite(linear_speed) else
                 1.5 * float(start[0]) if start is not None else None)
    res = SecondSaddleNode(model.name, math.nan, math.nan, math.nan, status="none")

    def counted(model, speed, duration, **kw):     # every run counted, with the time it simulated
        r = run(model, speed, duration, **kw)
        res.n_runs += 1
        res.simulated_s += float(r.t[-1] - r.t[0]) if len(r.t) else 0.0
        return r

    onset = flange_reach(model)
    if start is None and (not np.isfinite(linear_speed) or not linear_speed + 1.0 < v_max):
        res.message = (f"none: the centred motion is stable up to {v_max:g} m/s, so no small cycle is born below it"
                       if np.isfinite(v_max or math.nan) else "none: no linear critical speed")
        return res
    if onset is None:
        res.message = "none: no contact table has a flange (no large cycle to jump to)"
        return res
    if start is None:
        v0 = linear_speed + 1.0
        pert = {f"{w.name}_y": small for w in model.description.wheelsets}
        say(f"second saddle node: the small start at {v0:.2f} m/s")
        r = counted(model, v0, settle, perturbation=pert, dt=dt)
        walk, states = [(v0, _max_wheelset_y(model, r))], [(v0, r.states[-1].copy())]
        what = (f"the small cycle born at the linear critical speed {linear_speed:.2f} m/s ({1e3 * small:g} mm start "
                f"at {v0:.2f} m/s, walked up by {step:g} m/s every {duration:g} s)")
    else:
        v0, x = float(start[0]), np.asarray(start[1], dtype=float)
        cols = [model.index(f"{w.name}_y") for w in model.description.wheelsets]
        walk, states = [(v0, float(np.max(np.abs(x[cols]))))], [(v0, x.copy())]
        what = (f"the small cycle {start[2] if len(start) > 2 else 'given'} at {v0:.2f} m/s (walked up by {step:g} m/s "
                f"every {duration:g} s)")
    if walk[0][1] >= onset:
        res.message = (f"none: the {1e3 * small:g} mm start at {v0:.2f} m/s reaches the flange ({1e3 * onset:.2f} mm) "
                       f"at once: no small cycle to follow (the Hopf point is subcritical)")
        res.walk, res.wall_s = walk, time.perf_counter() - t0
        return res
    v, jump = v0, math.nan
    while v + step <= v_max + 1e-9:
        v += step
        say(f"second saddle node: walk up, {v:.2f} m/s")
        r = counted(model, v, duration, x0=states[-1][1], dt=dt)
        walk.append((v, _max_wheelset_y(model, r)))
        if walk[-1][1] >= onset:
            jump = v
            break
        states.append((v, r.states[-1].copy()))
    res.walk, res.jump_speed = walk, jump
    if not math.isfinite(jump):
        res.message = f"none: {what} stays below the flange ({1e3 * onset:.2f} mm) up to {v:.2f} m/s"
        res.wall_s = time.perf_counter() - t0
        return res
    # starts on the small cycle: the walk's state at the speed nearest below, at least BEFORE_JUMP
    # before the jump (the run before the jump is duration long)
    keep = max(1, int(math.ceil(BEFORE_JUMP / duration)))
    usable = states[:max(1, len(states) - keep + 1)]

    def start_at(speed):
        below = [x for vv, x in usable if vv <= speed + 1e-9]
        return below[-1] if below else usable[0][1]

    escapes, evals = {}, []

    def escape_time(speed) -> float:
        say(f"second saddle node: escape run at {speed:.2f} m/s")
        t, x = 0.0, start_at(speed)
        while t < escape_duration - 1e-9:
            d = min(10.0, escape_duration - t)
            rr = counted(model, speed, d, x0=x, dt=dt)
            cols = [model.index(f"{w.name}_y") for w in model.description.wheelsets]
            y = np.max(np.abs(rr.states[:, cols]), axis=1)
            hit = np.nonzero(y >= onset)[0]
            if hit.size:
                return t + float(rr.t[hit[0]])
            if rr.status != "ok":
                return t + float(rr.t[-1])
            t += d
            x = rr.states[-1].copy()
        return math.inf

    def escapes_at(speed):
        te = escape_time(speed)
        evals.append((float(speed), math.isfinite(te)))
        if math.isfinite(te):
            escapes[float(speed)] = te
        return math.isfinite(te)

    hi, v = math.nan, jump - 0.25
    while v > v0 and escapes_at(v):
        hi, v = v, v - 0.5
    res.escapes = escapes
    if not math.isfinite(hi) and v > v0:
        # it stays on the small cycle 0.25 m/s below the jump: the walk's own escape at the jump
        # (from the small cycle one step below, within one run) bounds the fold above
        hi = jump
    if v <= v0:
        res.status, res.speed = "unrefined", jump
        res.message = (f"unrefined: {what} jumps to the flange near {jump:.2f} m/s; "
                       + f"it escapes at every speed down to {v0:.2f} m/s")
        res.wall_s = time.perf_counter() - t0
        return res
    lo = v
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if escapes_at(mid):
            hi = mid
        else:
            lo = mid
    # the bracket widened by the resolution of a survival of escape_duration
    c, resolution = escape_resolution(escapes, escape_duration)
    if not math.isfinite(c):
        resolution = hi - lo
    res.speed = 0.5 * (lo + hi) - 0.5 * resolution
    res.uncertainty = 0.5 * (hi - lo) + 0.5 * resolution
    res.bracket = (lo - resolution, hi)
    res.status = "ok"
    listed = ", ".join(f"{t:.0f} s at {vv:.2f}" for vv, t in sorted(escapes.items(), reverse=True)) or \
        f"one walk run at {jump:.2f}"
    res.message = (f"ok: {what} ends at {res.speed:.2f} ± {res.uncertainty:.2f} m/s: started on it, the vehicle "
                   f"escapes to the flange ({1e3 * onset:.2f} mm) after {listed} m/s and stays on the small one "
                   f"{escape_duration:g} s at {lo:.2f} m/s ("
                   + (f"a fold's bottleneck 1/T² ∝ V − V_fold, c = {c:.2g} 1/(s² m/s)" if math.isfinite(c) else
                      "fewer than two escape times: the bracket is widened by its own width")
                   + f"); the walk up jumped at {jump:.2f} m/s")
    res.wall_s = time.perf_counter() - t0
    return res
