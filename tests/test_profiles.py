"""Tests of railhunt.profiles: the built-in S1002 and UIC60, profile files, the gauge point."""
import importlib
import re
from collections import defaultdict

import numpy as np
import pytest
from scipy.optimize import brentq, least_squares
from scipy.spatial import cKDTree

from railhunt.errors import RailhuntInputError
from railhunt.profiles import (Profile, builtin_profile, gauge_point, rail_crown, read_profile,
                               s1002, s1002_radius_increase, uic60)
from railhunt.profiles.io import MIN_FLANGE_DEPTH, profile_from_points

# the modules (the package exports functions of the same names)
s1002_mod = importlib.import_module("railhunt.profiles.s1002")
uic60_mod = importlib.import_module("railhunt.profiles.uic60")


@pytest.fixture(scope="module")
def wheel():
    return s1002()


@pytest.fixture(scope="module")
def rail40():
    return uic60(inclination=40)


@pytest.fixture(scope="module")
def rail0():
    return uic60(inclination=0)


def load_columns(path):
    """{name: (y, z)} [mm] from a multi-profile file with columns 'name y z' (tests only)."""
    cols = defaultdict(lambda: ([], []))
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        name, y, z = line.split()
        cols[name][0].append(float(y))
        cols[name][1].append(float(z))
    return {k: (np.array(y), np.array(z)) for k, (y, z) in cols.items()}


def normal_distance(qy, qz, py, pz):
    """Distance [mm] of points (qy, qz) to the polyline (py, pz), signed (+ above the curve)."""
    tree = cKDTree(np.column_stack([py, pz]))
    _, i = tree.query(np.column_stack([qy, qz]))
    i = np.clip(i, 1, len(py) - 2)
    best = np.full(len(qy), np.inf)
    sign = np.zeros(len(qy))
    for j in (i - 1, i):
        vy, vz = py[j + 1] - py[j], pz[j + 1] - pz[j]
        t = np.clip(((qy - py[j]) * vy + (qz - pz[j]) * vz) / (vy * vy + vz * vz), 0.0, 1.0)
        ey, ez = qy - py[j] - t * vy, qz - pz[j] - t * vz
        d = np.hypot(ey, ez)
        closer = d < best
        best[closer] = d[closer]
        sign[closer] = np.sign(vy * ez - vz * ey)[closer]
    return best * sign


# ----------------------------------------------------------------------------- S1002


def test_s1002_header_checks():
    # s1002_sections.txt header: F(-55) = 28.000 (flange height), F = 10 on the flange face at
    # S = -37.500 (flange thickness 32.5), F = 26 at S = -48.293 (qR = 10.79), section E slope
    # tan(70 deg). The header gives 3 decimals: tolerance half a unit of the last one, except
    # for S(F = 26): the formulas give -48.29382, so the header's -48.293 is truncated, not
    # rounded (F(-48.293) = 25.9995 does round to 26.000): tolerance one unit, 1e-3 mm.
    assert s1002_radius_increase(-55.0) == pytest.approx(28.0, abs=5e-4)
    s10 = brentq(lambda s: s1002_radius_increase(s) - 10.0, -40.0, -36.0)
    s26 = brentq(lambda s: s1002_radius_increase(s) - 26.0, -52.0, -45.0)
    assert s10 == pytest.approx(-37.5, abs=5e-4)
    assert s26 == pytest.approx(-48.293, abs=1e-3)
    assert s1002_radius_increase(-48.293) == pytest.approx(26.0, abs=5e-4)
    assert s10 - s26 == pytest.approx(10.79, abs=5e-3)  # qR, 2 decimals
    # flange face, section E: F = -AE - BE*S, so dz/dy = +BE (z = -F); tan 70 deg to 1e-9
    assert s1002_mod.S1002_COEFFICIENTS["BE"] == pytest.approx(np.tan(np.radians(70.0)), abs=1e-9)
    e_mid = 0.5 * (-38.426669071 - 39.764473993)
    assert s1002().slope(e_mid) == pytest.approx(np.tan(np.radians(70.0)), abs=1e-5)


