"""railhunt.solver.threads.run_threads: results in order, the first error raised, the pieces not
started dropped once one raises, and nothing left waiting."""
import threading
import time

import pytest

from railhunt.solver.threads import default_threads, run_threads


def test_results_in_the_order_of_the_calls_on_every_thread_count():
    calls = [lambda k=k: (time.sleep(0.01 * (5 - k)), k * k)[1] for k in range(6)]
    for n in (1, 2, 3, 8):
        assert run_threads(calls, n) == [k * k for k in range(6)]
    assert run_threads([], 2) == []
    assert run_threads([lambda: None], 2) == [None]     # None is a result, not a piece not run


def test_the_calls_run_side_by_side():
    # two pieces that each wait for the other to start: only threads that run at once finish
    started = [threading.Event(), threading.Event()]

    def piece(k):
        started[k].set()
        assert started[1 - k].wait(5.0), "the other piece never started beside this one"
        return k

    assert run_threads([lambda: piece(0), lambda: piece(1)], 2) == [0, 1]


def test_an_error_stops_the_pieces_not_started_and_is_raised():
    ran = []

    def bad():
        raise ValueError("bad piece")

    def good(k):
        ran.append(k)
        time.sleep(0.05)
        return k

    cancel = threading.Event()
    with pytest.raises(ValueError, match="bad piece"):
        run_threads([bad] + [lambda k=k: good(k) for k in range(20)], 2, cancel=cancel)
    assert cancel.is_set()
    assert len(ran) < 20                    # the rest were dropped, not run to the end


def test_default_threads():
    assert default_threads(3) == 3 and default_threads(0) == 1
    assert 1 <= default_threads() <= 2


def test_copy_for_thread_copies_only_beside_other_threads():
    from railhunt.solver.threads import copy_for_thread

    class Model:
        def thread_copy(self):
            return ("copy of", self)

    m = Model()
    assert copy_for_thread(m, 1) is m
    assert copy_for_thread(m, 2) == ("copy of", m)
