"""The automatic step of the fixed-step RK4 runs: sized from the spectral radius of the assembled
right-hand side, then checked by step doubling from the run's own start.

Sizing (:func:`stable_limit`): the largest |λ| of the Jacobian at the states a run meets first — the
static equilibrium, the run's start, and every wheelset pressed against either flange — gives
RK4's stability limit 2.785/|λ|max (:func:`railhunt.solver.rk4_stable_step`). Stability is not
accuracy: a run through flange impacts, or from a violent start (a state given with a wheelset
moved without its lift and roll, one wheel pressed into its rail at forty times its load), is
stiffer, for a short time, than any of these states. So the sized step is only the first candidate.
A limit below the smallest automatic step is refused with an input error
(:func:`railhunt.studies.vehicle_hunting.auto_step`): no step the check could try would be stable.

Check (:func:`doubling_check`): the first :data:`CHECK_WINDOW` seconds are run at the candidate h and
at h/2; the largest lateral excursion of every body, over the window and over its second half,
must agree within :data:`CHECK_TOLERANCE` (relative to :data:`CHECK_FLOOR` at least). Otherwise h
is halved (up to :data:`MAX_HALVINGS` times) while halving still brings the difference down; the
last step tried is kept when they never agree, and its :class:`StepChoice` says that its accuracy
is not shown. A pair of which either run stopped before the end of the window (non-finite, the
model's check) does not agree: the step is halved.
RK4's error at h is about 16/15 of the h − h/2 difference, so the accepted step's error on these
excursions is about the tolerance.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from railhunt.solver import rk4_stable_step
from railhunt.vehicle import kernel as K
from railhunt.vehicle import wheel_contact as W

#: Length of the step-doubling check [s] from the run's start (or the whole run if shorter): it
#: holds the start's transient and its first flange contacts (at 2–5 Hz, one to three periods).
CHECK_WINDOW = 0.5
#: Agreement the check asks of h and h/2 [-]: the largest |y| of every body, relative.
CHECK_TOLERANCE = 5e-3
#: Excursions are compared relative to at least this [m]: differences of a body that hardly moves
#: (a centred carbody, a settled run) count against 0.1 mm, a fifth of a hunting amplitude.
CHECK_FLOOR = 1e-4
#: Halvings of the sized step the check may make [-]: measured on the two-axle test wagon
#: (tests/data/vehicles/two_axle.toml) at 20 m/s, the sized 5e-4 s needs two.
MAX_HALVINGS = 3
#: A halving must bring the difference down by this factor to be worth another [-]: RK4 on a
#: smooth motion divides it by ~16, the split scheme's dry friction by ~2 (first order; measured on
#: the Y25 described as a VehicleModel at 40 m/s: 1.77 % then 0.95 %), a contact event hardly.
MIN_GAIN = 1.5
#: A contact angle above this fraction of the table's largest is flange contact [-].
FLANGE_FRACTION = 0.5
#: Tables whose largest contact angle is below this have no flange (cones) [rad].
FLANGE_MIN_ANGLE = math.radians(30.0)


@dataclass
class StepChoice:
    """How the step of a run was chosen.

    Attributes
    ----------
    dt : float
        The step used [s].
    rule : str
        "automatic" (sized and checked here) or "given" (the caller's fixed step).
    limit : float
        Sized step: the safety factor times RK4's stability limit at the stiffest state [s]
        (NaN for a given step).
    rho : float
        Largest |λ| over the sizing states [1/s].
    stiffest : str
        The state where it is: "static", "start", "flange left", "flange right".
    checked : bool
        h and h/2 agreed within ``tolerance`` over ``window``.
    difference : float
        Largest relative difference of the excursions at ``dt`` and ``dt``/2 [-] (NaN: not run).
    tolerance, window : float
        Of the check [-], [s].
    tried : list of (h [s], difference [-])
        Every step the check ran against its half.
    why : str
        Why the check did not show the step's accuracy ("" when it did).
    until : float
        Where the runs at ``dt`` and ``dt``/2 both stopped by the same event of the model's check
        inside the window, so that they agree up to there [s] (NaN: they reached its end).
    """

    dt: float
    rule: str
    limit: float = math.nan
    rho: float = math.nan
    stiffest: str = ""
    checked: bool = False
    difference: float = math.nan
    tolerance: float = CHECK_TOLERANCE
    window: float = 0.0
    tried: list = field(default_factory=list)
    why: str = ""
    until: float = math.nan

    @classmethod
    def given(cls, dt: float) -> "StepChoice":
        return cls(dt=float(dt), rule="given")

    @property
    def shown(self) -> bool:
        """The accuracy of an automatic step was shown by its check."""
        return self.rule == "automatic" and self.checked

    @property
    def unshown(self) -> bool:
        """An automatic step whose check did not show its accuracy (a given step is the caller's:
        neither shown nor flagged)."""
        return self.rule == "automatic" and not self.checked

    def note(self) -> str:
        """One line: the step and how it was chosen."""
        if self.rule == "given":
            return f"dt {self.dt:g} s given (not checked)"
        head = (f"dt {self.dt:g} s automatic (sized {self.limit:.3g} s at |λ| {self.rho:.4g} 1/s, {self.stiffest} state)")
        if self.checked:
            span = (f"{self.window:g} s" if not math.isfinite(self.until) else
                    f"{self.until:g} s, where both stop by the same event of the model's check")
            return (f"{head}; dt and dt/2 agree within {100 * self.difference:.2f} % over the first "
                    f"{span} (tolerance {100 * self.tolerance:g} %)")
        return f"{head}; the step's accuracy is not shown: {self.why}"

    def to_dict(self) -> dict:
        return {"dt_s": self.dt, "rule": self.rule, "limit_s": self.limit, "rho_per_s": self.rho,
                "stiffest_state": self.stiffest, "checked": self.checked, "difference": self.difference,
                "tolerance": self.tolerance, "window_s": self.window,
                "until_s": None if not math.isfinite(self.until) else self.until, "why": self.why,
                "tried": [list(p) for p in self.tried], "note": self.note()}


# --- sizing -------------------------------------------------------------------------------------------
def _jacobian(model, x, speed: float, friction: bool) -> np.ndarray:
    """Jacobian of the assembled right-hand side at ``x``, dry friction as the step's sizing takes it."""
    from railhunt.dynamics.linear import jacobian

    saved = model.p[K.G_FRICTION_ON], model.p[K.P_FRICTION_MODE]
    if not friction:
        model.p[K.G_FRICTION_ON] = 0.0
    model.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
    try:
        return jacobian(K.vehicle_rhs, np.asarray(x, dtype=float), model.args([0.0], [speed]))
    finally:
        model.p[K.G_FRICTION_ON], model.p[K.P_FRICTION_MODE] = saved


def spectral_radius(model, x, speed: float, *, friction: bool = False) -> float:
    """Largest |λ| of the Jacobian of the assembled right-hand side at state ``x`` [1/s].

    ``friction=False`` switches dry friction off for the linearisation: the split scheme solves
    it implicitly, and a sliding element's regularised law would put a stiffness into the
    Jacobian that the scheme never integrates explicitly.
    """
    lam = np.linalg.eigvals(_jacobian(model, x, speed, friction))
    return float(np.max(np.abs(lam))) if lam.size else 0.0


def stiffest_mode(model, x, speed: float, *, friction: bool = False) -> tuple[complex, np.ndarray, str]:
    """The mode of largest |λ| at ``x`` (as :func:`spectral_radius`): its eigenvalue [1/s], its
    eigenvector (state order) and the name of the state that moves most in it."""
    lam, vec = np.linalg.eig(_jacobian(model, x, speed, friction))
    k = int(np.argmax(np.abs(lam)))
    names = [n for n, _, _ in model.state_table()]
    return complex(lam[k]), vec[:, k], names[int(np.argmax(np.abs(vec[:, k])))]


def contact_angles(model, i: int, side: int) -> tuple[np.ndarray, np.ndarray]:
    """Lateral positions y [m] of wheelset ``i`` and the contact angle [rad] of its left (``side``
    0) or right (1) wheel there, from its contact table."""
    a = model.assembly
    rw, tab = a.rw[i], a.tab[a.iw[i, K.IW_TAB]]
    n = int(rw[K.RW_N])
    if a.iw[i, K.IW_FORM] == W.TABLE_REFERENCE:
        # one wheel's spline table over η towards the wheel: left wheel at η = y, right at η = −y
        eta, angle = tab[:n, 0], tab[:n, 1 + 4 * W.R_ANGLE + 3]
        return (eta, angle) if side == 0 else (-eta[::-1], angle[::-1])
    y = rw[K.RW_Y0] + rw[K.RW_DY] * np.arange(n)
    return y, tab[:n, W.T_SIDE + side * W.T_PER_SIDE + W.T_ANGLE]


def flange_offset(model, side: int) -> float | None:
    """Smallest lateral displacement [m] (> 0 to the left for ``side`` 0, < 0 to the right for 1)
    at which a wheel of every wheelset is in flange contact (contact angle at least
    :data:`FLANGE_FRACTION` of its table's largest), None for tables without a flange."""
    out = []
    for i in range(model.n_wheelsets):
        y, angle = contact_angles(model, i, side)
        angle = np.abs(angle)
        top = float(np.max(angle)) if angle.size else 0.0
        if not top >= FLANGE_MIN_ANGLE:
            return None
        towards = (y > 0.0) if side == 0 else (y < 0.0)
        hit = np.nonzero(towards & (angle >= FLANGE_FRACTION * top))[0]
        if not hit.size:
            return None
        k = hit[0] if side == 0 else hit[-1]
        if abs(y[k]) >= model.derailment_limit(i):
            return None
        out.append(float(y[k]))
    return (min(out) if side == 0 else max(out)) if out else None


def sizing_states(model, x_static, x_start=None) -> dict:
    """The states the step is sized at: name → state."""
    states = {"static": np.asarray(x_static, dtype=float)}
    if x_start is not None:
        states["start"] = np.asarray(x_start, dtype=float)
    for side, name in ((0, "flange left"), (1, "flange right")):
        y = flange_offset(model, side)
        if y is not None:
            states[name] = model.place_wheelsets(x_static, y)
    return states


def stable_limit(model, speed: float, states: dict, *, friction: bool = False) -> tuple[float, float, str]:
    """RK4's stability limit [s] at the stiffest of ``states``, its |λ| [1/s] and the state's name."""
    rho = {name: spectral_radius(model, x, speed, friction=friction) for name, x in states.items()}
    where = max(rho, key=rho.get)
    return rk4_stable_step(max(rho[where], 1e-9)), rho[where], where


# --- the check ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Stop:
    """Why a run of the check ended before the end of its window.

    Attributes
    ----------
    message : str
        One line (the integration's message).
    event : int
        The model's check code of a physical event (a wheel unloaded, a wheelset beyond its
        table); 0 for a numerical failure (non-finite state, step too small).
    """

    message: str
    event: int = 0


def excursion_difference(a: np.ndarray, b: np.ndarray, floor: float = CHECK_FLOOR) -> float:
    """Largest relative difference of the lateral excursions of two runs over the same samples [-].

    ``a``, ``b`` (n, n_bodies): the bodies' lateral coordinates [m]. Compared per body: max |y|
    over all samples and over the second half (the start's value, often the largest, says
    nothing of the motion after it), relative to that of ``b`` or ``floor``. Runs of different
    lengths (one stopped) differ infinitely.
    """
    if a.shape != b.shape:
        return math.inf
    half = a.shape[0] // 2
    worst = 0.0
    for sl in (slice(None), slice(half, None)):
        ma = np.max(np.abs(a[sl]), axis=0)
        mb = np.max(np.abs(b[sl]), axis=0)
        worst = max(worst, float(np.max(np.abs(ma - mb) / np.maximum(mb, floor))))
    return worst


def doubling_check(segment, h0: float, *, window: float, tolerance: float = CHECK_TOLERANCE,
                   max_halvings: int = MAX_HALVINGS, min_step: float = 1e-6):
    """Step doubling from a run's start.

    Parameters
    ----------
    segment : callable
        ``segment(h)`` → (run, lateral) or (run, lateral, stop): the run over the window at step h
        [s] (any object, handed back for reuse), its bodies' lateral coordinates (n, n_bodies) [m]
        at fixed sample times, and why it ended before the end of the window: a :class:`Stop`, a
        message (a numerical failure), or None/"" (it reached the end). A pair of which either run
        ended early does not agree, whatever its samples — unless both ended by the same event of
        the model's check in the same output sample (then their motions up to it are compared):
        the step is halved, and if no pair agrees the step's accuracy is not shown.
    h0 : float
        Candidate step [s].
    window : float
        Length of the check [s] (recorded).

    Returns
    -------
    (h, checked, difference, tried, why, run)
        The step to use [s], whether h and h/2 agreed, their difference [-], every (h, difference),
        why the accuracy is not shown ("" if it is), and the run over the window at h.
    """
    runs = {}

    def get(h):
        if h not in runs:
            runs[h] = segment(h)
        return runs[h]

    def stop(h):
        out = get(h)
        end = out[2] if len(out) > 2 else None
        return Stop(end) if isinstance(end, str) and end else (end or None)

    h, tried, why = h0, [], ""
    for k in range(max_halvings + 1):
        a, b = stop(h), stop(0.5 * h)
        stopped = [(x, end) for x, end in ((h, a), (0.5 * h, b)) if end is not None]
        # the same physical event (a wheel unloads) at h and h/2, within the same output sample:
        # their motions up to it are compared as any others
        same_event = (a is not None and b is not None and a.event != 0 and a.event == b.event
                      and get(h)[1].shape == get(0.5 * h)[1].shape)
        if stopped and not same_event:
            # a numerical failure, or an event at one step only: nothing is shown (two runs that
            # both diverged can hold the same few samples), and a smaller step may well reach the end
            d = math.inf
            tried.append((h, d))
            at, end = stopped[0]
            why = (f"the check's run at {at:g} s stopped before the end of its {window:g} s ({end.message}) "
                   f"after {len(tried) - 1} halving(s)")
            if k == max_halvings or 0.25 * h < min_step:
                return h, False, d, tried, why, get(h)[0]
            h *= 0.5
            continue
        d = excursion_difference(get(h)[1], get(0.5 * h)[1])
        tried.append((h, d))
        if d <= tolerance:
            return h, True, d, tried, "", get(h)[0]
        if k > 0 and not d * MIN_GAIN <= tried[-2][1]:
            # halving did not bring the difference down: it is not an error that smaller steps
            # remove (a motion that contact events or dry friction make sensitive); stop here
            why = (f"dt and dt/2 differ by {100 * d:.2f} % over the first {window:g} s (tolerance "
                   f"{100 * tolerance:g} %), and halving the step did not reduce the difference")
            return h, False, d, tried, why, get(h)[0]
        if k == max_halvings or 0.25 * h < min_step:
            break
        h *= 0.5
    why = (f"dt and dt/2 still differ by {100 * d:.2f} % over the first {window:g} s (tolerance "
           f"{100 * tolerance:g} %) after {len(tried) - 1} halving(s)")
    return h, False, d, tried, why, get(h)[0]
