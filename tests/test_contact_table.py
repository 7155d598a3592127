"""The contact table object (railhunt.contact.table): Hertz/Kalker columns, I/O, arrays, plot."""
import math
from pathlib import Path

import numpy as np
import pytest

from railhunt.contact.geometry import TrackGeometry
from railhunt.contact.table import (COLUMNS, NOMINAL_WHEEL_LOAD, POISSON, SHEAR_MODULUS,
                                    ContactTable, contact_table)
from railhunt.errors import RailhuntInputError
from railhunt.profiles import s1002, uic60
from test_geometry import conical_wheel, crowned_rail

TAN_GAMMA = 0.05


@pytest.fixture(scope="module")
def cone_table():
    return contact_table(conical_wheel(TAN_GAMMA), crowned_rail(), TrackGeometry(inclination=0),
                         y_max=3.0, dy=0.05, roll=False)


@pytest.fixture(scope="module")
def default_table():
    return contact_table(s1002(), uic60(inclination=0), TrackGeometry(), y_max=12.0, dy=0.05)


def test_defaults_are_the_issue_values():
    # issue 2 / model notes: N0 = 20 900 kg · 9.81 / 8 ≈ 25.6 kN, G = 8.0e10 Pa, ν = 0.28
    assert NOMINAL_WHEEL_LOAD == pytest.approx(25_628.6, abs=0.1)
    assert (SHEAR_MODULUS, POISSON) == (8.0e10, 0.28)


def test_hertz_columns_follow_the_curvatures(cone_table):
    # The cone's rolling-direction curvature is cos(γ)/r (Meusnier), its lateral curvature 0;
    # the crown's lateral curvature is 1/300 mm, its rolling-direction curvature 0. The table
    # must pass exactly these sums to hertz_semi_axes and creep_coefficients.
    from railhunt.contact.hertz import hertz_semi_axes
    from railhunt.contact.kalker import creep_coefficients

    t = cone_table
    young = 2 * SHEAR_MODULUS * (1 + POISSON)
    r = t["radius_left"] * 1e-3
    a, b = hertz_semi_axes(math.cos(math.atan(TAN_GAMMA)) / r, np.full(r.size, 1 / 0.3),
                           NOMINAL_WHEEL_LOAD, young, POISSON)
    np.testing.assert_allclose(t["a_left"], a * 1e3, rtol=1e-6)
    np.testing.assert_allclose(t["b_left"], b * 1e3, rtol=1e-6)
    f11, f22, f23, f33 = creep_coefficients(a, b, SHEAR_MODULUS, POISSON)
    np.testing.assert_allclose(t["f11_left"], f11, rtol=1e-5)
    np.testing.assert_allclose(t["f33_left"], f33, rtol=1e-5)
    # the lateral curvature 1/300 mm exceeds the longitudinal ~1/460 mm: the ellipse is
    # longer in the rolling direction (major axis along the smaller curvature, Timoshenko)
    assert np.all(t["a_left"] > t["b_left"])


def test_default_table_columns_are_complete(default_table):
    t = default_table
    for name in ("delta_r", "roll", "lift", "radius_left", "contact_angle_right", "a_left",
                 "b_right", "f11_left", "f22_right", "f23_left", "f33_right"):
        assert np.all(np.isfinite(t[name])), name
    assert np.all(t["a_left"] > 0) and np.all(t["b_left"] > 0)
    # Hertz ellipse of a wheel on a rail at 25.6 kN: semi-axes of a few mm
    assert 2.0 < np.median(t["a_left"]) < 8.0 and 1.0 < np.median(t["b_left"]) < 10.0


