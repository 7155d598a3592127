"""Design geometry of a track: straight, constant-radius curves with cant, and clothoid transitions
with linear cant ramps between them (docs/curves.md, docs/equations.md §T).

Sign conventions (those of the vehicle, docs/equations.md: x forward, y to the left, z up):

* a curve radius R > 0 turns to the RIGHT (its centre on the −y side), R < 0 to the left; the
  signed curvature is k = 1/R [1/m] (0 on straight track). This is the convention of DYTSI, whose
  Cooperrider car runs R = 1600 m (tests/data/cooperrider/MODEL.md §6–§7).
* a cant is given as a positive angle or height that raises the OUTER rail; the track's roll angle
  (right-handed about x, positive lifts the left rail) is φ_t = +cant in a right-hand curve and
  −cant in a left-hand one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railhunt.errors import RailhuntInputError, read_toml

#: Cant base [m]: the distance between the running-circle (rail) centres of standard gauge over which a
#: cant height D is measured, sin φ = D / 1500 mm (EN 13803:2017 §3 "cant" and Annex: e = 1500 mm for
#: 1435 mm gauge; the 11.8 of I = 11.8 V²/R − D [V km/h, R m, D and I mm] is 1500/(9.81·3.6²)).
CANT_BASE_STANDARD = 1.5
G_STANDARD = 9.81        # [m/s²], the g of EN 13803's 11.8 factor

KINDS = ("straight", "transition", "curve")


def cant_angle(height, base=CANT_BASE_STANDARD):
    """Cant angle [rad] of a cant height.

    Parameters
    ----------
    height : float
        Cant D, height of the outer rail over the inner one [m].
    base : float
        Cant base e, distance of the rail centres [m] (1.5 for standard gauge, EN 13803).

    Returns
    -------
    float
        φ = asin(D/e) [rad] (MODEL.md §7: DYTSI's 0.073399221 rad = asin(0.11/1.5)).
    """
    if not abs(height) < base:
        raise RailhuntInputError(f"cant height {height:g} m must be smaller than the cant base {base:g} m")
    return math.asin(height / base)


def cant_height(angle, base=CANT_BASE_STANDARD):
    """Cant height D = e sin φ [m] of a cant angle φ [rad] over the cant base e [m]."""
    return base * math.sin(angle)


def cant_deficiency(speed, radius, cant, base=CANT_BASE_STANDARD, g=G_STANDARD):
    """Cant deficiency I [m] at a speed in a curve.

    Parameters
    ----------
    speed : float
        Vehicle speed V [m/s].
    radius : float
        Curve radius |R| [m] (the sign, the curve's direction, does not matter).
    cant : float
        Cant angle φ [rad] (positive raises the outer rail).
    base : float
        Cant base e [m].
    g : float
        Gravity [m/s²].

    Returns
    -------
    float
        I = e V²/(g |R|) − D with D = e sin φ [m]; negative is a cant excess.

    Notes
    -----
    EN 13803:2017 eq. (1) in SI units (its 11.8 V²/R − D with V in km/h, R in m, I and D in mm).
    """
    if radius == 0 or not math.isfinite(radius):
        return -cant_height(cant, base)
    return base * speed * speed / (g * abs(radius)) - cant_height(cant, base)


def balance_speed(radius, cant, base=CANT_BASE_STANDARD, g=G_STANDARD):
    """Speed [m/s] of zero cant deficiency in a curve of radius |R| [m] and cant angle φ [rad]:
    V = √(g |R| D / e) (the inverse of :func:`cant_deficiency` at I = 0)."""
    return math.sqrt(g * abs(radius) * cant_height(cant, base) / base)


def speed_for_deficiency(deficiency, radius, cant, base=CANT_BASE_STANDARD, g=G_STANDARD):
    """Speed [m/s] at which the cant deficiency is ``deficiency`` [m] (:func:`cant_deficiency` inverted)."""
    v2 = (deficiency + cant_height(cant, base)) * g * abs(radius) / base
    if v2 < 0:
        raise RailhuntInputError(f"no speed gives a cant deficiency of {deficiency:g} m")
    return math.sqrt(v2)


@dataclass(frozen=True)
class Segment:
    """One piece of a track.

    ``kind`` "straight" or "curve" (constant radius and cant over ``length``), or "transition": a
    clothoid whose curvature runs linearly from the segment before to the segment after, with the
    cant angle ramped linearly between them (its own radius and cant are not used).
    """

    kind: str
    length: float                    # [m]
    radius: float = math.inf         # [m], > 0 right-hand, < 0 left-hand; inf straight
    cant: float = 0.0                # [rad], raises the outer rail

    @property
    def curvature(self) -> float:
        """Signed curvature 1/R [1/m]."""
        return 0.0 if self.kind == "straight" or not math.isfinite(self.radius) else 1.0 / self.radius

    @property
    def roll(self) -> float:
        """The track's roll angle φ_t [rad] (positive lifts the left rail)."""
        if self.kind == "straight":
            return 0.0
        return self.cant if self.radius > 0 else -self.cant


@dataclass
class Track:
    """A track: a sequence of segments from distance s = 0, beyond whose ends it continues as its
    first and last segments do (a single curve segment is a curve without end). ``start`` [m] is
    where the vehicle's reference point is at t = 0."""

    segments: list = field(default_factory=list)
    start: float = 0.0
    name: str = "track"

    @classmethod
    def straight(cls) -> "Track":
        return cls([Segment("straight", 1.0)], name="straight track")

    @classmethod
    def curve(cls, radius, cant=0.0) -> "Track":
        """A curve without end of radius ``radius`` [m] (> 0 right-hand) and cant angle ``cant`` [rad]."""
        if radius == 0 or (isinstance(radius, float) and math.isnan(radius)):
            raise RailhuntInputError("curve radius must be non-zero [m] (inf is straight track)")
        if not math.isfinite(radius):
            return cls([Segment("curve", 1.0, math.inf, cant)], name="straight track")
        return cls([Segment("curve", 1.0, float(radius), float(cant))],
                   name=f"curve R = {radius:g} m, cant {cant:.6g} rad")

    def _knots(self):
        """Distances [m] and (curvature, roll) at the knots of the piecewise-linear functions."""
        segs = self.segments
        if not segs:
            return np.array([self.start]), np.array([0.0]), np.array([0.0])
        s, k, r = [], [], []
        pos = 0.0
        for j, seg in enumerate(segs):
            if seg.kind == "transition":
                pos += seg.length
                continue
            s += [pos, pos + seg.length]
            k += [seg.curvature] * 2
            r += [seg.roll] * 2
            pos += seg.length
        if not s:
            raise RailhuntInputError("a track of transitions only has no curvature to ramp between")
        return np.array(s), np.array(k), np.array(r)

    @property
    def length(self) -> float:
        return float(sum(seg.length for seg in self.segments))

    def curvature(self, s):
        """Signed curvature k(s) = 1/R [1/m] at distance ``s`` [m] (linear in a transition: a clothoid)."""
        ks, kk, _ = self._knots()
        return np.interp(s, ks, kk)

    def cant(self, s):
        """Roll angle of the track φ_t(s) [rad] (positive lifts the left rail; linear in a transition)."""
        ks, _, kr = self._knots()
        return np.interp(s, ks, kr)

    def is_straight(self) -> bool:
        _, kk, kr = self._knots()
        return not (np.any(kk != 0.0) or np.any(kr != 0.0))

    def radius_at(self, s) -> float:
        k = float(self.curvature(s))
        return math.inf if k == 0.0 else 1.0 / k


_TRACK_KEYS = {"radius", "cant", "cant_height", "start", "step", "segment", "name", "source"}
_SEGMENT_KEYS = {"kind", "length", "radius", "cant", "cant_height", "source"}


def _number(value, where, *, positive=False, allow_inf=False):
    if isinstance(value, str) and allow_inf and value.strip().lower() in ("inf", "infinity"):
        return math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RailhuntInputError(f"{where} must be a number")
    v = float(value)
    if math.isnan(v) or (not allow_inf and not math.isfinite(v)):
        raise RailhuntInputError(f"{where} must be finite")
    if positive and not v > 0:
        raise RailhuntInputError(f"{where} must be > 0")
    return v


def _cant_of(item, where):
    if "cant" in item and "cant_height" in item:
        raise RailhuntInputError(f"{where}: give cant [rad] or cant_height [m], not both")
    if "cant_height" in item:
        return cant_angle(_number(item["cant_height"], f"{where} cant_height [m]"))
    return _number(item.get("cant", 0.0), f"{where} cant [rad]")


def track_from_toml(section: dict, source: str = "[track]") -> tuple[Track, float]:
    """A :class:`Track` and its table step [m] from the ``[track]`` table of a run file.

    Keys (unknown keys are errors): ``radius`` [m] (> 0 right-hand, "inf" straight) and ``cant``
    [rad] or ``cant_height`` [m] for one curve without end; or ``[[track.segment]]`` entries with
    ``kind`` ("straight", "curve", "transition"), ``length`` [m], ``radius`` [m], ``cant`` [rad] or
    ``cant_height`` [m]; ``start`` [m] where the vehicle's reference point starts; ``step`` [m] of the
    sampled table (default 0.5).
    """
    if not isinstance(section, dict):
        raise RailhuntInputError(f"{source}: [track] must be a table")
    for key in section:
        if key not in _TRACK_KEYS:
            raise RailhuntInputError(f"{source}: [track] unknown key {key!r} (allowed: {', '.join(sorted(_TRACK_KEYS))})")
    step = _number(section.get("step", 0.5), f"{source}: [track] step [m]", positive=True)
    start = _number(section.get("start", 0.0), f"{source}: [track] start [m]")
    if "segment" in section:
        if "radius" in section or "cant" in section or "cant_height" in section:
            raise RailhuntInputError(f"{source}: [track] give radius/cant or [[track.segment]], not both")
        segs = []
        for j, item in enumerate(section["segment"]):
            where = f"{source}: [[track.segment]] {j + 1}"
            if not isinstance(item, dict):
                raise RailhuntInputError(f"{where} must be a table")
            for key in item:
                if key not in _SEGMENT_KEYS:
                    raise RailhuntInputError(f"{where}: unknown key {key!r} (allowed: {', '.join(sorted(_SEGMENT_KEYS))})")
            kind = item.get("kind")
            if kind not in KINDS:
                raise RailhuntInputError(f"{where}: kind must be one of {', '.join(KINDS)}")
            length = _number(item.get("length"), f"{where} length [m]", positive=True)
            radius = _number(item.get("radius", "inf"), f"{where} radius [m]", allow_inf=True)
            if kind == "curve" and (radius == 0 or not math.isfinite(radius)):
                raise RailhuntInputError(f"{where}: a curve needs a finite non-zero radius [m]")
            segs.append(Segment(kind, length, radius, _cant_of(item, where)))
        if segs[0].kind == "transition" or segs[-1].kind == "transition":
            raise RailhuntInputError(f"{source}: [[track.segment]] a transition must lie between two segments")
        track = Track(segs, start=start, name=str(section.get("name", "track")))
    else:
        radius = _number(section.get("radius", "inf"), f"{source}: [track] radius [m]", allow_inf=True)
        if radius == 0:
            raise RailhuntInputError(f"{source}: [track] radius must be non-zero [m]")
        track = Track.curve(radius, _cant_of(section, f"{source}: [track]"))
        track.start = start
    return track, step


def read_track_toml(path) -> tuple[Track, float]:
    """The ``[track]`` section of a TOML file (:func:`track_from_toml`)."""
    path = Path(path)
    data = read_toml(path)
    if "track" not in data:
        raise RailhuntInputError(f"{path}: no [track] section")
    return track_from_toml(data["track"], str(path))
