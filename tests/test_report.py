"""The report page: every figure loads, partial reports speak only of what they computed, the header
says what produced it (issue 8, items 2 and 9 and the report header); one report for every vehicle
(issue 25, items 1, 2 and 5): the same builder, sections, header and numbers on the Y25 and on a
user's own vehicle file."""
import json
import math
import re
import subprocess
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from railhunt import __version__  # noqa: E402
from railhunt.errors import RailhuntInputError  # noqa: E402
from railhunt.report import builder, page, seed  # noqa: E402
from railhunt.report.sections import SECTIONS, report_sections  # noqa: E402
from railhunt.report.check import find_chromium, image_sources, missing_images, render  # noqa: E402
from railhunt.vehicle.parameters import load_parameters  # noqa: E402
from test_cli_contact import assert_one_line_error, run  # noqa: E402

TWO_AXLE = Path(__file__).parent / "data" / "vehicles" / "two_axle.toml"


@pytest.fixture(scope="module")
def y25():
    from railhunt.vehicle.wagon import WagonModel

    return WagonModel(load_parameters())


@pytest.fixture(scope="module")
def two_axle():
    from railhunt.vehicle.model import VehicleModel

    return VehicleModel(TWO_AXLE)

# captions of the kind that broke the hand-written converter: "(" inside the caption, brackets, pipes
CAPTIONS = ["Contact geometry table (Δr, contact angles, roll, Hertz axes, f11, contact points)",
            "Ramp down from the limit cycle at 30 m/s (paper Figs. 12–13)",
            "Lyapunov exponents [1/s] versus speed; max |y| per body",
            "Plain caption"]


def _png(path):
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1], [0, 1])
    fig.savefig(path)
    plt.close(fig)


@pytest.fixture()
def synthetic_report(tmp_path, y25):
    """A report written by the real writer from sections with figures, tables and an error trace."""
    sections = []
    for k, cap in enumerate(CAPTIONS):
        name = f"fig{k}.png"
        _png(tmp_path / name)
        s = page.Section(f"Section {k}", text=[f"Paragraph with **bold** and `code` {k}."],
                          figures=[(name, cap)], tables=[(["V [m/s]", "max |y| [mm]"], [["25", "1.5"]])])
        sections.append(s)
    sections[-1].text.append("<pre>Traceback (most recent call last):\n  x &lt; y\n</pre>")
    res = page.ReportResult(tmp_path, sections, {"conicity": {2.0: 0.2}}, 12.0, complete=False)
    builder.write_report(res, y25)
    return tmp_path / "report.html"


def test_every_image_of_the_page_is_a_file(synthetic_report):
    srcs = image_sources(synthetic_report)
    assert srcs == [f"fig{k}.png" for k in range(len(CAPTIONS))]
    assert missing_images(synthetic_report) == []
    page = synthetic_report.read_text()
    for cap in CAPTIONS:                       # the caption survives as alt text and as the caption line
        assert page.count(cap.replace("|", "|")) >= 1
    assert page.count("<table>") == len(CAPTIONS) + 3      # sections, comparison, parameters, wall times
    assert "<pre>Traceback" in page


def test_missing_image_is_found(synthetic_report):
    (synthetic_report.parent / "fig2.png").unlink()
    assert missing_images(synthetic_report) == ["fig2.png"]


@pytest.mark.skipif(find_chromium() is None, reason="headless Chromium not installed")
def test_chromium_loads_every_image(synthetic_report):
    (synthetic_report.parent / "fig1.png").unlink()
    shot = synthetic_report.with_name("shot.png")
    r = render(synthetic_report, find_chromium(), screenshot=shot)
    assert r["images"] == len(CAPTIONS)
    assert r["broken"] == ["fig1.png"]           # the browser itself reports the one that is gone
    assert shot.is_file() and shot.stat().st_size > 10_000
    assert r["height"] > 1000


def test_header_names_version_date_commit_and_parameters(tmp_path):
    rows = dict(page.provenance(None))
    assert rows["railhunt"] == __version__
    assert re.match(r"\d{4}-\d\d-\d\d \d\d:\d\d", rows["date"])
    assert "embedded" in rows["parameter file"]
    in_git = subprocess.run(["git", "-C", str(Path(page.__file__).parent), "rev-parse", "HEAD"],
                            capture_output=True).returncode == 0
    assert ("commit" in rows) == in_git
    f = tmp_path / "p.toml"
    assert dict(page.provenance(f))["parameter file"] == str(f.resolve())


