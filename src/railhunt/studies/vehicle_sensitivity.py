"""How sensitive the critical speeds of any vehicle are to the parameters its description calls
assumptions: each is moved down and up, and the linear critical speed (and, unless quick, the
nonlinear one) of every variant is computed on the vehicle's own model.

The assumptions are those of the description: on the Y25's schema the parameter file's assumed
values (:data:`Y25_ASSUMPTIONS`, with their ranges); in a described
vehicle every numeric parameter whose ``source`` starts with "assumption", moved by
:data:`FACTORS`.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from railhunt.errors import reraise_interrupt

#: Low and high factor of a described vehicle's assumed parameter.
FACTORS = (0.9, 1.1)
#: The Y25 parameter set's assumptions (values the seed does not give; model notes): (dotted key,
#: low, high, how) with "scale" a factor of the value, "set" the value itself.
Y25_ASSUMPTIONS = (
    ("geometry.half_suspension_spacing", 0.9, 1.1, "scale"),
    ("geometry.pivot_height", 0.9, 1.1, "scale"),
    ("geometry.primary_height", 0.9, 1.1, "scale"),
    ("contact.shear_modulus", 0.9, 1.1, "scale"),
    ("contact.poisson_ratio", 0.25, 0.30, "set"),
    ("contact.rigid_spreading_load", 0.5, 2.0, "set"),     # rigid only: the dynamic wheel load range (× static)
    ("contact.normal_damping", 0.3, 3.0, "scale"),          # elastic only: 2-20 % of critical (parameter file)
    ("primary.vertical.clearance", 0.9, 1.1, "scale"),
)
#: Y25 assumptions that act in one contact formulation only (the other's value changes nothing).
Y25_FORMULATION_ONLY = {"contact.rigid_spreading_load": "rigid", "contact.normal_damping": "elastic"}


def y25_assumptions(params) -> list[tuple[str, float, float]]:
    """(key, low, high) [the key's unit] of :data:`Y25_ASSUMPTIONS` for a Y25 parameter set
    (``WagonParameters``), without those of the contact formulation it does not use."""
    from railhunt.vehicle.parameters import to_dict

    data = to_dict(params)
    out = []
    for key, lo, hi, how in Y25_ASSUMPTIONS:
        if Y25_FORMULATION_ONLY.get(key, params.contact.formulation) != params.contact.formulation:
            continue
        v0 = data
        for part in key.split("."):
            v0 = v0[part]
        out.append((key, float(v0 * lo if how == "scale" else lo), float(v0 * hi if how == "scale" else hi)))
    return out


def assumptions(model) -> list[tuple[str, float, float, str]]:
    """(key, low, high, unit) of every assumed parameter of the vehicle's description [its unit]."""
    desc = model.description
    if desc.parameter_kind == "y25":
        from railhunt.vehicle.parameters import describe

        units = {k: u for k, _, u, _ in describe(model.params)}
        return [(k, lo, hi, units.get(k, "") or "-") for k, lo, hi in y25_assumptions(model.params)]
    from railhunt.studies.vehicle_kclear import _flat

    out = []
    for key, v in _flat(desc.parameters).items():
        src = str(desc.sources.get(key, "")).strip().lower()
        if src.startswith("assumption") and isinstance(v, (int, float)) and not isinstance(v, bool) and v != 0:
            out.append((key, FACTORS[0] * float(v), FACTORS[1] * float(v), desc.units.get(key, "-")))
    return out


@dataclass
class VehicleSensitivity:
    """The critical speeds of every variant (the baseline first)."""

    vehicle: str
    labels: list
    keys: list
    values: list
    linear_speeds: list
    nonlinear_speeds: list
    status: str = "ok"
    message: str = ""
    wall_s: float = 0.0
    failed: dict = field(default_factory=dict)

    def rows(self):
        header = ["variant", "value", "linear [m/s]", "nonlinear [m/s]"]
        return header, [[lab, "" if not math.isfinite(v) else f"{v:.4g}", _f(a), _f(b)]
                        for lab, v, a, b in zip(self.labels, self.values, self.linear_speeds, self.nonlinear_speeds)]

    def largest(self, n: int = 2):
        """(label, speed [m/s]) of the ``n`` variants that move the nonlinear critical speed most
        (the linear one where the nonlinear was not computed)."""
        col = self.nonlinear_speeds if np.any(np.isfinite(self.nonlinear_speeds[1:])) else self.linear_speeds
        base = col[0]
        if not math.isfinite(base):
            return []
        eff = sorted(((abs(v - base), lab, v) for lab, v in zip(self.labels[1:], col[1:]) if math.isfinite(v)),
                     reverse=True)[:n]
        return [(lab, float(v)) for _, lab, v in eff]

    def to_xarray(self):
        import xarray as xr

        return xr.Dataset({"linear_critical_speed": ("variant", self.linear_speeds, {"units": "m/s"}),
                           "nonlinear_critical_speed": ("variant", self.nonlinear_speeds, {"units": "m/s"}),
                           "value": ("variant", self.values), "key": ("variant", np.array(self.keys, dtype=object))},
                          coords={"variant": list(self.labels)}, attrs={"vehicle": self.vehicle, "status": self.status,
                                                                         "message": self.message})

    def plot(self):
        from railhunt.plots.report_studies import plot_sensitivity

        return plot_sensitivity(self)


def _f(v):
    return "—" if v is None or not math.isfinite(v) else f"{v:.2f}"


def sensitivity_study(model, *, quick: bool = False, dt: float | None = None, progress=None) -> VehicleSensitivity:
    """Linear critical speed (eigenvalues, 25 speeds) of the baseline and of every assumed
    parameter at its low and high value (:func:`assumptions`); unless ``quick``, the nonlinear one
    as well (:func:`~railhunt.studies.vehicle_hunting.nonlinear_critical_speed` from 1.05 × the
    linear one, bisected to 0.5 m/s; ``dt`` [s] fixes its runs' step)."""
    from railhunt.studies import vehicle_hunting as H
    from railhunt.studies.vehicle_kclear import model_with

    t0 = time.perf_counter()
    say = progress or (lambda s: None)
    todo = [("baseline", "", math.nan, None)]
    for key, lo, hi, _ in assumptions(model):
        todo += [(f"{key} low", key, lo, None), (f"{key} high", key, hi, None)]
    res = VehicleSensitivity(model.name, [], [], [], [], [])
    if len(todo) == 1:
        res.status, res.message = "none", "none: the description calls none of its parameters an assumption"
        res.labels = []
        return res
    for label, key, value, _ in todo:
        say(label)
        try:
            m = model if not key else model_with(model, key, value)
            lin = H.linear_stability(m, 10.0, 250.0, n_grid=25)
            vl = float(lin.critical_speed)
            vn = math.nan
            if not quick and math.isfinite(vl):
                vn = float(H.nonlinear_critical_speed(m, 1.05 * vl, 10.0, step=5.0, tol=0.5, dt=dt,
                                                      linear_speed=vl).critical_speed)
        except Exception as exc:        # a variant the schema refuses is reported, not fatal
            reraise_interrupt(exc)
            res.failed[label] = f"{type(exc).__name__}: {exc}"
            vl = vn = math.nan
        res.labels.append(label)
        res.keys.append(key)
        res.values.append(float(value))
        res.linear_speeds.append(vl)
        res.nonlinear_speeds.append(vn)
    n = (len(res.labels) - 1) // 2
    res.status = "ok" if not res.failed else "partial"
    res.message = (f"{res.status}: {n} assumed parameters, each moved down and up (Y25 schema: the ranges of its "
                   f"parameter file; a description: × {FACTORS[0]:g} and × {FACTORS[1]:g}); "
                   + ("linear critical speeds only (quick)" if quick else "linear and nonlinear critical speeds "
                      "(the nonlinear bisected to 0.5 m/s, a relative measure)")
                   + ("; failed: " + "; ".join(f"{k}: {v}" for k, v in res.failed.items()) if res.failed else ""))
    res.wall_s = time.perf_counter() - t0
    return res
