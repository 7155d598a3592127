"""Parameter sweeps on Dask distributed, saved run by run and resumable.

``run_sweep(task, values, out_dir=...)`` runs ``task(value, **task_kwargs) -> xarray.Dataset`` for
every value (e.g. every speed), on a local Dask cluster over all cores, on an existing cluster, or
in-process. Each run's Dataset is written atomically to ``out_dir/run_<key>.nc`` as soon as it
arrives, so an interrupted sweep resumes by loading what is done and computing only what is not.

Determinism: a run's result depends only on ``task``, its value and ``task_kwargs``; where it is
computed does not enter. Every run's Dataset (fresh or resumed) is read back from its file before it
is combined, so a resumed sweep, a serial sweep and a distributed sweep give identical Datasets.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import math
import re
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import xarray as xr

from railhunt.fileio import netcdf_engine, write_netcdf_atomic

from railhunt.errors import RailhuntInputError, reraise_interrupt

__all__ = ["SweepResult", "run_sweep", "run_key", "run_path", "task_fingerprint", "netcdf_engine", "local_cluster",
           "connect_scheduler"]

#: Seconds to wait for a Dask scheduler given by its address before giving up.
CONNECT_TIMEOUT = 5.0

_KEY_ATTR = "railhunt_sweep_key"
_FINGERPRINT_ATTR = "railhunt_sweep_fingerprint"
_SAFE = re.compile(r"[^A-Za-z0-9.+\-]")


def run_key(value) -> str:
    """File-name key of a swept value: ``25.0`` → ``"25"``, ``0.125`` → ``"0.125"``, ``-1`` → ``"-1"``.

    Numbers use 12 significant digits (``%.12g``); anything else is ``str(value)``; characters other
    than letters, digits, ``.``, ``+`` and ``-`` become ``_``.
    """
    if isinstance(value, (bool, np.bool_)):
        text = str(bool(value))
    elif isinstance(value, (int, float, np.integer, np.floating)):
        text = f"{float(value):.12g}" if isinstance(value, (float, np.floating)) else str(int(value))
    else:
        text = str(value)
    return _SAFE.sub("_", text)


def run_path(out_dir, value) -> Path:
    """Path of the result file of one run: ``out_dir/run_<key>.nc``."""
    return Path(out_dir) / f"run_{run_key(value)}.nc"


def task_fingerprint(task: Callable, task_kwargs: dict) -> str:
    """A short hash of the task's name and keyword arguments (repr-based).

    Files written with a different fingerprint are recomputed, so changing e.g. the run duration does
    not silently reuse old runs. Doubt: this relies on deterministic reprs (dataclasses, numbers,
    strings, small arrays); an object whose repr holds its memory address changes the fingerprint
    at every call, which makes resuming recompute everything (safe, but slow) — pass ``fingerprint``
    explicitly in that case.
    """
    name = f"{getattr(task, '__module__', '?')}.{getattr(task, '__qualname__', repr(task))}"
    text = json.dumps({"task": name, "kwargs": {k: repr(v) for k, v in sorted(task_kwargs.items())}},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    dataset : xarray.Dataset
        All successful runs concatenated along ``dim`` (in the order of ``values``).
    dim : str
        Name of the swept dimension.
    values : list
        The swept values, as given.
    recomputed : list
        Values computed in this call.
    loaded : list
        Values whose saved result was loaded instead of recomputed.
    failed : dict
        Value → one-line error message, for runs whose task raised.
    out_dir : Path or None
        Directory of the run files (None: nothing saved).
    status : str
        ``"ok"`` (all runs present), ``"partial"`` (some failed) or ``"failed"`` (none succeeded).
    message : str
        One-line summary.
    """

    dataset: xr.Dataset
    dim: str
    values: list
    recomputed: list = field(default_factory=list)
    loaded: list = field(default_factory=list)
    failed: dict = field(default_factory=dict)
    out_dir: Path | None = None
    status: str = "ok"
    message: str = ""

    def to_xarray(self) -> xr.Dataset:
        """The combined Dataset (with the run record in its attributes)."""
        ds = self.dataset.copy()
        ds.attrs.update(sweep_status=self.status, sweep_message=self.message)
        return ds

    def plot(self, variable: str, ax=None, **kwargs):
        """Plot one scalar variable versus the swept value (see :mod:`railhunt.plots.dynamics`)."""
        from railhunt.plots.dynamics import plot_sweep

        return plot_sweep(self, variable, ax=ax, **kwargs)


