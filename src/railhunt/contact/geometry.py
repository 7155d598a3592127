"""Rigid wheel–rail contact geometry of a wheelset on straight track.

Frames and signs (one convention for the whole of railhunt, ``docs/CONVENTIONS.md``):

* Profiles are given in their own coordinates: ``y`` [mm] lateral, positive towards the field
  side, ``z`` [mm] up (:class:`railhunt.profiles.base.Profile`).
* Track frame: ``X`` forward, ``Y`` [mm] lateral, positive towards the LEFT rail, ``Z`` [mm] up;
  the track plane (``Z = 0``) touches the highest point of both rails.
* Left side: ``Y = +(y + shift)``; right side mirrored: ``Y = -(y + shift)``.
* Wheelset pose: lateral displacement ``y`` [mm] of the axle centre (positive towards the left
  rail), axle centre height ``h`` [mm] above the track plane, roll ``phi`` [rad] about ``X``,
  positive when it raises the left wheel. A wheel point at wheelset coordinates
  ``(Yw, Zw)`` (axle centre origin) lies in the track frame at::

      Y = y + Yw cos(phi) - Zw sin(phi)
      Z = h + Yw sin(phi) + Zw cos(phi)

  With zero yaw the wheelset's axle lies in the plane ``X = 0``, so the lowest point of every
  wheel circle lies in that plane and the two-dimensional computation in ``X = 0`` is exact.

Contact angle ``delta`` [rad]: the angle of the common tangent at the contact point to the
track plane, taken from the rail's slope in its own (field-positive) profile coordinates,
``delta = atan(dz_rail/dy)``. It is therefore positive for slopes that rise towards the field
side, i.e. the flange-direction slopes (gauge corner and flange root), on BOTH sides.
The same tangent measured against the wheelset axle is ``delta - phi`` on the left and
``delta + phi`` on the right; that is the wheel's own profile slope at the contact.

The contact search (:func:`rigid_contact`) samples the gap on the wheel's dense 0.01 mm
sample (:attr:`Profile.dense`), takes the smallest sample, refines it with a parabola through
the three samples around it (while solving for the pose) and finally with a bounded scalar
minimiser on the splines. The contact point may jump where the profiles are nearly
conformal; that is physical and kept.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from railhunt.errors import RailhuntInputError
from railhunt.profiles.base import MIN_INCLINATION, MIN_RAIL_DEPTH, Profile, cut_to_function  # noqa: F401
from railhunt.profiles import gauge_point, rail_crown

#: Depth of the gauge point below the rail's highest point [mm] (EN 13848-1).
GAUGE_POINT_DEPTH = 14.0


def _positive_finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise RailhuntInputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise RailhuntInputError(f"{name} must be positive and finite, got {value!r}")
    return v


@dataclass(frozen=True)
class TrackGeometry:
    """Track and wheelset geometry of straight track (seed Table 2).

    Parameters
    ----------
    gauge : float
        Track gauge [mm], measured between the gauge points 14 mm below the running surface
        (EN 13848-1). Default 1435.
    inclination : float
        Rail inclination 1:N [-]; the rail profile is rotated by ``atan(1/N)`` so that its
        head leans towards the track centre. 0 means no rotation (flat track, or a profile
        that is already inclined); otherwise N >= 10 (:data:`MIN_INCLINATION`). Default 40.
    tape_circle_distance : float
        Lateral distance between the two wheels' tape circles [mm]. Default 1500.
    diameter_left, diameter_right : float
        Wheel diameters at the tape circle [mm]. Default 920.

    Raises
    ------
    RailhuntInputError
        A value that is not positive and finite (inclination: not 0 and below 10, or non-finite).
    """

    gauge: float = 1435.0
    inclination: float = 40.0
    tape_circle_distance: float = 1500.0
    diameter_left: float = 920.0
    diameter_right: float = 920.0

    def __post_init__(self):
        for name, label in (("gauge", "gauge"), ("tape_circle_distance", "tape-circle distance"),
                            ("diameter_left", "left wheel diameter"),
                            ("diameter_right", "right wheel diameter")):
            object.__setattr__(self, name, _positive_finite(f"{label} [mm]", getattr(self, name)))
        try:
            inc = float(self.inclination)
        except (TypeError, ValueError):
            raise RailhuntInputError(f"rail inclination must be a number, got {self.inclination!r}") from None
        if not math.isfinite(inc) or not (inc == 0.0 or inc >= MIN_INCLINATION):
            raise RailhuntInputError(
                f"rail inclination 1:N must have N = 0 (none) or N >= {MIN_INCLINATION:g} "
                f"(1:20 and 1:40 are usual), got {self.inclination!r}")
        object.__setattr__(self, "inclination", inc)
        if self.tape_circle_distance <= self.gauge - 200.0 or self.tape_circle_distance >= self.gauge + 300.0:
            raise RailhuntInputError(
                f"tape-circle distance {self.tape_circle_distance:g} mm does not fit gauge "
                f"{self.gauge:g} mm (wheels would not stand on the rails)")

    @property
    def radius_left(self) -> float:
        """Left nominal rolling radius r0 at the tape circle [mm]."""
        return 0.5 * self.diameter_left

    @property
    def radius_right(self) -> float:
        """Right nominal rolling radius r0 at the tape circle [mm]."""
        return 0.5 * self.diameter_right

    @property
    def cant_angle(self) -> float:
        """Rail inclination angle ``atan(1/N)`` [rad]; 0 when ``inclination`` is 0."""
        return math.atan(1.0 / self.inclination) if self.inclination > 0 else 0.0


def incline_profile(rail: Profile, inclination: float) -> Profile:
    """Rotate a rail profile to the inclination 1:N (head leaning towards the track centre).

    Parameters
    ----------
    rail : Profile
        Rail profile, upright, in field-positive coordinates [mm].
    inclination : float
        N of the inclination 1:N [-]; 0 returns ``rail`` unchanged.

    Returns
    -------
    Profile
        The rail's points rotated by ``+atan(1/N)`` (counter-clockwise in the field-positive
        ``y``–``z`` plane, so that a horizontal tangent gets the slope ``+1/N``, the slope of
        a 1:N wheel cone). The rotation centre is irrelevant: :func:`place_rail` translates.

        Where a side of the rotated head stops being a function z(y) (a flank steeper than
        1:N from vertical: UIC60's 1:20 flank turns vertical at 1:20), the profile ends
        there.

    Raises
    ------
    RailhuntInputError
        If the rotated head overhangs less than :data:`MIN_RAIL_DEPTH` below its top.

    Notes
    -----
    Check: for UIC60 at 1:40 the highest point then lies 7.49 mm to the field side of the rail
    axis (``tests/data/uic60_head_geometry.txt``).
    """
    if inclination == 0:
        return rail
    theta = math.atan(1.0 / float(inclination))
    c, s = math.cos(theta), math.sin(theta)
    y = rail.y * c - rail.z * s
    z = rail.y * s + rail.z * c
    y, z = cut_to_function(y, z, rail.source or rail.name, inclination)
    return Profile(f"{rail.name} 1:{inclination:g}", "rail", y, z,
                   source=rail.source, smoothing=rail.smoothing)


@dataclass(frozen=True, eq=False)
class PlacedRail:
    """A rail profile placed in the track frame (one side).

    ``Y = side * (y + shift)``, ``Z = z - top`` with ``side`` = +1 (left) or −1 (right).

    Attributes
    ----------
    profile : Profile
        The inclined rail profile (its coordinates are the "rail profile coordinates" of the
        contact table) [mm].
    side : int
        +1 left, −1 right.
    shift : float
        Lateral offset [mm] that puts the gauge point at ``|Y| = gauge/2``.
    top : float
        Height of the highest point in profile coordinates [mm].
    gauge_point : float
        Gauge point in profile coordinates [mm].
    """

    profile: Profile
    side: int
    shift: float
    top: float
    gauge_point: float
    dense_y: np.ndarray = field(repr=False, default=None)
    dense_z: np.ndarray = field(repr=False, default=None)

    def to_track(self, y, z):
        """Profile coordinates [mm] → track ``(Y, Z)`` [mm]."""
        return self.side * (np.asarray(y) + self.shift), np.asarray(z) - self.top


def place_rail(rail: Profile, geometry: TrackGeometry, side: int) -> PlacedRail:
    """Incline a rail (if ``geometry.inclination`` > 0) and place it on one side of the track.

    The highest point goes to the track plane ``Z = 0`` and the gauge point (14 mm below it,
    gauge side) to ``|Y| = gauge/2`` (EN 13848-1; ``tests/data/uic60_head_geometry.txt``,
    "track placement").

    Parameters
    ----------
    rail : Profile
        Rail profile, field-positive [mm], upright unless ``geometry.inclination`` is 0.
    geometry : TrackGeometry
        Gauge [mm] and inclination 1:N.
    side : {+1, -1}
        Left (+1) or right (−1) rail.

    Returns
    -------
    PlacedRail
    """
    if rail.kind != "rail":
        raise RailhuntInputError(f"{rail.source or rail.name}: expected a rail profile, got a {rail.kind}")
    inclined = incline_profile(rail, geometry.inclination)
    _, top = rail_crown(inclined)
    gp = gauge_point(inclined, depth=GAUGE_POINT_DEPTH)
    yy, zz = inclined.dense
    return PlacedRail(inclined, int(side), 0.5 * geometry.gauge - gp, top, gp, yy, zz)


@dataclass(frozen=True, eq=False)
class PlacedWheel:
    """A wheel profile mounted on the axle (one side).

    Wheelset coordinates (axle-centre origin): ``Yw = side * (y + tcd/2)``, ``Zw = z - r0``.

    Attributes
    ----------
    profile : Profile
        Wheel profile, field-positive, tape circle at the origin [mm].
    side : int
        +1 left, −1 right.
    half_tcd : float
        Half the tape-circle distance [mm].
    r0 : float
        Rolling radius at the tape circle [mm].
    """

    profile: Profile
    side: int
    half_tcd: float
    r0: float

    def wheelset_coordinates(self, y, z):
        """Profile coordinates [mm] → wheelset ``(Yw, Zw)`` [mm] (axle centre origin)."""
        return self.side * (np.asarray(y) + self.half_tcd), np.asarray(z) - self.r0


def place_wheel(wheel: Profile, geometry: TrackGeometry, side: int) -> PlacedWheel:
    """Mount a wheel profile on the axle: tape circle at ``|Yw| = tcd/2``, radius ``D/2`` there.

    Parameters
    ----------
    wheel : Profile
        Wheel profile [mm] (origin at the tape circle, field-positive).
    geometry : TrackGeometry
        Tape-circle distance and diameters [mm].
    side : {+1, -1}
        Left (+1) or right (−1) wheel.
    """
    if wheel.kind != "wheel":
        raise RailhuntInputError(f"{wheel.source or wheel.name}: expected a wheel profile, got a {wheel.kind}")
    r0 = geometry.radius_left if side > 0 else geometry.radius_right
    return PlacedWheel(wheel, int(side), 0.5 * geometry.tape_circle_distance, r0)


#: Height above the tape circle (radius increase) at which the flange thickness and the
#: wheelset gauge are measured [mm] (EN 15313: flange thickness Sd 10 mm above the tread
#: datum; EN 13715).
FLANGE_MEASURING_HEIGHT = 10.0


def flange_face(wheel: Profile, height: float = FLANGE_MEASURING_HEIGHT) -> float:
    """Profile coordinate [mm] of the flange's gauge face at ``height`` [mm] above the tape circle.

    The first point from the tape circle (y = 0) towards the flange (y < 0) where the wheel's
    radius has grown by ``height``, i.e. where z = −height (z up, the flange below).
    S1002 with its 32.5 mm flange and the tape circle 70 mm from the flange back: −37.5 mm.
    NaN for a wheel without a flange that deep (a cone of the closed-form tests).
    """
    yy, zz = wheel.dense
    below = np.nonzero((yy < 0) & (zz <= -height))[0]
    if below.size == 0:
        return float("nan")
    j = int(below[-1])
    return float(brentq(lambda t: float(wheel.height(t)) + height, yy[j], yy[j + 1], xtol=1e-10))


def free_play(wheels, geometry: TrackGeometry) -> float:
    """Free lateral play 2σ [mm] of a wheelset in the track: gauge minus wheelset gauge.

    Parameters
    ----------
    wheels : (PlacedWheel, PlacedWheel)
        Left and right wheels on the axle.
    geometry : TrackGeometry
        Track gauge [mm] (at the gauge points, 14 mm below the rail top).

    Returns
    -------
    float
        ``gauge − SR`` [mm], SR the distance between the two flange faces 10 mm above the
        tape circles (EN 15313: wheelset gauge SR = flange back distance + both flange
        thicknesses). S1002 on 1435 mm with tape circles 1500 mm apart: 1435 − 1425 = 10 mm.
        NaN if a wheel has no flange (:func:`flange_face`).
    """
    sr = sum(w.half_tcd + flange_face(w.profile) for w in wheels)
    return geometry.gauge - sr


def pose_to_track(Yw, Zw, y, h, phi):
    """Wheelset coordinates → track frame for pose (y [mm], h [mm], phi [rad])."""
    c, s = math.cos(phi), math.sin(phi)
    return y + Yw * c - Zw * s, h + Yw * s + Zw * c


class _SideGap:
    """Vertical gap between one wheel and its rail as a function of the wheelset pose."""

    def __init__(self, wheel: PlacedWheel, rail: PlacedRail):
        if wheel.side != rail.side:
            raise ValueError("wheel and rail on different sides")
        self.wheel, self.rail = wheel, rail
        self.sw, self.zw = wheel.profile.dense
        self.Yw, self.Zw = wheel.wheelset_coordinates(self.sw, self.zw)
        self.side = wheel.side
        # cosine of the wheel's slope to the axle on the dense samples: turns a vertical gap
        # into an estimate of the normal one when choosing second-point candidates
        self.cos_w = 1.0 / np.sqrt(1.0 + np.asarray(wheel.profile.slope(self.sw)) ** 2)

    def dense_gap(self, y, phi):
        """Gap [mm] at h = 0 on the wheel's dense samples; NaN where no rail below."""
        Y, Z = pose_to_track(self.Yw, self.Zw, y, 0.0, phi)
        yr = self.side * Y - self.rail.shift
        ok = (yr >= self.rail.dense_y[0]) & (yr <= self.rail.dense_y[-1])
        zr = np.interp(yr, self.rail.dense_y, self.rail.dense_z) - self.rail.top
        return np.where(ok, Z - zr, np.nan)

    def min_gap(self, y, phi):
        """Smallest gap at h = 0 [mm] (parabola-refined) and the index of its sample."""
        g = self.dense_gap(y, phi)
        if not np.any(np.isfinite(g)):
            raise RailhuntInputError(
                f"at y = {y:g} mm the {'left' if self.side > 0 else 'right'} wheel is not above its rail")
        i = int(np.nanargmin(g))
        gmin = g[i]
        if 0 < i < g.size - 1 and np.isfinite(g[i - 1]) and np.isfinite(g[i + 1]):
            den = g[i - 1] - 2.0 * g[i] + g[i + 1]
            if den > 0:
                gmin = g[i] - (g[i - 1] - g[i + 1]) ** 2 / (8.0 * den)
        return float(gmin), i, g

    def exact_gap(self, s, y, phi):
        """Gap at h = 0 [mm] at wheel profile coordinate ``s`` [mm], from the splines."""
        zw = float(self.wheel.profile.height(s))
        Yw, Zw = self.wheel.wheelset_coordinates(s, zw)
        Y, Z = pose_to_track(float(Yw), float(Zw), y, 0.0, phi)
        yr = self.side * Y - self.rail.shift
        return Z - (float(self.rail.profile.height(yr)) - self.rail.top)

    def refine(self, i, y, phi):
        """Minimise the exact gap around dense sample ``i``: (s [mm], gap at h=0 [mm])."""
        lo = self.sw[max(i - 2, 0)]
        hi = self.sw[min(i + 2, self.sw.size - 1)]
        res = minimize_scalar(self.exact_gap, bounds=(lo, hi), args=(y, phi), method="bounded",
                              options={"xatol": 1e-8})
        return float(res.x), float(res.fun)

    def point(self, s, y, h, phi, rail_y=None):
        """Contact quantities at wheel coordinate ``s`` for pose (y, h, phi).

        The rail point is the one vertically below the wheel point (a touching point), or
        ``rail_y`` [mm, rail profile coordinate] when given (a pair of nearest points).
        """
        wp, rp = self.wheel.profile, self.rail.profile
        zw = float(wp.height(s))
        Yw, Zw = self.wheel.wheelset_coordinates(s, zw)
        Y, Z = pose_to_track(float(Yw), float(Zw), y, h, phi)
        yr = self.side * Y - self.rail.shift if rail_y is None else float(rail_y)
        return {
            "wheel_y": s,
            "rail_y": yr,
            "Y": self.side * (yr + self.rail.shift),
            "Z": float(rp.height(yr)) - self.rail.top,
            "radius": self.wheel.r0 - zw,
            "lever": abs(float(Yw)),
            "angle": math.atan(float(rp.slope(yr))),
            "wheel_angle": math.atan(float(wp.slope(s))),
            # body curvatures, positive where the body is convex: the wheel's material lies
            # above its profile curve, the rail's below (Profile.curvature is z''/(1+z'^2)^1.5)
            "wheel_curvature": float(wp.curvature(s)),
            "rail_curvature": -float(rp.curvature(yr)),
        }

    def _wheel_track(self, s, y, h, phi):
        """Track (Y, Z) [mm] of wheel point ``s`` and its first and second s-derivatives."""
        wp = self.wheel.profile
        zw, dz = float(wp.height(s)), float(wp.slope(s))
        d2z = float(wp.curvature(s)) * (1.0 + dz * dz) ** 1.5
        Yw, Zw = self.wheel.wheelset_coordinates(s, zw)
        c, sn = math.cos(phi), math.sin(phi)
        Y, Z = pose_to_track(float(Yw), float(Zw), y, h, phi)
        return (np.array([Y, Z]), np.array([self.side * c - dz * sn, self.side * sn + dz * c]),
                np.array([-d2z * sn, d2z * c]))

    def _rail_track(self, u):
        """Track (Y, Z) [mm] of rail point ``u`` and its first and second u-derivatives."""
        rp = self.rail.profile
        dz = float(rp.slope(u))
        d2z = float(rp.curvature(u)) * (1.0 + dz * dz) ** 1.5
        return (np.array([self.side * (u + self.rail.shift), float(rp.height(u)) - self.rail.top]),
                np.array([float(self.side), dz]), np.array([0.0, d2z]))

    def nearest(self, s0, y, h, phi, reach=3.0, tol=1e-10, max_iter=50):
        """Nearest points of wheel and rail near wheel coordinate ``s0`` at pose (y, h, phi).

        Returns ``(s, u, distance)``: wheel and rail profile coordinates [mm] of the pair of
        points at the smallest Euclidean distance [mm] within ``reach`` [mm] of ``s0`` on the
        wheel. Where the wheel lies above the rail, as everywhere at a rigid pose, this
        distance is the separation of the two surfaces along their common normal: at a pair
        of nearest points the connecting line is normal to both (:meth:`nearest_rail` holds
        the wheel point fixed).

        Notes
        -----
        Newton's method on f = ½|P_w(s) − P_r(u)|² with the exact gradient and Hessian of
        the spline curves, from the rail point vertically below ``s0``; a step that does not
        lower f is halved (at most 30 times), a Hessian that is not positive definite is
        replaced by the gradient direction.
        """
        wp, rp = self.wheel.profile, self.rail.profile
        s_lo, s_hi = max(s0 - reach, wp.y_min), min(s0 + reach, wp.y_max)
        P, _, _ = self._wheel_track(s0, y, h, phi)
        u0 = self.side * P[0] - self.rail.shift
        u_lo, u_hi = max(u0 - 2 * reach, rp.y_min), min(u0 + 2 * reach, rp.y_max)
        x = np.array([s0, min(max(u0, u_lo), u_hi)])
        lo, hi = np.array([s_lo, u_lo]), np.array([s_hi, u_hi])

        def state(x):
            Pw, Tw, Aw = self._wheel_track(x[0], y, h, phi)
            Pr, Tr, Ar = self._rail_track(x[1])
            r = Pw - Pr
            grad = np.array([r @ Tw, -(r @ Tr)])
            hess = np.array([[Tw @ Tw + r @ Aw, -(Tw @ Tr)], [-(Tw @ Tr), Tr @ Tr - r @ Ar]])
            return 0.5 * float(r @ r), grad, hess

        f, grad, hess = state(x)
        for _ in range(max_iter):
            try:
                step = -np.linalg.solve(hess, grad)
                if step @ grad >= 0:
                    raise np.linalg.LinAlgError
            except np.linalg.LinAlgError:
                step = -grad
            t = 1.0
            for _ in range(30):
                x_new = np.clip(x + t * step, lo, hi)
                f_new, g_new, h_new = state(x_new)
                if f_new <= f:
                    break
                t *= 0.5
            else:
                break
            moved = float(np.max(np.abs(x_new - x)))
            x, f, grad, hess = x_new, f_new, g_new, h_new
            if moved < tol:
                break
        return float(x[0]), float(x[1]), math.sqrt(2.0 * f)

    def nearest_rail(self, s, y, h, phi, tol=1e-10, max_iter=50):
        """Nearest rail point to the wheel point ``s`` [mm], for many poses at once.

        Parameters
        ----------
        s : float
            Wheel profile coordinate [mm], held fixed.
        y, h, phi : array_like
            Poses: lateral displacement [mm], axle height [mm], roll [rad].

        Returns
        -------
        u, distance : ndarray
            Rail profile coordinate of the nearest point [mm] and the distance [mm].

        Notes
        -----
        The one-dimensional case of :meth:`nearest` (Newton on ½|P_w − P_r(u)|² with
        halved steps where f does not fall), vectorised over the poses.
        """
        wp, rp = self.wheel.profile, self.rail.profile
        y, h, phi = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (y, h, phi))
        Yw, Zw = self.wheel.wheelset_coordinates(s, float(wp.height(s)))
        c, sn = np.cos(phi), np.sin(phi)
        PY, PZ = y + float(Yw) * c - float(Zw) * sn, h + float(Yw) * sn + float(Zw) * c

        def state(u):
            dz = rp.slope(u)
            rY = PY - self.side * (u + self.rail.shift)
            rZ = PZ - (rp.height(u) - self.rail.top)
            hess = 1.0 + dz * dz - rZ * rp.curvature(u) * (1.0 + dz * dz) ** 1.5
            return 0.5 * (rY * rY + rZ * rZ), -(rY * self.side + rZ * dz), hess

        u = np.clip(self.side * PY - self.rail.shift, rp.y_min, rp.y_max)
        f, grad, hess = state(u)
        for _ in range(max_iter):
            step = np.where(hess > 0, -grad / np.where(hess > 0, hess, 1.0), -grad)
            t = np.ones_like(u)
            u_new = np.clip(u + step, rp.y_min, rp.y_max)
            f_new, g_new, h_new = state(u_new)
            for _ in range(30):
                worse = f_new > f
                if not np.any(worse):
                    break
                t[worse] *= 0.5
                u_new[worse] = np.clip(u[worse] + t[worse] * step[worse], rp.y_min, rp.y_max)
                f_new, g_new, h_new = state(u_new)
            keep = f_new <= f
            moved = float(np.max(np.abs(np.where(keep, u_new - u, 0.0))))
            u = np.where(keep, u_new, u)
            f, grad, hess = np.where(keep, f_new, f), np.where(keep, g_new, grad), np.where(keep, h_new, hess)
            if moved < tol:
                break
        return u, np.sqrt(2.0 * f)


