"""The branch of hunting cycles of any assembled vehicle, the Y25 wagon included, by shooting and
pseudo-arclength continuation in the speed (issue 10), or at a fixed speed in one parameter
(:func:`vehicle_parameter_branch`), on :class:`~railhunt.vehicle.model.VehicleModel` by the names
and units of its states (`railhunt continue`).

One chain for every vehicle (issue 25): the start chosen automatically (:func:`auto_start`), the
corrector's failures at stable orbits carried on by simulation and a non-smooth fold bisected
by simulation (:func:`follow_by_simulation`), the branch's quality judged
(:func:`~railhunt.dynamics.continuation.branch_quality`). The map and the corrector follow from
one property of the model, its dry-friction states (:func:`branch_settings`). A checkpointed
branch is resumed on its own discrete map (:func:`resumed_shooting`); the unstable cycle between
rest and the large cycle is found by edge tracking (:mod:`railhunt.studies.edge_orbit`).
"""
from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field, replace

import numba
import numpy as np

from railhunt.dynamics.continuation import Branch, SpecialPoint, branch_quality, continue_periodic_orbits
from railhunt.dynamics.periodic import (NEUTRAL_FRICTION_RCOND, PeriodicOrbit, ShootingProblem, coordinate_section,
                                        crossing_states, find_periodic_orbit, section_crossings)
from railhunt.errors import RailhuntInputError
from railhunt.solver import integrate
from railhunt.studies import vehicle_hunting as H
from railhunt.studies.model_parameter import shooting_axis, vehicle_parameter
from railhunt.vehicle import kernel as K
from railhunt.vehicle.model import VehicleModel

#: Speed unit of the arclength [m/s], for every vehicle and the Y25 wagon: small, so that away from
#: folds a step is mostly a change of speed (measured on the wagon: with 1 m/s the corrector diverges
#: along secants dominated by the orbit's change).
SPEED_SCALE = 0.05
#: Smallest arclength step [-]. Measured on the Cooperrider car: where its leading wheelsets reach the
#: RSGEO table's contact jump at η = 7.36–7.37 mm (83.0–83.12 m/s) the branch has folds 0.002 m/s
#: apart, turning within ~1e-3 state scales; the step must get below that to turn with it.
DS_MIN = 1e-4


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


#: Coordinates that change sign in the vehicle's mirror image y → −y (with their rates).
MIRRORED = ("y", "roll", "yaw")
#: First-order states that the mirror image leaves alone.
MIRROR_FIXED_FIRST_ORDER = ("spin_rate",)


def _mirror_name(name: str) -> str:
    """The name of the state that the mirror image y → −y puts in the place of ``name``: left and
    right exchanged (e.g. ``K_primary_ws1_left_y`` and ``K_primary_ws1_right_y``)."""
    parts = name.split("_")
    swap = {"left": "right", "right": "left"}
    return "_".join(swap.get(p, p) for p in parts)


def mirror_symmetry(model: VehicleModel, rtol: float = 1e-9):
    """R (n, n), a signed permutation with f(Rx) = R f(x) for the vehicle's right-hand side, or None.

    R flips the lateral coordinates (y, roll, yaw and their rates) of every body and exchanges the
    states of left and right elements (a friction state K of a Kolsch element along y, or about
    roll or yaw, also changes sign; along x or z, or of a side bearer, it does not). None when a
    state named left or right has no partner or when the right-hand side is not equivariant (an
    asymmetric description, or a state the rule gets wrong): tested at the static equilibrium with
    every state perturbed at random by a tenth of a typical size.
    """
    kinds = model.state_kinds()
    names = [row[0] for row in model.state_table()]
    where = {n: k for k, n in enumerate(names)}
    sign = np.ones(model.n_state)
    perm = np.arange(model.n_state)
    for k, name in enumerate(names):
        other = _mirror_name(name)
        if other not in where:
            return None
        perm[k] = where[other]
        base = name[:-5] if name.endswith("_rate") and kinds[k] == 1 else name
        if kinds[k] == 2 and any(name.endswith(s) for s in MIRROR_FIXED_FIRST_ORDER):
            continue
        if any(base.endswith("_" + c) for c in MIRRORED):
            sign[k] = -1.0
    r = np.zeros((model.n_state, model.n_state))
    r[np.arange(model.n_state), perm] = sign
    v = 30.0
    x = model.static_equilibrium(speed=v)
    rng = np.random.default_rng(7)
    typical = np.where(kinds == 0, 1e-3, np.where(kinds == 1, 1e-2, 1e2))
    x = x + 0.1 * typical * rng.standard_normal(x.size)
    f = model.rhs(0.0, x, speed=v)
    fr = model.rhs(0.0, r @ x, speed=v)
    if not np.all(np.abs(fr - r @ f) <= rtol * (np.abs(f) + np.abs(fr)) + 1e-12):
        return None
    return r


def branch_mirror(model: VehicleModel, symmetric: bool | None):
    """R for a branch of symmetric orbits, or None for the full period.

    ``symmetric`` True: :func:`mirror_symmetry`, an input error if there is none; False: None;
    None (automatic): R where the vehicle is its own mirror image and has no dry-friction states
    (first-order states that R moves). On the Y25 wagon, whose Kolsch elements R exchanges left
    for right, the half-period map alone stopped at 17.83 m/s, 0.65 m/s above the fold that the
    full-period branch reaches (its corrector derailed at steps the full period takes); with its
    failed steps retried on the whole period it reaches the fold, but no sooner than the full
    period (measured 2026-12-22, docs/continuation.md), so there the full period is the default.
    """
    if symmetric is False:
        return None
    mirror = mirror_symmetry(model)
    if symmetric and mirror is None:
        raise RailhuntInputError(f"{model.name} is not its own mirror image: no symmetric orbits to follow")
    if symmetric is None and mirror is not None:
        moved = np.argmax(np.abs(mirror), axis=1) != np.arange(model.n_state)
        if np.any(moved & (model.state_kinds() == 2)):
            return None
    return mirror


def symmetric_counterpart(full: ShootingProblem, orbit, sym: ShootingProblem, p: float, *, tol: float,
                          max_iter: int = 25):
    """The orbit of the half-period map ``sym`` from the converged full-period ``orbit`` at ``p``,
    and whether it is the same cycle: converged, with the bodies' lateral positions (the
    observables of ``full``) within 1 % of their scales (the contact states ring at their own
    frequency and differ between the two maps by ~2 % of their small half amplitude; measured on
    the Cooperrider car at 83.6 m/s: 15 µm in wheelset 1, 2e-3 of its motion)."""
    orbit_s = find_periodic_orbit(sym, orbit.state, orbit.period, p, tol=tol, max_iter=max_iter)
    obs = full.obs_matrix
    same = orbit_s.status == "ok" and float(np.max(np.abs(obs @ (orbit_s.state - orbit.state))
                                                   / (np.abs(obs) @ full.scale))) < 1e-2
    return orbit_s, bool(same)


def rate_scales(model: VehicleModel, scale, period: float) -> np.ndarray:
    """Arclength scales: every rate at least 2π/T times its coordinate's scale [state units].

    A rate is measured against the motion at the orbit's own frequency, not against the ringing
    of a wheelset on its contact springs: on the Cooperrider car the vertical rate of wheelset 3 at
    the section point moves by its whole half amplitude (2.8e-4 m/s) between orbits 0.01 m/s
    apart, where its leading wheelset passes the contact table's ripple, and would make the
    arclength (and the turning-angle guard) follow that ringing.
    """
    out = np.asarray(scale, dtype=float).copy()
    kinds = model.state_kinds()
    names = [r[0] for r in model.state_table()]
    omega = 2.0 * math.pi / period
    for k, name in enumerate(names):
        if kinds[k] == 1 and name.endswith("_rate") and name[:-5] in names:
            out[k] = max(out[k], omega * out[names.index(name[:-5])])
    return out


