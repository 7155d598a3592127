"""The Y25's studies of seed §4.3–4.4 on the chain of every vehicle: the hunting frequency beside
Klingel's (railhunt.studies.perturbed_sweep), the bifurcation diagram on and off the limit cycle
(railhunt.studies.vehicle_bifurcation), the step limit and the impact-stiffness study
(railhunt.studies.step, railhunt.studies.vehicle_kclear) and the assumptions of the sensitivity
study (railhunt.studies.vehicle_sensitivity)."""
from __future__ import annotations

import math
from dataclasses import replace

import matplotlib
import numpy as np
import pytest

from railhunt.studies import perturbed_sweep as PS
from railhunt.vehicle import layout as L
from railhunt.vehicle.layout import BODIES
from railhunt.vehicle.parameters import load_parameters
from railhunt.vehicle.wagon import WagonModel


@pytest.fixture(scope="module")
def model():
    return WagonModel()


def _fake_sweep(speeds, freq, osc_m):
    """A PerturbedSweep of the Y25's bodies with given frequencies [Hz] and equal oscillations [m]."""
    n = len(speeds)
    osc = np.repeat(np.asarray(osc_m, dtype=float)[:, None], len(BODIES), axis=1)
    return PS.PerturbedSweep("Y25", np.asarray(speeds, dtype=float), tuple(BODIES), tuple(BODIES[:4]),
                             ("bogie1", "bogie2"), "bogie2", osc, 0 * osc, np.asarray(freq, dtype=float), {},
                             ["ok"] * n, [""] * n, np.full(n, 5e-4), 25.0, 5e-3)


def test_klingel_curves_equal_closed_form(model):
    # Klingel (1883): f = V/(2π)·sqrt(λ/(r0·b0)); λ = EN 15302 equivalent conicity of the model's
    # table (ContactTable.conicity, amplitude in mm); r0 = 0.46 m, b0 = 0.75 m (seed Table 2; r0 is
    # the table's rolling radius at y = 0, 0.45991 m). Same formula evaluated independently:
    # agreement to round-off (rtol 1e-12).
    v = np.array([15.0, 20.0, 25.0, 30.0])
    osc = np.array([1e-4, 2e-3, 4e-3, 6e-3])          # the first speed does not hunt (< 1 mm)
    res = PS.frequency_versus_speed(_fake_sweep(v, [np.nan, 2.0, 2.5, 3.0], osc), model)
    r0, b0 = res.r0_m, res.b0_m
    assert r0 == pytest.approx(0.46, abs=1e-4) and b0 == 0.75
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
    res = PS.frequency_versus_speed(_fake_sweep(v, [2.2, 2.6], [3e-3, 4e-3]), model)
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
    # the measured curve names the body it is measured on (the sweep's frequency body)
    assert res.frequency_body == "bogie2"
    assert fig.axes[0].lines[0].get_label().startswith("bogie frame 2, Welch peak")
    other = PS.frequency_versus_speed(replace(_fake_sweep(v, [2.2, 2.6], [3e-3, 4e-3]), frequency_body="bogie1"), model)
    assert other.plot().axes[0].lines[0].get_label().startswith("bogie frame 1, Welch peak")
    none = PS.frequency_versus_speed(_fake_sweep(v, [np.nan, np.nan], [0.0, 0.0]), model)
    assert none.status == "no-hunting"


