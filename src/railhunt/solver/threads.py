"""Independent pieces of a study on a few threads: :func:`run_threads`.

The integrators release the GIL (``nogil``), so the pieces of a study that each run their own
copy of a vehicle (:meth:`railhunt.vehicle.model.VehicleModel.thread_copy`) use the cores from
threads of one process: no second process to start, no compiled kernel to load again, no model to
send. The threads are daemon threads and the pieces not yet started are dropped when one piece
raises or the caller is interrupted (Ctrl-C): the caller's error is not held up by the pieces
running beside it, and the process exits without waiting for them.
"""
from __future__ import annotations

import os
import threading

__all__ = ["copy_for_thread", "default_threads", "run_threads"]


def default_threads(threads=None) -> int:
    """``threads`` as a count >= 1; None: the cores of this machine, at most 2 (the ensemble and the
    report are measured on 2 cores; more threads than cores only share them)."""
    return max(1, int(threads if threads is not None else min(2, os.cpu_count() or 1)))


def copy_for_thread(model, threads=None):
    """``model`` itself where the pieces run one after the other (:func:`default_threads` of
    ``threads`` is 1), else its ``thread_copy()``: scratch arrays of its own for a piece on a thread."""
    return model if default_threads(threads) <= 1 else model.thread_copy()


def run_threads(calls, threads=None, *, cancel: threading.Event | None = None) -> list:
    """Call every zero-argument callable of ``calls`` on up to ``threads`` threads.

    Parameters
    ----------
    calls : sequence of callable
        Independent pieces of work; each must use data of its own (a model's scratch arrays are
        written by its kernel: give each piece its own :meth:`thread_copy`).
    threads : int, optional
        Threads (default :func:`default_threads`); 1 runs the calls in this thread, in order.
    cancel : threading.Event, optional
        Set when a call raises or the wait is interrupted; pieces not yet started are then not
        started, and a piece may poll it to stop early (it is also set on return).

    Returns
    -------
    list
        The calls' results, in the order of ``calls``.

    Raises
    ------
    BaseException
        The first exception of a call (by the order of ``calls``), or the interruption of the wait.
    """
    calls = list(calls)
    n = min(default_threads(threads), len(calls))
    if n <= 1:
        return [c() for c in calls]
    cancel = cancel if cancel is not None else threading.Event()
    results, errors, done = [None] * len(calls), [None] * len(calls), [False] * len(calls)
    lock = threading.Lock()
    nxt = {"i": 0}
    finished = threading.Semaphore(0)

    def worker():
        while True:
            with lock:
                i = nxt["i"]
                nxt["i"] += 1
            if i >= len(calls) or cancel.is_set():
                finished.release()
                return
            try:
                results[i] = calls[i]()
                done[i] = True
            except BaseException as exc:      # noqa: BLE001 - handed to the caller below
                errors[i] = exc
                cancel.set()

    workers = [threading.Thread(target=worker, daemon=True, name=f"railhunt-{k}") for k in range(n)]
    try:
        for w in workers:
            w.start()
        for _ in workers:
            while not finished.acquire(timeout=0.25):   # a timed wait: Ctrl-C reaches this thread
                pass
    except BaseException:
        cancel.set()
        raise
    for e in errors:
        if e is not None:
            raise e
    if not all(done):
        raise RuntimeError(f"cancelled before {done.count(False)} of {len(calls)} pieces ran")
    return results
