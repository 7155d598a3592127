"""railhunt.dynamics.sweep: a Dask sweep equals the serial sweep; interrupted sweeps resume."""
import math
import os

import numpy as np
import pytest
import xarray as xr

from railhunt.dynamics.sweep import run_key, run_path, run_sweep
from railhunt.dynamics.systems import damped_oscillator_amplitude, damped_oscillator_task, failing_task
from railhunt.errors import RailhuntInputError

# Forcing frequencies around the resonance of ω0 = 2π rad/s: the steady amplitude depends strongly on
# the swept value, so a mix-up of runs would show.
VALUES = [4.0, 5.0, 6.0, 6.5, 7.5, 9.0]
KW = dict(duration=30.0, dt=0.01, t_discard=20.0)


def _calls(log_dir):
    return len(os.listdir(log_dir))


def test_run_key_and_path(tmp_path):
    assert run_key(25.0) == "25"
    assert run_key(0.125) == "0.125"
    assert run_key(-1) == "-1"
    assert run_key("a b/c") == "a_b_c"
    assert run_path(tmp_path, 12.5).name == "run_12.5.nc"


def test_serial_sweep_matches_closed_form(tmp_path):
    # Den Hartog, "Mechanical Vibrations" (1956), ch. 2: steady amplitude
    # 1/sqrt((ω0² − Ω²)² + (2ζω0Ω)²). Tolerance 1 %: the
    # transient left after 20 s decays as exp(−ζ ω0 t) = exp(−6.3) ≈ 0.2 % of its start, and RK4 at
    # 100 steps per period is accurate to ~1e-8.
    seen = []
    res = run_sweep(damped_oscillator_task, VALUES, out_dir=tmp_path, scheduler="serial",
                    progress=lambda d, n: seen.append((d, n)), dim="omega_forcing", **KW)
    assert res.status == "ok", res.message
    assert res.recomputed == VALUES and res.loaded == []
    expected = [damped_oscillator_amplitude(2 * math.pi, 0.05, w) for w in VALUES]
    np.testing.assert_allclose(res.dataset["amplitude"].values, expected, rtol=0.01)
    assert list(res.dataset["omega_forcing"].values) == VALUES
    assert seen[0] == (0, 6) and seen[-1] == (6, 6)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)
    assert sorted(p.name for p in tmp_path.glob("run_*.nc")) == sorted(
        f"run_{run_key(v)}.nc" for v in VALUES)


def test_dask_local_cluster_equals_serial(tmp_path):
    serial = run_sweep(damped_oscillator_task, VALUES, out_dir=tmp_path / "serial",
                       scheduler="serial", **KW)
    seen = []
    dist = run_sweep(damped_oscillator_task, VALUES, out_dir=tmp_path / "dask", n_workers=2,
                     progress=lambda d, n: seen.append(d), **KW)
    assert dist.status == "ok", dist.message
    assert sorted(dist.recomputed) == sorted(VALUES)
    # exact equality, not a tolerance: the runs are deterministic and the workers run the same code
    xr.testing.assert_identical(serial.dataset, dist.dataset)
    assert np.array_equal(serial.dataset["q"].values, dist.dataset["q"].values)
    assert seen[-1] == len(VALUES)


def test_resume_recomputes_only_the_missing_run(tmp_path):
    log = tmp_path / "calls"
    log.mkdir()
    out = tmp_path / "runs"
    first = run_sweep(damped_oscillator_task, VALUES, out_dir=out, scheduler="serial",
                      call_log_dir=str(log), fingerprint="oscillator-v1", **KW)
    assert _calls(log) == len(VALUES)
    # "interrupt": the run of 6.0 never got saved
    run_path(out, 6.0).unlink()
    second = run_sweep(damped_oscillator_task, VALUES, out_dir=out, scheduler="serial",
                       call_log_dir=str(log), fingerprint="oscillator-v1", **KW)
    assert second.recomputed == [6.0]
    assert sorted(second.loaded) == sorted(v for v in VALUES if v != 6.0)
    assert _calls(log) == len(VALUES) + 1  # the counter files prove only one task call ran
    xr.testing.assert_identical(first.dataset, second.dataset)
    # a third run computes nothing
    third = run_sweep(damped_oscillator_task, VALUES, out_dir=out, scheduler="serial",
                      call_log_dir=str(log), fingerprint="oscillator-v1", **KW)
    assert third.recomputed == [] and _calls(log) == len(VALUES) + 1


