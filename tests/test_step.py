"""The automatic time step (issue 25, item 3; railhunt.studies.step): sized at rest, at the start
and against both flanges, then checked by step doubling from the run's own start, so that it is
right for a vehicle that is not built in: the two-axle wagon of tests/data/vehicles/two_axle.toml,
written from docs/vehicles.md alone. References are independent runs at 5e-5 s."""
import math
from pathlib import Path

import numpy as np
import pytest

from railhunt.solver import rk4_stable_step
from railhunt.studies import step as S
from railhunt.studies import vehicle_hunting as H
from railhunt.vehicle.model import VehicleModel
from test_cli_wagon import cli, refused

TWO_AXLE = Path(__file__).resolve().parent / "data" / "vehicles" / "two_axle.toml"
FINE = 5e-5           # the reference step [s] (the seed's)


@pytest.fixture(scope="module")
def wagon():
    return VehicleModel(TWO_AXLE)


def static_rule(model, speed, safety=H.STEP_SAFETY):
    """The automatic step before issue 25: sized at the static equilibrium alone [s]."""
    rho = S.spectral_radius(model, model.static_equilibrium(speed=speed), speed)
    return next(h for h in H.NICE_STEPS if h <= safety * rk4_stable_step(rho))


def excursions(r, lat):
    """Largest |y| of every body over the whole run and over its last second [m]."""
    y = r.states[:, lat]
    return np.concatenate([np.max(np.abs(y), axis=0), np.max(np.abs(y[r.t >= r.t[-1] - 1.0]), axis=0)])


def test_flange_offsets_from_the_contact_tables(wagon):
    """Where the sizing puts the wheelsets against their flanges: on S1002/UIC60 1:40 from the
    profiles (two-axle wagon) and from DYTSI's RSGEO table (Cooperrider), the first y at which the
    contact angle reaches half its largest, the same on both sides; none on Wickens' cones."""
    for model in (wagon, VehicleModel("cooperrider")):
        left, right = S.flange_offset(model, 0), S.flange_offset(model, 1)
        assert 5e-3 < left < 10e-3 and right == pytest.approx(-left)
        y, angle = S.contact_angles(model, 0, 0)
        k = int(np.argmin(np.abs(y - left)))
        top = np.max(np.abs(angle))
        assert abs(angle[k]) >= 0.5 * top > np.max(np.abs(angle[(y > 0) & (y < left - 1e-9)]))
    assert S.flange_offset(VehicleModel("wickens_wheelset"), 0) is None


def test_the_two_axle_wagon_stands_on_its_wheels(wagon):
    """Its static equilibrium (which the solver misses from the rigid pose, where the Hertz law has
    no stiffness: model.static_equilibrium starts again pressed in): each wheel carries a quarter of
    the weight, the carbody 24.5 kN per axle box on its springs."""
    p = wagon.description.parameters
    x = wagon.static_equilibrium(speed=40.0)
    aux = wagon.auxiliary(0.0, x, 40.0)
    q = [aux[wagon.aux_index(f"wheelset{i}_{s}_vertical_force")] for i in (1, 2) for s in ("left", "right")]
    weight = (p["car_mass"] + 2 * p["wheelset_mass"]) * p["g"]
    assert q == pytest.approx([weight / 4] * 4, rel=1e-6)
    assert np.max(np.abs(wagon.rhs(0.0, x, 40.0)[wagon.state_kinds() == 1])) < 1e-6


@pytest.mark.parametrize("speed", [
    40.0,                          # the user's case (issue 25): from the 5 mm start, on the treads
    100.0,                         # from the 5 mm start into hunting against the flanges (6.3 mm)
])
def test_automatic_step_matches_a_fine_step(wagon, speed):
    """At the automatic step, the largest lateral excursion of every body over the whole run
    (transients included) and over its last second is within 2 % of a 5e-5 s run (relative to
    0.1 mm at least: a body that hardly moves)."""
    lat = H.lateral_indices(wagon)
    r = H.run(wagon, speed, 2.0)
    ref = H.run(wagon, speed, 2.0, dt=FINE)
    assert r.status == ref.status == "ok", r.message
    assert r.step.rule == "automatic" and r.step.checked, r.step.note()
    a, b = excursions(r, lat), excursions(ref, lat)
    assert np.max(np.abs(a - b) / np.maximum(b, 1e-4)) < 0.02, (r.dt, a, b)
    # the wheelsets reach their flanges at 100 m/s and stay on the treads at 40
    assert (np.max(b[:2]) > S.flange_offset(wagon, 0)) == (speed > 50.0)


