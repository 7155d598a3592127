"""Tests of the wagon studies (railhunt.studies.studies): frequency versus speed, the bifurcation
diagram on and off the limit cycle, and the impact-stiffness study (seed §4.3–4.4)."""
from __future__ import annotations

import math

import matplotlib
import numpy as np
import pytest
import xarray as xr

from railhunt.studies import studies as S
from railhunt.studies.hunting import LimitCycleResult
from railhunt.studies.simulate import BODIES, simulate
from railhunt.vehicle import layout as L
from railhunt.vehicle.parameters import load_parameters
from railhunt.vehicle.wagon import WagonModel


@pytest.fixture(scope="module")
def model():
    return WagonModel()


def _fake_sweep(speeds, freq, osc_m):
    """A LimitCycleResult with given frequencies [Hz] and equal wheelset oscillations [m]."""
    n = len(speeds)
    osc = np.repeat(np.asarray(osc_m, dtype=float)[:, None], len(BODIES), axis=1)
    ds = xr.Dataset({"amplitude": (("speed", "body"), osc), "oscillation": (("speed", "body"), osc),
                     "frequency_hz": ("speed", np.asarray(freq, dtype=float)),
                     "maxima": (("speed", "k"), np.full((n, 3), np.nan)),
                     "status": ("speed", ["ok"] * n)},
                    coords={"speed": np.asarray(speeds, dtype=float), "body": list(BODIES)})
    return LimitCycleResult(ds)


def test_klingel_curves_equal_closed_form(model):
    # Klingel (1883): f = V/(2π)·sqrt(λ/(r0·b0)); λ = EN 15302 equivalent conicity of the model's
    # table (ContactTable.conicity, amplitude in mm); r0 = 0.46 m, b0 = 0.75 m (seed Table 2).
    # Same formula evaluated independently: agreement to round-off (rtol 1e-12).
    v = np.array([15.0, 20.0, 25.0, 30.0])
    osc = np.array([1e-4, 2e-3, 4e-3, 6e-3])          # the first speed does not hunt (< 1 mm)
    res = S.frequency_versus_speed(_fake_sweep(v, [np.nan, 2.0, 2.5, 3.0], osc), model=model)
    r0, b0 = 0.46, 0.75
    lam_ref = model.table.conicity([3.0])[0][0]
    np.testing.assert_allclose(res.klingel_reference_hz, v / (2 * math.pi) * np.sqrt(lam_ref / (r0 * b0)),
                               rtol=1e-12)
    lam = model.table.conicity(1e3 * osc[1:])[0]
    np.testing.assert_allclose(res.conicity[1:], lam, rtol=1e-12)
    np.testing.assert_allclose(res.klingel_hz[1:], v[1:] / (2 * math.pi) * np.sqrt(lam / (r0 * b0)), rtol=1e-12)
    assert math.isnan(res.klingel_hz[0]) and math.isnan(res.conicity[0])     # stationary: no amplitude
    # Klingel is proportional to V at a fixed conicity
    np.testing.assert_allclose(res.klingel_reference_hz / v, res.klingel_reference_hz[0] / v[0], rtol=1e-12)


def test_frequency_result_structure(model):
    v = np.array([20.0, 25.0])
    res = S.frequency_versus_speed(_fake_sweep(v, [2.2, 2.6], [3e-3, 4e-3]), model=model)
    assert res.status == "ok" and res.message.startswith("ok")
    ds = res.to_xarray()
    for name, unit in (("frequency_hz", "Hz"), ("klingel_hz", "Hz"), ("klingel_reference_hz", "Hz"),
                       ("wheelset_amplitude", "mm"), ("conicity", "1")):
        assert ds[name].dims == ("speed",) and ds[name].attrs["units"] == unit
    np.testing.assert_array_equal(ds["frequency_hz"].values, [2.2, 2.6])
    np.testing.assert_allclose(ds["wheelset_amplitude"].values, [3.0, 4.0])
    assert ds.attrs["reference_amplitude_mm"] == 3.0
    fig = res.plot()
    assert isinstance(fig, matplotlib.figure.Figure)
    assert len(fig.axes[0].lines) == 3
    none = S.frequency_versus_speed(_fake_sweep(v, [np.nan, np.nan], [0.0, 0.0]), model=model)
    assert none.status == "no-hunting"


