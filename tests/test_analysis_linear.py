"""railhunt.dynamics.linear on the linear single wheelset (Wickens 1965).

Equations (Wickens 1965; Garg & Dukkipati, "Dynamics of Railway Vehicle Systems", 1984, ch. 6;
Wickens, "Fundamentals of Rail Vehicle Dynamics", 2003, ch. 2), linear creep, no spin creep, no
gravitational stiffness, wheelset on lateral (k_y) and yaw (k_ψ) springs to a frame moving at V:

    m y'' + (2 f22/V) y' − 2 f22 ψ + k_y y = 0
    I ψ'' + (2 f11 b0²/V) ψ' + (2 f11 b0 λ/r0) y + k_ψ ψ = 0

With a = 2 f22, c = 2 f11 b0², e = a·2 f11 b0 λ/r0 = a c λ/(r0 b0), the characteristic polynomial is
    m I s⁴ + (P/V) s³ + (m k_ψ + I k_y + a c/V²) s² + (Q/V) s + (k_y k_ψ + e),
    P = m c + I a,  Q = a k_ψ + c k_y.
The Routh–Hurwitz boundary a3 a2 a1 = a4 a1² + a0 a3² is linear in 1/V² and simplifies (derived here)
to the closed forms

    V_crit² = (r0 b0/λ) · P Q / (P² − (r0 b0/λ)(m k_ψ − I k_y)²),   ω_crit² = a1/a3 = Q/P,

and the mode at s = iω follows from the lateral equation: ψ/y = (k_y − m ω² + i a ω/V)/a.
For f11 = f22 → ∞ this tends to Wickens' critical speed
    V_W² = (r0 b0/λ) · (k_ψ + b0² k_y)/(I + m b0²),
and without springs the oscillatory pair tends to Klingel's kinematic frequency
    ω_K = V sqrt(λ/(r0 b0))   (Klingel 1883).
"""
import math

import numpy as np
import pytest

from railhunt.dynamics.linear import eigen_analysis, jacobian, linear_critical_speed
from railhunt.dynamics.spectrum import klingel_frequency
from railhunt.dynamics.systems import lorenz_rhs, wheelset_matrix, wheelset_rhs

# realistic numbers: wheelset of the Y25 wagon (model-notes Table 1: m = 1380 kg, Izz = 906 kg m²),
# r0 = 0.46 m, b0 = 0.75 m, λ = 0.2, f11 = f22 = 1e7 N
WS = dict(mass=1380.0, yaw_inertia=906.0, r0=0.46, b0=0.75, conicity=0.2, f11=1.0e7, f22=1.0e7)
# springs: the Y25 primary slip stiffnesses (model-notes Table 3), two axle boxes, a_f = 1.0 m:
# k_y = 2·4.3e5 N/m, k_ψ = 2·8.9e5·1.0² N m/rad
K_Y, K_PSI = 8.6e5, 1.78e6
NAMES = ["y", "psi", "y_dot", "psi_dot"]


def _closed_form(p, k_y, k_psi):
    m, i, r0, b0, lam = p["mass"], p["yaw_inertia"], p["r0"], p["b0"], p["conicity"]
    a, c = 2 * p["f22"], 2 * p["f11"] * b0**2
    big_p, big_q = m * c + i * a, a * k_psi + c * k_y
    g = r0 * b0 / lam
    v2 = g * big_p * big_q / (big_p**2 - g * (m * k_psi - i * k_y) ** 2)
    return math.sqrt(v2), math.sqrt(big_q / big_p), a


def test_jacobian_of_linear_and_lorenz_systems():
    j = jacobian(wheelset_rhs, np.zeros(4), (30.0, WS))
    np.testing.assert_allclose(j, wheelset_matrix(30.0, **WS), rtol=1e-9, atol=1e-9)
    # Lorenz Jacobian, analytic: [[−σ, σ, 0], [ρ − z, −1, −x], [y, x, −β]]
    x = np.array([1.3, -2.1, 20.5])
    sigma, rho, beta = 10.0, 28.0, 8.0 / 3.0
    exact = np.array([[-sigma, sigma, 0.0], [rho - x[2], -1.0, -x[0]], [x[1], x[0], -beta]])
    # central differences of a quadratic field are exact up to round-off ~ ε_mach·|f|/h ≈ 1e-9
    for f in (lorenz_rhs, lorenz_rhs.py_func):
        np.testing.assert_allclose(jacobian(f, x, (sigma, rho, beta)), exact, atol=1e-7)


