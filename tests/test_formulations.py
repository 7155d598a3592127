"""railhunt.studies.formulations: the rigid and the elastic contact on hunting cycles below the flange.

Issue 7: "The two formulations agree ... below flange contact, on the hunting frequency and
amplitude (5 %)". The default wagon has two kinds of cycle below flange contact
(docs/seed-comparison.md §1): a small one just above each formulation's linear critical speed
(0.2 mm; rigid 36.7 m/s, elastic 39.8 m/s) and, in a narrow speed window below the onset of the
flange cycle, one of 2.5–4.4 mm. On both the formulations agree on the frequency, not on the
amplitude at a given speed. The small cycle's amplitude is not a matter of the load at which the
rigid table spreads the tread's contact-point jump near y = ±0.25 mm (rigid at 0.75–2 × the static
load: 0.22–0.27 mm; elastic 0.16–0.18 mm), though the rigid linear critical speed is (29.0, 36.7
and 45.2 m/s at 0.5, 1 and 2 ×); it lies in how the two represent the tread's two-point contact
(one blended point against two points with their own creep forces), left to the kernel.
"""
import math

import matplotlib
import numpy as np
import pytest

from railhunt.studies.formulations import (FLANGE_ANGLE, compare_formulations, flange_contact_onset,
                                           hunting_frequency)
from railhunt.vehicle import kernel as K
from railhunt.vehicle import wheel_contact as W
from railhunt.vehicle.wagon import WagonModel


@pytest.fixture(scope="module")
def models():
    return {f: WagonModel(formulation=f) for f in ("rigid", "elastic")}


@pytest.fixture(scope="module")
def micro(models):
    # 42 m/s, both above their linear critical speed, from a 0.1 mm perturbation: each settles on
    # a cycle of ~0.2 mm within 20 s (measured: rigid 0.237 mm, elastic 0.181 mm)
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


@pytest.mark.xfail(strict=True, reason="issue 7 claim not met: on the 0.2 mm cycle at 42 m/s the rigid formulation's "
                                       "wheelsets move 0.237 mm, the elastic one's 0.181 mm (24 %; bogies 18 %); "
                                       "docs/seed-comparison.md §1")
def test_small_cycle_below_the_flange_same_amplitude(micro):
    assert micro.relative_difference("wheelset_oscillation") < 0.05, micro.message
    assert micro.relative_difference("bogie_oscillation") < 0.05, micro.message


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
