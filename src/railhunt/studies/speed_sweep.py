"""Limit cycles against speed for any vehicle (seed §4, Fig. 11): ``railhunt sweep``.

Every speed is one run of :func:`railhunt.studies.simulate.simulate_vehicle` from the perturbed
static equilibrium (the automatic step, sized and checked, unless a step is given), reduced to what
a sweep needs (:func:`run_summary_task`). The runs go through :func:`railhunt.dynamics.sweep.run_sweep`:
in parallel on Dask (a local cluster, a scheduler's workers, or serially), each saved as it
finishes, the saved ones reused when the same sweep is run again (after a Ctrl-C, say).

A worker rebuilds the vehicle from its recipe (:func:`model_recipe`: the description file and
its parameter values, or the Y25's parameter set) once per process, and checks that it is the
vehicle the sweep was given (:meth:`railhunt.vehicle.model.VehicleModel.digest`).

The bodies are the vehicle's own (wheelsets, bogie frames, carbodies by their roles in
:mod:`railhunt.studies.outputs`), the frequency and the bifurcation maxima are those of the
vehicle's rearmost frame (the Y25's bogie 2).
"""
from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railhunt.errors import RailhuntInputError, positive_values
from railhunt.studies.hunting_threshold import HUNTING_THRESHOLD
from railhunt.run_status import reached_end
from railhunt.text import speed_text

#: Local maxima kept per run for bifurcation diagrams.
N_MAXIMA = 40
#: Version of what :func:`run_summary_task` returns: part of the sweep's fingerprint, so that
#: runs saved by another version are recomputed, not combined with new ones.
SUMMARY_VERSION = 2
#: Averaging window of the amplitudes [s] (seed Fig. 11: the last 5 s of 25 s runs).
WINDOW = 5.0
#: Running-safety maxima of a sweep run (``SimulationResult.safety`` keys → variable, unit, meaning).
SWEEP_SAFETY = {
    "y_over_q_2m_max": ("y_over_q_2m_max", "1", "largest Y/Q (2 m mean) of any wheel"),
    "track_shifting_force_2m_max_N": ("track_shifting_force_2m_max", "N", "largest |ΣY| (2 m mean) of any axle"),
    "bogie_lateral_acceleration_max_m_s2": ("bogie_acceleration_max", "m/s2", "largest bogie-frame lateral acceleration"),
    "carbody_lateral_acceleration_max_m_s2": ("carbody_acceleration_max", "m/s2", "largest carbody lateral acceleration"),
    "nadal_limit": ("nadal_limit", "1", "Nadal's limit of Y/Q"),
    "prudhomme_limit_N": ("prudhomme_limit", "N", "Prud'homme's limit of ΣY_2m"),
}


# --- the vehicle in a worker ----------------------------------------------------------------------
def model_recipe(model) -> str:
    """How to build ``model`` again in another process, as JSON: its description file with its
    parameter values (for a description on the Y25's schema, the Y25 parameter set)."""
    from railhunt.vehicle.wagon import WagonModel

    desc = model.description
    src = Path(str(desc.source))
    path = str(src.resolve()) if src.is_file() else str(desc.source)
    recipe = {"vehicle": path, "creep": bool(model.creep), "friction": bool(model.friction)}
    if isinstance(model, WagonModel):
        from railhunt.vehicle.parameters import to_dict

        recipe.update(schema="y25", params=to_dict(model.params), normal_iterations=int(model.normal_iterations))
    else:
        recipe.update(schema="described", parameters=desc.parameters)
    return json.dumps(recipe, sort_keys=True, default=str)