def test_bifurcation_two_speeds_has_both_branches():
    res = S.bifurcation_diagram([15.0, 26.0], scheduler="serial", duration=6.0, on_cycle_speed=30.0)
    assert res.status == "ok"
    for branch in ("off", "on"):
        m = res.maxima(branch)
        assert m.shape[0] == 2 and np.all(np.isfinite(m[:, 0]))
    ds = res.to_xarray()
    assert list(ds["branch"].values) == ["off", "on"]
    assert ds["maxima"].dims == ("branch", "speed", "k")
    assert ds["coexisting"].dims == ("speed",)
    lo, hi = res.coexistence_range()
    assert (math.isnan(lo) and math.isnan(hi)) or lo <= hi
    # the on-branch starts on the 30 m/s limit cycle: at 26 m/s (above the upper saddle node) it
    # hunts with a wheelset amplitude of several mm (seed Fig. 11: large cycle above 24 m/s)
    assert res.on.wheelset_oscillation()[1] > 2e-3
    d = res.diagram()
    assert d.maxima.shape[:2] == (2, 2) and d.starts == ["off the cycle", "on the cycle"]
    assert isinstance(res.plot(), matplotlib.figure.Figure)


@pytest.fixture(scope="module")
def rigid_params():
    return load_parameters().replace(**{"contact.formulation": "rigid"})


@pytest.fixture(scope="module")
def engaged_states(rigid_params):
    # States with every lateral primary stop engaged 0.5 mm deep, by construction: the settled
    # wagon with its wheelsets moved 2 or 3 mm to one side (on the tread, below flange contact)
    # and both bogie frames moved 10.5 mm further (the 10 mm play, seed §2.2), to either side.
    # Built, not picked from a run: the stops engage on the elastic flange cycles (28-50 m/s),
    # but which samples of such a run are engaged, and how deep, changes with rounding.
    m = WagonModel(rigid_params)
    c = rigid_params.primary.lateral.clearance
    out = []
    for y_w in (2e-3, 3e-3):
        for sign in (1.0, -1.0):
            x = m.place_wheelsets(m.static_equilibrium(33.0), sign * y_w)
            for b in range(2):
                x[L.bogie(b, 0)] = sign * (y_w + c + 0.5e-3)
            out.append(x)
    states = np.array(out)
    assert np.all(np.abs(states[:, [L.bogie(b, 0) for b in range(2)]] - states[:, [L.ws(0, 1)]]) > c)
    return states


def test_step_limit_decreases_with_kclear(engaged_states, rigid_params):
    # Physics: with a stop engaged, K_clear adds stiffness between frame and axle box; at 1e9 N/m
    # the stop mode alone has |λ| ~ sqrt(4·1e9 N/m / ~1.5e3 kg) ~ 1.6e3 1/s, above the stiffest
    # mechanical mode without it (here the wheelsets' spin-creep mode, ~6e2 1/s on the tread), so
    # the spectral radius grows and the RK4 limit 2.785/|λ| falls. The same states for every
    # K_clear isolate the stop's effect.
    # On the rigid formulation's Jacobian: with the elastic contact, the Hertz stiffness at flange
    # loads (|λ| ≈ 1.6e3 1/s) is as stiff as the 1e9 stop and hides it.
    out = []
    for kc in (1e7, 1e8, 1e9):
        m = WagonModel(rigid_params.replace(**{"primary.impact_stiffness": kc}))
        out.append(S.rk4_step_limit(m, engaged_states, 33.0))
    dt = np.array([o[0] for o in out])
    rho_mech = np.array([o[2] for o in out])
    assert np.all(np.diff(rho_mech) >= -1e-9 * rho_mech[:-1])          # never less stiff
    assert np.all(np.diff(dt) <= 1e-9 * dt[:-1])                        # never a larger step
    # 1e9: the stop mode dominates, at the size of the estimate above (1.6e3 1/s, a lumped mass)
    assert rho_mech[2] > 0.8 * math.sqrt(4 * 1e9 / 1.5e3) and rho_mech[2] > 1.3 * rho_mech[0]
    assert dt[2] < dt[0]
    # the wagon is mirror-symmetric: a state and its mirror image are equally stiff
    m = WagonModel(rigid_params.replace(**{"primary.impact_stiffness": 1e9}))
    mirrored = [S.rk4_step_limit(m, engaged_states[k], 33.0)[2] for k in range(4)]
    assert mirrored[0] == pytest.approx(mirrored[1], rel=1e-6) and mirrored[2] == pytest.approx(mirrored[3], rel=1e-6)


