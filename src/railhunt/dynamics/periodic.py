"""Periodic orbits by shooting, their monodromy matrix and Floquet multipliers.

A periodic orbit of x' = f(x; p) is a point x0 and a period T with φ(x0, T; p) = x0, where φ is
the flow. The flow is the compiled fixed-step RK4 of :mod:`railhunt.solver` (optionally with its
step hook, e.g. the wagon's implicit dry friction) run over a *fixed number* N of steps of length
T/N, so that the discrete map is as smooth in x0, T and p as the model is. One phase condition (a
Poincaré section n·(x − a) = 0, e.g. a lateral velocity through zero) makes the solution unique.

Unknowns u = (x0 on the active states, T); equations F(u; p) = (φ(x0, T) − x0 on the active states,
n·(x0 − a)). States that do not feed back into the dynamics (cyclic coordinates such as a wheelset's
spin angle, which grows along a hunting cycle) are *fixed*: excluded from unknowns and equations and
held at their start values.

Symmetric orbits (``symmetry``): a vehicle that is its own mirror image, f(Rx) = R f(x) with R the
reflection y → −y (R a diagonal of ±1), hunts on orbits with the spatio-temporal symmetry
x(t + T/2) = R x(t). Those are fixed points of the half-period map x0 ↦ R φ(x0, T/2) (Doedel et al.,
AUTO-07P manual, "symmetric periodic orbits"; Kuznetsov 2004, §7.4 on Z2-equivariant systems): half
the integration per run, and a symmetry-breaking bifurcation (a multiplier ν of the half map through
−1, where the asymmetric orbits branch off) leaves the Newton matrix R ∂φ/∂x0 − I regular, so the
branch of symmetric orbits is followed through it instead of being turned onto an asymmetric one.
The Floquet multipliers of the orbit are μ = ν², the eigenvalues of (R ∂φ_(T/2)/∂x0)².

Linearisation (:meth:`ShootingProblem.linearize`): the monodromy matrix M = ∂φ/∂x0 by finite
differences of the compiled integrator (all columns in one compiled call), or by the variational
equations integrated with the same RK4 steps when the model supplies its Jacobian (then M is the
exact derivative of the discrete map: Runge–Kutta methods commute with differentiation, Hairer,
Nørsett & Wanner, Solving ODEs I, §II.6 / §I.14 "internal numerical differentiation"). Floquet
multipliers are the eigenvalues of M; for an autonomous system one of them is 1 (the direction of
the flow), the others decide stability (e.g. Seydel, "Practical Bifurcation and Stability
Analysis", 3rd ed. 2010, §7.4; Kuznetsov, "Elements of Applied Bifurcation Theory", 3rd ed. 2004,
§1.5).
"""
from __future__ import annotations

import copy
import math
import os
import types
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numba
import numpy as np

from railhunt.errors import RailhuntInputError
from railhunt.solver.cache import enable_cache
from railhunt.solver.rk4 import no_check, plain_hook, rk4_hooked
from railhunt.solver.status import status_message

__all__ = ["LSTSQ_RCOND", "NEUTRAL_FRICTION_RCOND", "no_start", "flow_end_states", "rk4_variational", "Section", "coordinate_section",
           "ShootingProblem", "Linearization", "PeriodicOrbit", "find_periodic_orbit",
           "floquet_multipliers", "nontrivial_multipliers", "stability_class", "floquet_split", "flow_alignment", "poincare_jacobian",
           "section_basis", "stability_of", "section_crossings", "crossing_states", "orbit_from_trajectory"]


#: Relative cut-off of the singular values in Newton's least-squares steps (here and in
#: :mod:`railhunt.dynamics.continuation`), the default of ``ShootingProblem(lstsq_rcond=…)``:
#: resolve all but rounding-level directions. Measured on the Cooperrider car's Hopf branch: with
#: 1e-9 the corrector stalls at 56.73 m/s, with 1e-13 it runs through to the fold at 52.01 m/s.
LSTSQ_RCOND = 1e-13
#: The cut-off where dry friction sticks all round a cycle (the Y25 wagon's shooting problem): the
#: element's friction state is then a neutral direction of the periodicity equations (any preload
#: in the sticking band repeats). Measured on the wagon's flange cycle: its centre-pivot pitch
#: moments give singular values of 1e-8 and 2e-6 against 393 (scaled); resolving them (1e-13)
#: put steps of 150 state scales into those moments, and the minimum-norm step leaves them alone.
NEUTRAL_FRICTION_RCOND = 1e-9
#: A state whose smaller one-sided difference of the flow is below this fraction of the larger is
#: "held at a one-sided limit" by :meth:`ShootingProblem.smoothness_report`. Measured on the Y25
#: wagon's large cycle (Hunt–Crossley, orbits at 18.17, 17.22 and 17.52 m/s): 5–8 primary friction
#: states at their limit give 0–0.09 (defects 1.67–2.0) on every orbit; every other state 0.89 or
#: more (defects ≤ 0.06 on converged orbits, 0.26 in K_primary_ws4_left_z where the corrector
#: stopped at 17.52 m/s).
ONE_SIDED_RATIO = 0.3


# ---------------------------------------------------------------------------------------------
# compiled flow maps
# ---------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def no_start(t, x, args):
    """The start function of plain integrators: nothing to prepare before a run."""
    return


@numba.njit(cache=True)
def flow_end_states(rhs, hook, start, check, x0s, period, n_steps, args, out, status):
    """End states of RK4 runs of N fixed steps T/N from each row of ``x0s``.

    Parameters
    ----------
    rhs, hook, check : numba-jitted functions
        As for :func:`railhunt.solver.rk4_hooked`.
    start : numba-jitted function
        ``start(t, x, args)``, called before every run (e.g. the wagon's split-scheme references).
    x0s : ndarray, shape (k, n)
        Initial states.
    period : float
        Integration time T [s].
    n_steps : int
        Number of steps N.
    args : tuple
        Model arguments.
    out : ndarray, shape (k, n)
        Output: the end states (NaN where a run stopped early).
    status : ndarray of int64, shape (k,)
        Output: the integrator status of every run (0 = ok).
    """
    dt = period / n_steps
    for c in range(x0s.shape[0]):
        x0 = x0s[c].copy()
        start(0.0, x0, args)
        t_s, x_s, n_saved, code, t_stop = rk4_hooked(rhs, hook, check, x0, 0.0, period, dt, n_steps, args)
        status[c] = code
        if code == 0:
            out[c, :] = x_s[n_saved - 1]
        else:
            out[c, :] = np.nan


@dataclass(frozen=True)
class Reflection:
    """A signed permutation R with R² = I: (R x)_i = sign_i · x_perm_i."""
    perm: np.ndarray
    sign: np.ndarray

    def apply(self, x):
        """R x along the last axis of ``x`` (a state, or one state per row)."""
        x = np.asarray(x)
        return self.sign * x[..., self.perm]

    def matrix(self) -> np.ndarray:
        """R as an (n, n) matrix."""
        n = self.perm.size
        r = np.zeros((n, n))
        r[np.arange(n), self.perm] = self.sign
        return r


