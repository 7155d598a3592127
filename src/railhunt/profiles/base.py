"""The profile object shared by wheels and rails.

Convention (one for every profile in railhunt, built-in or read from a file):

* ``y`` [mm] lateral, positive towards the field side (away from the track centre);
* ``z`` [mm] vertical, positive up;
* a wheel's origin is its tape circle (``z`` is minus the radius increase, so the flange
  hangs below ``z = 0``); a rail's origin is anywhere: :mod:`railhunt.contact.geometry`
  places it on the track.

The surface is a function ``z(y)`` interpolated by a cubic spline through the points
(scipy ``CubicSpline``, not-a-knot ends), so slope and curvature exist everywhere inside
``[y_min, y_max]``. Measured profiles with noise may be smoothed first
(``smoothing`` > 0 uses scipy's ``make_smoothing_spline``, a penalised cubic spline).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
from scipy.interpolate import CubicSpline, make_smoothing_spline

from railhunt.errors import RailhuntInputError

ProfileKind = Literal["wheel", "rail"]


#: An inclined rail whose side overhangs is cut where it does; it must still reach this far
#: below its top [mm], the depth of the gauge point that places it (EN 13848-1: 14 mm; the wheel's
#: flange flank touches the gauge corner above it: S1002's 70° on UIC60's R13 about 10 mm down).
MIN_RAIL_DEPTH = 14.0
#: Steepest rail inclination 1:N accepted: N >= this [-] (1:10 = 5.7°; track is laid at
#: 1:20 to 1:40, or upright, N = 0).
MIN_INCLINATION = 10.0


def cut_to_function(y, z, label: str, inclination: float):
    """The part of an inclined rail head that is a function z(y): a flank steeper than the
    inclination turns vertical or overhangs (UIC60's 1:20 flank at 1:20), so the head is kept from
    its top down to where each side stops rising in y.

    Parameters
    ----------
    y, z : ndarray
        The rotated head's points [mm], gauge side first.
    label : str
        The profile's name or file, for the error.
    inclination : float
        N of the inclination 1:N [-], for the error.

    Raises
    ------
    RailhuntInputError
        If a side is cut less than :data:`MIN_RAIL_DEPTH` below the top.
    """
    if np.all(np.diff(y) > 0):
        return y, z
    top = int(np.argmax(z))
    rising = np.diff(y) > 0
    lo = top - int(np.argmin(rising[:top][::-1])) if not rising[:top].all() else 0
    hi = top + int(np.argmin(rising[top:])) if not rising[top:].all() else y.size - 1
    for end, what in ((lo, "gauge"), (hi, "field")):
        if z[top] - z[end] < MIN_RAIL_DEPTH:
            raise RailhuntInputError(
                f"{label}: rail inclined 1:{inclination:g} overhangs on the {what} side "
                f"{z[top] - z[end]:.1f} mm below its top (the head must be a function z(y) down "
                f"to {MIN_RAIL_DEPTH:g} mm); give an already inclined profile with inclination 0")
    return y[lo:hi + 1], z[lo:hi + 1]


@dataclass(frozen=True, eq=False)
class Profile:
    """A wheel or rail profile z(y) in the railhunt convention.

    Parameters
    ----------
    name : str
        Short name (``"S1002"``, a file name, ...).
    kind : {"wheel", "rail"}
        What the profile describes.
    y : array_like
        Lateral coordinates [mm], strictly increasing, positive towards the field side.
    z : array_like
        Heights [mm], positive up.
    source : str
        Where the profile comes from (standard, file path).
    smoothing : float, optional
        Penalty ``lam`` of scipy's ``make_smoothing_spline`` [mm^3]; 0 (default)
        interpolates the points exactly.
    """

    name: str
    kind: ProfileKind
    y: np.ndarray
    z: np.ndarray
    source: str = ""
    smoothing: float = 0.0
    _spline: object = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self):
        y = np.asarray(self.y, dtype=float)
        z = np.asarray(self.z, dtype=float)
        label = self.source or self.name
        if self.kind not in ("wheel", "rail"):
            raise RailhuntInputError(f"{label}: profile kind must be 'wheel' or 'rail', not {self.kind!r}")
        if y.ndim != 1 or y.shape != z.shape:
            raise RailhuntInputError(f"{label}: y and z must be 1-D arrays of equal length")
        if y.size < 10:
            raise RailhuntInputError(f"{label}: a profile needs at least 10 points, got {y.size}")
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
            raise RailhuntInputError(f"{label}: profile contains non-finite values")
        if not np.all(np.diff(y) > 0):
            raise RailhuntInputError(f"{label}: y must be strictly increasing")
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "z", z)
        if self.smoothing > 0:
            spline = make_smoothing_spline(y, z, lam=self.smoothing)
        else:
            spline = CubicSpline(y, z, bc_type="not-a-knot", extrapolate=True)
        object.__setattr__(self, "_spline", spline)

    @property
    def y_min(self) -> float:
        """Lowest lateral coordinate covered [mm]."""
        return float(self.y[0])

    @property
    def y_max(self) -> float:
        """Highest lateral coordinate covered [mm]."""
        return float(self.y[-1])

    def height(self, y):
        """Surface height z(y) [mm] at lateral position ``y`` [mm]."""
        return self._spline(y)

    def slope(self, y):
        """Surface slope dz/dy [-] at ``y`` [mm]."""
        return self._spline(y, 1)

    def curvature(self, y):
        """Signed curvature of the surface curve [1/mm] at ``y`` [mm].

        ``z'' / (1 + z'^2)^(3/2)``: positive where the surface is convex seen from below
        (a valley, as a wheel tread's hollow seen from the rail); negative on a crown, such
        as a rail head.
        """
        d1 = self._spline(y, 1)
        d2 = self._spline(y, 2)
        return d2 / (1.0 + d1 * d1) ** 1.5

    @cached_property
    def dense(self) -> tuple[np.ndarray, np.ndarray]:
        """The spline sampled every 0.01 mm: (y, z) [mm], for drawing and geometry searches."""
        n = int(np.ceil((self.y_max - self.y_min) / 0.01)) + 1
        yy = np.linspace(self.y_min, self.y_max, n)
        return yy, self.height(yy)
