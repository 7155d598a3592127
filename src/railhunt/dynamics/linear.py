"""Linear stability: Jacobians by central differences, eigen-analysis, linear critical speed.

The wagon wrapper linearises its right-hand side about the centred equilibrium (dry-friction
elements in stick) with :func:`jacobian`, and hands :func:`linear_critical_speed` a function
``jacobian_of_speed(V) -> ndarray (n, n)``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import scipy.linalg
import scipy.optimize

__all__ = ["jacobian", "eigen_analysis", "EigenAnalysis", "linear_critical_speed",
           "LinearStabilityResult", "track_eigenvalues"]


def jacobian(rhs: Callable, x0, args=(), eps: float = 1e-6, *, t: float = 0.0, scale=None):
    """Jacobian ∂f/∂x of a right-hand side ``rhs(t, x, dxdt, args)`` by central differences.

    Parameters
    ----------
    rhs : callable
        Right-hand side following the solver contract (writes into ``dxdt``).
    x0 : array_like, shape (n,)
        State at which to linearise (units of the model's states).
    args : tuple
        Passed to ``rhs``.
    eps : float
        Relative step [-]: state j is perturbed by h_j = eps·max(|x0_j|, scale_j).
    t : float
        Time at which ``rhs`` is evaluated [s].
    scale : array_like, shape (n,), optional
        Typical magnitude of each state (its unit) [state units]; default 1. Give it for states
        whose natural size is far from 1 (e.g. friction forces in N next to displacements in m).

    Returns
    -------
    ndarray, shape (n, n)
        J[i, j] = (f_i(x0 + h_j e_j) − f_i(x0 − h_j e_j)) / (2 h_j).

    Notes
    -----
    Central differences have a truncation error O(h²·f''') and a round-off error O(ε_mach·|f|/h);
    h ≈ ε_mach^(1/3)·|x| ≈ 6e-6·|x| balances the two (e.g. Nocedal & Wright, "Numerical
    Optimization", 2nd ed. 2006, §8.1), hence the default eps = 1e-6. The 2n perturbed states are
    the columns of x0 ± diag(h); one call of ``rhs`` each (the solver contract evaluates one state
    at a time). A nonsmooth rhs (dry-friction sign functions) must be linearised inside one smooth
    branch: keep h below the distance to the nearest switching surface.
    """
    x0 = np.asarray(x0, dtype=float)
    n = x0.size
    s = np.ones(n) if scale is None else np.broadcast_to(np.asarray(scale, dtype=float), (n,))
    h = eps * np.maximum(np.abs(x0), s)
    # exact representable steps, so that (x + h) − (x − h) is exactly 2h
    h = (x0 + h) - x0
    plus = x0[:, None] + np.diag(h)
    minus = x0[:, None] - np.diag(h)
    fp = np.empty(n)
    fm = np.empty(n)
    jac = np.empty((n, n))
    for j in range(n):
        rhs(t, np.ascontiguousarray(plus[:, j]), fp, args)
        rhs(t, np.ascontiguousarray(minus[:, j]), fm, args)
        jac[:, j] = (fp - fm) / (2.0 * h[j])
    return jac


@dataclass
class EigenAnalysis:
    """Eigenvalues of a state matrix with damping ratios, frequencies and participation.

    Attributes
    ----------
    eigenvalues : ndarray, complex, shape (m,)
        Sorted by decreasing real part [1/s].
    damping_ratio : ndarray, shape (m,)
        ζ = −Re λ / |λ| [-] (1 for λ = 0 by convention, negative = growing).
    frequency_hz : ndarray, shape (m,)
        Damped natural frequency |Im λ| / 2π [Hz].
    modes : ndarray, complex, shape (n, m)
        Right eigenvectors (columns), each scaled to unit 2-norm with its largest entry real.
    participation : ndarray, shape (n, m)
        Participation factor of state k in mode i, p_ki = |v_ki w_ik| normalised to sum 1 per mode
        (Pérez-Arriaga, Verghese & Schweppe, IEEE Trans. PAS-101, 3117, 1982), with W = V⁻¹.
    dominant_state : list of str
        Name of the state with the largest participation in each mode.
    state_names : list of str
    status, message : str
    """

    eigenvalues: np.ndarray
    damping_ratio: np.ndarray
    frequency_hz: np.ndarray
    modes: np.ndarray
    participation: np.ndarray
    dominant_state: list
    state_names: list
    status: str = "ok"
    message: str = "ok"

    def to_xarray(self):
        """Dataset over (mode, state); complex values split into real and imaginary parts."""
        import xarray as xr

        m = np.arange(self.eigenvalues.size)
        return xr.Dataset(
            {
                "eigenvalue_real": ("mode", self.eigenvalues.real, {"units": "1/s"}),
                "eigenvalue_imag": ("mode", self.eigenvalues.imag, {"units": "rad/s"}),
                "damping_ratio": ("mode", self.damping_ratio, {"units": "1"}),
                "frequency": ("mode", self.frequency_hz, {"units": "Hz"}),
                "participation": (("state", "mode"), self.participation, {"units": "1"}),
                "mode_real": (("state", "mode"), self.modes.real),
                "mode_imag": (("state", "mode"), self.modes.imag),
                "dominant_state": ("mode", np.asarray(self.dominant_state, dtype=str)),
            },
            coords={"mode": m, "state": np.asarray(self.state_names, dtype=str)},
            attrs={"status": self.status, "message": self.message},
        )

    def plot(self, ax=None, **kwargs):
        """Eigenvalues in the complex plane (see :mod:`railhunt.plots.dynamics`)."""
        from railhunt.plots.dynamics import plot_eigenvalues

        return plot_eigenvalues(self, ax=ax, **kwargs)


def eigen_analysis(jac, state_names: Sequence[str] | None = None) -> EigenAnalysis:
    """Eigenvalues, damping ratios, frequencies [Hz] and dominant states of a state matrix.

    Parameters
    ----------
    jac : array_like, shape (n, n)
        State matrix (Jacobian) [1/s].
    state_names : sequence of str, optional
        Names of the states (default ``x0``, ``x1``, ...).

    Returns
    -------
    EigenAnalysis
    """
    a = np.asarray(jac, dtype=float)
    n = a.shape[0]
    names = list(state_names) if state_names is not None else [f"x{i}" for i in range(n)]
    if not np.all(np.isfinite(a)):
        nan = np.full(n, np.nan)
        return EigenAnalysis(nan + 0j, nan, nan, np.full((n, n), np.nan + 0j),
                             np.full((n, n), np.nan), [""] * n, names, "failed",
                             "failed: the Jacobian has non-finite entries")
    lam, v = scipy.linalg.eig(a)
    order = np.lexsort((-lam.imag, -lam.real))
    lam, v = lam[order], v[:, order]
    # normalise: unit norm, largest component real and positive
    v = v / np.linalg.norm(v, axis=0)
    big = v[np.argmax(np.abs(v), axis=0), np.arange(n)]
    v = v * (np.abs(big) / big)[None, :]
    status, message = "ok", "ok"
    try:
        w = np.linalg.inv(v)
        p = np.abs(v * w.T)
        cond = np.linalg.cond(v)
        if cond > 1e10:
            status, message = "ok", f"ok (eigenvectors nearly dependent, cond = {cond:.2g})"
    except np.linalg.LinAlgError:
        p = np.abs(v) ** 2
        status, message = "degenerate", "degenerate: defective matrix, participation from |v|²"
    p = p / p.sum(axis=0, keepdims=True)
    mag = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(mag > 0, -lam.real / mag, 1.0)
    dominant = [names[k] for k in np.argmax(p, axis=0)]
    return EigenAnalysis(lam, zeta, np.abs(lam.imag) / (2.0 * np.pi), v, p, dominant, names,
                         status, message)


def track_eigenvalues(eigenvalue_list, return_index: bool = False):
    """Order eigenvalues along a parameter so that each column follows one branch.

    Parameters
    ----------
    eigenvalue_list : sequence of ndarray, complex, each shape (n,)
        Eigenvalues at successive parameter values.
    return_index : bool
        Also return the permutations (to reorder eigenvectors the same way).

    Returns
    -------
    ndarray, complex, shape (len(eigenvalue_list), n)
        Row k is a permutation of ``eigenvalue_list[k]`` minimising Σ|λ_k,i − λ_k−1,i| (Hungarian
        assignment, :func:`scipy.optimize.linear_sum_assignment`). Branches are followed reliably if
        the parameter grid is fine compared with how fast eigenvalues move.
    ndarray, int, same shape (with ``return_index``)
        Row k: the indices into ``eigenvalue_list[k]`` of that row.
    """
    first = np.asarray(eigenvalue_list[0])
    rows, index = [first], [np.arange(first.size)]
    for lam in eigenvalue_list[1:]:
        lam = np.asarray(lam)
        cost = np.abs(rows[-1][:, None] - lam[None, :])
        if not np.all(np.isfinite(cost)):
            cost = np.where(np.isfinite(cost), cost, 1e300)
        _, col = scipy.optimize.linear_sum_assignment(cost)
        rows.append(lam[col])
        index.append(col)
    return (np.vstack(rows), np.vstack(index)) if return_index else np.vstack(rows)


@dataclass
class LinearStabilityResult:
    """Eigenvalues over speed and the linear critical speed.

    Attributes
    ----------
    speeds : ndarray
        Speed grid [m/s].
    eigenvalues : ndarray, complex, shape (n_speeds, n)
        Eigenvalues at every grid speed, columns following branches [1/s].
    max_real : ndarray
        Largest real part of the eligible eigenvalues at every grid speed [1/s].
    critical_speed : float
        Speed where the largest real part crosses zero [m/s] (NaN if none in the range).
    frequency_hz : float
        Frequency of the critical eigenvalue at the critical speed [Hz].
    critical_eigenvalue : complex
        The eigenvalue (Im ≥ 0) with the largest real part at the critical speed [1/s].
    mode : ndarray, complex
        Its right eigenvector.
    dominant_state : str
        The state with the largest participation in the critical mode; for a vehicle
        (:func:`railhunt.studies.vehicle_hunting.linear_stability`) the coordinate that moves most
        in it, the one whose body is ``dominant_body`` (:func:`railhunt.vehicle.layout.mode_coordinate`).
    eligible : ndarray, bool, shape (n_speeds, n)
        Which tracked eigenvalues count (the frequency band, not neutral, not zero).
    modes : ndarray, complex, shape (n_speeds, n, n) or None
        Right eigenvectors at every grid speed, columns in the order of ``eigenvalues``.
    dominant_body : str
        A caller's name for the critical mode (e.g. the body that moves most); "" if not set.
    state_kinds : ndarray or None
        Kind of every state (0 coordinate, 1 rate, 2 first order), where the caller knows them: the
        figure names each mode by the body whose coordinates move most.
    analysis : EigenAnalysis or None
        Full eigen-analysis at the critical speed.
    status : str
        ``"ok"``; ``"stable"`` (no crossing in the range); ``"unstable"`` (already unstable at the
        lowest speed); ``"failed"``.
    message : str
    """

    speeds: np.ndarray
    eigenvalues: np.ndarray
    max_real: np.ndarray
    critical_speed: float = float("nan")
    frequency_hz: float = float("nan")
    critical_eigenvalue: complex = complex("nan")
    mode: np.ndarray | None = None
    dominant_state: str = ""
    analysis: EigenAnalysis | None = None
    status: str = "ok"
    message: str = ""
    state_names: list = field(default_factory=list)
    eligible: np.ndarray | None = None
    modes: np.ndarray | None = field(default=None, repr=False)
    dominant_body: str = ""
    state_kinds: np.ndarray | None = None

    @property
    def damping_ratio(self) -> np.ndarray:
        """ζ = −Re λ / |λ| of every tracked eigenvalue, shape (n_speeds, n) [-]."""
        mag = np.abs(self.eigenvalues)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(mag > 0, -self.eigenvalues.real / mag, 1.0)

    @property
    def frequencies_hz(self) -> np.ndarray:
        """|Im λ| / 2π of every tracked eigenvalue, shape (n_speeds, n) [Hz]."""
        return np.abs(self.eigenvalues.imag) / (2.0 * np.pi)

    def to_xarray(self):
        """Dataset of the eigenvalues over speed, with the critical speed in the attributes."""
        import xarray as xr

        return xr.Dataset(
            {
                "eigenvalue_real": (("speed", "branch"), self.eigenvalues.real, {"units": "1/s"}),
                "eigenvalue_imag": (("speed", "branch"), self.eigenvalues.imag,
                                    {"units": "rad/s"}),
                "max_real": ("speed", self.max_real, {"units": "1/s"}),
                "damping_ratio": (("speed", "branch"), self.damping_ratio, {"units": "1"}),
                "frequency": (("speed", "branch"), self.frequencies_hz, {"units": "Hz"}),
            },
            coords={"speed": ("speed", self.speeds, {"units": "m/s"}),
                    "branch": np.arange(self.eigenvalues.shape[1])},
            attrs={"critical_speed_m_s": self.critical_speed,
                   "frequency_hz": self.frequency_hz,
                   "dominant_state": self.dominant_state, "dominant_body": self.dominant_body,
                   "status": self.status, "message": self.message},
        )

    def plot(self, ax=None, **kwargs):
        """Damping ratio and frequency of the hunting modes versus speed, each named by the body that moves
        most in it, with km/h and the critical speed; on a given ``ax``, the real parts only."""
        if ax is None:
            from railhunt.plots.hunting import plot_eigenvalues

            return plot_eigenvalues(self, **kwargs)
        from railhunt.plots.dynamics import plot_linear_stability

        return plot_linear_stability(self, ax=ax, **kwargs)


def _eligible(lam, min_abs, min_frequency_hz, max_frequency_hz=np.inf, neutral_tol=0.0):
    ok = np.abs(lam) > min_abs
    if min_frequency_hz > 0:
        ok &= np.abs(lam.imag) / (2 * np.pi) >= min_frequency_hz
    if np.isfinite(max_frequency_hz):
        ok &= np.abs(lam.imag) / (2 * np.pi) <= max_frequency_hz
    if neutral_tol > 0:
        # undamped modes (|Re λ| ~ round-off, e.g. a dry-friction element sticking: a spring with
        # no damping) are neutral at every speed; they cannot mark a loss of stability
        ok &= np.abs(lam.real) > neutral_tol * np.abs(lam)
    return ok


def linear_critical_speed(jacobian_of_speed: Callable[[float], np.ndarray], v_lo: float,
                          v_hi: float, *, n_grid: int = 41, xtol: float = 1e-6,
                          min_abs_eigenvalue: float = 1e-9, min_frequency_hz: float = 0.0,
                          state_names: Sequence[str] | None = None, max_frequency_hz: float = np.inf,
                          neutral_tol: float = 0.0) -> LinearStabilityResult:
    """Follow the eigenvalues over speed and find where the least-damped one becomes unstable.

    Parameters
    ----------
    jacobian_of_speed : callable
        ``jacobian_of_speed(V) -> ndarray (n, n)``, the linearised state matrix at speed V [m/s].
    v_lo, v_hi : float
        Speed range searched [m/s], 0 < v_lo < v_hi.
    n_grid : int
        Grid speeds used to bracket the first crossing (and to draw the eigenvalue paths).
    xtol : float
        Absolute tolerance of the critical speed [m/s] (brentq).
    min_abs_eigenvalue : float
        Eigenvalues with |λ| below this [1/s] are ignored (rigid-body and integrator modes, e.g. a
        free lateral position or stuck friction states, have λ = 0 up to round-off).
    min_frequency_hz : float
        If > 0, only oscillatory eigenvalues with |Im λ|/2π ≥ this [Hz] count (hunting is an
        oscillation; a real eigenvalue crossing zero is a divergence, not hunting).
    state_names : sequence of str, optional
        Names of the states, for the dominant state of the critical mode.
    max_frequency_hz : float
        Only eigenvalues with |Im λ|/2π ≤ this [Hz] count (default: all).
    neutral_tol : float
        If > 0, eigenvalues with |Re λ| ≤ neutral_tol·|λ| are ignored: undamped modes, neutral at
        every speed (a sticking dry-friction element is an undamped spring) [-].

    Returns
    -------
    LinearStabilityResult

    Notes
    -----
    g(V) = max Re λ(V) over the eligible eigenvalues is continuous (not smooth where branches
    cross); the first grid interval where g changes sign from negative to non-negative brackets the
    critical speed, which :func:`scipy.optimize.brentq` then finds to ``xtol``. A crossing that
    appears and disappears between two grid points is missed: use a finer grid if the eigenvalue
    paths (``result.plot()``) suggest one.
    """
    if not (0 < v_lo < v_hi):
        from railhunt.errors import RailhuntInputError

        raise RailhuntInputError(f"speed range must satisfy 0 < v_lo < v_hi, got {v_lo}, {v_hi}")
    speeds = np.linspace(v_lo, v_hi, n_grid)
    lams, vecs = [], []
    for v in speeds:
        a = np.asarray(jacobian_of_speed(float(v)), dtype=float)
        if np.all(np.isfinite(a)):
            lam, vec = scipy.linalg.eig(a)
        else:
            lam, vec = np.full(a.shape[0], np.nan + 0j), np.full(a.shape, np.nan + 0j)
        lams.append(lam)
        vecs.append(vec)
    tracked, index = track_eigenvalues(lams, return_index=True)
    modes = np.stack([vec[:, idx] for vec, idx in zip(vecs, index)])

    def g(v):
        lam = np.linalg.eigvals(np.asarray(jacobian_of_speed(float(v)), dtype=float))
        ok = _eligible(lam, min_abs_eigenvalue, min_frequency_hz, max_frequency_hz, neutral_tol)
        return float(np.max(lam.real[ok])) if np.any(ok) else -np.inf

    gmax = np.array([np.max(l.real[_eligible(l, min_abs_eigenvalue, min_frequency_hz, max_frequency_hz, neutral_tol)],
                            initial=-np.inf) for l in lams])
    res = LinearStabilityResult(speeds, tracked, gmax,
                                state_names=list(state_names) if state_names else [],
                                eligible=np.vstack([_eligible(row, min_abs_eigenvalue, min_frequency_hz,
                                                              max_frequency_hz, neutral_tol) for row in tracked]),
                                modes=modes)
    if not np.all(np.isfinite(gmax)):
        res.status, res.message = "failed", "failed: non-finite Jacobian or no eligible eigenvalue"
        return res
    if gmax[0] >= 0:
        res.status = "unstable"
        res.message = (f"unstable: max Re λ = {gmax[0]:.3g} 1/s already at the lowest speed "
                       f"{v_lo:g} m/s")
        return res
    up = np.nonzero((gmax[:-1] < 0) & (gmax[1:] >= 0))[0]
    if up.size == 0:
        res.status = "stable"
        res.message = f"stable: max Re λ < 0 from {v_lo:g} to {v_hi:g} m/s"
        return res
    i = up[0]
    vc = scipy.optimize.brentq(g, speeds[i], speeds[i + 1], xtol=xtol)
    ea = eigen_analysis(jacobian_of_speed(vc), state_names)
    ok = _eligible(ea.eigenvalues, min_abs_eigenvalue, min_frequency_hz, max_frequency_hz) & \
        (ea.eigenvalues.imag >= 0)
    # The crossing eigenvalue is named from just above the root, where it is unstable: at the root
    # its Re λ ≈ 0 falls under the neutral filter (meant for modes undamped at every speed), and the
    # largest eligible Re λ there is another mode's (the Cooperrider car in a 1600 m curve: a
    # 7.93 Hz frame pitch named for the 2.74 Hz hunting mode).
    above = min(speeds[i + 1], vc + max(10.0 * xtol, 1e-4 * abs(vc)))
    lam_a = np.linalg.eigvals(np.asarray(jacobian_of_speed(float(above)), dtype=float))
    ok_a = _eligible(lam_a, min_abs_eigenvalue, min_frequency_hz, max_frequency_hz, neutral_tol) & (lam_a.imag >= 0)
    if np.any(ok_a):
        target = lam_a[ok_a][np.argmax(lam_a.real[ok_a])]
        k = np.flatnonzero(ok)[np.argmin(np.abs(ea.eigenvalues[ok] - target))]
    else:
        k = np.flatnonzero(ok)[np.argmax(ea.eigenvalues.real[ok])]
    res.critical_speed = float(vc)
    res.critical_eigenvalue = complex(ea.eigenvalues[k])
    res.frequency_hz = float(ea.frequency_hz[k])
    res.mode = ea.modes[:, k]
    res.dominant_state = ea.dominant_state[k]
    res.analysis = ea
    res.message = (f"ok: critical speed {vc:.6g} m/s, {res.frequency_hz:.4g} Hz, dominant state "
                   f"{res.dominant_state}")
    return res