def test_s1002_convention(wheel):
    # railhunt convention (docs/CONVENTIONS.md): y = S, z = -F, tape circle at the origin,
    # flange tip 28 mm below it at y = -55 (s1002_sections.txt)
    assert wheel.kind == "wheel"
    assert (wheel.y_min, wheel.y_max) == (-70.0, 60.0)
    assert wheel.height(0.0) == pytest.approx(0.0, abs=1e-9)
    assert wheel.height(-55.0) == pytest.approx(-28.0, abs=1e-5)
    yy, zz = wheel.dense
    assert yy[np.argmin(zz)] == pytest.approx(-55.0, abs=0.01)


def test_s1002_spline_reproduces_sections(wheel):
    # the brief: the spline follows the analytic sections to better than 1e-5 mm; within the
    # blend windows at S = -26 and -35 (the standard's own steps, see the next test) it stays
    # within half the step of each side's formula
    s = np.linspace(-70.0, 60.0, 130001)
    err = np.abs(wheel.height(s) + s1002_radius_increase(s))
    w = s1002_mod.BLEND_HALF_WIDTH
    f = s1002_mod._section_formula
    in_window = np.zeros(s.shape, bool)
    for b, field_side, flange_side in [(-26.0, "B", "C"), (-35.0, "C", "D")]:
        near = np.abs(s - b) < w
        in_window |= near
        step = abs(f(field_side, b) - f(flange_side, b))
        assert err[near].max() <= 0.5 * step + 1e-6
    assert err[~in_window].max() < 1e-5
    # the blended function itself is followed to < 1e-5 everywhere
    assert np.max(np.abs(wheel.height(s) + s1002_mod._profile_radius_increase(s))) < 1e-5


def test_s1002_flange_back_vertical_tangent(wheel):
    # arc H has a vertical tangent at S = -70 (F = AH + sqrt(BH^2 - (S + CH)^2)); the graded
    # nodes keep the spline on the root within 1e-5 mm down to 1e-12 mm from the end
    s = -70.0 + np.geomspace(1e-12, 1.0, 5001)
    assert np.max(np.abs(wheel.height(s) + s1002_radius_increase(s))) < 1e-5
    # curvature of arc H, 1/20.5 1/mm, just inside the end
    assert wheel.curvature(-69.9) == pytest.approx(1.0 / 20.5, rel=1e-3)


def test_s1002_section_steps_documented():
    # the standard's rounded coefficients leave steps at S = -26 (B/C) and -35 (C/D) of
    # 3.65e-5 and 1.18e-4 mm (written down in railhunt.profiles.s1002); all other
    # transitions are continuous to < 1e-7 mm
    f = s1002_mod._section_formula
    steps = {}
    secs = s1002_mod.S1002_SECTIONS
    for (a, _, b), (c, _, _) in zip(secs[:-1], secs[1:]):
        steps[b] = abs(f(a, b) - f(c, b))
    for b, step in steps.items():
        if b in s1002_mod.DISCONTINUOUS_BREAKPOINTS:
            assert 1e-5 < step < 1.2e-4
        else:
            assert step < 1e-7


def test_s1002_blend_has_no_spurious_curvature(wheel):
    # across the step at S = -35 the profile's curvature stays that of the neighbouring
    # sections (circle D: -1/13 1/mm, seen from below a crown); an unblended 1.2e-4 mm step in
    # one 0.025 mm interval would add ~0.2 1/mm there
    s = np.linspace(-35.6, -34.4, 1201)
    assert np.all(np.abs(wheel.curvature(s) + 1.0 / 13.0) < 1e-3)


def test_s1002_matches_manchester(wheel, reference_dir):
    # s1002_points_manchester.txt (CONTACT MBench_S1002_v3.prw): y_file = -S, z_file = F(S);
    # the brief's tolerance 1e-4 mm at every point (the file agrees with the sections to 1.6e-6)
    y_file, z_file = np.loadtxt(reference_dir / "s1002_points_manchester.txt", unpack=True)
    err = wheel.height(-y_file) - (-z_file)
    assert y_file.size > 390
    assert np.max(np.abs(err)) < 1e-4
    assert np.max(np.abs(s1002_radius_increase(-y_file) - z_file)) < 2e-6


def test_s1002_radius_increase_rejects_outside_range():
    with pytest.raises(RailhuntInputError, match="within"):
        s1002_radius_increase(-70.5)
    assert isinstance(s1002_radius_increase(0.0), float)


# ----------------------------------------------------------------------------- UIC60