#: Per-side quantities of :class:`RigidContact` (units in :class:`RigidContact`).
POINT_QUANTITIES = ("wheel_y", "rail_y", "Y", "Z", "radius", "lever", "angle", "wheel_angle",
                    "wheel_curvature", "rail_curvature")
SIDE_QUANTITIES = POINT_QUANTITIES + ("two_point", "second_kind") + tuple(
    f"second_{q}" for q in POINT_QUANTITIES) + ("second_gap", "second_normal_gap", "second_hump")

#: ``second_kind`` values: no second point; a tangency (a further local minimum of the gap);
#: the end of the contact's other branch across a jump (no tangency, see :func:`rigid_contact`).
SECOND_NONE, SECOND_TANGENT, SECOND_BRANCH_END = 0, 1, 2


@dataclass(frozen=True, eq=False)
class RigidContact:
    """Result of :func:`rigid_contact`.

    Attributes
    ----------
    y : ndarray
        Wheelset lateral displacements [mm].
    roll : ndarray
        Wheelset roll [rad] (0 with ``roll=False``).
    lift : ndarray
        Axle-centre height above the track plane minus the mean nominal radius [mm]
        (``roll=False``: mean of the two wheels' own heights).
    left, right : dict of ndarray
        Per wheel (keys :data:`SIDE_QUANTITIES`): contact on the wheel (``wheel_y``) and on the
        rail (``rail_y``) in profile coordinates [mm]; track coordinates ``Y``, ``Z`` [mm];
        rolling radius [mm]; ``lever``, the lateral distance of the contact point from the
        wheelset centre along the axle [mm] (the point is at (0, ±lever, −radius) in the
        wheelset frame); contact angle to the track plane ``angle`` [rad] and to the axle
        ``wheel_angle`` [rad]; body curvatures [1/mm] (positive convex). The second point:
        ``second_kind`` (:data:`SECOND_NONE`, :data:`SECOND_TANGENT`,
        :data:`SECOND_BRANCH_END`), the same quantities as ``second_*`` (NaN where none),
        its vertical gap ``second_gap`` and its ``second_normal_gap`` [mm] at the pose of the
        table, and ``second_hump`` [mm], how far the gap rises between the two points above
        the second point's gap (tangency points; NaN otherwise); ``two_point`` flags a
        second point whose normal gap is at most ``two_point_gap``.
    wheels, rails : tuple of PlacedWheel / PlacedRail
        (left, right) placements.
    rolled : bool
        Whether roll was solved.
    free_play : float
        Free lateral play 2σ of the wheelset in the track [mm] (:func:`free_play`).
    """

    y: np.ndarray
    roll: np.ndarray
    lift: np.ndarray
    left: dict
    right: dict
    wheels: tuple
    rails: tuple
    rolled: bool
    two_point_gap: float
    two_point_separation: float
    second_point_gap: float = 1.0
    free_play: float = float("nan")

    @property
    def delta_r(self) -> np.ndarray:
        """Rolling radius difference r_left − r_right [mm]."""
        return self.left["radius"] - self.right["radius"]


