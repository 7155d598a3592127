"""Track geometry (railhunt.track) and the curve terms of the vehicle kernel, on the code that runs."""
import math
from pathlib import Path

import numpy as np
import pytest

from railhunt.errors import RailhuntInputError
from railhunt.track import (Segment, Track, balance_speed, cant_angle, cant_deficiency, cant_height,
                            track_from_toml)
from railhunt.vehicle.model import VehicleModel

DATA = Path(__file__).resolve().parent / "data"
TWO_AXLE = str(DATA / "vehicles" / "two_axle.toml")


# --- geometry -------------------------------------------------------------------------------------
def test_cant_angle_of_dytsi_and_its_height():
    # MODEL.md §7: φ_se = 0.073399221302151 rad = asin(0.11/1.5), 110 mm cant on the 1500 mm base
    assert cant_angle(0.110) == pytest.approx(0.073399221302151, abs=1e-15)
    assert cant_height(0.073399221302151) == pytest.approx(0.110, abs=1e-15)


def test_cant_deficiency_is_en13803s_11_8_formula():
    # EN 13803: I = 11.8 V²/R − D [V km/h, R m, mm]; 11.8 = 1500/(9.81·3.6²) = 11.7978
    v_kmh, r, d = 100.0, 600.0, 0.100
    i = cant_deficiency(v_kmh / 3.6, r, cant_angle(d))
    assert i * 1e3 == pytest.approx(1500 / (9.81 * 3.6 ** 2) * v_kmh ** 2 / r - 100.0, rel=1e-12)
    assert cant_deficiency(balance_speed(r, cant_angle(d)), -r, cant_angle(d)) == pytest.approx(0.0, abs=1e-15)


def test_clothoid_and_cant_ramp_are_linear_between_curves():
    t = Track([Segment("straight", 100.0), Segment("transition", 50.0), Segment("curve", 200.0, 600.0, 0.06),
               Segment("transition", 40.0), Segment("curve", 100.0, -1000.0, 0.02)])
    s = np.array([50.0, 100.0, 125.0, 150.0, 250.0, 370.0, 390.0, 450.0])
    k = t.curvature(s)
    assert k[:2].tolist() == [0.0, 0.0] and k[2] == pytest.approx(0.5 / 600.0) and k[3] == k[4] == 1 / 600.0
    assert k[5] == pytest.approx(0.5 / 600.0 - 0.5 / 1000.0) and k[6] == k[7] == -1 / 1000.0
    r = t.cant(s)
    # positive cant raises the outer rail: the track rolls +φ in a right-hand curve, −φ in a left-hand one
    assert r[2] == pytest.approx(0.03) and r[4] == 0.06 and r[5] == pytest.approx(0.02) and r[7] == -0.02


def test_track_toml_unknown_keys_and_units():
    track, step = track_from_toml({"radius": 1600.0, "cant_height": 0.11, "step": 1.0})
    assert track.curvature(0.0) == 1 / 1600.0 and track.cant(5.0) == pytest.approx(0.073399221302151)
    assert step == 1.0
    with pytest.raises(RailhuntInputError, match="unknown key 'radious'"):
        track_from_toml({"radious": 1600.0})
    with pytest.raises(RailhuntInputError, match="cant"):
        track_from_toml({"radius": 1600.0, "cant": 0.07, "cant_height": 0.11})
    with pytest.raises(RailhuntInputError, match="transition must lie between"):
        track_from_toml({"segment": [{"kind": "transition", "length": 10.0}, {"kind": "straight", "length": 5.0}]})
    with pytest.raises(RailhuntInputError, match="unknown key 'lenght'"):
        track_from_toml({"segment": [{"kind": "straight", "lenght": 10.0}]})


# --- the kernel on straight track: bit for bit what it was -----------------------------------------
@pytest.mark.parametrize("key,vehicle", [("y25_empty", "y25_empty"), ("cooperrider", "cooperrider"),
                                         ("two_axle", TWO_AXLE)])
def test_straight_track_is_bit_identical_to_the_kernel_before_track_inputs(key, vehicle):
    # tests/data/track/straight_rhs.npz: written by make_straight_rhs.py with railhunt at commit 1437de6
    ref = np.load(DATA / "track" / "straight_rhs.npz")
    m = VehicleModel(vehicle)
    for x, f, aux in zip(ref[f"{key}_x"], ref[f"{key}_f"], ref[f"{key}_aux"]):
        assert np.array_equal(m.rhs(0.0, x, 30.0), f)
        assert np.array_equal(m.auxiliary(0.0, x, 30.0), aux)
        # a straight track given explicitly, and a curve of infinite radius, are the same path
        assert np.array_equal(m.rhs(0.0, x, 30.0, track=Track.straight()), f)
        assert np.array_equal(m.rhs(0.0, x, 30.0, curve_radius=math.inf), f)


