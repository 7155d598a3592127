"""The independent DYTSI Cooperrider reference (tests/reference/cooperrider_dytsi.py) against the facts
that tests/data/cooperrider/MODEL.md states about the model as coded (DYTSI commit 8c3d6003).

The reference is the oracle railhunt's assembled Cooperrider car is compared with; these tests check
the oracle itself, each against a number or a property MODEL.md gives, or against the raw rows of the
RSGEO table (not through the oracle's splines)."""
import math

import numpy as np
import pytest

from reference.cooperrider_dytsi import (BODIES, STATE_NAMES, STATE_UNITS, CooperriderDytsi, Derailment,
                                         mirror)

I = {n: i for i, n in enumerate(STATE_NAMES)}


@pytest.fixture(scope="module")
def model():
    return CooperriderDytsi()


@pytest.fixture(scope="module")
def straight():
    """The same car with every 1/R term exactly 0 (R = ∞ instead of the XML's 1e99 m)."""
    return CooperriderDytsi(radius=math.inf)


@pytest.fixture(scope="module")
def row0(model):
    """The table row nearest η = 0 (η = −5.2e-16 m, README), read from the file's numbers."""
    return model.table[np.argmin(np.abs(model.table[:, 0]))]


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    xs = rng.normal(scale=1e-3, size=(n, 66))
    for w in range(1, 5):                       # wheelsets anywhere on the table, tread to flange
        xs[:, I[f"wheelset{w}_y"]] = rng.uniform(-0.0165, 0.0165, n)
        xs[:, I[f"wheelset{w}_z"]] = rng.normal(scale=2e-5, size=n)   # mostly on the rails: q0 ≈ 1e-4 m
        xs[:, I[f"wheelset{w}_roll"]] = rng.normal(scale=3e-5, size=n)
        xs[:, I[f"wheelset{w}_spin_rate"]] = rng.normal(scale=0.3, size=n)
    return xs, rng.uniform(10.0, 160.0, n)


def test_state_names_and_units():
    # MODEL.md §1 state table: 3 × 10 rigid-body states, 4 × 9 wheelset states, in DYTSI order
    assert len(STATE_NAMES) == len(set(STATE_NAMES)) == len(STATE_UNITS) == 66
    assert STATE_NAMES[:10] == ("carbody_y", "carbody_y_rate", "carbody_z", "carbody_z_rate",
                                "carbody_roll", "carbody_roll_rate", "carbody_pitch", "carbody_pitch_rate",
                                "carbody_yaw", "carbody_yaw_rate")
    assert STATE_NAMES[30:39] == ("wheelset1_y", "wheelset1_y_rate", "wheelset1_z", "wheelset1_z_rate",
                                  "wheelset1_roll", "wheelset1_roll_rate", "wheelset1_spin_rate",
                                  "wheelset1_yaw", "wheelset1_yaw_rate")
    assert I["frame2_pitch_rate"] == 27 and I["wheelset3_spin_rate"] == 54 and I["wheelset4_yaw_rate"] == 65
    assert {STATE_UNITS[I[n]] for n in ("frame1_y", "wheelset2_z")} == {"m"}
    assert STATE_UNITS[I["wheelset3_spin_rate"]] == "rad/s" and STATE_UNITS[I["carbody_yaw"]] == "rad"


def test_static_preloads_and_deflections(model):
    # MODEL.md §2 end (GeneralModel::setupStaticLoads, g = 9.81): given to 0.01 N and 1e-6 / 1e-7 m
    assert model.P_s == pytest.approx(108_861.57, abs=0.005)
    assert model.P_p == pytest.approx(61_589.39, abs=0.005)
    assert model.deflection_s == pytest.approx(0.326617, abs=5e-7)
    assert model.deflection_p == pytest.approx(0.0168923, abs=5e-8)