def test_a_start_against_the_flange_is_not_shown(wagon):
    """Every wheelset moved 6.5 mm (into flange contact) without its lift and roll (a state given as
    it is; a perturbation moves the wheelsets on their rails): one wheel pressed into its rail at
    816 kN, 26 times its load. The motion after that blow is so sensitive that dt and dt/2 stay apart
    (18.6 % at 0.25 ms; 2.5 % still at 31 µs, measured): the run says that its step's accuracy is not
    shown."""
    x0 = wagon.static_equilibrium(speed=30.0)
    for w in wagon.description.wheelsets:
        x0[wagon.index(f"{w.name}_y")] += 6.5e-3
    r = H.run(wagon, 30.0, 1.0, x0=x0)
    assert r.status == "ok" and not r.step.checked
    assert "accuracy is not shown" in r.message


def test_the_step_sized_at_rest_alone_was_wrong(wagon):
    """What the test above guards: the step sized at the static equilibrium alone (1.25 ms) puts a
    body's largest excursion more than 2 % (measured 13.7 %) away from the 5e-5 s run where the
    wheelsets hunt hard against their flanges (120 m/s), silently. (From a start with the wheelsets
    on their rails it is within 0.2 % at 40–80 m/s; the 10 mm against 1.17 mm of issue 25 came with
    the old start, one wheel dug into its rail.)"""
    lat = H.lateral_indices(wagon)
    old = static_rule(wagon, 120.0)
    assert old == 1.25e-3
    a = excursions(H.run(wagon, 120.0, 2.0, dt=old), lat)
    b = excursions(H.run(wagon, 120.0, 2.0, dt=FINE), lat)
    assert np.max(np.abs(a - b) / np.maximum(b, 1e-4)) > 0.02


def test_the_check_refines_a_too_large_candidate(wagon):
    """The old automatic step (1.25 ms) as the candidate at 40 m/s: the check finds h and h/2
    apart, halves until they agree, and hands back the run over its window at the step chosen."""
    x0 = wagon.static_equilibrium(speed=40.0)
    for w in wagon.description.wheelsets:
        x0[wagon.index(f"{w.name}_y")] += 5e-3
    choice, head = H.choose_step(wagon, 40.0, x0, 2.0, candidate=1.25e-3)
    assert choice.tried[0][0] == 1.25e-3 and choice.tried[0][1] > S.CHECK_TOLERANCE
    assert choice.checked and choice.dt <= 1.25e-3 / 4 and choice.difference <= S.CHECK_TOLERANCE
    assert [h for h, _ in choice.tried] == [1.25e-3 / 2 ** k for k in range(len(choice.tried))]
    assert head.t[-1] == pytest.approx(S.CHECK_WINDOW) and head.status == "ok"
    assert choice.shown and "agree within" in choice.note()


def test_a_step_whose_accuracy_is_not_shown_says_so(wagon, monkeypatch):
    """No halving allowed: the run goes on at the candidate, and its message, its step and the
    critical speed's note say that the step's accuracy is not shown."""
    monkeypatch.setattr(S, "MAX_HALVINGS", 0)
    monkeypatch.setattr(H, "_sized_step", lambda model, speed, start=None: (1.25e-3, 1.25e-3, 2.2e3, "forced"))
    r = H.run(wagon, 100.0, 1.0)            # against the flanges: 1.25 ms and 0.625 ms differ by 0.61 %
    assert r.status == "ok" and r.dt == 1.25e-3
    assert not r.step.checked and not r.step_shown and r.step.difference > S.CHECK_TOLERANCE
    assert "accuracy is not shown" in r.message and "still differ" in r.message
    assert "not shown at 1 speed(s) (100 m/s" in H.steps_not_shown_note([r])
    # a critical speed bracketed by that run is a contradiction (status "warning"); one bracketed
    # elsewhere only carries the note
    assert "not shown at the bracket's end(s) 100.00 m/s" in H.bracket_steps_not_shown([r], (99.9, 100.0))[0]
    assert H.bracket_steps_not_shown([r], (17.1, 17.2)) == []
    assert r.to_xarray().attrs["dt_checked"] == 0
    # a given step is the caller's: not checked, and not flagged either
    g = H.run(wagon, 40.0, 0.5, dt=2.5e-4)
    assert g.step.rule == "given" and not g.step_shown and "not shown" not in g.message