# --- the Cooperrider car in its curve: DYTSI's curve terms (MODEL.md §4, §6) ------------------------
def test_cooperrider_rhs_in_its_1600m_curve_is_model_md():
    """1000 states (positions within the table) at four speeds in DYTSI's curve, R = 1600 m and
    φ_se = asin(0.11/1.5) (MODEL.md §7): the assembled right-hand side equals the transcription
    (tests/reference/cooperrider_dytsi.py: ψ̃ = ψ + τ u2/R, the a v cos φ_se/R creepage terms, gravity
    and centrifugal force in the canted frame, the gyroscopic −[Ix + (Iy − Iz)]Ω cos φ_se v/R), to the
    same 1e-10 as on straight track (tests/test_vehicles.py)."""
    from reference.cooperrider_dytsi import CooperriderDytsi
    from test_vehicles import sampled_model_md_states

    radius, cant = 1600.0, 0.073399221302151
    ref = CooperriderDytsi(radius=radius, cant=cant)
    model = VehicleModel("cooperrider").set_track(curve_radius=radius, cant=cant)
    worst = 0.0
    curve_effect = 0.0
    straight = CooperriderDytsi(radius=math.inf)
    for k, (x_ref, x, v, perm, floor) in enumerate(sampled_model_md_states(model, seed=17)):
        f_ref = ref.rhs(x_ref, v)
        f = model.rhs(0.0, x, v)[perm]
        worst = max(worst, np.max(np.abs(f - f_ref) / np.maximum(np.abs(f_ref), floor)))
        if k < 20:
            curve_effect = max(curve_effect, np.max(np.abs(straight.rhs(x_ref, v) - f_ref) / np.maximum(np.abs(f_ref), floor)))
    assert worst < 1e-10
    assert curve_effect > 1e-3          # the curve terms are large against the tolerance


def test_curve_on_the_api_and_the_python_kernel_agree():
    m = VehicleModel(TWO_AXLE)
    x = m.static_equilibrium(speed=20.0)
    a = m.rhs(0.0, x, 20.0, curve_radius=500.0, cant=0.05)
    b = m.rhs(0.0, x, 20.0, curve_radius=500.0, cant=0.05, compiled=False)
    assert np.array_equal(a, b)
    # a left-hand curve is the mirror of the right-hand one
    assert not np.array_equal(a, m.rhs(0.0, x, 20.0))


# --- quasi-static curving of a free coned wheelset: closed forms ------------------------------------
def _free_coned_wheelset():
    """Wickens' coned wheelset (built-in wickens_wheelset: λ = 0.2, r0 = 0.46 m, b0 = 0.75 m, linear
    creep f11 = f22 = 1e7 N, no spin creep, no gravitational stiffness) with its springs removed."""
    from railhunt.errors import read_toml
    from railhunt.vehicle.description import build_description, description_path

    path = description_path("wickens_wheelset")
    data = read_toml(path)
    data.pop("element")
    for key in ("k_lateral", "k_longitudinal", "spring_spacing"):
        data["parameters"].pop(key)
    return VehicleModel(build_description(data, "free coned wheelset", base=path.parent))