def _load_run(path: Path, key: str, fingerprint: str):
    """Load a saved run; return (dataset or None, reason it was not usable)."""
    if not path.is_file():
        return None, "missing"
    try:
        ds = xr.load_dataset(path)
    except Exception as exc:  # corrupt, truncated, or not a netCDF file
        return None, f"unreadable ({type(exc).__name__})"
    if ds.attrs.get(_KEY_ATTR) != key:
        return None, "key mismatch"
    if ds.attrs.get(_FINGERPRINT_ATTR) != fingerprint:
        return None, "written by a different task or task arguments"
    return ds, ""


def _strip(ds: xr.Dataset) -> xr.Dataset:
    """A run's Dataset without the sweep's bookkeeping attributes and without the encodings
    it was read with: a string's stored width ("ok": 2 characters) would otherwise truncate the
    longer strings of other runs ("wheel_unloaded" → "wh") when the combined Dataset is written."""
    ds = ds.copy()
    for name in (_KEY_ATTR, _FINGERPRINT_ATTR):
        ds.attrs.pop(name, None)
    for var in ds.variables.values():
        var.encoding = {}
    return ds


def run_sweep(task: Callable[..., xr.Dataset], values: Sequence, *, out_dir, scheduler=None,
              n_workers: int | None = None, progress: Callable[[int, int], Any] | None = None,
              dim: str = "value", fingerprint: str | None = None, **task_kwargs) -> SweepResult:
    """Run ``task(value, **task_kwargs)`` for every value, in parallel, saving each run as it ends.

    Parameters
    ----------
    task : callable
        ``task(value, **task_kwargs) -> xarray.Dataset``; the Dataset must not have the dimension
        ``dim``. For process-based clusters it must be importable (a module-level function), and its
        result must be deterministic for the serial and distributed sweeps to agree.
    values : sequence of scalars
        The swept values (numbers or strings), distinct after :func:`run_key`.
    out_dir : str or path or None
        Directory for ``run_<key>.nc``; created if missing. Existing run files with the same key and
        fingerprint are loaded instead of recomputed; unreadable ones (e.g. truncated) are
        recomputed; temporary files (``.run_*.tmp``) are ignored. None: nothing is saved or loaded.
    scheduler : None, "serial", str or distributed.Client
        None: start a ``LocalCluster`` (processes, one thread each) and close it afterwards.
        ``"serial"``: run in this process, in order. A string: address of an existing Dask scheduler
        (``"tcp://host:8786"``). A ``distributed.Client``: use it (it is not closed).
    n_workers : int, optional
        Workers of the local cluster (default: every core this process may use,
        :func:`railhunt.dynamics.periodic.usable_cores`); 0 runs serially.
    progress : callable, optional
        ``progress(done, total)``, called once after the saved runs are loaded and after every run
        that finishes (for a progress bar; computational code itself never prints).
    dim : str
        Name of the swept dimension in the combined Dataset.
    fingerprint : str, optional
        Identity of the task and its arguments stored in every file; default: a hash of the task's
        qualified name and the reprs of ``task_kwargs``.
    **task_kwargs
        Passed to every call of ``task``.

    Returns
    -------
    SweepResult
        The combined Dataset and the record of recomputed, loaded and failed runs.

    Raises
    ------
    RailhuntInputError
        If two values share a file key, or a value is not a scalar.

    Examples
    --------
    A progress bar belongs to the CLI, which passes the callback (rich is a dependency)::

        with rich.progress.Progress() as bar:
            job = bar.add_task("runs", total=len(speeds))
            res = run_sweep(limit_cycle_task, speeds, out_dir=out / "runs",
                            progress=lambda done, total: bar.update(job, completed=done),
                            duration=25.0)
        res.dataset["amplitude"]          # (speed, body), one run per file out/runs/run_<v>.nc
    """
    values = list(values)
    keys = [run_key(v) for v in values]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise RailhuntInputError(f"sweep values map to the same run file key: {', '.join(dup)}")
    for v in values:
        if np.ndim(v) != 0:
            raise RailhuntInputError(f"sweep value {v!r} is not a scalar")
    fp = fingerprint if fingerprint is not None else task_fingerprint(task, task_kwargs)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)

    results: dict[str, xr.Dataset] = {}
    loaded, todo = [], []
    for v, k in zip(values, keys):
        ds = None
        if out is not None:
            ds, _ = _load_run(run_path(out, v), k, fp)
        if ds is None:
            todo.append((v, k))
        else:
            results[k] = ds
            loaded.append(v)
    total = len(values)
    done = len(loaded)
    if progress is not None:
        progress(done, total)

    failed: dict = {}
    recomputed: list = []

    def finish(value, key, ds=None, error=None):
        """Record one finished run (its Dataset or its error), save it, advance the progress."""
        nonlocal done
        if error is not None:
            failed[value] = error
        elif not isinstance(ds, xr.Dataset):
            failed[value] = f"task returned {type(ds).__name__}, not an xarray.Dataset"
        elif dim in ds.dims:
            failed[value] = f"task result already has the swept dimension {dim!r}"
        else:
            ds = ds.copy()
            ds.attrs[_KEY_ATTR] = key
            ds.attrs[_FINGERPRINT_ATTR] = fp
            if out is not None:
                path = run_path(out, value)
                write_netcdf_atomic(ds, path)
                ds = xr.load_dataset(path)  # identical to what a resume loads
            results[key] = ds
            recomputed.append(value)
        done += 1
        if progress is not None:
            progress(done, total)

    serial = scheduler == "serial" or n_workers == 0
    if todo and serial:
        for v, k in todo:
            try:
                ds = task(v, **task_kwargs)
            except Exception as exc:
                reraise_interrupt(exc)      # a Ctrl-C is not a failed run: the sweep stops, unrecorded
                finish(v, k, error=f"{type(exc).__name__}: {exc}")
            else:
                finish(v, k, ds)
    elif todo:
        _run_distributed(task, todo, task_kwargs, scheduler, n_workers, finish)

    ok = [(v, k) for v, k in zip(values, keys) if k in results]
    if ok:
        pieces = []
        for v, k in ok:
            piece = _strip(results[k])
            if dim in piece.variables:  # a scalar coordinate of the same name: ours replaces it
                piece = piece.drop_vars(dim)
            pieces.append(piece.expand_dims({dim: [v]}))
        combined = xr.concat(pieces, dim=dim, join="outer", combine_attrs="drop_conflicts")
    else:
        combined = xr.Dataset(coords={dim: ((dim,), np.asarray([], dtype=float))})
    if not failed:
        status = "ok"
    elif ok:
        status = "partial"
    else:
        status = "failed"
    message = (f"{status}: {len(ok)} of {total} runs ({len(recomputed)} computed, {len(loaded)} "
               f"loaded)")
    if failed:
        first = next(iter(failed.items()))
        message += f"; {len(failed)} failed, first at {dim} = {first[0]!r}: {first[1]}"
    return SweepResult(dataset=combined, dim=dim, values=values, recomputed=recomputed,
                       loaded=loaded, failed=failed, out_dir=out, status=status, message=message)