def vehicle_shooting(model: VehicleModel, *, period: float, section_state: str, scale, dt: float,
                     stability_tol: float = 0.01, fd: str = "central", workers: int = 1,
                     symmetry=None, parameter=None) -> ShootingProblem:
    """The shooting problem of a vehicle's hunting cycles, parameter the speed V [m/s].

    ``stability_tol``: multipliers within this of the unit circle count as neutral. Measured on the
    Cooperrider car: its frames' pitch modes are undamped (the primary dampers are zero) and come
    out of the finite-difference monodromy of the RK4 map at |μ| = 1.0009–1.0014 (angle ±2.77 rad
    at 90 m/s = 7.93 Hz × the period), which 1e-3 would call unstable.

    ``symmetry``: R from :func:`mirror_symmetry` to seek the symmetric orbits x(t + T/2) = R x(t)
    by the half-period map (:class:`~railhunt.dynamics.periodic.ShootingProblem`); None: the full period.

    ``parameter``: continue in this parameter of the description at its fixed speed
    (:func:`railhunt.studies.model_parameter.vehicle_parameter`) instead of the speed.
    """
    n = model.n_state
    table = model.state_table()
    names = [r[0] for r in table]
    section = coordinate_section(n, names.index(section_state), 0.0, f"{section_state} = 0")
    split = model.p[K.G_NK] > 0 and model.friction
    fixed = [int(model.assembly.iw[i, K.IW_PITCH]) for i in range(model.n_wheelsets) if model.assembly.iw[i, K.IW_PITCH] >= 0]

    args_of, p_scale, p_name, p_unit = shooting_axis(model, parameter, SPEED_SCALE)
    return ShootingProblem(K.vehicle_rhs, args_of, n, section, n_steps=int(math.ceil(period / dt)),
                           hook=K.vehicle_friction_hook if split else None,
                           start=split_start if split else K.vehicle_rate_start, check=K.vehicle_check,
                           fixed=fixed, scale=scale, parameter_scale=p_scale, fd=fd, state_names=names,
                           state_units=[r[1] for r in table], workers=workers, parameter_name=p_name,
                           parameter_unit=p_unit, observables=observables(model), stability_tol=stability_tol,
                           symmetry=symmetry, arclength_scale=rate_scales(model, scale, period),
                           stop_reasons=H.stop_reasons(model))


# -- the branch from a settled cycle: one chain for every vehicle ----------------------------------
#
# The numerical settings of the map follow from one property of the model: whether it has
# dry-friction states (:func:`dry_friction`). Such a map is non-smooth (stick–slip transitions
# enter the orbits), and the settings below were measured on the Y25 wagon
# (docs/continuation.md); a vehicle without them keeps the settings measured on the Cooperrider car.

#: Flow map of a vehicle with dry-friction states per wheel–rail formulation: (method, step [s]).
#: The elastic wheels lift off and strike the rail several times per period (peak normal forces
#: of 100–400 kN on the Y25 at 22–30 m/s); the split scheme at its usual 0.8 ms steps does not
#: resolve these impacts (its flow map jumps: finite differences grow like 1/step), RK4 with the
#: rate form of the friction law at 0.14 ms does (measured on the Y25 at 30 m/s: the period within
#: 5e-6 and the amplitudes within 2e-5 of RK4 at 25 µs, the largest nontrivial multipliers within
#: 2e-4 at 30 m/s and 1.7e-3 at 20 m/s, against a stability margin of 0.02;
#: tests/test_continuation_chain.py::test_the_wagon_orbit_converges_in_the_map_step). A doubt:
#: the step is the Y25's; a stiffer vehicle with dry friction would need its own check.
FRICTION_FLOW = {"rigid": ("rk4_split", 8e-4), "elastic": ("rk4", 1.4e-4)}
#: Corrector tolerance (scaled residual) of a vehicle with dry-friction states per contact law:
#: Newton's method on the Y25 with the Hunt–Crossley contact reaches 1e-5–1e-4; with the
#: Kelvin–Voigt contact, whose force jumps when a wheel lands, it stalls at ~1e-2 (2e-3 with the
#: residual scales of :func:`residual_scales`).
FRICTION_TOL = {"rigid": 1e-4, "hunt_crossley": 1e-4, "kelvin_voigt": 2e-3}
#: The same of a vehicle without them: the Cooperrider car's branches converge to 1e-8.
SMOOTH_TOL = 1e-6
#: Multipliers within this of the unit circle count as on it: on the Y25 the finite-difference
#: monodromy maps the flow direction onto itself only to ~30 % (0.02); the Cooperrider car's
#: undamped frame pitch modes come out at |μ| = 1.0009–1.0014 (0.01; :func:`vehicle_shooting`).
FRICTION_STABILITY_TOL = 0.02
SMOOTH_STABILITY_TOL = 0.01
#: Simulated time before the first orbit [s]: the Y25's settled motion repeats well enough for
#: Newton's method after 20 s, the Cooperrider car's after 10 s.
FRICTION_SETTLE = 20.0
SMOOTH_SETTLE = 10.0
#: Smallest arclength step with dry friction: a corner where a stick–slip transition enters the
#: orbit is not turned by smaller steps (it is passed by simulation, :func:`follow_by_simulation`).
FRICTION_DS_MIN = 0.05
#: Standard deviations of a state's return jitter on the settled motion that its residual may keep
#: (:func:`residual_scales`).
JITTER_SIGMAS = 5.0
#: Floor of a state's scale [its unit]: 0.1 mm, 0.1 mrad, … and, for a friction state (a force or
#: moment), 100 N: ~2–5 % of the Y25 elements' capacities F_D/2 (a floor of 10 N made Newton
#: chase residuals of a few newton-millimetres: measured at 24 m/s, stalled at 8e-5 in a pivot moment).
SCALE_FLOOR = 1e-4
FORCE_SCALE_FLOOR = 100.0
#: Where the perturbed vehicle comes to rest at the start speed (below the onset of hunting), the
#: branch is entered on the large cycle at this many times the start speed [-], then this many
#: times again (the Y25 from 20 m/s: at 30 m/s, above its onset of hunting at 26.1 m/s).
ENTER_FACTOR = 1.5
ENTER_TRIES = 2
#: Where the start orbit does not converge (the settled motion does not repeat: measured on the
#: Y25, period scatter 2.5e-4 s at 30 and 28 m/s against 4.5e-6 s at 29 m/s), the start moves
#: this far towards the end of the branch [m/s], from the motion settled before, up to
#: START_TRIES times.
START_STEP = 1.0
START_TRIES = 3
#: Where the residual scales take the settled motion's jitter (dry friction), a start whose settled
#: periods scatter by more than this fraction of the period [-] is not taken: its residual scales
#: would let a motion that does not repeat pass for an orbit. Measured on the Y25: 8.5e-4 and 3.7e-4
#: at 30 m/s (two settling runs), where the orbit accepted from the guess, with no Newton iteration,
#: led to unstable "orbits" 0.04 m/s on (multipliers 1.8–2.8) that no iteration corrected; 1.5e-5 at
#: 29 m/s and 2.5e-5 at 27 m/s, where the branch runs.
PERIOD_REPEAT = 1e-4


def dry_friction(model: VehicleModel) -> bool:
    """Whether the model has dry-friction states (Kolsch elements, friction on): its shooting map
    is then non-smooth where a stick–slip transition enters an orbit, and its stationary run
    sticks (its eigenvalues are those of a locked suspension)."""
    return bool(model.friction and model.p[K.G_NK] > 0)


def contact_law(model: VehicleModel) -> str:
    """"rigid" where no wheelset has the elastic contact (rigid, or a table's reference contact),
    else the normal damping law of the elastic ones ("hunt_crossley" or "kelvin_voigt"; the
    Kelvin–Voigt one if any has it)."""
    elastic = [ws for ws in model.description.wheelsets if ws.formulation == "elastic"]
    if not elastic:
        return "rigid"
    return "kelvin_voigt" if any(ws.normal_damping_law == "kelvin_voigt" for ws in elastic) else "hunt_crossley"


_LAW_WORDS = {"rigid": "rigid contact", "hunt_crossley": "Hunt–Crossley contact", "kelvin_voigt": "Kelvin–Voigt contact"}


@dataclass
class BranchSettings:
    """The map and corrector of a branch, chosen by :func:`branch_settings` (and printed).

    ``dt`` None: the step is chosen by the settling run (:func:`railhunt.studies.vehicle_hunting.run`,
    sized and checked by step doubling) and the map takes it.
    """

    method: str
    dt: float | None
    tol: float
    stability_tol: float
    settle: float
    predictor: str
    fd: str
    friction: bool
    law: str
    chosen: list = field(default_factory=list)

    def describe(self, dt: float | None = None) -> str:
        """One line: the map, the settling, the tolerances, and which of them were automatic."""
        h = self.dt if dt is None else dt
        step = "automatic step" if h is None else f"{1e3 * h:.3g} ms"
        auto = f" (automatic: {', '.join(self.chosen)})" if self.chosen else ""
        return (f"map {self.method} at {step}, settled {self.settle:g} s, corrector tolerance {self.tol:g}, "
                f"multipliers resolved to ±{self.stability_tol:g}, {self.predictor} predictor; "
                f"{_LAW_WORDS[self.law]}" + ("" if self.friction else ", no dry friction") + auto)

    def corrector(self) -> dict:
        """Keywords of :func:`~railhunt.dynamics.continuation.continue_branch`: with dry friction the
        chord method (the last orbit's Jacobian throughout: on the piecewise-smooth map Newton's
        method converges only linearly anyway, and a chord iteration costs one run instead of one
        per unknown), else Newton/Broyden."""
        if self.friction:
            return {"broyden_iter": -1, "max_corrector": 60, "fast_iter": 20, "slow_iter": 40,
                    "measure_every": 4, "max_turn_deg": 60.0}
        return {}


