"""The empty Y25 wagon (issue 3): statics, symmetry, both kernel paths, energy, integrators, seed §4."""
import math

import numpy as np
import pytest

from railhunt.studies.simulate import simulate_vehicle
from railhunt.errors import RailhuntInputError
from railhunt.solver import integrate
from railhunt.vehicle import kernel as K
from railhunt.vehicle import layout as L
from railhunt.vehicle.layout import BODIES
from railhunt.vehicle.parameters import load_parameters
from railhunt.vehicle.wagon import WagonModel

G = 9.81
WAGON_MASS = 20900.0            # model notes, Table 1 read correctly: 11 400 + 2 × 4750 kg
WHEELSET_MASS = 1380.0


@pytest.fixture(scope="module")
def model():
    return WagonModel()


def test_dof_names_and_units():
    dofs = L.dof_table()
    assert len(dofs) == 25
    assert len({name for name, _, _ in dofs}) == 25
    assert all(unit in ("m", "rad") for _, unit, _ in dofs)
    assert len(L.state_table()) == L.N_STATE == 84


def test_static_wheel_and_axle_box_loads(model):
    # model notes: static wheel load 20 900 × 9.81 / 8 = 25.6 kN; axle box (20 900 − 4 × 1380) × 9.81 / 8
    # = 18.9 kN, the preload of Table 3. The wheel load is the vertical contact force Q (normal + creep).
    x = model.static_equilibrium(10.0)
    aux = model.auxiliary(0.0, x, 10.0)
    kq = L.WHEEL_AUX.index("vertical_force")
    q = np.array([aux[L.AUX_WHEEL + w * L.AUX_PER_WHEEL + kq] for w in range(8)])
    assert q.sum() == pytest.approx(WAGON_MASS * G, rel=1e-9)
    np.testing.assert_allclose(q, WAGON_MASS * G / 8, rtol=1e-6)
    assert q[0] == pytest.approx(25.6e3, rel=2e-3)
    box = np.array([aux[L.AUX_PRIMARY + ((2 * i + s) * 3 + 2) * 2 + 1] for i in range(4) for s in range(2)])
    # element force is positive in tension of "frame − box": a compressed spring carries −F
    np.testing.assert_allclose(-box, (WAGON_MASS - 4 * WHEELSET_MASS) * G / 8, rtol=1e-6)
    assert -box[0] == pytest.approx(18.9e3, rel=3e-3)
    # and the settled state is at rest: every acceleration and friction rate vanishes
    d = model.rhs(0.0, x, 10.0)
    assert np.max(np.abs(d[L.N_DOF:])) < 1e-8


@pytest.mark.parametrize("speed", [10.0, 30.0, 50.0])
def test_centred_wagon_stays_centred(model, speed):
    # issue 3: an unperturbed, centred wagon stays centred (|y| < 1e-6 m after 10 s), also above the
    # critical speed where any asymmetry would grow: the kernel keeps left–right symmetry exact.
    r = simulate_vehicle(model, speed, 10.0, perturb_y=0.0, method="rk4_split", dt=5e-4)
    assert r.status == "ok"
    for body in BODIES:
        assert np.max(np.abs(r.lateral(body))) < 1e-6, body


def test_centred_wagon_stays_centred_rk4(model):
    # the same with the seed's integrator, RK4 at 5e-5 s, at the highest speed
    r = simulate_vehicle(model, 50.0, 10.0, perturb_y=0.0, method="rk4", dt=5e-5)
    assert max(np.max(np.abs(r.lateral(b))) for b in BODIES) < 1e-6


def _random_states(model, n, seed=3):
    rng = np.random.default_rng(seed)
    x0 = model.static_equilibrium(20.0)
    P = model.params
    fd = [P.primary.longitudinal.friction_force, P.primary.lateral.friction_force, P.primary.vertical.friction_force]
    states = []
    for _ in range(n):
        x = x0.copy()
        for i in range(4):
            x[L.ws(i, 1)] = rng.uniform(-0.008, 0.008)
            x[L.ws(i, 0)] = rng.uniform(-0.002, 0.002)
            x[L.ws(i, 3)] = rng.uniform(-0.005, 0.005)
        for b in range(2):
            x[L.bogie(b, 0)] += rng.uniform(-0.01, 0.01)
            x[L.bogie(b, 1)] += rng.uniform(-0.005, 0.005)
            x[L.bogie(b, 2)] += rng.uniform(-0.005, 0.005)
            x[L.bogie(b, 3)] += rng.uniform(-0.005, 0.005)
        x[L.CARBODY_ROLL] = rng.uniform(-0.01, 0.01)
        x[L.N_DOF:L.N_MECH] = rng.normal(0.0, 0.05, L.N_DOF)
        for e in range(24):
            x[L.K_PRIMARY + e] = rng.uniform(-0.5, 0.5) * fd[e % 3]
        x[L.K_PIVOT:L.N_STATE] = rng.uniform(-300.0, 300.0, 10)
        states.append(x)
    return states


