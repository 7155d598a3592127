"""Uncertainty quantification of the critical speeds (issue 27, item 1).

References: Wickens' wheelset, whose linear critical speed V(λ, k_y) is a closed form
(tests/test_vehicles.py ``_closed_form``; the description's header): its mean, variance, quantiles
and Sobol' indices over uniform inputs are integrals of the closed form, computed here with
scipy.integrate.quad, not by the libraries under test. The machinery alone is checked on the
Ishigami function, whose indices are known in closed form (Ishigami and Homma 1990; Sobol' and
Levitan 1999), and against chaospy's own Sobol' indices of the same expansion.
"""
import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr
from scipy.integrate import quad

from railhunt.dynamics import uncertainty as U
from railhunt.dynamics.uncertainty import Uncertain
from railhunt.errors import RailhuntInputError
from railhunt.studies import uncertainty as UQ
from railhunt.vehicle.description import load_description
from test_cli_wagon import cli, refused
from test_vehicles import _closed_form

CONICITY = (0.15, 0.25)
K_LATERAL = (0.5e6, 2.5e6)          # [N/m], about the description's 1e6


WICKENS = load_description("wickens_wheelset").parameters


def _wickens_speed(conicity, k_lateral=None):
    """Wickens' closed form at the description's other values [m/s]."""
    p = WICKENS
    ky = p["k_lateral"] if k_lateral is None else k_lateral
    return _closed_form(p["mass"], p["inertia_yaw"], p["radius"], p["half_gauge"], conicity, p["f11"], p["f22"], ky,
                        2 * p["k_longitudinal"] * p["spring_spacing"] ** 2)[0]


def _mean(f, lo, hi):
    """Mean of f over the uniform density on [lo, hi] (scipy.integrate.quad)."""
    return quad(f, lo, hi, epsabs=0, epsrel=1e-12)[0] / (hi - lo)


@pytest.fixture(scope="module")
def one_input(tmp_path_factory):
    inputs = [Uncertain("conicity", "uniform", low=CONICITY[0], high=CONICITY[1])]
    return UQ.uncertainty_study("wickens_wheelset", inputs, samples=32, scheduler="serial",
                                out_dir=tmp_path_factory.mktemp("uq1") / "runs")


@pytest.fixture(scope="module")
def two_inputs(tmp_path_factory):
    inputs = [Uncertain("conicity", "uniform", low=CONICITY[0], high=CONICITY[1]),
              Uncertain("k_lateral", "uniform", low=K_LATERAL[0], high=K_LATERAL[1])]
    return UQ.uncertainty_study("wickens_wheelset", inputs, samples=64, scheduler="serial",
                                out_dir=tmp_path_factory.mktemp("uq2") / "runs")


# --- the closed form on the assembled wheelset ---------------------------------------------------------------

def test_mean_and_variance_over_the_conicity_are_the_closed_forms(one_input):
    st = one_input.statistics["linear"]
    mean = _mean(_wickens_speed, *CONICITY)
    var = _mean(lambda lam: _wickens_speed(lam) ** 2, *CONICITY) - mean ** 2
    assert one_input.status == "ok", one_input.message
    assert st.n_used == 32 and one_input.computed == 32
    assert st.mean == pytest.approx(mean, rel=0.01)       # measured 1e-5
    assert st.sd ** 2 == pytest.approx(var, rel=0.01)     # measured 1e-4
    # V falls with λ: its p-quantile is V at the (1 − p)-quantile of λ
    lo, hi = CONICITY
    exact = [_wickens_speed(hi - p * (hi - lo)) for p in U.QUANTILES]
    assert st.quantiles == pytest.approx(exact, rel=0.01)
    assert st.total == pytest.approx([1.0]) and st.first_order == pytest.approx([1.0])