def branch_settings(model: VehicleModel, *, method: str | None = None, dt: float | None = None,
                    tol: float | None = None, stability_tol: float | None = None, settle: float | None = None,
                    predictor: str | None = None) -> BranchSettings:
    """The settings of a vehicle's branch: the given ones, the rest chosen by :func:`dry_friction`
    and :func:`contact_law` (:data:`FRICTION_FLOW`, :data:`FRICTION_TOL`, …); ``chosen`` names the
    automatic ones. An option that makes no sense for the model is an input error naming why."""
    friction = dry_friction(model)
    law = contact_law(model)
    chosen = []
    if method is not None and method not in ("rk4_split", "rk4"):
        raise RailhuntInputError(f"method must be rk4_split or rk4, got {method!r}")
    if method == "rk4_split" and not friction:
        raise RailhuntInputError(f"method rk4_split solves dry-friction states implicitly; {model.name} has none "
                                 "(its map is plain rk4)")
    if predictor is not None and predictor not in ("tangent", "secant"):
        raise RailhuntInputError(f"predictor must be tangent or secant, got {predictor!r}")
    for name, v in (("dt", dt), ("tol", tol), ("stability_tol", stability_tol), ("settle", settle)):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise RailhuntInputError(f"{name} must be a positive number, got {v!r}")
    if friction:
        m0, dt0 = FRICTION_FLOW["rigid" if law == "rigid" else "elastic"]
        if method is None:
            method = m0
            chosen.append(f"{m0} for the {'rigid' if law == 'rigid' else 'elastic'} contact with dry friction")
        if dt is None:
            dt = dt0 if method == m0 else (8e-4 if method == "rk4_split" else 5e-5)
            chosen.append(f"step {1e3 * dt:.3g} ms")
        if tol is None:
            tol = FRICTION_TOL[law]
            chosen.append(f"tolerance {tol:g} ({_LAW_WORDS[law]})")
    else:
        method = method or "rk4"
        if dt is None:
            chosen.append("step sized and checked by the settling run")
        if tol is None:
            tol = SMOOTH_TOL
            chosen.append(f"tolerance {tol:g}")
    if stability_tol is None:
        stability_tol = FRICTION_STABILITY_TOL if friction else SMOOTH_STABILITY_TOL
        chosen.append(f"multipliers to ±{stability_tol:g}")
    if settle is None:
        settle = FRICTION_SETTLE if friction else SMOOTH_SETTLE
        chosen.append(f"settling {settle:g} s")
    return BranchSettings(method=method, dt=None if dt is None else float(dt), tol=float(tol),
                          stability_tol=float(stability_tol), settle=float(settle), predictor=predictor or "tangent",
                          fd="forward" if friction else "central", friction=friction, law=law, chosen=chosen)


def fixed_states(model: VehicleModel) -> list[int]:
    """States held fixed on an orbit: the wheelsets' spin angles (cyclic: only their rates enter
    the forces, and the angles grow along a cycle because steady rolling has a small creepage)."""
    iw = model.assembly.iw
    return [int(iw[i, K.IW_PITCH]) for i in range(model.n_wheelsets) if iw[i, K.IW_PITCH] >= 0]


def state_scales(model: VehicleModel, states) -> np.ndarray:
    """Half the peak-to-peak motion of every state over ``states`` (k, n), at least
    :data:`SCALE_FLOOR` or, for a friction state (unit N or N m), :data:`FORCE_SCALE_FLOOR`."""
    half = 0.5 * np.ptp(np.asarray(states), axis=0)
    floor = np.array([FORCE_SCALE_FLOOR if row[1] in ("N", "N m") else SCALE_FLOOR for row in model.state_table()])
    return np.maximum(half, floor)


def residual_scales(scale, jitter, tol: float) -> np.ndarray:
    """Scale of every state's periodicity equation: its scale, or its jitter's allowance if larger.

    A state i counts as periodic when |φ_i(x0) − x0_i| ≤ max(tol·scale_i, k·jitter_i), k =
    :data:`JITTER_SIGMAS`, jitter_i the standard deviation of the state at the section over the
    settled simulation: no orbit is asked to repeat better than the settled motion repeats itself.
    Measured on the Y25: its vertical and friction states (wheel lift-off and impacts) jitter by
    1–3 % of their half amplitudes from period to period, and Newton's method on them stalls at
    that level, while the lateral states repeat to ~1e-4. Used where the map is non-smooth (dry
    friction); a smooth map's orbits are asked to repeat to ``tol`` of their scales.
    """
    return np.maximum(np.asarray(scale, dtype=float), JITTER_SIGMAS * np.asarray(jitter, dtype=float) / float(tol))


def section_state(model: VehicleModel, states, friction: bool) -> str:
    """The phase condition's state (through zero, upwards) for the settled motion ``states``.

    With dry friction: the lateral displacement of the leading frame (a body other than a
    wheelset among :func:`~railhunt.studies.vehicle_hunting.leading_bodies`) that moves most,
    the first within half of the largest: the frame crossing the track centre. Not its lateral
    velocity through zero (the extreme of the motion): there the leading wheels are in flange
    contact and the elastic wheelsets bounce, and on the Y25 the settled motion's return to that
    section jitters 10–20 times more (at 22 m/s, RK4 at 5e-5 s: period ±1e-4 s against ±1e-5 s).
    Without: the lateral velocity of the leading body that moves most (measured on the
    Cooperrider car, whose contact is rigid).
    """
    names = H.leading_bodies(model)
    half = {n: 0.5 * float(np.ptp(states[:, model.index(n)])) for n in names}
    if not friction:
        return f"{max(names, key=half.get)}_rate"
    wheelsets = {f"{w.name}_y" for w in model.description.wheelsets}
    frames = [n for n in names if n not in wheelsets] or names
    top = max(half[n] for n in frames)
    return next(n for n in frames if half[n] >= 0.5 * top)


@dataclass
class Settled:
    """A settling run on the flow map's own integrator: samples ``t`` [s], ``states``, its step ``dt`` [s]."""

    t: np.ndarray
    states: np.ndarray
    dt: float
    message: str
    step_doubt: str = ""            # the automatic step's note where its check did not show its accuracy
    status: str = "ok"

    def oscillation(self, model: VehicleModel, last: float) -> float:
        """Largest half peak-to-peak lateral motion of a wheelset over the last ``last`` seconds [m]."""
        w = self.t >= self.t[-1] - last
        idx = [int(model.assembly.iw[i, K.IW_Y]) for i in range(model.n_wheelsets)]
        return float(np.max(0.5 * np.ptp(self.states[w][:, idx], axis=0)))

    def hunts(self, model: VehicleModel, last: float) -> bool:
        return self.oscillation(model, last) > H.HUNTING_THRESHOLD


def flow_run(model: VehicleModel, speed: float, duration: float, settings: BranchSettings, *, x0=None,
             perturb_y: float = 5e-3, dt: float | None = None) -> Settled:
    """A run of ``duration`` [s] at ``speed`` [m/s] from ``x0`` (default: the static equilibrium with
    every wheelset moved ``perturb_y`` [m] to the left on its rails) on the flow map's integrator
    and step (``dt``, else the settings'; None: sized and checked by the run), sampled every ~5 ms,
    so that its samples are states of the same discrete map. A run that stops (a wheelset off its
    contact table) is returned with its status and message (:func:`settle_run` raises instead)."""
    if x0 is None:
        x0 = model.place_wheelsets(model.static_equilibrium(speed=float(speed)), perturb_y)
    x0 = np.ascontiguousarray(x0, dtype=float).copy()
    dt = settings.dt if dt is None else dt
    if settings.method == "rk4" and settings.friction:
        # the rate form of the friction law by plain RK4: the map of FRICTION_FLOW["elastic"]
        save = max(1, math.ceil(5e-3 / dt - 1e-9))
        args = model.args([0.0], [float(speed)])
        K.vehicle_rate_start(0.0, x0, args)
        r = integrate(K.vehicle_rhs, x0, (0.0, float(duration)), method="rk4", dt=dt, save_every=save, args=args,
                      check=K.vehicle_check, stop_reasons=H.stop_reasons(model))
        t, x, status, message, doubt = r.t, r.x, r.status, r.message, ""
    else:
        out = None if dt is None else dt * max(1, math.ceil(5e-3 / dt - 1e-9))
        r = H.run(model, float(speed), float(duration), x0=x0, dt=dt, **({} if out is None else {"output_interval": out}))
        t, x, status, message, dt = r.t, r.states, r.status, r.message, r.dt
        doubt = r.step.note() if r.step is not None and r.step.unshown else ""
    return Settled(t, x, float(dt), message, doubt, status)


def settle_run(model: VehicleModel, speed: float, duration: float, settings: BranchSettings, *, x0=None,
               perturb_y: float = 5e-3, dt: float | None = None, what: str = "settle") -> Settled:
    """:func:`flow_run`; a run that stops is an input error naming ``what`` it was for."""
    r = flow_run(model, speed, duration, settings, x0=x0, perturb_y=perturb_y, dt=dt)
    if r.status != "ok":
        raise RailhuntInputError(f"cannot {what} at {speed:g} m/s: {r.message}")
    return r