def reflection(symmetry, n: int) -> Reflection:
    """The :class:`Reflection` of ``symmetry``: n values of ±1 (a diagonal R) or an (n, n) signed
    permutation matrix with R² = I; anything else is a :class:`RailhuntInputError`."""
    r = np.asarray(symmetry, dtype=float)
    if r.shape == (n,):
        r = np.diag(r)
    wrong = RailhuntInputError(f"symmetry must be {n} values of +1 or -1, or an {n} x {n} signed permutation "
                               f"matrix R with R @ R = I")
    if r.shape != (n, n) or not np.all(np.isin(r, (-1.0, 0.0, 1.0))) or np.any(np.count_nonzero(r, axis=1) != 1):
        raise wrong
    perm = np.argmax(np.abs(r), axis=1)
    if np.unique(perm).size != n or not np.array_equal(r @ r, np.eye(n)):
        raise wrong
    return Reflection(perm, r[np.arange(n), perm])


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity; ``os.cpu_count()`` where that is unknown)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _renamed(func, name: str):
    """A copy of the plain function ``func`` under the name ``name``.

    numba names a cached compilation by the function's qualified name and first line, not by its
    options: a nogil twin of a cached function made from the same ``py_func`` found the GIL-holding
    twin's cache file and loaded that compilation, so its threads ran one at a time (measured: 16
    runs of the wagon's map took 0.88 s on one thread and 0.88 s on two; 0.45 s on two under its
    own name).
    """
    twin = types.FunctionType(func.__code__, func.__globals__, name, func.__defaults__, func.__closure__)
    twin.__qualname__ = name
    twin.__doc__ = func.__doc__
    return twin


#: :func:`flow_end_states` compiled without the GIL, for columns in threads (each with its own args).
flow_end_states_nogil = numba.njit(cache=True, nogil=True)(_renamed(flow_end_states.py_func, "flow_end_states_nogil"))


def _copy_args(args):
    """A copy of a model's args with every array copied (a model may write into its args)."""
    if isinstance(args, tuple):
        return tuple(_copy_args(a) for a in args)
    return args.copy() if isinstance(args, np.ndarray) else args


@numba.njit(cache=True)
def rk4_variational(rhs, jac, x0, period, n_steps, args):
    """RK4 over N steps T/N of x together with its derivatives by the variational equations.

    In the time τ = t/T ∈ [0, 1]: x' = T f(x), Φ' = T J(x) Φ, w' = T J(x) w + f(x), with Φ(0) = I
    and w(0) = 0; RK4 applied to the augmented system gives the exact derivatives of the discrete
    RK4 map of x: Φ(1) = ∂x_N/∂x0 (the monodromy matrix) and w(1) = ∂x_N/∂T.

    Parameters
    ----------
    rhs : numba-jitted function
        ``rhs(t, x, dxdt, args)``.
    jac : numba-jitted function
        ``jac(t, x, J, args)`` writes ∂f/∂x (n × n) into ``J``.
    x0 : ndarray, shape (n,)
    period : float
        T [s].
    n_steps : int
        N.
    args : tuple

    Returns
    -------
    x_end : ndarray (n,)
    phi : ndarray (n, n)
    w : ndarray (n,)
    """
    n = x0.shape[0]
    m = n * (n + 2)
    h = 1.0 / n_steps
    y = np.zeros(m)
    y[:n] = x0
    for i in range(n):
        y[n + i * n + i] = 1.0          # Φ stored row-major after x, then w
    ks = np.zeros((4, m))
    yt = np.empty(m)
    f = np.empty(n)
    jm = np.empty((n, n))
    for step in range(n_steps):
        tau = step * h
        for stage in range(4):
            if stage == 0:
                for j in range(m):
                    yt[j] = y[j]
                ts = tau
            elif stage < 3:
                for j in range(m):
                    yt[j] = y[j] + 0.5 * h * ks[stage - 1, j]
                ts = tau + 0.5 * h
            else:
                for j in range(m):
                    yt[j] = y[j] + h * ks[2, j]
                ts = tau + h
            xs = yt[:n]
            rhs(ts * period, xs, f, args)
            jac(ts * period, xs, jm, args)
            k = ks[stage]
            for a in range(n):
                k[a] = period * f[a]
                for b in range(n):
                    acc = 0.0
                    for c in range(n):
                        acc += jm[a, c] * yt[n + c * n + b]
                    k[n + a * n + b] = period * acc
                acc = 0.0
                for c in range(n):
                    acc += jm[a, c] * yt[n + n * n + c]
                k[n + n * n + a] = period * acc + f[a]
        for j in range(m):
            y[j] += h / 6.0 * (ks[0, j] + 2.0 * (ks[1, j] + ks[2, j]) + ks[3, j])
    phi = np.empty((n, n))
    for a in range(n):
        for b in range(n):
            phi[a, b] = y[n + a * n + b]
    return y[:n].copy(), phi, y[n + n * n:].copy()


# ---------------------------------------------------------------------------------------------
# phase condition
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Section:
    """Phase condition: the orbit's start point lies on the hyperplane normal·(x − anchor) = 0.

    Attributes
    ----------
    normal : ndarray, shape (n,)
        Normal of the section (state units⁻¹ · its own unit).
    anchor : ndarray, shape (n,)
        A point of the section [state units].
    label : str
        What the section is, e.g. "bogie2_y_rate = 0".
    """

    normal: np.ndarray
    anchor: np.ndarray
    label: str = ""

    def value(self, x) -> float:
        return float(self.normal @ (np.asarray(x, dtype=float) - self.anchor))


def coordinate_section(n_state: int, index: int, value: float = 0.0, label: str = "") -> Section:
    """The section x[index] = value (e.g. a lateral velocity through zero)."""
    if not 0 <= index < n_state:
        raise RailhuntInputError(f"section index {index} outside the state vector (0 … {n_state - 1})")
    normal = np.zeros(n_state)
    normal[index] = 1.0
    anchor = np.zeros(n_state)
    anchor[index] = value
    return Section(normal, anchor, label or f"x[{index}] = {value:g}")


# ---------------------------------------------------------------------------------------------
# the shooting problem
# ---------------------------------------------------------------------------------------------
@dataclass
class Linearization:
    """Residual and derivatives of the shooting equations at (u, p).

    Attributes
    ----------
    residual : ndarray (m,)
        F(u; p) (periodicity on the active states, then the phase condition).
    f_u : ndarray (m, m)
        ∂F/∂u.
    f_p : ndarray (m,)
        ∂F/∂p.
    monodromy : ndarray (n_active, n_active)
        ∂φ/∂x0 over the whole period on the active states (symmetric problems: (R ∂φ_(T/2)/∂x0)²,
        the derivative of the shooting map squared).
    end_state : ndarray (n,)
        The shooting map's image: φ(x0, T; p), or R φ(x0, T/2; p) for a symmetric problem.
    ok : bool
        All runs finished.
    vector_field : ndarray (n_active,), optional
        f(x0) on the active states: the eigenvector of the trivial multiplier.
    """

    residual: np.ndarray
    f_u: np.ndarray
    f_p: np.ndarray
    monodromy: np.ndarray
    end_state: np.ndarray
    ok: bool = True
    failed_column: str = ""
    vector_field: np.ndarray | None = None