def _tangent_candidates(gap, i_min, sg, separation, max_gap, min_rise):
    """Further local minima of the dense gap that may be second contact points.

    Candidates are local minima of the vertical gap ``gap`` [mm] on the wheel's dense samples,
    at least ``separation`` [mm] from the main contact (sample ``i_min``) on the wheel, whose
    estimated normal gap (vertical gap × cosine of the wheel slope) is within ``max_gap``
    [mm] (5 % margin: the exact gap is checked afterwards), and between which and the main
    contact the gap rises by at least ``min_rise`` [mm] above the candidate's gap.

    Returns
    -------
    list of (int, float)
        Sample index and hump [mm] of each candidate, lowest estimated normal gap first.
    """
    g, s = gap, sg.sw
    inner = np.isfinite(g[1:-1]) & np.isfinite(g[:-2]) & np.isfinite(g[2:])
    locmin = np.zeros(g.size, dtype=bool)
    locmin[1:-1] = inner & (g[1:-1] <= g[:-2]) & (g[1:-1] < g[2:])
    estimate = g * sg.cos_w
    cand = np.nonzero(locmin & (np.abs(s - s[i_min]) >= separation) & (estimate <= 1.05 * max_gap))[0]
    out = []
    for j in cand[np.argsort(estimate[cand])]:
        lo, hi = sorted((i_min, int(j)))
        hump = float(np.nanmax(g[lo:hi + 1]) - g[j])
        if hump >= min_rise:
            out.append((int(j), hump))
    return out


