"""The impact stiffness of the clearance stops (seed §4.4: K_clear from 1e7 to 1e9 N/m) on any
vehicle whose description has stops: per value, the linear and the nonlinear critical speed
(:mod:`railhunt.studies.vehicle_hunting`), the oscillation of a run at a chosen speed, and the
step the automatic step rule chose for it (a stiffer stop asks for a smaller one).

A stop is an element of kind ``kolsch`` or ``clearance`` with a finite clearance, or a
``side_bearer`` (its travel); the stiffness varied is the description's parameter that the stop's
``impact_stiffness`` names (e.g. the Y25's ``primary.impact_stiffness``).
"""
from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field

import numpy as np

from railhunt.text import speed_g

#: Element kinds that have clearance stops → their clearance parameters.
STOP_KINDS = {"kolsch": ("clearance_low", "clearance_high"), "clearance": ("low", "high"), "side_bearer": ("travel",)}
#: The values studied, as factors of the description's value (the Y25's 1e7 N/m: the seed's 1e7, 5e7,
#: 1e8 and 1e9 N/m).
FACTORS = (1.0, 5.0, 10.0, 100.0)


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def impact_stiffness_keys(model) -> list[str]:
    """The parameters of the description that set the impact stiffness of a clearance stop the
    vehicle has (in the order the description names them; empty without stops)."""
    from railhunt.errors import read_toml

    desc = model.description
    kinds = set()
    for e in desc.elements:
        lim = STOP_KINDS.get(e.kind)
        if lim and any(np.any(np.isfinite(np.atleast_1d(np.asarray(e.params.get(k, math.inf), dtype=float))))
                       for k in lim):
            kinds.add(e.kind)
    flat = _flat(desc.parameters)
    keys = []
    for raw in read_toml(desc.source).get("element", []):
        expr = raw.get("impact_stiffness")
        if raw.get("kind") in kinds and isinstance(expr, str) and expr.strip() in flat and expr.strip() not in keys:
            keys.append(expr.strip())
    return keys


def model_with(model, key: str, value: float):
    """``model`` assembled again with the parameter ``key`` at ``value`` (its unit): the Y25 schema's
    dotted key, or a name of a description's ``[parameters]``
    (as :mod:`railhunt.studies.model_parameter` builds them)."""
    desc = model.description
    if desc.parameter_kind == "y25":
        from railhunt.vehicle.wagon import WagonModel

        return WagonModel(model.params.replace(_source=f"{key} = {value:g}", **{key: float(value)}),
                          vehicle=desc.source, formulation=model.formulation, normal_iterations=model.normal_iterations)
    from railhunt.vehicle.description import load_description
    from railhunt.vehicle.model import VehicleModel

    values = copy.deepcopy(desc.parameters)
    node = values
    parts = key.split(".")
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = float(value)
    return VehicleModel(load_description(desc.source, parameters=values), creep=model.creep, friction=model.friction)


@dataclass
class ImpactStiffnessStudy:
    """Critical speeds and a run per value of an impact stiffness."""

    vehicle: str
    key: str
    unit: str
    speed: float                    # the run's speed [m/s]
    values: list
    linear_speeds: list
    critical_speeds: list
    uncertainties: list
    amplitudes: list                # largest half peak-to-peak of any body over the last 5 s on the large cycle [m]
    steps: list                     # the run's step [s]
    statuses: list
    status: str = "ok"
    message: str = ""
    wall_s: float = 0.0
    notes: list = field(default_factory=list)

    def rows(self):
        header = [f"{self.key} [{self.unit}]", "linear [m/s]", "nonlinear [m/s]",
                  f"oscillation on the large cycle at {self.speed:g} m/s [mm]",
                  "step [ms]", "status"]
        rows = [[f"{k:.3g}", _f(lin, 2), f"{_f(v, 2)} ± {_f(u, 2)}", _f(1e3 * a, 2), _f(1e3 * h, 4), st]
                for k, lin, v, u, a, h, st in zip(self.values, self.linear_speeds, self.critical_speeds,
                                                  self.uncertainties, self.amplitudes, self.steps, self.statuses)]
        return header, rows

    def summary(self) -> dict:
        return {"key": self.key, "unit": self.unit, "values": list(self.values),
                "nonlinear_critical_speed_m_s": list(self.critical_speeds),
                "uncertainty_m_s": list(self.uncertainties), "linear_critical_speed_m_s": list(self.linear_speeds),
                "oscillation_m": list(self.amplitudes), "run_speed_m_s": self.speed, "step_s": list(self.steps),
                "status": self.status, "message": self.message}

    def to_xarray(self):
        import xarray as xr

        return xr.Dataset({"linear_critical_speed": ("value", self.linear_speeds, {"units": "m/s"}),
                           "nonlinear_critical_speed": ("value", self.critical_speeds, {"units": "m/s"}),
                           "uncertainty": ("value", self.uncertainties, {"units": "m/s"}),
                           "oscillation": ("value", self.amplitudes, {"units": "m"}),
                           "step": ("value", self.steps, {"units": "s"})},
                          coords={"value": ("value", self.values, {"units": self.unit, "long_name": self.key})},
                          attrs={"vehicle": self.vehicle, "run_speed_m_s": self.speed, "status": self.status,
                                 "message": self.message})

    def plot(self):
        from railhunt.plots.report_studies import plot_impact_stiffness

        return plot_impact_stiffness(self)