def branch_shooting(model: VehicleModel, settings: BranchSettings, *, period: float, section: str, scale, dt: float,
                    workers: int = 1, residual_scale=None, arclength_scale=None, n_steps: int | None = None,
                    symmetry=None, parameter=None) -> ShootingProblem:
    """The shooting problem of the vehicle's hunting cycles on the map of ``settings``, parameter
    the speed V [m/s] (or ``parameter``, a :class:`~railhunt.studies.model_parameter.ModelParameter`).

    ``section``: the state through zero (:func:`section_state`); ``n_steps``: RK4 steps per
    period in place of ceil(period/dt) (a resumed branch keeps its discrete map); ``symmetry``: R
    (:func:`mirror_symmetry`) for the half-period map. Without dry friction the arclength measures
    the rates at the orbit's frequency (:func:`rate_scales`).
    """
    n = model.n_state
    table = model.state_table()
    names = [r[0] for r in table]
    sec = coordinate_section(n, names.index(section), 0.0, f"{section} = 0")
    split = settings.method == "rk4_split"
    args_of, p_scale, p_name, p_unit = shooting_axis(model, parameter, SPEED_SCALE)
    if arclength_scale is None and not settings.friction:
        arclength_scale = rate_scales(model, scale, period)
    extra = {"lstsq_rcond": NEUTRAL_FRICTION_RCOND} if settings.friction else {}
    return ShootingProblem(K.vehicle_rhs, args_of, n, sec,
                           n_steps=int(n_steps) if n_steps is not None else int(math.ceil(period / dt)),
                           hook=K.vehicle_friction_hook if split else None,
                           start=split_start if split else K.vehicle_rate_start, check=K.vehicle_check,
                           fixed=fixed_states(model), scale=scale, parameter_scale=p_scale, fd=settings.fd,
                           state_names=names, state_units=[r[1] for r in table], workers=workers,
                           parameter_name=p_name, parameter_unit=p_unit, observables=observables(model),
                           stability_tol=settings.stability_tol, residual_scale=residual_scale,
                           arclength_scale=arclength_scale, symmetry=symmetry, stop_reasons=H.stop_reasons(model),
                           **extra)


def resumed_shooting(model: VehicleModel, settings: BranchSettings, extra: dict, *, section: str | None = None,
                     workers: int = 1, parameter=None) -> ShootingProblem:
    """The shooting problem of a checkpointed branch, rebuilt from the branch's ``extra``: the same
    discrete map (its RK4 steps per period), section, state, residual and arclength scales, and
    the half-period map where its orbits were symmetric. ``section``: the section state, for a
    checkpoint that does not name it (``extra["section"]``); other arguments as
    :func:`branch_shooting`."""
    section = section or extra.get("section")
    if section is None:
        raise RailhuntInputError("the checkpoint does not name its section state: give it")
    scale = np.array(extra["scale"], dtype=float)
    residual = np.array(extra.get("residual_scale", scale), dtype=float)
    arclength = extra.get("arclength_scale")
    return branch_shooting(model, settings, period=extra["period0"], section=section, scale=scale,
                           dt=extra.get("dt") or settings.dt, workers=workers, residual_scale=residual,
                           arclength_scale=None if arclength is None else np.array(arclength, dtype=float),
                           n_steps=extra["n_steps"], symmetry=mirror_symmetry(model) if extra.get("symmetric") else None,
                           parameter=parameter)


@dataclass
class StartOrbit:
    """The settled simulation and the first converged orbit of a branch.

    ``guess_residual``: scaled residual of the settled motion's best section crossing (before
    Newton); ``end_state``: the settled run's last state (where a next start may settle from).
    """

    orbit: PeriodicOrbit
    shooting: ShootingProblem
    settle_message: str
    guess_residual: float
    period_guess: float
    period_jitter: float = math.nan
    end_state: np.ndarray | None = None
    section: str = ""
    dt: float = math.nan
    step_doubt: str = ""

    def note(self, speed: float) -> str:
        """One line on the start at ``speed`` [m/s]: converged or not, and how well the settled
        motion repeated (the guess residual and the scatter of its periods)."""
        if self.orbit.status == "ok":
            what = f"converged ({self.orbit.message.split(': ', 1)[-1]})"
        elif "does not repeat" in self.orbit.message:
            what = f"no orbit: the settled motion does not repeat (period scatter above {PERIOD_REPEAT:g} of the period)"
        else:
            what = "no orbit: Newton failed"
        return (f"{speed:g} m/s: {what}; settled motion: guess residual {self.guess_residual:.2g}, "
                f"period {self.period_guess:.6g} s ± {self.period_jitter:.2g} s")


def start_orbit(model: VehicleModel, speed: float, settings: BranchSettings, *, x0=None, perturb_y: float = 5e-3,
                workers: int = 1, symmetric: bool | None = None, max_iter: int = 25, parameter=None) -> StartOrbit:
    """Settle the vehicle at ``speed`` (:func:`settle_run`) and converge its cycle by Newton's method.

    The settled run's section crossings over the second half give the start point (of the last
    four, the one that returns closest to itself: on an impacting cycle the return error jitters,
    and Newton's basin on a non-smooth map is small), the period and, with dry friction, the
    residual scales (:func:`residual_scales`). ``symmetric`` (:func:`branch_mirror`): the
    converged cycle is converged again on the half-period map; True: it must be symmetric.
    ``parameter``: the problem's parameter (default the speed) at its start value.
    """
    r = settle_run(model, speed, settings.settle, settings, x0=x0, perturb_y=perturb_y, what="start the branch")
    if not r.hunts(model, 0.25 * settings.settle):
        raise RailhuntInputError(f"no hunting cycle at {speed:g} m/s to start from (the vehicle settles)")
    last = r.t >= r.t[-1] - 0.5 * settings.settle
    section = section_state(model, r.states[last], settings.friction)
    sec = coordinate_section(model.n_state, model.index(section), 0.0)
    tc, _ = section_crossings(r.t[last], r.states[last], sec, direction=1)
    if tc.size < 2:
        raise RailhuntInputError(f"no hunting cycle at {speed:g} m/s to start from (the vehicle settles)")
    scale = state_scales(model, r.states[last])
    p = float(speed) if parameter is None else float(parameter.start)
    sh = branch_shooting(model, settings, period=float(np.mean(np.diff(tc))), section=section, scale=scale, dt=r.dt,
                         workers=workers, parameter=parameter)
    tc, xc = crossing_states(sh, r.t[last], r.states[last], p, r.dt, direction=1)
    if tc.size < 2:
        raise RailhuntInputError(f"no hunting cycle at {speed:g} m/s to start from (the vehicle settles)")
    k = min(3, tc.size - 1)
    period = float((tc[-1] - tc[-1 - k]) / k)
    if settings.friction:
        jitter = xc.std(axis=0) if tc.size >= 4 else np.zeros(sh.n)
        # set after the problem is built: its arclength stays in the state scales
        sh.residual_scale = residual_scales(scale, jitter, settings.tol)
    guesses = [(float(np.max(np.abs(sh.residual(sh.pack(xc[-1 - j], period), p) / sh.f_scale()))), -1 - j)
               for j in range(min(4, tc.size))]
    guess, best = min(guesses)
    period_jitter = float(np.std(np.diff(tc))) if tc.size >= 3 else math.nan
    orbit = find_periodic_orbit(sh, xc[best].copy(), period, p, tol=settings.tol, max_iter=max_iter)
    if settings.friction and orbit.status == "ok" and period_jitter > PERIOD_REPEAT * period:
        orbit = replace(orbit, status="failed",
                        message=(f"failed: the settled motion does not repeat (its periods scatter by {period_jitter:.2g} s, "
                                 f"more than {PERIOD_REPEAT:g} of the period): its residual scales would take it for "
                                 f"an orbit"))
    mirror = branch_mirror(model, symmetric)
    if orbit.status == "ok" and mirror is not None:
        sym = branch_shooting(model, settings, period=period, section=section, scale=scale, dt=r.dt, workers=workers,
                              residual_scale=sh.residual_scale, arclength_scale=sh.arclength_scale,
                              n_steps=sh.n_steps, symmetry=mirror, parameter=parameter)
        orbit_s, same = symmetric_counterpart(sh, orbit, sym, p, tol=settings.tol, max_iter=max_iter)
        if same:                # the settled cycle is the symmetric one
            sh, orbit = sym, orbit_s
        elif symmetric:
            raise RailhuntInputError(f"the cycle at {speed:g} m/s is not symmetric, x(t + T/2) != R x(t): "
                                     f"{orbit_s.message}")
    return StartOrbit(orbit, sh, r.message, guess, period, period_jitter, r.states[-1].copy(), section, r.dt,
                      r.step_doubt)