def _store_second(d, k, p2, kind, vertical_gap, normal_gap, hump):
    d["second_kind"][k] = kind
    for q in POINT_QUANTITIES:
        d[f"second_{q}"][k] = p2[q]
    d["second_gap"][k] = max(vertical_gap, 0.0)
    d["second_normal_gap"][k] = max(normal_gap, 0.0)
    d["second_hump"][k] = hump


def rigid_contact(wheel_left: Profile, rail_left: Profile, geometry: TrackGeometry | None = None,
                  *, wheel_right: Profile | None = None, rail_right: Profile | None = None,
                  y_max: float = 12.0, dy: float = 0.05, roll: bool = True,
                  two_point_gap: float = 0.1, two_point_separation: float = 2.0,
                  second_point_gap: float = 1.0, second_point_rise: float = 0.0,
                  y_values=None, progress=None) -> RigidContact:
    """Rigid contact of a wheelset with zero yaw on straight track, for a range of y.

    Parameters
    ----------
    wheel_left : Profile
        Left wheel profile [mm]; also the right one unless ``wheel_right`` is given.
    rail_left : Profile
        Left rail profile [mm] (upright unless ``geometry.inclination`` is 0); also the right.
    geometry : TrackGeometry, optional
        Gauge, inclination, tape-circle distance, diameters (defaults: seed Table 2).
    wheel_right, rail_right : Profile, optional
        Right-side profiles in their own field-positive coordinates (mirrored here).
    y_max : float
        Largest wheelset lateral displacement [mm]; the grid runs from −y_max to +y_max.
    dy : float
        Step of the y grid [mm] (> 0); the grid is uniform and contains y = 0 when
        ``y_max/dy`` is an integer (else the step is shrunk until it is).
    roll : bool
        True: solve roll and lift so that both wheels touch (the wheelset is rigid).
        False: the wheelset is only shifted by y, each wheel is lowered onto its rail
        independently (the EN 15302 Annex E convention; ``tests/data/README.md``).
    two_point_gap : float
        A second point at most this far from touching (normal gap) [mm] is flagged
        ``two_point``. Default 0.1 mm: twice the Hertz approach of a wheel on a rail at the
        nominal load (about 0.05 mm at 25.6 kN, ~0.07 mm at twice that), so such a point
        closes under the load fluctuations of running.
    two_point_separation : float
        Smallest distance on the wheel between the two points [mm] (default 2 mm, about
        the Hertz semi-axis b on a tread: two points closer than that are one patch).
    second_point_gap : float
        Largest normal gap of a reported second point [mm] (default 1 mm): the elastic
        formulation needs the second point before it touches, while its gap closes.
    second_point_rise : float
        Smallest rise of the gap between the two points above the second point's gap [mm]
        for a tangency second point (default 0: every separate local minimum counts; the
        rise is reported as ``second_hump``, and a hump below the Hertz approach means that
        under load the two patches merge into one wide, non-Hertzian patch).
    y_values : array_like, optional
        Explicit strictly increasing grid of y [mm] instead of ±y_max by dy (for looking at a
        jump closely); solved outwards from the value nearest 0.
    progress : callable, optional
        Called as ``progress(done, total)`` after each y (for progress bars).

    Returns
    -------
    RigidContact

    Raises
    ------
    RailhuntInputError
        Bad grid (``y_max`` ≤ 0, ``dy`` ≤ 0), a wheelset that does not fit the track (free
        play :func:`free_play` ≤ 0: the flanges overlap the rails), or a wheel that is not
        above its rail.

    Notes
    -----
    Main contact: the lowest point of the vertical gap between wheel and rail at the pose
    where both wheels touch (the rigid wheelset).

    Second point, per wheel and y, at that same pose (the rigid position of the first point):

    1. *Tangency* (``second_kind`` 1): the further local minimum of the vertical gap, at least
       ``two_point_separation`` away on the wheel, with the smallest normal gap up to
       ``second_point_gap``. Its position is refined to the pair of nearest points of the two
       surfaces, whose distance is the normal gap (the connecting line is normal to both).
       This is the generic contact-point jump: just before and after it two local minima
       coexist and both gaps vanish at the jump (S1002 on UIC60 1:40 at y ≈ ±0.22 mm and
       ±4.8 mm).
    2. *Branch end* (``second_kind`` 2): where the contact point jumps (between neighbouring
       rows it moves by more than ``two_point_separation`` on the wheel) but one side of the
       jump has no second local minimum, the second point of the rows on that side is the
       wheel point where the contact sits across the jump, held fixed on the wheel, paired
       with its nearest rail point (normal gap = their distance), for as long as that gap
       stays within ``second_point_gap``. This is the flange take-over of S1002 on UIC60
       1:40 near y = ±6.25 mm: the flange root and the gauge corner are conformal to within
       about 3 µm over 4 mm of the wheel there, the contact sweeps across that band in
       steps below 1 µm of y, and on either side the gap rises monotonically away from the
       contact, so there is no second tangency at all; the branch end is the point that
       takes the load first when the wheel is pressed in, and its gap closes to zero at the
       jump from both sides.
    """
    geometry = geometry or TrackGeometry()
    if y_values is None:
        y_max = _positive_finite("y_max [mm]", y_max)
        dy = _positive_finite("dy [mm]", dy)
        n_half = int(math.ceil(y_max / dy - 1e-9))
        y_grid = np.arange(-n_half, n_half + 1) * (y_max / n_half)   # exactly symmetric
    else:
        y_grid = np.asarray(y_values, dtype=float)
        if y_grid.ndim != 1 or y_grid.size < 1 or not np.all(np.isfinite(y_grid)) \
                or np.any(np.diff(y_grid) <= 0):
            raise RailhuntInputError("y_values must be a finite, strictly increasing 1-D grid [mm]")
    second_point_gap = _positive_finite("second-point gap [mm]", second_point_gap)

    wheels = (place_wheel(wheel_left, geometry, +1), place_wheel(wheel_right or wheel_left, geometry, -1))
    play = free_play(wheels, geometry)
    if play <= 0.0:                                   # (NaN, no flange: nothing to check)
        raise RailhuntInputError(
            f"the wheelset does not fit the track: gauge {geometry.gauge:g} mm is not wider than the "
            f"wheelset gauge {geometry.gauge - play:.1f} mm (flange faces 10 mm above the tape circles, "
            f"tape circles {geometry.tape_circle_distance:g} mm apart), free play {round(play, 1) + 0.0:.1f} mm")
    rails = (place_rail(rail_left, geometry, +1), place_rail(rail_right or rail_left, geometry, -1))
    sides = (_SideGap(wheels[0], rails[0]), _SideGap(wheels[1], rails[1]))
    r0_mean = 0.5 * (wheels[0].r0 + wheels[1].r0)

    n = y_grid.size
    out = [{k: np.full(n, np.nan) for k in SIDE_QUANTITIES} for _ in range(2)]
    for d in out:
        d["two_point"] = np.zeros(n, dtype=bool)
        d["second_kind"] = np.zeros(n, dtype=np.int8)
    roll_arr = np.zeros(n)
    lift_arr = np.zeros(n)
    heights = np.zeros((n, 2))

    # march outwards from the centre so that each solve starts from its neighbour's roll
    centre = int(np.argmin(np.abs(y_grid)))
    order = list(range(centre, n)) + list(range(centre - 1, -1, -1))
    for done, k in enumerate(order, start=1):
        y = float(y_grid[k])
        guess = roll_arr[k - 1 if k > centre else min(k + 1, n - 1)] if k != centre else 0.0
        phi, h_sides, mains = _solve_pose(sides, y, guess, roll)
        for d, sg, h, (s, g, i) in zip(out, sides, h_sides, mains):
            pt = sg.point(s, y, h, phi)
            _check_inside(sg, pt, y)
            for key, val in pt.items():
                d[key][k] = val
            best = None
            for j, hump in _tangent_candidates(g, i, sg, two_point_separation, second_point_gap,
                                               second_point_rise)[:3]:
                s2, u2, dist = sg.nearest(sg.refine(j, y, phi)[0], y, h, phi)
                if dist <= second_point_gap and (best is None or dist < best[2]):
                    best = (s2, u2, dist, hump)
            if best is not None:
                s2, u2, dist, hump = best
                _store_second(d, k, sg.point(s2, y, h, phi, rail_y=u2), SECOND_TANGENT,
                              sg.exact_gap(s2, y, phi) + h, dist, hump)
        roll_arr[k] = phi
        heights[k] = h_sides
        lift_arr[k] = 0.5 * (h_sides[0] + h_sides[1]) - r0_mean
        if progress is not None:
            progress(done, n)
    for s, (d, sg) in enumerate(zip(out, sides)):
        ends = _branch_ends(d, s, sides, y_grid, roll_arr, roll, two_point_separation)
        _continue_branches(d, sg, ends, y_grid, heights[:, s], roll_arr, two_point_separation,
                           second_point_gap)
        d["two_point"] = (d["second_kind"] > 0) & (d["second_normal_gap"] <= two_point_gap)
    return RigidContact(y_grid, roll_arr, lift_arr, out[0], out[1], wheels, rails, bool(roll),
                        float(two_point_gap), float(two_point_separation), float(second_point_gap),
                        float(play))