def quiet_dask() -> None:
    """Keep Dask's own log records and warnings (dashboard port in use, connection retries,
    shutdown of cancelled tasks) out of the output: failures reach the caller as exceptions."""
    import warnings

    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    warnings.filterwarnings("ignore", module=r"distributed(\..*)?$")


@contextlib.contextmanager
def local_cluster(n_workers: int | None = None):
    """A ``distributed.Client`` on a local cluster of worker processes (one thread each, no
    dashboard, quiet), closed on exit.

    The workers ignore SIGINT: a Ctrl-C in a terminal goes to the whole process group, and a
    worker interrupted in a task or an import prints tracebacks of its own; this process
    handles the interrupt and closes the cluster. Where the platform has it, the workers are
    forked from multiprocessing's fork server, started here with SIGINT ignored (an ignored
    signal is inherited; the fork server hands its children the dispositions it started with),
    so this process itself never stops listening for Ctrl-C.
    """
    import multiprocessing
    import signal
    import threading

    import dask
    from distributed import Client, LocalCluster

    from railhunt.dynamics.periodic import usable_cores

    quiet_dask()
    n = n_workers if n_workers is not None else usable_cores()
    if n < 1:
        raise RailhuntInputError(f"a local cluster needs at least 1 worker, got {n}")
    with contextlib.ExitStack() as stack:
        if "forkserver" in multiprocessing.get_all_start_methods():
            stack.enter_context(dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}))
            _start_forkserver_without_sigint()
        cluster = stack.enter_context(contextlib.closing(
            # the scheduler's HTTP server (health, metrics) always starts; on a free port of
            # this host rather than on the dashboard's 8787, which may be taken
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0",
                         scheduler_kwargs={"dashboard": False}, silence_logs=logging.CRITICAL)))
        client = stack.enter_context(contextlib.closing(Client(cluster, set_as_default=False)))
        yield client