def test_unknown_section_is_an_error_listing_the_valid_ones(tmp_path):
    proc = run("report", "--sections", "foo", "--out", tmp_path / "r")
    assert_one_line_error(proc, "'foo'", *SECTIONS)
    assert not (tmp_path / "r").exists()
    with pytest.raises(RailhuntInputError, match="valid sections"):
        report_sections(["contact", "chaso"])
    assert report_sections(["frequency"]) == {"frequency", "sweep"}   # it needs the sweep
    assert report_sections(["continuation"]) == {"continuation", "critical"}   # it starts from a cycle found
    assert report_sections(["run25"]) == {"run"}                      # the former name still works
    # the same sections for every vehicle: a described one refuses a wrong name the same way
    proc = run("report", "--vehicle", TWO_AXLE, "--sections", "linear", "--out", tmp_path / "r2")
    assert_one_line_error(proc, "'linear'", *SECTIONS)
    assert not (tmp_path / "r2").exists()


def test_partial_report_speaks_only_of_what_it_computed(y25, two_axle):
    n = {"conicity": {1.0: 0.1, 2.0: 0.2}}
    rows = seed.comparison_rows(n)
    assert [r[0] for r in rows] == ["equivalent conicity at 2 mm"]
    assert seed.differences(n) == ""
    res = page.ReportResult(Path("."), [page.Section("Contact geometry")], n, 1.0, complete=False)
    md = builder._markdown(res, y25)
    from railhunt.report.seed import SEED_TITLE

    assert SEED_TITLE in md                  # the seed is cited by its title, which names critical speeds
    for word in ("chaos", "divergence", "saddle", "hunting", "critical speed"):
        assert word not in md.replace(SEED_TITLE, "").lower(), word
    assert "Partial report (Contact geometry)" in md
    assert "seed" not in md.lower()          # the paper is "the paper" or named (issue 29), the wagon too
    # and a computed "none found" still says so
    n2 = {"chaos_from_m_s": float("nan"), "divergence": "dt 5e-05 s: none up to 57 m/s"}
    assert any("none found" in r[1] for r in seed.comparison_rows(n2))
    assert "periodic hunting" in seed.differences(n2)
    # the paper's table belongs to the seed's wagon, by its description ([vehicle] reference), not
    # to the vehicle's name: a user's vehicle with the same numbers gets none
    assert builder.is_seed(y25) and not builder.is_seed(two_axle)
    md2 = builder._markdown(page.ReportResult(Path("."), [page.Section("Contact geometry")], n, 1.0,
                                               complete=False), two_axle)
    assert SEED_TITLE not in md2 and "paper" not in md2.lower()
    assert "description: " in md2 and "two_axle.toml" in md2 and "parameter file" not in md2
    assert "| car_mass | 10000.0 | kg | assumption:" in md2          # its parameters with unit and source
    assert "parameter file: embedded default" in md


def test_differences_follow_the_order_of_the_speeds():
    """The corrected wagon goes from rest straight to the flange cycle: the seed's jump at 24.1 m/s is then
    compared with the onset, and the fold of the tread cycle is not called a band of coexistence."""
    n = {"nonlinear_critical_speed_m_s": 17.2, "hunting_onset_m_s": 25.97, "linear_critical_speed_m_s": 39.77,
         "saddle_node_upper_m_s": 52.9}
    text = seed.differences(n)
    assert "straight to the flange cycle at 26.0 m/s" in text and "is left for the flange cycle above 52.9 m/s" in text
    assert "band of" not in text
    seed_like = dict(n, hunting_onset_m_s=20.9, saddle_node_upper_m_s=24.1, linear_critical_speed_m_s=float("nan"))
    assert "a band of 6.9 m/s" in seed.differences(seed_like)


