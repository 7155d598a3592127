"""railhunt.studies.formulations: the rigid and the elastic contact on hunting cycles below the flange.

Issue 7: "The two formulations agree ... below flange contact, on the hunting frequency and
amplitude (5 %)". The default wagon has two kinds of cycle below flange contact
(docs/seed-comparison.md §1): a small one just above each formulation's linear critical speed
(0.2 mm) and, in a narrow speed window below the onset of the flange cycle, one of 2.5–4.4 mm.
On the small cycle the frequencies agree; the amplitudes agree within 5 % where both formulations
model the same physics (creep saturation out of the way), and differ by 14 % at μ = 0.3 because
the elastic wheel's two tread points roll at different radii and saturate each other, which one
blended point cannot do. The quasi-static checks below find both from the kernel's own
right-hand side, and the defect that made it 24 % (the loaded rigid table's gravitational force
pointed outward at the centre of the tread jump).
"""
import math

import matplotlib
import numpy as np
import pytest

from railhunt.studies.formulations import (FLANGE_ANGLE, FORMULATIONS, compare_formulations, flange_contact_onset,
                                           hunting_frequency, quasi_static_contact)
from railhunt.vehicle.parameters import load_parameters
from railhunt.vehicle import kernel as K
from railhunt.vehicle import wheel_contact as W
from railhunt.vehicle.wagon import WagonModel


@pytest.fixture(scope="module")
def models():
    return {f: WagonModel(formulation=f) for f in ("rigid", "elastic")}


@pytest.fixture(scope="module")
def micro(models):
    # 42 m/s, both above their linear critical speed, from a 0.1 mm perturbation: each settles on
    # a cycle of ~0.2 mm within 20 s (measured: rigid 0.210 mm, elastic 0.181 mm)
    return compare_formulations(42.0, perturb_y=1e-4, duration=40.0, last=10.0, models=models)


def test_flange_contact_onset_is_the_flange_root(models):
    # The raw S1002/UIC60 1:40 table's contact angle jumps from the tread (0.126 rad at 4.80 mm)
    # to the flange root (0.295 rad at 4.90 mm); the root point comes within its static Hertz
    # approach (~60 µm) of the rail a few tenths of a millimetre before: the onset lies in
    # (4.0, 4.85) mm, the same for both formulations (one set of point slots) and both wheels.
    t = models["elastic"].table
    y, a = np.asarray(t.y), np.asarray(t["contact_angle_left"])
    assert a[np.argmin(np.abs(y - 4.8))] < FLANGE_ANGLE < a[np.argmin(np.abs(y - 4.9))]
    onset = {f: flange_contact_onset(m) for f, m in models.items()}
    assert onset["rigid"] == onset["elastic"]
    assert 4.0e-3 < onset["elastic"] < 4.85e-3
    # the rigid formulation's loaded table: still a tread angle 0.1 mm below the onset
    m = models["rigid"]
    yk = m.assembly.rw[0, K.RW_Y0] + m.table_step(0) * np.arange(m.tab.shape[0])
    k = np.argmin(np.abs(yk - (onset["rigid"] - 1e-4)))
    assert m.tab[k, W.T_SIDE + W.T_ANGLE] < 0.13


def test_hunting_frequency_of_a_sine():
    # closed form: 50 periods of 3.7 Hz sampled at 1 kHz, with an offset
    t = np.arange(0.0, 50 / 3.7, 1e-3)
    assert hunting_frequency(t, 2e-4 * np.sin(2 * np.pi * 3.7 * t + 0.3) + 1e-3) == pytest.approx(3.7, rel=1e-4)
    assert math.isnan(hunting_frequency(t[:100], np.sin(2 * np.pi * 3.7 * t[:100])))


def test_small_cycle_below_the_flange_same_frequency(micro):
    r = micro
    assert r.status == "ok", r.message
    assert r.below_flange, r.message
    ds = r.dataset
    assert np.all(ds["max_abs_wheelset_y"].values < 0.5e-3)       # on the tread, far below 4.5 mm
    assert r.relative_difference("frequency_hz") < 0.05, r.message


