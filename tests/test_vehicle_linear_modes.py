"""The eigenvalue figure's modes and the name of the critical mode, on the assembled vehicle
(railhunt.plots.hunting.hunting_branches, railhunt.vehicle.layout.mode_coordinate)."""
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from railhunt.plots.hunting import hunting_branches
from railhunt.studies.vehicle_critical_speeds import VehicleCriticalSpeeds
from railhunt.studies.vehicle_hunting import linear_stability
from railhunt.vehicle.layout import HUNTING_COORDINATES, mode_coordinate
from railhunt.vehicle.model import VehicleModel

COACH = str(Path(__file__).parent / "data" / "vehicles" / "passenger_coach.toml")


@pytest.fixture(scope="module", params=[(COACH, 10.0, 250.0), ("y25_empty", 10.0, 80.0)], ids=["coach", "y25"])
def linear(request):
    name, lo, hi = request.param
    return linear_stability(VehicleModel(name), lo, hi, n_grid=25)


def drawn(res):
    """(branch, frequencies drawn [Hz], its coordinate that moves most where least damped) of the figure."""
    out = []
    for k in hunting_branches(res):
        ok = res.eligible[:, k] & (res.eigenvalues.imag[:, k] > 0)
        i = int(np.argmin(np.where(ok, res.damping_ratio[:, k], np.inf)))
        out.append((k, res.frequencies_hz[ok, k], mode_coordinate(res.modes[i, :, k], res.state_names, res.state_kinds)))
    return out


def test_the_figure_draws_hunting_modes_only(linear):
    # Measured on the coach: its four wheelsets' 250 Hz vertical modes on the contact springs
    # (ζ 0.045) were 4 of the 6 curves drawn, the frequency axis 0–250 Hz; the hunting mode is at 18.4 Hz.
    modes = drawn(linear)
    assert modes and all(c.endswith(HUNTING_COORDINATES) for _, _, c in modes), modes
    assert max(float(f.max()) for _, f, _ in modes) < 50.0
    # the critical mode is among them
    vc = linear.critical_speed
    i = int(np.argmin(np.abs(linear.speeds - vc)))
    f_near = [float(np.interp(vc, linear.speeds, linear.frequencies_hz[:, k])) for k, _, _ in modes]
    assert min(abs(f - linear.frequency_hz) for f in f_near) < 0.1 * linear.frequency_hz, (f_near, i)


def test_the_critical_mode_is_named_by_one_criterion(linear):
    # the body and the state both from the coordinate that moves most: before, the coach's
    # "wheelset2 (wheelset1_yaw)" and the Y25's "bogie2 (K_primary_ws4_left_y)", a friction state
    assert linear.status == "ok", linear.message
    assert linear.dominant_state.startswith(linear.dominant_body + "_")
    assert not linear.dominant_state.startswith("K_")
    k = linear.state_names.index(linear.dominant_state)
    assert linear.state_kinds[k] == 0
    assert abs(linear.mode[k]) == pytest.approx(max(abs(linear.mode[j]) for j in range(len(linear.mode))
                                                    if linear.state_kinds[j] == 0
                                                    and linear.state_names[j].endswith(("_y", "_yaw", "_roll", "_z", "_x"))))
    assert f"({linear.dominant_state}, the coordinate that moves most)" in linear.message


def test_the_run_count_covers_every_stage():
    # the coach's critical-speed printed the nonlinear search's 21 runs and 220 s; its onset
    # alone made 11 runs of 25 s
    onset = SimpleNamespace(trials=[SimpleNamespace(duration=25.0)] * 11)
    upper = SimpleNamespace(n_runs=4, simulated_s=130.0)
    res = VehicleCriticalSpeeds("v", linear=None, nonlinear=SimpleNamespace(n_runs=21, simulated_s=220.0),
                                onset=onset, upper=upper)
    counts = res.run_counts()
    assert counts == {"nonlinear critical speed": (21, 220.0), "onset": (11, 275.0), "second saddle node": (4, 130.0)}
    res.onset = res.upper = None
    assert res.run_counts() == {"nonlinear critical speed": (21, 220.0)}