def test_sobol_indices_of_conicity_and_lateral_stiffness_are_the_closed_forms(two_inputs):
    """Reference: the variances of the conditional means of the closed form, by nested quadrature;
    with two inputs the total index of one is 1 − the first-order index of the other."""
    (a, b), (c, d) = CONICITY, K_LATERAL
    f = _wickens_speed
    mean = _mean(lambda lam: _mean(lambda k: f(lam, k), c, d), a, b)
    var = _mean(lambda lam: _mean(lambda k: f(lam, k) ** 2, c, d), a, b) - mean ** 2
    s_lam = (_mean(lambda lam: _mean(lambda k: f(lam, k), c, d) ** 2, a, b) - mean ** 2) / var
    s_k = (_mean(lambda k: _mean(lambda lam: f(lam, k), a, b) ** 2, c, d) - mean ** 2) / var
    st = two_inputs.statistics["linear"]
    assert two_inputs.status == "ok", two_inputs.message
    assert st.mean == pytest.approx(mean, rel=0.01)
    assert st.sd ** 2 == pytest.approx(var, rel=0.01)
    # tolerance 0.01: 1 % of the variance (measured differences below 1e-4)
    assert st.first_order == pytest.approx([s_lam, s_k], abs=0.01)
    assert st.total == pytest.approx([1 - s_k, 1 - s_lam], abs=0.01)
    # the estimates on fewer runs are there, and the last two agree
    assert list(st.levels) == [8, 16, 32, 64]
    assert abs(st.level_total[-2] - st.total).max() < U.CONVERGED_INDEX


def test_the_figure_and_the_dataset(two_inputs, tmp_path):
    from test_figures import check_figure, _close

    fig = two_inputs.plot()
    words = " ".join(check_figure(fig))
    _close(fig)
    assert "conicity" in words and "k_lateral" in words and "linear critical speed [m/s]" in words
    ds = two_inputs.to_xarray()
    from railhunt.fileio import write_netcdf_atomic
    back = xr.load_dataset(write_netcdf_atomic(ds, tmp_path / "u.nc"))
    assert list(back["parameter"].values) == ["conicity", "k_lateral"]
    assert float(back["mean"].sel(qoi="linear")) == pytest.approx(two_inputs.statistics["linear"].mean)
    assert back["linear"].attrs["units"] == "m/s" and back["input"].shape == (64, 2)


# --- the machinery on functions with known indices ---------------------------------------------------------

def _ishigami(x, a=7.0, b=0.1):
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def _ishigami_indices(a=7.0, b=0.1):
    """First-order and total indices of the Ishigami function on [−π, π]³ (Sobol' and Levitan 1999)."""
    pi = math.pi
    v1 = 0.5 * (1 + b * pi ** 4 / 5) ** 2
    v2 = a ** 2 / 8
    v13 = b ** 2 * pi ** 8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


ISHIGAMI = [Uncertain(f"x{i}", "uniform", low=-math.pi, high=math.pi) for i in (1, 2, 3)]


def test_polynomial_chaos_on_the_ishigami_function():
    """Converged (order 8 on 512 runs) it has the exact indices; on half the runs, at order 7, it
    says that it has not converged (its error there is 0.02 in an index)."""
    x = U.design(ISHIGAMI, 512, "pce")
    st = U.analyse(ISHIGAMI, x, _ishigami(x), order=8, name="ishigami")
    s1, stot = _ishigami_indices()
    assert st.status == "ok", st.message
    assert st.mean == pytest.approx(3.5, abs=0.01)           # a/2
    assert st.first_order == pytest.approx(s1, abs=0.01)     # measured 5e-4
    assert st.total == pytest.approx(stot, abs=0.01)
    assert U.design(ISHIGAMI, 256, "pce") == pytest.approx(x[:256])     # nested
    half = U.analyse(ISHIGAMI, x[:256], _ishigami(x[:256]), order=7, name="ishigami")
    assert half.status == "unconverged" and "leave-one-out error" in half.message


def test_saltelli_and_salib_on_the_ishigami_function():
    x = U.design(ISHIGAMI, 256, "saltelli")
    assert x.shape == (256 * 5, 3)
    assert U.design(ISHIGAMI, 128, "saltelli") == pytest.approx(x[:128 * 5])      # nested
    st = U.analyse(ISHIGAMI, x, _ishigami(x), method="saltelli", order=7, name="ishigami")
    s1, stot = _ishigami_indices()
    # SALib's estimates within their own 95 % bootstrap intervals of the exact values
    assert np.all(np.abs(st.salib_first_order - s1) <= st.salib_first_order_conf)
    assert np.all(np.abs(st.salib_total - stot) <= st.salib_total_conf)
    assert st.total == pytest.approx(stot, abs=0.02)
    assert st.level_salib_total.shape == (4, 3)