def test_bifurcation_two_speeds_has_both_branches(model):
    from railhunt.studies.vehicle_bifurcation import bifurcation_diagram

    res = bifurcation_diagram(model, [15.0, 26.0], duration=6.0, on_cycle_speed=30.0)
    assert res.status == "ok" and res.body == "bogie2"
    for branch in ("off", "on"):
        m = res.maxima(branch)
        assert m.shape[0] == 2 and np.all(np.isfinite(m[:, 0]))
    ds = res.to_xarray()
    assert ds["off_maxima"].dims == ds["on_maxima"].dims == ("speed", "peak")
    assert ds["on_oscillation"].attrs["units"] == "m"
    lo, hi = res.coexistence_range()
    assert (math.isnan(lo) and math.isnan(hi)) or lo <= hi
    # the on-branch starts on the 30 m/s limit cycle: at 26 m/s (above the upper saddle node) it
    # hunts with a wheelset amplitude of several mm (seed Fig. 11: large cycle above 24 m/s)
    assert res.on_oscillation[1] > 2e-3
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
    # K_clear isolate the stop's effect. The limit is the automatic step's (railhunt.studies.step:
    # the Jacobian of the WagonModel's own right-hand side, dry friction off as the split scheme
    # integrates it).
    # On the rigid formulation's Jacobian: with the elastic contact, the Hertz stiffness at flange
    # loads (|λ| ≈ 1.6e3 1/s) is as stiff as the 1e9 stop and hides it.
    from railhunt.studies import step as S

    states = {f"engaged {k}": x for k, x in enumerate(engaged_states)}
    out = []
    for kc in (1e7, 1e8, 1e9):
        m = WagonModel(rigid_params.replace(**{"primary.impact_stiffness": kc}))
        out.append(S.stable_limit(m, 33.0, states))
    dt = np.array([o[0] for o in out])
    rho = np.array([o[1] for o in out])
    assert np.all(np.diff(rho) >= -1e-9 * rho[:-1])          # never less stiff
    assert np.all(np.diff(dt) <= 1e-9 * dt[:-1])              # never a larger step
    # 1e9: the stop mode dominates, at the size of the estimate above (1.6e3 1/s, a lumped mass)
    assert rho[2] > 0.8 * math.sqrt(4 * 1e9 / 1.5e3) and rho[2] > 1.3 * rho[0]
    assert dt[2] < dt[0]
    # the wagon is mirror-symmetric: a state and its mirror image are equally stiff
    m = WagonModel(rigid_params.replace(**{"primary.impact_stiffness": 1e9}))
    mirrored = [S.spectral_radius(m, engaged_states[k], 33.0) for k in range(4)]
    assert mirrored[0] == pytest.approx(mirrored[1], rel=1e-6) and mirrored[2] == pytest.approx(mirrored[3], rel=1e-6)


def test_impact_stiffness_study_names_a_value_without_a_critical_speed(model, monkeypatch):
    """The study's range of critical speeds is not read as covering every K_clear: a value whose
    nonlinear critical speed is missing is named in the message, and the others' range is given.
    The search is stubbed (it is tested on the same function in test_vehicle_critical_speed); the
    eigenvalues and the run on the large cycle are the WagonModel's."""
    from railhunt.studies import vehicle_hunting as H
    from railhunt.studies import vehicle_kclear as KC

    calls = []

    def search(m, v_start, v_stop, **kw):
        calls.append(m)
        ok = len(calls) == 1
        return H.NonlinearCriticalSpeed(m.name, "ok" if ok else "failed", "ok: stub" if ok else
                                        "failed: no sustained cycle at 41.7 m/s", 17.2 if ok else math.nan,
                                        (17.1, 17.3) if ok else (math.nan, math.nan), [], [],
                                        uncertainty=0.1 if ok else math.nan)

    monkeypatch.setattr(H, "nonlinear_critical_speed", search)
    # one thread: the stub answers by the order of its calls
    res = KC.impact_stiffness_study(model, "primary.impact_stiffness", speed=25.0, factors=(1.0, 100.0),
                                    quick=True, duration=2.0, threads=1)
    assert res.values == [1e7, 1e9] and len(calls) == 2
    assert res.status == "warning" and res.statuses == ["ok", "failed"]
    assert "primary.impact_stiffness 1e+09 N/m: no nonlinear critical speed (failed: no sustained cycle" in res.message
    assert "nonlinear critical speed 17.20–17.20 m/s" in res.message
    assert all(np.isfinite(res.linear_speeds)) and all(h > 0 for h in res.steps)
    ds = res.to_xarray()
    assert list(ds["value"].values) == [1e7, 1e9] and ds["value"].attrs["units"] == "N/m"
    assert isinstance(res.plot(), matplotlib.figure.Figure)