def _solve_pose(sides, y, phi_guess, roll):
    """The rigid wheelset at y [mm]: roll [rad], per-wheel axle heights [mm], main contacts.

    Returns ``(phi, heights, mains)`` with ``mains`` per wheel ``(s, g, i)``: the main
    contact's wheel coordinate [mm], the dense gap at the pose [mm] and its lowest sample.
    """
    phi = _solve_roll(sides, y, phi_guess) if roll else 0.0
    lowest, found = [], []
    for sg in sides:
        _, i, g = sg.min_gap(y, phi)
        s, g_min = sg.refine(i, y, phi)
        lowest.append(-g_min)
        found.append((s, g, i))
    heights = [0.5 * (lowest[0] + lowest[1])] * 2 if roll else lowest
    return phi, heights, [(s, g + h, i) for (s, g, i), h in zip(found, heights)]


def _branch_ends(d, side, sides, y_grid, roll_arr, roll, separation, steps=20):
    """Where a branch of contact points ends inside the table: (row, direction, wheel y [mm]).

    A branch is a run of rows along which a point (the main contact, or a tangency second
    point) moves less than ``separation`` on the wheel between neighbours. The main contact's
    branches end at its jumps; the jump is narrowed by bisection in y (at most ``steps``
    halvings of the grid step, while one half still holds a move of ``separation``), so that
    the two ends are the points just before and just after it, not the grid's neighbours. A second point's branch ends where its tangency vanishes (a fold
    of the gap, a local minimum merging with a maximum). The row is the first one past the
    end, the direction +1 (rows above) or −1.
    """
    ends = []
    s1, n = d["wheel_y"], y_grid.size
    for k in np.nonzero(np.abs(np.diff(s1)) >= separation)[0]:
        lo, hi, s_lo, s_hi = float(y_grid[k]), float(y_grid[k + 1]), s1[k], s1[k + 1]
        phi_lo, phi_hi = roll_arr[k], roll_arr[k + 1]
        for _ in range(steps):
            mid = 0.5 * (lo + hi)
            phi, _, mains = _solve_pose(sides, mid, 0.5 * (phi_lo + phi_hi), roll)
            s_mid = mains[side][0]
            below, above = abs(s_mid - s_lo), abs(s_hi - s_mid)
            if max(below, above) < separation:
                break          # no half moves by `separation`: the contact sweeps [lo, hi]
            if below >= above:
                hi, s_hi, phi_hi = mid, s_mid, phi
            else:
                lo, s_lo, phi_lo = mid, s_mid, phi
        ends += [(k + 1, +1, float(s_lo)), (k, -1, float(s_hi))]
    s2 = np.where(d["second_kind"] == SECOND_TANGENT, d["second_wheel_y"], np.nan)
    for k in range(n - 1):
        a, b = s2[k], s2[k + 1]
        if np.isfinite(a) and not (np.isfinite(b) and abs(b - a) < separation):
            ends.append((k + 1, +1, float(a)))
        if np.isfinite(b) and not (np.isfinite(a) and abs(b - a) < separation):
            ends.append((k, -1, float(b)))
    return ends