def test_link_geometry_gives_the_rest_vectors_of_model_md(model):
    # MODEL.md §2 table, last column: rest vector U − L of each link [m] (σ = ±1 frame 1/2,
    # τ = ±1 leading/trailing, s = ±1 left/right), vertical ones lengthened by P/k
    expected = {"secondary lateral": lambda s, sig, tau: (0, 0.3 * s, 0),
                "secondary vertical": lambda s, sig, tau: (0, 0, 0.3 + 0.326617),
                "yaw": lambda s, sig, tau: (0.759 * sig, 0, 0),
                "primary lateral": lambda s, sig, tau: (0, 0.3 * s, 0),
                "primary vertical": lambda s, sig, tau: (0, 0, 0.725 + 0.0168923),
                "primary longitudinal": lambda s, sig, tau: (-0.725 * tau, 0, 0)}
    assert len(model.link_names) == 36           # 4 × 3 secondary + 8 × 3 primary pairs
    for i, name in enumerate(model.link_names):
        s = 1 if name.startswith("left") else -1
        kind = next(k for k in sorted(expected, key=len, reverse=True) if k in name)
        body = name.split()[-1]
        sig = 1 if body in ("frame1", "wheelset1", "wheelset2") else -1
        tau = {"wheelset1": 1, "wheelset2": -1, "wheelset3": 1, "wheelset4": -1}.get(body, 0)
        np.testing.assert_allclose(model.link_rest[i], expected[kind](s, sig, tau), atol=5e-7, err_msg=name)


def test_table_lookup_is_the_natural_cubic_spline_through_the_rows(model):
    # README: every column 1–12 is a GSL cspline (natural) in η; the combined lookup must be it
    eta = np.random.default_rng(3).uniform(-0.017, 0.017, 200)
    combined = model.lookup(eta)
    for j in range(1, 13):
        assert np.array_equal(combined[:, j - 1], model.splines[j](eta)), f"column {j}"
        curvature = model.splines[j](model.table[:, 0], 2)
        assert np.all(np.abs(curvature[[0, -1]]) <= 1e-9 * np.max(np.abs(curvature))), f"column {j}"
    rows = model.table[::97]
    np.testing.assert_allclose(model.lookup(rows[:, 0]), rows[:, 1:], rtol=1e-12, atol=1e-18)
    # MODEL.md §3: r̄0 = r(η = 0) = 0.4248829 m, not the XML r0 = 0.425 m
    assert model.r_bar0 == pytest.approx(0.4248829, abs=5e-8)


def test_all_zero_state_car_and_frames_balanced_wheelsets_not(model, straight, row0):
    x = np.zeros(66)
    for car in (model, straight):
        f = car.rhs(x, 40.0)
        # Car and frames: the preloads balance gravity (MODEL.md §2 end). Tolerance: 1e-8 N (1e-13
        # of the 1e5 N preloads, ~1000 ulps of their sums) and 1e-7 N m.
        for b, body in enumerate(BODIES[:3]):
            m, Ix, Iz = (car.m_car, car.Ix_car, car.Iz_car) if b == 0 else (car.m_frame, car.Ix_frame, car.Iz_frame)
            assert abs(m * f[I[f"{body}_z_rate"]]) < 1e-8
            assert abs(Ix * f[I[f"{body}_pitch_rate"]]) < 1e-7
    # Straight track exactly: a centred car has no lateral, roll or yaw acceleration at all
    f = straight.rhs(x, 40.0)
    odd = mirror(np.ones(66)) < 0
    assert np.all(f[odd] == 0.0)
    # With R = 1e99 m they are of the order of v²/R only
    assert np.max(np.abs(model.rhs(x, 40.0)[odd])) < 1e-90

    # Wheelsets: MODEL.md §8.11: 2·N0 cos δ0 = 133 309 N against 2·66 602 N needed (each to the newton),
    # i.e. 104 N too much, plus about 22 N per wheel upward from the spin creep force.
    N0, delta0, a0, b0, C23 = row0[1], row0[2], row0[3], row0[4], row0[9]
    assert 2 * N0 * math.cos(delta0) == pytest.approx(133_309, abs=0.5)
    load = 2 * model.P_p + model.m_ws * model.g
    assert load / 2 == pytest.approx(66_602, abs=0.5)
    normal_excess = 2 * N0 * math.cos(delta0) - load
    assert normal_excess == pytest.approx(104, abs=1.0)
    # the spin part in closed form (MODEL.md §4–5 at η = 0, N = N0: ξx = ξy = 0, ξs = ∓sin δ0/r̄0)
    F0 = model.G * a0 * b0 * math.sqrt(a0 * b0) * C23 * math.sin(delta0) / model.r_bar0
    u = F0 / (model.mu * N0)
    spin_up = model.mu * N0 * (u - u ** 2 / 3 + u ** 3 / 27) * math.sin(delta0)
    assert spin_up == pytest.approx(22, abs=1.0)
    f = model.rhs(x, 40.0)
    for w in range(1, 5):
        residual = model.m_ws * f[I[f"wheelset{w}_z_rate"]]
        # 1e-6 N: rounding of sums of 6.7e4 N forces is ~1e-11 N; the quantity checked is ~149 N
        assert residual == pytest.approx(normal_excess + 2 * spin_up, abs=1e-6)
        assert abs(f[I[f"wheelset{w}_spin_rate"]]) < 1e-12      # ξx = 0, so no spin torque