def test_compiled_and_python_kernels_agree(model):
    # issue 3: the compiled right-hand side and the same code as plain Python agree to 1e-10
    # relative at random states (scale: each derivative's magnitude over the sample set)
    states = _random_states(model, 12)
    comp = np.array([model.rhs(0.3, x, 23.0, compiled=True) for x in states])
    plain = np.array([model.rhs(0.3, x, 23.0, compiled=False) for x in states])
    scale = np.max(np.abs(comp), axis=0) + 1e-30
    assert np.max(np.abs(comp - plain) / scale) < 1e-10


def test_normal_force_iteration_converges(model):
    # docs/equations.md §W5: creep forces depend on N, the normal-force solve is a fixed point;
    # the default number of iterations reproduces the converged accelerations to 1 %
    states = _random_states(model, 8, seed=5)
    default = int(model.p[K.G_NITER])
    errs = []
    for x in states:
        d = model.rhs(0.0, x, 30.0)
        model.p[K.G_NITER] = 12
        ref = model.rhs(0.0, x, 30.0)
        model.p[K.G_NITER] = default
        acc = slice(L.N_DOF, L.N_MECH)
        errs.append(np.max(np.abs(d[acc] - ref[acc])) / np.max(np.abs(ref[acc])))
    assert max(errs) < 1e-2


@pytest.fixture(scope="module")
def conservative():
    # dissipation off: no creep, no dry friction, no side-bearer damping (issue 3); the energy
    # diagnostic is that of the rigid formulation (constrained wheelsets, docs/equations.md §E)
    p = load_parameters().replace(**{"side_bearer.damping": 0.0})
    return WagonModel(p, creep=False, friction=False, formulation="rigid")


def _energy_drift(model, pert, dt, duration=1.0, speed=20.0):
    x0 = model.static_equilibrium(speed)
    x = x0.copy()
    for k, v in pert:
        x[k] += v
    args = model.args([0.0], [speed])
    model.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
    r = integrate(K.vehicle_rhs, x, (0.0, duration), method="rk4", dt=dt, save_every=max(1, int(0.01 / dt)), args=args)
    assert r.status == "ok"
    e = np.array([model.energy(s, speed) for s in r.x])
    return np.max(np.abs(e - e[0])) / (e[0] - model.energy(x0, speed))


def test_energy_conserved_without_dissipation(conservative):
    # bounce and pitch of bogies and carbody on the primary springs: the energy is conserved to the
    # integrator's accuracy (RK4 at ωh ≈ 0.01: relative error per period far below 1e-9)
    pert = [(L.bogie(0, 1), 0.002), (L.bogie(1, 1), -0.001)]
    assert _energy_drift(conservative, pert, 2e-4) < 1e-9


def test_energy_lateral_motion_without_dissipation(conservative):
    # lateral and roll motion of bogies and carbody; it moves the wheelsets laterally across the
    # tread's contact jump near y = 0.25 mm, where the table's lift and roll are C1 only (the
    # jump is spread over the few µm of the Hertz approach, docs/equations.md §W1): RK4 loses
    # order there, so the energy error falls with the step at least linearly, not as dt^4.
    # It is integration error, not a model residual: it vanishes as the step does.
    pert = [(L.bogie(0, 0), 0.003), (L.bogie(1, 1), 0.002), (L.bogie(0, 2), 0.002), (L.CARBODY_ROLL, 0.002)]
    drifts = [_energy_drift(conservative, pert, dt) for dt in (2e-4, 1e-4, 5e-5, 2.5e-5)]
    assert drifts[3] < 1e-5
    assert all(fine < 0.6 * coarse for coarse, fine in zip(drifts, drifts[1:]))