def _f(v, digits):
    return "—" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def _one_value(model, key: str, k: float, *, nominal: bool, speed: float, quick: bool, tol, dt, duration: float,
               say) -> tuple:
    """One row of :func:`impact_stiffness_study`: the linear and nonlinear critical speeds, the
    amplitude on the large cycle at ``speed`` and its step, with ``key`` at ``k``."""
    from railhunt.studies import vehicle_hunting as H

    say(f"{key} = {k:.3g}")
    m = model if nominal else model_with(model, key, k)
    lin = H.linear_stability(m, 10.0, 250.0, n_grid=25 if quick else 49)
    v0 = 1.05 * lin.critical_speed if np.isfinite(lin.critical_speed) else 250.0
    nl = H.nonlinear_critical_speed(m, v0, 10.0, step=5.0, tol=tol if tol is not None else (1.0 if quick else 0.25),
                                    dt=dt, linear_speed=lin.critical_speed)
    on = H.run(m, float(v0), duration, dt=dt)
    r = H.run(m, float(speed), duration, x0=on.states[-1] if on.status == "ok" else None, dt=dt)
    tail = r.t >= r.t[-1] - 5.0
    lat = [j for j, (n, u, _) in enumerate(m.state_table()) if n.endswith("_y") and u == "m"]
    amp = float(np.max(0.5 * np.ptp(r.states[tail][:, lat], axis=0))) if r.status == "ok" else math.nan
    status = nl.status if r.status == "ok" else f"{nl.status}; run {r.status}"
    return (float(k), float(lin.critical_speed), float(nl.critical_speed), float(nl.uncertainty), amp, float(r.dt),
            status, nl.message)


def impact_stiffness_study(model, key: str, *, speed: float, factors=FACTORS, quick: bool = False,
                           tol: float | None = None, dt: float | None = None, duration: float = 20.0,
                           progress=None, threads: int | None = None) -> ImpactStiffnessStudy:
    """Vary the parameter ``key`` (:func:`impact_stiffness_keys`) by ``factors`` of its value; per
    value the linear critical speed (eigenvalues, 25 or 49 speeds), the nonlinear one
    (:func:`~railhunt.studies.vehicle_hunting.nonlinear_critical_speed` from 1.05 × the linear one,
    each end bisected to ``tol`` [m/s], default 1 with ``quick``, else 0.25) and the oscillation on
    the large cycle at ``speed`` [m/s]: a run of ``duration`` [s] from the state a run from 5 mm
    settled in at 1.05 × the linear critical speed (``dt`` [s] fixes every run's step).

    The values are independent: they run on ``threads`` threads (default
    :func:`railhunt.solver.threads.default_threads`), each on a model of its own (the nominal on a
    :meth:`~railhunt.vehicle.model.VehicleModel.thread_copy`), with the same results as one after
    the other."""
    from railhunt.solver.threads import copy_for_thread, default_threads, run_threads

    t0 = time.perf_counter()
    say = progress or (lambda s: None)
    flat = _flat(model.description.parameters)
    if model.description.parameter_kind == "y25":
        from railhunt.vehicle.parameters import describe

        rows = {k: (v, u) for k, v, u, _ in describe(model.params)}
        base, unit = float(rows[key][0]), rows[key][1] or "-"
    else:
        base, unit = float(flat[key]), model.description.units.get(key, "-")
    out = ImpactStiffnessStudy(model.name, key, unit, float(speed), [], [], [], [], [], [], [])
    n = default_threads(threads)

    def piece(f):
        # the nominal value runs on the model itself, on a copy of its own beside other threads (made
        # here, in the calling thread); every other value on a model assembled for it
        m = copy_for_thread(model, n) if f == 1.0 else model
        return lambda: _one_value(m, key, base * f, nominal=f == 1.0, speed=speed, quick=quick, tol=tol, dt=dt,
                                  duration=duration, say=say)

    for k, v_lin, v_nl, unc, amp, step, status, message in run_threads([piece(f) for f in factors], n):
        out.values.append(k)
        out.linear_speeds.append(v_lin)
        out.critical_speeds.append(v_nl)
        out.uncertainties.append(unc)
        out.amplitudes.append(amp)
        out.steps.append(step)
        out.statuses.append(status)
        if not math.isfinite(v_nl):
            # named, so that the range of the others is not read as covering every value
            out.notes.append(f"{key} {k:g} {unit}: no nonlinear critical speed ({message.split('; ')[0]})")
    v = np.array(out.critical_speeds)
    spread = float(np.nanmax(v) - np.nanmin(v)) if np.any(np.isfinite(v)) else math.nan
    out.status = "ok" if all(s == "ok" for s in out.statuses) else "warning"
    out.message = (f"{out.status}: {key} from {out.values[0]:.3g} to {out.values[-1]:.3g} {unit}: nonlinear critical "
                   f"speed {_f(np.nanmin(v), 2)}–{_f(np.nanmax(v), 2)} m/s (spread {_f(spread, 2)} m/s, bisected to "
                   f"{tol if tol is not None else (1.0 if quick else 0.25):g} m/s); oscillation on the large cycle at "
                   f"{speed_g(speed)} "
                   f"{_f(1e3 * np.nanmin(out.amplitudes), 2)}–{_f(1e3 * np.nanmax(out.amplitudes), 2)} mm")
    out.message += "".join(f"; {n}" for n in out.notes)
    out.wall_s = time.perf_counter() - t0
    return out
