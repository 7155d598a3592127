"""Figures that answer their question (issue 8): words, not status codes or internal names, in titles
and labels; no 15-digit numbers; readable, non-overlapping tick labels; every legend entry visible;
phase portraits in one unit; oscillation amplitudes with offsets apart; the eigenvalue figure as
damping ratio and frequency of the hunting modes, named by body. Drawn from small synthetic results."""
import math
import re

import matplotlib
import numpy as np
import pytest
import xarray as xr

matplotlib.use("Agg")
from matplotlib.lines import Line2D  # noqa: E402

from railhunt.plots import chaos as plots_chaos, hunting as plots_hunting, vehicle as plots_vehicle  # noqa: E402
from railhunt.dynamics.linear import linear_critical_speed  # noqa: E402
from railhunt.studies.simulate import BODIES  # noqa: E402
from railhunt.dynamics.systems import wheelset_matrix  # noqa: E402
from railhunt.studies.vehicle_chaos import ChaosScanResult, DivergenceResult  # noqa: E402
from railhunt.report.tables import sweep_table  # noqa: E402
from railhunt.text import body_name  # noqa: E402
import synthetic  # noqa: E402

STATUS = re.compile(r"\b(ok|partial|failed|unrefined|stable|unstable)\s*:", re.IGNORECASE)
LONG_NUMBER = re.compile(r"\d+\.\d{5,}")


def texts(fig):
    """Every visible text of a figure: titles, labels, legends, annotations, tick labels."""
    fig.canvas.draw()
    return [t for t in fig.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text().strip()]


def check_figure(fig):
    """The checks every figure passes."""
    renderer = fig.canvas.get_renderer()
    for t in texts(fig):
        s = t.get_text()
        assert not STATUS.search(s), f"status word in {s!r}"
        assert not LONG_NUMBER.search(s), f"long number in {s!r}"
        assert "K_primary" not in s and "_y_rate" not in s, f"internal name in {s!r}"
        assert t.get_fontsize() >= plots_vehicle.MIN_FONT - 1e-9, f"{s!r} at {t.get_fontsize()} pt"
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            labels = [lab for lab in axis.get_ticklabels() if lab.get_visible() and lab.get_text()]
            boxes = [lab.get_window_extent(renderer) for lab in labels]
            for a, b in zip(boxes, boxes[1:]):
                assert not a.overlaps(b), f"tick labels overlap: {[lab.get_text() for lab in labels]}"
        leg = ax.get_legend()
        if leg is not None:
            for h in leg.legend_handles:
                if isinstance(h, Line2D) and h.get_linestyle() not in ("None", "", " "):
                    assert h.get_linewidth() >= 1.5, "a legend line too thin to see"
                if h.get_alpha() is not None:
                    assert h.get_alpha() >= 0.2
    return [t.get_text() for t in texts(fig)]


def _close(fig):
    import matplotlib.pyplot as plt

    plt.close(fig)


# --- limit cycles: oscillation and offset apart, a frequency only where it hunts -------------------------
SPEEDS = [10.0, 12.0, 14.0, 16.0, 18.0, 20.0]


@pytest.fixture()
def stuck_sweep():
    # below 18 m/s dry friction holds the bogies 2–3 mm off-centre without any oscillation; the old
    # sweep still had a frequency for 16 m/s (a leftover decay), the table printed it
    osc = {b: [0, 0, 0, 0, 3e-3, 4e-3] if b != "carbody" else [0, 0, 0, 0, 1e-3, 1e-3] for b in BODIES}
    osc["bogie1"] = [0, 0, 0, 0, 6e-3, 7e-3]
    off = {b: [0.0] * 6 for b in BODIES}
    off["bogie1"] = [2.5e-3, 2.6e-3, -2.1e-3, 2.8e-3, 0.0, 0.0]
    safety = {"y_over_q_2m_max": [0.05] * 4 + [0.3, 0.35], "track_shifting_force_2m_max": [1e3] * 4 + [9e3, 11e3],
              "bogie_acceleration_max": [0.1] * 4 + [2.0, 2.4], "carbody_acceleration_max": [0.05] * 4 + [1.0, 1.1],
              "nadal_limit": [1.21] * 6, "prudhomme_limit": [23.02e3] * 6}
    return synthetic.limit_cycles(SPEEDS, osc, off, [np.nan, np.nan, np.nan, 4.40, 2.4, 2.6], safety=safety)



