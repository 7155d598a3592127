"""Vehicle descriptions and the reference vehicles, tested on the assembled vehicle itself.

* Wickens' wheelset (railhunt/data/vehicles/wickens_wheelset.toml): the linear critical speed
  from the eigenvalues of the assembled right-hand side against Wickens' closed form, and the
  kinematic frequency against Klingel's (closed forms in tests/test_analysis_linear.py).
* Descriptions: one-line errors for the mistakes a user makes.
* The Cooperrider car: facts stated in tests/data/cooperrider/MODEL.md.
"""
import math
from pathlib import Path

import numpy as np
import pytest

from railhunt.dynamics.linear import eigen_analysis, jacobian, linear_critical_speed
from railhunt.dynamics.spectrum import klingel_frequency
from railhunt.errors import RailhuntInputError
from railhunt.vehicle import kernel as K
from railhunt.errors import read_toml
from railhunt.vehicle.description import build_description, builtin_vehicles, description_path
from railhunt.vehicle.model import VehicleModel

REPO = Path(__file__).resolve().parents[1]


def _closed_form(m, i, r0, b0, lam, f11, f22, ky, kpsi):
    """Wickens' critical speed with finite creep (derivation in tests/test_analysis_linear.py)."""
    a, c = 2 * f22, 2 * f11 * b0 ** 2
    P, Q = m * c + i * a, a * kpsi + c * ky
    k = r0 * b0 / lam
    return math.sqrt(k * P * Q / (P ** 2 - k * (m * kpsi - i * ky) ** 2)), math.sqrt(Q / P)


def test_builtin_vehicles_are_listed():
    assert {"y25_empty", "cooperrider", "wickens_wheelset"} <= set(builtin_vehicles())


def wickens_on_the_assembly():
    """Wickens' wheelset on the assembled right-hand side: (the linear critical speed result, the
    closed form's critical speed [m/s] and angular frequency [rad/s]). Also the validation table's
    (docs/validation/make_tables.py)."""
    model = VehicleModel("wickens_wheelset", friction=False)
    x0 = model.static_equilibrium()
    names = [s[0] for s in model.state_table()]
    res = linear_critical_speed(lambda v: jacobian(K.vehicle_rhs, x0, model.args([0.0], [v])), 5.0, 150.0,
                                state_names=names, xtol=1e-6, min_frequency_hz=0.1)
    p = model.description.parameters
    v_exact, w_exact = _closed_form(p["mass"], p["inertia_yaw"], p["radius"], p["half_gauge"], p["conicity"],
                                    p["f11"], p["f22"], p["k_lateral"], 2 * p["k_longitudinal"] * p["spring_spacing"] ** 2)
    return res, v_exact, w_exact


def klingel_on_the_assembly(v: float = 30.0):
    """The springless wheelset at ``v`` [m/s] with creep 100× the default: (its frequencies of
    oscillating modes [Hz], Klingel's kinematic frequency [Hz])."""
    model = VehicleModel("wickens_wheelset", friction=False,
                         parameters={"k_lateral": 0.0, "k_longitudinal": 0.0, "f11": 1e9, "f22": 1e9})
    p = model.description.parameters
    ea = eigen_analysis(jacobian(K.vehicle_rhs, model.static_equilibrium(), model.args([0.0], [v])),
                        [s[0] for s in model.state_table()])
    return ea.frequency_hz[ea.eigenvalues.imag > 1e-3], klingel_frequency(v, p["conicity"], p["radius"], p["half_gauge"])


def test_wickens_critical_speed_on_the_assembly():
    res, v_exact, w_exact = wickens_on_the_assembly()
    assert res.status == "ok", res.message
    assert res.critical_speed == pytest.approx(v_exact, rel=0.01)       # measured 1e-6
    assert res.frequency_hz == pytest.approx(w_exact / (2 * math.pi), rel=0.01)
    assert res.dominant_state.startswith("wheelset1_")


def test_kinematic_frequency_is_klingels_on_the_assembly():
    """No springs, creep 100× the default (inertia lowers the frequency by ~1/f², 0.5 % at 1e7 N)."""
    f, fk = klingel_on_the_assembly(30.0)
    assert np.min(np.abs(f - fk)) / fk < 0.01


