"""The UIC60 (60E1) rail head from its arcs, optionally inclined, and the gauge point.

Geometry from ``tests/data/uic60_head_geometry.txt`` (circle fits to the
Manchester benchmark's UIC60 points, EN 13674-1 60E1), un-inclined rail, symmetric about
its axis, depth below the top of the axis ``d`` [mm]:

* R300 about (0, 300) for |y| <= 10.5 (the crown);
* R80, tangent to R300 at |y| = 10.5, up to |y| = 25.988;
* R13, tangent to R80 at |y| = 25.988, down to its tangent with the flank;
* the flank: a straight line 1:20 from vertical, widening downwards,
  |y| = 36.000 + (d - 14.2598)/20.

The centres of R80 and R13 and the R13/flank tangent point are derived here from the
tangency conditions (only the radii, the R300 centre and the two tangent abscissae are
taken from the file); they reproduce the file's centres (7.7000, 80.1348),
(23.0162, 14.9090) and tangent point (36.000, 14.2598) to 5e-5 mm (tested).

Inclined 1:40 and put with its origin at the exact highest point (on R300, 300 sin(atan(1/40))
= 7.4977 mm field side of the axis), the head lies within 0.006 mm (normal distance) of the
Manchester benchmark points (``uic60_points_manchester_canted_1in40.txt``). That 0.006 mm
is a rigid lateral offset of the file's origin: the file's highest point is 0.006 mm field
side of its origin (its geometry header gives the axis 7.4917 mm from the origin); after
that shift the points agree to 3.5e-5 mm, with no rotation left (tested). So the gauge
point here is at -43.0385 mm, i.e. -43.0325 mm in the file's coordinates, 1.5e-3 mm from the
-43.031 mm its header quotes from CONTACT.

Doubt, written down: the reference points (and the fit) stop 38.5 mm below the top on
the gauge side; the flanks here continue straight down to :data:`FLANK_DEPTH` below the
un-inclined top, which extrapolates the 1:20 line (the real 60E1 head rounds into its
under-side somewhere below; a wheel flange tip reaches at most about 28-36 mm below the
running surface, so the contact never sees that part).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from railhunt.errors import RailhuntInputError
from railhunt.profiles.base import MIN_INCLINATION, Profile, cut_to_function

SOURCE = "UIC60 (60E1) head, arcs of tests/data/uic60_head_geometry.txt"

# uic60_head_geometry.txt (un-inclined rail, origin at the top of its axis, depth down) [mm]
R_CROWN = 300.0  # R300, centre on the axis 300 mm below the top
R_SHOULDER = 80.0  # R80
R_CORNER = 13.0  # R13 (gauge corner)
Y_CROWN_SHOULDER = 10.5  # |y| of the R300/R80 tangent point
Y_SHOULDER_CORNER = 25.988  # |y| of the R80/R13 tangent point
FLANK_TAN = 1.0 / 20.0  # flank 1:20 from vertical, widening downwards
#: Depth of the flank ends below the top of the un-inclined rail axis [mm] (extrapolated
#: beyond the reference points' 38.5 mm, see the module docstring).
FLANK_DEPTH = 42.0
#: Sample spacing along the curve [mm].
SAMPLE_STEP = 0.025


def uic60_head_elements():
    """The elements of the un-inclined UIC60 head's field-side half.

    Returns
    -------
    dict
        ``"centres"``: (y, d) [mm] of the R300, R80 and R13 centres; ``"radii"`` [mm];
        ``"tangent_points"``: (y, d) [mm] of the R300/R80, R80/R13 and R13/flank tangent
        points. ``d`` is the depth below the top of the rail axis (positive down), as in
        ``uic60_head_geometry.txt``.

    Notes
    -----
    Internal tangency of consecutive arcs: the next centre lies on the common normal,
    ``c_next = p - r_next * (p - c) / r``; the flank touches R13 where the outward normal
    of R13 is perpendicular to the flank direction (FLANK_TAN, 1).
    """
    c300 = np.array([0.0, R_CROWN])
    p1 = np.array([Y_CROWN_SHOULDER, R_CROWN - np.sqrt(R_CROWN**2 - Y_CROWN_SHOULDER**2)])
    c80 = p1 - R_SHOULDER * (p1 - c300) / R_CROWN
    p2 = np.array([Y_SHOULDER_CORNER,
                   c80[1] - np.sqrt(R_SHOULDER**2 - (Y_SHOULDER_CORNER - c80[0]) ** 2)])
    c13 = p2 - R_CORNER * (p2 - c80) / R_SHOULDER
    normal = np.array([1.0, -FLANK_TAN]) / np.hypot(1.0, FLANK_TAN)
    p3 = c13 + R_CORNER * normal
    return {
        "centres": (c300, c80, c13),
        "radii": (R_CROWN, R_SHOULDER, R_CORNER),
        "tangent_points": (p1, p2, p3),
    }


def _arc_points(centre, radius, p_from, p_to, step):
    """Points (y, d) [mm] along a circular arc from ``p_from`` to ``p_to`` (both included)."""
    a0 = np.arctan2(p_from[1] - centre[1], p_from[0] - centre[0])
    a1 = np.arctan2(p_to[1] - centre[1], p_to[0] - centre[0])
    n = max(int(np.ceil(abs(a1 - a0) * radius / step)), 1)
    a = np.linspace(a0, a1, n + 1)
    return np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)])


def _half_head_points(step=SAMPLE_STEP):
    """Field-side half of the un-inclined head, from the axis top to the flank end: (y, d) [mm]."""
    el = uic60_head_elements()
    (c300, c80, c13), (r300, r80, r13), (p1, p2, p3) = el["centres"], el["radii"], el["tangent_points"]
    top = np.array([0.0, 0.0])
    p4 = np.array([p3[0] + (FLANK_DEPTH - p3[1]) * FLANK_TAN, FLANK_DEPTH])
    n_flank = max(int(np.ceil(np.hypot(*(p4 - p3)) / step)), 1)
    flank = p3 + np.linspace(0.0, 1.0, n_flank + 1)[:, None] * (p4 - p3)
    parts = [_arc_points(c300, r300, top, p1, step), _arc_points(c80, r80, p1, p2, step)[1:],
             _arc_points(c13, r13, p2, p3, step)[1:], flank[1:]]
    return np.vstack(parts)


def _inclination_angle(inclination):
    """Rotation angle [rad] of a 1:N inclination (0 for none); checks N."""
    try:
        n = float(inclination)
    except (TypeError, ValueError):
        raise RailhuntInputError(f"UIC60: inclination must be a number N (1:N), not {inclination!r}") from None
    if n == 0.0:
        return 0.0
    if not np.isfinite(n) or n < MIN_INCLINATION:
        raise RailhuntInputError(
            f"UIC60: inclination 1:{inclination} not supported; use 0 (none) or N >= {MIN_INCLINATION:g} (1:N)")
    return float(np.arctan(1.0 / n))


def uic60_points(inclination=40, step=SAMPLE_STEP):
    """Exact points of the (inclined) UIC60 head in the railhunt convention.

    Parameters
    ----------
    inclination : float, optional
        N of the rail inclination 1:N [-]; 0 for none; N >= 10 otherwise (at 1:20 and steeper
        the gauge-side flank is cut where it turns vertical).
    step : float, optional
        Spacing of the points along the curve [mm].

    Returns
    -------
    y, z : numpy.ndarray
        Lateral [mm] (positive towards the field side) and vertical [mm] (up) coordinates,
        y increasing, origin at the highest point of the inclined head.
    """
    y, z = inclined_head_points(_inclination_angle(inclination), step)
    # at 1:20 or steeper the gauge-side 1:20 flank is vertical or overhangs: the head down to there
    return cut_to_function(y, z, "UIC60", inclination)


def inclined_head_points(alpha, step=SAMPLE_STEP):
    """Points of the UIC60 head rotated by ``alpha`` [rad], origin at its highest point.

    Parameters
    ----------
    alpha : float
        Rotation [rad], positive: the top leans towards negative y (the track centre).
        Not checked: beyond atan(1/20) the gauge flank overhangs and y is not monotonic.
    step : float, optional
        Spacing of the points along the curve [mm].

    Returns
    -------
    y, z : numpy.ndarray
        Lateral [mm] and vertical (up) [mm] coordinates, from the gauge-side flank end to the
        field-side one.
    """
    half = _half_head_points(step)
    gauge = half[:0:-1] * np.array([-1.0, 1.0])  # mirror, without the axis top twice
    pts = np.vstack([gauge, half])
    y0, z0 = pts[:, 0], -pts[:, 1]  # depth -> height (z up)
    # the top leans towards the track centre (negative y): rotate counter-clockwise by alpha
    ca, sa = np.cos(alpha), np.sin(alpha)
    y, z = ca * y0 - sa * z0, sa * y0 + ca * z0
    y_top, z_top = _crown(alpha)
    return y - y_top, z - z_top


def _crown(alpha):
    """Highest point (y, z) [mm] of the head rotated by ``alpha`` [rad], before re-origin.

    The crown lies on the arc whose outward normal turns vertical: a point at direction
    (sin alpha, cos alpha) from its centre in the un-inclined frame (z up).
    """
    el = uic60_head_elements()
    d = np.array([np.sin(alpha), np.cos(alpha)])  # un-inclined direction that becomes 'up'
    tps = [np.array([0.0, 0.0])] + list(el["tangent_points"])
    for (cy, cd), r, p_from, p_to in zip(el["centres"], el["radii"], tps[:-1], tps[1:]):
        centre = np.array([cy, -cd])  # z up
        lo = np.arctan2(-p_to[1] - centre[1], p_to[0] - centre[0])
        hi = np.arctan2(-p_from[1] - centre[1], p_from[0] - centre[0])
        ang = np.arctan2(d[1], d[0])
        if lo - 1e-12 <= ang <= hi + 1e-12:
            p = centre + r * d
            ca, sa = np.cos(alpha), np.sin(alpha)
            return ca * p[0] - sa * p[1], sa * p[0] + ca * p[1]
    raise RailhuntInputError("UIC60: no crown found for this inclination")  # pragma: no cover


def uic60(inclination=40, name: str = "UIC60") -> Profile:
    """The UIC60 (60E1) rail head as a railhunt :class:`~railhunt.profiles.base.Profile`.

    Parameters
    ----------
    inclination : float, optional
        Rail inclination 1:N given as N [-] (default 40, i.e. 1:40); the rail is rotated
        about its axis by atan(1/N) so that its top leans towards the track centre
        (negative y). 0 means an upright rail; otherwise N >= 10 (at 1:20 and steeper the
        gauge-side flank, vertical or overhanging, is cut where it stops being a function z(y)).
    name : str, optional
        Name of the profile.

    Returns
    -------
    Profile
        Kind ``"rail"``; y [mm] positive towards the field side, z [mm] up, origin at the
        highest point of the inclined head; the head down to at least 40 mm below it on
        both sides.

    Raises
    ------
    RailhuntInputError
        For an inclination that is not 0 or a number N >= 10.
    """
    y, z = uic60_points(inclination)
    src = SOURCE + (f", inclined 1:{inclination:g}" if float(inclination) else ", upright")
    return Profile(name=name, kind="rail", y=y, z=z, source=src)


def rail_crown(rail: Profile):
    """Highest point of a rail profile's spline.

    Parameters
    ----------
    rail : Profile
        A rail profile.

    Returns
    -------
    y_top, z_top : float
        Position [mm] and height [mm] of the highest point.
    """
    yy, zz = rail.dense
    i = int(np.argmax(zz))
    y_top = float(yy[i])
    if 0 < i < yy.size - 1:
        a, b = yy[i - 1], yy[i + 1]
        sa, sb = rail.slope(a), rail.slope(b)
        if sa > 0 > sb:  # refine where the slope changes sign
            y_top = brentq(lambda t: float(rail.slope(t)), a, b, xtol=1e-12)
    return y_top, float(rail.height(y_top))


def gauge_point(rail: Profile, depth: float = 14.0) -> float:
    """Lateral position of a rail's gauge point.

    Parameters
    ----------
    rail : Profile
        A rail profile in the railhunt convention (y positive towards the field side).
    depth : float, optional
        Depth of the gauge point below the rail's highest point [mm]; 14 mm by
        EN 13848-1 (``uic60_head_geometry.txt``, "Track placement").

    Returns
    -------
    float
        y [mm] of the first point on the gauge side (y below the crown) where the
        surface is ``depth`` below the highest point.

    Raises
    ------
    RailhuntInputError
        If the profile is not a rail, ``depth`` is not positive, or the gauge side does
        not reach that depth.
    """
    label = rail.source or rail.name
    if rail.kind != "rail":
        raise RailhuntInputError(f"{label}: gauge point needs a rail profile, not a {rail.kind}")
    if not (np.isfinite(depth) and depth > 0):
        raise RailhuntInputError(f"{label}: gauge point depth must be positive, not {depth!r}")
    y_top, z_top = rail_crown(rail)
    level = z_top - depth
    yy, zz = rail.dense
    gauge_side = yy <= y_top
    below = np.nonzero(gauge_side & (zz <= level))[0]
    if below.size == 0:
        raise RailhuntInputError(
            f"{label}: the rail's gauge side does not reach {depth:g} mm below its top")
    j = below[-1]  # the last point below the level before the crown
    return float(brentq(lambda t: float(rail.height(t)) - level, yy[j], yy[j + 1], xtol=1e-12))
