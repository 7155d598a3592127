"""railhunt — nonlinear dynamics of railway vehicles: hunting, limit cycles and critical speeds.

Layers (a module imports only from its own layer and those left of it)::

    profiles/ → contact/ → solver/ → vehicle/, track/, dynamics/ → studies/ → plots/ → report/ → cli

The readable front, for every vehicle (a built-in name or a description file; default the
paper's Y25 wagon): :func:`load_model`, :func:`simulate` (one run), :func:`critical_speeds`;
they are imported on first use.
"""
import os

# One BLAS thread unless the user asks for more: the dense problems here are small (a vehicle's
# 100-state Jacobian), and OpenBLAS's threads on shared cores made its eigenvalues 100x slower
# (0.25 s against 2.4 ms, benchmarks/blas_threads.py). Effective when railhunt is imported before
# numpy, as the command line and the tests do.
for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

from railhunt.errors import RailhuntInputError  # noqa: E402

__version__ = "0.1.0"

_LAZY = {
    "load_model": ("railhunt.vehicle.load", "load_model"),
    "VehicleModel": ("railhunt.vehicle.model", "VehicleModel"),
    "load_parameters": ("railhunt.vehicle.parameters", "load_parameters"),
}

__all__ = ["RailhuntInputError", "__version__", "simulate", "critical_speeds", *_LAZY]


def simulate(speed: float, duration: float, vehicle="y25_empty", *, parameters=None, **options):
    """One run of ``vehicle`` at constant ``speed`` [m/s] for ``duration`` [s]
    (:func:`railhunt.studies.simulate.simulate_vehicle`; ``options`` are its keywords)."""
    from railhunt.studies.simulate import simulate_vehicle
    from railhunt.vehicle.load import load_model

    return simulate_vehicle(load_model(vehicle, parameters), speed, duration, **options)


def critical_speeds(vehicle="y25_empty", *, parameters=None, **options):
    """The linear and nonlinear critical speeds, the onset and the second saddle node of
    ``vehicle`` (:func:`railhunt.studies.vehicle_critical_speeds.critical_speeds`)."""
    from railhunt.studies.vehicle_critical_speeds import critical_speeds as run
    from railhunt.vehicle.load import load_model

    return run(load_model(vehicle, parameters), **options)


def __getattr__(name):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'railhunt' has no attribute {name!r}")
