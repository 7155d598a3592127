"""The assessment on the code that runs (railhunt.studies.assessment, railhunt assess): a described
vehicle over an irregular track sees each rail at its own wheelset's distance, and the command
writes its files."""
import math

import numpy as np
import pytest
import xarray as xr

from railhunt.studies.assessment import TrackSpec, assess_run, bogie_units, track_run
from railhunt.track.irregularities import Irregularities
from railhunt.vehicle.model import VehicleModel
from test_cli_wagon import cli

TWO_AXLE = "tests/data/vehicles/two_axle.toml"


def _sine_track(tmp_path, length=160.0, step=0.5):
    """Alignment 5 mm at λ = 150 m, level 4 mm at λ = 120 m, cross level 3 mm at λ = 100 m, no gauge."""
    s = np.arange(0.0, length + 1e-9, step)
    tr = Irregularities(distance=s, alignment=5e-3 * np.sin(2 * np.pi * s / 150.0),
                        vertical=4e-3 * np.sin(2 * np.pi * s / 120.0),
                        cross_level=3e-3 * np.sin(2 * np.pi * s / 100.0), gauge=0 * s, source="test sines")
    return tr, tr.write_csv(tmp_path / "sines.csv")


@pytest.fixture(scope="module")
def sine_run(tmp_path_factory):
    tr, path = _sine_track(tmp_path_factory.mktemp("track"))
    model = VehicleModel(TWO_AXLE)
    spec = TrackSpec(psd=None, file=str(path))
    res, windows, s_ref = track_run(model, 20.0, spec)
    return tr, model, spec, res, windows, s_ref


def test_wheelsets_follow_long_wavelength_rails(sine_run):
    """At 20 m/s the sines excite 0.13–0.2 Hz, far below the two-axle wagon's suspension modes
    (lateral and vertical above 1 Hz): the motion is quasi-static, the dynamic amplification
    below (0.2/1)² = 4 %, and the kinematic lag of a wheelset on S1002 (kinematic wavelength of
    the order of 10–20 m) below (20/100)² = 4 % of the input. So each wheelset's lateral position
    follows the alignment, its height the level and its roll cross level/1.5 m (the distance of
    the nominal contact points), all at its own distance along the track, within 10 % of the
    amplitudes. A missing input (error 100 %), a wrong sign (200 %) or the other wheelset's
    distance (8 m behind: 2π·8/150 = 34 %) would fail."""
    tr, model, spec, res, windows, s_ref = sine_run
    assert res.status == "ok", res.message
    names = [n for n, _, _ in model.state_table()]
    static = res.static_state
    on = s_ref - 4.0 > 25.0                   # past the 20 m fade-in and the first settling
    on &= s_ref + 4.0 <= tr.length - 20.0          # before the fade-out
    assert on.sum() > 500
    for i, w in enumerate(model.description.wheelsets):
        s = s_ref[on] + w.position[0]
        y = res.states[on, names.index(f"{w.name}_y")]
        z = res.states[on, names.index(f"{w.name}_z")] - static[names.index(f"{w.name}_z")]
        roll = res.states[on, names.index(f"{w.name}_roll")] - static[names.index(f"{w.name}_roll")]
        a = np.interp(s, tr.distance, tr.alignment)
        v = np.interp(s, tr.distance, tr.vertical)
        c = np.interp(s, tr.distance, tr.cross_level) / 1.5
        assert np.max(np.abs(y - a)) < 0.1 * 5e-3, w.name
        assert np.max(np.abs(z - v)) < 0.1 * 4e-3, w.name
        assert np.max(np.abs(roll - c)) < 0.1 * 3e-3 / 1.5, w.name
        # and the input is really there: the wheelset moves by about the amplitude
        assert np.ptp(y) > 1.5 * 5e-3


def test_assessment_of_the_run(sine_run):
    tr, model, spec, res, windows, s_ref = sine_run
    crit = assess_run(res, model, spec, windows)
    units = bogie_units(model)
    assert [u["name"] for u in units] == ["wheelset1", "wheelset2"]       # no bogie frames
    for u in units:
        c = crit[u["name"]]
        assert math.isnan(c["bogie_acc_rms"].value)
        # quasi-static following of 5 mm at 150 m: small guiding forces, no unloading to speak of
        assert c["y_over_q_2m"].passed and c["sum_y_2m"].passed and c["delta_q"].passed
        assert c["sum_y_rms"].passed
        assert 0.0 <= c["delta_q"].value < 0.2