@functools.lru_cache(maxsize=4)
def model_from_recipe(recipe: str):
    """The vehicle of a :func:`model_recipe` (cached per process, for sweep workers)."""
    r = json.loads(recipe)
    if r["schema"] == "y25":
        from railhunt.vehicle.parameters import from_dict
        from railhunt.vehicle.wagon import WagonModel

        return WagonModel(from_dict(r["params"], source="sweep parameters"), creep=r["creep"], friction=r["friction"],
                          normal_iterations=r["normal_iterations"], vehicle=r["vehicle"])
    from railhunt.vehicle.model import VehicleModel

    return VehicleModel(r["vehicle"], parameters=r["parameters"], creep=r["creep"], friction=r["friction"])


def run_summary_task(speed, *, recipe: str, digest: str, duration: float = 25.0, perturb_y: float = 0.005,
                     dt=None, last: float = WINDOW, summary_version: int = SUMMARY_VERSION):
    """One constant-speed run reduced to what a sweep needs, as an :class:`xarray.Dataset`.

    Variables over ``body`` (the vehicle's bodies with a lateral position, wheelsets first; the
    coordinate ``role`` says "wheelset", "frame" or "carbody"): ``amplitude`` [m] = max |y| over the
    last ``last`` seconds, ``oscillation`` [m] = half the peak-to-peak motion there, ``offset`` [m] =
    its centre ½(max + min) (where dry friction holds a body). ``frequency_hz``: the dominant
    frequency of the rearmost frame (NaN unless a wheelset oscillates by more than
    :data:`HUNTING_THRESHOLD`); ``maxima`` (k) [m]: local maxima of that body's lateral motion; the
    running-safety maxima (:data:`SWEEP_SAFETY`); ``end_state``; ``status``, ``message``; ``dt`` [s],
    ``dt_shown`` and ``dt_note``: the step and whether its accuracy was shown. NaN amplitudes for a
    run that stopped.
    """
    import xarray as xr

    from railhunt.dynamics.bifurcation import local_maxima
    from railhunt.studies.simulate import simulate_vehicle

    model = model_from_recipe(recipe)
    if model.digest() != digest:
        raise RuntimeError("the sweep's worker built another vehicle than the sweep's from its recipe")
    r = simulate_vehicle(model, float(speed), duration, perturb_y=perturb_y, dt=dt)
    lay = r.layout
    bodies = list(r.bodies)
    roles = ["wheelset" if b in lay.wheelsets else "frame" if b in lay.frames else "carbody" for b in bodies]
    good = r.success and r.t.size > 1
    nan = {b: math.nan for b in bodies}
    amp = r.amplitudes(last) if good else nan
    osc = r.oscillation_amplitudes(last) if good else nan
    off = r.offsets(last) if good else nan
    sf = r.safety(last) if good else {}
    body_f = lay.frequency_body
    f = r.dominant_frequency(body_f, last=last) if r.oscillates(last) else None
    maxima = np.full(N_MAXIMA, np.nan)
    if good:
        w = r.window(last)
        _, y_m = local_maxima(r.t[w], r.lateral(body_f)[w])
        y_m = np.asarray(y_m)[:N_MAXIMA]
        maxima[:y_m.size] = y_m
    dominant = max(bodies, key=lambda b: (osc[b] if np.isfinite(osc[b]) else -1.0))
    step = r.step
    window = f"the last {last:g} s"
    ds = xr.Dataset(
        {"amplitude": ("body", [amp[b] for b in bodies], {"units": "m", "long_name": f"max |y| over {window}"}),
         "oscillation": ("body", [osc[b] for b in bodies],
                         {"units": "m", "long_name": f"half the peak-to-peak lateral motion over {window}"}),
         "offset": ("body", [off[b] for b in bodies],
                    {"units": "m", "long_name": f"centre of the lateral motion over {window}, (max + min)/2"}),
         "frequency_hz": ((), np.nan if f is None else f,
                          {"units": "Hz", "long_name": f"dominant frequency of {body_f} lateral (NaN: no oscillation)"}),
         **{var: ((), float(sf.get(key, math.nan)), {"units": unit, "long_name": f"{doc}, {window}"})
            for key, (var, unit, doc) in SWEEP_SAFETY.items()},
         "maxima": ("k", maxima, {"units": "m", "long_name": f"local maxima of {body_f} lateral"}),
         "end_state": ("state", r.states[-1], {"long_name": "state at the end of the run"}),
         "dt": ((), np.nan if step is None else float(step.dt), {"units": "s", "long_name": "time step of the run"}),
         "dt_shown": ((), int(getattr(r, "step_shown", False)),
                      {"units": "1", "long_name": "1: an automatic step whose check showed its accuracy"}),
         "dt_note": ((), "" if step is None else "; ".join([step.note()] + (
             [r.options["end_check"]] if "end_check" in r.options else []))),
         "status": ((), r.status), "message": ((), r.message),
         # per run, so data, not attributes (a sweep keeps only the attributes every run agrees on)
         "dominant_body": ((), dominant, {"long_name": "body of the largest oscillation"}),
         "realtime_factor": ((), float(r.realtime_factor), {"units": "1", "long_name": "simulated s per wall s"})},
        coords={"body": bodies, "role": ("body", roles), "state": [s[0] for s in lay.states]},
        attrs={"status": r.status, "message": r.message, "frequency_body": body_f, "vehicle": lay.vehicle,
               "speed_m_s": float(speed)})
    return ds