def auto_start(model: VehicleModel, speed: float, settings: BranchSettings, toward: float | None = None, *,
               x0=None, enter_speed: float | None = None, perturb_y: float = 5e-3, **kwargs):
    """The start of a branch at ``speed``, or as near it as it converges.

    With ``enter_speed`` the perturbed vehicle is first settled there and its end state carried
    to ``speed``. Otherwise, where the perturbed vehicle comes to rest at ``speed`` (below the
    onset of hunting; ``x0`` not given), it is first settled on its large cycle at
    :data:`ENTER_FACTOR` × ``speed`` (and that again, up to :data:`ENTER_TRIES` times). Where the
    start orbit does not converge, the start moves by :data:`START_STEP` towards ``toward`` [m/s]
    (None: it does not move), settled from the motion before, up to :data:`START_TRIES` times.
    ``kwargs`` go to :func:`start_orbit`.

    Returns
    -------
    (StartOrbit, float, list of str)
        The last start tried, its speed [m/s] and one line per choice made (printed by the CLI).
    """
    kw = dict(perturb_y=perturb_y, **kwargs)
    notes = []
    if enter_speed is not None and x0 is None:
        x0 = settle_run(model, enter_speed, settings.settle, settings, perturb_y=perturb_y,
                        what="enter the large cycle").states[-1]
        notes.append(f"entered on the large cycle at {enter_speed:g} m/s ({settings.settle:g} s)")
    try:
        start = start_orbit(model, speed, settings, x0=x0, **kw)
    except RailhuntInputError as exc:
        if x0 is not None or "no hunting cycle" not in str(exc):
            raise
        v_enter, start = float(speed), None
        for _ in range(ENTER_TRIES):
            v_enter *= ENTER_FACTOR
            run = settle_run(model, v_enter, settings.settle, settings, perturb_y=perturb_y,
                             what="enter the large cycle")
            if run.hunts(model, 0.25 * settings.settle):
                notes.append(f"the perturbed vehicle comes to rest at {speed:g} m/s: entered on the large cycle at "
                             f"{v_enter:.4g} m/s ({ENTER_FACTOR:g} × the start speed, {settings.settle:g} s)")
                start = start_orbit(model, speed, settings, x0=run.states[-1], **kw)
                break
        if start is None:
            raise RailhuntInputError(f"no hunting cycle at {speed:g} m/s to start from: the perturbed vehicle comes "
                                     f"to rest there and at {ENTER_FACTOR:g}–{v_enter:.4g} m/s (give --enter-at)") from None
    notes.append(start.note(speed))
    v = float(speed)
    for _ in range(START_TRIES if toward is not None else 0):
        if start.orbit.status == "ok":
            break
        v_next = v + math.copysign(START_STEP, toward - v)
        if (v_next - toward) * (speed - toward) <= 0:      # the start would pass the end of the branch
            break
        try:
            nxt = start_orbit(model, v_next, settings, x0=start.end_state, **kw)
        except RailhuntInputError as exc:
            notes.append(f"{v_next:g} m/s: {exc}")
            break
        v, start = v_next, nxt
        notes.append(start.note(v) + f" (from the motion settled at {v - math.copysign(START_STEP, toward - v):g} m/s)")
    return start, v, notes


def vehicle_branch(model: VehicleModel, *, from_speed: float, to_speed: float, settle: float | None = None,
                   dt: float | None = None, method: str | None = None, ds: float = 10.0, ds_max: float = 40.0,
                   ds_min: float | None = None, max_points: int = 80, tol: float | None = None, checkpoint=None,
                   progress=None, p_min: float | None = None, p_max: float | None = None, workers: int = 1,
                   symmetric: bool | None = None, locate_floquet: bool = False, x0=None,
                   enter_speed: float | None = None, perturb_y: float = 5e-3, stability_tol: float | None = None,
                   predictor: str | None = None, settings: BranchSettings | None = None) -> Branch:
    """The branch of hunting cycles of any vehicle from the large cycle settled at ``from_speed``,
    first towards ``to_speed``; it turns at folds and stops when the speed leaves [p_min, p_max]
    (default: the two speeds) or after ``max_points``.

    The start (:func:`auto_start`): the vehicle settles at ``from_speed`` from ``x0`` (default:
    every wheelset ``perturb_y`` [m] to the left); where it comes to rest there it is entered on
    its large cycle higher up (``enter_speed``, default chosen); where the start orbit does not
    converge, the start moves towards ``to_speed``. Every choice is a line of ``extra["start"]``.
    The map and the corrector (``method``, ``dt``, ``tol``, ``stability_tol``, ``settle``,
    ``predictor``; or ``settings``): :func:`branch_settings`, chosen by whether the vehicle has
    dry-friction states. Where the corrector fails at a stable orbit, the branch is carried on by
    simulation (:func:`follow_by_simulation`); at an unstable one a jump across the corner is
    tried. A branch that is not to be trusted as it stands (covers almost none of the range,
    multipliers not resolved, an unstable start on the attractor a simulation settled on, a
    cluster of folds) ends with status "warning"
    (:func:`~railhunt.dynamics.continuation.branch_quality`).

    ``symmetric``: follow the symmetric orbits x(t + T/2) = R x(t) by the half-period map (default:
    whenever :func:`branch_mirror` gives R and the settled cycle is symmetric; True: the settled
    cycle must be symmetric); False: the full period.

    ``locate_floquet``: locate every multiplier crossing by regula falsi (else the speed is
    interpolated between the two points). Measured on the Cooperrider car: below 83 m/s, where its
    leading wheelsets run over the ripple of the contact table beyond its contact jump, the
    symmetric cycles lose and regain stability against asymmetric perturbations every few tenths
    of a m/s; locating each pair costs ~10 s, more than the branch between them.
    """
    for name, v in (("from_speed", from_speed), ("to_speed", to_speed)):
        if not (np.isfinite(v) and v > 0):
            raise RailhuntInputError(f"{name} must be a positive speed [m/s], got {v!r}")
    if from_speed == to_speed:
        raise RailhuntInputError("from_speed and to_speed must differ")
    settings = settings or branch_settings(model, method=method, dt=dt, tol=tol, stability_tol=stability_tol,
                                           settle=settle, predictor=predictor)
    lo = p_min if p_min is not None else min(from_speed, to_speed)
    hi = p_max if p_max is not None else max(from_speed, to_speed)
    return _follow(model, settings, speed=from_speed, axis=None, p0=from_speed, p1=to_speed, p_min=lo, p_max=hi,
                   ds=ds, ds_max=ds_max, ds_min=ds_min, max_points=max_points, checkpoint=checkpoint,
                   progress=progress, workers=workers, symmetric=symmetric, locate_floquet=locate_floquet, x0=x0,
                   enter_speed=enter_speed, perturb_y=perturb_y)


def vehicle_parameter_branch(model: VehicleModel, *, parameter: str, to_value: float, speed: float,
                             settle: float | None = None, dt: float | None = None, method: str | None = None,
                             ds: float = 10.0, ds_max: float = 40.0, ds_min: float | None = None,
                             max_points: int = 80, tol: float | None = None, checkpoint=None, progress=None,
                             workers: int = 1, symmetric: bool | None = None, locate_floquet: bool = False,
                             log: bool = False, x0=None, enter_speed: float | None = None, perturb_y: float = 5e-3,
                             stability_tol: float | None = None, predictor: str | None = None,
                             settings: BranchSettings | None = None) -> Branch:
    """The branch of hunting cycles at a fixed ``speed`` in one parameter of the vehicle.

    As :func:`vehicle_branch`, with the parameter
    (:func:`~railhunt.studies.model_parameter.vehicle_parameter`: e.g. ``k1`` or
    ``friction_coefficient`` of a description, ``contact.friction_coefficient`` of the Y25's
    parameter file) in place of the speed: the vehicle settles on its large cycle at ``speed``
    with the parameter at its value in ``model``, and the branch is followed from there towards
    ``to_value`` [the parameter's unit]; it stops when the parameter leaves the range between the
    two values. ``log``: follow log10 of the parameter (one spanning decades).
    """
    if not (np.isfinite(speed) and speed > 0):
        raise RailhuntInputError(f"speed must be a positive speed [m/s], got {speed!r}")
    settings = settings or branch_settings(model, method=method, dt=dt, tol=tol, stability_tol=stability_tol,
                                           settle=settle, predictor=predictor)
    axis = vehicle_parameter(model, parameter, to_value, speed, log=log)
    return _follow(model, settings, speed=speed, axis=axis, p0=axis.start, p1=axis.target,
                   p_min=min(axis.start, axis.target), p_max=max(axis.start, axis.target), ds=ds, ds_max=ds_max,
                   ds_min=ds_min, max_points=max_points, checkpoint=checkpoint, progress=progress, workers=workers,
                   symmetric=symmetric, locate_floquet=locate_floquet, x0=x0, enter_speed=enter_speed,
                   perturb_y=perturb_y)


def _signature(model: VehicleModel, settings: BranchSettings, **what) -> str:
    desc = model.description
    return json.dumps({"vehicle": str(desc.source), "parameters": desc.parameters,
                       "settings": {k: getattr(settings, k) for k in ("method", "dt", "tol", "stability_tol",
                                                                      "settle", "predictor", "fd")},
                       **{k: (None if v is None else
                              hashlib.sha1(np.ascontiguousarray(v, dtype=float).tobytes()).hexdigest()
                              if isinstance(v, np.ndarray) else v) for k, v in what.items()}},
                      sort_keys=True, default=str)


