"""Continuation in a parameter of the vehicle at a fixed speed (issue 10: "also continuation in any
scalar parameter of the vehicle description (e.g. K_clear, a friction coefficient), with the same
code"): railhunt.studies.model_parameter, vehicle_parameter_branch (for every vehicle, the Y25 with
the dotted keys of its parameter file) and `railhunt continue --parameter`.

The kernel arguments of a parameter value are interpolated between assemblies when the arrays are
affine in it; the tests check them against a new assembly on the compiled right-hand side at a state
where the parameter acts, and the orbits of a parameter branch against orbits computed on a vehicle
assembled anew at the same value.
"""
import json

import numpy as np
import pytest
import xarray as xr

from railhunt.errors import RailhuntInputError
from railhunt.studies.model_parameter import ModelParameter, vehicle_parameter
from railhunt.vehicle import kernel as K
from railhunt.vehicle.model import VehicleModel

from test_cli_contact import assert_one_line_error, run


@pytest.fixture(scope="module")
def car():
    return VehicleModel("cooperrider")


@pytest.fixture(scope="module")
def wagon():
    from railhunt.cli_vehicle import load_model

    return load_model(None)


def _rhs(args, x):
    d = np.zeros_like(x)
    K.vehicle_rhs(0.0, x, d, args)
    return d


def _busy_state(model, seed=3):
    """From the static equilibrium (the joints loaded): wheelsets 4 mm off centre, every coordinate
    and rate disturbed (clearance stops closed, dampers working) and the friction states [N, N m]
    near their capacities (the limits act)."""
    rng = np.random.default_rng(seed)
    x = model.place_wheelsets(model.static_equilibrium(20.0), 4e-3)
    for i, (kind, (_, unit, *_)) in enumerate(zip(model.state_kinds(), model.state_table())):
        if kind == 0:
            x[i] += rng.normal(0.0, 2e-3)
        elif kind == 1:
            x[i] += rng.normal(0.0, 0.05)
        elif unit.startswith("N"):
            x[i] += rng.normal(0.0, 1.5e3)
    return x


@pytest.mark.parametrize("vehicle, key, to, affine", [
    ("wagon", "primary.impact_stiffness", 1e8, True),       # K_clear (seed §4.4)
    ("wagon", "pivot.friction_coefficient", 0.3, True),
    ("wagon", "contact.friction_coefficient", 0.2, True),
    ("wagon", "primary.lateral.friction_force", 6e3, True),
    ("car", "k1", 2e6, True),
    ("car", "d6", 1.5e5, True),
    ("car", "friction_coefficient", 0.2, True),
    ("car", "car_mass", 4.0e4, False),                      # enters through the inverse mass matrix
])
def test_parameter_arguments_equal_a_new_assembly(request, vehicle, key, to, affine):
    model = request.getfixturevalue(vehicle)
    speed = 20.0 if vehicle == "wagon" else 90.0
    axis = vehicle_parameter(model, key, to, speed)
    assert axis.affine is affine
    q = axis.value + 0.37 * (to - axis.value)
    x = _busy_state(model)
    new = _rhs(axis.build(q).args([0.0], [speed]), x)
    here = _rhs(axis.args(q), x)
    start = _rhs(axis.args(axis.value), x)
    size = np.abs(new) + 1e-9 * np.max(np.abs(new))
    assert np.max(np.abs(start - new) / size) > 1e-6          # the parameter acts at this state
    assert np.max(np.abs(here - new) / size) < 1e-10


@pytest.mark.parametrize("key, to, words", [
    ("primary.no_such_key", 1.0, ["unknown parameter", "primary.no_such_key"]),
    ("contact.wheel", 1.0, ["not a number", "contact.wheel"]),
    ("contact.gauge", 1.44, ["contact.gauge", "contact tables"]),
    ("carbody.mass", 1.2e4, ["carbody.mass", "contact tables"]),       # the nominal wheel load of the table
    ("primary.impact_stiffness", 1.0e7, ["equals its start value"]),
    ("primary.impact_stiffness", float("nan"), ["finite"]),
    # the Y25 is assembled again on its parameter schema, whose checks apply
    ("primary.impact_stiffness", -1e8, ["primary.impact_stiffness", "out of range"]),
])
def test_wagon_parameter_errors(wagon, key, to, words):
    with pytest.raises(RailhuntInputError) as err:
        vehicle_parameter(wagon, key, to, 20.0)
    for w in words:
        assert w in str(err.value)