def test_indices_from_the_coefficients_are_chaospys():
    import chaospy

    inputs = [Uncertain("a", "uniform", low=1.0, high=3.0), Uncertain("b", "normal", mean=2.0, sd=0.5)]
    x = U.design(inputs, 64, "pce")
    y = x[:, 0] ** 2 * x[:, 1] + np.exp(0.3 * x[:, 1])
    st = U.analyse(inputs, x, y, order=3)
    fit = U._fit(inputs, U._standardise(inputs, x), y, st.order)
    joint = U._joint(inputs)
    assert st.first_order == pytest.approx(chaospy.Sens_m(fit.poly, joint), abs=1e-8)
    assert st.total == pytest.approx(chaospy.Sens_t(fit.poly, joint), abs=1e-8)
    assert st.mean == pytest.approx(float(chaospy.E(fit.poly, joint)), rel=1e-10)
    assert st.sd == pytest.approx(float(chaospy.Std(fit.poly, joint)), rel=1e-8)


def test_a_truncated_normal_input():
    from scipy.stats import truncnorm

    u = Uncertain("k", "normal", mean=1.0, sd=0.2, low=0.8)
    x = U.design([u], 512, "pce")
    assert x.min() >= 0.8
    st = U.analyse([u], x, 3.0 * x[:, 0] + 1.0, order=1)
    exact = truncnorm((0.8 - 1.0) / 0.2, np.inf, loc=1.0, scale=0.2)
    assert st.mean == pytest.approx(3.0 * exact.mean() + 1.0, rel=1e-6)
    assert st.sd == pytest.approx(3.0 * exact.std(), rel=1e-4)


def test_runs_without_a_value_are_left_out_and_said():
    u = [Uncertain("a", "uniform", low=0.0, high=1.0)]
    x = U.design(u, 32, "pce")
    y = 2.0 * x[:, 0]
    y[3] = np.nan
    st = U.analyse(u, x, y, order=2)
    assert st.status == "partial" and "1 of 32 runs without a value" in st.message
    assert st.mean == pytest.approx(1.0, rel=1e-9)


# --- inputs --------------------------------------------------------------------------------------------------

def test_uncertain_file(tmp_path):
    f = tmp_path / "u.toml"
    f.write_text('[uncertain.conicity]\ndistribution = "uniform"\nlow = 0.15\nhigh = 0.25\nunit = "-"\n'
                 '[uncertain.primary.stiffness]\ndistribution = "normal"\nmean = 1e6\nsd = 1e5\nlow = 5e5\n'
                 '[uncertain."secondary.damping"]\ndistribution = "normal"\nmean = 2.0\nsd = 0.1\n')
    got = U.read_uncertain_toml(f)
    assert [u.name for u in got] == ["conicity", "primary.stiffness", "secondary.damping"]
    assert got[1].truncated and got[1].low == 5e5 and not got[2].truncated


@pytest.mark.parametrize("text, words", [
    ('[uncertain.c]\ndistribution = "uniform"\nlow = 1\nhigh = 2\nwidth = 3\n', ["unknown key 'width'"]),
    ('[uncertain.c]\ndistribution = "uniform"\nlow = 1\n', ["needs 'high'"]),
    ('[uncertain.c]\ndistribution = "normal"\nmean = 1\nsd = -1\n', ["sd must be positive"]),
    ('[uncertain.c]\ndistribution = "beta"\n', ["uniform or normal"]),
    ('[uncertain.c]\ndistribution = "uniform"\nlow = 2\nhigh = 1\n', ["low must be below high"]),
    ('[uncertain.c]\ndistribution = "uniform"\nlow = 1\nhigh = 2\nmean = 1.5\n', ["not mean or sd"]),
    ('[study]\nsamples = 3\n', ["unknown section 'study'"]),
])
def test_bad_uncertain_files_are_one_line(tmp_path, text, words):
    f = tmp_path / "u.toml"
    f.write_text(text)
    with pytest.raises(RailhuntInputError) as err:
        U.read_uncertain_toml(f)
    for w in words:
        assert w in str(err.value)