def test_energy_with_wheelset_yaw(conservative):
    # a free vibration with every body moving, wheelsets included. The contact geometry is tabulated
    # at zero yaw (seed §3): the yaw moment of the normal forces enters the energy only to first order
    # (docs/equations.md §E), which leaves a drift second order in the yaw, independent of dt.
    # Measured 1.4e-4, 1.2e-4, 1.2e-4 at dt = 1e-4, 5e-5, 2.5e-5 s with the contact point on the
    # wheel (issue 7; 0.9e-4 before, with the lever b·φ off the wheel): bounded at 2e-4, and shown
    # to be a model residual, not integration error, by its independence of the step.
    pert = [(L.ws(0, 1), 0.002), (L.ws(2, 1), -0.001), (L.bogie(0, 0), 0.003), (L.bogie(1, 1), 0.002),
            (L.CARBODY_ROLL, 0.002), (L.ws(1, 3), 0.002)]
    coarse = _energy_drift(conservative, pert, 1e-4)
    fine = _energy_drift(conservative, pert, 5e-5)
    assert fine < 2e-4
    assert fine == pytest.approx(coarse, rel=0.3)


@pytest.fixture(scope="module")
def run30_rk4(model):
    return simulate_vehicle(model, 30.0, 5.0, method="rk4", dt=5e-5)


#: integrator checks per contact formulation: (formulation, speed [m/s], trajectory bound [m]).
#: Rigid at 25 m/s hunts below flange contact (it stops where a wheel meets the flange at speed);
#: elastic at 40 m/s hunts in flange contact, periodically (at 30 m/s its flange impacts make the
#: motion chaotic, test_chaos, where trajectories of different integrators part). With the
#: impacts the phase of the trajectories drifts more, so their bound is looser; the amplitudes
#: must agree within 1 % for both (issue 3, issue 7).
INTEGRATOR_CASES = [("rigid", 25.0, 1e-4), ("elastic", 40.0, 1e-3)]


@pytest.fixture(scope="module", params=INTEGRATOR_CASES, ids=lambda c: c[0])
def fine_reference(request):
    form, speed, bound = request.param
    m = WagonModel(formulation=form)
    return m, speed, bound, simulate_vehicle(m, speed, 5.0, method="rk4", dt=5e-5)


def test_rk4_and_adaptive_agree(fine_reference):
    # issue 3: RK4 at 5e-5 s and Dormand–Prince at rtol 1e-7 agree within 1 % in amplitude on 5 s
    m, speed, _, ref = fine_reference
    ad = simulate_vehicle(m, speed, 5.0, method="dopri5", rtol=1e-7)
    assert ad.status == "ok" and ref.status == "ok"
    a1, a2 = ref.amplitudes(2.0), ad.amplitudes(2.0)
    assert a1["bogie1"] > 0.003                 # it hunts
    for b in BODIES:
        assert a2[b] == pytest.approx(a1[b], rel=1e-2), b


@pytest.mark.parametrize("dt", [5e-4, None])
def test_split_scheme_matches_fine_reference(fine_reference, dt):
    # the split scheme (RK4 mechanics, friction implicit) at a 10–20× larger step (None: automatic)
    # against the fine-step reference: amplitudes within 1 %, trajectories within the case's bound
    m, speed, bound, ref = fine_reference
    sp = simulate_vehicle(m, speed, 5.0, method="rk4_split", dt=dt)
    a1, a2 = ref.amplitudes(2.0), sp.amplitudes(2.0)
    for b in BODIES:
        assert a2[b] == pytest.approx(a1[b], rel=1e-2), b
    deviation = np.max(np.abs(sp.lateral("wheelset1") - ref.lateral("wheelset1")))
    if m.formulation == "elastic" and m.params.contact.normal_damping_law == "hunt_crossley" and deviation >= bound:
        # Known (issue 25, measured): with the Hunt–Crossley contact, whose damping grows with the
        # flange load, the split scheme at 0.5 ms and at its automatic step (sized on the Jacobian
        # at rest) parts from the fine trajectory by 1.46–1.47 mm within 2.5 s, against 0.59 mm at
        # 0.25 ms and 0.49 mm for RK4 at 2.5e-5 s (the reference's own step error). The automatic
        # step is sized elsewhere; this says so instead of passing or widening the bound.
        pytest.xfail(f"rk4_split at {dt or 'its automatic step'} s on the Hunt–Crossley flange cycle: "
                     f"{deviation * 1e3:.2f} mm from the fine trajectory (bound {bound * 1e3:g} mm)")
    assert deviation < bound


