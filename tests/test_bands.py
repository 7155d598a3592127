"""The headline numbers with their bands (issue 27, items 1 and 2): the precision rule's wording, the
onset of hunting for a given start on the assembled Cooperrider car, and the band entries of
critical_speed.json from a `railhunt uncertainty` summary."""
import json
import math

import numpy as np
import pytest

from railhunt.dynamics.uncertainty import Uncertain
from railhunt.errors import RailhuntInputError
from railhunt.studies import uncertainty as UQ
from railhunt.studies.bands import band_entry, load_bands, with_bands, words
from railhunt.text import value_band
from test_cli_wagon import cli, refused

# --- the precision rule --------------------------------------------------------------------------

def test_a_band_wider_than_the_numerical_uncertainty_is_printed_instead_of_a_plus_minus():
    assert value_band(17.16, (16.6, 18.7), ["gauge", "μ"], 0.04) == "17.2 m/s (16.6–18.7 over gauge and μ)"
    assert value_band(17.16, (18.7, 16.6), ["gauge"]) == "17.2 m/s (16.6–18.7 over gauge)"
    assert value_band(39.69, (38.0, 49.1), ["gauge", "μ", "3 more"], 1e-3) == \
        "39.7 m/s (38.0–49.1 over gauge, μ and 3 more)"


def test_the_plus_minus_is_printed_where_it_dominates():
    # no band, or a band narrower than the ± (half width 0.01 against 0.25)
    assert value_band(17.16, None, (), 0.04) == "17.16 ± 0.04 m/s"
    assert value_band(17.16, (17.15, 17.17), ["gauge"], 0.25) == "17.16 ± 0.25 m/s"
    assert value_band(52.8, None, (), 0.16) == "52.80 ± 0.16 m/s"
    assert value_band(52.8, (float("nan"), 53.0), ["μ"], 0.5) == "52.8 ± 0.5 m/s"


def test_nothing_known_is_a_dash():
    assert value_band(None) == "—" and value_band(float("nan"), (1, 2)) == "—"
    assert value_band(17.16) == "17.2 m/s"


# --- the onset of hunting for a given start (the Cooperrider car) ----------------------------------------

@pytest.fixture(scope="module")
def car():
    from railhunt.vehicle.model import VehicleModel

    return VehicleModel("cooperrider")


def _start(car, a):
    return {f"{w.name}_y": a for w in car.description.wheelsets}


def test_the_onset_of_a_start_is_bracketed_and_a_larger_start_grows_earlier(car):
    """The car's nonlinear critical speed is 52.15 m/s (52.11–52.19, docs/vehicles.md) and its
    linear one 109.0 m/s (measured here, eigenvalues): the onset of a 5 mm start lies between them.
    Searched on 62–70 m/s (both ends run, then bisection) to ±0.5 m/s (a 5 mm start: 66.81 ±
    0.24 m/s on 51.9–114.5 m/s). Independent of the bisection: along the ray of starts the basin
    of the cycle is entered farther out at lower speed, so an 8 mm start grows at the bracket's
    lower end, and a 2 mm start decays at its upper end."""
    from railhunt.studies.vehicle_hunting import cycle_trial, leading_bodies
    from railhunt.studies.vehicle_onset import hunting_onset

    r = hunting_onset(car, 62.0, 70.0, perturbation=_start(car, 5e-3), step=8.0, tol=1.0, duration=6.0)
    assert r.status in ("ok", "warning"), r.message
    lo, hi = r.bracket
    assert 62.0 < lo < hi < 70.0 and hi - lo <= 1.0 + 1e-12
    assert r.speed == pytest.approx(0.5 * (lo + hi)) and r.uncertainty <= 0.5
    verdict = {t.speed: (t.sustained or t.verdict == "stopped") for t in r.trials}
    assert verdict[lo] is False and verdict[hi] is True
    names = leading_bodies(car)
    big = cycle_trial(car, lo, names, perturbation=_start(car, 8e-3), duration=6.0)
    small = cycle_trial(car, hi, names, perturbation=_start(car, 2e-3), duration=6.0)
    assert big.sustained, (big.verdict, big.oscillation)
    assert not small.sustained, (small.verdict, small.oscillation)
    ds = r.to_xarray()
    assert ds["speed"].attrs["units"] == "m/s" and ds.attrs["hunting_onset_m_s"] == r.speed