def test_contact_section_report_renders(tmp_path, y25):
    """The real build, one section: its figure is on the page and in the folder."""
    res = builder.build_report(y25, tmp_path, sections=["contact"])
    assert [s.title for s in res.sections] == ["Contact geometry"] and not res.sections[0].error
    page = tmp_path / "report.html"
    assert image_sources(page) == ["contact.png"] and missing_images(page) == []
    md = (tmp_path / "report.md").read_text()
    assert "chaos" not in md.lower() and "ok:" not in md
    assert np.isfinite(res.numbers["conicity"][2.0])
    # the built-in UIC60 comes inclined (its table's geometry says 0): the page gives the track's 1:40
    assert "rail inclination 1:40" in md and "1:0" not in md
    # where the time went: each section's wall time in numbers.json and at the foot of the page
    numbers = json.loads((tmp_path / "numbers.json").read_text())
    assert numbers["section_wall_s"]["Contact geometry"] == pytest.approx(res.sections[0].wall_s)
    assert numbers["wall_s"] >= numbers["section_wall_s"]["Contact geometry"]
    # the sections finish in any order on two threads: the file's keys are sorted, so that two
    # reports of the same vehicle differ only where their numbers do
    assert list(numbers) == sorted(numbers)
    assert md.rstrip().splitlines()[-1].startswith("| whole report |")


def test_no_report_time_is_typed_by_hand():
    """The report's wall time is measured by each report (its foot and numbers.json), not quoted
    from an earlier machine (issue 29: the README's and --help's typed minutes went stale)."""
    page = (Path(__file__).resolve().parents[1] / "docs" / "report.md").read_text()
    help_text = " ".join(run("report", "--help").stdout.split())
    for text in (page, help_text):
        assert not re.search(r"\d+(\.\d+)? min(utes)? on 2 cores", text)
    assert "numbers.json" in help_text


def _snlc_branch(max_points):
    """The subcritical Hopf normal form r' = μr + r³ − r⁵ followed down from its stable cycle at
    μ = −0.1 (fold of cycles at μ = −1/4)."""
    from railhunt.dynamics.continuation import continue_periodic_orbits
    from railhunt.dynamics.periodic import ShootingProblem, coordinate_section, find_periodic_orbit
    from railhunt.dynamics.systems import hopf_snlc_rhs
    from railhunt.dynamics.systems_periodic import hopf_snlc_jac

    pb = ShootingProblem(hopf_snlc_rhs, lambda mu: (mu, 0.0, 0.0, 1.0), 2, coordinate_section(2, 1, 0.0),
                         n_steps=1000, jac=hopf_snlc_jac, parameter_name="speed", parameter_unit="m/s")
    orb = find_periodic_orbit(pb, np.array([0.95, 0.0]), 6.0, -0.1)
    return continue_periodic_orbits(pb, orb, direction=-1, ds=0.05, ds_max=0.1, p_min=-0.3, p_max=0.05,
                                    max_points=max_points)


def test_branch_section_reports_the_fold_against_the_reference():
    # the subcritical Hopf normal form r' = μr + r³ − r⁵ has its fold of cycles at μ = −1/4 (closed
    # form); the section gives it with its difference to a reference and the stop reason
    from railhunt.report.branch import branch_section

    br = _snlc_branch(80)
    sec = branch_section(br, start="the stable cycle at μ = −0.1", reference=(-0.2, "a made-up reference"))
    n = sec["numbers"]
    assert n["lowest_fold_m_s"] == pytest.approx(-0.25, abs=1e-6)
    assert n["fold_minus_reference_m_s"] == pytest.approx(-0.05, abs=1e-6)
    assert n["orbits"] == len(br.points) and n["residual_max"] < 1e-8
    text = " ".join(sec["text"])
    assert "Lowest fold -0.25 m/s (located)" in text and "-0.05 m/s" in text
    kinds = [row[0] for row in sec["tables"][-1][1]]
    assert "fold" in kinds and "hopf" in kinds
    # a branch cut short before its fold says so, with where it stopped
    short = _snlc_branch(3)
    sec = branch_section(short, start="the stable cycle", reference=(-0.2, "a made-up reference"))
    assert "has no fold" in " ".join(sec["text"]) and len(sec["tables"][0][1]) == 3