def test_cone_conicity_is_tan_gamma(cone_table):
    # Klingel: a linear Δr = 2 tan(γ) y gives the equivalent conicity tan γ at every amplitude
    # (EN 15302 Annex B for a cone), and Δr/(2y) = tan γ; 1e-4 is the quadrature's accuracy
    amps = np.array([0.5, 1.0, 2.0, 2.5])
    tan_ge, ratio = cone_table.conicity(amps)
    np.testing.assert_allclose(tan_ge, TAN_GAMMA, atol=1e-4)
    np.testing.assert_allclose(ratio, TAN_GAMMA, atol=1e-6)


def test_netcdf_roundtrip(default_table, tmp_path):
    path = default_table.save_netcdf(tmp_path / "table.nc")
    assert path.is_file() and not list(tmp_path.glob("*.tmp"))
    back = ContactTable.load_netcdf(path)
    np.testing.assert_array_equal(back.y, default_table.y)
    for name, *_ in COLUMNS:
        np.testing.assert_array_equal(back[name], default_table[name], err_msg=name)
    assert back.attrs["gauge_mm"] == 1435.0 and back.attrs["rolled"] == 1
    assert set(back.profiles) == {"wheel_left", "wheel_right", "rail_left", "rail_right"}
    np.testing.assert_array_equal(back.profiles["rail_left"].z, default_table.profiles["rail_left"].z)


def test_npz_roundtrip_equals_the_netcdf_one(default_table, tmp_path):
    """The cache's .npz archive gives back the same table as the documented netCDF file: columns,
    attributes and profiles; written atomically; a damaged archive is an input error."""
    back = ContactTable.load_npz(default_table.save_npz(tmp_path / "table.npz"))
    assert not list(tmp_path.glob("*.tmp"))
    ref = ContactTable.load_netcdf(default_table.save_netcdf(tmp_path / "table.nc"))
    np.testing.assert_array_equal(back.y, ref.y)
    for name, *_ in COLUMNS:
        np.testing.assert_array_equal(back[name], ref[name], err_msg=name)
    assert back.attrs == ref.attrs
    assert set(back.profiles) == set(ref.profiles)
    for which, prof in ref.profiles.items():
        assert back.profiles[which].name == prof.name
        np.testing.assert_array_equal(back.profiles[which].y, prof.y)
        np.testing.assert_array_equal(back.profiles[which].z, prof.z)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not an archive")
    with pytest.raises(RailhuntInputError, match="not a readable contact table archive"):
        ContactTable.load_npz(bad)


def test_xarray_units_and_long_names(default_table):
    ds = default_table.to_xarray()
    assert "y" in ds.coords and ds["y"].attrs["units"] == "mm"
    for name in ds.variables:
        assert ds[name].attrs.get("units"), name
        assert ds[name].attrs.get("long_name"), name
    assert ds["f23_left"].attrs["units"] == "N m" and ds["f33_right"].attrs["units"] == "N m^2"
    assert ds["contact_angle_left"].attrs["units"] == "rad"


def test_csv_roundtrip_and_column_names(default_table, tmp_path):
    path = default_table.to_csv(tmp_path / "table.csv")
    header = path.read_text().splitlines()[0].split(",")
    # issue 2, "Command line": the required columns, named exactly
    required = ["y_mm", "delta_r_mm", "roll_rad", "lift_mm"] + [
        f"{c}_{side}" for side in ("left", "right")
        for c in ("radius_mm", "contact_angle_rad", "wheel_contact_y_mm", "rail_contact_y_mm",
                  "a_mm", "b_mm", "f11_N", "f22_N", "f23_Nm", "f33_Nm2", "two_point")]
    assert header[:4] == required[:4]
    assert set(required) <= set(header)
    back = ContactTable.from_csv(path)
    np.testing.assert_array_equal(back.y, default_table.y)
    for name, *_ in COLUMNS:
        np.testing.assert_array_equal(back[name], default_table[name], err_msg=name)
    # the conicity only needs the CSV (r0 is a column)
    np.testing.assert_allclose(back.conicity([2.0])[0], default_table.conicity([2.0])[0], rtol=1e-6)


