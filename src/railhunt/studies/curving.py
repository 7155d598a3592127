"""Steady curving of any vehicle: per wheelset its lateral offset and angle of attack, per wheel the
forces Y and Q, Y/Q and whether the flange is in contact (docs/curves.md).

The steady state in a curve without end is the state at which the assembled model's own right-hand
side has zero accelerations (the vehicle's bodies at rest in the curve's frame, eqs. §T), found by
:meth:`~railhunt.vehicle.model.VehicleModel.steady_state` (damped Newton iterations from the static
equilibrium, the curvature and cant raised in steps from straight track so that each solve starts
near its answer). In a steady state a Kolsch element may hold any force within its slip limit, so
the steady state of a vehicle with dry friction is not unique: the one found has the elements stuck
since straight track, slipping at their limits (``friction="stuck"``), or carrying nothing beyond
their slip springs (``"free"``), and the status says so.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from railhunt.errors import RailhuntInputError
from railhunt.track import cant_deficiency
from railhunt.vehicle import kernel as K
from railhunt.vehicle import wheel_contact as W
from railhunt.vehicle.layout import AUX_PER_WHEEL, WHEEL_AUX

__all__ = ["CurvingResult", "steady_curving", "contact_angle"]

#: A wheel is in flange contact when its contact angle exceeds this fraction of the flange angle γ of
#: its table (the largest contact angle): tread angles of S1002 on UIC60 at 1:40 stay below 0.2 γ,
#: and the flange root carries the contact past 0.5 γ within a fraction of a millimetre.
FLANGE_FRACTION = 0.5
SIDES = ("left", "right")
#: RK4 step of the settling run [s]: within the explicit limit of the stiffest contact of the built-in
#: vehicles (the 0.25 ms the Y25's elastic contact needs on its flange cycle, tests/test_step.py); only its end
#: state is used, as the start of a Newton solve that must converge.
SETTLE_DT = 1e-4


def contact_angle(model, i: int, side: int, y: float) -> float:
    """Contact angle [rad] of wheel ``side`` (0 left, 1 right) of wheelset ``i`` at lateral offset ``y``
    [m] from its rail, from the wheelset's contact table (the loaded point's: the one with the smallest
    gap for the elastic formulation)."""
    a = model.assembly
    rw, iw = a.rw[i], a.iw[i]
    tb = a.tab[iw[K.IW_TAB]]
    form = iw[K.IW_FORM]
    if form == W.TABLE_REFERENCE:
        eta = y if side == 0 else -y
        j, t = W.spline_interval.py_func(eta, tb, rw[K.RW_Y0], rw[K.RW_DY], int(rw[K.RW_N]))
        return abs(float(W._spline.py_func(tb, j, t, W.R_ANGLE)))
    j, t = W.table_position.py_func(y, rw[K.RW_Y0], rw[K.RW_DY], int(rw[K.RW_N]))
    if form == W.RIGID:
        return abs(float(W._lin.py_func(tb, j, t, W.T_SIDE + side * W.T_PER_SIDE + W.T_ANGLE)))
    best, angle = math.inf, math.nan
    for slot in range(2):
        c = W.T_ELASTIC + (2 * side + slot) * W.T_PER_POINT
        gap = float(W._lin.py_func(tb, j, t, c + W.T_E_GAP))
        if gap < best:
            best, angle = gap, abs(float(W._lin.py_func(tb, j, t, c + W.T_E_ANGLE)))
    return angle


def flange_angle(model, i: int) -> float:
    """Flange angle γ [rad] of wheelset ``i``: the largest contact angle of its table over its range."""
    rw = model.assembly.rw[i]
    ys = rw[K.RW_Y0] + rw[K.RW_DY] * np.arange(int(rw[K.RW_N]) - 1)
    return max(contact_angle(model, i, s, y) for s in (0, 1) for y in ys[::max(1, len(ys) // 400)])


@dataclass
class CurvingResult:
    """Steady curving of a vehicle in one curve at one speed.

    Arrays per wheelset (leading first): ``lateral_offset`` [m] (from the track centre line, +y to
    the left), ``angle_of_attack`` [rad] (the wheelset's yaw against the track's tangent at its
    position, positive turning to the left); per wheel (wheelset, side: left, right): ``Y`` [N]
    (lateral force of the rail on the wheel, positive to the left), ``Q`` [N] (vertical, up),
    ``y_over_q`` [-] (|Y|/Q of the wheel pushed against its rail, Y towards the track centre positive),
    ``contact_angle`` [rad], ``flange_contact`` (bool).
    """

    vehicle: str
    radius: float                     # [m] (> 0 right-hand)
    cant: float                       # [rad]
    speed: float                      # [m/s]
    cant_deficiency: float            # [m]
    wheelsets: list
    lateral_offset: np.ndarray
    angle_of_attack: np.ndarray
    Y: np.ndarray
    Q: np.ndarray
    y_over_q: np.ndarray
    contact_angle: np.ndarray
    flange_contact: np.ndarray
    flange_angle: np.ndarray          # [rad] per wheelset
    residual: float                   # largest acceleration left [m/s² or rad/s²]
    state: np.ndarray = field(repr=False, default=None)
    status: str = "ok"
    message: str = ""

    def to_xarray(self):
        import xarray as xr

        ws = {"wheelset": self.wheelsets}
        wh = {"wheelset": self.wheelsets, "side": list(SIDES)}
        ds = xr.Dataset(
            {"lateral_offset": (("wheelset",), self.lateral_offset, {"units": "m", "long_name": "lateral offset from the track centre line (+ left)"}),
             "angle_of_attack": (("wheelset",), self.angle_of_attack, {"units": "rad", "long_name": "yaw against the track tangent (+ to the left)"}),
             "Y": (("wheelset", "side"), self.Y, {"units": "N", "long_name": "lateral wheel force (+ to the left)"}),
             "Q": (("wheelset", "side"), self.Q, {"units": "N", "long_name": "vertical wheel force"}),
             "y_over_q": (("wheelset", "side"), self.y_over_q, {"units": "1", "long_name": "derailment quotient Y/Q (towards the rail +)"}),
             "contact_angle": (("wheelset", "side"), self.contact_angle, {"units": "rad", "long_name": "contact angle"}),
             "flange_contact": (("wheelset", "side"), self.flange_contact.astype(np.int8), {"units": "1", "long_name": f"contact angle above {FLANGE_FRACTION:g} of the flange angle"}),
             "flange_angle": (("wheelset",), self.flange_angle, {"units": "rad", "long_name": "flange angle of the contact table"})},
            coords={**ws, "side": list(SIDES)},
            attrs={"vehicle": self.vehicle, "curve_radius_m": self.radius, "cant_rad": self.cant, "speed_m_s": self.speed,
                   "cant_deficiency_m": self.cant_deficiency, "residual": self.residual, "status": self.status,
                   "message": self.message})
        del wh
        return ds

    def plot(self):
        from railhunt.plots.track import plot_curving
        return plot_curving(self)

    def table(self) -> list[dict]:
        """One row per wheel: the quantities of the result, in SI units."""
        rows = []
        for i, name in enumerate(self.wheelsets):
            for s, side in enumerate(SIDES):
                rows.append({"wheelset": name, "side": side, "lateral_offset_m": float(self.lateral_offset[i]),
                             "angle_of_attack_rad": float(self.angle_of_attack[i]), "Y_N": float(self.Y[i, s]),
                             "Q_N": float(self.Q[i, s]), "Y_over_Q": float(self.y_over_q[i, s]),
                             "contact_angle_rad": float(self.contact_angle[i, s]),
                             "flange_contact": bool(self.flange_contact[i, s])})
        return rows


def _settled(model, speed, tol, duration, friction):
    """Where Newton's method stalls (a contact point that jumps between the tread and the flange root
    makes the residual kinked), the state a run in the curve settles to from the straight-track
    equilibrium, polished by Newton from there; None if that is no steady state either."""
    from railhunt.studies import vehicle_hunting as H

    saved = model.track
    try:
        model.track = _straight()
        x0 = model.static_equilibrium(speed=speed)
    finally:
        model.track = saved
    r = H.run(model, speed, duration, x0=x0, dt=SETTLE_DT)
    if r.states.shape[0] == 0 or not np.all(np.isfinite(r.states[-1])):
        return None
    try:
        return model.steady_state(speed, steps=1, tol=tol, x0=r.states[-1], friction=friction)
    except RailhuntInputError:
        return None


def _straight():
    from railhunt.track.table import straight_table
    return straight_table()


def steady_curving(model, curve_radius: float, cant: float = 0.0, speed: float = 20.0, *, steps: int = 4,
                   tol: float = 1e-6, settle: float = 8.0, friction: str = "stuck") -> CurvingResult:
    """Steady curving of ``model`` in a curve without end.

    Parameters
    ----------
    model : railhunt.vehicle.model.VehicleModel
        Any assembled vehicle (its track is restored afterwards).
    curve_radius : float
        Radius R [m], > 0 a right-hand curve, < 0 a left-hand one.
    cant : float
        Cant angle [rad] raising the outer rail.
    speed : float
        Speed V [m/s] (> 0).
    steps : int
        Number of steps in which curvature and cant rise from straight track to the curve.
    settle : float
        Where Newton's method does not converge: the duration [s] of a run in the curve whose end is
        the start of a last Newton solve.
    friction : {"stuck", "free"}
        Dry friction in the steady state (:meth:`~railhunt.vehicle.model.VehicleModel.steady_state`):
        stuck since straight track (slipping at its limits), or held at zero (slip springs alone).
    tol : float
        Largest acceleration [m/s², rad/s²] (or rate of a first-order state) accepted as steady.

    Returns
    -------
    CurvingResult
        ``status`` "ok", "warning" (a vehicle with dry friction, whose steady state is one of many, or beyond
        its table's range) or "failed" (no steady state to ``tol``: a wheelset derailed or the solve
        stopped), with its message.
    """
    if not (math.isfinite(curve_radius) and curve_radius != 0):
        raise RailhuntInputError("curve radius must be finite and non-zero [m] (> 0 right-hand)")
    if not (math.isfinite(speed) and speed > 0):
        raise RailhuntInputError("speed must be finite and > 0 [m/s]")
    if not (math.isfinite(cant) and abs(cant) < 0.3):
        raise RailhuntInputError("cant must be an angle [rad] below 0.3 (a cant height of 0.15 m is 0.1 rad)")
    saved = model.track
    unknowns, residuals, n_friction = model.steady_unknowns()
    try:
        model.set_track(curve_radius=curve_radius, cant=cant)
        how = "Newton"
        try:
            x = model.steady_state(speed, steps=steps, tol=tol, friction=friction)
        except RailhuntInputError:
            x = _settled(model, speed, tol, settle, friction)
            how = f"settled by a {settle:g} s run, then Newton"
        if x is None:
            x = np.full(model.n_state, np.nan)
            worst = math.inf
            aux = np.full(len(model.assembly.aux_names), np.nan)
        else:
            worst = float(np.max(np.abs(model.rhs(0.0, x, speed)[residuals])))
            aux = model.auxiliary(0.0, x, speed)
    finally:
        model.track = saved
    a = model.assembly
    n = model.n_wheelsets
    wsn = [model.description.wheelsets[i].name for i in range(n)]
    ja = [int(a.iw[i, K.IW_AUX]) for i in range(n)]
    Y = np.array([[aux[ja[i] + s * AUX_PER_WHEEL + WHEEL_AUX.index("lateral_force")] for s in (0, 1)] for i in range(n)])
    Q = np.array([[aux[ja[i] + s * AUX_PER_WHEEL + WHEEL_AUX.index("vertical_force")] for s in (0, 1)] for i in range(n)])
    y = np.array([x[a.iw[i, K.IW_Y]] for i in range(n)])
    k = 1.0 / curve_radius
    psi = np.array([x[a.iw[i, K.IW_YAW]] + (k * a.rw[i, K.RW_CURVE_LEVER] if a.g[K.G_CURVE_REFS] < 0.5 else 0.0)
                    for i in range(n)])
    with np.errstate(divide="ignore", invalid="ignore"):
        yq = np.where(Q > 0, np.stack([-Y[:, 0], Y[:, 1]], axis=1) / Q, np.nan)
    angles = (np.array([[contact_angle(model, i, s, y[i]) for s in (0, 1)] for i in range(n)])
              if np.all(np.isfinite(y)) else np.full((n, 2), np.nan))
    gamma = np.array([flange_angle(model, i) for i in range(n)])
    flange = angles > FLANGE_FRACTION * gamma[:, None]
    dfc = cant_deficiency(speed, curve_radius, cant)
    status, notes = "ok", []
    derailed = [wsn[i] for i in range(n) if abs(y[i]) > model.derailment_limit(i)]
    if derailed or not np.all(np.isfinite(x)) or worst > tol:
        status = "failed"
        notes.append(f"no steady state to {tol:g} (largest acceleration left {worst:.3g})"
                     + (f"; {', '.join(derailed)} beyond the contact table" if derailed else ""))
    elif n_friction:
        status = "warning"
        notes.append((f"{n_friction} dry-friction elements stuck since straight track (slipping at their limits)"
                      if friction == "stuck" else f"{n_friction} dry-friction states held at zero (slip springs alone)")
                     + ": one of the many steady states a vehicle with dry friction can hold")
    lead = [f"{wsn[i]} y = {1e3 * y[i]:.2f} mm, aoa = {1e3 * psi[i]:.2f} mrad" for i in range(n)]
    fl = [f"{wsn[i]} {SIDES[s]}" for i in range(n) for s in (0, 1) if flange[i, s]]
    if status != "failed" and how != "Newton":
        notes.append(how)
    msg = (f"R = {curve_radius:g} m, cant {cant:.4g} rad, {speed:g} m/s (cant deficiency {1e3 * dfc:.0f} mm): "
           + "; ".join(lead) + (f"; flange contact: {', '.join(fl)}" if fl else "; no flange contact")
           + (f"; {'; '.join(notes)}" if notes else ""))
    return CurvingResult(vehicle=model.name, radius=float(curve_radius), cant=float(cant), speed=float(speed),
                         cant_deficiency=float(dfc), wheelsets=wsn, lateral_offset=y, angle_of_attack=psi, Y=Y, Q=Q,
                         y_over_q=yq, contact_angle=angles, flange_contact=flange, flange_angle=gamma,
                         residual=worst, state=x, status=status, message=msg)


def highest_steady_speed(model, v_lo: float, v_hi: float, *, tol: float = 0.5) -> float:
    """The highest speed [m/s] in [v_lo, v_hi] at which the model has a steady state on its track
    (:meth:`~railhunt.vehicle.model.VehicleModel.steady_state`), by bisection to ``tol`` [m/s]; a
    vehicle with a steady state at ``v_hi`` gives ``v_hi``, one without at ``v_lo`` NaN. Above it, a
    curve's cant deficiency is more than the wheelsets' creep and flange forces carry within their
    contact tables, and a linearisation has no state to start from."""
    def steady(v):
        try:
            model.steady_state(v)
            return True
        except RailhuntInputError:
            return False

    if steady(v_hi):
        return float(v_hi)
    if not steady(v_lo):
        return math.nan
    lo, hi = float(v_lo), float(v_hi)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if steady(mid):
            lo = mid
        else:
            hi = mid
    return lo
