"""railhunt — nonlinear dynamics of railway vehicles: hunting, limit cycles and critical speeds.

Layers (an arrow only points down)::

    profiles/  →  contact/  →  vehicle/  →  solver/  →  analysis/  →  cli, plots, report

The readable front: :func:`simulate` (one run of the wagon), :func:`critical_speeds`,
:func:`limit_cycles`, :func:`load_parameters`; they are imported on first use.
"""
from railhunt.errors import RailhuntInputError

__version__ = "0.1.0"

_LAZY = {
    "simulate": ("railhunt.studies.simulate", "simulate"),
    "critical_speeds": ("railhunt.studies.hunting", "critical_speeds"),
    "limit_cycles": ("railhunt.studies.hunting", "limit_cycles"),
    "load_parameters": ("railhunt.vehicle.parameters", "load_parameters"),
    "WagonModel": ("railhunt.vehicle.wagon", "WagonModel"),
}

__all__ = ["RailhuntInputError", "__version__", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'railhunt' has no attribute {name!r}")