class ShootingProblem:
    """Periodic orbits of a compiled model by single shooting.

    Parameters
    ----------
    rhs : numba-jitted function
        ``rhs(t, x, dxdt, args)`` (:mod:`railhunt.solver` contract); autonomous at fixed p.
    args_of : callable
        ``args_of(p) -> tuple``, the model's ``args`` at parameter value p.
    n_state : int
        Length of the state vector.
    section : Section
        The phase condition.
    n_steps : int
        RK4 steps per period N (fixed: the step is T/N).
    hook, start : numba-jitted functions, optional
        Step hook (``rk4_hooked``) and a function ``start(t, x, args)`` called before every run.
    check : numba-jitted function, optional
        Stop test (:mod:`railhunt.solver`); a stopped run makes the linearisation fail.
    fixed : sequence of int
        States that do not feed back (cyclic coordinates): not unknowns, no periodicity asked.
    scale : array_like (n,), optional
        Typical size of every state [state units]: finite-difference steps are
        ``fd_eps·max(|x_j|, scale_j)``, and the continuation measures lengths in these units.
    parameter_scale : float
        Typical size of the parameter (its unit) for steps and arclength.
    jac : numba-jitted function, optional
        ``jac(t, x, J, args)``: the Jacobian ∂f/∂x; then the monodromy matrix comes from the
        variational equations (exact for the discrete map) instead of finite differences.
    fd : {"forward", "central"}
        Finite differences of the flow (forward: n + 2 runs per linearisation; central: 2n + 3).
    fd_eps : float
        Relative finite-difference step [-].
    state_names, state_units : sequences of str, optional
    parameter_name, parameter_unit : str
    observables : (ndarray (k, n), names, units), optional
        Linear combinations y = C x whose amplitudes are reported per orbit (e.g. the lateral
        displacement of every body). Default: every active state.
    fd_eps_period : float, optional
        Relative finite-difference step of the period (default ``fd_eps``). A fixed-step flow map
        of a piecewise-smooth model is piecewise smooth in T with kinks ~dt/(number of switching
        events) apart (each event moves across a step boundary); a larger step gives the slope
        over many kinks, which Newton's method needs.
    stability_tol : float
        A multiplier counts as outside the unit circle when |μ| > 1 + stability_tol [-] (the
        accuracy of the multipliers: ~1e-6 for smooth models, larger for non-smooth ones).
    residual_scale : array_like (n,), optional
        Scale of every state's periodicity equation [state units] (default ``scale``): a residual
        counts as small against this, so a state whose motion does not repeat better than some
        size (e.g. the jitter of a chattering contact) can be given that size.
    workers : int
        Threads over which the columns of a linearisation are run, −1 for every core this process
        may use (as scipy's ``workers``). The kernel releases the GIL; every thread gets its own
        copy of the args, which a model may write into. Measured in ``benchmarks/continuation.py``.
    compiled : bool
        False runs the plain-Python integrator (debugging, slow).
    arclength_scale : array_like (n,), optional
        Size in which each unknown is measured in the continuation's arclength and Newton steps
        [state units] (default ``residual_scale``); the residuals keep ``residual_scale``. A state
        that rings at a frequency far above the orbit's (a wheelset on its contact springs) moves
        between neighbouring orbits by its whole ringing amplitude as the ringing's phase at the
        section shifts; measured in that amplitude it would dominate the arclength.
    stop_reasons : dict of int to str, optional
        The model check's stop codes in words (:mod:`railhunt.solver.status`), for the message of a
        failed Newton or continuation step whose run stopped.
    symmetry : array_like (n,) of ±1 or (n, n), optional
        A reflection R with f(Rx) = R f(x) (:func:`reflection`: a diagonal of ±1, or a signed
        permutation with R² = I, e.g. a mirror image that exchanges left and right friction
        states): the orbits sought are the symmetric ones,
        x(t + T/2) = R x(t), as fixed points of x0 ↦ R φ(x0, T/2) (module docstring). ``n_steps`` is
        then rounded up to an even number (N/2 steps per half period); the period T stays the unknown.
    """

    def __init__(self, rhs, args_of: Callable, n_state: int, section: Section, *, n_steps: int = 400,
                 hook=None, start=None, check=None, fixed: Sequence[int] = (), scale=None,
                 parameter_scale: float = 1.0, jac=None, fd: str = "forward", fd_eps: float = 1e-6,
                 state_names=None, state_units=None, parameter_name: str = "p", parameter_unit: str = "-",
                 observables=None, stability_tol: float = 1e-6, fd_eps_period: float | None = None,
                 workers: int = 1, compiled: bool = True, residual_scale=None, symmetry=None,
                 arclength_scale=None, stop_reasons=None, lstsq_rcond: float = LSTSQ_RCOND):
        if fd not in ("forward", "central"):
            raise RailhuntInputError(f"fd must be 'forward' or 'central', got {fd!r}")
        if int(n_steps) < 4:
            raise RailhuntInputError(f"n_steps must be ≥ 4, got {n_steps}")
        self.rhs, self.args_of, self.n = rhs, args_of, int(n_state)
        self.section = section
        self.n_steps = int(n_steps)
        self.symmetry = None
        if symmetry is not None:
            self.symmetry = reflection(symmetry, int(n_state))
            self.n_steps += self.n_steps % 2
        # the shooting map: the flow over T, or over T/2 (then reflected) for symmetric orbits
        self.map_fraction = 1.0 if self.symmetry is None else 0.5
        self.map_steps = int(round(self.n_steps * self.map_fraction))
        self.compiled = compiled
        self.stability_tol = float(stability_tol)
        self.hook = hook if hook is not None else plain_hook
        self.start = start if start is not None else no_start
        self.check = check if check is not None else no_check
        self.jac = jac
        self.fd, self.fd_eps = fd, float(fd_eps)
        self.fd_eps_period = None if fd_eps_period is None else float(fd_eps_period)
        fixed = sorted({int(i) for i in fixed})
        if any(not 0 <= i < self.n for i in fixed):
            raise RailhuntInputError("fixed state index outside the state vector")
        self.fixed = np.array(fixed, dtype=int)
        self.active = np.array([i for i in range(self.n) if i not in set(fixed)], dtype=int)
        if self.symmetry is not None and not np.array_equal(np.sort(self.symmetry.perm[self.active]), self.active):
            raise RailhuntInputError("symmetry exchanges a fixed state with an active one")
        if np.any(self.section.normal[self.fixed] != 0):
            raise RailhuntInputError("the section must not involve a fixed state")
        self.scale = np.ones(self.n) if scale is None else np.broadcast_to(np.asarray(scale, float), (self.n,)).copy()
        self.residual_scale = (self.scale.copy() if residual_scale is None
                               else np.broadcast_to(np.asarray(residual_scale, float), (self.n,)).copy())
        self.arclength_scale = (self.residual_scale.copy() if arclength_scale is None
                                else np.broadcast_to(np.asarray(arclength_scale, float), (self.n,)).copy())
        self.parameter_scale = float(parameter_scale)
        self.state_names = list(state_names) if state_names is not None else [f"x{i}" for i in range(self.n)]
        self.state_units = list(state_units) if state_units is not None else ["-"] * self.n
        self.parameter_name, self.parameter_unit = parameter_name, parameter_unit
        if observables is None:
            c = np.eye(self.n)[self.active]
            observables = (c, [self.state_names[i] for i in self.active], [self.state_units[i] for i in self.active])
        self.obs_matrix = np.atleast_2d(np.asarray(observables[0], dtype=float))
        self.obs_names, self.obs_units = list(observables[1]), list(observables[2])
        self.base = np.zeros(self.n)        # values of the fixed states
        self.workers = usable_cores() if int(workers) == -1 else max(1, int(workers))
        self._pool = None
        self.n_runs = 0                     # integrations done (for benchmarks)
        self.stop_reasons = dict(stop_reasons or {})
        self.lstsq_rcond = float(lstsq_rcond)   # cut-off of the least-squares steps (LSTSQ_RCOND)
        self.last_stop = None               # (status, parameter, why) of the last run that stopped
        if compiled:
            enable_cache(*(f for f in (rhs, self.hook, self.start, self.check, jac) if f is not None))
        self._kernel = flow_end_states

    def whole_period(self) -> "ShootingProblem":
        """The same problem on the map of the whole period (a symmetric problem's symmetric orbits
        are its roots too): the same unknowns, scales, steps per period, integrator and threads, and
        the fixed states' values as they are now (``base``, shared until either problem packs a
        new start)."""
        other = copy.copy(self)
        other.symmetry = None
        other.map_fraction, other.map_steps = 1.0, self.n_steps
        other.n_runs = 0
        return other

    # -- packing ----------------------------------------------------------------------------
    @property
    def m(self) -> int:
        """Number of unknowns (active states + period)."""
        return self.active.size + 1

    def pack(self, x, period) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        self.base = x.copy()
        return np.concatenate([x[self.active], [float(period)]])

    def state(self, u) -> np.ndarray:
        x = self.base.copy()
        x[self.active] = u[:-1]
        return x

    def u_scale(self, period_scale: float) -> np.ndarray:
        """Scale of the unknowns (active arclength scales, then the period's).

        By default the residual scales, not the state scales: a state that does not repeat better
        than some size (``residual_scale``) moves by that much between neighbouring orbits at
        random, and measured in its own scale it would swamp the arclength and the secant of a
        branch; ``arclength_scale`` where a state moves fast for another reason.
        """
        return np.concatenate([self.arclength_scale[self.active], [period_scale]])

    def f_scale(self) -> np.ndarray:
        """Scale of the equations: residual scales of the states, and the section's value per unit move."""
        sec = float(np.sum(np.abs(self.section.normal) * self.scale)) or 1.0
        return np.concatenate([self.residual_scale[self.active], [sec]])

    # -- flows ------------------------------------------------------------------------------
    def flow(self, x0s, period: float, p: float):
        """The shooting map of each row of ``x0s``: the end state of a run over T, or R φ(x0, T/2) for a
        symmetric problem; and the run statuses."""
        return self.flows([(x0s, period, p)])[0]

    def flows(self, jobs):
        """:meth:`flow` of several batches ``[(x0s, T, p), …]``, each with its own period and parameter,
        run side by side on the threads: a linearisation's runs with T and p moved go beside its
        columns instead of after them."""
        res = self._flows([(x0s, period * self.map_fraction, p) for x0s, period, p in jobs], self.map_steps)
        if self.symmetry is not None:
            res = [(self.symmetry.apply(out), status) for out, status in res]
        return res

    def _flows(self, jobs, n_steps: int):
        """End states and statuses of runs of ``n_steps`` RK4 steps over each batch's period from
        each row of its ``x0s``. With ``workers`` threads the rows are shared out in chunks (a
        batch of at least two rows per thread split in ``workers`` parts, the largest chunks
        first), so that no thread waits while another runs a lone run after a batch."""
        results, parts, starts = [], [], []
        for x0s, period, _ in jobs:
            x0s = np.ascontiguousarray(np.atleast_2d(x0s), dtype=float)
            k = x0s.shape[0]
            starts.append(x0s)
            results.append((np.full_like(x0s, np.nan), np.full(k, -1, dtype=np.int64)))
            if not (np.isfinite(period) and period > 0):
                parts.append([])
            elif k >= 2 * self.workers:
                parts.append(np.array_split(np.arange(k), self.workers))
            else:
                parts.append([np.arange(k)])
        threaded = self.compiled and self.workers > 1 and sum(len(q) for q in parts) > 1
        chunks = []
        for b, ((_, period, p), x0s, idxs) in enumerate(zip(jobs, starts, parts)):
            if not idxs:
                self.last_stop = (-1, float(p), f"a trial period of {period:.6g} s")
                continue
            args = self.args_of(p)
            # every thread its own copy of the model's work arrays, made here before the next
            # batch's args_of and not on the thread
            chunks += [(b, idx, x0s[idx], float(period), _copy_args(args) if threaded else args) for idx in idxs]
        if threaded:
            from concurrent.futures import ThreadPoolExecutor

            if self._pool is None:
                self._pool = ThreadPoolExecutor(self.workers)
            chunks.sort(key=lambda c: -c[1].size)
            done = list(self._pool.map(lambda c: self._run_chunk(c[2], c[3], n_steps, c[4], True), chunks))
        else:
            done = [self._run_chunk(c[2], c[3], n_steps, c[4], False) for c in chunks]
        for (b, idx, *_), (o, st) in zip(chunks, done):
            results[b][0][idx], results[b][1][idx] = o, st
            self.n_runs += idx.size
        for (_, _, p), (_, status), idxs in zip(jobs, results, parts):
            bad = np.nonzero(status)[0]
            if bad.size and idxs:
                self.last_stop = (int(status[bad[0]]), float(p), "")
        return results

    def _run_chunk(self, x0s, period: float, n_steps: int, args, threaded: bool):
        """End states (NaN where a run stopped) and statuses of runs from the rows of ``x0s``
        (:meth:`_flows`): by the kernel that releases the GIL (on a thread), by the compiled kernel,
        or as plain Python on the integrator's ``py_func``."""
        out = np.empty_like(x0s)
        status = np.zeros(x0s.shape[0], dtype=np.int64)
        if self.compiled:
            kern = flow_end_states_nogil if threaded else self._kernel
            kern(self.rhs, self.hook, self.start, self.check, x0s, period, n_steps, args, out, status)
            return out, status
        rhs, hook, start, check = self.rhs.py_func, self.hook.py_func, self.start.py_func, self.check.py_func
        for c in range(x0s.shape[0]):
            x0 = x0s[c].copy()
            start(0.0, x0, args)
            _, xs, ns, code, _ = rk4_hooked.py_func(rhs, hook, check, x0, 0.0, period, period / n_steps, n_steps,
                                                    args)
            status[c] = code
            out[c] = xs[ns - 1] if code == 0 else np.nan
        return out, status

    def stop_text(self) -> str:
        """The last stopped run in words ("" if none stopped)."""
        if self.last_stop is None:
            return ""
        code, p, why = self.last_stop
        reason = why or status_message(code, math.nan, self.stop_reasons).split(" at t")[0]
        return f"the last run that stopped ({self.parameter_name} = {p:.6g} {self.parameter_unit}): {reason}"

    def trajectory(self, x0, period: float, p: float, save_every: int = 1):
        """The orbit sampled every ``save_every`` steps: (t [s], x (k, n))."""
        return self.run(x0, period, p, period / self.n_steps, save_every)

    def run(self, x0, duration: float, p: float, dt: float, save_every: int = 1):
        """A run of the flow's integrator over ``duration`` [s] at step ``dt`` [s]: (t [s], x (k, n))."""
        args = self.args_of(p)
        x0 = np.ascontiguousarray(x0, dtype=float).copy()
        rhs, hook, start, check = self.rhs, self.hook, self.start, self.check
        kern = rk4_hooked
        if not self.compiled:
            rhs, hook, start, check, kern = rhs.py_func, hook.py_func, start.py_func, check.py_func, kern.py_func
        start(0.0, x0, args)
        t, x, n_saved, code, _ = kern(rhs, hook, check, x0, 0.0, float(duration), float(dt), int(save_every), args)
        return t[:n_saved].copy(), x[:n_saved].copy()

    def residual(self, u, p) -> np.ndarray:
        x0 = self.state(u)
        end, status = self.flow(x0[None, :], u[-1], p)
        return self._residual(x0, end[0])

    def _residual(self, x0, end) -> np.ndarray:
        return np.concatenate([(end - x0)[self.active], [self.section.value(x0)]])

    def _steps(self, x0, period, p):
        h = self.fd_eps * np.maximum(np.abs(x0), self.scale)
        h = (x0 + h) - x0
        hT = (period * (1.0 + (self.fd_eps_period or self.fd_eps))) - period
        hp = (p + self.fd_eps * max(abs(p), self.parameter_scale)) - p
        return h, hT, hp

    def linearize(self, u, p) -> Linearization:
        """F, ∂F/∂u, ∂F/∂p and the monodromy matrix at (u, p)."""
        x0 = self.state(u)
        period = float(u[-1])
        na = self.active.size
        h, hT, hp = self._steps(x0, period, p)
        ok = True
        failed = ""
        if self.jac is not None:
            args = self.args_of(p)
            jac_fn = self.jac if self.compiled else self.jac.py_func
            rhs_fn = self.rhs if self.compiled else self.rhs.py_func
            kern = rk4_variational if self.compiled else rk4_variational.py_func
            end, phi, w = kern(rhs_fn, jac_fn, x0.copy(), period * self.map_fraction, self.map_steps, args)
            w = w * self.map_fraction
            if self.symmetry is not None:
                end, phi, w = self.symmetry.apply(end), self.symmetry.apply(phi.T).T, self.symmetry.apply(w)
            self.n_runs += 1
            mono = phi[np.ix_(self.active, self.active)]
            d_t = w[self.active]
            endp, st = self.flow(x0[None, :], period, p + hp)
            d_p = (endp[0] - end)[self.active] / hp
            ok = bool(np.all(np.isfinite(end)) and st[0] == 0)
        else:
            cols = np.repeat(x0[None, :], na + 1, axis=0)
            cols[np.arange(1, na + 1), self.active] += h[self.active]
            if self.fd == "central":
                back = np.repeat(x0[None, :], na, axis=0)
                back[np.arange(na), self.active] -= h[self.active]
                cols = np.vstack([cols, back])
            one = x0[None, :]
            jobs = [(cols, period, p), (one, period + hT, p), (one, period, p + hp)]
            if self.fd == "central":
                jobs += [(one, period - hT, p), (one, period, p - hp)]
            (ends, st), (endT, stT), (endp, stp), *minus = self.flows(jobs)
            end = ends[0]
            if self.fd == "central":
                (endTm, _), (endpm, _) = minus
                mono = ((ends[1:na + 1] - ends[na + 1:]) / (2.0 * h[self.active])[:, None]).T[self.active]
                d_t = ((endT[0] - endTm[0]) / (2.0 * hT))[self.active]
                d_p = ((endp[0] - endpm[0]) / (2.0 * hp))[self.active]
            else:
                mono = ((ends[1:na + 1] - end[None, :]) / h[self.active][:, None]).T[self.active]
                d_t = ((endT[0] - end) / hT)[self.active]
                d_p = ((endp[0] - end) / hp)[self.active]
            bad = np.nonzero(st != 0)[0]
            ok = bool(bad.size == 0 and stT[0] == 0 and stp[0] == 0)
            if bad.size:
                j = (bad[0] - 1) % max(na, 1)
                failed = "base run" if bad[0] == 0 else self.state_names[self.active[j]]
        res = self._residual(x0, end)
        fu = np.zeros((self.m, self.m))
        fu[:na, :na] = mono - np.eye(na)
        if self.symmetry is not None:
            mono = mono @ mono          # the whole period: μ = ν²
        fu[:na, na] = d_t
        fu[na, :na] = self.section.normal[self.active]
        fp = np.concatenate([d_p, [0.0]])
        ok = ok and bool(np.all(np.isfinite(fu)) and np.all(np.isfinite(fp)))
        return Linearization(res, fu, fp, mono, end, ok, failed, self.vector_field(x0, p)[self.active])

    def vector_field(self, x0, p) -> np.ndarray:
        """f(x0; p) as the flow's first step sees it (after the start function)."""
        args = self.args_of(p)
        x = np.ascontiguousarray(x0, dtype=float).copy()
        out = np.zeros(self.n)
        start, rhs = (self.start, self.rhs) if self.compiled else (self.start.py_func, self.rhs.py_func)
        start(0.0, x, args)
        rhs(0.0, x, out, args)
        return out

    def smoothness_defect(self, u, p):
        """Per active state: mismatch of forward and backward differences of the flow [-].

        ‖D⁺_j − D⁻_j‖ / ‖D⁺_j + D⁻_j‖·2 for column j of the monodromy matrix; near 0 where the flow is
        smooth in that state, of order 1 where a switching (stick–slip, a stop, flange contact) lies
        within the finite-difference step. Costs 2·n_active runs.
        """
        return self.smoothness_measures(u, p)[0]

    def smoothness_measures(self, u, p):
        """Per active state: the defect of :meth:`smoothness_defect` [-] and the one-sided ratio
        min(‖D⁺_j‖, ‖D⁻_j‖)/max(…) [-], near 0 where a perturbation one way is wiped out and the
        other way kept (a dry-friction state at its limit, whose defect is then 2 at every orbit of
        a branch, converged or not). Costs 2·n_active runs."""
        x0 = self.state(u)
        period = float(u[-1])
        h, _, _ = self._steps(x0, period, p)
        na = self.active.size
        fwd = np.repeat(x0[None, :], na, axis=0)
        fwd[np.arange(na), self.active] += h[self.active]
        bwd = np.repeat(x0[None, :], na, axis=0)
        bwd[np.arange(na), self.active] -= h[self.active]
        base, _ = self.flow(x0[None, :], period, p)
        ef, _ = self.flow(fwd, period, p)
        eb, _ = self.flow(bwd, period, p)
        sc = self.scale[None, :]
        dp = (ef - base) / sc
        dm = (base - eb) / sc
        num = np.linalg.norm(dp - dm, axis=1)
        den = np.linalg.norm(dp + dm, axis=1) + 1e-300
        a, b = np.linalg.norm(dp, axis=1), np.linalg.norm(dm, axis=1)
        return 2.0 * num / den, np.minimum(a, b) / (np.maximum(a, b) + 1e-300)

    def smoothness_report(self, u, p) -> str:
        """Where the flow is not smooth at (u, p), in words: the least smooth state apart from those
        held at a one-sided limit (named separately), with its defect (:meth:`smoothness_measures`)."""
        defect, ratio = self.smoothness_measures(u, p)
        names = [self.state_names[j] for j in self.active]
        held = np.flatnonzero(ratio < ONE_SIDED_RATIO)
        rest = np.setdiff1d(np.arange(defect.size), held)
        parts = []
        if rest.size:
            k = rest[np.argmax(defect[rest])]
            parts.append(f"least smooth state {names[k]} (forward/backward differences of the flow differ by "
                         f"{100 * defect[k]:.0f} %)")
        if held.size:
            shown = ", ".join(names[j] for j in held[:4]) + (", …" if held.size > 4 else "")
            parts.append(f"{held.size} state(s) one-sided, a perturbation one way wiped out as at a friction "
                         f"limit (non-smooth on converged orbits too): {shown}")
        return "; ".join(parts)

    # -- orbit measures -----------------------------------------------------------------------
    def measure(self, x0, period, p, save_every: int = 1):
        """Amplitudes of the observables over the orbit: max |y| and half the peak-to-peak motion."""
        t, x = self.trajectory(x0, period, p, save_every)
        y = x @ self.obs_matrix.T
        return np.max(np.abs(y), axis=0), 0.5 * np.ptp(y, axis=0), t, x