def test_the_onset_quantity_takes_its_bracket_and_start_from_the_sample(car, monkeypatch):
    """The onset QoI brackets by the sample's own nonlinear (less its tolerance) and linear (× 1.05)
    critical speeds, and the pseudo-parameter start.amplitude sets the start."""
    import railhunt.studies.vehicle_onset as VO

    seen = {}

    def spy(model, v_lo, v_hi, **kw):
        seen.update(lo=v_lo, hi=v_hi, **kw)
        return VO.HuntingOnset(model.name, 0.5 * (v_lo + v_hi), 0.1, (v_lo, v_hi), [], "spy", status="ok",
                               message="ok: spy")

    monkeypatch.setattr(VO, "hunting_onset", spy)
    opts = UQ.QoIOptions(onset_amplitude=4e-3)
    v, msg = UQ.QOIS["onset"].compute(car, opts, {"linear": 100.0, "nonlinear": 60.0})
    assert seen["lo"] == pytest.approx(60.0 - opts.nonlinear_tol) and seen["hi"] == pytest.approx(105.0)
    assert set(seen["perturbation"].values()) == {4e-3} and len(seen["perturbation"]) == car.n_wheelsets
    assert seen["tol"] == pytest.approx(2 * opts.onset_tol) and v == pytest.approx(0.5 * (59.75 + 105.0))
    v, msg = UQ.QOIS["onset"].compute(car, opts, {"linear": 50.0, "nonlinear": 60.0})
    assert math.isnan(v) and "no bracket for the onset" in msg
    assert UQ._with_values({}, ("start.amplitude", "k1"), (0.004, 2e6)) == {"k1": 2e6}


def test_start_amplitude_is_checked():
    with pytest.raises(RailhuntInputError, match="positive lower bound"):
        UQ.check_inputs("cooperrider", [Uncertain("start.amplitude", "uniform", low=-1e-3, high=6e-3)])
    with pytest.raises(RailhuntInputError, match="needs --qoi onset"):
        UQ.uncertainty_study("cooperrider", [Uncertain("start.amplitude", "uniform", low=4e-3, high=6e-3)],
                             qois=("linear",), samples=8, scheduler="serial")
    _, ins = UQ.check_inputs("cooperrider", [Uncertain("start.amplitude", "uniform", low=4e-3, high=6e-3)])
    assert ins[0].unit == "m"


@pytest.mark.slow
def test_the_onset_of_a_sample_lies_between_its_critical_speeds(tmp_path):
    """One sample of the Cooperrider car with a 4 mm start: every quantity of the
    chain, the onset between the sample's nonlinear and linear critical speeds (23 s measured)."""
    from railhunt.vehicle.description import description_path

    ds = UQ.uncertainty_task("0.004", vehicle=str(description_path("cooperrider")), names=("start.amplitude",),
                             fixed={}, qois=("linear", "nonlinear", "onset"), options=UQ.QoIOptions())
    lin, nl, on = (float(ds[q]) for q in ("linear", "nonlinear", "onset"))
    assert nl - 0.25 <= on <= 1.05 * lin, (lin, nl, on, str(ds["onset_message"].values))
    assert "4 mm start" in str(ds["onset_message"].values)


# --- the bands in critical_speed.json ------------------------------------------------------------

def _summary(tmp_path, quantities):
    data = {"vehicle": "test", "inputs": {"contact.gauge": {}, "contact.friction_coefficient": {},
                                          "geometry.pivot_height": {}}, "quantities": quantities}
    p = tmp_path / "summary.json"
    p.write_text(json.dumps(data))
    return tmp_path