# --- the result -------------------------------------------------------------------------------------
@dataclass
class LimitCycleResult:
    """Limit-cycle amplitudes of every body against speed (seed §4, Fig. 11), for any vehicle.

    Attributes
    ----------
    dataset : xarray.Dataset
        ``amplitude``, ``oscillation``, ``offset`` (speed, body) [m], ``frequency_hz`` (speed),
        ``maxima`` (speed, k) [m], the safety maxima, ``dt`` (speed) [s], ``status`` (speed), ...
        (:func:`run_summary_task`).
    status, message : str
        "ok", or "partial" when a run raised (a run that stops is a result, not a failure).
    recomputed : list
        Speeds computed by this call.
    loaded : list
        Speeds whose saved runs were loaded (a failed run is in neither list).
    """

    dataset: object
    status: str = "ok"
    message: str = ""
    recomputed: list = field(default_factory=list)
    vehicle: str = ""
    loaded: list = field(default_factory=list)

    @property
    def speeds(self) -> np.ndarray:
        return self.dataset["speed"].values

    @property
    def bodies(self) -> list[str]:
        """The bodies, wheelsets first."""
        return [str(b) for b in self.dataset["body"].values]

    def _role(self, role: str) -> list[str]:
        return [str(b) for b, r in zip(self.dataset["body"].values, self.dataset["role"].values) if str(r) == role]

    @property
    def wheelsets(self) -> list[str]:
        return self._role("wheelset")

    def amplitude(self, body: str) -> np.ndarray:
        return self.dataset["amplitude"].sel(body=body).values

    def oscillation(self, body: str) -> np.ndarray:
        """Half the peak-to-peak lateral motion of a body over the last seconds, per speed [m]."""
        return self.dataset["oscillation"].sel(body=body).values

    def offset(self, body: str) -> np.ndarray:
        """Centre of a body's lateral motion, ½(max + min), per speed [m]."""
        return self.dataset["offset"].sel(body=body).values

    def frequencies(self) -> np.ndarray:
        """Dominant frequency per speed [Hz], NaN where the vehicle does not hunt (:meth:`hunting_mask`)."""
        f = np.asarray(self.dataset["frequency_hz"].values, dtype=float)
        return np.where(self.hunting_mask(), f, np.nan)

    def safety_column(self, name: str) -> np.ndarray:
        """A running-safety maximum per speed (a variable of :data:`SWEEP_SAFETY`)."""
        if name in self.dataset:
            return np.asarray(self.dataset[name].values, dtype=float)
        return np.full(self.speeds.size, np.nan)

    def wheelset_oscillation(self) -> np.ndarray:
        """Largest wheelset oscillation amplitude at each speed [m] (NaN where the run stopped)."""
        osc = np.vstack([self.oscillation(w) for w in self.wheelsets])
        out = np.full(osc.shape[1], np.nan)
        some = np.any(np.isfinite(osc), axis=0)
        out[some] = np.nanmax(osc[:, some], axis=0)
        return out

    def hunting_mask(self, threshold: float = HUNTING_THRESHOLD) -> np.ndarray:
        """Speeds of the hunting range: the contiguous run of speeds, from the largest wheelset
        oscillation up, at which it exceeds ``threshold`` [m] (and every hunting speed above). A very
        slow run can still be decaying after the sweep's duration: it is not hunting."""
        w = self.wheelset_oscillation()
        mask = np.zeros(w.size, dtype=bool)
        ok = np.isfinite(w)
        if not np.any(ok & (w > threshold)):
            return mask
        k = int(np.nanargmax(np.where(ok, w, -np.inf)))
        lo = k
        while lo > 0 and np.isfinite(w[lo - 1]) and w[lo - 1] > threshold:
            lo -= 1
        mask[lo:] = ok[lo:] & (w[lo:] > threshold)
        return mask

    def onset_speed(self, threshold: float = HUNTING_THRESHOLD) -> float:
        """Lowest speed of the hunting range [m/s] (:meth:`hunting_mask`)."""
        idx = np.nonzero(self.hunting_mask(threshold))[0]
        return float(self.speeds[idx[0]]) if idx.size else math.nan

    def dominant_bodies(self) -> list[str]:
        """The body with the largest oscillation at each speed ("stationary" outside the hunting range)."""
        out = []
        hunting = self.hunting_mask()
        osc = np.asarray(self.dataset["oscillation"].transpose("speed", "body").values, dtype=float)
        for k in range(self.speeds.size):
            row = np.where(np.isfinite(osc[k]), osc[k], -1.0)
            out.append(self.bodies[int(np.argmax(row))] if hunting[k] else "stationary")
        return out

    def stopped(self) -> dict[float, str]:
        """Speed [m/s] → message of every run that stopped (derailed, unloaded a wheel, diverged)."""
        st, msg = self.dataset["status"].values, self.dataset["message"].values
        return {float(v): str(m) for v, s, m in zip(self.speeds, st, msg) if not reached_end(s)}

    def steps_not_shown(self) -> dict[float, str]:
        """Speed [m/s] → the step's note, for the runs whose automatic step's accuracy its check did not show."""
        out = {}
        for v, shown, note in zip(self.speeds, self.dataset["dt_shown"].values, self.dataset["dt_note"].values):
            if not int(shown) and "automatic" in str(note):
                out[float(v)] = str(note)
        return out

    def hunting_kind(self) -> list[str]:
        """Per speed: "primary" (a bogie frame carries the largest amplitude: seed §4.2), "secondary"
        (a wheelset does), "carbody", "stationary" or "diverged" (the run stopped)."""
        role = dict(zip(self.bodies, (str(r) for r in self.dataset["role"].values)))
        words = {"frame": "primary", "wheelset": "secondary", "carbody": "carbody"}
        st = self.dataset["status"].values
        return ["diverged" if not reached_end(st[k]) else b if b == "stationary" else words[role[b]]
                for k, b in enumerate(self.dominant_bodies())]

    def to_xarray(self):
        ds = self.dataset.copy()
        ds["speed"].attrs["units"] = "m/s"
        ds["hunting_kind"] = ("speed", self.hunting_kind())
        ds.attrs.update(vehicle=self.vehicle, status=self.status, message=self.message)
        return ds

    def plot(self, **kwargs):
        from railhunt.plots import hunting as plots_hunting

        return plots_hunting.plot_limit_cycles(self, bodies=kwargs.pop("bodies", None) or self.bodies, **kwargs)