def test_sweep_table_separates_offset_and_gives_no_frequency_without_hunting(stuck_sweep):
    header, rows = sweep_table(stuck_sweep)
    col = {h: j for j, h in enumerate(header)}
    r16 = rows[SPEEDS.index(16.0)]
    assert r16[col["bogie1 [mm]"]] == "0.00"                   # no oscillation ...
    assert r16[col["largest offset [mm]"]] == "2.80 (bogie1)"  # ... but held off-centre
    assert r16[col["f [Hz]"]] == "—" and r16[-1] == "stationary"
    r20 = rows[-1]
    assert r20[col["f [Hz]"]] == "2.60" and r20[col["bogie1 [mm]"]] == "7.00" and r20[-1] == "primary"
    assert r20[col["largest offset [mm]"]] == "0.00"            # hunting, centred
    assert r20[col["V [km/h]"]] == "72"
    assert "Nadal 1.21" in " ".join(header) and "Prud'homme 23.0" in " ".join(header)
    assert r20[col["ΣY 2 m [kN] (Prud'homme 23.0)"]] == "11.0"
    assert np.isnan(stuck_sweep.frequencies()[SPEEDS.index(16.0)])


def test_limit_cycle_figure_draws_oscillation_and_offset(stuck_sweep):
    fig = stuck_sweep.plot()
    words = check_figure(fig)
    top, bottom = [a for a in fig.axes if a.get_ylabel()][:2]
    line = {ln.get_label(): ln for ln in top.get_lines()}["bogie frame 1"]
    np.testing.assert_allclose(line.get_ydata(), [0, 0, 0, 0, 6, 7])
    off = {ln.get_label(): ln for ln in bottom.get_lines()}["bogie frame 1"]
    np.testing.assert_allclose(off.get_ydata(), [2.5, 2.6, -2.1, 2.8, 0, 0])
    assert "speed [km/h]" in words
    _close(fig)


def test_limit_cycle_figure_marks_only_stopped_runs_as_stopped():
    """A run whose step's accuracy is not shown ("warning") reached its end: it is drawn with its
    amplitude and marked apart, not as a stopped run; a hunting band of one speed still shows."""
    osc = {b: [0, 0, 0, 5e-3, 6e-3, 0] for b in BODIES}
    off = {b: [0.0] * 6 for b in BODIES}
    status = ["ok", "ok", "warning", "warning", "ok", "derailed"]
    res = synthetic.limit_cycles(SPEEDS, osc, off, [np.nan] * 6, status=status)
    res.hunting_mask = lambda: np.array([False, False, False, False, True, False])
    fig = res.plot()
    top = [a for a in fig.axes if a.get_ylabel()][0]
    lines = {ln.get_label(): ln for ln in top.get_lines()}
    np.testing.assert_allclose(lines["run stopped (derailed / unloaded)"].get_xdata(), [20.0])
    np.testing.assert_allclose(lines["step's accuracy not shown"].get_xdata(), [14.0, 16.0])
    band = [p for p in top.patches if p.get_label() == "hunting"]
    assert len(band) == 1 and band[0].get_window_extent().width > 1.0
    _close(fig)


# --- a run: phase portrait in one unit, safety figure, no frequency for a stuck run ----------------------
def _hunting_run():
    t = np.arange(0.0, 8.0, 5e-3)
    w = 2 * np.pi * 2.5
    lat = {f"wheelset{i}": (0.004 * np.sin(w * t + i), 0.004 * w * np.cos(w * t + i)) for i in range(1, 5)}
    lat.update({b: (0.006 * np.sin(w * t), 0.006 * w * np.cos(w * t)) for b in ("bogie1", "bogie2")})
    Y = 5e3 * np.sin(w * t)[:, None] * np.array([-1, 1] * 4)
    return synthetic.run(t, lateral=lat, lateral_force=Y)