def _continue_branches(d, sg, ends, y_grid, heights, roll, separation, max_gap):
    """Continue each ended branch with its end point held on the wheel (see rigid_contact).

    From the row past the end onwards, the end point and its nearest rail point become the
    row's second point (``SECOND_BRANCH_END``) where their distance is smaller than the
    row's present second point's normal gap, until it exceeds ``max_gap`` or the main
    contact comes within ``separation`` of it.
    """
    for row, step, s_end in ends:
        rows = np.arange(row, y_grid.size) if step > 0 else np.arange(row, -1, -1)
        apart = np.abs(d["wheel_y"][rows] - s_end) >= separation
        rows = rows[:rows.size if apart.all() else int(np.argmin(apart))]
        if rows.size == 0:
            continue
        u, dist = sg.nearest_rail(s_end, y_grid[rows], heights[rows], roll[rows])
        for m, u2, gap in zip(rows, u, dist):
            if gap > max_gap:
                break
            if not gap >= d["second_normal_gap"][m]:       # also where there is none (NaN)
                y, h, phi = float(y_grid[m]), float(heights[m]), float(roll[m])
                _store_second(d, m, sg.point(s_end, y, h, phi, rail_y=float(u2)), SECOND_BRANCH_END,
                              sg.exact_gap(s_end, y, phi) + h, float(gap), np.nan)


