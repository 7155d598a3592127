"""Atomic file writes and the netCDF engine, shared by every layer (it imports nothing of railhunt).

A result is written to a temporary file beside its destination and moved into place with
:func:`os.replace` (atomic within one file system), so an interrupted run never leaves a
half-written file under the final name.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def netcdf_engine() -> str:
    """The xarray engine railhunt writes netCDF files with first: ``"scipy"``, netCDF3 (64-bit offset).

    Every netCDF reader opens these files. railhunt's datasets are float and small-integer arrays
    with string attributes, which netCDF3 holds unchanged (a dataset written and read back is
    ``identical``). The netCDF4 writer (``h5netcdf``) takes 0.3–0.5 s for the 125 variables of a
    simulation's ``result.nc``, its per-variable HDF5 bookkeeping, against 0.02–0.04 s here. A
    dataset netCDF3 cannot hold (an integer beyond 32 bits, e.g. a large ``--seed``) is written as
    netCDF4 instead (:func:`write_netcdf_atomic`); files are read with xarray's own choice of engine,
    so either kind opens."""
    return "scipy"


@contextlib.contextmanager
def atomic_path(path, suffix: str = ".tmp"):
    """Yield a temporary path beside ``path``; on success move it onto ``path``, else remove it.

    The temporary file gets the permissions a plain ``open`` would give (umask applied).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def write_text_atomic(path, text: str) -> Path:
    """Write text to ``path`` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            fh.write(text)
    return Path(path)


def write_netcdf_atomic(ds, path) -> Path:
    """Write an xarray Dataset to ``path`` atomically: netCDF3 (:func:`netcdf_engine`), or netCDF4
    (``h5netcdf``) where netCDF3 cannot hold a value (an integer beyond 32 bits)."""
    with atomic_path(path, ".nc.tmp") as tmp:
        try:
            ds.to_netcdf(tmp, engine=netcdf_engine())
        except ValueError:              # netCDF3 cannot hold it (xarray's cast checks): netCDF4
            ds.to_netcdf(tmp, engine="h5netcdf")
    return Path(path)


def write_csv_atomic(ds, path, dim: str = "time") -> Path:
    """Write the variables of an xarray Dataset along ``dim`` as CSV, atomically.

    One header line, then one row per ``dim`` value: the ``dim`` coordinate first, then every
    numeric variable over ``dim``; a variable over (``dim``, other) gives one column per value of
    ``other`` (``lateral_force_wheelset1_left``). Each header names its unit in brackets
    (``time [s]``, ``speed [m/s]``), from the variable's ``units`` attribute. Numbers with 9
    significant digits, so that spreadsheets and other tools read the file without help.
    """
    import numpy as np

    names = [f"{dim} [{ds[dim].attrs.get('units', '-')}]"]
    columns = [np.asarray(ds[dim].values, dtype=float)]
    for name, da in ds.data_vars.items():
        if dim not in da.dims or da.ndim > 2 or not np.issubdtype(da.dtype, np.number):
            continue
        unit = da.attrs.get("units", "-")
        if da.ndim == 1:
            names.append(f"{name} [{unit}]")
            columns.append(np.asarray(da.values, dtype=float))
            continue
        other = [d for d in da.dims if d != dim][0]
        values = da.transpose(dim, other).values
        for j, label in enumerate(ds[other].values if other in ds.coords else range(da.sizes[other])):
            names.append(f"{name}_{label} [{unit}]")
            columns.append(np.asarray(values[:, j], dtype=float))
    table = np.column_stack(columns)
    with atomic_path(path, ".csv.tmp") as tmp:
        np.savetxt(tmp, table, delimiter=",", fmt="%.9g", header=",".join(names), comments="", encoding="utf-8")
    return Path(path)


def jsonable(obj):
    """A JSON-ready copy of nested dicts, lists and numbers: NaN and inf become null (JSON has no NaN),
    numpy scalars plain numbers, keys strings."""
    import math

    import numpy as np

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj
