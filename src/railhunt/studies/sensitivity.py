"""How sensitive the critical speeds are to the parameters the seed does not give (*assumption*).

Each assumed parameter is moved down and up by a stated amount; for every variant the linear
critical speed, the hunting onset of a short perturbed sweep and the ramp estimate of the
nonlinear critical speed are computed (the ramp alone, without bisection: a relative measure).
The variants run in parallel on Dask as one sweep over their index.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from railhunt.vehicle.parameters import WagonParameters, from_dict, load_parameters, to_dict

#: (dotted key, low factor or value, high factor or value, how) of the assumptions in the
#: parameter file (model notes); "scale" multiplies, "set" replaces.
ASSUMPTIONS = (
    ("geometry.half_suspension_spacing", 0.9, 1.1, "scale"),
    ("geometry.pivot_height", 0.9, 1.1, "scale"),
    ("geometry.primary_height", 0.9, 1.1, "scale"),
    ("contact.shear_modulus", 0.9, 1.1, "scale"),
    ("contact.poisson_ratio", 0.25, 0.30, "set"),
    ("contact.rigid_spreading_load", 0.5, 2.0, "set"),     # rigid only: the dynamic wheel load range (× static)
    ("contact.normal_damping", 0.3, 3.0, "scale"),          # elastic only: 2-20 % of critical (parameter file)
    ("primary.vertical.clearance", 0.9, 1.1, "scale"),
)


def _get(d: dict, key: str):
    for part in key.split("."):
        d = d[part]
    return d


def variants(params: WagonParameters | None = None, assumptions=ASSUMPTIONS):
    """The parameter sets of the study: the baseline first, then low and high of each assumption."""
    base = params or load_parameters()
    out = [("baseline", "", math.nan, base)]
    data = to_dict(base)
    only = {"contact.rigid_spreading_load": "rigid", "contact.normal_damping": "elastic"}
    for key, lo, hi, how in assumptions:
        if only.get(key, base.contact.formulation) != base.contact.formulation:
            continue            # a parameter of the other contact formulation changes nothing here
        v0 = _get(data, key)
        for label, f in (("low", lo), ("high", hi)):
            v = v0 * f if how == "scale" else f
            out.append((f"{key} {label}", key, float(v), base.replace(**{key: v})))
    return out


def sensitivity_task(index, *, variants_json: str, quick: bool):
    """One variant: linear critical speed, sweep onset, ramp estimate (an xarray.Dataset)."""
    import xarray as xr

    from railhunt.studies.hunting import limit_cycles, linear_stability, ramp_collapse_speed
    from railhunt.studies.simulate import simulate
    from railhunt.vehicle.wagon import WagonModel

    p = from_dict(json.loads(variants_json)[int(index)], source="sensitivity variant")
    model = WagonModel(p)
    lin = linear_stability(p, n_grid=12 if quick else 20, model=model)
    onset = math.nan
    if not quick:       # the onset needs a sweep of its own; the quick study keeps to linear and ramp
        sw = limit_cycles(np.arange(12.0, 30.0 + 1e-9, 1.0), p, duration=20.0, scheduler="serial")
        onset = sw.onset_speed()
    rate = 0.05 if quick else 0.02
    v0, v1, settle = 30.0, 10.0, 10.0
    ramp = simulate(model=model, speed=[(0.0, v0), (settle, v0), (settle + (v0 - v1) / rate, v1)],
                    duration=settle + (v0 - v1) / rate, method="rk4_split", chunk=5.0)
    v_ramp, _ = ramp_collapse_speed(ramp, settle)
    return xr.Dataset({"linear_critical_speed": ((), float(lin.critical_speed)),
                       "onset_speed": ((), onset),
                       "ramp_collapse_speed": ((), v_ramp)})


@dataclass
class SensitivityResult:
    """Critical speeds of every variant."""

    labels: list
    keys: list
    values: list
    dataset: object
    status: str = "ok"
    message: str = ""

    def rows(self):
        """(label, value, linear, onset, ramp collapse) per variant [m/s]."""
        ds = self.dataset
        out = []
        for k, label in enumerate(self.labels):
            out.append((label, self.values[k], float(ds["linear_critical_speed"].values[k]),
                        float(ds["onset_speed"].values[k]), float(ds["ramp_collapse_speed"].values[k])))
        return out

    def to_xarray(self):
        ds = self.dataset.copy()
        ds["label"] = ("variant", list(self.labels))
        return ds

    def plot(self):
        from railhunt.plots import hunting as plots_hunting

        return plots_hunting.plot_sensitivity(self)


def sensitivity_study(params: WagonParameters | None = None, *, quick: bool = False, scheduler=None,
                      out_dir=None, progress=None, assumptions=ASSUMPTIONS) -> SensitivityResult:
    """Run every variant (in parallel) and collect the critical speeds."""
    import tempfile

    from railhunt.dynamics.sweep import run_sweep

    vs = variants(params, assumptions)
    vjson = json.dumps([to_dict(v[3]) for v in vs], sort_keys=True)
    with tempfile.TemporaryDirectory(prefix="railhunt-sens-") as tmp:
        sw = run_sweep(sensitivity_task, list(range(len(vs))), out_dir=out_dir or tmp, scheduler=scheduler,
                       progress=progress, dim="variant", variants_json=vjson, quick=quick)
        ds = sw.dataset.load()
    res = SensitivityResult([v[0] for v in vs], [v[1] for v in vs], [v[2] for v in vs], ds,
                            status="ok" if not sw.failed else "partial")
    res.message = f"{res.status}: {len(vs)} variants"
    return res
