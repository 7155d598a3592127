"""Classical fourth-order Runge–Kutta with a fixed step, compiled with numba.

The right-hand side and check contract is described in :mod:`railhunt.solver`.
"""

import numba
import numpy as np

from railhunt.errors import RailhuntInputError
from railhunt.solver.status import NONFINITE, OK, STOPPED_BY_CHECK


def _rk4_real_stability_limit() -> float:
    """Length of the real-axis interval of absolute stability of classical RK4 [-].

    RK4 applied to y' = λy multiplies y by R(z) = 1 + z + z²/2 + z³/6 + z⁴/24, z = λh. On the
    negative real axis |R(z)| ≤ 1 down to the real root of R(z) = 1 other than 0, i.e. of
    1 + z/2 + z²/6 + z³/24 = 0: z ≈ −2.785293563 (Hairer & Wanner, Solving ODEs II, §IV.2,
    Fig. 2.1 and Table 2.1 of the stability domains of explicit RK methods).
    """
    roots = np.roots([1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0])
    real = [r.real for r in roots if abs(r.imag) < 1e-12]
    return float(-min(real))


#: RK4 is stable for real negative λ·dt down to −2.7853 (Hairer & Wanner II, §IV.2).
RK4_REAL_STABILITY_LIMIT = _rk4_real_stability_limit()

#: RK4 is stable for purely imaginary λ·dt up to 2√2 ≈ 2.828 (same source), for oscillatory modes.
RK4_IMAG_STABILITY_LIMIT = 2.0 * np.sqrt(2.0)


def rk4_stable_step(max_abs_eigenvalue: float, safety: float = 1.0) -> float:
    """Largest fixed RK4 step that is stable for a real decay rate of given magnitude.

    Parameters
    ----------
    max_abs_eigenvalue : float
        Largest |λ| of the (linearised) system, e.g. the stiffest force element's
        |∂(dK/dt)/∂K| [1/s].
    safety : float
        Factor ≤ 1 applied to the limit [-].

    Returns
    -------
    float
        safety · 2.7853 / |λ| [s]; ``inf`` when λ = 0.

    Notes
    -----
    Real-axis stability interval of classical RK4, [−2.7853, 0] (Hairer & Wanner, Solving ODEs II,
    §IV.2). For a lightly damped oscillatory mode the limit is the imaginary-axis one, 2√2/|λ|,
    which is slightly larger; the real one is the binding limit for dry-friction (Kolsch) states.
    """
    lam = abs(float(max_abs_eigenvalue))
    if not np.isfinite(lam):
        raise RailhuntInputError(f"rk4_stable_step: eigenvalue magnitude must be finite, got {max_abs_eigenvalue!r}")
    if not 0.0 < safety <= 1.0:
        raise RailhuntInputError(f"rk4_stable_step: safety must lie in (0, 1], got {safety!r}")
    if lam == 0.0:
        return np.inf
    return safety * RK4_REAL_STABILITY_LIMIT / lam


@numba.njit(cache=True)
def all_finite(x):
    """True when every entry of the 1-D array ``x`` is finite."""
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return False
    return True


@numba.njit(cache=True)
def no_check(t, x, args):
    """The check that never stops an integration (returns 0)."""
    return 0


@numba.njit(cache=True)
def rk4_n_steps(t0, t_end, dt):
    """Number of RK4 steps from t0 to t_end: ceil((t_end − t0)/dt), the last one shortened [-]."""
    n = int(np.ceil((t_end - t0) / dt - 1e-9))
    if n < 0:
        n = 0
    return n