def test_bands_are_written_beside_each_value(tmp_path):
    q = {"nonlinear": {"status": "ok", "quantiles": {"q05": 16.6, "q50": 17.4, "q95": 18.7},
                       "sample_quantiles": {"q05": 1.0, "q50": 2.0, "q95": 3.0}, "runs_with_value": 32,
                       "total": {"contact.gauge": 0.7, "contact.friction_coefficient": 0.3,
                                 "geometry.pivot_height": 0.01}},
         "linear": {"status": "unconverged", "quantiles": {"q05": 1.0, "q50": 2.0, "q95": 3.0},
                    "sample_quantiles": {"q05": 38.0, "q50": 40.0, "q95": 49.1}, "runs_with_value": 64,
                    "total": {"contact.gauge": 0.9, "contact.friction_coefficient": 0.05,
                              "geometry.pivot_height": 0.05}}}
    bands = load_bands(_summary(tmp_path, q))
    s = with_bands({"linear_critical_speed_m_s": 39.69, "nonlinear_critical_speed_m_s": 17.16,
                    "nonlinear_critical_speed_uncertainty_m_s": 0.04, "hunting_onset_m_s": 26.09,
                    "hunting_onset_uncertainty_m_s": 0.05}, bands)
    nl = s["nonlinear"]
    assert nl["value"] == 17.16 and nl["band"] == [16.6, 18.7] and nl["median"] == 17.4
    assert nl["over"] == ["contact.gauge", "contact.friction_coefficient", "geometry.pivot_height"]
    assert nl["band_from"] == "expansion" and nl["band_runs"] == 32
    assert nl["text"] == "17.2 m/s (16.6–18.7 over gauge, μ and pivot height)"      # three inputs: all named
    # an unconverged expansion: the runs' own quantiles
    assert s["linear"]["band"] == [38.0, 49.1] and s["linear"]["band_from"] == "runs"
    assert s["linear"]["text"] == "39.7 m/s (38.0–49.1 over gauge, μ and pivot height)"
    bands["linear"].inputs += ["contact.shear_modulus"]          # four: those with a total index >= 0.1
    assert band_entry("linear", s, bands)["text"] == "39.7 m/s (38.0–49.1 over gauge and 3 more)"
    # no band for the onset: its ± stays
    assert "band" not in s["onset"] and s["onset"]["text"] == "26.09 ± 0.05 m/s"
    assert s["hunting_onset_m_s"] == 26.09          # the flat keys stay
    assert json.loads(json.dumps(s)) == s
    assert words("geometry.pivot_height") == "pivot height"


def test_a_bad_bands_file_is_one_line(capsys, tmp_path):
    (tmp_path / "summary.json").write_text("{}")
    refused(capsys, "critical-speed", "--bands", tmp_path, "--out", tmp_path / "o", words=["not the summary.json"])
    refused(capsys, "critical-speed", "--bands", tmp_path / "none.json", "--out", tmp_path / "o",
            words=["cannot read"])
    assert not (tmp_path / "o").exists()


def test_critical_speed_writes_the_bands_of_an_uncertainty_run(capsys, tmp_path):
    """`railhunt uncertainty` on Wickens' wheelset, then `critical-speed --vehicle` with its output:
    the linear entry's band is the study's 5–95 % quantiles beside the command's own value."""
    code, _, err = cli(capsys, "uncertainty", "--vehicle", "wickens_wheelset", "--vary", "conicity=0.15:0.25",
                       "--samples", 8, "--scheduler", "serial", "--out", tmp_path / "uq", "--no-plots")
    assert code == 0, err
    summary = json.loads((tmp_path / "uq" / "summary.json").read_text())
    code, out, err = cli(capsys, "critical-speed", "--vehicle", "wickens_wheelset", "--quick", "--bands",
                         tmp_path / "uq", "--out", tmp_path / "cs")
    assert code == 0, err
    s = json.loads((tmp_path / "cs" / "critical_speed.json").read_text())
    lin = s["linear"]
    qs = summary["quantities"]["linear"]["quantiles" if summary["quantities"]["linear"]["status"] == "ok"
                                         else "sample_quantiles"]
    assert lin["value"] == s["linear_critical_speed_m_s"]
    assert lin["band"] == [qs["q05"], qs["q95"]] and lin["over"] == ["conicity"]
    assert qs["q05"] < lin["value"] < qs["q95"]      # the nominal conicity 0.2 is inside 0.15–0.25
    assert "linear with its band" in out and "over conicity" in lin["text"]