def test_partial_temp_file_is_ignored_and_corrupt_run_is_recomputed(tmp_path):
    first = run_sweep(damped_oscillator_task, VALUES, out_dir=tmp_path, scheduler="serial", **KW)
    # a crash during a write leaves a temporary file (never a half-written run_*.nc, thanks to
    # os.replace) — simulate one, plus a run file truncated by a disk failure
    tmp = tmp_path / f".run_{run_key(5.0)}.nc.deadbeef.tmp"
    tmp.write_bytes(b"\x89HDF partial")
    bad = run_path(tmp_path, 7.5)
    bad.write_bytes(bad.read_bytes()[:100])
    again = run_sweep(damped_oscillator_task, VALUES, out_dir=tmp_path, scheduler="serial", **KW)
    assert again.recomputed == [7.5]
    assert 5.0 in again.loaded
    xr.testing.assert_identical(first.dataset, again.dataset)


def test_changed_task_arguments_recompute(tmp_path):
    run_sweep(damped_oscillator_task, VALUES[:2], out_dir=tmp_path, scheduler="serial", **KW)
    other = run_sweep(damped_oscillator_task, VALUES[:2], out_dir=tmp_path, scheduler="serial",
                      **dict(KW, duration=25.0))
    assert other.recomputed == VALUES[:2]


def test_failed_runs_are_recorded(tmp_path):
    res = run_sweep(failing_task, [1.0, -1.0, 2.0], out_dir=tmp_path, scheduler="serial")
    assert res.status == "partial"
    assert list(res.failed) == [-1.0] and "negative value" in res.failed[-1.0]
    assert list(res.dataset["value"].values) == [1.0, 2.0]
    assert not run_path(tmp_path, -1.0).exists()


def _interrupted_task(value, *, how):
    """failing_task, but a Ctrl-C arrives during the run of 2.0: as itself, or as numba turns one
    inside a compiled call into a SystemError whose cause is the KeyboardInterrupt ("none": no Ctrl-C)."""
    if value == 2.0 and how != "none":
        if how == "numba":
            raise SystemError("CPUDispatcher(<function rk4_hooked>) returned a result with an exception set") \
                from KeyboardInterrupt()
        raise KeyboardInterrupt
    return failing_task(value)


@pytest.mark.parametrize("how", ["plain", "numba"])
def test_a_ctrl_c_in_a_serial_run_stops_the_sweep_and_is_not_a_failed_run(tmp_path, how):
    seen = []
    with pytest.raises(KeyboardInterrupt):
        run_sweep(_interrupted_task, [1.0, -1.0, 2.0, 3.0], out_dir=tmp_path, scheduler="serial",
                  progress=lambda d, n: seen.append(d), fingerprint="t", how=how)
    assert run_path(tmp_path, 1.0).is_file()
    # the failed run and the interrupted one leave no file; the sweep stopped before 3.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run_1.nc"]
    assert seen == [0, 1, 2]                    # the interrupted run was not counted as done
    again = run_sweep(_interrupted_task, [1.0, -1.0, 2.0, 3.0], out_dir=tmp_path, scheduler="serial",
                      fingerprint="t", how="none")
    assert again.loaded == [1.0] and again.recomputed == [2.0, 3.0] and list(again.failed) == [-1.0]
    assert again.message.startswith("partial: 3 of 4 runs (2 computed, 1 loaded)")


def test_interrupted_finds_a_ctrl_c_along_the_chain():
    from railhunt.errors import interrupted

    def raised(outer, inner, cause=True):
        """``outer`` raised while ``inner`` is handled: ``inner`` its context, and its cause if ``cause``."""
        try:
            try:
                raise inner
            except BaseException as exc:
                raise outer from (exc if cause else None)
        except BaseException as exc:
            return exc

    assert interrupted(KeyboardInterrupt())
    assert interrupted(raised(SystemError("x"), KeyboardInterrupt()))
    assert interrupted(raised(RuntimeError("x"), KeyboardInterrupt(), cause=False))
    assert interrupted(raised(ValueError("z"), raised(SystemError("x"), KeyboardInterrupt())))
    assert not interrupted(raised(SystemError("x"), ValueError("y")))
    assert not interrupted(ValueError("y"))


