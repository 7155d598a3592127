"""Small reference systems with known answers, used to test the analysis machinery.

Every right-hand side follows the solver contract ``rhs(t, x, dxdt, args)``: it writes the state
derivative into the preallocated ``dxdt`` and returns nothing. They are numba kernels
(``@numba.njit(cache=True)``); ``.py_func`` is the plain-Python twin.

They live in the package (not in the tests) so that Dask worker processes can import them, and so
that a user can try an analysis on a system whose answer is known before running the wagon.

Systems
-------
* :func:`hopf_snlc_rhs` — normal form of a subcritical Hopf bifurcation with a saddle node of limit
  cycles, r' = μ r + r³ − r⁵, θ' = ω, in Cartesian coordinates, with an optional linear ramp of μ.
* :func:`lorenz_rhs` — the Lorenz (1963) system.
* :func:`double_hopf_rhs` — two uncoupled supercritical Hopf oscillators (a 2-torus: quasi-periodic
  motion when the frequency ratio is irrational).
* :func:`damped_oscillator_rhs` — a harmonically forced, linearly damped oscillator.
* :func:`wheelset_matrix` — the linear single wheelset on lateral and yaw springs (Wickens 1965).
"""
from __future__ import annotations

import math
import os
import uuid

import numba
import numpy as np


# ---------------------------------------------------------------------------------------------
# subcritical Hopf normal form with a saddle node of limit cycles
# ---------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def hopf_snlc_rhs(t, x, dxdt, args):
    """Normal form r' = μ r + r³ − r⁵, θ' = ω in Cartesian coordinates, μ optionally ramped.

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray, shape (2,)
        State (x, y) = (r cos θ, r sin θ) [-].
    dxdt : ndarray, shape (2,)
        Output: the state derivative [1/s].
    args : tuple of 4 floats
        ``(mu0, rate, t_ramp, omega)``: μ(t) = mu0 + rate·max(0, t − t_ramp) [-, 1/s, s]; ω is the
        angular frequency [rad/s]. ``rate = 0`` gives a constant μ.

    Notes
    -----
    With r² = x² + y², g = μ + r² − r⁴: x' = g x − ω y, y' = g y + ω x, so r' = g r and θ' = ω.
    The nonzero equilibria of r' are r² = (1 ± sqrt(1 + 4μ))/2: the "+" cycle is stable, the "−" one
    unstable; they exist for −1/4 < μ (the "−" one only for μ < 0) and meet in a saddle node of
    limit cycles at μ = −1/4, r² = 1/2. The origin is stable for μ < 0 and loses stability in a
    subcritical Hopf bifurcation at μ = 0 (e.g. Strogatz, "Nonlinear Dynamics and Chaos", 2nd ed.
    2015, §8.2, example of the subcritical Hopf normal form r' = μr + r³ − r⁵).
    """
    mu0, rate, t_ramp, omega = args
    mu = mu0 + rate * max(0.0, t - t_ramp)
    r2 = x[0] * x[0] + x[1] * x[1]
    g = mu + r2 - r2 * r2
    dxdt[0] = g * x[0] - omega * x[1]
    dxdt[1] = g * x[1] + omega * x[0]


def hopf_snlc_cycle_radius(mu, stable=True):
    """Radius of the limit cycles of :func:`hopf_snlc_rhs` at a constant μ.

    Parameters
    ----------
    mu : float or ndarray
        Bifurcation parameter [-].
    stable : bool
        The stable ("+") cycle if True, the unstable ("−") one otherwise.

    Returns
    -------
    float or ndarray
        r = sqrt((1 ± sqrt(1 + 4μ))/2) [-]; NaN where that cycle does not exist.
    """
    mu = np.asarray(mu, dtype=float)
    disc = 1.0 + 4.0 * mu
    with np.errstate(invalid="ignore"):
        root = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
        r2 = 0.5 * (1.0 + root) if stable else 0.5 * (1.0 - root)
        r = np.sqrt(np.where(r2 > 0.0, r2, np.nan))
    return r if r.ndim else float(r)


#: μ of the saddle node of limit cycles of :func:`hopf_snlc_rhs` (closed form, 1 + 4μ = 0) [-].
HOPF_SNLC_SADDLE_NODE = -0.25
#: μ of its (subcritical) Hopf bifurcation [-].
HOPF_SNLC_HOPF = 0.0