def test_a_halving_that_does_not_help_stops_the_check():
    """Step doubling on synthetic runs: an error that halving removes is refined away; a
    difference that halving leaves (a sensitive motion) stops the check with the reason."""
    def smooth(h):              # RK4-like: the excursion off by (h / 1 ms)^4 × 10 %
        y = np.full((10, 1), 1e-3 * (1 + 0.1 * (h / 1e-3) ** 4))
        return h, y

    h, ok, d, tried, why, run = S.doubling_check(smooth, 1e-3, window=0.5)
    assert ok and why == "" and run == h and h == 2.5e-4 and d <= S.CHECK_TOLERANCE

    def sensitive(h):           # 3 % apart whatever the step
        return h, np.full((10, 1), 1e-3 * (1 + 0.03 * (math.log2(1e-3 / h) % 2)))

    h, ok, d, tried, why, run = S.doubling_check(sensitive, 1e-3, window=0.5)
    assert not ok and len(tried) == 2 and h == 5e-4 and "did not reduce" in why


def test_cooperrider_and_y25_keep_their_steps():
    """Sizing at the start and at the flanges and the check cost the built-in vehicles no speed:
    on them the flange states are softer than rest (Cooperrider at 115 m/s: |λ| 1637 against 1673
    1/s; Y25: 1435 against 1506), so their steps are those sized at rest, and they pass the check.
    The Y25's elastic contact, whose Hunt–Crossley damping grows with the flange load, reaches by
    its checks the 0.25 ms that its 40 m/s flange cycle needs: measured (issue 25) 1.46 mm from the
    5e-5 s trajectory within 2.5 s at 0.5 ms, 0.59 mm at 0.25 ms (RK4 at 2.5e-5 s: 0.49 mm)."""
    from railhunt.studies.simulate import simulate_vehicle
    from railhunt.vehicle.wagon import WagonModel

    car = VehicleModel("cooperrider")
    for v in (52.5, 115.0):
        r = H.run(car, v, 1.0)
        assert r.step.checked, r.step.note()
        assert r.dt >= static_rule(car, v) and r.dt >= 1e-3
    wagon = WagonModel(formulation="rigid")
    for v in (25.0, 40.0):
        r = H.run(wagon, v, 1.0)
        assert r.step.checked, r.step.note()
        assert r.dt >= static_rule(wagon, v, H._step_safety(wagon)), r.step.note()
        if r.status != "ok":    # rigid contact at 40 m/s: a wheel unloads at 0.27 s, at h as at h/2
            assert math.isfinite(r.step.until) and "where both stop by the same event" in r.step.note()
    r = simulate_vehicle(WagonModel(), 40.0, 3.0)
    assert r.step_shown and r.dt <= 2.5e-4 * (1 + 1e-12), (r.dt, r.options)


@pytest.mark.parametrize("vehicle", ["y25_empty", str(TWO_AXLE)])
def test_the_low_speed_step_is_set_by_the_wheelsets_spin(vehicle):
    """Below about 10 m/s the stiffest mode of the assembled right-hand side is the wheelsets' spin
    perturbation, damped by longitudinal creep: ξx ∝ r β̇ / V gives λ ∝ −Σ f11 r² / (I_y V), so
    |λ| V is constant and the automatic step shrinks with the speed (docs/speed.md, "Low speeds").
    On the Y25, whose wheelsets also move along the track, the mode couples x: the damping acts on
    ẋ − r0 β̇ (rank one), so the eigenvector's ẋ/β̇ is (1/m)/(r0/I_y) = I_y / (m r0)."""
    model = VehicleModel(vehicle)
    names = [n for n, _, _ in model.state_table()]
    rho = {v: S.spectral_radius(model, model.static_equilibrium(speed=v), v) for v in (2.0, 4.0)}
    assert rho[2.0] * 2.0 == pytest.approx(rho[4.0] * 4.0, rel=1e-3)
    lam, vec, top = S.stiffest_mode(model, model.static_equilibrium(speed=2.0), 2.0)
    assert abs(lam.imag) < 1e-6 * abs(lam) and lam.real == pytest.approx(-rho[2.0], rel=1e-9)
    assert top.endswith(("_pitch_rate", "_spin_rate")), top
    v = np.abs(vec)
    ws = next(w for w in model.description.wheelsets if top.startswith(w.name + "_"))
    if f"{ws.name}_x_rate" in names:
        ratio = v[names.index(f"{ws.name}_x_rate")] / v[names.index(top)]
        assert ratio == pytest.approx(ws.inertia[1] / (ws.mass * ws.position[2]), rel=0.01)
    # the step follows: the sized candidate is within RK4's real-axis limit 2.785/|λ| (× the safety)
    assert H.auto_step(model, 2.0) <= H._step_safety(model) * rk4_stable_step(rho[2.0]) * (1 + 1e-12)