def test_stability_loss_section_gives_the_first_bifurcation_against_the_reference():
    # floquet_test_rhs has the multipliers e^((μ − μ_ns)T ± iνT) in closed form: a torus
    # bifurcation at μ_ns with the angle νT; the section gives it as where the branch first loses
    # its stability, with its difference to a reference (the small cycle's beside the second
    # saddle node in the report)
    from railhunt.dynamics.continuation import continue_periodic_orbits
    from railhunt.dynamics.periodic import ShootingProblem, coordinate_section, find_periodic_orbit
    from railhunt.dynamics.systems_periodic import floquet_test_rhs
    from railhunt.report.branch import stability_loss_section

    mu_pd, mu_ns, nu, omega = 1.2, 0.6, 0.3, 1.0
    pb = ShootingProblem(floquet_test_rhs, lambda mu: (mu, mu_pd, mu_ns, nu, omega), 6, coordinate_section(6, 1, 0.0),
                         n_steps=1000, fd="central", parameter_name="speed", parameter_unit="m/s")
    orb = find_periodic_orbit(pb, np.array([1.0, 0.01, 0.0, 0.0, 0.0, 0.0]), 6.0, 0.0)
    br = continue_periodic_orbits(pb, orb, direction=1, ds=0.05, ds_max=0.3, p_min=-0.1, p_max=1.0, max_points=60)
    sec = stability_loss_section(br, start="the stable cycle at 0", reference=(0.7, 0.05, "a made-up reference"))
    n = sec["numbers"]
    assert n["stability_lost_by"] == "torus" and n["stability_lost_m_s"] == pytest.approx(mu_ns, abs=1e-6)
    text = " ".join(sec["text"])
    angle = math.degrees(nu * 2 * math.pi / omega)
    assert f"It loses its stability at 0.60 m/s: a complex pair through the unit circle at ±{angle:.0f}° (located)" in text
    assert "a made-up reference: 0.70 ± 0.05 m/s (-0.10 m/s)" in text and n["folds_m_s"] == []
    # a branch that stays stable says so
    short = continue_periodic_orbits(pb, orb, direction=1, ds=0.05, ds_max=0.1, p_min=-0.1, p_max=1.0, max_points=3)
    assert "keeps its stability" in " ".join(stability_loss_section(short, start="the stable cycle")["text"])


def test_stability_loss_at_a_saddle_node_of_cycles():
    # r' = μr + r³ − r⁵: the stable cycle followed down loses its stability at the fold μ = −1/4,
    # a saddle node (a multiplier through +1), which the section does not call a mere turn
    from railhunt.report.branch import stability_loss_section

    sec = stability_loss_section(_snlc_branch(80), start="the stable cycle at μ = −0.1")
    assert sec["numbers"]["stability_lost_by"] == "fold"
    assert sec["numbers"]["stability_lost_m_s"] == pytest.approx(-0.25, abs=1e-6)
    text = " ".join(sec["text"])
    assert "Folds of the branch: -0.250 m/s." in text and "not a saddle node" not in text


# -- one report for every vehicle (issue 25) ----------------------------------------------------------
def test_assessment_section_is_the_assess_study_of_the_reports_model(tmp_path, two_axle):
    """The EN 14363 section on a user's vehicle file: `assess` on the report's own model at 0.4–1 ×
    its linear critical speed (no `assessment_speeds` in the file), the pass/fail table, a figure per
    quantity with a value (the two-axle wagon has no bogie frame: no frame acceleration) and the
    track's; its numbers are those of `railhunt assess` on the file (one chain, the same runs)."""
    import xarray as xr

    from railhunt.studies.assessment import TrackSpec, assess

    res = builder.build_report(two_axle, tmp_path, quick=True, sections=["assessment"])
    sec = res.sections[0]
    assert sec.title == SECTIONS["assessment"] and not sec.error, sec.text
    n = res.numbers["assessment"]
    speeds = np.array(n["speeds_m_s"])
    assert speeds.size == len(builder.ASSESS_FRACTIONS[0])
    np.testing.assert_allclose(speeds / speeds[-1], np.array(builder.ASSESS_FRACTIONS[0]), atol=0.01)
    head, rows = sec.tables[0]
    assert head[:3] == ["speed [m/s]", "[km/h]", "bogie"] and len(rows) == 2 * speeds.size
    assert all(("ok" in c or "FAIL" in c) for r in rows for c in r[3:-1] if c != "-")
    names = [f"assessment_{q}.png" for q in ("sum_y_rms", "y_over_q_2m", "sum_y_2m", "delta_q")]
    page_ = tmp_path / "report.html"
    assert image_sources(page_) == names + ["assessment_track.png"] and missing_images(page_) == []
    saved = xr.open_dataset(tmp_path / "data" / "assessment.nc")
    direct = assess(TWO_AXLE, list(speeds), TrackSpec(psd=builder.ASSESS_PSD, seed=0, length=builder.ASSESS_LENGTH),
                    scheduler="serial")
    for k, q in enumerate(direct.criteria):
        np.testing.assert_array_equal(saved[q].values, direct.values[:, :, k])
    assert n["fails_m_s"] == [float(v) for v in direct.speeds[~direct.speed_passes()]]
    assert (tmp_path / "data" / "assessment_track.csv").is_file()