def _follow(model, settings: BranchSettings, *, speed, axis, p0, p1, p_min, p_max, ds, ds_max, ds_min, max_points,
            checkpoint, progress, workers, symmetric, locate_floquet, x0=None, enter_speed=None,
            perturb_y=5e-3) -> Branch:
    """:func:`vehicle_branch` (``axis`` None: in the speed) or :func:`vehicle_parameter_branch`."""
    if enter_speed is not None and not (np.isfinite(enter_speed) and enter_speed > 0):
        raise RailhuntInputError(f"enter_speed must be a positive speed [m/s], got {enter_speed!r}")
    lim = min(model.derailment_limit(i) for i in range(model.n_wheelsets))
    if not (np.isfinite(perturb_y) and 0 < perturb_y < lim):
        raise RailhuntInputError(f"perturb_y must be positive and smaller than {1e3 * lim:.3g} mm (the contact table "
                                 f"of {model.name}), got {1e3 * perturb_y:g} mm")
    name, unit = ("speed", "m/s") if axis is None else (axis.name, axis.name_unit)
    where = {} if axis is None else {"parameter": axis.name, "speed": speed}
    ds_min = ds_min if ds_min is not None else (FRICTION_DS_MIN if settings.friction else DS_MIN)
    signature = _signature(model, settings, start_from=p0, to=p1, x0=None if x0 is None else np.asarray(x0, float),
                           enter_speed=enter_speed, perturb_y=perturb_y, symmetric=symmetric, **where)
    restored = Branch.load_checkpoint(checkpoint, signature) if checkpoint else None
    if restored is not None and restored.points and "scale" in restored.extra:
        # resume on the same discrete map (its steps per period, scales), without settling again
        ex = restored.extra
        sh = resumed_shooting(model, settings, ex, workers=workers, parameter=axis)
        orbit, extra = None, ex
    else:
        restored = None
        start, v_start, notes = auto_start(model, speed, settings, p1 if axis is None else None, x0=x0,
                                           enter_speed=enter_speed, perturb_y=perturb_y, workers=workers,
                                           symmetric=symmetric, parameter=axis)
        if start.orbit.status != "ok":
            return Branch(status="failed", message=f"failed: the start orbit at {v_start:g} m/s did not converge "
                                                   f"(guess residual {start.guess_residual:.3g}): {start.orbit.message}"
                                                   f"; start: " + "; ".join(notes),
                          parameter_name=name, parameter_unit=unit, observables=observables(model)[1],
                          observable_units=observables(model)[2], stability_tol=settings.stability_tol,
                          # what the start computed, each speed tried: kept in summary.json
                          extra={"start": "; ".join(notes), "start_speed": v_start, "method": settings.method,
                                 "tol": settings.tol, **where})
        sh, orbit = start.shooting, start.orbit
        if axis is not None and settings.friction:
            # a parameter branch measures the arclength in the residual scales
            sh.arclength_scale = sh.residual_scale.copy()
        extra = {"scale": sh.scale.tolist(), "residual_scale": sh.residual_scale.tolist(),
                 "arclength_scale": sh.arclength_scale.tolist(), "period0": start.period_guess,
                 "section": start.section, "dt": start.dt, "n_steps": sh.n_steps, "settle": start.settle_message,
                 "guess_residual": start.guess_residual, "symmetric": sh.symmetry is not None,
                 "start": "; ".join(notes), "start_speed": v_start, "method": settings.method, "tol": settings.tol,
                 "tol_key": settings.law, "settings": settings.describe(start.dt), "step_doubt": start.step_doubt,
                 **where}
    steps = dict(direction=1 if p1 > p0 else -1, ds=ds, ds_max=ds_max, ds_min=ds_min, p_min=p_min, p_max=p_max,
                 tol=settings.tol, progress=progress, predictor=settings.predictor, locate_floquet=locate_floquet,
                 retry_whole_period=True, attractor_start=True,
                 # in the speed a stable branch's corner is followed by simulation (follow_by_simulation)
                 jump_corners="unstable" if axis is None else True, **settings.corrector())
    watch = _AttractorWatch() if axis is None and settings.friction else None
    try:
        br = continue_periodic_orbits(sh, orbit, checkpoint=checkpoint, signature=signature, restored=restored,
                                      extra=extra, max_points=max_points,
                                      **({} if watch is None else {"on_point": watch}), **steps)
    except _LeftAttractor:
        br = watch.stopped(extra)
    if axis is None:
        br = follow_by_simulation(model, br, p1, steps, settings, max_points=max_points, workers=workers,
                                  symmetric=symmetric, perturb_y=perturb_y)
    if br.status != "ok" and settings.law == "kelvin_voigt":
        br.message += ("; with the Kelvin–Voigt contact the force jump at wheel landing leaves the shooting map "
                       "non-differentiable: set the normal damping law to hunt_crossley (docs/continuation.md)")
    n = br.drop_isolated_crossings()
    if n:
        br.message += (f"; {n} multiplier crossing(s) undone at the next point dropped as noise "
                       f"(multipliers resolved to ±{settings.stability_tol:g})")
    if br.extra.get("step_doubt"):           # the map's step is the settling run's, whose accuracy is not shown
        br.message += f"; the map's step: {br.extra['step_doubt']}"
        if br.status == "ok":
            br.status, br.message = "warning", "warning: " + br.message.removeprefix("ok: ")
    return br


class _LeftAttractor(Exception):
    """Raised by :class:`_AttractorWatch` to stop a branch where its stable cycle lost stability at a corner."""


class _AttractorWatch:
    """Stops a speed branch on a non-smooth map where a stable orbit is followed by an unstable
    one at a branch point: a real multiplier through +1 where the speed does not turn.

    On a map with dry friction that is a stick–slip corner rather than a bifurcation the branch
    can be followed through: measured on the Y25 from 29 m/s, the leading multiplier jumps from
    below 1 to 1.19 within 0.012 m/s at 27.95 m/s, and the continuation then follows orbits that
    are all unstable, their multipliers growing to 11.7 within 0.2 m/s, while simulations from
    the last stable orbit keep hunting at 27.89, 27.69 and 26.89 m/s. The branch so stopped is
    carried on from that stable orbit by simulation (:func:`follow_by_simulation`), which follows
    the attractor. A torus or period-doubling bifurcation does not stop it.
    """

    def __init__(self):
        self.branch = None

    def __call__(self, br):
        self.branch = br
        pts = br.points
        # a multiplier leaving the unit circle (n_unstable), not the verdict "stable": the Y25's
        # sticking friction states keep multipliers within the tolerance of the circle
        if len(pts) >= 2 and pts[-2].n_unstable == 0 < pts[-1].n_unstable:
            k = len(pts) - 2
            if any(sp.kind == "branch_point" and sp.index == k for sp in br.special) and \
                    not any(sp.kind == "fold" and sp.index == k for sp in br.special):
                raise _LeftAttractor

    def stopped(self, extra) -> Branch:
        br = self.branch
        bp = [sp for sp in br.special if sp.kind == "branch_point"][-1]
        if extra is not None:
            br.extra = dict(extra)
        br.status = "failed"
        br.message = (f"failed: the stable cycle loses its stability at a branch point at {bp.parameter:.6g} "
                      f"{br.parameter_unit} where the speed does not turn (a stick–slip corner of the non-smooth "
                      f"map): its attractor is followed by simulation from the last stable orbit")
        return br


#: Where a speed branch's corrector fails at a stable orbit, the motion is simulated from that orbit
#: this much [m/s] further towards the branch's end (:func:`follow_by_simulation`): the ramp and
#: bisection resolve the Y25's collapse to ± 0.04 m/s, and a step of 0.05 m/s brackets the branch's
#: end to half of it.
REENTRY_STEP = 0.05
#: Simulated time of a re-entry [s] at least: the bisection runs of the Y25's ramp and bisection.
REENTRY_SETTLE = 30.0
#: Where the re-entered motion hunts but its orbit does not converge, the next speed tried is this
#: many times further [-], up to MAX_WIDENINGS times (0.05, 0.2, 0.8, 3.2 m/s: measured on the Y25
#: from 30 m/s, the branch's corner at 27.94 m/s is followed by a motion whose orbit at 27.89 m/s
#: stalls at a residual of 3.8e-4 against the tolerance 1e-4).
REENTRY_GROWTH = 4.0
MAX_WIDENINGS = 3
#: A re-entry starts from the last stable orbit among this many last ones [-].
REENTRY_BACK = 3
#: Re-entries by simulation per branch [-].
MAX_REENTRIES = 6
#: kind of the special point where a branch is carried on by simulation across a corner
REENTRY_KIND = "corner"