def test_static_state_settles_by_the_contact_stiffness(model, row0):
    x = model.static_state(40.0)
    odd = mirror(np.ones(66)) < 0
    assert np.all(x[odd] == 0.0)
    assert np.max(np.abs(model.rhs(x, 40.0))) < 1e-9
    # MODEL.md §3: vertical contact stiffness 1.5·N0/q0 ≈ 1.43e9 N/m per wheel at η = 0, acting on
    # the wheelset's height through cos δ twice (dq = −z cos δ, N_z = N cos δ); the whole car rises
    # with its wheelsets, so the ~149 N excess of the all-zero state sets the rise. 1 %: the spin
    # force changes with N too.
    N0, delta0, q0 = row0[1], row0[2], row0[11]
    assert 1.5 * N0 / q0 == pytest.approx(1.43e9, rel=0.005)
    excess = model.m_ws * model.rhs(np.zeros(66), 40.0)[I["wheelset1_z_rate"]]
    rise = excess / (2 * 1.5 * N0 / q0 * math.cos(delta0) ** 2)
    for body in BODIES:
        assert x[I[f"{body}_z"]] == pytest.approx(rise, rel=0.01)


def test_mirror_symmetry_is_exact(model):
    xs, speeds = random_states(40, seed=11)
    for x, v in zip(xs, speeds):
        f = model.rhs(x, v)
        fm = model.rhs(mirror(x), v)
        assert np.array_equal(fm, mirror(f))
        assert np.max(np.abs(f[mirror(np.ones(66)) < 0])) > 1e-3    # the lateral part is not trivially 0


def test_longitudinal_creepage_vanishes_at_the_centred_state(straight):
    # MODEL.md §4: with r̄0 from the table, ξx = 0 (to rounding) at η = 0, β = 0
    c = straight.wheelset_contact(np.zeros(66), 40.0, 0)
    for side in "LR":
        assert abs(c[side]["xi_x"]) < 1e-15
    # with the XML r0 = 0.425 m it would be 1 − r̄0/r0 = 2.75e-4: the test can tell the two apart
    assert 1 - straight.r_bar0 / straight.r0 > 2e-4


