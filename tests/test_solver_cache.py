"""The on-disk cache index of an integrator that other processes' models share.

Regression: ``railhunt simulate``, run beside the test suite after edits of the kernel, died inside
numba with ``ReferenceError: underlying object has vanished``. The integrator's cache index keys
each specialisation on the model dispatchers it was compiled for; reading the index rebuilds
them, and one that the process does not hold (another model, an older kernel) is only weakly
referenced and dies, so rewriting the index failed the compilation.
"""
import gc

import numba

import railhunt.solver  # noqa: F401  (installs the guard of railhunt.solver.cache)
from numba.core.caching import IndexDataCacheFile


def _dispatcher_type_that_dies():
    @numba.njit
    def model(t, x, dxdt, args):
        dxdt[0] = -x[0]
    ty = numba.typeof(model)
    del model
    gc.collect()
    return ty


def test_index_rewrite_leaves_out_entries_of_dead_dispatchers(tmp_path):
    dead = _dispatcher_type_that_dies()
    live_fn = numba.njit(lambda x: x)
    live = numba.typeof(live_fn)
    index = IndexDataCacheFile(cache_path=str(tmp_path), filename_base="integrator", source_stamp=(0.0, 0))
    overloads = {((dead, numba.float64), "target"): "integrator-1.nbc",
                 ((live, numba.float64), "target"): "integrator-2.nbc"}
    index._save_index(overloads)            # raised ReferenceError before the guard
    kept = index._load_index()
    assert list(kept.values()) == ["integrator-2.nbc"]
