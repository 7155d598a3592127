"""The wagon's branch of hunting cycles (railhunt.studies.wagon_continuation) and `railhunt continue`.

The wagon runs are slow (a settling simulation and Newton iterations on 80 unknowns): marked slow,
except the command's input checks.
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
])
def test_continue_bad_options(tmp_path, args, words):
    assert_one_line_error(run("continue", *args, "--out", tmp_path / "x"), *words)


@pytest.fixture(scope="module")
def wagon():
    from railhunt.vehicle.wagon import WagonModel

    return WagonModel()


@pytest.mark.slow
def test_wagon_start_orbit_at_30_m_s(wagon):
    # The settled cycle of a simulation at 30 m/s, converged by Newton: a periodic orbit of the same
    # flow map (residual below the tolerance), stable, with the simulation's amplitude (the run has
    # settled: the leading multiplier is < 1) within a few per cent.
    from railhunt.studies.simulate import simulate
    from railhunt.studies.wagon_continuation import wagon_start_orbit

    st = wagon_start_orbit(wagon, 30.0, settle=20.0)
    orb = st.orbit
    assert orb.status == "ok", orb.message
    assert orb.residual < 1e-7
    assert st.guess_residual > orb.residual
    assert 0.25 < orb.period < 0.45           # hunting at 2–4 Hz
    r = simulate(model=wagon, speed=30.0, duration=20.0, method="rk4_split")
    amp_sim = r.oscillation_amplitudes(3.0)
    k = orb.observables.index("bogie1")
    assert abs(orb.oscillation[k] - amp_sim["bogie1"]) < 0.05 * amp_sim["bogie1"]


@pytest.mark.slow
def test_continue_command_writes_branch_and_resumes(tmp_path):
    out = tmp_path / "cont"
    proc = run("continue", "--from-speed", 30, "--to", 25, "--max-points", 3, "--out", out)
    assert proc.returncode == 0, proc.stderr
    for f in ("branch.nc", "branch.csv", "special_points.csv", "summary.json", "bifurcation.png", "checkpoint.npz"):
        assert (out / f).is_file(), f
    s = json.loads((out / "summary.json").read_text())
    assert s["n_points"] == 3
    rows = (out / "branch.csv").read_text().splitlines()
    assert rows[0].startswith("speed_m_s,period_s,stable")
    assert "amplitude_bogie1_m" in rows[0]
    # a rerun with more points resumes from the checkpoint: the first three orbits are kept
    proc = run("continue", "--from-speed", 30, "--to", 25, "--max-points", 4, "--out", out)
    assert proc.returncode == 0, proc.stderr
    rows2 = (out / "branch.csv").read_text().splitlines()
    assert len(rows2) == 5 and rows2[1:4] == rows[1:4]