def test_vehicle_parameter_errors(car):
    with pytest.raises(RailhuntInputError, match="unknown parameter 'd7'"):
        vehicle_parameter(car, "d7", 1.0, 90.0)
    with pytest.raises(RailhuntInputError, match="speed"):
        ModelParameter("d6", "N s/m", 1.0, 2.0, -5.0, lambda q: car)


@pytest.mark.parametrize("log", [False, True])
def test_cooperrider_branch_in_the_yaw_damper(car, log):
    # At 90 m/s, from the car's yaw dampers (d6 = 1.667e5 N s/m) up: the same cycle with more
    # damping. The orbit at the last value is a periodic orbit of the car assembled anew with that
    # value (its shooting map, same section, step and number of steps), and not of the car at the
    # start value. ``log``: the same in log10(d6).
    from railhunt.studies.vehicle_continuation import mirror_symmetry, vehicle_parameter_branch, vehicle_shooting

    br = vehicle_parameter_branch(car, parameter="d6", to_value=2.5e5, speed=90.0, max_points=8, tol=1e-6, log=log)
    assert br.status == "ok", br.message
    value = (lambda p: 10.0 ** p) if log else (lambda p: p)
    assert br.parameter_name == ("log10(d6)" if log else "d6")
    assert br.parameter_unit == ("log10(N s/m)" if log else "N s/m")
    assert value(br.parameter[0]) == pytest.approx(1.66669e5)
    assert value(br.parameter[-1]) > 1.9e5 and np.all(np.diff(br.parameter) > 0)
    last = br.points[-1]

    def closure(model):
        sym = mirror_symmetry(model) if br.extra["symmetric"] else None
        sh = vehicle_shooting(model, period=br.extra["period0"], section_state=br.extra["section"],
                              scale=np.ones(model.n_state), dt=br.extra["dt"], symmetry=sym)
        sh.base = br.base.copy()
        return float(np.max(np.abs(sh.residual(last.u, 90.0)[:-1])))

    other = VehicleModel("cooperrider", parameters={"d6": float(value(last.parameter))})
    assert closure(other) < 1e-8                  # tol 1e-6 of state scales of 1e-4 and more
    assert closure(car) > 1e-6
    # the damper's effect is resolved: period and amplitudes move along the branch
    assert abs(br.points[0].data["period"] - last.data["period"]) > 1e-4
    ds = br.to_xarray()
    assert ds[br.parameter_name].attrs["units"] == br.parameter_unit


def test_continue_command_in_a_parameter(tmp_path):
    out = tmp_path / "d6"
    proc = run("continue", "--vehicle", "cooperrider", "--parameter", "d6", "--to", "1.8e5",
               "--from-speed", "90", "--max-points", "3", "--no-plots", "--out", out)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert "of d6 at 90 m/s" in text and "N s/m" in text
    ds = xr.open_dataset(out / "branch.nc")
    assert ds["d6"].attrs["units"] == "N s/m" and ds.sizes["point"] == 3
    ds.close()
    assert (out / "branch.csv").read_text().splitlines()[0].startswith("d6_N_s_m,period_s")
    assert json.loads((out / "summary.json").read_text())["n_points"] == 3


@pytest.mark.parametrize("args, words", [
    (["--vehicle", "cooperrider", "--parameter", "d7", "--to", "1"], ["unknown parameter 'd7'"]),
    (["--parameter", "contact.gauge", "--to", "1.44"], ["contact.gauge", "contact tables"]),
    (["--parameter", "contact.wheel", "--to", "1"], ["not a number"]),
    (["--vehicle", "cooperrider", "--from-hopf", "--parameter", "d6", "--to", "1e5"], ["--parameter", "Hopf"]),
    (["--parameter", "primary.impact_stiffness", "--to", "nan"], ["--to", "finite value of primary.impact_stiffness"]),
    (["--log", "--from-speed", "30", "--to", "20"], ["--log", "--parameter"]),
    (["--vehicle", "cooperrider", "--parameter", "d6", "--to", "-1", "--log"], ["positive values of d6"]),
])
def test_continue_in_a_parameter_bad_options(tmp_path, args, words):
    assert_one_line_error(run("continue", *args, "--out", tmp_path / "x"), *words)