def pose_from_contact_kinematics(y, wheel_angle_left, wheel_angle_right, lever_left, lever_right,
                                 radius_left, radius_right):
    """Roll and lift of a rigid wheelset from its contact points and contact angles versus y.

    Parameters
    ----------
    y : ndarray
        Wheelset lateral displacements [mm], strictly increasing, containing 0 (or the value
        nearest 0 is taken as the centred wheelset).
    wheel_angle_left, wheel_angle_right : ndarray
        Contact angles to the wheelset axle [rad], positive for flange-direction slopes.
    lever_left, lever_right : ndarray
        Lateral distances of the contact points from the wheelset centre along the axle [mm].
    radius_left, radius_right : ndarray
        Rolling radii [mm].

    Returns
    -------
    roll : ndarray
        Wheelset roll φ [rad], positive raising the left wheel, 0 at the centre row.
    lift : ndarray
        Axle-centre height [mm] relative to the centre row.

    Notes
    -----
    The contact points are the wheelset points (0, ±a, −r); a small move (dy, dh, dφ) of the
    wheelset carries each of them along its rail's tangent (the wheel stays tangent to the
    rail; the contact point sliding over the surfaces is a second-order effect), so with the
    angles to the track plane δ_L + φ and δ_R − φ:

        dh + (a_L cos φ + r_L sin φ) dφ =  tan(δ_L + φ) (dy + (r_L cos φ − a_L sin φ) dφ)
        dh − (a_R cos φ − r_R sin φ) dφ = −tan(δ_R − φ) (dy + (r_R cos φ + a_R sin φ) dφ)

    (pose transform of :mod:`railhunt.contact.geometry`), two linear equations for dh/dy and
    dφ/dy, integrated outwards from the centre with Heun's method on the given grid. On
    railhunt's own S1002/UIC60 1:40 table this reproduces the solved roll within 1 % on the
    tread (tested); across a conformal contact sweep (the flange take-over) the steps are too
    coarse for the roll rate there and a few per cent are lost.
    """
    y = np.asarray(y, dtype=float)
    dl, dr = np.asarray(wheel_angle_left, float), np.asarray(wheel_angle_right, float)
    al, ar = np.asarray(lever_left, float), np.asarray(lever_right, float)
    rl, rr = np.asarray(radius_left, float), np.asarray(radius_right, float)

    def rates(k, phi):
        c, s = math.cos(phi), math.sin(phi)
        tl, tr = math.tan(dl[k] + phi), math.tan(dr[k] - phi)
        m = np.array([[1.0, al[k] * c + rl[k] * s - tl * (rl[k] * c - al[k] * s)],
                      [1.0, -(ar[k] * c - rr[k] * s) + tr * (rr[k] * c + ar[k] * s)]])
        return np.linalg.solve(m, np.array([tl, -tr]))        # (dh/dy, dφ/dy)

    n, centre = y.size, int(np.argmin(np.abs(y)))
    roll, lift = np.zeros(n), np.zeros(n)
    for step in (1, -1):
        for k in range(centre, n - 1 if step > 0 else 0, step):
            j, dy = k + step, y[k + step] - y[k]
            d1 = rates(k, roll[k])
            d2 = rates(j, roll[k] + d1[1] * dy)
            lift[j] = lift[k] + 0.5 * (d1[0] + d2[0]) * dy
            roll[j] = roll[k] + 0.5 * (d1[1] + d2[1]) * dy
    return roll, lift