def test_uic60_elements_match_header():
    # uic60_head_geometry.txt: centres (7.7000, 80.1348), (23.0162, 14.9090), tangent points
    # (10.500, 0.1838), (25.988, 2.2532), (36.000, 14.2598). Tolerance 5e-4 mm: the centres here
    # are derived from the tangent abscissae, which the file rounds to 1e-3 mm.
    el = uic60_mod.uic60_head_elements()
    c300, c80, c13 = el["centres"]
    p1, p2, p3 = el["tangent_points"]
    np.testing.assert_allclose(c80, [7.7000, 80.1348], atol=5e-4)
    np.testing.assert_allclose(c13, [23.0162, 14.9090], atol=5e-4)
    np.testing.assert_allclose(p1, [10.500, 0.1838], atol=5e-4)
    np.testing.assert_allclose(p2, [25.988, 2.2532], atol=5e-4)
    np.testing.assert_allclose(p3, [36.000, 14.2598], atol=5e-4)


def test_uic60_upright_header_statements(rail0):
    # uic60_head_geometry.txt: head width 72.00 mm (at the R13/flank tangent, 14.2598 below the
    # top); the point 14 mm below the top of the un-inclined rail at |y| = 35.984
    # (2 and 3 decimals: half a unit of the last one)
    assert rail_crown(rail0) == pytest.approx((0.0, 0.0), abs=1e-9)
    level = -14.2598
    y_g = brentq(lambda t: rail0.height(t) - level, -37.0, -30.0)
    y_f = brentq(lambda t: rail0.height(t) - level, 30.0, 37.0)
    assert y_f - y_g == pytest.approx(72.00, abs=5e-3)
    assert gauge_point(rail0) == pytest.approx(-35.984, abs=5e-4)
    np.testing.assert_allclose(rail0.height(np.array([-20.0, -5.0, 5.0, 20.0])),
                               rail0.height(np.array([20.0, 5.0, -5.0, -20.0])), atol=1e-9)


def test_uic60_inclined_origin_and_coverage(rail40):
    # origin at the highest point of the inclined rail; the head down to >= 40 mm below it on
    # both sides (the brief)
    y_top, z_top = rail_crown(rail40)
    assert abs(y_top) < 1e-6 and abs(z_top) < 1e-9
    assert rail40.z[0] <= -40.0 and rail40.z[-1] <= -40.0
    assert rail40.kind == "rail"


def test_uic60_inclined_axis_position():
    # uic60_head_geometry.txt: after canting 1:40 the highest point lies 7.49 mm to the field
    # side of the rail axis (MBench file: axis top at y = -7.4917, z = -0.0937 from the highest
    # point, z up). Exactly: 300 sin(atan(1/40)) = 7.4977 and 300 (1 - cos) = 0.0937 (R300
    # about the axis); the file's 7.4917 reflects its origin 0.006 mm off the crown (see
    # test_uic60_manchester_offset_is_lateral), hence the 0.01 mm tolerance of the brief.
    # _crown gives the highest point in the frame rotated about the axis top (0, 0)
    y_top, z_top = uic60_mod._crown(np.arctan(1.0 / 40.0))
    dy, dz = 0.0 - y_top, 0.0 - z_top
    assert dy == pytest.approx(-7.4917, abs=0.01)
    assert dz == pytest.approx(-0.0937, abs=5e-4)


def test_uic60_matches_manchester(rail40, reference_dir):
    # uic60_points_manchester_canted_1in40.txt (CONTACT MBench_UIC60_v3.prr): inclined 1:40,
    # origin at its highest point, z DOWN, y < 0 gauge side. Tolerance 0.01 mm (the brief).
    # Distances are measured normal to the curve: on the gauge flank the inclined head has
    # dz/dy ~ 40, so a height difference at the file's y multiplies any lateral difference by
    # 40 (a 0.006 mm lateral origin difference shows as 0.24 mm in height) and says nothing
    # about the shape. Heights are compared too, where the surface is flatter than 45 deg.
    y_file, d_file = np.loadtxt(reference_dir / "uic60_points_manchester_canted_1in40.txt", unpack=True)
    z_file = -d_file
    yy = np.linspace(rail40.y_min, rail40.y_max, 300001)
    # a polyline on the spline, refined where steep: the spline's own nodes plus a fine grid
    py = np.union1d(yy, rail40.y)
    dist = normal_distance(y_file, z_file, py, rail40.height(py))
    assert np.max(np.abs(dist)) < 0.01
    flat = np.abs(rail40.slope(y_file)) <= 1.0
    assert flat.sum() > 200  # the running surface: not a reference value, only "not empty"
    assert np.max(np.abs(rail40.height(y_file[flat]) - z_file[flat])) < 0.01