def test_loading_bad_files(tmp_path):
    with pytest.raises(RailhuntInputError):
        ContactTable.load_netcdf(tmp_path / "missing.nc")
    bad = tmp_path / "bad.csv"
    bad.write_text("y_mm,delta_r_mm\n0,0\n1,1\n")
    with pytest.raises(RailhuntInputError, match="lacks columns"):
        ContactTable.from_csv(bad)
    notnc = tmp_path / "x.nc"
    notnc.write_text("not netcdf")
    with pytest.raises(RailhuntInputError):
        ContactTable.load_netcdf(notnc)


def test_kernel_arrays_are_si_on_a_uniform_grid(default_table):
    k = default_table.kernel_arrays()
    for name, arr in k.items():
        assert arr.dtype == np.float64, name
        if arr.ndim:
            assert arr.flags["C_CONTIGUOUS"] and arr.shape == default_table.y.shape, name
    steps = np.diff(k["y"])
    assert np.allclose(steps, k["dy"], rtol=1e-9)
    assert k["y0"] == pytest.approx(-0.012) and k["dy"] == pytest.approx(5e-5)
    assert np.allclose(k["radius_left"], default_table["radius_left"] * 1e-3)
    assert 0.43 < k["radius_left"].min() and k["radius_left"].max() < 0.50
    np.testing.assert_array_equal(k["f11_right"], default_table["f11_right"])


def test_plot_returns_a_figure(default_table, tmp_path):
    from matplotlib.figure import Figure

    fig = default_table.plot()
    assert isinstance(fig, Figure)
    assert len(fig.axes) >= 7          # five column panels (+ lift twin) and two profile panels
    fig.savefig(tmp_path / "contact.png", dpi=50)
    assert (tmp_path / "contact.png").stat().st_size > 0


def test_bad_table_options():
    with pytest.raises(RailhuntInputError):
        contact_table(s1002(), uic60(0), TrackGeometry(), y_max=2.0, dy=-0.1)
    with pytest.raises(RailhuntInputError):
        contact_table(s1002(), uic60(0), TrackGeometry(), y_max=2.0, normal_load=-1.0)


def _curvature_sums(t, side, prefix=""):
    """Rolling-direction and lateral curvature sums [1/m] of a table's points, floored as
    contact_table's Notes say (Meusnier cos(δw)/r for the wheel, 0 for the rail)."""
    kx = np.cos(t[f"{prefix}wheel_contact_angle_{side}"]) / (t[f"{prefix}radius_{side}"] * 1e-3)
    ky = (t[f"{prefix}wheel_curvature_{side}"] + t[f"{prefix}rail_curvature_{side}"]) * 1e3
    return kx, np.maximum(ky, t.attrs["min_curvature_ratio"] * kx)


@pytest.mark.parametrize("prefix", ["", "second_"])
def test_hertz_constant_gives_the_hertz_approach_at_the_nominal_load(default_table, prefix):
    # issue 7 item 5: N = C δ^1.5 per point, so δ0 = (N0/C)^(2/3) must equal the approach
    # hertz.py computes at N0 from the same curvatures (Johnson, Contact Mechanics §4.2(b)),
    # and the second points' semi-axes are Hertz's at N0 as well.
    from railhunt.contact.hertz import hertz_penetration, hertz_semi_axes

    t = default_table
    young = 2 * SHEAR_MODULUS * (1 + POISSON)
    for side in ("left", "right"):
        have = np.isfinite(t[f"{prefix}radius_{side}"])
        assert have.sum() > (0 if prefix else t.y.size - 1)
        kx, ky = (k[have] for k in _curvature_sums(t, side, prefix))
        delta0 = hertz_penetration(kx, ky, NOMINAL_WHEEL_LOAD, young, POISSON) * 1e3    # [mm]
        c = t[f"{prefix}hertz_constant_{side}"][have]                                   # N/mm^1.5
        np.testing.assert_allclose((NOMINAL_WHEEL_LOAD / c) ** (2 / 3), delta0, rtol=1e-9)
        a, b = hertz_semi_axes(kx, ky, NOMINAL_WHEEL_LOAD, young, POISSON)
        np.testing.assert_allclose(t[f"{prefix}a_{side}"][have], a * 1e3, rtol=1e-9)
        np.testing.assert_allclose(t[f"{prefix}b_{side}"][have], b * 1e3, rtol=1e-9)
        assert np.all(np.isnan(t[f"{prefix}hertz_constant_{side}"][~have]))
    # a wheel on a rail at 25.6 kN: an approach of some hundredths of a millimetre
    assert 0.02 < np.median((NOMINAL_WHEEL_LOAD / t["hertz_constant_left"]) ** (2 / 3)) < 0.2