def test_a_pair_of_runs_that_stopped_does_not_agree():
    """Two runs that both stopped early (non-finite within the first samples) can hold the same
    samples: that is not agreement. The check halves past them, and agrees where the runs reach the
    end; when no pair does, the step's accuracy is not shown and the reason says why."""
    def unstable_above(limit):
        def segment(h):
            y = np.full((10, 1), 1e-3 * (1 + 0.01 * (h / 1e-3) ** 4))
            if h > limit:       # diverged at its first samples: what is left looks alike at h and h/2
                return h, np.full((2, 1), 5e-3), "non-finite state at t = 0.0002 s"
            return h, y, ""
        return segment

    h, ok, d, tried, why, run = S.doubling_check(unstable_above(6e-4), 4e-3, window=0.5)
    assert ok and h == 5e-4 and run == h and d <= S.CHECK_TOLERANCE
    assert [t for t, _ in tried] == [4e-3, 2e-3, 1e-3, 5e-4] and all(math.isinf(e) for _, e in tried[:3])

    h, ok, d, tried, why, run = S.doubling_check(unstable_above(1e-5), 4e-3, window=0.5)
    assert not ok and math.isinf(d) and len(tried) == S.MAX_HALVINGS + 1 and h == 5e-4
    assert "stopped before the end of its 0.5 s (non-finite state" in why
    choice = S.StepChoice(dt=h, rule="automatic", limit=4e-3, rho=1e3, stiffest="static", checked=ok,
                          difference=d, window=0.5, tried=tried, why=why)
    assert choice.unshown and "agree" not in choice.note() and "accuracy is not shown" in choice.note()

    # the same physical event (the model's check code 202: a wheel unloads) at h and h/2 in the same
    # output sample: the motions up to it are compared; a different event, or one at h only, is not
    def event_at(codes):
        def segment(h):
            y = np.full((6, 1), 1e-3 * (1 + 0.01 * (h / 1e-3) ** 4))
            code = codes(h)
            return h, y, (S.Stop("stopped: wheelset2 left wheel unloaded", code) if code else None)
        return segment

    h, ok, d, tried, why, run = S.doubling_check(event_at(lambda h: 202), 1e-3, window=0.5)
    assert ok and h == 5e-4 and d <= S.CHECK_TOLERANCE and 0.005 < tried[0][1] < 0.01   # compared, 0.9 % apart
    h, ok, d, tried, why, run = S.doubling_check(event_at(lambda h: 202 if h > 6e-4 else 203), 1e-3, window=0.5)
    assert ok and h == 5e-4 and math.isinf(tried[0][1])
    h, ok, d, tried, why, run = S.doubling_check(event_at(lambda h: 202 if h > 6e-4 else 0), 1e-3, window=0.5)
    assert ok and h == 5e-4 and math.isinf(tried[0][1])


def test_the_check_does_not_take_stopped_runs_for_agreeing_ones(wagon):
    """On the two-axle wagon at 40 m/s (RK4's limit 0.56 ms at its perturbed start) from a candidate
    of 5 ms: the runs at 5 and 2.5 ms leave the contact table within the window; one halving allowed,
    the step is not shown; three, the check gets past them to runs that reach the end."""
    x0 = wagon.static_equilibrium(speed=40.0)
    for w in wagon.description.wheelsets:
        x0[wagon.index(f"{w.name}_y")] += 5e-3
    choice, head = H.choose_step(wagon, 40.0, x0, 2.0, candidate=5e-3, max_halvings=1)
    assert [h for h, _ in choice.tried] == [5e-3, 2.5e-3] and all(math.isinf(d) for _, d in choice.tried)
    assert not choice.checked and choice.unshown and head.status != "ok"
    assert "stopped before the end" in choice.note() and "accuracy is not shown" in choice.note()
    choice, head = H.choose_step(wagon, 40.0, x0, 2.0, candidate=5e-3)
    assert math.isinf(choice.tried[0][1]) and math.isfinite(choice.tried[-1][1])
    assert choice.dt < 2.5e-3 and head.status == "ok"