# ---------------------------------------------------------------------------------------------
# Floquet multipliers
# ---------------------------------------------------------------------------------------------
def floquet_multipliers(monodromy) -> np.ndarray:
    """Eigenvalues of the monodromy matrix, sorted by decreasing modulus."""
    mu = np.linalg.eigvals(np.asarray(monodromy, dtype=float))
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def nontrivial_multipliers(multipliers) -> tuple[np.ndarray, complex]:
    """The multipliers without the trivial one (the one closest to 1), and that one."""
    mu = np.asarray(multipliers)
    k = int(np.argmin(np.abs(mu - 1.0)))
    return np.delete(mu, k), complex(mu[k])


def section_basis(normal) -> np.ndarray:
    """An orthonormal basis (n, n − 1) of the section's tangent space {x : nᵀx = 0}."""
    import scipy.linalg

    return scipy.linalg.null_space(np.asarray(normal, dtype=float)[None, :])


def poincare_jacobian(monodromy, flow, normal):
    """The derivative of the return map of the section nᵀx = c at a periodic orbit, on the
    section's tangent space: (Q, Qᵀ (I − f nᵀ/(nᵀf)) M Q) with Q = :func:`section_basis`.

    M ``monodromy``, f ``flow`` = f(x0) and n ``normal`` on the same (active) states. The
    projection along the flow takes out the trivial direction: for a monodromy with M f = f its
    eigenvalues are M's nontrivial multipliers, and where M does not map f onto itself (a
    fixed-step map with dry friction: on the Y25 wagon the trivial multiplier comes out 0.90–1.31)
    they are those of the return map, which a perturbation followed on the same map shows
    (:func:`railhunt.dynamics.growth.perturbation_growth`; docs/continuation.md, "Which
    multipliers converge in the map step?"). None where the flow runs along the section.
    """
    m = np.asarray(monodromy, dtype=float)
    f = np.asarray(flow, dtype=float)
    n = np.asarray(normal, dtype=float)
    nf = float(n @ f)
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(m)) and abs(nf) > 1e-12 * np.linalg.norm(n) * np.linalg.norm(f)):
        return None
    q = section_basis(n)
    p = m - np.outer(f, n @ m) / nf
    return q, q.T @ p @ q