def test_lever_and_radius_put_the_point_on_the_wheel(default_table):
    # The contact point is (0, ±lever, −radius) in the wheelset frame: turned by the roll φ
    # and lifted to the axle height h = lift + r0 it must land on the tabulated contact point
    # (geometry module docstring, Y = y + Yw cos φ − Zw sin φ, Z = h + Yw sin φ + Zw cos φ).
    t = default_table
    phi, h = t["roll"], t["lift"] + t.nominal_radius
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        np.testing.assert_allclose(t[f"lever_{side}"], t[f"wheel_contact_y_{side}"] + 750.0, atol=1e-12)
        yw, zw = sgn * t[f"lever_{side}"], -t[f"radius_{side}"]
        np.testing.assert_allclose(t.y + yw * np.cos(phi) - zw * np.sin(phi), t[f"contact_Y_{side}"], atol=1e-9)
        # Z to 2e-5 mm: the roll is solved on the parabola-refined dense gaps, the height on
        # the exactly minimised ones, so each wheel may sit up to ~1e-5 mm off its rail
        np.testing.assert_allclose(h + yw * np.sin(phi) + zw * np.cos(phi), t[f"contact_Z_{side}"], atol=2e-5)


def test_kernel_arrays_carry_the_elastic_columns(default_table):
    k = default_table.kernel_arrays()
    t = default_table
    np.testing.assert_allclose(k["lever_left"], t["lever_left"] * 1e-3)
    # N/mm^1.5 → N/m^1.5: (1e3)^1.5; the same force for the same approach in either unit
    np.testing.assert_allclose(k["hertz_constant_left"] * (1e-4) ** 1.5, t["hertz_constant_left"] * 0.1 ** 1.5)
    np.testing.assert_array_equal(k["second_kind_right"], t["second_kind_right"])
    np.testing.assert_allclose(k["second_normal_gap_right"], t["second_normal_gap_right"] * 1e-3)


def test_a_vehicle_on_1_in_20_rails_has_the_contact_commands_conicity():
    """UIC60 at 1:20, whose gauge-side flank turns vertical there: a description's built-in rail
    (the exact head inclined, cut where the flank turns vertical) and `railhunt contact`'s (the
    upright head rotated by the track geometry, cut the same way) give one equivalent conicity."""
    from railhunt.contact.geometry import TrackGeometry
    from railhunt.contact.table import contact_table
    from railhunt.profiles import s1002, uic60
    from railhunt.vehicle.model import VehicleModel

    two_axle = Path(__file__).parent / "data" / "vehicles" / "two_axle.toml"
    model = VehicleModel(two_axle, parameters={"rail_inclination": 20.0})
    table = next(t for t in model.assembly.tables.values() if t is not None)
    cmd = contact_table(s1002(), uic60(inclination=0), TrackGeometry(inclination=20.0), y_max=12.0, dy=0.05)
    amps = [1.0, 2.0, 3.0]
    np.testing.assert_allclose(table.conicity(amps)[0], cmd.conicity(amps)[0], atol=2e-3)
    assert np.all(np.isfinite(table.conicity(amps)[0]))
