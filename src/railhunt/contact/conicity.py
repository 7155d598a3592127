"""Equivalent conicity from a rolling-radius-difference function Δr(y) (EN 15302).

Units: mm for y, Δr, r0, e0, amplitudes and wavelengths (as the standard); conicity
tan γe is dimensionless.

Method (EN 15302:2008+A1:2010, Annex B, "integration of the nonlinear differential
equation"; EN 15302:2021 Annexes D/E describe the same computation)
----------------------------------------------------------------------------------------
The kinematic (Klingel) motion of a free wheelset of tape-circle radius r0 whose contact
points are 2 e0 apart, as a function of the distance x travelled, is

    d²y/dx² + Δr(y) / (2 e0 r0) = 0,                                     (1)

with Δr rising with y (railhunt: Δr = r_left − r_right, y towards the left rail; the
standard's Annex E: Δr = r_right − r_left, y towards the right wheel — the same equation).
Multiplying by dy/dx and integrating once (first step, S(y) = ∫ Δr dy):

    (dy/dx)² = (C − S(y)) / (e0 r0),                                     (2)

so the motion oscillates between the turning points y1 < y2 with S(y1) = S(y2) = C, and the
wavelength is (second step)

    λ = 2 ∫_{y1}^{y2} dy / (dy/dx) = 2 √(e0 r0) ∫_{y1}^{y2} dy / √(C − S(y)).   (3)

The equivalent conicity is the cone of a coned wheelset with the same wavelength, from
Klingel's formula λ = 2π √(r0 e0 / tan γe):

    tan γe = r0 e0 (2π / λ)² = π² / I²,   I = ∫_{y1}^{y2} dy / √(C − S(y)).     (4)

The same e0 (half the distance between the contact points, 750 mm for standard gauge)
appears in (1) and in Klingel's formula, and the same r0, so both *cancel exactly*: tan γe
depends only on Δr(y) and the amplitude. They matter only for the wavelength
(:func:`kinematic_wavelength`). For a linear Δr = 2λ y the result is tan γe = λ at every
amplitude.

Amplitude: ŷ = (y2 − y1)/2, half the peak-to-peak lateral motion. For an asymmetric Δr
(E5: wheel diameters 920/918) the oscillation is centred on the equilibrium where S(y) is
minimal, not on y = 0; this definition is the one of the public implementation whose Annex E
reference data the tests use (criogenox B_ECC). Doubt: the standard's own wording for
asymmetric cases was not available to check.

Numerics
--------
Δr(y) is interpolated linearly between the tabulated points, so S(y) is exactly piecewise
quadratic (computed exactly). For each amplitude the level C is found by root finding
(``scipy.optimize.brentq``) on ``y2(C) − y1(C) = 2ŷ``, the turning points being the first
crossings of S = C either side of the equilibrium. The integral I is evaluated with the
substitution y = ym + h sin θ (ym, h the centre and half-width of [y1, y2]), which removes
the inverse-square-root singularities at the turning points, and 16-point Gauss–Legendre
quadrature on each piece between table points (the integrand is analytic on each piece).
The gap C − S(y) is accumulated from the nearer turning point (∫_y^{y2} Δr right of the
equilibrium, −∫_{y1}^{y} Δr left of it) with the offsets y2 − y = 2h sin²(π/4 − θ/2),
y − y1 = 2h sin²(π/4 + θ/2), so it keeps full relative accuracy next to the turning points:
for a linear Δr the conicity is exact to rounding (~1e-15). ``method="ode"`` instead integrates (1)
with ``scipy.integrate.solve_ivp`` (DOP853) from y1 at rest until dy/dx = 0 again (event),
λ = twice that distance: an independent check.

Range: the conicity is defined only while both turning points stay inside the tabulated y
range; beyond, NaN is returned (never extrapolated). Where Δr = 0 on an interval around the
equilibrium (a flat zone, case E4) and the motion stays inside it, there is no restoring
effect: the wavelength is infinite and tan γe = 0.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from railhunt.errors import RailhuntInputError

__all__ = ["equivalent_conicity", "kinematic_wavelength", "delta_r_over_2y"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)


def _validate(y, delta_r, amplitudes):
    y = np.asarray(y, dtype=float)
    dr = np.asarray(delta_r, dtype=float)
    amp = np.asarray(amplitudes, dtype=float)
    if y.ndim != 1 or dr.shape != y.shape or y.size < 3:
        raise RailhuntInputError("conicity: y and delta_r must be 1-D arrays of equal length >= 3")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(dr))):
        raise RailhuntInputError("conicity: y and delta_r must be finite")
    if np.any(np.diff(y) <= 0.0):
        raise RailhuntInputError("conicity: y must be strictly increasing")
    if np.any(~np.isfinite(amp)) or np.any(amp <= 0.0):
        raise RailhuntInputError("conicity: amplitudes must be finite and > 0")
    return y, dr, amp


class _DeltaR:
    """Piecewise-linear Δr(y) [mm] and its exact integral S(y) [mm²] (relative to its minimum)."""

    def __init__(self, y, dr):
        self.y, self.dr = y, dr
        self.h = np.diff(y)
        self.slope = np.diff(dr) / self.h
        seg = 0.5 * (dr[:-1] + dr[1:]) * self.h            # exact ∫ Δr over each segment
        s_nodes = np.concatenate(([0.0], np.cumsum(seg)))
        # candidate minima of S: nodes, and zeros of Δr inside a segment (Δr from − to +)
        cand_y, cand_s = list(y), list(s_nodes)
        for k in np.nonzero((dr[:-1] < 0.0) & (dr[1:] > 0.0))[0]:
            t = -dr[k] / self.slope[k]
            cand_y.append(y[k] + t)
            cand_s.append(s_nodes[k] + dr[k] * t + 0.5 * self.slope[k] * t * t)
        i = int(np.argmin(cand_s))
        self.y_eq = float(cand_y[i])
        if self.y_eq <= y[0] or self.y_eq >= y[-1]:
            raise RailhuntInputError(
                "conicity: delta_r must change sign from negative to positive inside the "
                "table (Δr rising with y); no equilibrium found")
        self.i_right = int(np.searchsorted(y, self.y_eq, side="right"))   # first node > y_eq
        self.i_left = int(np.searchsorted(y, self.y_eq, side="left")) - 1  # last node < y_eq
        # S − S_min re-accumulated outwards from the equilibrium, so that the values near
        # the equilibrium (small levels, small amplitudes) carry no rounding from the table
        # start: S(y) − S(y_eq) = ∫_{y_eq}^{y} Δr, exact per segment for linear Δr
        rel = np.zeros_like(s_nodes)
        ir, il = self.i_right, self.i_left
        rel[ir] = (y[ir] - self.y_eq) * np.interp(0.5 * (y[ir] + self.y_eq), y, dr)
        rel[ir + 1:] = rel[ir] + np.cumsum(seg[ir:])
        rel[il] = -(self.y_eq - y[il]) * np.interp(0.5 * (y[il] + self.y_eq), y, dr)
        rel[:il] = (rel[il] + np.cumsum(-seg[:il][::-1]))[::-1]
        if il + 1 < ir:
            rel[il + 1:ir] = 0.0                       # a node at y_eq itself
        self.s_nodes = rel
        self.scale = float(np.max(self.s_nodes))
        self.c_max = min(float(np.max(self.s_nodes[self.i_right:])),
                         float(np.max(self.s_nodes[:self.i_left + 1])))

    def s(self, yq):
        """S(y) − S_min, exact for the piecewise-linear Δr."""
        yq = np.asarray(yq, dtype=float)
        k = np.clip(np.searchsorted(self.y, yq, side="right") - 1, 0, self.y.size - 2)
        t = yq - self.y[k]
        return self.s_nodes[k] + self.dr[k] * t + 0.5 * self.slope[k] * t * t

    def dr_at(self, yq):
        return np.interp(yq, self.y, self.dr)

    def _crossing(self, level, k):
        """Root of S(y) = level on segment k, between max(y_k, ·) and y_{k+1}."""
        lo = max(self.y[k], self.y_eq) if self.y[k] < self.y_eq < self.y[k + 1] else self.y[k]
        hi = self.y[k + 1]
        if lo == hi:
            return lo
        f = lambda yy: float(self.s(yy)) - level  # noqa: E731
        if f(lo) >= 0.0:
            return lo
        if f(hi) <= 0.0:
            return hi            # the node value equals the level (up to rounding)
        return brentq(f, lo, hi, xtol=1e-14, rtol=4 * np.finfo(float).eps)

    def _crossing_left(self, level, k):
        lo = self.y[k]
        hi = min(self.y[k + 1], self.y_eq) if self.y[k] < self.y_eq < self.y[k + 1] else self.y[k + 1]
        f = lambda yy: float(self.s(yy)) - level  # noqa: E731
        if f(hi) >= 0.0:
            return hi
        if f(lo) <= 0.0:
            return lo            # the node value equals the level (up to rounding)
        return brentq(f, lo, hi, xtol=1e-14, rtol=4 * np.finfo(float).eps)

    def turning_points(self, level):
        """First crossings of S = level left and right of the equilibrium (or None)."""
        right = self.s_nodes[self.i_right:] >= level
        left = self.s_nodes[:self.i_left + 1][::-1] >= level
        if not right.any() or not left.any():
            return None
        j = self.i_right + int(np.argmax(right))            # first node right with S >= level
        i = self.i_left - int(np.argmax(left))              # first node left with S >= level
        y2 = self._crossing(level, j - 1)
        y1 = self._crossing_left(level, i)
        return y1, y2

    def width(self, level):
        tp = self.turning_points(level)
        return np.nan if tp is None else tp[1] - tp[0]

    def _gap(self, yq, tq, y1, y2, h):
        """level − S(y) at the points yq (= ym + h sin tq), anchored at the turning points.

        Right of the equilibrium ``∫_y^{y2} Δr``, left of it ``−∫_{y1}^{y} Δr``: sums of
        non-negative terms, exact per segment for linear Δr (midpoint rule), with
        ``y2 − y = 2h sin²(π/4 − θ/2)`` and ``y − y1 = 2h sin²(π/4 + θ/2)`` free of
        cancellation, so the gap keeps full relative accuracy next to the turning points.
        """
        y, seg_len = self.y, self.h
        seg = 0.5 * (self.dr[:-1] + self.dr[1:]) * seg_len
        last = y.size - 2
        k = np.clip(np.searchsorted(y, yq, side="right") - 1, 0, last)
        gap = np.empty_like(yq)
        # right branch, anchored at y2 (segment j)
        j = min(max(int(np.searchsorted(y, y2, side="right")) - 1, 0), last)
        tail = np.concatenate((np.cumsum(seg[:j][::-1])[::-1], [0.0]))  # tail[i] = Σ_{i..j-1}
        to_y2 = 2.0 * h * np.sin(0.25 * np.pi - 0.5 * tq) ** 2
        r = yq >= self.y_eq
        same = r & (k >= j)
        gap[same] = to_y2[same] * self.dr_at(0.5 * (yq[same] + y2))
        other = r & (k < j)
        kk = k[other]
        # y_{k+1} − y from the exact offsets to y2 (yq itself carries rounding ~ eps·|y|)
        part = to_y2[other] - (y2 - y[kk + 1])
        gap[other] = (part * self.dr_at(0.5 * (yq[other] + y[kk + 1]))
                      + tail[kk + 1]
                      + (y2 - y[j]) * self.dr_at(0.5 * (y[j] + y2)))
        # left branch, anchored at y1 (segment i1)
        i1 = min(max(int(np.searchsorted(y, y1, side="right")) - 1, 0), last)
        head = np.concatenate(([0.0], np.cumsum(seg[i1 + 1:])))        # head[m] = Σ_{i1+1..i1+m}
        from_y1 = 2.0 * h * np.sin(0.25 * np.pi + 0.5 * tq) ** 2
        left = ~r
        same = left & (k <= i1)
        gap[same] = -from_y1[same] * self.dr_at(0.5 * (yq[same] + y1))
        other = left & (k > i1)
        kk = k[other]
        gap[other] = -((y[i1 + 1] - y1) * self.dr_at(0.5 * (y1 + y[i1 + 1]))
                       + head[kk - i1 - 1]
                       + (from_y1[other] - (y[kk] - y1)) * self.dr_at(0.5 * (y[kk] + yq[other])))
        return gap

    def integral(self, y1, y2, level):
        """I = ∫ dy / sqrt(level − S(y)) over [y1, y2], by y = ym + h sin θ and Gauss–Legendre.

        The level enters through the turning points y1, y2 (S(y1) = S(y2) = level).
        """
        ym, h = 0.5 * (y1 + y2), 0.5 * (y2 - y1)
        inner = self.y[(self.y > y1) & (self.y < y2)]
        th = np.concatenate(([-0.5 * np.pi], np.arcsin(np.clip((inner - ym) / h, -1.0, 1.0)),
                             [0.5 * np.pi]))
        a, b = th[:-1], th[1:]
        keep = b > a
        a, b = a[keep], b[keep]
        tq = (0.5 * (b - a))[:, None] * _GL_X + (0.5 * (a + b))[:, None]
        wq = (0.5 * (b - a))[:, None] * _GL_W
        tq, wq = tq.ravel(), wq.ravel()
        yq = ym + h * np.sin(tq)
        gap = np.maximum(self._gap(yq, tq, y1, y2, h), np.finfo(float).tiny)
        return float(np.sum(wq * h * np.cos(tq) / np.sqrt(gap)))


def _level_for_amplitude(f, amp):
    """Level C of S for the amplitude ``amp`` [mm]; 0.0 flags a flat zone, None out of range."""
    delta = 1e-13 * max(f.scale, 1e-300)
    w_lo = f.width(delta)
    if np.isfinite(w_lo) and w_lo >= 2.0 * amp:
        return 0.0
    if f.c_max <= delta:
        return None
    w_hi = f.width(f.c_max)
    if not np.isfinite(w_hi) or w_hi < 2.0 * amp:
        return None
    level = brentq(lambda c: f.width(c) - 2.0 * amp, delta, f.c_max,
                   xtol=1e-15 * max(f.scale, 1.0), rtol=4 * np.finfo(float).eps, maxiter=200)
    if abs(f.width(level) - 2.0 * amp) > 1e-9 * max(amp, 1.0):
        return None            # amplitude falls in a jump of the turning points (local max of S)
    return level


def _ode_half_wavelength(f, y1, y2, r0, e0):
    """Distance [mm] from y1 (at rest) to the next rest point, integrating eq. (1)."""
    k = 1.0 / (2.0 * e0 * r0)

    def rhs(_x, u):
        return (u[1], -k * float(np.interp(u[0], f.y, f.dr)))

    def turn(_x, u):
        return u[1]
    turn.terminal, turn.direction = True, -1.0

    x_est = np.pi * np.sqrt(e0 * r0 * 2.0 * (y2 - y1) / max(abs(f.dr_at(y1)), abs(f.dr_at(y2))))
    sol = solve_ivp(rhs, (0.0, 50.0 * x_est + 1e9), (y1, 0.0), method="DOP853", events=turn,
                    rtol=1e-11, atol=1e-13 * max(1.0, y2 - y1))
    if sol.status != 1 or sol.t_events[0].size == 0:
        return np.nan
    return float(sol.t_events[0][0])


def _wavelength_and_conicity(y, delta_r, amplitudes, r0, e0, method):
    y, dr, amp = _validate(y, delta_r, amplitudes)
    if not (np.isfinite(r0) and r0 > 0.0 and np.isfinite(e0) and e0 > 0.0):
        raise RailhuntInputError("conicity: r0 and e0 must be > 0 [mm]")
    if method not in ("quadrature", "ode"):
        raise RailhuntInputError(f"conicity: unknown method {method!r} (quadrature, ode)")
    f = _DeltaR(y, dr)
    flat = amp.ravel()
    lam = np.full(flat.shape, np.nan)
    tan = np.full(flat.shape, np.nan)
    for i, a_i in enumerate(flat):
        level = _level_for_amplitude(f, float(a_i))
        if level is None:
            continue                                        # turning point outside the table
        if level == 0.0:
            lam[i], tan[i] = np.inf, 0.0                    # flat Δr zone: no restoring effect
            continue
        y1, y2 = f.turning_points(level)
        if method == "quadrature":
            integral = f.integral(y1, y2, level)            # eq. (4)
            lam[i] = 2.0 * np.sqrt(e0 * r0) * integral      # eq. (3)
            tan[i] = (np.pi / integral) ** 2                # eq. (4): r0, e0 cancel
        else:
            lam[i] = 2.0 * _ode_half_wavelength(f, y1, y2, r0, e0)
            tan[i] = r0 * e0 * (2.0 * np.pi / lam[i]) ** 2  # Klingel
    return lam.reshape(amp.shape), tan.reshape(amp.shape)


def equivalent_conicity(y, delta_r, amplitudes, r0=460.0, e0=750.0, method="quadrature"):
    """Equivalent conicity tan γe per amplitude by the EN 15302 integration method.

    Parameters
    ----------
    y : array_like
        Lateral wheelset displacements [mm], strictly increasing (railhunt: positive
        towards the left rail).
    delta_r : array_like
        Rolling radius difference Δr(y) [mm], rising with y (railhunt: r_left − r_right;
        EN 15302 Annex E: r_right − r_left with y towards the right — same result).
    amplitudes : float or array_like
        Amplitudes ŷ = (y2 − y1)/2 of the kinematic oscillation [mm], > 0.
    r0 : float, optional
        Tape-circle (nominal rolling) radius [mm]; cancels in tan γe (default 460).
    e0 : float, optional
        Half the distance between the contact points [mm]; cancels in tan γe (default 750).
    method : {"quadrature", "ode"}, optional
        Two-step integration with exact quadrature (default), or direct integration of the
        differential equation with ``solve_ivp`` (slower, for checking).

    Returns
    -------
    ndarray or float
        tan γe [-] per amplitude; NaN where a turning point would leave the tabulated y
        range (no extrapolation) or the amplitude is not realised by any oscillation;
        0 where the motion stays inside a zone of Δr = 0.

    Raises
    ------
    RailhuntInputError
        For malformed tables or amplitudes, or a Δr without a sign change from − to +.

    Notes
    -----
    EN 15302:2008+A1:2010, Annex B: ``y'' + Δr(y)/(2 e0 r0) = 0``, wavelength λ from the
    oscillation between the turning points, ``tan γe = r0 e0 (2π/λ)²`` (Klingel); see the
    module docstring for the derivation, the amplitude definition and the numerics.
    """
    _, tan = _wavelength_and_conicity(y, delta_r, amplitudes, r0, e0, method)
    return float(tan) if np.ndim(amplitudes) == 0 else tan


def kinematic_wavelength(y, delta_r, amplitudes, r0=460.0, e0=750.0, method="quadrature"):
    """Wavelength of the kinematic (Klingel) wheelset oscillation per amplitude.

    Parameters
    ----------
    y, delta_r, amplitudes, r0, e0, method
        As for :func:`equivalent_conicity` (all lengths in [mm]).

    Returns
    -------
    ndarray or float
        Wavelength λ [mm] (eq. (3) of the module docstring); NaN outside the table,
        ``inf`` inside a flat Δr zone.
    """
    lam, _ = _wavelength_and_conicity(y, delta_r, amplitudes, r0, e0, method)
    return float(lam) if np.ndim(amplitudes) == 0 else lam


def delta_r_over_2y(y, delta_r, amplitudes):
    """The simple conicity estimate Δr/(2y), averaged over ±ŷ.

    Parameters
    ----------
    y : array_like
        Lateral displacements [mm], strictly increasing.
    delta_r : array_like
        Rolling radius difference Δr(y) [mm].
    amplitudes : float or array_like
        Amplitudes ŷ [mm], > 0.

    Returns
    -------
    ndarray or float
        ``(Δr(ŷ) − Δr(−ŷ)) / (4 ŷ)`` [-], the mean of Δr(ŷ)/(2ŷ) and Δr(−ŷ)/(−2ŷ) about the
        track centre y = 0 (the mean cancels a constant offset of Δr such as a wheel
        diameter difference). Δr is interpolated linearly; NaN where ±ŷ leaves the table.
    """
    y, dr, amp = _validate(y, delta_r, amplitudes)
    inside = (amp <= y[-1]) & (-amp >= y[0])
    with np.errstate(invalid="ignore"):
        out = (np.interp(amp, y, dr) - np.interp(-amp, y, dr)) / (4.0 * amp)
    out = np.where(inside, out, np.nan)
    return float(out) if np.ndim(amplitudes) == 0 else out
