"""Make the on-disk numba cache work for integrators specialised on a model's functions.

numba (0.68) keys the cache of a function that takes another jitted function as an argument on
that argument's dispatcher, which it pickles by a random per-process UUID; the key never matches in
a new process, so ``rk4_fixed(rhs, ...)`` would be recompiled (seconds) in every process although it
is declared ``cache=True``. :func:`enable_cache` gives a dispatcher a *deterministic* UUID before its
first use, derived from its module, name, bytecode and the modification stamps of the source files
of it and of every jitted function it calls (recursively), so that

* the cached integrator is found again in a new process, and
* it is recompiled when the model function, or a jitted function it calls (by global name or as
  ``module.function``), or a module it uses, is edited.

Not seen, as with numba's own cache: jitted functions reached only through ``args``, and edits of
a file that is neither the model function's nor one of the modules it refers to.

It relies on numba's private ``_MemoMixin._set_uuid``; if that is unavailable it does nothing and
the integrators just compile once per process.
"""

import gc
import hashlib
import os
import sys
import types

_PREFIX = "railhunt-"


def _file_stamp(module_name):
    mod = sys.modules.get(module_name)
    path = getattr(mod, "__file__", None)
    if not path:
        return ""
    try:
        st = os.stat(path)
    except OSError:
        return path
    return f"{path}:{st.st_mtime_ns}:{st.st_size}"


def _is_dispatcher(obj):
    return hasattr(obj, "py_func") and hasattr(obj, "_set_uuid")


def _fingerprint(disp, seen):
    """Hash input for a dispatcher and the jitted functions it references by global name
    (``f(...)``) or as a module attribute (``elements.f(...)``), recursively."""
    f = disp.py_func
    code = f.__code__
    parts = [f.__module__, f.__qualname__, _file_stamp(f.__module__), code.co_code.hex(), repr(code.co_consts)]
    for name in code.co_names:
        g = f.__globals__.get(name)
        if g is None:
            continue
        if isinstance(g, types.ModuleType):
            parts.append(_file_stamp(g.__name__))
            for attr in code.co_names:
                a = getattr(g, attr, None)
                if _is_dispatcher(a) and id(a) not in seen:
                    seen.add(id(a))
                    parts.append(_fingerprint(a, seen))
        elif _is_dispatcher(g) and id(g) not in seen:
            seen.add(id(g))
            parts.append(_fingerprint(g, seen))
    return "|".join(parts)


def enable_cache(*functions):
    """Give numba dispatchers a deterministic identity so that integrators using them cache.

    Parameters
    ----------
    *functions : numba dispatchers (``@numba.njit`` functions)
        The ``rhs`` and ``check`` handed to :func:`railhunt.solver.rk4_fixed` or
        :func:`railhunt.solver.dopri5`. Plain Python functions, closures (their identity would
        have to include the cell values) and dispatchers that already have an identity (used in a
        pickle before) are left alone: integrators using them compile once per process.

    Returns
    -------
    int
        How many dispatchers received a deterministic identity.
    """
    n = 0
    for disp in functions:
        if not _is_dispatcher(disp):
            continue
        if disp.py_func.__closure__ is not None:
            # closures from one factory share module, name and code but not their cell values:
            # a shared identity would let one closure's cached integrator serve another. Skip.
            continue
        if getattr(disp, "_MemoMixin__uuid", None) is not None:
            continue
        digest = hashlib.sha256(_fingerprint(disp, {id(disp)}).encode()).hexdigest()
        try:
            disp._set_uuid(_PREFIX + digest[:32])
        except Exception:  # private numba API changed: caching across processes just won't happen
            continue
        n += 1
    return n


def _alive(obj) -> bool:
    """False if a numba type in ``obj`` (nested tuples of types) holds a dead weak reference."""
    from numba.core import types
    if isinstance(obj, types.WeakType):
        return obj._wr() is not None
    if isinstance(obj, types.BaseTuple):
        return all(_alive(t) for t in obj.types)
    if isinstance(obj, (tuple, list)):
        return all(_alive(t) for t in obj)
    return True


def _guard_index_save():
    """Keep numba from failing a compilation on another process's cache entries.

    The index of a cached integrator lists one entry per specialisation, keyed by the types of
    its arguments, among them the model's dispatchers (by the identity :func:`enable_cache`
    gives them). Reading the index rebuilds those dispatchers, held only by a weak reference; one
    that this process has not loaded (another model's ``rhs``, or an older version of an edited
    kernel) dies at once, and numba's rewrite of the index then raises ``ReferenceError:
    underlying object has vanished`` from inside the compiler (seen with the CLI run beside the
    test suite). Entries whose key can no longer be written are left out of the rewritten index
    instead: that process's specialisation is compiled again when it is next needed.
    """
    try:
        from numba.core.caching import IndexDataCacheFile
    except ImportError:       # numba's private layout changed: nothing to guard
        return
    save = IndexDataCacheFile._save_index
    if getattr(save, "_railhunt_guard", False):
        return

    def _save_index(self, overloads):
        # rebuilt dispatchers sit in reference cycles: only the cyclic collector frees them, so
        # collect first, or one dies in the middle of numba's dump (a compile-time cost only)
        gc.collect()
        return save(self, {k: v for k, v in overloads.items() if _alive(k)})

    _save_index._railhunt_guard = True
    IndexDataCacheFile._save_index = _save_index


_guard_index_save()