def _check_inside(sg, pt, y, margin=0.02):
    """Reject a contact at the end of a profile [mm]: there it is an edge, not a tangency."""
    side = "left" if sg.side > 0 else "right"
    for what, prof, coord in (("wheel", sg.wheel.profile, pt["wheel_y"]),
                              ("rail", sg.rail.profile, pt["rail_y"])):
        if coord <= prof.y_min + margin or coord >= prof.y_max - margin:
            raise RailhuntInputError(
                f"at y = {y:g} mm the {side} contact lies at the end of the {what} profile "
                f"{prof.source or prof.name} (y = {coord:.2f} mm); extend the profile or reduce y_max")


def _solve_roll(sides, y, guess):
    """Roll [rad] at which both wheels touch: m_left(phi) = m_right(phi) (brentq)."""
    left, right = sides

    def f(phi):
        return left.min_gap(y, phi)[0] - right.min_gap(y, phi)[0]

    step = 2e-3
    a, b = guess - step, guess + step
    fa, fb = f(a), f(b)
    for _ in range(20):
        if fa * fb <= 0:
            break
        step *= 2
        if abs(fa) < abs(fb):
            a -= step
            fa = f(a)
        else:
            b += step
            fb = f(b)
    else:
        raise RailhuntInputError(f"no wheelset roll found at y = {y:g} mm (profiles do not touch)")
    return float(brentq(f, a, b, xtol=1e-13, rtol=1e-12))