def test_eigen_analysis_of_a_damped_oscillator():
    # x'' + 2ζω x' + ω² x = 0: λ = −ζω ± iω sqrt(1 − ζ²) (textbook closed form)
    w, z = 2 * math.pi * 3.0, 0.05
    ea = eigen_analysis([[0.0, 1.0], [-(w**2), -2 * z * w]], ["q", "q_dot"])
    np.testing.assert_allclose(ea.damping_ratio, [z, z], rtol=1e-12)
    np.testing.assert_allclose(ea.frequency_hz, 3.0 * math.sqrt(1 - z**2), rtol=1e-12)
    np.testing.assert_allclose(ea.participation.sum(axis=0), 1.0)
    # decoupled states: each mode belongs wholly to one state
    ea2 = eigen_analysis(np.diag([-1.0, -3.0]), ["a", "b"])
    assert ea2.dominant_state == ["a", "b"]
    np.testing.assert_allclose(ea2.participation, np.eye(2), atol=1e-15)
    ds = ea.to_xarray()
    assert ds["frequency"].attrs["units"] == "Hz"


def test_kinematic_mode_tends_to_klingel_frequency():
    v = 30.0
    fk = klingel_frequency(v, WS["conicity"], WS["r0"], WS["b0"])
    errs = []
    for scale in (1.0, 10.0, 1000.0):
        p = dict(WS, f11=WS["f11"] * scale, f22=WS["f22"] * scale)
        ea = eigen_analysis(wheelset_matrix(v, **p), NAMES)
        osc = ea.eigenvalues.imag > 0
        errs.append(abs(ea.frequency_hz[osc][0] - fk) / fk)
    # realistic creep: inertia lowers the frequency by 0.5 % (measured 0.52 %); the inertia
    # correction falls as 1/f² (×10 creep → ×1/100 error), and the creep-free limit is Klingel's
    assert errs[0] < 0.01
    assert errs[1] < 0.02 * errs[0]
    assert errs[2] < 1e-7


def test_wickens_critical_speed_frequency_and_mode():
    p = dict(WS, k_y=K_Y, k_psi=K_PSI)
    res = linear_critical_speed(lambda v: wheelset_matrix(v, **p), 5.0, 150.0,
                                state_names=NAMES, xtol=1e-8)
    assert res.status == "ok", res.message
    v_exact, w_exact, a = _closed_form(WS, K_Y, K_PSI)
    assert res.critical_speed == pytest.approx(v_exact, abs=1e-6)   # brentq xtol, measured 48.283 m/s
    assert res.frequency_hz == pytest.approx(w_exact / (2 * math.pi), rel=1e-7)   # 5.838 Hz
    assert abs(res.critical_eigenvalue.real) < 1e-6
    ratio = (K_Y - WS["mass"] * w_exact**2 + 1j * a * w_exact / v_exact) / a
    np.testing.assert_allclose(res.mode[1] / res.mode[0], ratio, rtol=1e-6)
    assert res.dominant_state in ("y", "psi")
    # below the critical speed stable, above unstable (the least-damped eigenvalue crosses once)
    assert res.max_real[res.speeds < v_exact].max() < 0 < res.max_real[res.speeds > v_exact].min()
    ds = res.to_xarray()
    assert ds.attrs["critical_speed_m_s"] == res.critical_speed


def test_wickens_large_creep_limit():
    scale = 1000.0
    p = dict(WS, f11=WS["f11"] * scale, f22=WS["f22"] * scale, k_y=K_Y, k_psi=K_PSI)
    res = linear_critical_speed(lambda v: wheelset_matrix(v, **p), 5.0, 150.0, xtol=1e-8)
    m, i, r0, b0, lam = WS["mass"], WS["yaw_inertia"], WS["r0"], WS["b0"], WS["conicity"]
    v_w = math.sqrt(r0 * b0 / lam * (K_PSI + b0**2 * K_Y) / (i + m * b0**2))  # 48.180 m/s
    # the finite-creep correction is O(1/f²) (≈ 0.2 % at f = 1e7, so ~2e-9 at 1e10)
    assert res.critical_speed == pytest.approx(v_w, rel=1e-6)
    v_real, _, _ = _closed_form(WS, K_Y, K_PSI)
    assert abs(v_real - v_w) / v_w < 0.005


def test_status_when_no_crossing():
    p = dict(WS, k_y=K_Y, k_psi=K_PSI)
    stable = linear_critical_speed(lambda v: wheelset_matrix(v, **p), 5.0, 40.0)
    assert stable.status == "stable" and math.isnan(stable.critical_speed)
    # the free wheelset (no springs) is unstable at every speed (Wickens 1965)
    free = linear_critical_speed(lambda v: wheelset_matrix(v, **WS), 5.0, 40.0)
    assert free.status == "unstable"


def test_plots():
    p = dict(WS, k_y=K_Y, k_psi=K_PSI)
    res = linear_critical_speed(lambda v: wheelset_matrix(v, **p), 5.0, 150.0, n_grid=11)
    assert res.plot().axes
    assert res.analysis.plot().axes