def follow_by_simulation(model: VehicleModel, br: Branch, to_speed: float, steps: dict, settings: BranchSettings, *,
                         max_points: int, workers: int = 1, symmetric: bool | None = None, perturb_y: float = 5e-3,
                         step: float = REENTRY_STEP) -> Branch:
    """Carry a speed branch on past where its corrector failed at a stable orbit.

    A stable orbit is an attractor: the motion simulated from it ``step`` [m/s] further towards
    ``to_speed`` (at least :data:`REENTRY_SETTLE` s, on the flow map's own integrator and step)
    settles on the cycle that continues it there, if one does.

    * It settles on a cycle whose orbit converges (:func:`start_orbit`): the branch is followed on
      from there; the gap is a special point of kind :data:`REENTRY_KIND`.
    * It hunts, but its orbit does not converge (a motion that does not repeat well enough for
      Newton's method): the next speed is :data:`REENTRY_GROWTH` times further, from the state it
      settled in, up to :data:`MAX_WIDENINGS` times; the speeds so crossed are named in the message.
    * It comes to rest: the branch has ended between the last speed at which the motion hunted and
      this one, bisected by the same simulations to ``step``. That is a fold of the non-smooth
      system at which the stable cycle meets a stick–slip or contact transition (no multiplier
      reaches +1 before it); its unstable leg, if any, cannot be followed by the shooting
      corrector. It is a special point of kind "fold", ``located`` False, its bracket in ``data``;
      the branch ends with status "ok" and says so ("warning" where
      :func:`~railhunt.dynamics.continuation.branch_quality` finds the branch not to be trusted).

    The re-entry starts from the last stable orbit among the last :data:`REENTRY_BACK`; a branch
    whose last ones are all unstable is left as it was.
    """
    if not br.points:
        return br
    direction = 1 if to_speed > br.points[0].parameter else -1
    longer = replace(settings, settle=max(settings.settle, REENTRY_SETTLE))
    settle = longer.settle
    dt = float(br.extra.get("dt", settings.dt or math.nan))
    quality = dict(p_min=steps["p_min"], p_max=steps["p_max"], attractor_start=True,
                   stability_tol=settings.stability_tol)
    for _ in range(MAX_REENTRIES):
        if br.status != "failed" or len(br.points) >= max_points:
            break
        # the last stable orbit among the last few: a multiplier just detected outside the unit circle
        # right before the corrector fails may be the failure's noise; the simulation from the
        # stable orbit before it says what the motion does
        # (no multiplier outside the circle: one within the tolerance, a sticking friction state's, is
        # no reason not to simulate from it)
        stable = [k for k in range(max(0, len(br.points) - REENTRY_BACK), len(br.points))
                  if br.points[k].n_unstable == 0]
        if not stable:
            break
        last = br.points[stable[-1]]
        v_hunt, x_hunt = float(last.parameter), _orbit_state(model, br, last)
        failed, crossed, dv, start, v_rest = br.message, [], step, None, math.nan
        for _ in range(MAX_WIDENINGS + 1):
            v_try = v_hunt + direction * dv
            if (v_try - to_speed) * direction > 0:
                break
            try:
                start = start_orbit(model, v_try, replace(longer, dt=dt), x0=x_hunt, workers=workers,
                                    symmetric=symmetric)
            except RailhuntInputError as exc:
                if "no hunting cycle" not in str(exc):
                    br.message += f"; a simulation from the last orbit at {v_try:.6g} m/s stopped: {exc}"
                    start = None
                    break
                v_rest, start = v_try, None
                break
            if start.orbit.status == "ok":
                break
            crossed.append(v_try)
            v_hunt, x_hunt = v_try, start.end_state
            dv *= REENTRY_GROWTH
            start = None
        note = ("" if not crossed else
                f"; the motion hunts at {', '.join(f'{v:.4g}' for v in crossed)} m/s (simulated {settle:g} s each), "
                f"where its orbit does not converge")
        if math.isfinite(v_rest):
            lo, hi = sorted((v_hunt, v_rest))
            while hi - lo > step + 1e-9:         # bisection by the same simulations
                mid = 0.5 * (lo + hi)
                r = settle_run(model, mid, settle, longer, x0=x_hunt, dt=dt, what="bisect the branch's end")
                hunts = r.hunts(model, 0.25 * settle)
                if hunts == (direction > 0):
                    lo = mid
                else:
                    hi = mid
                if hunts:
                    x_hunt = r.states[-1].copy()
            v_fold = 0.5 * (lo + hi)
            br.special.append(SpecialPoint(
                "fold", len(br.points) - 1, v_fold, last.u.copy(), False, math.nan,
                message=(f"non-smooth fold between {lo:.6g} and {hi:.6g} m/s: the stable cycle (the last orbit the "
                         f"corrector reached, {last.parameter:.6g} m/s, leading multiplier {_leading(last):.3g}) comes "
                         f"to rest in a simulation from it at {lo if direction < 0 else hi:.6g} m/s ({settle:g} s)"
                         + note),
                data={"bracket": [lo, hi], "by": "simulation"}))
            br.status = "ok"
            br.message = (f"ok: {len(br.points)} points, {len(br.folds())} fold(s); the branch ends at a non-smooth "
                          f"fold at {v_fold:.4f} ± {0.5 * (hi - lo):.3g} m/s (the stable cycle collapses to rest in "
                          f"simulations from the last orbit at {last.parameter:.6g} m/s){note}; where the corrector "
                          f"stopped: " + failed.removeprefix("failed: "))
            doubts = branch_quality(br, p0=float(br.points[0].parameter), direction=direction, **quality)
            if doubts:      # the end is found, the branch before it is not to be trusted as it stands
                br.status = "warning"
                br.message = "warning: " + br.message.removeprefix("ok: ") + "; " + "; ".join(doubts)
            break
        if start is None:
            br.message += note or (f"; no cycle followed by simulation beyond {last.parameter:.6g} m/s")
            break
        k0 = len(br.points)
        v_new = float(start.orbit.parameter)
        br.special.append(SpecialPoint(REENTRY_KIND, k0 - 1, v_new, last.u.copy(), False, math.nan,
                                       message=(f"the corrector stopped at the stable orbit at {last.parameter:.6g} "
                                                f"m/s; the motion simulated from it settles on a cycle whose orbit "
                                                f"converges at {v_new:.6g} m/s (period {start.orbit.period:.6g} s), "
                                                f"followed from there" + note)))
        watch = _AttractorWatch() if settings.friction else None
        try:
            seg = continue_periodic_orbits(start.shooting, start.orbit, extra=None, max_points=max_points - k0,
                                           **({} if watch is None else {"on_point": watch}), **steps)
        except _LeftAttractor:
            seg = watch.stopped(None)
        for sp in seg.special:
            sp.index += k0
        br.points += seg.points
        br.special += seg.special
        br.wall_s += seg.wall_s
        br.n_runs += seg.n_runs
        br.status = seg.status
        # the segment judged its coverage from its own start: judge the whole branch instead
        own = branch_quality(seg, p0=float(seg.points[0].parameter), direction=direction, **quality) if seg.points else []
        message = seg.message.removesuffix("; " + "; ".join(own)) if own else seg.message
        if own and seg.status == "warning" and message != seg.message:
            br.status, message = "ok", "ok: " + message.removeprefix("warning: ")
        whole = branch_quality(br, p0=float(br.points[0].parameter), direction=direction, **quality)
        if whole and br.status == "ok":
            br.status, message = "warning", "warning: " + message.removeprefix("ok: ")
        # the segment's own counts ("ok: 9 points, 0 fold(s)") give way to the whole branch's
        message = re.sub(r"^(\w+): \d+ points, \d+ fold\(s\)",
                         lambda m: f"{m.group(1)}: {len(br.points)} points, {len(br.folds())} fold(s)", message)
        message = message.replace(f"reached {len(seg.points)} points", f"reached {len(br.points)} points")
        br.message = (message + f" (after {sum(sp.kind == REENTRY_KIND for sp in br.special)} corner(s) "
                      f"passed by simulation, {len(br.points)} points in all)" + "".join(f"; {d}" for d in whole))
    return br


def _orbit_state(model: VehicleModel, br: Branch, pt) -> np.ndarray:
    """The full state of a branch point: its unknowns on the branch's fixed states (:func:`fixed_states`)."""
    x = np.array(br.base, dtype=float, copy=True)
    fixed = set(fixed_states(model))
    active = np.array([i for i in range(x.size) if i not in fixed])
    if active.size != pt.u.size - 1:
        raise RailhuntInputError("the branch's orbits do not match the vehicle's states")
    x[active] = pt.u[:-1]
    return x


def _leading(pt) -> float:
    return float(np.max(np.abs(pt.spectrum))) if pt.spectrum.size else math.nan


def vehicle_hopf(model: VehicleModel, v_lo: float = 10.0, v_hi: float = 250.0, *, n_grid: int = 49):
    """The Hopf point of the vehicle's stationary run: the linear critical speed of
    :func:`railhunt.studies.vehicle_hunting.linear_stability` (same Jacobians, grid and filters)."""
    from railhunt.dynamics.hopf import hopf_point

    return hopf_point(K.vehicle_rhs, lambda v: model.args([0.0], [float(v)]),
                      lambda v: model.static_equilibrium(speed=float(v)), v_lo, v_hi, n_grid=n_grid,
                      state_names=[r[0] for r in model.state_table()], **H.LINEAR_MODE_FILTER)


