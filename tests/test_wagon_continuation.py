"""The wagon's branch of hunting cycles (railhunt.studies.wagon_continuation) and `railhunt continue`.

The orbit at 30 m/s (a 20 s settling run, Newton's method on 97 unknowns, one linearisation and a
20 s simulation: ~40 s) runs by default; the branch and the command are marked slow.
"""
import json

import numpy as np
import pytest

from test_cli_contact import assert_one_line_error, run


@pytest.mark.parametrize("args, words", [
    (["--from-speed", "0"], ["--from-speed"]),
    (["--to", "-3"], ["--to"]),
    (["--from-speed", "20", "--to", "20"], ["must differ"]),
    (["--max-points", "1"], ["--max-points"]),
    (["--method", "euler"], ["--method"]),
    (["--dt", "nan"], ["--dt"]),
    (["--settle", "-1"], ["--settle"]),
    (["--from-hopf"], ["--from-hopf", "--vehicle"]),
])
def test_continue_bad_options(tmp_path, args, words):
    assert_one_line_error(run("continue", *args, "--out", tmp_path / "x"), *words)


@pytest.fixture(scope="module")
def wagon():
    from railhunt.vehicle.wagon import WagonModel

    return WagonModel()


@pytest.fixture(scope="module")
def start30(wagon):
    from railhunt.studies.wagon_continuation import wagon_start_orbit

    return wagon_start_orbit(wagon, 30.0, settle=20.0)


def test_wagon_orbit_at_30_m_s(wagon, start30):
    # The default (elastic) wagon's hunting cycle at 30 m/s, settled and converged by Newton on the
    # shooting map (RK4 at 0.1 ms, section: bogie 1 through the track centre).
    from railhunt.dynamics.periodic import section_crossings
    from railhunt.studies.simulate import simulate

    st = start30
    orb, sh = st.orbit, st.shooting
    assert orb.status == "ok", orb.message
    # the residual, recomputed from the orbit's state with a fresh run of the flow map, is below the
    # tolerance on the equation scales (residual_scales: tol of each state's half amplitude or 5 σ of
    # its scatter on the settled motion)
    r = sh.residual(sh.pack(orb.state, orb.period), 30.0)
    assert np.max(np.abs(r / sh.f_scale())) < 2e-3
    # every body's lateral displacement repeats after one period to 10 µm (its motion: 6–9 mm)
    closure = sh.obs_matrix @ (sh.flow(orb.state[None, :], orb.period, 30.0)[0][0] - orb.state)
    assert np.max(np.abs(closure)) < 1e-5, closure
    assert np.all(orb.oscillation[:6] > 5e-3)
    # the period against the production integrator (split scheme at its automatic step): the
    # spacing of bogie 1's centre crossings over the last 10 s of a separate 20 s run, within 1 %
    run = simulate(model=wagon, speed=30.0, duration=20.0, method="rk4_split")
    last = run.t >= 10.0
    tc, _ = section_crossings(run.t[last], run.states[last], sh.section, direction=1)
    assert abs(orb.period - np.mean(np.diff(tc))) < 0.01 * orb.period


def test_wagon_orbit_has_an_expanding_chatter_direction(start30):
    # What stops continuation on the elastic wagon (docs/continuation.md): the monodromy matrix has
    # a multiplier far outside the unit circle whose eigenvector is not the hunting motion (lateral
    # displacements and yaw) but the vertical and pitch friction of the bogies (centre-pivot pitch
    # moments, primary friction, bogie heave: the wheels lift off and strike the rail several times
    # per period), while the settled motion stays on its cycle.
    orb, sh = start30.orbit, start30.shooting
    lin = sh.linearize(sh.pack(orb.state, orb.period), 30.0)
    mu, vec = np.linalg.eig(lin.monodromy)
    j = int(np.argmax(np.abs(mu)))
    assert abs(mu[j]) > 5.0
    v = np.abs(vec[:, j]) / sh.scale[sh.active]          # in units of every state's half amplitude
    lead = sh.state_names[sh.active[int(np.argmax(v))]]
    lateral = lead.split("_")[-1] in ("y", "yaw") or lead.endswith(("_y_rate", "_yaw_rate")) or lead.startswith("carbody")
    assert not lateral, lead


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured: Newton's method on the elastic wagon's shooting map stalls at a "
                   "scaled residual of ~1e-2 after a speed step of 0.1 m/s (chattering wheel-rail impacts); "
                   "see docs/continuation.md")
def test_wagon_branch_through_the_fold(wagon):
    # The aim: the branch from the large cycle at 30 m/s down through the fold, within
    # 0.2 m/s of the ramp/bisection value (17.19 ± 0.03 m/s with RK4 at 5e-5 s, 17.20 ± 0.04 with
    # the split scheme; railhunt critical-speed).
    from railhunt.studies.wagon_continuation import wagon_branch

    br = wagon_branch(model=wagon, from_speed=30.0, to_speed=15.0, max_points=80)
    folds = [f.parameter for f in br.folds()]
    assert folds and abs(min(folds) - 17.2) < 0.2, br.message


@pytest.mark.slow
def test_continue_command_writes_branch_and_resumes(tmp_path):
    # On the elastic wagon the corrector stops a few hundredths of a m/s below the start (the
    # test above); the command still writes what it computed, says where and why it stopped,
    # and a rerun resumes from the checkpoint with the orbits kept.
    out = tmp_path / "cont"
    proc = run("continue", "--from-speed", 30, "--to", 25, "--max-points", 3, "--out", out)
    assert proc.returncode in (0, 1), proc.stderr
    if proc.returncode == 1:
        assert "speed =" in proc.stdout and "condition number" in proc.stdout, proc.stdout
    for f in ("branch.nc", "branch.csv", "special_points.csv", "summary.json", "bifurcation.png", "checkpoint.npz"):
        assert (out / f).is_file(), f
    s = json.loads((out / "summary.json").read_text())
    assert s["n_points"] >= 1
    rows = (out / "branch.csv").read_text().splitlines()
    assert rows[0].startswith("speed_m_s,period_s,stable")
    assert "amplitude_bogie1_m" in rows[0]
    proc = run("continue", "--from-speed", 30, "--to", 25, "--max-points", 4, "--out", out)
    assert proc.returncode in (0, 1), proc.stderr
    rows2 = (out / "branch.csv").read_text().splitlines()
    assert rows2[1:len(rows)] == rows[1:]
