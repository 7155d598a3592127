"""railhunt.studies.hunting.upper_saddle_node: the second saddle node (the jump to the large cycle).

`make run` ended "partial" on the corrected wagon with "no jump between 29 and 30 m/s": the
perturbed wagon (5 mm) is at rest up to 25 m/s and on the flange cycle (6.3 mm) from 26 m/s, so
the sweep has no small cycle to jump from; the old bracket (largest rise of the amplitude *above*
the onset) then picked a 0.01 mm wobble between 29 and 30 m/s, found no jump there, ran no ramp
and drew no figure. The large cycle is the flange cycle (seed §4.1: wheelsets at about 6 mm);
:func:`jump_bracket` classifies the sweep by flange contact, and the small cycle is then searched
where it is born, at the linear critical speed.
"""
import math

import matplotlib
import numpy as np
import pytest
import xarray as xr

from railhunt.studies.hunting import V_MAX, LimitCycleResult, _flange_onset, jump_bracket, upper_saddle_node
from railhunt.studies.simulate import BODIES

ONSET = 4.5e-3      # flange contact of the default wagon [m] (tests/test_formulations.py: 4.0–4.85 mm)


def sweep_of(speeds, wheelset_amplitude, status=None):
    """A sweep result with the given wheelset amplitudes [m] (oscillation = amplitude, bogies twice)."""
    speeds = np.asarray(speeds, dtype=float)
    a = np.asarray(wheelset_amplitude, dtype=float)
    amp = np.column_stack([a] * 4 + [2 * a, 2 * a, a])
    status = status or ["ok"] * speeds.size
    ds = xr.Dataset({"amplitude": (("speed", "body"), amp), "oscillation": (("speed", "body"), amp),
                     "frequency_hz": ("speed", np.where(a > 0, 3.0, np.nan)), "status": ("speed", status),
                     "message": ("speed", [""] * speeds.size)},
                    coords={"speed": speeds, "body": list(BODIES)})
    return LimitCycleResult(ds)


def make_run_sweep():
    # the sweep of `make run` (5 mm, 25 s, wheelsets' oscillation over the last 5 s): at rest to
    # 25 m/s, 6.29, 6.28, 6.27, 6.26, 6.23 mm at 26…30 m/s (largest wheelset 6.31–6.33 mm)
    v = np.arange(10.0, 31.0)
    a = np.where(v < 26, 0.0, 6.3e-3)
    a[v == 30] = 6.33e-3          # the 0.01 mm rise the old bracket took for the jump
    return sweep_of(v, a)


def test_the_corrected_wagon_reaches_the_large_cycle_from_rest():
    kind, lo, hi, why = jump_bracket(make_run_sweep(), ONSET)
    assert (kind, lo, hi) == ("rest", 25.0, 26.0)
    assert "directly from rest" in why


def test_the_seed_picture_brackets_the_jump_from_the_small_cycle():
    # seed §4.1: a small cycle from 20.9 m/s, the jump to the large one at 25 m/s in the 1 m/s runs
    v = np.arange(18.0, 29.0)
    a = np.select([v < 21, v < 25], [0.0, 0.5e-3 + 0.2e-3 * (v - 21)], 6.0e-3)
    assert jump_bracket(sweep_of(v, a), ONSET)[:3] == ("small", 24.0, 25.0)
    # a small cycle that grows past the flange contact onset without a jump is "large" from there
    a2 = np.where(v < 21, 0.0, 1e-3 * (v - 20))
    assert jump_bracket(sweep_of(v, a2), ONSET)[:3] == ("small", 24.0, 25.0)


def test_a_stopped_run_is_on_the_large_cycle_and_none_is_said():
    # the rigid formulation unloads a wheel at the flange and stops: that run reached the flange
    v = np.arange(20.0, 27.0)
    a = np.where(v < 23, 0.0, 1.5e-3)
    a[v >= 25] = np.nan
    st = ["ok" if x < 25 else "wheel_unloaded" for x in v]
    assert jump_bracket(sweep_of(v, a, st), ONSET)[:3] == ("small", 24.0, 25.0)
    kind, lo, hi, why = jump_bracket(sweep_of(v, np.where(v < 23, 0.0, 1e-3)), ONSET)
    assert (kind, lo, hi) == ("none", 20.0, 26.0) and "no run" in why


class _Stable:
    critical_speed = math.nan       # a LinearStabilityResult of a wagon stable over the whole grid


def test_no_small_cycle_when_the_centred_run_is_stable():
    # from rest straight to the large cycle and no Hopf point below V_MAX: no second saddle node to
    # search; an honest "none", no ramp, and a figure request that says why instead of a traceback
    # (before the fix: "failed: no jump between 29 and 30 m/s" from this sweep)
    res = upper_saddle_node(sweep=make_run_sweep(), linear=_Stable())
    assert res.status == "none" and math.isnan(res.speed) and res.ramp is None
    assert "directly from rest" in res.message and f"stable up to {V_MAX:g}" in res.message
    with pytest.raises(ValueError, match="no ramp was run"):
        res.plot()
    ds = res.to_xarray()
    assert ds.attrs["status"] == "none" and ds.sizes["time"] == 0


@pytest.mark.slow
def test_the_small_cycle_of_the_corrected_wagon_ends_above_the_linear_critical_speed():
    # The default wagon: the 5 mm perturbation is at rest at 25 m/s and on the flange cycle at 26 m/s;
    # the small (0.15–0.18 mm) cycle born at the linear critical speed ends (a torus bifurcation by
    # continuation, docs/continuation.md; read here as a fold), found from the
    # escape times of runs started on it (measured: 52.91 ± 0.13 m/s, the ramp at 0.05 m/s² jumps at
    # 55.9 m/s; ~1 min on a free core).
    from railhunt.studies.hunting import limit_cycles, linear_stability
    from railhunt.vehicle.wagon import WagonModel

    model = WagonModel()
    sw = limit_cycles([25.0, 26.0], scheduler="serial")
    lin = linear_stability(model=WagonModel(), n_grid=15)
    res = upper_saddle_node(model=model, sweep=sw, linear=lin, rate=0.05)
    assert res.status == "ok", res.message
    assert "directly from rest" in res.message
    # the fold lies above where the cycle is born and below where the ramp (which lags it) jumped
    assert lin.critical_speed + 1.0 < res.speed - res.uncertainty < res.speed + res.uncertainty < res.ramp_estimate
    # the ramp is kept and drawn: on the tread before the jump, on the flange after it
    y = np.max(np.abs(np.vstack([res.ramp.lateral(f"wheelset{i}") for i in range(1, 5)])), axis=0)
    onset = _flange_onset(model)
    assert np.all(y[res.ramp.speed < res.speed] < 0.5e-3) and np.max(y[res.ramp.speed > res.ramp_estimate]) > onset
    assert isinstance(res.plot(), matplotlib.figure.Figure)
    # every run that escaped to the flange did so above the fold
    escaped = [v for v, big in res.evaluations if big]
    assert len(escaped) >= 3 and min(escaped) > res.speed - res.uncertainty