def test_impact_stiffness_values_on_threads_equal_one_after_the_other(model, monkeypatch):
    """The values run side by side on two threads, each on a model of its own, and give what they
    give one after the other, bit for bit: eigenvalues, steps and the runs' amplitudes on the
    wagon's own kernel (the nonlinear search is stubbed, by the model's impact stiffness)."""
    from railhunt.studies import vehicle_hunting as H
    from railhunt.studies import vehicle_kclear as KC
    from railhunt.vehicle.parameters import describe

    def search(m, v_start, v_stop, **kw):
        k = {name: v for name, v, _, _ in describe(m.params)}["primary.impact_stiffness"]
        return H.NonlinearCriticalSpeed(m.name, "ok", "ok: stub", 17.0 + math.log10(k) / 10, (17.0, 17.5), [], [],
                                        uncertainty=0.1)

    monkeypatch.setattr(H, "nonlinear_critical_speed", search)
    kw = dict(speed=25.0, factors=(1.0, 100.0), quick=True, duration=2.0)
    one = KC.impact_stiffness_study(model, "primary.impact_stiffness", threads=1, **kw)
    two = KC.impact_stiffness_study(model, "primary.impact_stiffness", threads=2, **kw)
    assert one.values == two.values == [1e7, 1e9]
    for name in ("linear_speeds", "critical_speeds", "amplitudes", "steps", "statuses"):
        assert getattr(one, name) == getattr(two, name), name
    assert one.critical_speeds == [17.7, 17.9] and all(np.isfinite(one.amplitudes))


@pytest.mark.slow
def test_kclear_hardly_changes_critical_speed(model):
    # seed §4.4, Fig. 21: the nonlinear critical speed is about the same for K_clear 1e7 … 1e9 N/m.
    # Tolerance: twice the bisection tolerance (0.25 m/s) plus the uncertainties.
    from railhunt.studies import vehicle_kclear as KC

    res = KC.impact_stiffness_study(model, "primary.impact_stiffness", speed=25.0, factors=(1.0, 100.0),
                                    tol=0.25, duration=15.0)
    vc, unc = np.array(res.critical_speeds), np.array(res.uncertainties)
    assert np.all(np.isfinite(vc)), res.message
    assert abs(vc[1] - vc[0]) <= 0.5 + unc.max()


def test_sensitivity_varies_only_the_formulation_s_own_assumptions(model):
    # contact.rigid_spreading_load shapes only the rigid table, contact.normal_damping only the
    # elastic contact: each formulation's study varies its own and never the other's
    from railhunt.studies.vehicle_sensitivity import Y25_ASSUMPTIONS, assumptions, y25_assumptions

    for form, own, other in (("elastic", "contact.normal_damping", "contact.rigid_spreading_load"),
                             ("rigid", "contact.rigid_spreading_load", "contact.normal_damping")):
        keys = {key for key, _, _ in y25_assumptions(load_parameters().replace(**{"contact.formulation": form}))}
        assert own in keys and other not in keys
        assert keys == {k for k, *_ in Y25_ASSUMPTIONS} - {other}
    # the study of the Y25 model moves those of its own formulation, by the ranges of the list
    rows = {k: (lo, hi, unit) for k, lo, hi, unit in assumptions(model)}
    assert set(rows) == {k for k, *_ in Y25_ASSUMPTIONS} - {"contact.rigid_spreading_load"}
    d0 = load_parameters().contact.normal_damping
    assert rows["contact.normal_damping"][:2] == pytest.approx((0.3 * d0, 3.0 * d0))
    assert rows["contact.poisson_ratio"][:2] == (0.25, 0.30)


def test_a_run_whose_step_is_not_shown_is_classed_by_its_motion_not_as_stopped():
    """A "warning" run reached its end (its automatic step's accuracy not shown): it hunts like an
    "ok" one and is not listed as stopped; a derailed run is."""
    sw = _fake_sweep([30.0, 40.0, 50.0], [2.5, 3.0, np.nan], [6e-3, 6e-3, np.nan])
    sw.oscillation[:, 4] = [9e-3, 9e-3, np.nan]           # bogie1 carries the largest: primary hunting
    sw.status[:] = ["ok", "warning", "derailed"]
    assert sw.hunting_kind() == ["primary", "primary", "stopped"]
    assert list(sw.stopped()) == [50.0]