def _too_stiff(tmp_path):
    """The two-axle wagon with an absurd vertical primary stiffness in SI (1e15 N/m per box): RK4's
    limit at rest is about 1e-6 s, below the smallest automatic step."""
    text = TWO_AXLE.read_text(encoding="utf-8")
    old = 'k_vertical = { value = 1.0e6, unit = "N/m"'
    assert old in text
    f = tmp_path / "stiff.toml"
    f.write_text(text.replace(old, 'k_vertical = { value = 1.0e15, unit = "N/m"'), encoding="utf-8")
    return f


def test_a_vehicle_too_stiff_for_the_automatic_step_is_refused(tmp_path):
    """Not run at 5e-6 s above RK4's limit (where it diverges, and its check at h/2 with it): a
    one-line input error with the stiffest state, its |λ|, the limit and what to check."""
    from railhunt.errors import RailhuntInputError

    model = VehicleModel(_too_stiff(tmp_path))
    stable, rho, where = S.stable_limit(model, 30.0, S.sizing_states(model, model.static_equilibrium(speed=30.0)))
    assert stable < H.NICE_STEPS[-1]
    with pytest.raises(RailhuntInputError) as err:
        H.run(model, 30.0, 0.5)
    text = str(err.value)
    assert "\n" not in text and text.startswith(str(tmp_path / "stiff.toml"))
    assert f"|λ| {rho:.4g} 1/s at the {where} state" in text and f"limit {stable:.3g} s" in text
    assert "mostly in wheelset" in text and "units" in text and "--dt" in text
    # a given step is the caller's: it is not refused
    r = H.run(model, 30.0, 0.005, dt=1e-6)
    assert r.step.rule == "given" and r.t[-1] > 0


@pytest.mark.parametrize("command", [["simulate", "--speed", "30", "--duration", "1", "--no-plots"],
                                     ["sweep", "--speeds", "20,30", "--duration", "1", "--scheduler", "serial"],
                                     ["critical-speed", "--quick"]])
def test_the_commands_refuse_a_vehicle_too_stiff_for_the_automatic_step(capsys, tmp_path, command):
    f = _too_stiff(tmp_path)
    refused(capsys, *command, "--vehicle", f, "--out", tmp_path / "o",
            words=[str(f), "too stiff for the automatic step", "1/s at the", "--dt"])


# --- the command line ---------------------------------------------------------------------------------
def test_sweep_takes_dt_for_a_vehicle_file(capsys, tmp_path):
    import xarray as xr

    code, out, err = cli(capsys, "sweep", "--vehicle", TWO_AXLE, "--speeds", "40", "--duration", "1",
                         "--dt", "2.5e-4", "--out", tmp_path)
    assert code in (0, None), err
    ds = xr.open_dataset(tmp_path / "sweep.nc")
    assert float(ds["dt"][0]) == 2.5e-4 and int(ds["dt_shown"][0]) == 0


def test_critical_speed_takes_dt_for_a_vehicle_file(capsys, tmp_path):
    import json
    import shutil

    from railhunt.vehicle.description import description_path

    mine = tmp_path / "wheelset.toml"
    shutil.copy(description_path("wickens_wheelset"), mine)
    code, out, err = cli(capsys, "critical-speed", "--vehicle", mine, "--quick", "--dt", "1e-3", "--out", tmp_path / "cs")
    assert code in (0, None), err
    s = json.loads((tmp_path / "cs" / "critical_speed.json").read_text())
    assert s["dt_s"] == 1e-3 and math.isfinite(s["linear_critical_speed_m_s"])


@pytest.mark.parametrize("command", ["sweep", "critical-speed", "report", "simulate"])
@pytest.mark.parametrize("dt", ["0", "-1e-4", "nan"])
def test_bad_dt_is_one_line(capsys, tmp_path, command, dt):
    refused(capsys, command, "--vehicle", TWO_AXLE, "--dt", dt, "--out", tmp_path, words=["dt"])


@pytest.mark.parametrize("command", ["critical-speed", "report"])
def test_a_bad_dt_on_the_y25_is_one_line(capsys, tmp_path, command):
    # the Y25's critical-speed and report take --dt (tests/test_cli_wagon.py: it reaches every run)
    refused(capsys, command, "--dt", "-1e-4", "--out", tmp_path, words=["--dt"])