def test_creepages_reduce_to_the_straight_track_forms(straight):
    # MODEL.md §4, straight track: ξx = 1 − (r_w/r̄0)(1 + β r̄0/v) + (ψẏ + r_wψφ̇ ∓ a_wψ̇)/v, and for
    # ξy, ξs the general forms with ψ̃ = ψ; checked on random states against the oracle's general code
    xs, speeds = random_states(10, seed=5)
    for x, v in zip(xs, speeds):
        for w in range(4):
            o = 30 + 9 * w
            y, yd, z, zd, phi, phid, beta, psi, psid = x[o:o + 9]
            c = straight.wheelset_contact(x, v, w)
            for side, sgn in (("L", -1), ("R", 1)):
                d = c[side]
                if not d["active"]:
                    continue
                r, a, delta = d["r_w"], d["a_w"], d["delta"]
                xi_x = 1 - (r / straight.r_bar0) * (1 + beta * straight.r_bar0 / v) + (
                    psi * yd + r * psi * phid + sgn * a * psid) / v
                assert d["xi_x"] == pytest.approx(xi_x, rel=1e-9, abs=1e-15)
                Omega = v / straight.r_bar0 + beta
                xi_s = (sgn * (Omega - psi * phid) * math.sin(delta) + psid * math.cos(delta)) / v
                assert d["xi_s"] == pytest.approx(xi_s, rel=1e-12)


def test_lift_off_gives_no_normal_force(straight):
    # MODEL.md §3: 1 + dq/q0 < 0 → N = 0 (pow gives NaN in C), and the wheel contributes nothing
    x = np.zeros(66)
    x[I["wheelset2_z"]] = 5e-4                    # dq ≈ −z cos δ ≈ −7 q0 on both wheels
    c = straight.wheelset_contact(x, 40.0, 1)
    for side in "LR":
        assert 1 + c[side]["dq"] / c[side]["q0"] < 0
        assert c[side]["N"] == 0.0 and not c[side]["active"]
        assert c[side]["Y"] == c[side]["Z"] == c[side]["T_phi"] == 0.0
    f = straight.rhs(x, 40.0)
    F, _ = straight.suspension_loads(x)
    # the wheelset then falls under its springs and weight alone
    assert f[I["wheelset2_z_rate"]] == pytest.approx((F[4, 2] - straight.m_ws * straight.g) / straight.m_ws,
                                                     rel=1e-14)
    # rolling lifts one wheel and presses the other: dq_L ≈ −φ a_L cos δ
    x = np.zeros(66)
    x[I["wheelset2_roll"]] = 3e-4
    c = straight.wheelset_contact(x, 40.0, 1)
    assert c["L"]["N"] == 0.0 and not c["L"]["active"]
    assert c["R"]["active"] and c["R"]["N"] > 3 * c["R"]["N0"]


def test_wheelset_gyroscopic_terms_are_the_coded_ones(straight):
    # MODEL.md §6, §8.4: G_φ = (Iy − Iz)Ωψ̇ = −598Ωψ̇ and G_ψ = (Ix − Iy)Ωφ̇ = +598Ωφ̇, Ω = v/r̄0 + β.
    # With the wheelset lifted off both rails (no contact force) and undamped primary links
    # (D3 = D4 = D5 = 0), ψ̇ and φ̇ act on the roll and yaw accelerations through these terms only.
    h = 1e-3
    for v, beta in ((40.0, 0.0), (115.0, 3.0)):
        x = np.zeros(66)
        x[I["wheelset3_z"]] = 5e-4
        x[I["wheelset3_spin_rate"]] = beta
        Omega = v / straight.r_bar0 + beta
        xp, xm = x.copy(), x.copy()
        xp[I["wheelset3_yaw_rate"]], xm[I["wheelset3_yaw_rate"]] = h, -h
        d_roll = straight.Ix_ws * (straight.rhs(xp, v) - straight.rhs(xm, v))[I["wheelset3_roll_rate"]] / (2 * h)
        assert d_roll == pytest.approx(-598 * Omega, rel=1e-9)
        xp, xm = x.copy(), x.copy()
        xp[I["wheelset3_roll_rate"]], xm[I["wheelset3_roll_rate"]] = h, -h
        d_yaw = straight.Iz_ws * (straight.rhs(xp, v) - straight.rhs(xm, v))[I["wheelset3_yaw_rate"]] / (2 * h)
        assert d_yaw == pytest.approx(598 * Omega, rel=1e-9)


