"""Running-safety quantities (railhunt.studies.safety) against closed forms and the standards' numbers."""
import math

import numpy as np
import pytest

from railhunt.studies import safety
import synthetic


def test_nadal_limit_closed_forms():
    # EN 14363's derailment limit 1.2 is Nadal's formula at a 70° flange with μ = 0.36
    assert safety.nadal_limit(math.radians(70.0), 0.36) == pytest.approx(1.2003, abs=1e-4)
    assert safety.NADAL_MU == 0.36
    # μ = 0: the flange slope itself; γ = 45°: (1 − μ)/(1 + μ); in general tan(γ − arctan μ)
    assert safety.nadal_limit(math.radians(60.0), 0.0) == pytest.approx(math.tan(math.radians(60.0)))
    assert safety.nadal_limit(math.radians(45.0), 0.3) == pytest.approx(0.7 / 1.3)
    g = np.radians([55.0, 65.0, 75.0])
    np.testing.assert_allclose(safety.nadal_limit(g, 0.25), np.tan(g - math.atan(0.25)))


def test_prudhomme_limit_numbers():
    # UIC 518 / EN 14363: α(10 + P0/3) kN with P0 = 2 Q0 the static axle load
    assert safety.prudhomme_limit(112.5e3, 1.0) == pytest.approx(85e3)            # 225 kN axle: 85 kN
    assert safety.prudhomme_limit(112.5e3) == pytest.approx(0.85 * 85e3)          # freight: 72.25 kN
    assert safety.PRUDHOMME_ALPHA["freight"] == 0.85 and safety.PRUDHOMME_ALPHA["passenger"] == 1.0
    # the empty Y25 wagon: Q0 = 25.63 kN → 0.85 (10 + 17.09) = 23.02 kN
    assert safety.prudhomme_limit(25.63e3) == pytest.approx(23.02e3, rel=1e-3)


def test_y_over_q_sign_and_axle_sums():
    # wheelset 1 pressed to the left rail: the rail pushes the left wheel right (Y < 0), Y/Q > 0
    Y = np.array([[-10e3, 2e3, 0, 0, 0, 0, 3e3, 12e3]])
    Q = np.array([[20e3, 25e3, 25e3, 25e3, 25e3, 0.0, 25e3, 24e3]])
    yq = safety.guiding_y_over_q(Y, Q)
    np.testing.assert_allclose(yq[0, [0, 1, 6, 7]], [0.5, 0.08, -0.12, 0.5])
    assert np.isnan(yq[0, 5])                   # an unloaded wheel has no quotient
    np.testing.assert_allclose(safety.axle_sum(Y), [[-8e3, 0.0, 0.0, 15e3]])


def test_sliding_mean_over_distance():
    t = np.linspace(0.0, 4.0, 4001)
    V = 20.0
    # a constant and a signal linear in distance are unchanged (away from the ends)
    np.testing.assert_allclose(safety.sliding_mean_over_distance(t, V, np.full(t.size, 3.0)), 3.0)
    lin = safety.sliding_mean_over_distance(t, V, 5.0 * t)
    inner = (t > 0.1) & (t < 3.9)
    np.testing.assert_allclose(lin[inner], 5.0 * t[inner], atol=1e-9)
    # a wave of wavelength λ along the track, mean over ℓ: amplitude × sin(πℓ/λ)/(πℓ/λ)
    lam = 8.0
    s = V * t
    out = safety.sliding_mean_over_distance(t, V, np.sin(2 * np.pi * s / lam), length=2.0)
    x = np.pi * 2.0 / lam
    # the trapezoidal integral of the sampled wave errs by (k ds)²/12 = 2.1e-5 (ds = 0.02 m, k = 2π/λ)
    trap = (2 * np.pi * (V * (t[1] - t[0])) / lam) ** 2 / 12
    np.testing.assert_allclose(out[inner], np.sin(x) / x * np.sin(2 * np.pi * s[inner] / lam), atol=1.5 * trap)
    # the window is a distance: at double the speed (the same wave along the track, passed twice as
    # fast) it spans half the time and damps the wave by the same factor
    fast = safety.sliding_mean_over_distance(t, 2 * V, np.sin(2 * np.pi * 2 * s / lam), length=2.0)
    inner = (t > 0.1) & (t < 3.9)
    np.testing.assert_allclose(fast[inner], np.sin(x) / x * np.sin(2 * np.pi * 2 * s[inner] / lam), atol=1.5 * 4 * trap)
    # several columns at once
    two = safety.sliding_mean_over_distance(t, V, np.column_stack([5.0 * t, np.full(t.size, 3.0)]))
    np.testing.assert_allclose(two[inner, 0], 5.0 * t[inner], atol=1e-9)


def test_lateral_acceleration_of_a_sine():
    t = np.arange(0.0, 2.0, 5e-3)
    w = 2 * np.pi * 3.0
    a = safety.lateral_acceleration(t, 0.004 * w * np.cos(w * t))
    # central differences: relative error (w h)²/6 = 0.15 %
    np.testing.assert_allclose(a[1:-1], -0.004 * w**2 * np.sin(w * t[1:-1]), atol=0.002 * 0.004 * w**2)


def test_run_safety_and_netcdf_attributes():
    t = np.arange(0.0, 6.0, 5e-3)
    w = 2 * np.pi * 2.5
    yb = 0.004 * np.sin(w * t)
    Y = np.zeros((t.size, 8))
    Y[:, 0] = -12e3 * np.clip(np.sin(w * t), 0, None)       # wheelset 1 left flange contact
    Y[:, 1] = 1e3
    run = synthetic.run(t, lateral={"bogie1": (yb, 0.004 * w * np.cos(w * t)),
                                    "bogie2": (yb, 0.004 * w * np.cos(w * t))},
                        lateral_force=Y, vertical_force=24e3)
    sf = run.safety(None)
    assert sf["y_over_q_max"] == pytest.approx(0.5, rel=1e-4)
    assert sf["nadal_limit"] == pytest.approx(safety.nadal_limit(math.radians(70.0)))
    assert sf["prudhomme_limit_N"] == pytest.approx(0.85 * (10e3 + 16e3))
    assert sf["bogie_lateral_acceleration_max_m_s2"] == pytest.approx(0.004 * w**2, rel=3e-3)
    # the carbody follows the pivots: the mean of the bogies' lateral motion
    assert sf["carbody_lateral_acceleration_max_m_s2"] == pytest.approx(0.004 * w**2, rel=3e-3)
    assert sf["track_shifting_force_2m_max_N"] < 12e3
    ds = run.to_xarray()
    assert "positive towards the left rail" in ds["lateral_force"].attrs["sign_convention"]
    assert "upwards" in ds["vertical_force"].attrs["sign_convention"]
    for name in ("y_over_q", "y_over_q_2m", "track_shifting_force_2m", "bogie_lateral_acceleration",
                 "carbody_lateral_acceleration"):
        assert "sign_convention" in ds[name].attrs and ds[name].attrs["units"], name
    assert ds["y_over_q"].attrs["nadal_mu"] == 0.36
    assert ds["track_shifting_force_2m"].attrs["prudhomme_alpha"] == 0.85