def _with_mu(mu):
    p = load_parameters().replace(**{"contact.friction_coefficient": mu})
    return {f: WagonModel(p, formulation=f) for f in FORMULATIONS}


# Wheelsets displaced by the small cycle's amplitudes (0.2 mm), on the nearly conformal tread whose
# contact-point jump (raw table: near ±0.25 mm) both formulations spread by the static load.
QS_Y = np.array([0.05, 0.1, 0.15, 0.2, 0.25, 0.3]) * 1e-3


@pytest.fixture(scope="module")
def quasi(models):
    out = {("default", f): quasi_static_contact(m, QS_Y) for f, m in models.items()}
    for mu in (3.0, 30.0):
        for f, m in _with_mu(mu).items():
            out[(mu, f)] = quasi_static_contact(m, QS_Y)
    nocreep = {f: WagonModel(load_parameters(), formulation=f, creep=False) for f in FORMULATIONS}
    for f, m in nocreep.items():
        out[("no creep", f)] = quasi_static_contact(m, QS_Y)
    return out


def test_quasi_static_gravitational_force_agrees(quasi):
    # With creep off the lateral contact force of a displaced wheelset is the normal forces' alone
    # (the gravitational stiffness). Both formulations rest on the same loaded wheelset (rigid: its
    # table, docs/equations.md §W1; elastic: its own Hertz points), so they must agree. Before the
    # loaded table took out a lone point's potential height instead of its sink and gap, the rigid
    # force pointed outward (+86 N at 0.1 mm, elastic −151 N). Measured now: within 0.1–4 %.
    r, e = quasi[("no creep", "rigid")], quasi[("no creep", "elastic")]
    assert np.all(np.abs(r["yaw_moment"].values) < 1e-6)        # the suspension adds no yaw moment
    assert np.all(e["lateral_force"].values < 0)                   # restoring
    rel = np.abs(r["lateral_force"].values / e["lateral_force"].values - 1)
    assert np.all(rel < 0.05), rel


def test_yaw_moment_differs_only_by_creep_saturation(quasi):
    # The rolling-radius difference acts through the longitudinal creep forces' yaw moment. With the
    # friction coefficient so large that Shen–Hedrick–Elkins does not saturate (μ = 30: linear
    # creep), both formulations give the same moment (measured within 0.5 %): the rigid table's
    # point carries the sum of the two points' f11·(1 − r/r0) (§W1). At μ = 0.3 the elastic wheel's
    # two points roll at radii 0.46 mm apart: they are in opposite longitudinal creep of about
    # ±Δr/(2 r0) ≈ 5e-4 even at y = 0, partly saturated, so the creep stiffness left for the
    # hunting motion is lower (measured 10–15 % less moment; μ = 3: 1–2 %). One blended point per
    # wheel cannot have that internal creep: a physical difference, not a defect.
    ratio = {mu: quasi[(mu, "elastic")]["yaw_moment"].values / quasi[(mu, "rigid")]["yaw_moment"].values
             for mu in ("default", 3.0, 30.0)}
    assert np.all(np.abs(ratio[30.0] - 1) < 0.01), ratio[30.0]
    assert np.all(ratio["default"] < ratio[3.0]) and np.all(ratio[3.0] < ratio[30.0] + 0.005)
    assert np.all(ratio["default"] < 0.95)


def test_linear_critical_speeds_agree_without_saturation():
    # The centred wagon's eigenvalues (friction sticking): at μ = 0.3 the formulations differ
    # (measured rigid 37.3, elastic 39.8 m/s) because the elastic wheel's two tread points are in
    # opposite longitudinal creep already at y = 0 and partly saturated, which lowers the creep
    # stiffness of the linearised motion; with μ = 3 they agree (measured 37.14 and 37.12 m/s).
    from railhunt.studies.vehicle_hunting import linear_stability

    v = {f: linear_stability(m, 2.0, 60.0, n_grid=30).critical_speed for f, m in _with_mu(3.0).items()}
    assert abs(v["elastic"] / v["rigid"] - 1) < 0.01, v