def test_assess_command_writes_its_files(capsys, tmp_path):
    """railhunt assess on the two-axle wagon at two speeds over a short generated track (serial)."""
    out = tmp_path / "out"
    code, stdout, stderr = cli(capsys, "assess", "--vehicle", TWO_AXLE, "--psd", "erri-high", "--seed", "2",
                               "--length", "120", "--speeds", "72,90", "--unit", "km/h", "--scheduler", "serial",
                               "--out", out)
    assert code == 0, stderr
    # stdout not a terminal: the results only, no progress label (the bar is on a terminal's stderr)
    assert stdout.startswith("railhunt assess:") and "wheelset1" in stdout
    assert "assess 2 speeds" not in stdout and stderr == ""
    ds = xr.load_dataset(out / "assessment.nc")
    np.testing.assert_allclose(ds["speed"].values, [20.0, 25.0])
    assert list(ds["bogie"].values) == ["wheelset1", "wheelset2"]
    for name in ("sum_y_rms", "y_over_q_2m", "sum_y_2m", "delta_q"):
        assert np.all(np.isfinite(ds[name].values)) and ds[name].attrs["units"]
        assert (out / "plots" / f"{name}.png").stat().st_size > 1000
    assert (out / "assessment.csv").read_text().splitlines()[0].startswith("speed [m/s],")
    assert (out / "track.csv").read_text().startswith("# railhunt irregular track: ERRI B176")
    assert len(list((out / "runs").glob("run_*.nc"))) == 2


@pytest.mark.parametrize("args, words", [
    (["--psd", "erri-medium"], "--psd must be one of"),
    (["--psd", "erri-low", "--track", "x.csv"], "either --psd or --track"),
    (["--speeds", "60:50:10"], "--speeds 60:50:10: the stop 50 is below the start 60"),
    (["--speeds", "10:30:0"], "--speeds 10:30:0: the step must be > 0, got 0"),
    (["--speeds", "10:30"], "--speeds start:stop:step needs three numbers, got '10:30'"),
    (["--speeds", "fast"], "--speeds must be start:stop:step or a comma list of numbers, got 'fast'"),
    (["--unit", "mph"], "--unit must be"),
    (["--cant", "0.05"], "--cant needs --curve-radius"),
    (["--cant", "2", "--curve-radius", "600"], "--cant must be an angle below 0.3 rad, got 2"),
    (["--curve-radius", "5"], "--curve-radius must be finite with |R| >= 10 [m], got 5"),
])
def test_assess_bad_options_are_one_line_errors(capsys, tmp_path, args, words):
    code, _, stderr = cli(capsys, "assess", "--out", tmp_path / "o", *args)
    assert code == 2
    assert words in stderr and stderr.count("\n") == 1 and "Traceback" not in stderr


def _synthetic(values, limits, status=("ok", "ok")):
    from railhunt.studies.assessment import CRITERIA, AssessmentResult

    n = len(values)
    v = np.full((n, 1, len(CRITERIA)), np.nan)
    lim = np.full_like(v, np.nan)
    v[:, 0, 0], lim[:, 0, 0] = values, limits
    return AssessmentResult(vehicle="test", track_label="t", speeds=np.array([20.0, 30.0][:n]), bogies=["bogie1"],
                            criteria=list(CRITERIA), values=v, limits=lim, f0=np.zeros((n, 1)),
                            run_status=list(status), run_messages=["ok"] * n, notes=np.full(v.shape, ""))


def test_a_vehicle_that_fails_only_in_the_curve_says_so():
    from railhunt.studies.assessment import compare_with_straight

    curve = _synthetic([10e3, 20e3], [15e3, 15e3])          # fails at 30 m/s in the curve
    straight = _synthetic([10e3, 12e3], [15e3, 15e3])       # passes everywhere on straight track
    assert list(curve.speed_passes()) == [True, False]
    assert curve.failures() == ["sum_y_rms (bogie1) at 30 m/s: 20 > 15 kN"]
    assert compare_with_straight(curve, straight) == [30.0]
    assert "passes on straight track but fails in the curve at 30 m/s" in curve.message
    both = _synthetic([10e3, 20e3], [15e3, 15e3])
    assert compare_with_straight(both, _synthetic([10e3, 20e3], [15e3, 15e3])) == []
    # a run that stopped is no pass
    stopped = _synthetic([10e3, np.nan], [15e3, 15e3], status=("ok", "derailed"))
    assert list(stopped.speed_passes()) == [True, False]
    # a run that reached the end with its step's accuracy not shown ("warning") is judged by its values
    shown = _synthetic([10e3, 20e3], [15e3, 15e3], status=("warning", "warning"))
    assert list(shown.speed_passes()) == [True, False]
    assert shown.failures() == ["sum_y_rms (bogie1) at 30 m/s: 20 > 15 kN"]
    # a curve run that did not run is no failure of the criteria
    unrun = _synthetic([10e3, np.nan], [15e3, 15e3], status=("ok", "failed"))
    assert compare_with_straight(unrun, _synthetic([10e3, 12e3], [15e3, 15e3])) == []


def test_step_check_over_the_section(tmp_path):
    """check_step repeats the run at half the step: the two-axle wagon (no dry friction, no flange
    contact on ERRI low-level track at 20 m/s) agrees within the 5 % of STEP_TOLERANCE, so the
    status is ok; unchecked, the status is a warning that says the step's accuracy is not shown."""
    from railhunt.studies.assessment import assess

    spec = TrackSpec(psd="erri-low", seed=5, length=150.0)
    res = assess(TWO_AXLE, [20.0], spec, scheduler="serial", check_step=True)
    assert np.all(np.isfinite(res.step_difference[:, :, [0, 2, 3, 4]]))
    assert np.nanmax(res.step_difference) < 0.05
    assert res.status == "ok", res.message
    plain = assess(TWO_AXLE, [20.0], spec, scheduler="serial")
    assert plain.status == "warning" and "accuracy is not shown" in plain.message
    np.testing.assert_allclose(plain.values, res.values)        # the same run, deterministic