def test_the_report_tables_carry_the_bands(tmp_path):
    """The report's bands table and its seed-comparison rows read the bands; the seed is cited by
    its title."""
    from railhunt.report.bands import band_paragraph, band_rows
    from railhunt.report.seed import SEED_TITLE, comparison_rows

    q = {"nonlinear": {"status": "unconverged", "sample_quantiles": {"q05": 16.6, "q50": 17.4, "q95": 18.7},
                       "runs_with_value": 12, "total": {"contact.gauge": 0.8, "contact.friction_coefficient": 0.2,
                                                        "geometry.pivot_height": 0.0}}}
    bands = load_bands(_summary(tmp_path, q))
    n = {"nonlinear_critical_speed_m_s": 17.16, "nonlinear_critical_speed_uncertainty_m_s": 0.04,
         "hunting_onset_m_s": 26.09, "hunting_onset_uncertainty_m_s": 0.05, "linear_critical_speed_m_s": 39.69}
    header, rows = band_rows(n, bands)
    assert len(rows) == 1 and rows[0][1] == "17.2 m/s (16.6–18.7 over gauge, μ and pivot height)"
    assert rows[0][2] == "16.6 / 17.4 / 18.7" and rows[0][3].startswith("gauge 0.80, μ 0.20")
    assert "12 runs (the runs themselves, unconverged)" == rows[0][4] and rows[0][5].startswith("17 m/s")
    assert SEED_TITLE in band_paragraph(bands)
    cmp = {r[0]: r[1] for r in comparison_rows(with_bands(n, bands))}
    assert cmp["nonlinear critical speed (first saddle node)"] == "17.2 m/s (16.6–18.7 over gauge, μ and pivot height)"
    assert "± 0.05" in cmp["onset of hunting of the perturbed wagon"]      # no band: the ± stays


def test_runs_stable_to_the_end_of_the_range_are_above_it_not_missing(tmp_path):
    """The Y25's linear critical speed at a wide gauge: no crossing up to 120 m/s in a tenth of the
    runs. Those runs count as above 120 m/s in the band (the 95 % quantile is then "above"), not as
    runs without a value."""
    q = {"linear": {"status": "partial", "sample_quantiles": {"q05": 25.0, "q50": 39.0, "q95": 110.0},
                    "sample_quantiles_censored": {"q05": 25.5, "q50": 40.0, "q95": None},   # +inf as JSON writes it
                    "censored_runs": 7, "censored_above": 120.0, "runs_with_value": 57,
                    "total": {"contact.gauge": 0.9}}}
    bands = load_bands(_summary(tmp_path, q))
    e = band_entry("linear", {"linear_critical_speed_m_s": 39.69}, bands)
    assert e["band"] == [25.5, None] and e["band_above"] == 120.0 and e["band_runs"] == 64
    assert e["text"] == "39.7 m/s (25.5 to above 120 over gauge, μ and pivot height)"
    assert value_band(39.69, (25.5, float("inf")), ["gauge"]) == "39.7 m/s (25.5 to unbounded over gauge)"
    json.dumps(e, allow_nan=False)


def test_the_summary_counts_runs_stable_to_the_end_of_the_range(monkeypatch):
    """A run whose linear search found the vehicle stable up to the range's end enters the
    summary's censored quantiles as +inf (Wickens' wheelset: the closed form's critical speed is
    above 90 m/s for conicities below about 0.125, 38 % of 0.05–0.25)."""
    inputs = [Uncertain("conicity", "uniform", low=0.05, high=0.25)]
    res = UQ.uncertainty_study("wickens_wheelset", inputs, samples=16, scheduler="serial",
                               options=UQ.QoIOptions(v_lo=10.0, v_hi=90.0))
    d = UQ.summary(res)["quantities"]["linear"]
    n_stable = sum(m.startswith("stable") for m in res.messages["linear"])
    assert 3 <= n_stable <= 10 and d["censored_runs"] == n_stable and d["censored_above"] == 90.0
    finite = res.outputs["linear"][np.isfinite(res.outputs["linear"])]
    assert finite.max() < 90.0 and d["sample_quantiles_censored"]["q05"] in finite
    assert d["sample_quantiles_censored"]["q95"] == float("inf")
    assert d["sample_quantiles_censored"]["q50"] >= d["sample_quantiles"]["q50"]