def test_inputs_are_checked_against_the_description():
    u = Uncertain("k_lateral", "uniform", low=1e5, high=2e5, unit="N/m")
    with pytest.raises(RailhuntInputError, match=r"given in kg \(kg\), the description's unit is N/m"):
        UQ.check_inputs("wickens_wheelset", [replace(u, unit="kg")])
    _, (checked,) = UQ.check_inputs("wickens_wheelset", [replace(u, unit="")])
    assert checked.unit == "N/m"
    # another unit of the same kind is converted to the description's (SI), bounds and spread alike
    _, (kn,) = UQ.check_inputs("wickens_wheelset", [replace(u, low=100.0, high=200.0, unit="kN/m")])
    assert (kn.low, kn.high, kn.unit) == (pytest.approx(1e5), pytest.approx(2e5), "N/m")
    n = Uncertain("k_lateral", "normal", mean=150.0, sd=10.0, low=100.0, unit="kN/m")
    _, (kn,) = UQ.check_inputs("wickens_wheelset", [n])
    assert (kn.mean, kn.sd, kn.low, kn.high) == (pytest.approx(1.5e5), pytest.approx(1e4), pytest.approx(1e5), math.inf)


# --- the command ---------------------------------------------------------------------------------------------

def test_command_writes_its_files(capsys, tmp_path):
    code, out, err = cli(capsys, "uncertainty", "--vehicle", "wickens_wheelset", "--vary", "conicity=0.15:0.25",
                         "--scheduler", "serial", "--out", tmp_path)
    assert code == 0, err
    for name in ("uncertainty.nc", "samples.csv", "statistics.csv", "convergence.csv", "summary.json",
                 "uncertainty.png"):
        assert (tmp_path / name).is_file(), name
    assert len(list((tmp_path / "runs").glob("run_*.nc"))) == 64
    ds = xr.load_dataset(tmp_path / "uncertainty.nc")
    assert float(ds["mean"].sel(qoi="linear")) == pytest.approx(_mean(_wickens_speed, *CONICITY), rel=0.01)
    header = (tmp_path / "samples.csv").read_text().splitlines()[0]
    assert header == "sample [-],conicity [-],linear [m/s]"
    assert "linear critical speed [m/s]: mean" in out and "64 computed, 0 loaded" in out


def test_no_cache_switches_the_run_cache_off_for_the_samples(capsys, tmp_path, monkeypatch):
    from railhunt.solver import run_cache

    monkeypatch.delenv("RAILHUNT_NO_CACHE", raising=False)       # restored after the test
    seen = []
    task = UQ.uncertainty_task
    monkeypatch.setattr(UQ, "uncertainty_task", lambda *a, **k: seen.append(run_cache.enabled()) or task(*a, **k))
    code, _, err = cli(capsys, "uncertainty", "--vehicle", "wickens_wheelset", "--vary", "conicity=0.15:0.25",
                       "--samples", "8", "--scheduler", "serial", "--no-plots", "--no-cache", "--out", tmp_path)
    assert code == 0, err
    assert seen and not any(seen)


@pytest.mark.parametrize("vary, words", [
    ("conicty=0.15:0.25", ["unknown parameter 'conicty'"]),
    ("conicity=0.25:0.15", ["LO must be below HI"]),
    ("conicity=0.25:0.25", ["LO must be below HI"]),
    ("conicity=low:high", ["must be numbers"]),
    ("conicity", ["expects KEY=LO:HI"]),
    ("mass=-100:-50", ["uncertain parameter 'mass' at -100 kg (its lower bound)", "mass must be positive"]),
    ("mass=-1:2000", ["uncertain parameter 'mass' at -1 kg (its lower bound)"]),
])
def test_bad_vary_is_one_line(capsys, tmp_path, vary, words):
    refused(capsys, "uncertainty", "--vehicle", "wickens_wheelset", "--vary", vary, "--scheduler", "serial",
            "--out", tmp_path / "o", words=words)
    assert not (tmp_path / "o").exists()