def test_phase_portrait_in_consistent_units():
    fig = plots_vehicle.plot_phase(_hunting_run())
    check_figure(fig)
    ax = fig.axes[0]
    assert "[mm]" in ax.get_xlabel() and "[mm/s]" in ax.get_ylabel()
    x, y = ax.get_lines()[0].get_data()
    # a 4 mm, 2.5 Hz cycle: |dy/dt| up to 4·2π·2.5 = 62.8 mm/s, in the same unit as y
    assert np.max(np.abs(x)) == pytest.approx(4.0, rel=1e-3)
    assert np.max(np.abs(y)) == pytest.approx(4.0 * 2 * math.pi * 2.5, rel=1e-3)
    _close(fig)


def test_run_figures_are_titled_in_words():
    r = _hunting_run()
    for kind in ("lateral", "loops", "safety"):
        fig = r.plot(kind)
        words = check_figure(fig)
        assert any("25.0 m/s (90 km/h)" in w for w in words), kind
        _close(fig)


def test_safety_figure_shows_the_limits():
    r = _hunting_run()
    fig = r.plot("safety")
    sf = r.safety(None)
    ax_yq, ax_sy = fig.axes[0], fig.axes[1]
    levels = [ln.get_ydata()[0] for ln in ax_yq.get_lines() if ln.get_label().startswith("Nadal")]
    assert levels == [pytest.approx(sf["nadal_limit"])]
    lims = sorted(ln.get_ydata()[0] for ln in ax_sy.get_lines() if ln.get_color() == "r")
    assert lims == [pytest.approx(-1e-3 * sf["prudhomme_limit_N"]), pytest.approx(1e-3 * sf["prudhomme_limit_N"])]
    _close(fig)


def test_stuck_run_has_no_frequency():
    t = np.arange(0.0, 10.0, 5e-3)
    wobble = 2e-3 + 3e-5 * np.sin(2 * np.pi * 4.4 * t)      # held 2 mm off-centre, 30 µm wobble
    r = synthetic.run(t, lateral={b: wobble for b in BODIES if b != "carbody"})
    assert not r.oscillates()
    assert r.dominant_frequency("bogie2") is None and r.summary()["dominant_frequency_hz"] is None
    assert r.offsets()["bogie2"] == pytest.approx(2e-3) and r.oscillation_amplitudes()["bogie2"] == pytest.approx(3e-5, rel=1e-2)


# --- eigenvalues: damping ratio and frequency of the hunting modes, named by body -------------------------
WS = dict(mass=1380.0, yaw_inertia=906.0, r0=0.46, b0=0.75, conicity=0.2, f11=1.0e7, f22=1.0e7)
NAMES = ["wheelset1_y", "wheelset1_yaw", "wheelset1_y_rate", "wheelset1_yaw_rate"]


def test_eigenvalue_figure():
    # the linear wheelset on springs (Wickens 1965, test_analysis_linear): one hunting mode that loses
    # stability at the closed-form critical speed
    def jac(v):
        return wheelset_matrix(v, **WS, k_y=8.6e5, k_psi=1.78e6)

    res = linear_critical_speed(jac, 5.0, 150.0, n_grid=30, min_frequency_hz=0.3, state_names=NAMES)
    from railhunt.vehicle.layout import mode_body

    res.dominant_body = mode_body(res.mode, NAMES)
    assert res.status == "ok" and res.dominant_body == "wheelset1"
    fig = plots_hunting.plot_eigenvalues(res)
    words = check_figure(fig)
    ax_z, ax_f = fig.axes[0], fig.axes[1]
    assert ax_z.get_ylabel() == "damping ratio ζ [-]" and ax_f.get_ylabel() == "frequency [Hz]"
    mode1 = [ln for ln in ax_z.get_lines() if ln.get_label().startswith("mode 1")][0]
    assert mode1.get_label() == "mode 1: wheelset 1"
    v, z = mode1.get_data()
    ok = np.isfinite(z)
    v0 = np.interp(0.0, -z[ok], v[ok])              # ζ falls through zero at the critical speed
    assert v0 == pytest.approx(res.critical_speed, abs=0.02 * res.critical_speed)
    assert any("linear critical speed" in w and "wheelset 1" in w for w in words)
    _close(fig)