def test_duplicate_keys_are_an_input_error(tmp_path):
    with pytest.raises(RailhuntInputError, match="same run file key"):
        run_sweep(failing_task, [1.0, 1.0 + 1e-14], out_dir=tmp_path, scheduler="serial")


def test_without_out_dir_nothing_is_saved(tmp_path):
    res = run_sweep(failing_task, [1.0, 2.0], out_dir=None, scheduler="serial")
    assert res.status == "ok" and list(res.dataset["v"].values) == [1.0, 2.0]


def test_existing_cluster_by_address(tmp_path):
    # `--scheduler ADDRESS`: connect to a running scheduler (here an in-process cluster)
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address="127.0.0.1:0") as cluster:
        res = run_sweep(failing_task, [1.0, 2.0, 3.0], out_dir=tmp_path,
                        scheduler=cluster.scheduler_address)
    assert res.status == "ok" and list(res.dataset["v"].values) == [1.0, 2.0, 3.0]


def test_sweep_plot(tmp_path):
    res = run_sweep(failing_task, [1.0, 2.0], out_dir=None, scheduler="serial")
    assert res.plot("v").axes
    assert res.to_xarray().attrs["sweep_status"] == "ok"


def _labelled_task(value):
    return xr.Dataset({"label": ((), "ok" if value < 2 else "wheel_unloaded at t = 0.1 s")})


def test_strings_of_every_run_survive_the_combined_file(tmp_path):
    # each run file stores its strings at their own width; the combined file must not take the
    # first run's ("ok": 2 characters) for all of them
    from railhunt.fileio import write_netcdf_atomic

    res = run_sweep(_labelled_task, [1.0, 2.0], out_dir=tmp_path / "runs", scheduler="serial")
    write_netcdf_atomic(res.to_xarray(), tmp_path / "all.nc")
    back = xr.load_dataset(tmp_path / "all.nc")
    assert list(back["label"].values) == ["ok", "wheel_unloaded at t = 0.1 s"]


@pytest.mark.parametrize("address", ["nonsense", "tcp://127.0.0.1:1"])
def test_a_scheduler_that_does_not_answer_is_an_input_error_and_leaves_dask_alone(address, tmp_path):
    import dask

    from railhunt.dynamics.sweep import connect_scheduler

    before = dask.config.get("scheduler", None)
    with pytest.raises(RailhuntInputError, match="Dask scheduler"):
        connect_scheduler(address, timeout=0.5)
    assert dask.config.get("scheduler", None) == before
    # writing a run file goes through dask's scheduler lookup: it must not find the dead client
    res = run_sweep(failing_task, [1.0], out_dir=tmp_path, scheduler="serial")
    assert res.status == "ok"


def test_netcdf_files_are_netcdf3_and_keep_what_netcdf3_cannot_hold(tmp_path):
    """write_netcdf_atomic writes netCDF3 (every reader opens it, and it is 10x faster to write than
    netCDF4 for many variables); a value netCDF3 cannot hold (an integer beyond 32 bits, such as a
    large seed) is kept exactly, in a netCDF4 file; both read back identical."""
    import numpy as np

    from railhunt.fileio import write_netcdf_atomic

    ds = xr.Dataset({"y": ("t", np.linspace(0.0, 1.0, 5), {"units": "m", "long_name": "ΣY, µ"})},
                    coords={"wheel": ("wheel", ["wheelset1_left", "w2"])}, attrs={"seed": 7, "note": "°"})
    small = write_netcdf_atomic(ds, tmp_path / "small.nc")
    assert small.read_bytes()[:3] == b"CDF"                      # netCDF3's signature
    assert xr.load_dataset(small).identical(ds)
    big = ds.assign_attrs(seed=5_000_000_000)
    path = write_netcdf_atomic(big, tmp_path / "big.nc")
    assert path.read_bytes()[:4] == b"\x89HDF"                   # netCDF4 (HDF5)
    back = xr.load_dataset(path)
    assert back.attrs["seed"] == 5_000_000_000 and back.identical(big)
    assert not list(tmp_path.glob("*.tmp"))