def test_an_interrupted_run_resumes_without_recomputing(capsys, tmp_path, monkeypatch):
    """The hook counts the linear critical speeds computed; the third one is interrupted (Ctrl-C)."""
    calls = []
    linear = UQ.QOIS["linear"]

    def counted(model, options, found):
        calls.append(1)
        if stop_at and len(calls) == stop_at:
            raise KeyboardInterrupt
        return linear.compute(model, options, found)

    monkeypatch.setitem(UQ.QOIS, "linear", replace(linear, compute=counted))
    def args(n=16):
        return ("uncertainty", "--vehicle", "wickens_wheelset", "--vary", "conicity=0.15:0.25", "--samples", n,
                "--scheduler", "serial", "--out", tmp_path, "--no-plots")

    stop_at = 3
    code, _, err = cli(capsys, *args())
    assert code == 130 and "railhunt: interrupted; 2 of 16 samples saved" in err
    assert len(list((tmp_path / "runs").glob("run_*.nc"))) == 2
    stop_at = None
    calls.clear()
    code, out, err = cli(capsys, *args())
    assert code == 0, err
    assert len(calls) == 14 and "14 computed, 2 loaded" in out
    calls.clear()
    code, out, _ = cli(capsys, *args())
    assert len(calls) == 0 and "0 computed, 16 loaded" in out
    # twice the samples: the first 16 of the Sobol' sequence are those of the smaller study
    code, out, _ = cli(capsys, *args(32))
    assert len(calls) == 16 and "16 computed, 16 loaded" in out


def test_the_nonlinear_quantity_starts_above_the_linear_one():
    """One sample of both quantities on Wickens' wheelset: with linear creep on cones there is no
    large cycle (the wheelset leaves its table), so the nonlinear critical speed has no value, and
    the message says where it looked: at 1.05 × the linear critical speed."""
    from railhunt.vehicle.description import description_path

    ds = UQ.uncertainty_task("0.2", vehicle=str(description_path("wickens_wheelset")), names=("conicity",),
                             fixed={}, qois=("linear", "nonlinear"), options=UQ.QoIOptions())
    v = float(ds["linear"])
    assert v == pytest.approx(_wickens_speed(0.2), rel=1e-3)
    assert math.isnan(float(ds["nonlinear"]))
    assert str(ds["nonlinear_message"].values).startswith(f"failed: no sustained cycle at {1.05 * v:g} m/s")


def test_the_step_of_the_runs_is_an_option(capsys, tmp_path, monkeypatch):
    """--dt reaches every run of the nonlinear and onset quantities, enters the samples' identity
    (an automatic step keeps the identity runs had before), and a bad one is a one-line error."""
    refused(capsys, "uncertainty", "--vehicle", "wickens_wheelset", "--vary", "conicity=0.15:0.25", "--qoi", "nonlinear",
            "--dt", "0", "--scheduler", "serial", "--out", tmp_path / "o", words=["dt must be positive"])
    from railhunt.studies import vehicle_hunting, vehicle_onset
    from railhunt.vehicle.description import description_path

    seen = []
    monkeypatch.setattr(vehicle_hunting, "nonlinear_critical_speed",
                        lambda *a, **k: seen.append(("nonlinear", k["dt"])) or SimpleNamespace(
                            status="ok", critical_speed=30.0, message="ok"))
    monkeypatch.setattr(vehicle_onset, "hunting_onset",
                        lambda *a, **k: seen.append(("onset", k["dt"])) or SimpleNamespace(
                            status="ok", speed=40.0, message="ok"))
    UQ.uncertainty_task("0.2", vehicle=str(description_path("wickens_wheelset")), names=("conicity",), fixed={},
                        qois=("linear", "nonlinear", "onset"), options=UQ.QoIOptions(dt=2e-4))
    assert seen == [("nonlinear", 2e-4), ("onset", 2e-4)]
    desc = SimpleNamespace(source="[vehicle]\nname = 'x'\n")
    key = lambda o: UQ._fingerprint(desc, ("conicity",), {}, ("linear", "nonlinear"), o)  # noqa: E731
    assert key(UQ.QoIOptions()) != key(UQ.QoIOptions(dt=2e-4))
    linear_only = lambda o: UQ._fingerprint(desc, ("conicity",), {}, ("linear",), o)  # noqa: E731
    assert linear_only(UQ.QoIOptions()) == linear_only(UQ.QoIOptions(dt=2e-4))     # no run of its own