def test_uic60_manchester_offset_is_lateral(reference_dir):
    # The remaining difference to the Manchester points (max 0.006 mm) is a rigid lateral shift
    # of the file's origin from the exact crown: fitting a shift (dy, dz) and a rotation leaves
    # < 1e-4 mm (the file's points carry 8 digits; the arcs were fitted to them to 6e-7 mm) and
    # no rotation (the inclination is exactly atan(1/40)).
    y_file, d_file = np.loadtxt(reference_dir / "uic60_points_manchester_canted_1in40.txt", unpack=True)
    z_file = -d_file
    py, pz = uic60_mod.uic60_points(40, step=0.005)

    def residual(p):
        c, s = np.cos(p[2]), np.sin(p[2])
        return normal_distance(c * y_file - s * z_file + p[0], s * y_file + c * z_file + p[1], py, pz)

    fit = least_squares(residual, [0.0, 0.0, 0.0], x_scale=[1.0, 1.0, 1e-3])
    dy, dz, dalpha = fit.x
    assert np.max(np.abs(fit.fun)) < 1e-4
    assert abs(dalpha) < 1e-6
    assert abs(dz) < 1e-4
    assert 0.003 < -dy < 0.01  # the file is 0.006 mm to the field side of the exact crown


def test_uic60_spline_follows_arcs(rail40):
    # the spline through the 0.025 mm nodes follows the exact arcs and flanks to < 1e-5 mm
    py, pz = uic60_mod.uic60_points(40, step=0.01)
    yy = np.union1d(np.linspace(rail40.y_min, rail40.y_max, 200001), rail40.y)
    dist = normal_distance(py[1:-1], pz[1:-1], yy, rail40.height(yy))
    assert np.max(np.abs(dist)) < 1e-5


def test_uic60_gauge_point_1in40(rail40):
    # uic60_points_manchester_canted_1in40.txt header (CONTACT doc/fig/plot_initcp.m): the
    # gauge point 14 mm below the highest point at y = -43.031; uic60_head_geometry.txt:
    # 43.03-43.04 mm to the gauge side. Tolerance 0.01 mm (the brief); the exact crown used here
    # lies 0.006 mm field side of that file's origin, so the value here is -43.0385.
    g = gauge_point(rail40)
    assert g == pytest.approx(-43.031, abs=0.01)
    assert rail40.height(g) == pytest.approx(-14.0, abs=1e-9)
    assert gauge_point(rail40, depth=10.0) > g


@pytest.mark.parametrize("bad", [5, 9.9, -40, float("nan"), "steep"])
def test_uic60_rejects_bad_inclination(bad):
    with pytest.raises(RailhuntInputError, match="inclination"):
        uic60(inclination=bad)


@pytest.mark.parametrize("n", [20, 15, 10])
def test_uic60_at_1_in_20_and_steeper_is_cut_where_its_flank_turns_vertical(n):
    """At 1:20 the head's 1:20 gauge-side flank is vertical, steeper it overhangs: the head is kept
    down to where it stops being a function z(y), still below the gauge point (as
    contact.geometry.incline_profile cuts a rotated rail), so a vehicle on 1:20 track has a rail."""
    r = uic60(inclination=n)
    assert np.all(np.diff(r.y) > 0)
    g = gauge_point(r)
    assert r.height(g) == pytest.approx(-14.0, abs=1e-9)
    full = uic60_mod.inclined_head_points(np.arctan(1.0 / n))
    assert r.y.size < full[0].size and np.min(r.z) <= -14.0


def test_uic60_inclination_direction():
    # the top leans towards the track centre (negative y): the highest point moves to the
    # field side of the axis, so the gauge point lies further from it than upright
    r30 = uic60(inclination=30)
    assert gauge_point(r30) < gauge_point(uic60(inclination=0))
    y_top, _ = uic60_mod._crown(np.arctan(1 / 30))
    assert y_top > 0  # rotated about the axis top, the crown is on the field side