def _vector_field(lin):
    """f(x0) on the active states where the linearisation has a usable one, else None."""
    f0 = getattr(lin, "vector_field", None)
    return f0 if f0 is not None and np.all(np.isfinite(f0)) and np.any(f0) else None


def flow_alignment(lin: "Linearization", vec, scale):
    """|cos| of the angle between each eigenvector (column of ``vec``) and the flow, in the scaled
    norm; None where the linearisation has no flow direction.

    The flow is f(x0) itself where the linearisation has it (∂φ/∂T of a fixed-step map also holds
    the change of the discretisation with the step T/N, which an expanding direction amplifies),
    else the column ∂F/∂T.
    """
    na = lin.monodromy.shape[0]
    f0 = _vector_field(lin)
    flow = (f0 if f0 is not None else lin.f_u[:na, na]) / scale
    nf = np.linalg.norm(flow)
    if not (np.isfinite(nf) and nf > 0):
        return None
    v = vec / scale[:, None]
    return np.abs(flow @ v) / (np.linalg.norm(v, axis=0) * nf)


def floquet_split(lin: "Linearization", scale, normal=None) -> tuple[np.ndarray, complex, float]:
    """Multipliers of a linearisation without the trivial one: (rest by decreasing modulus, trivial, alignment).

    With the section's ``normal`` (on the active states), the rest are the multipliers of the
    return map (:func:`poincare_jacobian`), which contain no trivial multiplier to tell apart.
    Without it, or where the linearisation has no f(x0), the trivial multiplier is the eigenvalue
    whose eigenvector is most nearly parallel to f(x0) (in the scaled norm), and the rest are the
    others. For a smooth model and a fine step it is 1 to the accuracy of the differences; a
    discretisation that is not invariant under a shift of the start point along the orbit (the
    split dry-friction scheme is first order; dry friction and impacts on a fixed step) moves it
    away from 1, and "closest to 1" could pick a physical multiplier instead. Measured on the
    wagon: the eigenvector alignment can fail too (two eigenvectors with cos 0.85 and 0.82), and
    the orbit is then counted unstable; the return map's multipliers are not. ``trivial`` and
    ``alignment`` (|cos| of the angle between its eigenvector and f) are given either way.
    """
    na = lin.monodromy.shape[0]
    try:
        mu, vec = np.linalg.eig(lin.monodromy)
    except np.linalg.LinAlgError:
        return np.full(na - 1, np.nan + 0j), complex("nan"), math.nan
    cos = flow_alignment(lin, vec, scale)
    if cos is None:
        rest, triv = nontrivial_multipliers(mu)
        return rest[np.argsort(-np.abs(rest), kind="stable")], triv, math.nan
    k = int(np.argmax(cos))
    rest = np.delete(mu, k)
    f0 = _vector_field(lin)
    if normal is not None and f0 is not None:
        pj = poincare_jacobian(lin.monodromy, f0, normal)
        if pj is not None:
            try:
                rest = np.linalg.eigvals(pj[1])
            except np.linalg.LinAlgError:
                pass
    return rest[np.argsort(-np.abs(rest), kind="stable")], complex(mu[k]), float(cos[k])