def limit_cycles(model, speeds, *, duration: float = 25.0, perturb_y: float = 0.005, dt: float | None = None,
                 out_dir=None, scheduler=None, n_workers=None, progress=None) -> LimitCycleResult:
    """Perturbed constant-speed runs of ``model`` over ``speeds``, in parallel on Dask.

    Parameters
    ----------
    model : VehicleModel
        Any assembled vehicle (the Y25's :class:`~railhunt.vehicle.wagon.WagonModel` included).
    speeds : sequence of float
        Speeds [m/s] (seed: 1 … 57 by 1).
    duration : float
        Simulated time per run [s] (seed: 25); amplitudes over the last :data:`WINDOW` s.
    perturb_y : float
        Initial lateral displacement of every wheelset [m], inside its contact table.
    dt : float, optional
        Fixed step of every run [s] (default: each run's automatic step, sized and checked).
    out_dir : path, optional
        Where each run's result is saved as it finishes; a rerun of the same sweep loads them.
        Default: a temporary directory (nothing resumes).
    scheduler : str or distributed.Client, optional
        None starts a local cluster over all cores (``n_workers``), ``"serial"`` runs here.
    progress : callable, optional
        ``progress(done, total)``.
    """
    import tempfile

    from railhunt.dynamics.sweep import run_sweep

    speeds = positive_values("speeds", speeds, "m/s")
    lim = min(model.derailment_limit(i) for i in range(model.n_wheelsets))
    if not (math.isfinite(perturb_y) and abs(perturb_y) < lim):
        raise RailhuntInputError(f"the perturbation must be smaller than {1e3 * lim:g} mm in size (the contact table's "
                                 f"half range), got {1e3 * perturb_y:g} mm")
    if dt is None:
        # a vehicle too stiff for the automatic step is refused here, in one line, rather than by
        # every worker's run (RK4's limit is lowest at the ends of the range: creep damping ∝ 1/V)
        from railhunt.studies.vehicle_hunting import auto_step

        for v in sorted({min(speeds), max(speeds)}):
            auto_step(model, v)
    kw = dict(recipe=model_recipe(model), digest=model.digest(), duration=float(duration),
              perturb_y=float(perturb_y), last=WINDOW, summary_version=SUMMARY_VERSION)
    if dt is not None:
        kw["dt"] = float(dt)
    with tempfile.TemporaryDirectory(prefix="railhunt-sweep-") as tmp:
        sw = run_sweep(run_summary_task, speeds, out_dir=out_dir or tmp, scheduler=scheduler,
                       n_workers=n_workers, progress=progress, dim="speed", **kw)
        ds = sw.dataset.load()
    status = "ok" if not sw.failed else "partial"
    res = LimitCycleResult(ds, status=status, recomputed=list(sw.recomputed), vehicle=model.name,
                           loaded=list(sw.loaded))
    if "body" not in ds.coords:           # no run gave a result: nothing to tabulate, say why
        first = next(iter(sw.failed.items()), (math.nan, "no result"))
        res.status = "failed"
        res.message = (f"failed: {model.name}, none of the {len(speeds)} runs gave a result; "
                       f"the first, at {first[0]:g} m/s: {first[1]}")
        return res
    onset = res.onset_speed()
    res.message = (f"{status}: {model.name}, {len(speeds)} speeds; hunting from {speed_text(onset)}"
                   if math.isfinite(onset) else f"{status}: {model.name}, {len(speeds)} speeds; no hunting found")
    if duration < 2 * WINDOW:
        res.message += (f"; runs of {duration:g} s: the amplitudes over their last {min(duration, WINDOW):g} s "
                        "include the start's transient")
    stopped = res.stopped()
    if stopped:
        res.message += f"; {len(stopped)} run{'s' if len(stopped) > 1 else ''} stopped (from {min(stopped):g} m/s)"
    if sw.failed:
        res.message += f"; {len(sw.failed)} failed: " + "; ".join(f"{v:g} m/s: {e}" for v, e in sw.failed.items())
    return res
