"""Spectra: the dominant frequency of a signal (Welch) and Klingel's kinematic frequency."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railhunt.errors import RailhuntInputError

__all__ = ["klingel_frequency", "dominant_frequency", "DominantFrequency"]


def klingel_frequency(speed, conicity, r0, b0):
    """Kinematic (Klingel) frequency of a free wheelset rolling without slip.

    Parameters
    ----------
    speed : float or ndarray
        Forward speed V [m/s].
    conicity : float
        Equivalent conicity λ [-].
    r0 : float
        Nominal rolling radius [m].
    b0 : float
        Half the distance between the tape circles [m].

    Returns
    -------
    float or ndarray
        f = V/(2π)·sqrt(λ/(r0 b0)) [Hz].

    Notes
    -----
    Klingel (1883), "Über den Lauf der Eisenbahnwagen auf gerader Bahn", Organ für die Fortschritte
    des Eisenbahnwesens 38, 113–123: pure rolling of a coned wheelset gives y'' = −V²λ/(r0 b0)·y,
    the wavelength L = 2π sqrt(r0 b0/λ). (EN 15302 uses the same relation to define the equivalent
    conicity.)
    """
    return np.asarray(speed) / (2.0 * np.pi) * np.sqrt(conicity / (r0 * b0))


@dataclass
class DominantFrequency:
    """The frequency of the largest peak of a Welch power spectral density.

    Attributes
    ----------
    frequency_hz : float
        Peak frequency, refined by parabolic interpolation of the log PSD [Hz].
    frequencies_hz : ndarray
        Frequency grid of the PSD [Hz].
    psd : ndarray
        Power spectral density [signal unit² / Hz].
    resolution_hz : float
        Bin width fs/nperseg [Hz].
    nperseg : int
        Segment length used [samples].
    status : str
        ``"ok"``, ``"flat"`` (no variation in the signal) or ``"edge"`` (peak in the first or last bin:
        not resolved).
    message : str
    """

    frequency_hz: float
    frequencies_hz: np.ndarray
    psd: np.ndarray
    resolution_hz: float
    nperseg: int
    status: str = "ok"
    message: str = "ok"

    def __float__(self):
        return float(self.frequency_hz)

    def to_xarray(self):
        import xarray as xr

        return xr.Dataset(
            {"psd": ("frequency", self.psd, {"units": "unit^2/Hz"})},
            coords={"frequency": ("frequency", self.frequencies_hz, {"units": "Hz"})},
            attrs={"dominant_frequency_hz": self.frequency_hz, "resolution_hz": self.resolution_hz,
                   "nperseg": self.nperseg, "status": self.status, "message": self.message},
        )

    def plot(self, ax=None, **kwargs):
        from railhunt.plots.dynamics import plot_spectrum

        return plot_spectrum(self, ax=ax, **kwargs)


def welch_psd(y, fs, nperseg):
    """One-sided power spectral density by Welch's method, with ``scipy.signal.welch``'s defaults.

    Parameters
    ----------
    y : ndarray, shape (n,)
        Signal (any unit), n ≥ ``nperseg``.
    fs : float
        Sampling rate [Hz].
    nperseg : int
        Segment length [samples].

    Returns
    -------
    f : ndarray
        Frequencies [Hz], 0 to fs/2 in steps of fs/nperseg.
    p : ndarray
        PSD [signal unit² / Hz].

    Notes
    -----
    Welch (1967): periodic Hann segments overlapping by ``nperseg // 2``, each one's mean removed,
    averaged periodograms, scaled by 1/(fs Σw²) and doubled except at 0 and fs/2; the same numbers
    as ``scipy.signal.welch(y, fs, nperseg=nperseg)`` (tests/test_analysis_spectrum.py). Written in numpy
    because importing ``scipy.signal`` costs half a second, more than a short ``simulate`` run
    takes, and every run's summary needs this spectrum.
    """
    y = np.asarray(y, dtype=float)
    step = nperseg - nperseg // 2
    n_seg = (y.size - nperseg // 2) // step
    w = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(nperseg) / nperseg)      # periodic Hann
    starts = step * np.arange(n_seg)
    seg = y[starts[:, None] + np.arange(nperseg)[None, :]]
    seg = seg - seg.mean(axis=1, keepdims=True)
    spec = np.abs(np.fft.rfft(seg * w, axis=1)) ** 2
    p = spec.mean(axis=0) / (fs * np.sum(w * w))
    p[1:nperseg // 2 + (nperseg % 2)] *= 2.0      # one-sided: every bin but 0 and an even length's fs/2
    return np.fft.rfftfreq(nperseg, 1.0 / fs), p


def dominant_frequency(t, y, *, nperseg: int | None = None, min_frequency_hz: float = 0.0,
                       max_frequency_hz: float | None = None) -> DominantFrequency:
    """Dominant frequency of a uniformly sampled signal by Welch's method.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, uniformly spaced [s].
    y : array_like, shape (n,)
        Signal (any unit).
    nperseg : int, optional
        Welch segment length [samples]. Default: n // 4 (rounded down to even), which gives 7
        half-overlapping Hann segments: the bin width is 4/T for a record of length T (1 Hz for a
        4 s record; enough for hunting at a few Hz once the peak is interpolated), and averaging 7
        segments (overlapping Hann segments are only weakly correlated) lowers the variance of a
        noisy PSD about 6-fold against one periodogram (Welch 1967). A longer segment sharpens
        the peak; a shorter one smooths the spectrum. For the seed's analysis window (the last 5 s
        of a run) the default bin is 0.8 Hz, interpolated to ~0.02 bin = 0.016 Hz on a clean peak.
    min_frequency_hz, max_frequency_hz : float
        Search the peak only inside this band [Hz] (e.g. exclude a drift near 0 Hz).

    Returns
    -------
    DominantFrequency

    Notes
    -----
    Welch, IEEE Trans. Audio Electroacoust. 15, 70 (1967): Hann window, 50 % overlap, mean removed
    (``scipy.signal.welch`` defaults, detrend="constant"). The peak bin k is refined by fitting a
    parabola through ln P at k−1, k, k+1 (quadratic interpolation on a log scale: exact for a
    Gaussian peak, and within 0.02 bin for a Hann-windowed sinusoid (measured: 0.016 bin at worst
    over a sweep of peak positions);
    J. O. Smith, "Spectral Audio Signal Processing", 2011, "Quadratic Interpolation of Spectral
    Peaks").
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape or t.size < 8:
        raise RailhuntInputError("dominant_frequency needs 1-D t and y of equal length >= 8")
    dt = np.diff(t)
    if not np.allclose(dt, dt[0], rtol=1e-6, atol=0.0):
        raise RailhuntInputError("dominant_frequency needs uniformly sampled t (resample first)")
    fs = 1.0 / dt[0]
    if nperseg is None:
        nperseg = max(8, (t.size // 4) // 2 * 2)
    nperseg = int(min(nperseg, t.size))
    f, p = welch_psd(y, fs, nperseg)
    res = fs / nperseg
    band = f >= min_frequency_hz
    if max_frequency_hz is not None:
        band &= f <= max_frequency_hz
    if not np.any(p[band] > 0):
        return DominantFrequency(float("nan"), f, p, res, nperseg, "flat",
                                 "flat: the signal does not vary")
    idx = np.flatnonzero(band)
    k = idx[np.argmax(p[idx])]
    if k == 0 or k == f.size - 1 or p[k - 1] <= 0 or p[k + 1] <= 0:
        return DominantFrequency(float(f[k]), f, p, res, nperseg, "edge",
                                 f"edge: peak at {f[k]:.4g} Hz is in the first or last bin")
    a, b, c = np.log(p[k - 1]), np.log(p[k]), np.log(p[k + 1])
    den = a - 2.0 * b + c
    delta = 0.5 * (a - c) / den if den != 0 else 0.0
    fk = float(f[k] + delta * res)
    return DominantFrequency(fk, f, p, res, nperseg, "ok",
                             f"ok: {fk:.5g} Hz (bin {res:.3g} Hz, nperseg {nperseg})")