def _start_forkserver_without_sigint() -> None:
    """Start multiprocessing's fork server (with Dask's preloads) with SIGINT ignored."""
    import signal
    import threading
    from multiprocessing import forkserver

    from distributed.utils import get_mp_context

    get_mp_context()                        # sets Dask's preload list before the server starts
    if threading.current_thread() is not threading.main_thread():
        forkserver.ensure_running()
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        forkserver.ensure_running()         # fork + exec: the window is milliseconds
    finally:
        signal.signal(signal.SIGINT, previous)


def connect_scheduler(address: str, timeout: float = CONNECT_TIMEOUT):
    """A ``distributed.Client`` connected to the Dask scheduler at ``address`` (e.g.
    ``tcp://host:8786``), or a one-line :class:`RailhuntInputError` after ``timeout`` [s]."""
    from distributed import Client

    quiet_dask()
    if not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout > 0):
        raise RailhuntInputError(f"connection timeout must be > 0 s, got {timeout!r}")
    try:
        # not the default client: dask work of this process (xarray's file locks) stays local, and a
        # client that fails to connect leaves nothing behind in dask's configuration
        return Client(address, timeout=timeout, set_as_default=False)
    except ValueError as exc:       # not an address: "missing port number", "unknown address scheme"
        _close_half_made(exc)
        raise RailhuntInputError(f"'{address}' is not a Dask scheduler address such as tcp://host:8786 "
                                 f"({exc})") from None
    except (OSError, TimeoutError) as exc:
        _close_half_made(exc)
        raise RailhuntInputError(f"no Dask scheduler answered at {address} within {timeout:g} s") from None


def _close_half_made(exc: BaseException) -> None:
    """Close the ``Client`` whose constructor raised ``exc`` (found in the traceback's frames).

    Its event loop runs only until this process starts to exit: left to its ``__del__`` there, the
    close waits 10 s for the loop and prints a ``TimeoutError`` traceback after the one-line error.
    """
    from distributed import Client

    tb = exc.__traceback__
    while tb is not None:
        client = tb.tb_frame.f_locals.get("self")
        if isinstance(client, Client):
            with contextlib.suppress(Exception):    # what is left of it is not ours to report
                client.close(timeout=1)
            return
        tb = tb.tb_next


def _run_distributed(task, todo, task_kwargs, scheduler, n_workers, finish):
    """Submit the runs to Dask and hand each result to ``finish`` as it completes."""
    with contextlib.ExitStack() as stack:
        if scheduler is None:
            client = stack.enter_context(local_cluster(n_workers))
        elif isinstance(scheduler, str):
            client = connect_scheduler(scheduler)
            stack.callback(client.close)
        else:
            client = scheduler
        _submit_all(client, task, todo, task_kwargs, finish)


def _submit_all(client, task, todo, task_kwargs, finish):
    """Submit every run to ``client``; hand each result or error to ``finish`` as it arrives."""
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]
    by_key = {}
    for v, k in todo:
        fut = client.submit(task, v, key=f"railhunt-run-{k}-{token}", pure=False, **task_kwargs)
        by_key[fut.key] = (v, k, fut)
    for fut in as_completed([f for _, _, f in by_key.values()], loop=client.loop):
        v, k, _ = by_key[fut.key]
        try:
            ds = fut.result()
        except Exception as exc:
            reraise_interrupt(exc)
            finish(v, k, error=f"{type(exc).__name__}: {exc}")
        else:
            finish(v, k, ds)
        fut.release()