def hopf_scales(model: VehicleModel, hopf, amplitude: float = 5e-3) -> np.ndarray:
    """State scales for a branch born at a Hopf point: the critical mode with its largest lateral
    displacement of a leading body set to ``amplitude`` [m] (the size of the hunting cycles
    the branch grows into), each at least 1e-4 (as :func:`vehicle_branch`)."""
    q = np.abs(np.asarray(hopf.mode))
    lateral = max(q[model.index(n)] for n in H.leading_bodies(model))
    return np.maximum(amplitude * q / lateral, 1e-4)


def vehicle_hopf_branch(model: VehicleModel, *, to_speed: float, v_lo: float | None = None, v_hi: float = 250.0,
                        dt: float | None = None, ds: float = 0.05, ds_max: float = 40.0, ds_min: float = DS_MIN,
                        max_points: int = 200, tol: float = 1e-6, p_max: float | None = None, checkpoint=None,
                        progress=None, workers: int = 1, symmetric: bool | None = None, hopf=None,
                        locate_floquet: bool = False) -> Branch:
    """The branch of cycles born at the Hopf point of the stationary run (the linear critical
    speed), followed until the speed leaves [to_speed, p_max] (default 1.2 × the Hopf speed) or
    after ``max_points``.

    On a vehicle with a subcritical Hopf point (the Cooperrider car) the small cycles born there
    are unstable and grow as the speed falls; at the fold (the nonlinear critical speed) they meet
    the large, stable cycles, and the branch turns and goes up in speed again.

    The section is the lateral velocity of the leading body that moves most in the critical mode;
    the map step ``dt`` defaults to the automatic step at the Hopf speed; ``hopf`` (from
    :func:`vehicle_hopf`) saves the eigenvalue search; ``symmetric``, ``locate_floquet`` as for
    :func:`vehicle_branch`.
    """
    from railhunt.dynamics.continuation import PeriodicBranchProblem, continue_branch
    from railhunt.dynamics.hopf import hopf_tangent

    if not (np.isfinite(to_speed) and to_speed > 0):
        raise RailhuntInputError(f"to_speed must be a positive speed [m/s], got {to_speed!r}")
    hopf = hopf or vehicle_hopf(model, v_lo if v_lo is not None else to_speed, v_hi)
    if hopf.status != "ok":
        return Branch(status="failed", message=f"failed: {hopf.message}", parameter_name="speed", parameter_unit="m/s")
    names = H.leading_bodies(model)
    q = np.abs(np.asarray(hopf.mode))
    section_state = f"{max(names, key=lambda n: q[model.index(n)])}_rate"
    dt = dt or H.auto_step(model, hopf.parameter)
    scale = hopf_scales(model, hopf)
    mirror = branch_mirror(model, symmetric)
    sh = vehicle_shooting(model, period=hopf.period, section_state=section_state, scale=scale, dt=dt,
                          workers=workers, symmetry=mirror)
    signature = json.dumps({"vehicle": model.description.source, "hopf": hopf.parameter, "to": to_speed, "tol": tol,
                            "dt": dt, "symmetric": mirror is not None}, sort_keys=True)
    u_h, p_h, t = hopf_tangent(sh, hopf, hopf.period)     # also holds the fixed states at the equilibrium's
    restored = Branch.load_checkpoint(checkpoint, signature) if checkpoint else None
    if restored is not None and not restored.points:
        restored = None
    if restored is not None and restored.base is not None:
        sh.base = restored.base.copy()
    first = SpecialPoint("hopf", -1, hopf.parameter, u_h, True, 0.0, complex(hopf.eigenvalue),
                         f"start: Hopf point of the stationary run, {hopf.omega / (2 * math.pi):.3f} Hz",
                         {"period": hopf.period})
    extra = {"section": section_state, "dt": dt, "period0": hopf.period, "symmetric": mirror is not None,
             "hopf_m_s": hopf.parameter}

    def on_point(br):
        br.extra = dict(extra)
        if checkpoint:
            br.save_checkpoint(checkpoint, signature)

    br = continue_branch(PeriodicBranchProblem(sh), u_h, p_h, tangent=t, ds=ds, ds_max=ds_max, ds_min=ds_min,
                         p_min=to_speed, p_max=p_max if p_max is not None else 1.2 * hopf.parameter,
                         max_points=max_points, tol=tol, period_scale=hopf.period, first_special=first,
                         branch=restored, on_point=on_point, progress=progress, locate_floquet=locate_floquet)
    n = br.drop_isolated_crossings()
    if n:
        br.message += f"; {n} multiplier crossing(s) undone at the next point dropped as noise"
    return br


@dataclass
class FoldCheck:
    """The lowest fold of the branch of cycles followed down from a cycle found by simulation.

    Attributes
    ----------
    status : str
        "ok" (a fold found), "no fold" (the branch ran without one), "failed" (no start converged).
    fold_speed : float
        Lowest fold found [m/s] (NaN without one).
    located : bool
        Whether that fold was solved for (else interpolated between two orbits).
    start_speed : float
        Speed of the cycle the branch started from [m/s].
    branch : Branch or None
    """

    status: str
    message: str
    fold_speed: float = math.nan
    located: bool = False
    start_speed: float = math.nan
    branch: Branch | None = None
    wall_s: float = 0.0


#: Starts tried by :func:`fold_below_cycle`, from the lowest cycle up, at least START_SPACING apart [m/s].
MAX_STARTS = 4
START_SPACING = 1.0


def fold_below_cycle(model: VehicleModel, branch, *, below: float, max_points: int = 60, tol: float = 1e-5,
                     workers: int = 1, max_starts: int = MAX_STARTS, progress=None) -> FoldCheck:
    """The lowest fold of the branch of cycles continued (:func:`vehicle_branch`) down to ``below``
    [m/s] from the cycles of a branch found by simulation
    (:class:`railhunt.studies.vehicle_hunting.CycleBranch`): from its lowest settled cycle, or,
    where Newton does not converge on that orbit, from the next of its cycles up (at most
    ``max_starts``, :data:`START_SPACING` apart), each branch going up again to 1 m/s above its
    start or for ``max_points`` orbits.

    Measured on the Cooperrider car (its rear leading wheelset on the contact table's ripple beyond
    7.36 mm, docs/continuation.md): from the lowest cycle of the rear bogie's branch found by
    :func:`~railhunt.studies.vehicle_hunting.critical_speeds` (52.27 m/s) the branch turns at a
    fold after 8 orbits (52.11 m/s) and then snakes between folds 52.06–52.23 m/s (15 in 400
    orbits, 11 min of CPU); Newton did not converge from some other settled states of that cycle
    (52.2, 52.5 and 55 m/s). The default ``max_points`` finds the first three folds
    (52.10–52.13 m/s).
    """
    import time

    t0 = time.perf_counter()
    runs = sorted((tr for tr in branch.trials if tr.verdict == "cycle" and tr.state is not None),
                  key=lambda tr: tr.speed)
    starts = []
    for tr in runs:
        if not starts or tr.speed >= starts[-1].speed + START_SPACING:
            starts.append(tr)
    why = []
    for tr in starts[:max_starts]:
        try:
            br = vehicle_branch(model, from_speed=tr.speed, to_speed=below, p_min=below, p_max=tr.speed + 1.0,
                                x0=tr.state, max_points=max_points, tol=tol, workers=workers, progress=progress)
        except RailhuntInputError as exc:
            why.append(f"{tr.speed:.2f} m/s: {exc}")
            continue
        if not br.points:
            why.append(f"{tr.speed:.2f} m/s: {br.message.split(':', 2)[-1].strip()[:160]}")
            continue
        folds = br.folds()
        wall = time.perf_counter() - t0
        tried = f" (no convergence from {', '.join(w.split(':')[0] for w in why)})" if why else ""
        if not folds:
            return FoldCheck("no fold", f"no fold: the branch from the cycle at {tr.speed:.2f} m/s{tried} ran "
                                        f"{len(br.points)} orbits down to {min(br.parameter):.2f} m/s without one "
                                        f"({br.message})", start_speed=tr.speed, branch=br, wall_s=wall)
        low = min(folds, key=lambda f: f.parameter)
        return FoldCheck("ok", f"ok: lowest fold {low.parameter:.3f} m/s ({'located' if low.located else 'interpolated'}"
                               f"; {len(folds)} fold(s)) on the branch from the cycle at {tr.speed:.2f} m/s{tried}, "
                               f"{len(br.points)} orbits", fold_speed=float(low.parameter), located=bool(low.located),
                         start_speed=tr.speed, branch=br, wall_s=wall)
    return FoldCheck("failed", "failed: no start orbit converged: " + "; ".join(why) if why else
                     "failed: no settled cycle on the branch to start from", wall_s=time.perf_counter() - t0)