def test_preload_moment_uses_the_body_rotated_force(model):
    # MODEL.md §2: M_B = p_B × (F_B − θ_B × F_B); for a vertical spring on a rolled body M_x gains
    # −p_z·φ·F_z (the "pendulum" moment of the preload)
    phi = 1e-3
    x = np.zeros(66)
    x[I["carbody_roll"]] = phi
    F_L, M_L, F_U, M_U = model.link_forces(x)
    for i, name in enumerate(model.link_names):
        if "secondary vertical" not in name:
            continue
        p = model.link_pU[i]
        Fz = F_U[i, 2]
        assert F_U[i, 0] == F_U[i, 1] == 0.0 and Fz > 1e5
        assert M_U[i, 0] == pytest.approx(p[1] * Fz - p[2] * phi * Fz, rel=1e-12)
        assert abs(p[2] * phi * Fz) > 30.0     # the term is there: 0.3096 m · 1e-3 · 1.09e5 N


def test_link_moments_are_body_axis_moments(model):
    # MODEL.md §2: M_B = p_B × (F_B − θ_B × F_B), θ_B = (φ, χ, ψ) of the receiving body (χ = 0 for a
    # wheelset), p_B its undeformed offset; evaluated here with numpy's cross products
    xs, _ = random_states(5, seed=21)
    for x in xs:
        F_L, M_L, F_U, M_U = model.link_forces(x)
        q, qd, th, thd = model._kinematics(x)
        for F, M, body, p in ((F_L, M_L, model.link_L, model.link_pL), (F_U, M_U, model.link_U, model.link_pU)):
            theta = th[body]
            assert np.all(theta[body >= 3, 1] == 0.0)
            np.testing.assert_allclose(M, np.cross(p, F - np.cross(theta, F)), rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(F_U, -F_L)


def test_frame_rotations_move_the_primary_points_as_theta_cross_p(model):
    # MODEL.md §0: P = c + (0, y, z) + p + θ × p. The frame end of wheelset 1's primary lateral springs
    # is at p = (u2, ±1.05, −h1) = (1.074, ±1.05, −0.0762) m (§2), so a frame yaw ψ moves it by ψ·u2
    # and a roll φ by φ·h1 laterally; both springs (k1 = 1.823e6 N/m) then pull wheelset 1 along.
    for coord, lever in (("yaw", 1.074), ("roll", 0.0762), ("pitch", 0.0)):
        x = np.zeros(66)
        x[I[f"frame1_{coord}"]] = 1e-4
        F, _ = model.suspension_loads(x)
        assert F[3, 1] == pytest.approx(2 * 1.823e6 * lever * 1e-4, rel=1e-9, abs=1e-9), coord


def test_derailment_beyond_the_table(model):
    # MODEL.md §3: |y| > 0.017 m (the first table row) stops the run; 0.017 m itself is allowed
    x = np.zeros(66)
    x[I["wheelset4_y"]] = 0.017
    assert np.all(np.isfinite(model.rhs(x, 40.0)))
    for y in (0.0171, -0.01701):
        x[I["wheelset4_y"]] = y
        with pytest.raises(Derailment, match="wheelset4"):
            model.rhs(x, 40.0)


def test_jacobian_splits_into_lateral_and_vertical_blocks(straight):
    # the reason linear_critical_speed may search the lateral block alone: at the centred state of
    # the mirror-symmetric model the Jacobian has no lateral–vertical coupling at all
    J = straight.jacobian(straight.static_state(60.0), 60.0)
    odd = mirror(np.ones(66)) < 0
    assert np.all(J[np.ix_(odd, ~odd)] == 0.0) and np.all(J[np.ix_(~odd, odd)] == 0.0)
    assert np.max(np.abs(J[np.ix_(odd, odd)])) > 1e3