def test_assessment_speeds_from_the_description(y25, tmp_path):
    """The Y25's description gives 60–120 km/h in 10 km/h steps; --quick takes every other one."""
    full = builder.Builder(y25, tmp_path, quick=False)
    assert np.allclose(3.6 * np.array(full.assessment_speeds()), np.arange(60.0, 121.0, 10.0))
    quick = builder.Builder(y25, tmp_path, quick=True)
    assert np.allclose(3.6 * np.array(quick.assessment_speeds()), [60.0, 80.0, 100.0, 120.0])


def test_quick_report_on_a_user_vehicle_file(tmp_path):
    """`railhunt report --vehicle FILE --quick --sections contact,run` on a vehicle file that is not
    built in: the Y25's header, sections, wall times and numbers.json, no seed table, every figure a
    file; the run at 0.6 × the linear critical speed (no report_speeds, no nonlinear speed) decays."""
    from railhunt.studies import vehicle_hunting as H
    from railhunt.studies.hunting_threshold import HUNTING_THRESHOLD
    from railhunt.vehicle.model import VehicleModel
    from railhunt.vehicle.wagon import wagon_contact_table

    out = tmp_path / "r"
    proc = run("report", "--vehicle", TWO_AXLE, "--quick", "--sections", "contact,run", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "FAILED" not in proc.stdout
    md = (out / "report.md").read_text()
    header = md.splitlines()[2]
    assert f"railhunt: {__version__}" in header and re.search(r"date: \d{4}-\d\d-\d\d \d\d:\d\d", header)
    assert "description: " in header and "two_axle.toml" in header
    n = json.loads((out / "numbers.json").read_text())
    titles = list(n["section_wall_s"])
    assert titles[0] == "Contact geometry" and titles[1].startswith("A run at ") and len(titles) == 2
    assert f"Partial report (Contact geometry, {titles[1]}), quick settings" in md
    assert n["wall_s"] >= sum(n["section_wall_s"].values())
    assert md.rstrip().splitlines()[-1].startswith("| whole report |")
    assert "paper" not in md.lower() and "seed" not in md.lower() and n["dt_s"] == "automatic"
    # the same profiles and geometry as the Y25 (S1002/UIC60 1:40, 1435/1500 mm, 920 mm wheels):
    # the same equivalent conicity from the vehicle's own table
    tg, _ = wagon_contact_table(load_parameters()).conicity([2.0])
    assert n["conicity"]["2.0"] == pytest.approx(float(tg[0]), abs=1e-3)
    lin = H.linear_stability(VehicleModel(TWO_AXLE), 10.0, 250.0, n_grid=25).critical_speed
    assert n["run"]["speed_m_s"] == pytest.approx(round(0.6 * lin, 1))
    assert n["run"]["status"] == "ok"
    assert max(n["run"]["oscillation_m"].values()) < HUNTING_THRESHOLD       # far below the critical speed
    assert set(n["run"]["oscillation_m"]) == {"wheelset1", "wheelset2", "carbody"}
    page = out / "report.html"
    assert "contact.png" in image_sources(page) and missing_images(page) == []
    assert any(s.startswith("run_") and s.endswith("_safety.png") for s in image_sources(page))


def test_perturbed_sweep_tells_hunting_from_rest(two_axle):
    """The report's sweep on the user's two-axle wagon (linear critical speed 62.07 m/s, nonlinear
    62.98, docs/one-chain.md): a 5 mm start decays at 40 m/s and hunts at 75 m/s, the wheelsets
    carrying the largest oscillation (secondary hunting, no bogie frames), with a frequency and
    the running-safety maxima under their limits."""
    from railhunt.studies.hunting_threshold import HUNTING_THRESHOLD
    from railhunt.studies.perturbed_sweep import perturbed_sweep

    sw = perturbed_sweep(two_axle, [40.0, 75.0], duration=10.0)
    assert sw.status == ["ok", "ok"] and sw.bodies == ("wheelset1", "wheelset2", "carbody") and sw.frames == ()
    assert sw.hunting_kind() == ["stationary", "secondary"]
    osc = sw.wheelset_oscillation()
    assert osc[0] < HUNTING_THRESHOLD < 1e-3 < osc[1]
    assert np.isnan(sw.frequency_hz[0]) or not sw.hunting_mask()[0]
    assert 4.0 < sw.frequency_hz[1] < 8.0
    assert 0.0 < sw.safety["y_over_q_2m_max"][1] < sw.safety["nadal_limit"][1]
    assert 0.0 < sw.safety["track_shifting_force_2m_max"][1] < sw.safety["prudhomme_limit"][1]
    header, rows = builder.sweep_table(sw)
    assert all(len(r) == len(header) for r in rows) and rows[1][-1] == "secondary"
    ds = sw.to_xarray()
    assert ds["oscillation"].attrs["units"] == "m" and list(ds["hunting_kind"].values) == ["stationary", "secondary"]


def test_hunting_range_leaves_out_a_slow_decay():
    """A run at a low speed still decaying after the sweep's duration is not hunting: the range is
    the contiguous run of hunting speeds around the largest oscillation, and what hunts above it."""
    from railhunt.studies.perturbed_sweep import PerturbedSweep

    w = np.array([2e-4, 0.0, 0.0, 3e-3, 5e-3])             # [m], wheelset oscillation at 2 … 10 m/s
    osc = np.column_stack([w, w, 0.5 * w])
    sw = PerturbedSweep("synthetic", np.arange(2.0, 11.0, 2.0), ("ws1", "ws2", "frame"), ("ws1", "ws2"), ("frame",),
                        "frame", osc, 0 * osc, np.full(5, 3.0), {}, ["ok"] * 5, [""] * 5, np.full(5, 1e-4), 20.0, 5e-3)
    assert sw.hunting_mask().tolist() == [False, False, False, True, True]
    assert sw.hunting_kind() == ["stationary"] * 3 + ["secondary"] * 2
    sw.status[4] = "derailed"
    assert sw.hunting_kind()[4] == "stopped"


def test_impact_stiffness_belongs_to_a_vehicle_with_stops(y25, two_axle):
    """K_clear is the stiffness the description's clearance stops name: the Y25's
    primary.impact_stiffness (seed §2.2, 1e7 N/m); the two-axle wagon has no stops. The model built
    with another value carries it in every stop, and the study's values are the seed's 1e7 … 1e9."""
    from railhunt.studies import vehicle_kclear as KC

    assert KC.impact_stiffness_keys(y25) == ["primary.impact_stiffness"]
    assert KC.impact_stiffness_keys(two_axle) == []
    m = KC.model_with(y25, "primary.impact_stiffness", 5e7)
    stops = [e for e in m.description.elements if e.kind in ("kolsch", "side_bearer")]
    assert stops and {e.params["impact_stiffness"] for e in stops} == {5e7}
    assert {e.params["impact_stiffness"] for e in y25.description.elements if e.kind == "kolsch"} == {1e7}
    assert [1e7 * f for f in KC.FACTORS] == [1e7, 5e7, 1e8, 1e9]


def test_sensitivity_moves_what_the_description_calls_assumptions(y25, two_axle):
    from railhunt.studies import vehicle_sensitivity as VS

    keys = {k for k, *_ in VS.assumptions(two_axle)}
    assert {"car_mass", "k_lateral", "half_wheelbase"} <= keys
    assert not keys & {"g", "gauge", "shear_modulus", "tape_circle_distance"}     # sourced values stay
    lo, hi = next((lo, hi) for k, lo, hi, _ in VS.assumptions(two_axle) if k == "car_mass")
    assert (lo, hi) == pytest.approx((9000.0, 11000.0))
    y25_keys = [k for k, *_ in VS.assumptions(y25)]
    assert y25_keys and set(y25_keys) <= {k for k, *_ in VS.Y25_ASSUMPTIONS}


def test_chaos_study_runs_on_a_user_vehicle(two_axle):
    """The chaos study takes any model: on the two-axle wagon it records the leading wheelset and the
    frequency body (the rearmost wheelset, there are no frames), and a 5 mm start at 30 m/s, far
    below the critical speed, is stationary."""
    from railhunt.studies import vehicle_chaos as C

    assert C.recorded_states(two_axle) == ("wheelset1_y_rate", ["wheelset1_y", "wheelset2_y"])
    scale = C.lyapunov_scale(two_axle)
    assert scale.shape == (two_axle.n_state,) and set(scale) <= {1e-4, 1e-3, 1e3}
    r = C.motion_at_speed(two_axle, 30.0, duration=4.0, transient=2.0, lyapunov_time=0.0)
    assert r.status == "ok" and r.label == "stationary" and r.amplitude < 1e-4


def test_bands_on_a_user_vehicle_page(tmp_path, two_axle, y25):
    """--bands gives every vehicle's page the bands table and numbers.json the bands; the paper's
    column and citation belong to the seed's wagon only."""
    from railhunt.report.seed import SEED_TITLE
    from railhunt.studies.bands import load_bands
    from test_bands import _summary

    q = {"nonlinear": {"status": "unconverged", "sample_quantiles": {"q05": 61.0, "q50": 63.0, "q95": 65.5},
                       "runs_with_value": 12, "total": {"contact.gauge": 0.8, "contact.friction_coefficient": 0.2,
                                                        "geometry.pivot_height": 0.0}}}
    bands = load_bands(_summary(tmp_path, q))
    n = {"nonlinear_critical_speed_m_s": 62.98, "nonlinear_critical_speed_uncertainty_m_s": 0.08}
    for model, is_seed in ((two_axle, False), (y25, True)):
        out = tmp_path / ("seed" if is_seed else "user")
        out.mkdir()
        res = page.ReportResult(out, [page.Section("Critical speeds")], dict(n), 1.0, complete=False, bands=bands)
        builder.write_report(res, model)
        md = (out / "report.md").read_text()
        assert "## The headline numbers with their bands" in md and "63.0 m/s (61.0–65.5 over" in md
        assert (SEED_TITLE in md) == is_seed and ("| the paper |" in md) == is_seed
        numbers = json.loads((out / "numbers.json").read_text())
        assert numbers["nonlinear"]["band"] == [61.0, 65.5] and numbers["nonlinear_critical_speed_m_s"] == 62.98


def test_bifurcation_maxima_and_coexistence():
    """The diagram's points are the local maxima of the last 5 s (a 3 Hz sine of 3 mm: 15 maxima at
    3 mm, closed form), and two attractors coexist where the families' oscillations differ by more
    than the threshold."""
    from railhunt.studies.vehicle_bifurcation import COEXISTENCE_THRESHOLD, VehicleBifurcation, last_maxima

    t = np.arange(0.0, 10.0, 1e-3)
    m = last_maxima(t, 3e-3 * np.sin(2 * np.pi * 3.0 * t))
    assert np.isfinite(m).sum() == 15 and np.nanmin(m) == pytest.approx(3e-3, rel=1e-6)
    v = np.array([10.0, 12.0, 14.0, 16.0])
    off = np.array([0.0, 0.0, 0.0, 6e-3])
    on = np.array([0.0, 6e-3, 6e-3, 6e-3])
    b = VehicleBifurcation("synthetic", "bogie2", v, np.zeros((4, 1)), np.zeros((4, 1)), off, on, 20.0)
    assert b.coexisting().tolist() == [False, True, True, False] and b.coexistence_range() == (12.0, 14.0)
    assert COEXISTENCE_THRESHOLD < 6e-3


def test_bifurcation_figure_is_titled_by_what_it_draws():
    """The diagram's title says what is drawn (the runs off and on the large cycle), not the status
    string; its points are the maxima, in mm."""
    from railhunt.studies.vehicle_bifurcation import VehicleBifurcation

    v = np.array([10.0, 12.0, 14.0])
    off = np.full((3, 4), np.nan)
    on = np.full((3, 4), np.nan)
    off[:, 0] = [0.0, 1e-3, 2e-3]
    on[:, :2] = 6e-3
    b = VehicleBifurcation("synthetic wagon", "bogie2", v, off, on, off[:, 0], on[:, 0], 12.0,
                           status="warning", message="warning: a run stopped at 14 m/s")
    fig = b.plot()
    title = fig.axes[0].get_title()
    assert title == "synthetic wagon: runs started off and on the large cycle"
    assert "warning" not in title and b.message not in title
    drawn = np.concatenate([c.get_offsets()[:, 1] for c in fig.axes[0].collections if len(c.get_offsets())])
    assert sorted(drawn) == pytest.approx([0.0, 1.0, 2.0] + [6.0] * 6)          # every finite maximum, in mm
    plt.close(fig)


def test_captions_name_the_papers_figures_on_the_papers_wagon_only(y25, two_axle):
    b = builder.Builder.__new__(builder.Builder)
    b.model = y25
    assert b.paper("Fig. 14") == " (the paper's Fig. 14)"
    b.model = two_axle
    assert b.paper("Fig. 14") == ""


def test_a_ctrl_c_in_a_section_stops_the_report_and_an_error_does_not():
    b = builder.Builder.__new__(builder.Builder)
    b.progress, b.store, b.sections = (lambda label: None), {}, []

    def failed(section):
        raise ValueError("no cycle found")

    def interrupted(section):       # a Ctrl-C inside a compiled call, as numba hands it on
        raise SystemError("CPUDispatcher(<function rk4_hooked>) returned a result with an exception set") \
            from KeyboardInterrupt()

    b.step("chaos", failed)
    assert [s.error for s in b.sections] == ["ValueError: no cycle found"]
    with pytest.raises(KeyboardInterrupt):
        b.step("kclear", interrupted)
    assert len(b.sections) == 1             # the interrupted section is not reported as failed


def test_reference_of_a_description_is_checked(tmp_path):
    """``[vehicle] reference`` names the published model a description reproduces: "seed" for the
    built-in Y25, nothing for a user's file; another value is a one-line error."""
    from railhunt.vehicle.description import load_description

    assert load_description("y25_empty").reference == "seed"
    assert load_description(TWO_AXLE).reference == ""
    text = TWO_AXLE.read_text().replace('gravity = "g"', 'gravity = "g"\nreference = "dytsi"', 1)
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    with pytest.raises(RailhuntInputError, match=r"reference must be one of seed, not 'dytsi'"):
        load_description(bad)
    proc = run("report", "--vehicle", bad, "--sections", "contact", "--out", tmp_path / "r")
    assert_one_line_error(proc, "reference")


def test_sections_side_by_side_give_the_numbers_of_one_after_the_other(tmp_path, two_axle):
    # issue 26: the sections after the critical speeds run on two threads, each on its own copy of
    # the model; their runs are the same, so numbers.json is the same (but for the wall times), the
    # sections keep the page's order and every figure is drawn
    def numbers(threads):
        out = tmp_path / f"t{threads}"
        res = builder.build_report(two_axle, out, quick=True, dt=1e-3, sections=["run", "bifurcation"],
                                   threads=threads)
        assert res.status == "ok", res.message
        n = json.loads((out / "numbers.json").read_text())
        titles = list(n.pop("section_wall_s"))
        n.pop("wall_s")
        assert missing_images(out / "report.html") == []
        return titles, n

    t1, n1 = numbers(1)
    t2, n2 = numbers(2)
    assert t1 == t2 == [SECTIONS["bifurcation"], t1[1]] and t1[1].startswith("A run at")
    assert n1 == n2


@pytest.mark.parametrize("category, words", [("freight", "α = 0.85 for a freight wagon"),
                                             ("passenger", "α = 1 for a passenger vehicle")])
def test_safety_text_names_the_vehicles_category(category, words):
    import dataclasses

    from railhunt.studies.simulate import simulate_vehicle
    from railhunt.vehicle.description import load_description
    from railhunt.vehicle.model import VehicleModel

    desc = dataclasses.replace(load_description(TWO_AXLE), category=category)
    r = simulate_vehicle(VehicleModel(desc), 20.0, 0.2, dt=2.5e-4)
    text = page.safety_text(r.safety())
    assert words in text and ("freight wagon" in text) == (category == "freight")