@pytest.mark.parametrize("radius", [1000.0, -600.0])
def test_free_coned_wheelset_rolls_purely_at_the_offset_of_its_conicity(radius):
    """Steady state of the assembled model's own right-hand side in a curve (ÿ = ψ̈ = β̇ = 0, solved).

    Pure rolling of both wheels (Wickens 2003 §2.3; Garg & Dukkipati 1984 §6.3): the outer wheel runs
    V(1 + b0/R) (rolling radius r0 + λy) and the inner V(1 − b0/R) (r0 − λy), so
    (1 + k(y + b0))(r0 − λy) = (1 + k(y − b0))(r0 + λy), i.e. λ y (1 + k y) = k b0 r0, k = 1/R: to first
    order y = r0 b0/(λR) (1.725 mm at R = 1000 m). The creep forces vanish at pure rolling, so the only
    lateral creep force left balances the centrifugal force m V²/R with the lateral creepage of the yaw
    angle: 2 f22 ψ = m V²/R to first order. The kernel's own creepages are not linear in y and ψ
    (projections on the yawed contact frame), hence the 1e-6 and 1e-3 relative tolerances for the
    exact and first-order forms (measured: 2e-9 and 6e-6 relative).
    """
    from scipy.optimize import least_squares

    m = _free_coned_wheelset().set_track(curve_radius=radius)
    speed = 10.0
    iy, ipsi, isp = m.index("wheelset1_y"), m.index("wheelset1_yaw"), m.index("wheelset1_spin_rate")
    iyd, ipd = m.index("wheelset1_y_rate"), m.index("wheelset1_yaw_rate")

    def residual(v):
        x = m.zero_state()
        x[[iy, ipsi, isp]] = v
        d = m.rhs(0.0, x, speed)
        return [d[iyd], d[ipd], d[isp]]

    sol = least_squares(residual, [0.0, 0.0, 0.0], xtol=1e-15, ftol=1e-15, gtol=1e-15, x_scale=[1e-3, 1e-5, 1e-3])
    y, psi = sol.x[0], sol.x[1]
    assert np.max(np.abs(residual(sol.x))) < 1e-9
    r0, b0, lam, k = 0.46, 0.75, 0.2, 1.0 / radius
    exact = (-1.0 + math.sqrt(1.0 + 4.0 * k * k * b0 * r0 / lam)) / (2.0 * k)
    assert y == pytest.approx(exact, rel=1e-6)
    assert y == pytest.approx(r0 * b0 / (lam * radius), rel=1e-3)      # outwards: +y in a right-hand curve
    assert abs(psi) == pytest.approx(1380.0 * speed ** 2 / (abs(radius) * 2 * 1.0e7), rel=1e-3)


# --- steady curving study on any vehicle ------------------------------------------------------------
@pytest.mark.parametrize("vehicle", [TWO_AXLE, "cooperrider"])
def test_steady_curving_rails_carry_the_whole_vehicle(vehicle, tmp_path):
    """In a steady state the rails carry the vehicle's weight and centripetal force: in the canted
    track frame ΣY = −M (V²/R cos φ − g sin φ) and ΣQ = M (g cos φ + V²/R sin φ) over the wheels, M the
    whole mass (Newton's second law for the vehicle at rest in the curve's frame). At 100 mm cant
    deficiency every wheelset sits outwards of the centre line (+y in a right-hand curve)."""
    from railhunt.studies.curving import steady_curving
    from railhunt.track import cant_angle, speed_for_deficiency

    m = VehicleModel(vehicle)
    radius, cant = 1200.0, cant_angle(0.08)
    speed = speed_for_deficiency(0.100, radius, cant)
    r = steady_curving(m, radius, cant, speed)
    assert r.status == "ok", r.message
    assert r.cant_deficiency == pytest.approx(0.100, rel=1e-12)
    mass = sum(b.mass for b in m.description.bodies) + sum(w.mass for w in m.description.wheelsets)
    g = m.description.gravity
    lateral = mass * (speed ** 2 / radius * math.cos(cant) - g * math.sin(cant))
    vertical = mass * (g * math.cos(cant) + speed ** 2 / radius * math.sin(cant))
    # to the Newton residual left (1e-9 m/s² against g; measured 1e-13 relative)
    assert r.Y.sum() == pytest.approx(-lateral, rel=1e-9)
    assert r.Q.sum() == pytest.approx(vertical, rel=1e-9)
    assert np.all(r.lateral_offset > 0.0)
    assert np.all(r.Q[:, 0] > r.Q[:, 1])          # the outer (left) wheels carry more at a cant deficiency
    ds = r.to_xarray()
    assert ds["Y"].attrs["units"] == "N" and ds.attrs["status"] == "ok"
    fig = r.plot()
    fig.savefig(tmp_path / "curving.png")
    assert m.track[0, 4] == 0.0                   # the model is back on straight track


def test_curving_mirror_left_hand_curve():
    from railhunt.studies.curving import steady_curving

    m = VehicleModel(TWO_AXLE)
    right = steady_curving(m, 800.0, 0.05, 22.0)
    left = steady_curving(m, -800.0, 0.05, 22.0)
    assert left.lateral_offset == pytest.approx(-right.lateral_offset, rel=1e-6, abs=1e-12)
    assert left.angle_of_attack == pytest.approx(-right.angle_of_attack, rel=1e-6, abs=1e-12)
    assert left.Q[:, ::-1] == pytest.approx(right.Q, rel=1e-6)


