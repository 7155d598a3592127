"""Units of described parameters (railhunt.vehicle.units): every ``unit`` parsed by pint and its
value converted to coherent SI, so that a mass in t or a length in mm is not taken as kg or m."""
import ast
import math
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from railhunt.errors import RailhuntInputError
from railhunt.vehicle.description import load_description
from railhunt.vehicle.units import KNOWN_SI, pint_si_unit, to_si
from test_cli_wagon import refused

ROOT = Path(__file__).resolve().parents[1]
TWO_AXLE = ROOT / "tests" / "data" / "vehicles" / "two_axle.toml"


@pytest.mark.parametrize("value, unit, si, si_unit", [
    (32.0, "t", 32000.0, "kg"),
    (1250.0, "mm", 1.25, "m"),
    (500.0, "kN/m", 5e5, "N/m"),
    (2.0, "kN s/m", 2e3, "N s/m"),
    (180.0, "deg", math.pi, "rad"),
    (5.0, "%", 0.05, "-"),
    (2.1e5, "MPa", 2.1e11, "Pa"),
    (108.0, "km/h", 30.0, "m/s"),
    (3.0, "kN m/mm", 3e6, "N"),
])
def test_a_unit_that_is_not_si_is_converted(value, unit, si, si_unit):
    out, u = to_si(value, unit, "f.toml: parameter 'p'")
    assert out == pytest.approx(si, rel=1e-14) and u == si_unit


@pytest.mark.parametrize("unit", ["m", "kg", "N/m", "N s/m", "kg m^2", "kg m²", "m/s^2", "Pa", "N", "1/m",
                                  "N m/rad", "rad", "N/rad"])
def test_an_si_unit_keeps_its_value_and_its_spelling(unit):
    assert to_si(1.2345, unit, "f.toml: parameter 'p'") == (1.2345, unit)


@pytest.mark.parametrize("unit", sorted(KNOWN_SI))
def test_the_units_known_to_be_si_are_pints_answer(unit):
    """The shortcut that spares a description in SI the import of pint gives pint's own answer."""
    assert pint_si_unit(unit) == (unit, True)


@pytest.mark.parametrize("unit", ["-", "", "1"])
def test_no_unit(unit):
    assert to_si(40.0, unit, "x") == (40.0, "-")


@pytest.mark.parametrize("unit", ["bananas", "1/40", "N s/", "kgg"])
def test_a_unit_pint_cannot_read_is_one_line(unit):
    with pytest.raises(RailhuntInputError) as err:
        to_si(1.0, unit, "coach.toml: parameter 'k'")
    text = str(err.value)
    assert "\n" not in text and text.startswith("coach.toml: parameter 'k': unit ") and repr(unit) in text


# --- every description the project ships or tests with -----------------------------------------------------
def _described_files():
    folder = Path(str(resources.files("railhunt.data").joinpath("vehicles")))
    files = sorted(folder.glob("*.toml")) + sorted((ROOT / "tests" / "data" / "vehicles").glob("*.toml"))
    out = {str(f): tomllib.loads(f.read_text(encoding="utf-8")) for f in files}
    # the gallery's own description (examples/plot_02_two_axle_wagon.py writes it to a file)
    script = ROOT / "examples" / "plot_02_two_axle_wagon.py"
    tree = ast.parse(script.read_text(encoding="utf-8"))
    text = next(n.value.value for n in tree.body if isinstance(n, ast.Assign)
                and getattr(n.targets[0], "id", "") == "DESCRIPTION")
    out[str(script)] = tomllib.loads(text)
    return out


def _leaves(tree, prefix=""):
    for key, value in tree.items():
        if isinstance(value, dict) and "value" in value:
            yield f"{prefix}{key}", value
        elif isinstance(value, dict):
            yield from _leaves(value, f"{prefix}{key}.")