@numba.njit(cache=True, nogil=True)   # nogil: studies run vehicles in threads (one model each)
def rk4_hooked(rhs, hook, check, x0, t0, t_end, dt, save_every, args):
    """Integrate x' = f(t, x) with classical RK4 at a fixed step.

    Parameters
    ----------
    rhs : numba-jitted function
        ``rhs(t, x, dxdt, args)`` writes dx/dt into ``dxdt`` (see :mod:`railhunt.solver`).
    check : numba-jitted function
        ``check(t, x, args) -> int``; 0 continues, nonzero stops (see :mod:`railhunt.solver`).
    x0 : ndarray of float64, shape (n,)
        Initial state [state units].
    t0, t_end : float
        Start and end time [s]; t_end ≥ t0.
    dt : float
        Step [s] (> 0). Steps are taken at t0 + i·dt; the last one is shortened to land on t_end.
    save_every : int
        Save the state after every ``save_every``-th step (≥ 1) [-].
    args : tuple
        Passed unchanged to ``rhs`` and ``check``.

    Returns
    -------
    t_saved : ndarray, shape (m,)
        Save times [s]; entries from ``n_saved`` on are NaN.
    x_saved : ndarray, shape (m, n)
        Saved states; rows from ``n_saved`` on are NaN.
    n_saved : int
        Number of valid (finite) saved samples.
    status : int
        ``OK``, a positive check code, or ``NONFINITE`` (see :mod:`railhunt.solver.status`).
    t_stop : float
        Time at which the integration ended [s]: t_end, the end of the step whose state the check
        rejected, or the end of the step that produced a non-finite state.

    Notes
    -----
    Hooked form: ``hook(rhs, t, x, dxdt, args)`` is called at the start and after every step; it
    may change ``x`` in place (algebraic or rate-independent states updated between steps, e.g.
    dry-friction states solved implicitly while the mechanics stay explicit) and must write
    dx/dt at the (changed) x into ``dxdt``, which serves as the next step's first stage.
    :func:`plain_hook` just calls ``rhs``, which is classical RK4 (:func:`rk4_fixed`).
    Classical RK4 (Kutta 1901; Hairer, Nørsett & Wanner, Solving ODEs I, §II.1, Table 1.2).
    Saved: x0 at t0, the state after every ``save_every``-th step, the state at t_end. On an early
    stop the last finite state is appended once (it may be off the save grid): for a check stop
    the state the check rejected (at t_stop), for a non-finite stop the last finite state (one
    step before t_stop). Work arrays are allocated once, before the loop.
    """
    n = x0.shape[0]
    n_steps = rk4_n_steps(t0, t_end, dt)
    n_save_max = n_steps // save_every + 2
    t_saved = np.full(n_save_max, np.nan)
    x_saved = np.full((n_save_max, n), np.nan)
    x = x0.copy()
    xt = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)

    if not all_finite(x):
        return t_saved, x_saved, 0, NONFINITE, t0
    hook(rhs, t0, x, k1, args)
    if not all_finite(x):
        return t_saved, x_saved, 0, NONFINITE, t0
    t_saved[0] = t0
    x_saved[0, :] = x
    n_saved = 1
    code = check(t0, x, args)
    if code != 0:
        return t_saved, x_saved, n_saved, code if code > 0 else STOPPED_BY_CHECK, t0

    status = OK
    t_stop = t_end
    t = t0
    saved_last = True  # the current state x is already the last saved sample
    for i in range(n_steps):
        if i < n_steps - 1:
            h = dt
            t_new = t0 + (i + 1) * dt
        else:
            h = t_end - t
            t_new = t_end
        h2 = 0.5 * h
        for j in range(n):
            xt[j] = x[j] + h2 * k1[j]
        rhs(t + h2, xt, k2, args)
        for j in range(n):
            xt[j] = x[j] + h2 * k2[j]
        rhs(t + h2, xt, k3, args)
        for j in range(n):
            xt[j] = x[j] + h * k3[j]
        rhs(t_new, xt, k4, args)
        h6 = h / 6.0
        for j in range(n):
            xt[j] = x[j] + h6 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
        if not all_finite(xt):
            status = NONFINITE
            t_stop = t_new
            if not saved_last:
                t_saved[n_saved] = t
                x_saved[n_saved, :] = x
                n_saved += 1
            break
        x, xt = xt, x
        t = t_new
        hook(rhs, t, x, k1, args)
        saved_last = False
        code = check(t, x, args)
        if code != 0 or (i + 1) % save_every == 0 or i == n_steps - 1:
            t_saved[n_saved] = t
            x_saved[n_saved, :] = x
            n_saved += 1
            saved_last = True
        if code != 0:
            status = code if code > 0 else STOPPED_BY_CHECK
            t_stop = t
            break
    return t_saved, x_saved, n_saved, status, t_stop


@numba.njit(cache=True)
def plain_hook(rhs, t, x, dxdt, args):
    """The hook of classical RK4: dx/dt at x, nothing changed."""
    rhs(t, x, dxdt, args)


@numba.njit  # not cached: it refers to plain_hook as a global, which numba's cache cannot key
def rk4_fixed(rhs, check, x0, t0, t_end, dt, save_every, args):
    """Integrate x' = f(t, x) with classical RK4 at a fixed step: :func:`rk4_hooked` with
    :func:`plain_hook` (see there for parameters and returns)."""
    return rk4_hooked(rhs, plain_hook, check, x0, t0, t_end, dt, save_every, args)