def test_an_undamped_mode_is_not_listed_as_a_hunting_mode():
    """The wheelset beside an undamped 14.9 Hz oscillator (a sticking friction spring; ζ = 1e-7 from
    round-off): the figure lists the wheelset's hunting mode and not the oscillator."""
    w = 2 * np.pi * 14.9

    def jac(v):
        a = np.zeros((6, 6))
        a[:4, :4] = wheelset_matrix(v, **WS, k_y=8.6e5, k_psi=1.78e6)
        a[4:, 4:] = [[0.0, 1.0], [-w * w, -2e-7 * w]]
        return a

    res = linear_critical_speed(jac, 5.0, 150.0, n_grid=30, min_frequency_hz=0.3, neutral_tol=1e-9,
                                state_names=NAMES + ["K_spring", "K_spring_rate"])
    assert res.status == "ok" and res.frequency_hz < 10.0
    fig = plots_hunting.plot_eigenvalues(res)
    modes = [ln for ln in fig.axes[1].get_lines() if ln.get_label().startswith("mode")]
    assert modes and all(np.nanmax(ln.get_ydata()) < 12.0 for ln in modes)      # the wheelset's modes only (≤ 10.6 Hz)
    _close(fig)


def test_a_described_vehicles_eigenvalue_figure_is_the_wagons():
    """Any vehicle's linear stability draws the damping ratio and frequency of its hunting modes, with a
    title, km/h and the modes named by body (the Cooperrider car: its rear bogie's wheelset hunts)."""
    from railhunt.studies import vehicle_hunting as H
    from railhunt.vehicle.model import VehicleModel

    res = H.linear_stability(VehicleModel("cooperrider"), 80.0, 130.0, n_grid=11)
    assert res.status == "ok" and res.dominant_body in ("wheelset3", "wheelset4", "frame2")   # the rear bogie
    fig = res.plot()
    words = check_figure(fig)
    ax_z, ax_f = fig.axes[0], fig.axes[1]
    assert ax_z.get_ylabel() == "damping ratio ζ [-]" and ax_f.get_ylabel() == "frequency [Hz]"
    assert fig._suptitle.get_text().startswith("Hunting modes of the linearised vehicle")
    assert "speed [km/h]" in words
    assert any(w.startswith("linear critical speed 109.0") and w.endswith(body_name(res.dominant_body)) for w in words)
    _close(fig)


# --- chaos: labelled in words ---------------------------------------------------------------------------
def test_chaos_scan_figure_in_words():
    speeds = np.array([30.0, 46.0, 52.0, 56.0])
    pts = np.full((4, 20, 2), np.nan)
    pts[:, :1, :] = 0.004
    pts[2, :, 1] = np.linspace(0.003, 0.006, 20)
    ds = xr.Dataset({"label": ("speed", ["periodic", "periodic", "chaotic", "periodic"]),
                     "lyapunov_exponent": ("speed", [0.01, -0.02, 1.5, 0.0]),
                     "lyapunov_standard_error": ("speed", [0.05] * 4),
                     "section_points": (("speed", "k", "coordinate"), pts)},
                    coords={"speed": speeds, "coordinate": ["wheelset1_y", "bogie2_y"]})
    fig = plots_chaos.plot_chaos_scan(ChaosScanResult(ds, message="ok: 4 speeds (3 periodic, 1 chaotic)"))
    words = check_figure(fig)
    assert any("bogie frame 2 lateral displacement" in w for w in words)
    assert any("wheelset 1 lateral velocity through zero" in w for w in words)
    assert any("largest Lyapunov" in w for w in words)
    assert not any("_" in w for w in words), [w for w in words if "_" in w]
    _close(fig)

    ds = xr.Dataset({"t_stop": (("dt", "speed"), [[25.0, 25.0, 3.1, 0.4], [25.0] * 4]),
                     "status": (("dt", "speed"), [["ok", "ok", "derailed", "wheel_unloaded"], ["ok"] * 4])},
                    coords={"dt": [5e-5, 2.5e-5], "speed": speeds})
    div = DivergenceResult([5e-5, 2.5e-5], speeds, ds, {5e-5: 52.0, 2.5e-5: math.nan},
                           message="ok: dt 5e-05 s: from 52 m/s")
    fig = div.plot()
    words = check_figure(fig)
    assert not any("_" in w for w in words), [w for w in words if "_" in w]
    _close(fig)