def test_gauge_point_errors(wheel, rail40):
    with pytest.raises(RailhuntInputError, match="rail"):
        gauge_point(wheel)
    with pytest.raises(RailhuntInputError, match="reach"):
        gauge_point(rail40, depth=60.0)
    with pytest.raises(RailhuntInputError, match="positive"):
        gauge_point(rail40, depth=-1.0)


# ----------------------------------------------------------------------------- files


def write(tmp_path, text, name="p.txt"):
    path = tmp_path / name
    path.write_text(text)
    return path


def s1002_text(sep=" ", step=1.0, reverse=False):
    s = np.arange(-70.0, 60.0 + 1e-9, step)
    if reverse:
        s = s[::-1]
    lines = ["# S1002 test file", ""] + [f"{a:.6f}{sep}{-s1002_radius_increase(a):.9f}" for a in s]
    return "\n".join(lines) + "\n"


def test_read_profile_wheel(tmp_path):
    path = write(tmp_path, s1002_text(step=0.5), "s1002_pts.txt")
    p = read_profile(path, "wheel")
    assert isinstance(p, Profile) and p.kind == "wheel" and p.name == "s1002_pts"
    assert p.source == str(path)
    assert p.height(-55.0) == pytest.approx(-28.0, abs=1e-3)


def test_read_profile_comma_and_reversed(tmp_path):
    a = read_profile(write(tmp_path, s1002_text(sep=", "), "a.txt"), "wheel", name="A")
    b = read_profile(write(tmp_path, s1002_text(sep=",", reverse=True), "b.txt"), "wheel")
    assert a.name == "A"
    np.testing.assert_allclose(a.y, b.y)
    np.testing.assert_allclose(a.z, b.z)


def test_read_profile_rail_and_smoothing(tmp_path, rail40):
    y, z = rail40.y[::20], rail40.z[::20]
    text = "\n".join(f"{a} {b}" for a, b in zip(y, z))
    p = read_profile(write(tmp_path, text), "rail", smoothing=1e-6)
    assert p.smoothing == 1e-6
    assert gauge_point(p) == pytest.approx(gauge_point(rail40), abs=0.01)