def stability_of(multipliers, tol: float = 1e-6) -> tuple[bool, int]:
    """(stable, number of multipliers with |μ| > 1 + tol); pass the nontrivial ones."""
    n_out = int(np.sum(np.abs(np.asarray(multipliers)) > 1.0 + tol))
    return n_out == 0, n_out


#: The three verdicts of :func:`stability_class`.
STABILITY_CLASSES = ("stable", "unstable", "undetermined")


def stability_class(multipliers, tol: float = 1e-6) -> str:
    """What the nontrivial multipliers of an orbit show about its stability.

    Parameters
    ----------
    multipliers : array_like, complex
        The Floquet multipliers without the trivial one (:func:`floquet_split`) [-].
    tol : float
        How well they are resolved [-]: the band 1 − tol ≤ |μ| ≤ 1 + tol cannot be told from the
        unit circle.

    Returns
    -------
    str
        "unstable" where some |μ| > 1 + tol; "stable" where every |μ| < 1 − tol; else
        "undetermined": the largest lies within ``tol`` of the unit circle (a multiplier that has
        just crossed, an undamped mode, a sticking friction state), or there are none or they are
        not finite, so the stability is not shown at this accuracy.
    """
    mu = np.abs(np.asarray(multipliers))
    if mu.size == 0 or not np.all(np.isfinite(mu)):
        return "undetermined"
    if np.any(mu > 1.0 + tol):
        return "unstable"
    return "stable" if np.all(mu < 1.0 - tol) else "undetermined"


