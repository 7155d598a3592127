"""railhunt.dynamics.spectrum: Welch dominant frequency and Klingel's kinematic frequency."""
import math

import numpy as np
import pytest

from railhunt.dynamics.spectrum import dominant_frequency, klingel_frequency
from railhunt.errors import RailhuntInputError


def test_dominant_frequency_of_a_sum_of_sines():
    # 3.1 Hz (amplitude 1) + 7.3 Hz (0.3) + white noise σ = 0.1, 16 s at 200 Hz; default
    # nperseg = n/4 = 800 → bin 0.25 Hz. Parabolic interpolation of the log PSD of a Hann-windowed
    # sine is biased by ≤ 0.016 bin (measured over a sweep of peak positions); the noise adds far
    # less at this SNR, so the tolerance is 0.05 bin = 0.0125 Hz.
    rng = np.random.default_rng(1)
    fs, dur = 200.0, 16.0
    t = np.arange(int(fs * dur)) / fs
    y = np.sin(2 * np.pi * 3.1 * t + 0.4) + 0.3 * np.sin(2 * np.pi * 7.3 * t) \
        + 0.1 * rng.standard_normal(t.size)
    res = dominant_frequency(t, y)
    assert res.status == "ok", res.message
    assert res.resolution_hz == pytest.approx(0.25)
    assert res.frequency_hz == pytest.approx(3.1, abs=0.05 * res.resolution_hz)
    # the weaker line, found in a band that excludes the stronger
    res2 = dominant_frequency(t, y, min_frequency_hz=5.0)
    assert res2.frequency_hz == pytest.approx(7.3, abs=0.05 * res2.resolution_hz)
    assert float(res) == res.frequency_hz
    assert res.to_xarray()["psd"].size == res.psd.size


def test_flat_signal_and_bad_input():
    t = np.arange(100) * 0.01
    assert dominant_frequency(t, np.ones_like(t)).status == "flat"
    with pytest.raises(RailhuntInputError, match="uniformly"):
        dominant_frequency(np.sort(np.random.default_rng(0).random(100)), np.ones(100))


def test_klingel_frequency():
    # Klingel (1883): f = V/(2π) sqrt(λ/(r0 b0)); wavelength L = 2π sqrt(r0 b0/λ)
    # r0 = 0.46 m, b0 = 0.75 m, λ = 0.2: L = 2π sqrt(1.725) = 8.2523 m, so f = V / L
    L = 2 * math.pi * math.sqrt(0.46 * 0.75 / 0.2)
    assert L == pytest.approx(8.2523, abs=1e-4)
    np.testing.assert_allclose(klingel_frequency(np.array([10.0, 30.0]), 0.2, 0.46, 0.75),
                               np.array([10.0, 30.0]) / L, rtol=1e-12)


def test_plot():
    t = np.arange(1000) * 0.01
    assert dominant_frequency(t, np.sin(2 * np.pi * 2.0 * t)).plot().axes


@pytest.mark.parametrize("n, nperseg", [(1000, 250), (1001, 250), (999, 251), (64, 64), (100, 17)])
def test_welch_psd_equals_scipy_welch(n, nperseg):
    """The numpy Welch estimate behind dominant_frequency gives scipy.signal.welch's numbers
    (its defaults: periodic Hann, half overlap, constant detrend, one-sided density)."""
    import scipy.signal

    from railhunt.dynamics.spectrum import welch_psd

    y = np.random.default_rng(n).standard_normal(n) + 3.0
    f, p = welch_psd(y, 200.0, nperseg)
    f_ref, p_ref = scipy.signal.welch(y, fs=200.0, nperseg=nperseg)
    np.testing.assert_array_equal(f, f_ref)
    np.testing.assert_allclose(p, p_ref, rtol=1e-12, atol=1e-14 * p_ref.max())