@pytest.fixture(scope="module")
def micro_linear_creep():
    # the same 42 m/s run with μ = 3: creepages of the 0.2 mm cycle stay in the linear range
    return compare_formulations(42.0, perturb_y=1e-4, duration=40.0, last=10.0, models=_with_mu(3.0))


def test_small_cycle_below_the_flange_same_amplitude_without_saturation(micro_linear_creep):
    # Issue 7: below flange contact the formulations agree on the hunting frequency and amplitude
    # within 5 %. They do where they model the same physics: with creep saturation out of the way
    # (μ = 3), measured 3 % (wheelsets) and 2 % (bogies), frequency 0.3 %.
    r = micro_linear_creep
    assert r.status == "ok" and r.below_flange, r.message
    for name in ("wheelset_oscillation", "bogie_oscillation", "frequency_hz"):
        assert r.relative_difference(name) < 0.05, r.message


def test_small_cycle_amplitude_at_the_default_friction(micro):
    # At μ = 0.3 the elastic formulation's two points per wheel saturate each other
    # (test_yaw_moment_differs_only_by_creep_saturation): its cycle is smaller. Measured 0.210 mm
    # rigid, 0.181 mm elastic (14 %; bogies 11 %; 24 % and 18 % before the loaded table's
    # gravitational force was made that of the loaded wheelset).
    r = micro
    assert r.value("wheelset_oscillation", "elastic") < r.value("wheelset_oscillation", "rigid")
    assert 0.05 < r.relative_difference("wheelset_oscillation") < 0.2, r.message


def test_the_mm_cycle_windows_do_not_overlap(models):
    # The 2.5–4.4 mm cycle below the flange exists in the rigid formulation at 25.25–26.25 m/s and in
    # the elastic one at 26.5–27.0 m/s (perturbed runs, 0.25 m/s grid): from the same 3 mm
    # perturbation at 26.0 m/s the rigid wagon hunts on it (3.45 mm, 2.49 Hz) while the elastic one
    # comes to rest; at 26.75 m/s the elastic wagon hunts on it (3.9 mm) while the rigid one reaches
    # the flange and stops (a rigid wheelset meeting the flange unloads a wheel).
    a = compare_formulations(26.0, perturb_y=3e-3, duration=40.0, models=models)
    assert a.status == "ok", a.message
    onset = a.dataset.attrs["flange_contact_onset_m"]
    assert a.value("hunts", "rigid") == 1 and a.value("max_abs_wheelset_y", "rigid") < onset, a.message
    assert a.value("hunts", "elastic") == 0, a.message
    b = compare_formulations(26.75, perturb_y=3e-3, duration=40.0, models=models)
    assert b.status == "stopped" and str(b.dataset["status"].sel(formulation="rigid").values) == "wheel_unloaded", \
        b.message
    assert b.value("hunts", "elastic") == 1 and b.value("max_abs_wheelset_y", "elastic") < onset, b.message
    # the two cycles have the same frequency within 5 % (at speeds 3 % apart)
    fa, fb = a.value("frequency_hz", "rigid"), b.value("frequency_hz", "elastic")
    assert abs(fb - fa) / fa < 0.05


def test_result_outputs(micro):
    ds = micro.to_xarray()
    assert list(ds["formulation"].values) == ["rigid", "elastic"]
    for name in ("wheelset_oscillation", "bogie_oscillation", "max_abs_wheelset_y"):
        assert ds[name].attrs["units"] == "m"
    assert ds["frequency_hz"].attrs["units"] == "Hz"
    assert ds["lateral"].dims == ("formulation", "time", "body")
    assert ds.attrs["status"] == "ok"
    fig = micro.plot()
    assert isinstance(fig, matplotlib.figure.Figure) and len(fig.axes) == 2


def test_bad_input(models):
    from railhunt.errors import RailhuntInputError

    with pytest.raises(RailhuntInputError, match="speed"):
        compare_formulations(-1.0, models=models)
    with pytest.raises(RailhuntInputError, match="window"):
        compare_formulations(30.0, duration=5.0, last=5.0, models=models)
    with pytest.raises(RailhuntInputError, match="formulation"):
        compare_formulations(30.0, models={"rigid": models["elastic"]})