def test_assessment_in_a_curve_compares_with_straight_track():
    """In R = 600 m at its balance cant (V²/(gR) = 0.068 rad at 20 m/s) the run starts from the steady
    curving state; the leading wheelset's angle of attack there gives a quasi-static Y/Q that the
    straight track does not have, so its Y/Q is larger in the curve."""
    from railhunt.studies.assessment import assess

    spec = TrackSpec(psd="erri-low", seed=0, length=150.0, curve_radius=600.0, cant=0.068)
    res = assess(TWO_AXLE, [20.0], spec, scheduler="serial")
    assert res.run_status == ["ok"] and res.comparison is not None and res.comparison.run_status == ["ok"]
    k = res.criteria.index("y_over_q_2m")
    assert res.values[0, 0, k] > 1.5 * res.comparison.values[0, 0, k]
    assert "curve R = 600 m" in res.track_label and "straight track" in res.comparison.track_label


def test_contact_sees_each_rail_on_the_models_own_rhs():
    """On the assembled two-axle wagon's right-hand side: rails moved by a constant alignment (or
    level) with every body moved by the same amount give the same forces as the centred vehicle on
    perfect track (the contact and the suspension see relative positions only); a wider gauge
    changes the lateral force of each wheel by equal and opposite amounts (mirror symmetry) and
    leaves their sum."""
    from railhunt.track.geometry import Track
    from railhunt.track.table import track_table
    from railhunt.vehicle.layout import WHEEL_AUX
    from railhunt.studies.outputs import from_model

    model = VehicleModel(TWO_AXLE)
    x = model.static_equilibrium(speed=20.0)
    lay = from_model(model)
    iy = lay.wheel_aux[:, WHEEL_AUX.index("lateral_force")]
    iq = lay.wheel_aux[:, WHEEL_AUX.index("vertical_force")]
    names = [n for n, _, _ in model.state_table()]
    base = model.auxiliary(0.0, x, 20.0)

    def on(rails):
        s = np.arange(-60.0, 60.0 + 1e-9, 0.5)
        table = track_table(Track.straight(), s[0], s[-1], 0.5, s0=0.0,
                            rails={k: np.full(s.size, v) for k, v in rails.items()})
        return table

    d = 3e-3
    xs = x.copy()
    for n in names:
        if n.endswith("_y") and not n.endswith("_rate"):
            xs[names.index(n)] += d
    shifted = model.auxiliary(0.0, xs, 20.0, track=on({"left_lateral": d, "right_lateral": d}))
    np.testing.assert_allclose(shifted[iy], base[iy], atol=1e-6 * np.max(np.abs(base[iq])))
    np.testing.assert_allclose(shifted[iq], base[iq], rtol=1e-9)
    xz = x.copy()
    for n in names:
        if n.endswith("_z") and not n.endswith("_rate"):
            xz[names.index(n)] += 2e-3
    lifted = model.auxiliary(0.0, xz, 20.0, track=on({"left_vertical": 2e-3, "right_vertical": 2e-3}))
    np.testing.assert_allclose(lifted[iq], base[iq], rtol=1e-9)
    wide = model.auxiliary(0.0, x, 20.0, track=on({"left_lateral": 2e-3, "right_lateral": -2e-3}))
    dy = wide[iy] - base[iy]
    assert np.min(np.abs(dy)) > 100.0, dy                    # each wheel sees its rail move
    np.testing.assert_allclose(dy[0::2], -dy[1::2], rtol=1e-9, atol=1e-9)


def test_a_run_that_failed_is_noted_below_the_table_not_in_a_cell(capsys):
    """A run's error goes on its own line below the table: in a cell it widened the first column
    to its length (a 300-character message pushed every value off the screen)."""
    from railhunt.cli_assess import _print
    from railhunt.studies.assessment import AssessmentResult

    crit = ["sum_y_rms", "bogie_acc_rms"]
    res = AssessmentResult(vehicle="test", track_label="t", message="ok", criteria=crit, speeds=np.array([20.0, 30.0]),
                           bogies=["bogie1"], values=np.array([[[5e3, 1.0]], [[np.nan, np.nan]]]),
                           limits=np.array([[[13.5e3, 5.5]], [[13.5e3, 5.5]]]), f0=np.array([[2.5], [np.nan]]),
                           run_status=["ok", "failed"], run_messages=["ok", "derailed: " + "x" * 300],
                           notes=np.full((2, 1, 2), ""))
    _print(res)
    lines = capsys.readouterr().out.splitlines()
    table = [ln for ln in lines if "bogie1" in ln or "speed [m/s]" in ln]
    assert len({len(ln) for ln in table}) == 1 and max(len(ln) for ln in table) < 140
    assert any(ln.strip().startswith("30 m/s (108 km/h): derailed: xxx") for ln in lines)