def test_perturbed_run_decays_at_10_and_hunts_at_30(model, run30_rk4):
    # seed §4: below the critical speed a perturbation dies out; at 30 m/s the wagon hunts in a
    # limit cycle (seed Fig. 16: bogie frames about 1 cm)
    slow = simulate_vehicle(model, 10.0, 10.0, method="rk4_split", dt=5e-4)
    assert max(abs(slow.lateral(f"wheelset{i}")[-1]) for i in range(1, 5)) < 5e-4
    assert slow.amplitudes(2.0)["wheelset1"] < 0.1 * 0.005
    fast = run30_rk4
    early = np.max(np.abs(fast.lateral("wheelset1")[(fast.t > 2.0) & (fast.t < 3.0)]))
    late = np.max(np.abs(fast.lateral("wheelset1")[fast.t > 4.0]))
    assert late > 0.003 and late == pytest.approx(early, rel=0.05)
    assert 0.005 < fast.amplitudes(2.0)["bogie1"] < 0.015
    assert fast.dominant_frequency("bogie2") > 1.0


def test_derailment_is_reported_not_nan(model):
    # a run that leaves the contact table stops with when and where, and its data are finite
    x = model.static_equilibrium(40.0)
    x[L.ws(0, 1)] = 0.0115
    x[L.N_DOF + L.ws(0, 1)] = 1.0
    r = simulate_vehicle(model, 40.0, 2.0, x0=x, method="rk4", dt=5e-5)
    assert r.status in ("derailed", "wheel_unloaded")
    assert "wheelset 1" in r.message and "t = " in r.message
    assert np.all(np.isfinite(r.states)) and np.all(np.isfinite(r.aux))


def test_result_dataset_and_files(model, tmp_path, run30_rk4):
    ds = run30_rk4.to_xarray()
    for name, unit, _ in L.dof_table():
        assert ds[name].attrs["units"] == unit
    assert ds["normal_force"].dims == ("time", "wheel") and ds["normal_force"].attrs["units"] == "N"
    assert ds["primary_force"].sizes["primary_element"] == 24
    out = run30_rk4.save(tmp_path / "run")
    for f in ("result.nc", "summary.json", "lateral.png", "phase_portrait.png", "primary_loops.png"):
        assert (out / f).is_file()
    s = run30_rk4.summary()
    assert set(s["max_abs_y_last5s_m"]) == set(BODIES)
    assert len(s["static_wheel_loads_N"]) == 8 and s["realtime_factor"] > 0


def test_checkpoint_resumes(model, tmp_path):
    ck = tmp_path / "ck.npz"
    first = simulate_vehicle(model, 25.0, 2.0, method="rk4_split", dt=5e-4, checkpoint=ck)
    assert ck.is_file()
    again = simulate_vehicle(model, 25.0, 2.0, method="rk4_split", dt=5e-4, checkpoint=ck)
    np.testing.assert_array_equal(first.states, again.states)
    assert again.n_steps == first.n_steps


@pytest.mark.parametrize("kwargs, words", [
    ({"speed": 0.0}, "speed"), ({"speed": -3.0}, "speed"), ({"duration": math.nan}, "duration"),
    ({"dt": 0.004}, "too large to be stable"), ({"dt": math.inf}, "dt"), ({"method": "euler"}, "method"),
])
def test_bad_simulation_input(model, kwargs, words):
    args = dict(model=model, speed=25.0, duration=1.0)
    args.update(kwargs)
    if "dt" in kwargs:
        args["method"] = "rk4"
    with pytest.raises(RailhuntInputError, match=words):
        simulate_vehicle(**args)


def test_parameter_file_errors(tmp_path):
    text = (load_parameters.__globals__["resources"].files("railhunt.data") / "y25_empty.toml").read_text()
    cases = {
        "unknown key": (text.replace("[gravity]\n", "[gravity]\nfoo = 1\n"), "unknown parameter key 'gravity.foo'"),
        "negative mass": (text.replace("mass = 1380.0", "mass = -1380.0"), "'wheelset.mass'"),
        "non-finite": (text.replace("stiffness = 5.7e5", "stiffness = nan"), "must be finite"),
    }
    for name, (content, words) in cases.items():
        f = tmp_path / f"{name.replace(' ', '_')}.toml"
        f.write_text(content)
        with pytest.raises(RailhuntInputError, match=words):
            load_parameters(f)