# --- descriptions: one-line errors ------------------------------------------------------------
def _wickens_data():
    return read_toml(description_path("wickens_wheelset"))


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["wheelset"][0].update(colour="red"), "unknown key 'colour'"),
    (lambda d: d["element"][0].update(bodies=["wheelset1", "frame9"]), "body 'frame9', which does not exist"),
    (lambda d: d["wheelset"][0].update(mass=-3.0), "mass must be positive"),
    (lambda d: d["parameters"]["k_lateral"].update(value=float("nan")), "must be finite"),
    (lambda d: d["element"][0].update(stiffness="k_lateral * 2 + nonsense"), "unknown parameter 'nonsense'"),
    (lambda d: d["element"][0].pop("stiffness"), "needs 'stiffness'"),
    (lambda d: d["wheelset"][0].update(contact="cone"), "contact 'cone' is not a [[contact]]"),
    (lambda d: d["wheelset"][0].pop("contact"), "wheelset 'wheelset1' has no contact: give 'contact'"),
    (lambda d: d["element"][0].update(stiffness=-1.0e6), "'stiffness' must not be negative, got -1e+06"),
    (lambda d: d["element"][0].update(stiffness="-k_lateral"), "'stiffness' must not be negative"),
    (lambda d: d.pop("wheelset"), "needs at least one [[wheelset]]"),
    (lambda d: d["parameters"].update(unused={"value": 1.0, "unit": "m", "source": "x"}), "'unused' is not used"),
    (lambda d: d["parameters"].update(k_lateral={"value": 1.0, "unit": "N/m"}), "needs its source"),
    (lambda d: d["vehicle"].update(assessment_speeds=20.0), "assessment_speeds must be a list of speeds [m/s]"),
    (lambda d: d["vehicle"].update(assessment_speeds=[20.0, -5.0]), "assessment_speeds must be positive"),
    (lambda d: d["vehicle"].update(report_speeds=[20.0, "fast"]), "report_speeds[1]"),
])
def test_description_errors_are_one_line(edit, message):
    data = _wickens_data()
    edit(data)
    with pytest.raises(RailhuntInputError) as err:
        build_description(data, "mine.toml")
    assert message in str(err.value)
    assert "\n" not in str(err.value) and str(err.value).startswith("mine.toml")


def test_a_changed_value_of_nan_names_the_parameter_and_the_set_option():
    with pytest.raises(RailhuntInputError) as err:
        build_description(_wickens_data(), "mine.toml", parameters={"k_lateral": float("nan")})
    assert str(err.value) == "mine.toml: parameter 'k_lateral' is set to nan (--set k_lateral=nan); give a number"


@pytest.mark.parametrize("value", [-5.0, "-d2"])
def test_negative_damping_is_an_error_as_negative_mass_is(value):
    """A damper with a negative coefficient (a number, or a parameter's negative) is refused by name."""
    data = read_toml(description_path("cooperrider"))
    item = next(e for e in data["element"] if "damping" in e)
    item["damping"] = value
    with pytest.raises(RailhuntInputError) as err:
        build_description(data, "car.toml", base=description_path("cooperrider").parent)
    text = str(err.value)
    assert text.startswith("car.toml") and "\n" not in text
    assert "'damping' must not be negative" in text and "element 'secondary_lateral_frame1_left'" in text


def test_element_errors_name_the_expanded_element():
    """A mirrored element's message names it as the outputs do (left/right), not by its template."""
    data = read_toml(description_path("cooperrider"))
    item = next(e for e in data["element"] if e.get("mirror") and "{side}" in e["name"] and "stiffness" in e)
    item["stiffness"] = -1.0
    with pytest.raises(RailhuntInputError) as err:
        build_description(data, "car.toml", base=description_path("cooperrider").parent)
    text = str(err.value)
    expected = item["name"]
    for key, value in item.get("each", [{}])[0].items():
        expected = expected.replace("{" + key + "}", str(value))
    assert "{" not in text and f"element {expected.replace('{side}', 'left')!r}" in text