def test_cooperrider_linear_critical_speed_in_its_curve_agrees_with_the_transcription():
    """The linear critical speed in DYTSI's 1600 m curve with 110 mm cant (MODEL.md §7), by
    railhunt's linear stability at the steady state in the curve (10–40 m/s). The independent
    transcription (tests/reference/cooperrider_dytsi.py) checks both halves: our steady state is
    one of its own right-hand side (accelerations below 1e-9), and its Jacobian's hunting
    eigenvalue (the lateral mode near 2.7 Hz) is damped 0.3 m/s below our critical speed and
    growing 0.3 m/s above it (measured: 26.62 m/s, 2.74 Hz)."""
    from reference.cooperrider_dytsi import STATE_NAMES, CooperriderDytsi

    from railhunt.studies.vehicle_hunting import linear_stability

    radius, cant = 1600.0, 0.073399221302151
    m = VehicleModel("cooperrider").set_track(curve_radius=radius, cant=cant)
    res = linear_stability(m, 10.0, 40.0)
    vc = res.critical_speed
    assert 10.0 < vc < 40.0
    ref = CooperriderDytsi(radius=radius, cant=cant)
    ours = [s[0] for s in m.state_table()]
    perm = np.array([ours.index(n) for n in STATE_NAMES])
    growth = []
    for v in (vc - 0.3, vc + 0.3):
        x = m.static_equilibrium(speed=v)[perm]
        assert np.max(np.abs(ref.rhs(x, v)[1::2][:15])) < 1e-9      # car and frame accelerations
        lam = np.linalg.eigvals(ref.jacobian(x, v))
        hunting = lam[(np.abs(lam.imag) / (2 * np.pi) > 1.0) & (np.abs(lam.imag) / (2 * np.pi) < 5.0)]
        growth.append(np.max(hunting.real))
    assert growth[0] < 0.0 < growth[1]


def test_each_body_reads_the_track_at_its_own_distance():
    """In a clothoid the kernel's curvature, roll and yaw reference of every body are those of the
    track at s0 + V t + x_b (eqs. §T1–§T2), read from the kernel's own scratch after an evaluation."""
    from railhunt.vehicle import kernel as K

    track = Track([Segment("straight", 50.0), Segment("transition", 80.0), Segment("curve", 500.0, 700.0, 0.08)],
                  start=70.0)   # the reference point at s = 96 m at t = 1.3 s: in the transition
    m = VehicleModel("cooperrider").set_track(track, ds=0.25)
    t, v = 1.3, 20.0
    m.rhs(t, m.zero_state(), v)
    a = m.assembly
    nt = a.bpos.shape[0]
    to = K.W_BASE + 18 * nt + K.WS_SCRATCH * a.iw.shape[0] + 3 * a.blk.shape[0] + 16
    sref = 70.0 + v * t
    k0 = float(track.curvature(sref))
    for b in range(nt):
        xb = a.bpos[b, 0]
        o = to + K.TR_PER_BODY * b
        kb = float(track.curvature(sref + xb))
        assert m.work[o + K.TR_K] == pytest.approx(kb, rel=1e-12, abs=1e-15)
        assert m.work[o + K.TR_ROLL] == pytest.approx(float(track.cant(sref + xb)), rel=1e-12, abs=1e-15)
        assert m.work[o + K.TR_PSI] == pytest.approx(-xb * (k0 + kb) / 2, rel=1e-12, abs=1e-15)
    assert len({round(m.work[to + K.TR_PER_BODY * b + K.TR_K], 12) for b in range(4)}) == 4   # all in the ramp


def test_the_crossing_mode_in_a_curve_is_the_hunting_mode():
    """The Cooperrider car in its 1600 m curve with 110 mm cant (DYTSI's inputBifurcation-Cooperrider-1600m):
    linearised at each speed's steady curving state, the 2.7 Hz hunting mode crosses near 26.6 m/s
    (wheelsets ~3.3 mm off centre, where the RSGEO table's conicity is ~6 times its centre value).
    At the root its Re λ ≈ 0 falls under the neutral filter; the mode is named from just above it,
    not as the nearly neutral 7.93 Hz frame pitch."""
    from railhunt.studies import vehicle_hunting as H
    from railhunt.vehicle.model import VehicleModel

    car = VehicleModel("cooperrider")
    car.set_track(curve_radius=1600.0, cant=0.073399221302151)
    lin = H.linear_stability(car, 20.0, 32.0, n_grid=7)
    assert 25.0 < lin.critical_speed < 28.0, lin.message
    assert 2.4 < lin.frequency_hz < 3.1, lin.message
    assert lin.critical_eigenvalue.real == pytest.approx(0.0, abs=1e-3 * abs(lin.critical_eigenvalue))