def test_the_shipped_descriptions_are_in_si_already():
    """Every parameter of the built-in, test and gallery descriptions has a unit that pint reads
    and that is SI already: the conversion changes no value (and no unit but the spelling of none)."""
    files = _described_files()
    assert len(files) >= 5
    seen = set()
    for name, data in files.items():
        if data["vehicle"].get("parameters", "described") != "described":
            continue
        for dotted, p in _leaves(data.get("parameters", {})):
            value, unit = to_si(p["value"], p["unit"], f"{name}: parameter '{dotted}'")
            assert value == p["value"], (name, dotted, p)
            assert unit == (p["unit"] if p["unit"] not in ("", "1") else "-"), (name, dotted, p)
            seen.add(p["unit"])
    assert {"m", "kg", "kg m^2", "N/m", "N s/m", "-", "m/s^2", "Pa", "N"} <= seen
    # and the loaded descriptions hold the file's values
    for vehicle in ("cooperrider", "wickens_wheelset", TWO_AXLE):
        desc = load_description(vehicle)
        raw = tomllib.loads(Path(desc.source).read_text(encoding="utf-8"))
        flat = dict(_leaves(raw["parameters"]))
        for dotted, p in flat.items():
            node = desc.parameters
            for part in dotted.split("."):
                node = node[part]
            assert node == p["value"] and desc.units[dotted] == p["unit"]


def test_the_y25_schema_units_are_si():
    """The Y25 schema's own unit table (its values are bare SI numbers, units in the schema): every
    unit pint reads, each SI already."""
    from railhunt.vehicle.parameters import unit_table

    table = unit_table()
    assert table
    for key, unit in table.items():
        assert to_si(1.0, unit, key)[0] == 1.0, (key, unit)


# --- a description in mm, t and kN/m builds the model its SI twin builds ------------------------------------
def test_a_description_in_mm_t_and_kn_per_m_is_the_same_vehicle(tmp_path):
    from railhunt.vehicle.model import VehicleModel

    text = TWO_AXLE.read_text(encoding="utf-8")
    changes = {'half_wheelbase = { value = 4.0, unit = "m"': 'half_wheelbase = { value = 4000.0, unit = "mm"',
               'car_mass = { value = 10000.0, unit = "kg"': 'car_mass = { value = 10.0, unit = "t"',
               'k_lateral = { value = 5.0e5, unit = "N/m"': 'k_lateral = { value = 500.0, unit = "kN/m"',
               'table_dy = { value = 5.0e-5, unit = "m"': 'table_dy = { value = 0.05, unit = "mm"'}
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new)
    other = tmp_path / "two_axle_mm.toml"
    other.write_text(text, encoding="utf-8")
    a, b = VehicleModel(TWO_AXLE), VehicleModel(other)
    pb = b.description.parameters
    assert (pb["half_wheelbase"], pb["car_mass"], pb["k_lateral"]) == (4.0, 1.0e4, 5.0e5)
    assert b.description.units["half_wheelbase"] == "m" and b.description.units["car_mass"] == "kg"
    xa, xb = a.static_equilibrium(speed=30.0), b.static_equilibrium(speed=30.0)
    np.testing.assert_allclose(xb, xa, rtol=1e-12, atol=1e-15)
    x = a.place_wheelsets(xa, 4e-3)
    np.testing.assert_allclose(b.rhs(0.0, x, 30.0), a.rhs(0.0, x, 30.0), rtol=1e-12, atol=1e-9)


def test_a_bad_unit_is_refused_by_the_command(capsys, tmp_path):
    text = TWO_AXLE.read_text(encoding="utf-8").replace('k_lateral = { value = 5.0e5, unit = "N/m"',
                                                        'k_lateral = { value = 5.0e5, unit = "N/mn"')
    bad = tmp_path / "bad.toml"
    bad.write_text(text, encoding="utf-8")
    refused(capsys, "simulate", "--vehicle", bad, "--speed", 30, "--duration", 1, "--no-plots",
            "--out", tmp_path / "o", words=[str(bad), "parameter 'k_lateral'", "unit 'N/mn'"])