def test_no_static_equilibrium_names_the_state_its_unit_and_the_cause():
    """Frames without primary vertical springs: the message names the state, m/s², and the cause."""
    data = read_toml(description_path("cooperrider"))
    for e in data["element"]:
        if e["name"].startswith("primary_vertical"):     # kept, but acting sideways: nothing holds the frames up
            e["direction"] = "y"
    desc = build_description(data, "car.toml", base=description_path("cooperrider").parent)
    with pytest.raises(RailhuntInputError) as err:
        VehicleModel(desc).static_equilibrium(speed=40.0)
    text = str(err.value)
    assert text.startswith("car.toml: no static equilibrium found at 40 m/s:") and "\n" not in text
    assert "m/s²" in text and "nothing carries the weight of carbody, frame1, frame2" in text


@pytest.mark.parametrize("old, new, words", [
    # 460 mm and 1435 mm written as m
    ('wheel_radius = { value = 0.46,', 'wheel_radius = { value = 460.0,', ["not above its rail", "wheel_radius = 460 m"]),
    ('gauge = { value = 1.435,', 'gauge = { value = 1435.0,', ["does not fit gauge", "gauge = 1435 m"]),
])
def test_a_contact_geometry_that_fails_names_the_file_and_the_contact(capsys, tmp_path, old, new, words):
    """A wheel radius or gauge 1000 × too large fails deep in the profiles' geometry: the error
    names the description file, the contact and its wheelsets, and the geometry to check; the
    command prints it in one line and exits with 2."""
    from test_cli_wagon import refused

    text = (REPO / "tests" / "data" / "vehicles" / "two_axle.toml").read_text(encoding="utf-8")
    assert old in text
    f = tmp_path / "wagon.toml"
    f.write_text(text.replace(old, new), encoding="utf-8")
    with pytest.raises(RailhuntInputError) as err:
        VehicleModel(f)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"{f}: contact 's1002_uic60' (wheelsets wheelset1, wheelset2): "), message
    for w in words + ["check these values and their units"]:
        assert w in message, message
    line = refused(capsys, "simulate", "--vehicle", f, "--speed", 30, "--duration", 1, "--no-plots",
                   "--out", tmp_path / "o")
    assert line == f"railhunt: error: {message}"


@pytest.mark.parametrize("vehicle", ["cooperrider", "tests/data/vehicles/two_axle.toml", "y25_empty"])
def test_the_equilibrium_from_another_speeds_is_an_equilibrium(vehicle):
    """static_equilibrium(start=) (the eigenvalue scans' one start): the state it returns is an
    equilibrium at the new speed, as strict as a cold solve's, and the cold one's within its
    solver's tolerance; the Y25's spin states change with speed, so its start is polished."""
    from railhunt.vehicle.load import load_model

    m = load_model(vehicle if vehicle == "y25_empty" or "/" not in vehicle else REPO / vehicle)
    kinds = m.assembly.kinds
    x10 = m.static_equilibrium(speed=10.0)
    for v in (40.0, 200.0):
        warm, cold = m.static_equilibrium(speed=v, start=x10), m.static_equilibrium(speed=v)
        assert np.max(np.abs(m.rhs(0.0, warm, v)[kinds == 1])) <= 1e-6
        assert np.max(np.abs(warm - cold)) < 1e-7


def test_cooperrider_has_66_states_named_as_model_md():
    m = VehicleModel("cooperrider")
    names = [s[0] for s in m.state_table()]
    assert len(names) == 66
    for body in ("carbody", "frame1", "frame2"):
        for c in ("y", "z", "roll", "pitch", "yaw"):
            assert f"{body}_{c}" in names and f"{body}_{c}_rate" in names
    for i in range(1, 5):
        for c in ("y", "z", "roll", "yaw"):
            assert f"wheelset{i}_{c}" in names and f"wheelset{i}_{c}_rate" in names
        assert f"wheelset{i}_spin_rate" in names