# ---------------------------------------------------------------------------------------------
# Lorenz
# ---------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def lorenz_rhs(t, x, dxdt, args):
    """The Lorenz (1963) system.

    Parameters
    ----------
    t : float
        Time [-].
    x : ndarray, shape (3,)
        State (x, y, z) [-].
    dxdt : ndarray, shape (3,)
        Output: the state derivative [-].
    args : tuple of 3 floats
        ``(sigma, rho, beta)``; the classic chaotic case is (10, 28, 8/3).

    Notes
    -----
    x' = σ(y − x), y' = x(ρ − z) − y, z' = xy − βz (Lorenz, J. Atmos. Sci. 20, 130, 1963).
    """
    sigma, rho, beta = args
    dxdt[0] = sigma * (x[1] - x[0])
    dxdt[1] = x[0] * (rho - x[2]) - x[1]
    dxdt[2] = x[0] * x[1] - beta * x[2]


# ---------------------------------------------------------------------------------------------
# two uncoupled supercritical Hopf oscillators: a 2-torus
# ---------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def double_hopf_rhs(t, x, dxdt, args):
    """Two uncoupled oscillators r_i' = r_i (1 − r_i²), θ_i' = ω_i (a stable 2-torus).

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray, shape (4,)
        State (x1, y1, x2, y2) [-].
    dxdt : ndarray, shape (4,)
        Output: the state derivative [1/s].
    args : tuple of 2 floats
        ``(omega1, omega2)`` [rad/s]; an irrational ratio gives quasi-periodic motion.
    """
    omega1, omega2 = args
    g1 = 1.0 - (x[0] * x[0] + x[1] * x[1])
    g2 = 1.0 - (x[2] * x[2] + x[3] * x[3])
    dxdt[0] = g1 * x[0] - omega1 * x[1]
    dxdt[1] = g1 * x[1] + omega1 * x[0]
    dxdt[2] = g2 * x[2] - omega2 * x[3]
    dxdt[3] = g2 * x[3] + omega2 * x[2]


# ---------------------------------------------------------------------------------------------
# forced damped oscillator (the deterministic sweep task)
# ---------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def damped_oscillator_rhs(t, x, dxdt, args):
    """Forced damped oscillator q'' + 2ζω0 q' + ω0² q = cos(Ω t).

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray, shape (2,)
        State (q, q') [m, m/s].
    dxdt : ndarray, shape (2,)
        Output: the state derivative [m/s, m/s²].
    args : tuple of 3 floats
        ``(omega0, zeta, omega_forcing)`` [rad/s, -, rad/s]; the forcing amplitude is 1 m/s².

    Notes
    -----
    Steady amplitude 1/sqrt((ω0² − Ω²)² + (2ζω0Ω)²) [m] (e.g. Den Hartog, "Mechanical
    Vibrations", 4th ed. 1956, ch. 2).
    """
    omega0, zeta, omega_f = args
    dxdt[0] = x[1]
    dxdt[1] = math.cos(omega_f * t) - 2.0 * zeta * omega0 * x[1] - omega0 * omega0 * x[0]


def damped_oscillator_amplitude(omega0, zeta, omega_forcing):
    """Closed-form steady amplitude of :func:`damped_oscillator_rhs` [m]."""
    return 1.0 / math.hypot(omega0**2 - omega_forcing**2, 2.0 * zeta * omega0 * omega_forcing)


def damped_oscillator_task(omega_forcing, *, omega0=2.0 * math.pi, zeta=0.05, duration=20.0,
                           dt=0.01, t_discard=10.0, call_log_dir=None):
    """A deterministic sweep task: forced damped oscillator at forcing frequency ``omega_forcing``.

    Parameters
    ----------
    omega_forcing : float
        Forcing angular frequency Ω [rad/s] (the swept value).
    omega0 : float
        Natural angular frequency [rad/s].
    zeta : float
        Damping ratio [-].
    duration, dt, t_discard : float
        Run length, RK4 step, and the transient discarded before measuring the amplitude [s].
    call_log_dir : str or path, optional
        If given, every call leaves a uniquely named empty file there (so that a test can count
        how many runs were computed, even in other processes).

    Returns
    -------
    xarray.Dataset
        ``q(time)`` [m] and the scalar ``amplitude`` (max |q| after ``t_discard``) [m].
    """
    import xarray as xr

    if call_log_dir is not None:
        tag = f"{float(omega_forcing):.12g}".replace("-", "m")
        open(os.path.join(os.fspath(call_log_dir), f"call_{tag}_{uuid.uuid4().hex}"), "w").close()
    n = int(round(duration / dt))
    from railhunt.solver import integrate

    r = integrate(damped_oscillator_rhs, np.zeros(2), (0.0, n * dt), method="rk4", dt=dt,
                  args=(float(omega0), float(zeta), float(omega_forcing)))
    t, x = r.t, r.x
    keep = t >= t_discard
    return xr.Dataset(
        {"q": ("time", x[:, 0], {"units": "m"}),
         "amplitude": ((), float(np.max(np.abs(x[keep, 0]))), {"units": "m"})},
        coords={"time": ("time", t, {"units": "s"})},
    )