# ---------------------------------------------------------------------------------------------
# one orbit by Newton's method
# ---------------------------------------------------------------------------------------------
@dataclass
class PeriodicOrbit:
    """One periodic orbit found by shooting.

    Attributes
    ----------
    parameter : float
        Parameter value p [parameter unit].
    state : ndarray (n,)
        The orbit's point on the section [state units].
    period : float
        T [s].
    multipliers : ndarray, complex
        Floquet multipliers (eigenvalues of the monodromy matrix on the active states).
    trivial_multiplier : complex
        The one closest to 1 (exactly 1 for an exact orbit of an autonomous system).
    stable : bool
        All nontrivial multipliers inside the unit circle.
    amplitude, oscillation : ndarray (k,)
        max |y| and half the peak-to-peak motion of every observable over the orbit.
    residual : float
        Scaled max-norm of F at the solution [-].
    iterations : int
        Newton iterations.
    condition : float
        Condition number of the scaled Newton matrix at the solution.
    status, message : str
        "ok"; "stationary" (Newton found a stationary solution, which solves the shooting equations
        for any period); "failed" with what stopped Newton.
    """

    parameter: float
    state: np.ndarray
    period: float
    multipliers: np.ndarray
    trivial_multiplier: complex
    stable: bool
    amplitude: np.ndarray
    oscillation: np.ndarray
    residual: float
    iterations: int
    condition: float
    status: str = "ok"
    message: str = "ok"
    observables: list = field(default_factory=list)
    units: list = field(default_factory=list)
    t: np.ndarray | None = field(default=None, repr=False)
    x: np.ndarray | None = field(default=None, repr=False)
    state_names: list = field(default_factory=list, repr=False)

    def to_xarray(self):
        """The orbit sampled over one period, with its multipliers and amplitudes."""
        import xarray as xr

        ds = xr.Dataset(
            {"multiplier_real": ("multiplier", self.multipliers.real),
             "multiplier_imag": ("multiplier", self.multipliers.imag),
             "amplitude": ("observable", self.amplitude, {"long_name": "max |y| over the orbit"}),
             "oscillation": ("observable", self.oscillation, {"long_name": "half the peak-to-peak motion"})},
            coords={"observable": self.observables, "multiplier": np.arange(self.multipliers.size)},
            attrs={"parameter": self.parameter, "period_s": self.period, "stable": int(self.stable),
                   "residual": self.residual, "status": self.status, "message": self.message})
        ds["observable_unit"] = ("observable", list(self.units))
        if self.t is not None:
            ds = ds.assign_coords(time=("time", self.t, {"units": "s"}))
            for k, name in enumerate(self.state_names):
                ds[name] = ("time", self.x[:, k])
        return ds

    def plot(self, ax=None, **kwargs):
        """The orbit in the plane of its first two observables (see :mod:`railhunt.plots.continuation`)."""
        from railhunt.plots.continuation import plot_orbit

        return plot_orbit(self, ax=ax, **kwargs)


def _scaled_solve(a, b, rcond: float = LSTSQ_RCOND):
    """Least-squares (minimum-norm) solution of a x = b and the condition number of a."""
    try:
        s = np.linalg.svd(a, compute_uv=False)
        cond = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
        x, *_ = np.linalg.lstsq(a, b, rcond=rcond)
    except np.linalg.LinAlgError:
        return np.full(a.shape[1], np.nan), math.inf
    return x, cond


def _worst(values, names):
    k = int(np.nanargmax(np.abs(values)))
    return names[k], float(values[k])


def find_periodic_orbit(problem: ShootingProblem, x0, period: float, p: float, *, tol: float = 1e-8,
                        max_iter: int = 20, period_scale: float | None = None, measure: bool = True,
                        diagnose: bool = True) -> PeriodicOrbit:
    """A periodic orbit near (x0, T) at fixed p by Newton's method on the shooting equations.

    Parameters
    ----------
    problem : ShootingProblem
    x0 : array_like (n,)
        Start guess (a point near the section) [state units].
    period : float
        Start guess of the period [s].
    p : float
        Parameter value.
    tol : float
        Convergence: scaled max-norm of F and of the Newton step below ``tol`` [-].
    max_iter : int
        Newton iterations.
    period_scale : float, optional
        Scale of T (default the start guess).
    measure : bool
        Sample the converged orbit for amplitudes.
    diagnose : bool
        On failure, find the state in which the flow is least smooth (2·n extra runs).

    Returns
    -------
    PeriodicOrbit
        ``status`` "ok" or "failed"; the message gives the residual, the condition number, the
        largest residual component and (``diagnose``) the least smooth state.

    Notes
    -----
    Newton steps are least-squares (minimum-norm) solutions of the scaled linear system, so that a
    neutral family of orbits (a dry-friction element that sticks all round the orbit leaves a
    multiplier at 1) does not stop the iteration; a step that raises the residual is halved up to
    4 times (damped Newton, e.g. Deuflhard, "Newton Methods for Nonlinear Problems", 2004, §3).
    """
    u = problem.pack(x0, period)
    su = problem.u_scale(period_scale or period)
    sf = problem.f_scale()
    lin = None
    cond = math.nan
    res_norm = math.inf
    names = [problem.state_names[i] for i in problem.active] + ["phase condition"]
    stalled = False
    for it in range(1, max_iter + 1):
        lin = problem.linearize(u, p)
        if not lin.ok:
            return _failed_orbit(problem, u, p, it, math.inf, cond,
                                 f"the integration stopped (run perturbed in {lin.failed_column or 'the parameter'})")
        fs = lin.residual / sf
        res_norm = float(np.max(np.abs(fs)))
        if res_norm < tol:          # the guess is already an orbit to the tolerance
            return _orbit(problem, u, p, lin, it - 1, res_norm, measure)
        a = lin.f_u * su[None, :] / sf[:, None]
        du, cond = _scaled_solve(a, -fs, problem.lstsq_rcond)
        if not np.all(np.isfinite(du)):
            break
        lam = 1.0
        merit = float(np.linalg.norm(fs))
        for _ in range(5):
            u_new = u + lam * du * su
            r_new = problem.residual(u_new, p)
            rn = float(np.max(np.abs(r_new / sf)))
            # the merit function of damped Newton is the 2-norm (Deuflhard 2004, §3.1); on a noisy
            # map a step that lowers most residuals may raise the largest one a little
            if np.isfinite(rn) and (float(np.linalg.norm(r_new / sf)) < merit or rn < tol):
                break
            lam *= 0.5
        else:
            stalled = True      # no step along the Newton direction lowers the residual: keep u
            break
        u = u_new
        if rn < tol:
            lin = problem.linearize(u, p)
            return _orbit(problem, u, p, lin, it, rn, measure)
    worst, val = _worst(lin.residual / sf if lin is not None else np.array([np.nan]), names)
    how = (f"stalled after {it} iterations (no step along the Newton direction lowers the residual)" if stalled
           else f"did not converge in {max_iter} iterations")
    msg = (f"Newton {how} at {problem.parameter_name} = {p:.6g}: "
           f"scaled residual {res_norm:.3g} (largest in {worst}), condition number {cond:.3g}")
    if diagnose and lin is not None and lin.ok:
        msg += "; " + problem.smoothness_report(u, p)
    return _failed_orbit(problem, u, p, max_iter, res_norm, cond, msg)