def test_cooperrider_at_rest_as_model_md_says():
    """All-zero state (MODEL.md §2, §8.11): car and frames in equilibrium (the preloads carry
    them); each wheelset pushed up by 104 N of normal force and about 2 × 22 N of spin creep."""
    m = VehicleModel("cooperrider")
    d = m.rhs(0.0, m.zero_state(), 40.0)
    kinds = m.state_kinds()
    names = [s[0] for s in m.state_table()]
    for k, n in enumerate(names):
        if kinds[k] == 1 and not n.startswith("wheelset"):
            assert abs(d[k]) < 1e-9, n
    for i in range(1, 5):
        excess = d[m.index(f"wheelset{i}_z_rate")] * 1022.0
        assert 104.0 + 30.0 < excess < 104.0 + 60.0
        assert abs(d[m.index(f"wheelset{i}_y_rate")]) < 1e-9


def test_cooperrider_mirror_symmetry_exact():
    m = VehicleModel("cooperrider")
    x = m.static_equilibrium(speed=60.0)
    d = m.rhs(0.0, x, 60.0)
    lateral = [k for k, (n, _, _) in enumerate(m.state_table()) if n.endswith(("_y_rate", "_roll_rate", "_yaw_rate"))]
    assert np.all(d[lateral] == 0.0)


def sampled_model_md_states(model, seed: int, n: int = 1000):
    """States at which the Cooperrider car is checked against the transcription of MODEL.md
    (tests/reference/cooperrider_dytsi.py): positions within the contact table, rates of both
    signs, four speeds. Yields (state in the transcription's order, the same state in the model's,
    speed [m/s], perm with ours[perm[k]] the transcription's state k, floor): compare relative to
    the larger of |f| and the floor, g for accelerations (the car and frames hang on preloads of
    1e5 N whose residual is a few newtons: an acceleration has no more relative precision than its
    forces against the weight; measured 1e-9 of 7e-4 m/s² on a frame's vertical acceleration,
    1e-13 of g)."""
    from reference.cooperrider_dytsi import STATE_NAMES

    ours = [s[0] for s in model.state_table()]
    perm = np.array([ours.index(name) for name in STATE_NAMES])
    rng = np.random.default_rng(seed)
    scale = {"m": 3e-3, "rad": 3e-3, "m/s": 0.05, "rad/s": 0.05}
    units = [model.state_table()[perm[k]][1] for k in range(len(STATE_NAMES))]
    floor = np.where([u in ("m/s", "rad/s") for u in units], 9.81, 1e-12)   # derivatives: accelerations
    for k in range(n):
        x_ref = np.array([rng.normal(0.0, scale[u]) for u in units])
        for i, name in enumerate(STATE_NAMES):
            if name.endswith("_z") and name.startswith("wheelset"):
                x_ref[i] = rng.normal(0.0, 2e-5)                      # the contact's penetration scale
            if name.endswith("_roll") and name.startswith("wheelset"):
                x_ref[i] = rng.normal(0.0, 5e-5)
            if name.endswith("_y") and name.startswith("wheelset"):
                x_ref[i] = rng.uniform(-0.0165, 0.0165)
        x = np.zeros(len(STATE_NAMES))
        x[perm] = x_ref
        yield x_ref, x, (30.0, 60.0, 90.0, 120.0)[k % 4], perm, floor


# --- the assembled Cooperrider against the literal transcription of MODEL.md ----------------------
def test_cooperrider_rhs_is_model_md_at_sampled_states():
    """1000 states (positions within the table, rates, both signs) at four speeds: the assembled
    right-hand side equals the independent transcription (tests/reference/cooperrider_dytsi.py)
    to 1e-10 relative per component. Relative to the larger of |f| and g for accelerations: the
    car and frames hang on preloads of 1e5 N whose residual is a few newtons, so an acceleration
    has no more relative precision than its forces have against the weight
    (:func:`sampled_model_md_states`)."""
    from reference.cooperrider_dytsi import CooperriderDytsi

    ref = CooperriderDytsi(radius=math.inf)
    model = VehicleModel("cooperrider")
    worst = 0.0
    for x_ref, x, v, perm, floor in sampled_model_md_states(model, seed=7):
        f_ref = ref.rhs(x_ref, v)
        f = model.rhs(0.0, x, v)[perm]
        worst = max(worst, np.max(np.abs(f - f_ref) / np.maximum(np.abs(f_ref), floor)))
    assert worst < 1e-10