def one_line_error(excinfo, *words):
    msg = str(excinfo.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg
    return msg


def test_read_profile_missing(tmp_path):
    path = tmp_path / "nope.txt"
    with pytest.raises(RailhuntInputError) as e:
        read_profile(path, "wheel")
    one_line_error(e, str(path), "not found")


def test_read_profile_unreadable(tmp_path):
    with pytest.raises(RailhuntInputError) as e:
        read_profile(tmp_path, "wheel")  # a directory
    one_line_error(e, str(tmp_path), "cannot read")


@pytest.mark.parametrize("bad_line", ["1.0", "1.0 2.0 3.0", "abc 2.0", "1.0;2.0;3.0"])
def test_read_profile_bad_line(tmp_path, bad_line):
    lines = s1002_text().splitlines()
    lines.insert(5, bad_line)
    path = write(tmp_path, "\n".join(lines))
    with pytest.raises(RailhuntInputError) as e:
        read_profile(path, "wheel")
    one_line_error(e, str(path), "line 6", "two numbers")


@pytest.mark.parametrize("header, sep", [("y z", " "), ("y_mm,z_mm", ","), ("lateral [mm]; height [mm]", ";")])
def test_read_profile_accepts_one_header_line(tmp_path, header, sep):
    # issue 8 item 10: files of other tools start with a line of column names
    plain = read_profile(write(tmp_path, s1002_text(), "plain.txt"), "wheel")
    lines = s1002_text(sep=sep).splitlines()
    lines.insert(2, header)                      # after the comment and the blank line
    p = read_profile(write(tmp_path, "\n".join(lines), "header.txt"), "wheel")
    np.testing.assert_array_equal(p.y, plain.y)
    np.testing.assert_array_equal(p.z, plain.z)
    # only the first line that is not a comment may be text
    lines.insert(4, "more text")
    with pytest.raises(RailhuntInputError) as e:
        read_profile(write(tmp_path, "\n".join(lines), "two.txt"), "wheel")
    one_line_error(e, "line 5", "two numbers")


def test_read_profile_z_down(tmp_path, rail0):
    # issue 8 item 10: z pointing down (a wheel's radius increase, a rail's depth) is read with
    # z_down; without it the file is refused, and the error says the z seems to point down
    s = np.arange(-70.0, 60.0 + 1e-9, 1.0)
    up = read_profile(write(tmp_path, s1002_text(), "up.txt"), "wheel")
    down = write(tmp_path, "\n".join(f"{a} {s1002_radius_increase(a)}" for a in s), "down.txt")
    p = read_profile(down, "wheel", z_down=True)
    np.testing.assert_allclose(p.z, up.z, atol=1e-9)
    assert "z down" in p.source
    with pytest.raises(RailhuntInputError) as e:
        read_profile(down, "wheel")
    one_line_error(e, "no wheel flange", "z seems to point down")
    rail = write(tmp_path, "\n".join(f"{a} {-b}" for a, b in zip(rail0.y[::25], rail0.z[::25])), "rail.txt")
    np.testing.assert_allclose(read_profile(rail, "rail", z_down=True).z, rail0.z[::25])
    with pytest.raises(RailhuntInputError) as e:
        read_profile(rail, "rail")
    one_line_error(e, "crown", "z seems to point down")


def test_read_profile_too_few_points(tmp_path):
    path = write(tmp_path, "# few\n" + "\n".join(f"{i} {-i}" for i in range(9)))
    with pytest.raises(RailhuntInputError) as e:
        read_profile(path, "rail")
    one_line_error(e, str(path), "at least 10 points", "got 9")


def test_read_profile_non_finite(tmp_path):
    lines = s1002_text().splitlines()
    lines[10] = "-60.0 nan"
    path = write(tmp_path, "\n".join(lines))
    with pytest.raises(RailhuntInputError) as e:
        read_profile(path, "wheel")
    one_line_error(e, str(path), "non-finite")


def test_read_profile_non_monotonic(tmp_path):
    lines = s1002_text().splitlines()
    lines[20], lines[21] = lines[21], lines[20]
    path = write(tmp_path, "\n".join(lines))
    with pytest.raises(RailhuntInputError) as e:
        read_profile(path, "wheel")
    one_line_error(e, str(path), "strictly increasing")


def test_read_profile_wheel_without_flange(tmp_path):
    # tread only (from S = -30), z downwards (radius increase), and mirrored (flange at y > 0)
    s = np.arange(-30.0, 60.0, 1.0)
    cases = {
        "tread.txt": (s, -s1002_radius_increase(s)),
        "zdown.txt": (np.arange(-70.0, 60.0, 1.0), s1002_radius_increase(np.arange(-70.0, 60.0, 1.0))),
        "mirror.txt": (-np.arange(-70.0, 60.0, 1.0)[::-1],
                       -s1002_radius_increase(np.arange(-70.0, 60.0, 1.0))[::-1]),
    }
    for name, (y, z) in cases.items():
        path = write(tmp_path, "\n".join(f"{a} {b}" for a, b in zip(y, z)), name)
        with pytest.raises(RailhuntInputError) as e:
            read_profile(path, "wheel")
        one_line_error(e, str(path), "no wheel flange")


def test_read_profile_rail_without_crown(tmp_path, rail0):
    y, z = rail0.y[::25], rail0.z[::25]
    half = y >= 0.0
    cases = {
        "half.txt": (y[half], z[half]),  # highest point at the end
        "zdown.txt": (y, -z),  # z positive down: 'highest' at the flank ends
        "two.txt": (y, np.where(np.abs(y) < 15.0, -np.abs(np.abs(y) - 8.0) * 0.01, z)),  # two crowns
    }
    for name, (yy, zz) in cases.items():
        path = write(tmp_path, "\n".join(f"{a} {b}" for a, b in zip(yy, zz)), name)
        with pytest.raises(RailhuntInputError) as e:
            read_profile(path, "rail")
        one_line_error(e, str(path), "crown")


def test_builtin_profiles_pass_the_file_checks(wheel, rail40, rail0):
    # the built-ins satisfy what read_profile demands of a file (flange, single crown)
    from railhunt.profiles.io import check_rail_crown, check_wheel_flange

    check_wheel_flange(wheel.y, wheel.z, "S1002")
    for r in (rail40, rail0):
        check_rail_crown(r.y, r.z, "UIC60")


def test_read_profile_bad_kind(tmp_path):
    with pytest.raises(RailhuntInputError, match="kind"):
        read_profile(write(tmp_path, s1002_text()), "axle")


def test_builtin_profile(tmp_path):
    assert builtin_profile("S1002", "wheel").name == "S1002"
    r = builtin_profile("uic60", "rail", inclination=0)
    assert gauge_point(r) == pytest.approx(-35.984, abs=5e-4)
    with pytest.raises(RailhuntInputError, match="is a wheel"):
        builtin_profile("s1002", "rail")
    path = write(tmp_path, s1002_text(), "mine.txt")
    assert builtin_profile(str(path), "wheel").name == "mine"
    with pytest.raises(RailhuntInputError, match="not found"):
        builtin_profile("s1003", "wheel")


# ----------------------------------------------------------------------------- UIC 519 / EN 15302


@pytest.fixture(scope="module")
def uic519(reference_dir):
    # en15302/profiles_uic519.txt: wheels RUIC519A/B/H/I, rail SUIC519A, columns 'name y z'
    return load_columns(reference_dir / "en15302" / "profiles_uic519.txt")


@pytest.mark.parametrize("name", ["RUIC519A", "RUIC519B", "RUIC519H", "RUIC519I"])
def test_uic519_wheels_load_and_pass_flange_check(uic519, name, tmp_path):
    # profiles_uic519.txt header: y -70 .. 65, origin at the tape circle, z up; flange equal
    # to S1002's (28 mm high, at y = -55)
    y, z = uic519[name]
    p = profile_from_points(y, z, "wheel", name, "profiles_uic519.txt")
    assert (p.y_min, p.y_max) == (-70.0, 65.0)
    assert p.z.min() == pytest.approx(-28.0, abs=1e-4) and p.z.min() <= -MIN_FLANGE_DEPTH
    assert p.height(0.0) == pytest.approx(0.0, abs=1e-3)
    # the flange equals S1002's (header): within the file's sampling error on the flange face
    s = np.linspace(-60.0, -40.0, 201)
    assert np.max(np.abs(p.height(s) + s1002_radius_increase(s))) < 0.01
    # and through the file reader
    path = write(tmp_path, "\n".join(f"{a} {b}" for a, b in zip(y, z)), f"{name}.txt")
    assert read_profile(path, "wheel").name == name


def test_uic519_rail_loads_with_gauge_point(uic519):
    # reference/README.md: the SUIC519A rail's highest point is at z = +0.492, its gauge point
    # (14 mm below it) at y = -32.403 (3 decimals: +-5e-4; the header's -32.5 is the file
    # origin's offset)
    y, z = uic519["SUIC519A"]
    r = profile_from_points(y, z, "rail", "SUIC519A", "profiles_uic519.txt")
    assert rail_crown(r)[1] == pytest.approx(0.492, abs=5e-4)
    assert gauge_point(r) == pytest.approx(-32.403, abs=5e-4)


def test_uic519_rail_is_uic60_at_1in20(uic519):
    # profiles_uic519.txt header: SUIC519A equals UIC60 inclined 1:20 (rms 0.004 mm against the
    # Manchester points). Against the exact arcs rotated by atan(1/20) (not available as a
    # Profile: the gauge flank is vertical there), after a rigid shift of the origin.
    y, z = uic519["SUIC519A"]
    py, pz = uic60_mod.inclined_head_points(np.arctan(1.0 / 20.0), step=0.005)
    fit = least_squares(lambda p: normal_distance(y + p[0], z + p[1], py, pz), [-14.35, -0.492])
    rms = np.sqrt(np.mean(fit.fun**2))
    assert rms < 0.01


def test_profile_file_format_is_documented():
    # issue 8 item 10: the profile file format (axes, origin, units) is documented and the
    # documentation links to it (the site's theory section and the README); the page must state
    # each convention read_profile relies on
    from conftest import REPO

    assert "docs/profiles.md" in (REPO / "README.md").read_text()
    assert re.search(r"^profiles$", (REPO / "docs" / "index.md").read_text(), re.M), "profiles not in the toctree"
    text = (REPO / "docs" / "profiles.md").read_text()
    for phrase in ("millimetres", "positive towards the field side", "tape circle", "**up**",
                   "header", "--wheel-z-down", "gauge point", "14 mm", "free play"):
        assert phrase in text, phrase