def failing_task(value):
    """A sweep task that raises for negative values (to test failure records)."""
    import xarray as xr

    if value < 0:
        raise ValueError(f"negative value {value}")
    return xr.Dataset({"v": ((), float(value))})


# ---------------------------------------------------------------------------------------------
# linear single wheelset on lateral and yaw springs
# ---------------------------------------------------------------------------------------------
def wheelset_matrix(speed, *, mass=1380.0, yaw_inertia=906.0, r0=0.46, b0=0.75, conicity=0.2,
                    f11=1.0e7, f22=1.0e7, k_y=0.0, k_psi=0.0):
    """State matrix of the linear wheelset on lateral and yaw springs (Wickens 1965).

    Parameters
    ----------
    speed : float
        Forward speed V [m/s] (> 0).
    mass : float
        Wheelset mass m [kg].
    yaw_inertia : float
        Yaw moment of inertia I [kg m²].
    r0 : float
        Nominal rolling radius [m].
    b0 : float
        Half the distance between the tape circles [m].
    conicity : float
        Equivalent conicity λ [-].
    f11, f22 : float
        Longitudinal and lateral creep coefficients of one wheel [N].
    k_y : float
        Lateral stiffness to the (inertial, moving) frame [N/m].
    k_psi : float
        Yaw stiffness [N m/rad].

    Returns
    -------
    ndarray, shape (4, 4)
        A in x' = A x for x = (y [m], ψ [rad], y' [m/s], ψ' [rad/s]).

    Notes
    -----
    Linear creep (Kalker), no spin creep, no gravitational stiffness (Wickens 1965; Garg &
    Dukkipati, "Dynamics of Railway Vehicle Systems", 1984, ch. 6; Wickens, "Fundamentals of Rail
    Vehicle Dynamics", 2003, ch. 2)::

        m y'' + (2 f22 / V) y' − 2 f22 ψ + k_y y = 0
        I ψ'' + (2 f11 b0² / V) ψ' + (2 f11 b0 λ / r0) y + k_ψ ψ = 0

    from the creepages ξ_y = y'/V − ψ (lateral) and ξ_x = ±(b0 ψ'/V + λ y / r0) (longitudinal,
    opposite on the two wheels).
    """
    v = float(speed)
    a = np.zeros((4, 4))
    a[0, 2] = 1.0
    a[1, 3] = 1.0
    a[2, 0] = -k_y / mass
    a[2, 1] = 2.0 * f22 / mass
    a[2, 2] = -2.0 * f22 / (mass * v)
    a[3, 0] = -2.0 * f11 * b0 * conicity / (r0 * yaw_inertia)
    a[3, 1] = -k_psi / yaw_inertia
    a[3, 3] = -2.0 * f11 * b0**2 / (yaw_inertia * v)
    return a


def wheelset_rhs(t, x, dxdt, args):
    """The linear wheelset as a right-hand side ``rhs(t, x, dxdt, args)``, args = (speed, kwargs).

    Plain Python (not compiled): it exists to test :func:`railhunt.dynamics.linear.jacobian`.
    """
    speed, kwargs = args
    dxdt[:] = wheelset_matrix(speed, **kwargs) @ x


def rk4_fixed(rhs, x0, t0, dt, n_steps, args):
    """States at t0 + k·dt, k = 0 … n_steps, by classical RK4 (the solver's compiled RK4).

    Parameters
    ----------
    rhs : numba dispatcher
        Right-hand side following the solver contract.
    x0 : ndarray, shape (n,)
        Initial state.
    t0, dt : float
        Start time and step [s].
    n_steps : int
        Number of steps.
    args : tuple
        Passed to ``rhs``.

    Returns
    -------
    ndarray, shape (n_steps + 1, n)
    """
    from railhunt.solver import integrate

    r = integrate(rhs, np.asarray(x0, dtype=float), (t0, t0 + n_steps * dt), method="rk4", dt=dt, args=args)
    return r.x


def _enable_cross_process_cache():
    """Let the integrators' on-disk cache be found again in new processes (Dask workers).

    Uses :func:`railhunt.solver.cache.enable_cache` (deterministic dispatcher identities); without
    it, numba recompiles the integrator specialised on each rhs in every process (~3 s).
    """
    try:
        from railhunt.solver.cache import enable_cache

        return enable_cache(hopf_snlc_rhs, lorenz_rhs, double_hopf_rhs, damped_oscillator_rhs)
    except Exception:  # solver missing or changed: just compile once per process
        return 0


_enable_cross_process_cache()