def test_impact_stiffness_study_short_run():
    # the critical speed is asked for from 10 m/s, where no limit cycle lives: the ramp fails, and
    # the message must say so per K_clear rather than quote a range without it
    res = S.impact_stiffness_study((1e7, 1e9), speed=25.0, duration=6.0, critical=True, start_speed=10.0,
                                   ramp_rate=1.0, scheduler="serial", n_probe=4)
    assert res.status == "ok"
    assert list(res.dataset["critical_status"].values) == ["failed", "failed"]
    for k in ("1e+07", "1e+09"):
        assert f"K_clear {k} N/m: no critical speed, failed: no limit cycle to start from" in res.message
    ds = res.to_xarray()
    assert list(ds["kclear"].values) == [1e7, 1e9]
    lim = ds["step_limit_engaged"].values
    assert np.all(ds["engaged"].values == 1)
    # with the elastic contact (the default) the step limit on these states is the contact's (its
    # Hertz stiffness at flange loads), not the stop's: the K_clear ordering is tested on the rigid
    # formulation's Jacobian (test_step_limit_decreases_with_kclear)
    assert np.all(np.isfinite(lim)) and np.all(lim > 0)
    if not np.any(ds["engaged_at_speed"].values):      # issue 8: say plainly that none engages, and why
        assert "no clearance stop engages at 25 m/s (" in res.message
        assert "does not hunt" in res.message or "inside the 10 mm play" in res.message
    assert np.all(ds["dt"].values <= 0.5 * ds["step_limit_rk4"].values + 1e-15)
    assert ds["primary_force"].dims == ("kclear", "loop_t", "primary_element")
    assert np.all(np.isfinite(ds["amplitude"].values))
    assert np.all(np.isnan(ds["critical_speed"].values))
    for kind in ("loops", "lateral", "amplitudes", "step"):
        assert isinstance(res.plot(kind), matplotlib.figure.Figure)


@pytest.mark.slow
def test_kclear_hardly_changes_critical_speed():
    # seed §4.4, Fig. 21: the nonlinear critical speed is about the same for K_clear 1e7 … 1e9 N/m.
    # Tolerance: twice the bisection tolerance (0.25 m/s) plus the refinement resolution.
    res = S.impact_stiffness_study((1e7, 1e9), duration=15.0, ramp_rate=0.05, refine_tol=0.25,
                                   refine_duration=20.0, scheduler="serial", n_probe=4)
    vc = res.critical_speeds()
    unc = res.dataset["critical_speed_uncertainty"].values
    assert np.all(np.isfinite(vc))
    assert abs(vc[1] - vc[0]) <= 0.5 + unc.max()


def test_sensitivity_varies_only_the_formulation_s_own_assumptions():
    # contact.rigid_spreading_load shapes only the rigid table, contact.normal_damping only the
    # elastic contact: each formulation's study varies its own and never the other's
    from railhunt.studies.sensitivity import variants

    for form, own, other in (("elastic", "contact.normal_damping", "contact.rigid_spreading_load"),
                             ("rigid", "contact.rigid_spreading_load", "contact.normal_damping")):
        keys = {key for _, key, _, _ in variants(load_parameters().replace(**{"contact.formulation": form}))}
        assert own in keys and other not in keys