def _failed_orbit(problem, u, p, it, res, cond, msg):
    na = problem.active.size
    k = len(problem.obs_names)
    return PeriodicOrbit(float(p), problem.state(u), float(u[-1]), np.full(na, np.nan + 0j), complex("nan"),
                         False, np.full(k, np.nan), np.full(k, np.nan), float(res), int(it), float(cond),
                         status="failed", message="failed: " + msg, observables=problem.obs_names,
                         units=problem.obs_units)


def _orbit(problem, u, p, lin, it, res, measure):
    mu = floquet_multipliers(lin.monodromy)
    rest, triv, _ = floquet_split(lin, problem.scale[problem.active], problem.section.normal[problem.active])
    stable, _ = stability_of(rest, problem.stability_tol)
    sf = problem.f_scale()
    su = problem.u_scale(u[-1])
    _, cond = _scaled_solve(lin.f_u * su[None, :] / sf[:, None], np.zeros(problem.m))
    x0 = problem.state(u)
    if measure:
        amp, osc, t, x = problem.measure(x0, u[-1], p)
    else:
        amp = osc = np.full(len(problem.obs_names), np.nan)
        t = x = None
    status, message = "ok", f"ok: period {u[-1]:.6g} s after {it} Newton iterations, residual {res:.2g}"
    if measure:
        obs_scale = np.abs(problem.obs_matrix) @ problem.scale
        if float(np.max(osc / obs_scale)) < 1e-6:
            # a stationary solution solves the shooting equations for any period
            status, message = "stationary", (f"stationary: Newton converged to a stationary solution at "
                                             f"{problem.parameter_name} = {p:.6g} (no oscillation)")
    return PeriodicOrbit(float(p), x0, float(u[-1]), mu, triv, bool(stable), amp, osc, float(res), int(it),
                         float(cond), status=status, message=message, observables=problem.obs_names,
                         units=problem.obs_units, t=t, x=x, state_names=problem.state_names)


# ---------------------------------------------------------------------------------------------
# start guesses from simulations
# ---------------------------------------------------------------------------------------------
def section_crossings(t, x, section: Section, direction: int = 1):
    """Times and interpolated states where a sampled trajectory crosses a section.

    Parameters
    ----------
    t : ndarray (k,)
    x : ndarray (k, n)
    section : Section
    direction : {1, -1, 0}
        Crossings with the section value increasing (1), decreasing (−1), or both (0).

    Returns
    -------
    (ndarray (c,), ndarray (c, n))
        Crossing times (linear interpolation) and states.
    """
    s = (np.asarray(x) - section.anchor[None, :]) @ section.normal
    a, b = s[:-1], s[1:]
    if direction > 0:
        k = np.nonzero((a < 0) & (b >= 0))[0]
    elif direction < 0:
        k = np.nonzero((a > 0) & (b <= 0))[0]
    else:
        k = np.nonzero(a * b < 0)[0]
    w = a[k] / (a[k] - b[k])
    tc = t[k] + w * (t[k + 1] - t[k])
    xc = x[k] + w[:, None] * (x[k + 1] - x[k])
    return tc, xc


def crossing_states(problem: ShootingProblem, t, x, p: float, dt: float, direction: int = 1):
    """Section crossings of a sampled run of the problem's flow, each re-integrated at the flow's step.

    Interpolating between output samples (e.g. every 5 ms) misplaces every state that moves on a
    shorter time scale (a wheelset on its contact springs rings at ~160 Hz), and the crossing
    states then scatter from crossing to crossing by the interpolation error alone. Here each
    crossing is found again on a run from the sample before it at the step ``dt`` (that of the
    sampled run, so that the runs continue it exactly), and interpolated between two of its steps.

    Parameters
    ----------
    problem : ShootingProblem
        Its section, integrator and step (the period guess over N steps).
    t, x : ndarray (k,), (k, n)
        The sampled run (its samples exact states of the same flow, e.g. a simulation with the
        same method and step).
    p : float
        Parameter of the run.
    dt : float
        Integration step [s].
    direction : {1, -1, 0}
        As for :func:`section_crossings`.

    Returns
    -------
    (ndarray (c,), ndarray (c, n))
        Crossing times [s] and states.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    s = (x - problem.section.anchor[None, :]) @ problem.section.normal
    a, b = s[:-1], s[1:]
    k = np.nonzero(((a < 0) & (b >= 0)) if direction > 0 else (((a > 0) & (b <= 0)) if direction < 0 else (a * b < 0)))[0]
    tc, xc = [], []
    for i in k:
        h = float(t[i + 1] - t[i])
        ts, xs = problem.run(x[i], h, p, h / max(1, int(math.ceil(h / float(dt) - 1e-9))))
        tt, xx = section_crossings(ts, xs, problem.section, direction)
        if tt.size:
            tc.append(t[i] + tt[0])
            xc.append(xx[0])
    return np.array(tc), np.array(xc).reshape(len(xc), x.shape[1])


def orbit_from_trajectory(t, x, section: Section, direction: int = 1, n_last: int = 3):
    """A start guess (x0, T) from the end of a simulation that has settled on a cycle.

    The last section crossing and the mean spacing of the last ``n_last`` crossings.
    """
    tc, xc = section_crossings(t, x, section, direction)
    if tc.size < 2:
        raise RailhuntInputError("the trajectory crosses the section fewer than twice: no cycle to start from")
    k = min(n_last, tc.size - 1)
    return xc[-1].copy(), float((tc[-1] - tc[-1 - k]) / k)
