"""The EN 14363 running-stability and running-safety assessment of any vehicle over an irregular track.

At each speed the vehicle runs from its static equilibrium over a lead-in of perfect track and then
the irregular section (:class:`railhunt.track.irregularities.Irregularities`, applied to each rail
at each wheelset's own distance along the track). Over the part of the run where every wheelset of
a bogie is on the irregular section, each bogie is assessed (:mod:`railhunt.standards.en14363`):

* ``sum_y_rms`` — the sliding rms over 100 m of ΣY of each of its wheelsets, band-passed f0 ± 2 Hz,
  against (10 + 2Q0/3)/2 kN;
* ``bogie_acc_rms`` — the sliding rms over 100 m of the bogie frame's lateral acceleration at its
  centre of mass, band-passed f0 ± 2 Hz, against (12 − M_b/5)/2 m/s² (M_b: frame and wheelsets);
  a vehicle without bogie frames has no such value (NaN, said in the notes);
* ``y_over_q_2m`` — the largest 2 m mean of Y/Q of its wheels against 0.8 (1.2 in curves below 250 m);
* ``sum_y_2m`` — the largest 2 m mean of |ΣY| of its wheelsets against α(10 + 2Q0/3) kN;
* ``delta_q`` — the largest wheel unloading (Q0 − Q)/Q0 of its wheels against 0.6.

f0, the frequency of the band-pass, is the largest peak of the bogie's own ΣY (or frame
acceleration) spectrum in 0.5–15 Hz, unless given. Doubt: on a stable vehicle that peak is the
track's excitation at the speed, not a hunting frequency; EN 14363 takes f0 from the instability.

The speeds run as one sweep on Dask (:func:`railhunt.dynamics.sweep.run_sweep`), each saved as it
ends, so an interrupted assessment resumes.
"""
from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railhunt.errors import RailhuntInputError
from railhunt.standards import en14363 as E
from railhunt.run_status import reached_end

__all__ = ["CRITERIA", "TrackSpec", "AssessmentResult", "assess", "assess_speed_task", "assess_run", "bogie_units",
           "track_run"]

#: The assessed quantities, in table order: label, unit of the outputs, scale from SI.
CRITERIA = {
    "sum_y_rms": {"label": "ΣY rms (stability)", "unit": "kN", "scale": 1e-3, "si": "N"},
    "bogie_acc_rms": {"label": "bogie-frame lateral acceleration rms (stability)", "unit": "m/s²", "scale": 1.0,
                      "si": "m/s2"},
    "y_over_q_2m": {"label": "(Y/Q) 2 m (derailment)", "unit": "-", "scale": 1.0, "si": "-"},
    "sum_y_2m": {"label": "|ΣY| 2 m (track shifting)", "unit": "kN", "scale": 1e-3, "si": "N"},
    "delta_q": {"label": "ΔQ/Q0 (wheel unloading)", "unit": "-", "scale": 1.0, "si": "-"},
}
#: Perfect track ahead of the irregular section [m]: the vehicle settles from its equilibrium first.
LEAD_IN = 50.0
#: Output interval of the runs [s] (200 Hz: above twice the 20 Hz low-pass of the safety quantities).
OUTPUT_INTERVAL = 5e-3


@dataclass(frozen=True)
class TrackSpec:
    """Where the irregular track comes from: a spectrum (``psd``, ``seed``, ``length`` [m], ``step``
    [m]) or a file (``file``); and the curve it lies in (``curve_radius`` [m], inf straight; ``cant``
    [rad]). Small and picklable, so that every worker builds the same track."""

    psd: str | None = "erri-low"
    seed: int = 0
    length: float = 1000.0
    step: float = 0.25
    file: str | None = None
    curve_radius: float = math.inf
    cant: float = 0.0

    def irregularities(self):
        from railhunt.track.irregularities import generate_irregularities, read_irregularities

        if self.file is not None:
            return read_irregularities(self.file)
        return generate_irregularities(self.psd, length=self.length, step=self.step, seed=self.seed)

    @property
    def label(self) -> str:
        where = "straight track" if not math.isfinite(self.curve_radius) else \
            f"curve R = {self.curve_radius:g} m, cant {1e3 * self.cant:.4g} mrad"
        what = Path(self.file).name if self.file is not None else f"{self.psd}, seed {self.seed}, {self.length:g} m"
        return f"{what}, {where}"


def bogie_units(model) -> list[dict]:
    """The assessed units of a vehicle: each bogie (frame, its wheelsets, M_b = frame + wheelset
    masses [kg]); without frames each wheelset alone (no frame, M_b NaN)."""
    from railhunt.studies.outputs import from_model

    desc = model.description
    lay = from_model(model)
    ws_index = {w.name: i for i, w in enumerate(desc.wheelsets)}
    masses = {b.name: b.mass for b in desc.bodies + desc.wheelsets}
    units = []
    for frame in lay.frames:
        wss = list(lay.frame_wheelsets.get(frame, ()))
        if wss:
            units.append({"name": frame, "frame": frame, "wheelsets": [ws_index[w] for w in wss],
                          "mass": masses[frame] + sum(masses[w] for w in wss)})
    if not units:
        units = [{"name": w.name, "frame": None, "wheelsets": [i], "mass": math.nan}
                 for i, w in enumerate(desc.wheelsets)]
    return units


def section_rails(irr, s_first: float, n: int, taper: float = 0.0) -> dict:
    """The rails' displacements of ``irr`` on the grid s_first + k·irr.step (k < n) [m]: the section from
    s = 0 to its length, zero elsewhere, faded in over its first and out over its last ``taper``
    metres by raised cosines (a section starts and ends at a few mm: without the fades, the rails
    would step there, and a step under one wheelset shakes the vehicle over the others)."""
    s = s_first + irr.step * np.arange(n)
    rails = irr.rails()
    out = {}
    local = irr.distance - irr.distance[0]
    fade = np.ones_like(local)
    if taper > 0:
        for dist in (local, local[-1] - local):
            ramp = dist < taper
            fade[ramp] *= 0.5 * (1.0 - np.cos(np.pi * dist[ramp] / taper))
    for name, values in rails.items():
        out[name] = np.interp(s, local, fade * values, left=0.0, right=0.0)
    return out


#: Length over which the irregular section fades in and out [m]; the assessment is between the fades.
TAPER = 20.0


def track_run(model, speed: float, spec: TrackSpec, *, dt: float | None = None, lead_in: float = LEAD_IN,
              taper: float = TAPER):
    """Run ``model`` at ``speed`` [m/s] over ``lead_in`` metres of perfect track and then the irregular
    section of ``spec`` (faded in and out over ``taper`` metres), until the rearmost wheelset leaves it.

    The vehicle starts from its static equilibrium (in a curve: its steady curving state,
    :func:`railhunt.studies.curving.steady_curving`) with its
    leading wheelset ``lead_in`` metres ahead of the section. Each wheelset sees the rails at its
    own distance along the track (the kernel's track table, :mod:`railhunt.track.table`).

    Returns
    -------
    (SimulationResult, windows, distance)
        The run (:func:`railhunt.studies.simulate.simulate_vehicle`); per bogie unit
        (:func:`bogie_units`) a boolean mask of the samples at which all its wheelsets are on the
        section between the fades; and the distance of the vehicle's reference point (x = 0) from the
        section's start at each sample [m] (a wheelset at x is at distance + x).
    """
    from railhunt.studies.simulate import simulate_vehicle
    from railhunt.track.geometry import Track
    from railhunt.track.table import track_table

    irr = spec.irregularities()
    xw = np.array([w.position[0] for w in model.description.wheelsets], dtype=float)
    front, rear = float(xw.max()), float(xw.min())
    s0 = -lead_in - front                       # the reference point (x = 0) at t = 0
    ds = irr.step
    s_first = -ds * math.ceil((lead_in + front - rear + 20.0) / ds)
    n = int(math.ceil((irr.length + 20.0 - s_first) / ds)) + 1
    geometry = Track.straight() if not math.isfinite(spec.curve_radius) else Track.curve(spec.curve_radius, spec.cant)
    table = track_table(geometry, s_first, s_first + ds * (n - 1), ds, s0=s0,
                        rails=section_rails(irr, s_first, n, taper))
    if math.isfinite(spec.curve_radius):
        # in a curve the run starts from the steady curving state (wheelsets offset and yawed), not
        # from the static equilibrium the run would otherwise take (simulate_vehicle, and the
        # automatic step's sizing, ask the model for it): the model answers with that state
        from railhunt.studies.curving import steady_curving

        cur = steady_curving(model, spec.curve_radius, spec.cant, speed)
        if cur.status == "failed":
            raise RailhuntInputError(f"no steady curving to start from: {cur.message}")
        start = cur.state.copy()
        model.static_equilibrium = lambda speed=None, tol=None: start.copy()
    model.set_track(table)
    duration = (irr.length - s0 - rear) / speed
    res = simulate_vehicle(model, speed, duration, perturb_y=0.0, dt=dt, output_interval=OUTPUT_INTERVAL)
    s_ref = s0 + speed * res.t
    windows = []
    for unit in bogie_units(model):
        x = xw[unit["wheelsets"]]
        windows.append((s_ref + x.min() >= taper) & (s_ref + x.max() <= irr.length - taper))
    return res, windows, s_ref


def assess_run(res, model, spec: TrackSpec, windows, *, f0: float | None = None) -> dict:
    """The criteria of every bogie unit of one run: unit name → {criterion: Criterion}."""
    t_all = res.t
    speed_all = res.speed
    Y = res.wheel("lateral_force")
    Q = res.wheel("vertical_force")
    from railhunt.studies import safety

    q0_wheels = np.asarray(res.static_wheel_loads(), dtype=float)
    q0 = float(np.mean(q0_wheels))
    yq = np.where(safety.loaded(Q, q0_wheels), safety.guiding_y_over_q(Y, Q), np.nan)
    sum_y = safety.axle_sum(Y)
    alpha = E.PRUDHOMME_ALPHA.get(model.description.category, 1.0)
    out = {}
    for unit, w in zip(bogie_units(model), windows):
        if np.count_nonzero(w) < 16:
            raise RailhuntInputError(f"the irregular section is too short to assess {unit['name']}")
        t, v = t_all[w], speed_all[w]
        wsi = unit["wheelsets"]
        wheels = [2 * i + s for i in wsi for s in (0, 1)]
        crit = {"sum_y_rms": E.stability_guiding_force(t, v, sum_y[w][:, wsi], q0, f0=f0)}
        if unit["frame"] is not None:
            acc = res.lateral_acceleration(unit["frame"])[w]
            crit["bogie_acc_rms"] = E.stability_bogie_acceleration(t, v, acc, unit["mass"], f0=f0)
        else:
            crit["bogie_acc_rms"] = E.Criterion("bogie_acc_rms", math.nan, math.nan, "m/s2", "EN 14363 (as quoted)",
                                                "no bogie frame: the wheelset is in the carbody")
        crit["y_over_q_2m"] = E.safety_y_over_q(t, v, yq[w][:, wheels], spec.curve_radius)
        crit["sum_y_2m"] = E.safety_track_shifting(t, v, sum_y[w][:, wsi], q0, alpha)
        crit["delta_q"] = E.safety_wheel_unloading(t, Q[w][:, wheels], q0_wheels[wheels])
        out[unit["name"]] = crit
    return out


def _model(vehicle, parameters):
    from railhunt.vehicle.model import VehicleModel

    return VehicleModel(vehicle, parameters=parameters or None)


def _assessed(model, speed, spec, dt, f0):
    """(run, values, limits, f0s, notes) of one run at ``speed`` on ``spec`` with step ``dt``."""
    res, windows, _ = track_run(model, float(speed), spec, dt=dt)
    units = bogie_units(model)
    names = list(CRITERIA)
    value = np.full((len(units), len(names)), np.nan)
    limit = np.full_like(value, np.nan)
    f0s = np.full(len(units), np.nan)
    notes = [[""] * len(names) for _ in units]
    if res.success:
        crit = assess_run(res, model, spec, windows, f0=f0)
        for j, u in enumerate(units):
            for k, n in enumerate(names):
                c = crit[u["name"]][n]
                value[j, k], limit[j, k], notes[j][k] = c.value, c.limit, c.note
            f0s[j] = crit[u["name"]]["sum_y_rms"].series.get("f0_hz", np.nan)
    return res, value, limit, f0s, notes


def assess_speed_task(speed: float, *, vehicle: str, parameters: dict | None, spec: TrackSpec,
                      dt: float | None = None, f0: float | None = None, check_step: bool = False):
    """One speed of the assessment as an xarray Dataset over (bogie, criterion) (a sweep task:
    module-level, picklable, deterministic). With ``check_step`` the run is repeated at half its
    step and the relative difference of every assessed value is kept (``step_difference``)."""
    import xarray as xr

    model = _model(vehicle, parameters)
    t0 = time.perf_counter()
    res, value, limit, f0s, notes = _assessed(model, speed, spec, dt, f0)
    wall = time.perf_counter() - t0
    units = bogie_units(model)
    names = list(CRITERIA)
    status, message = res.status, res.message
    diff = np.full_like(value, np.nan)
    step = float(res.options.get("dt", np.nan))
    if check_step and res.success:
        half = _assessed(_model(vehicle, parameters), speed, spec, 0.5 * step, f0)
        with np.errstate(invalid="ignore", divide="ignore"):
            diff = np.abs(value - half[1]) / np.abs(half[1])
        if not half[0].success:
            status, message = "step_check_failed", f"the run at half the step: {half[0].message}"
    ds = xr.Dataset(
        {"value": (("bogie", "criterion"), value, {"units": "SI (criterion_unit)"}),
         "limit": (("bogie", "criterion"), limit, {"units": "SI (criterion_unit)"}),
         "f0": ("bogie", f0s, {"units": "Hz", "long_name": "centre of the stability band-pass"}),
         "note": (("bogie", "criterion"), np.array(notes, dtype=object).astype(str)),
         "run_status": ((), status), "run_message": ((), message),
         "wall_s": ((), wall, {"units": "s"}),
         "realtime_factor": ((), res.realtime_factor, {"units": "-"}),
         "dt": ((), step, {"units": "s"}),
         "step_difference": (("bogie", "criterion"), diff,
                             {"units": "1", "long_name": "|value(dt) − value(dt/2)| / |value(dt/2)|"})},
        coords={"bogie": [u["name"] for u in units], "criterion": names})
    return ds


@dataclass
class AssessmentResult:
    """The assessment at every speed.

    Attributes
    ----------
    vehicle : str
    track_label : str
        The track (spectrum and seed, or file; straight or the curve).
    speeds : ndarray (n,)
        [m/s].
    bogies, criteria : list of str
    values, limits : ndarray (n, n_bogies, n_criteria)
        In SI units (N, m/s², -); NaN where nothing could be assessed.
    f0 : ndarray (n, n_bogies)
        Centre frequency of the stability band-pass [Hz].
    run_status, run_messages : list of str
        Each speed's run.
    notes : ndarray (n, n_bogies, n_criteria) of str
    status, message : str
        "ok" when every speed ran and was assessed and the step was checked (``check_step``: every
        value within 5 % at half the step), "warning" when a run stopped, a quantity could not be
        assessed (NaN) or the step's accuracy is not shown, "failed" when no speed ran. Pass or fail of the vehicle is
        :attr:`passed`, not the status.
    comparison : AssessmentResult, optional
        The same assessment on straight track, when this one is in a curve.
    """

    vehicle: str
    track_label: str
    speeds: np.ndarray
    bogies: list
    criteria: list
    values: np.ndarray
    limits: np.ndarray
    f0: np.ndarray
    run_status: list
    run_messages: list
    notes: np.ndarray
    wall_s: np.ndarray = None
    realtime_factor: np.ndarray = None
    status: str = "ok"
    message: str = ""
    comparison: "AssessmentResult | None" = None
    sweep_message: str = ""
    step_difference: np.ndarray = None
    extra: dict = field(default_factory=dict)

    @staticmethod
    def criterion_spec(name: str) -> dict:
        return CRITERIA[name]

    @property
    def passed(self) -> np.ndarray:
        """(n, n_bogies, n_criteria) bool: within the limit (False where not assessed)."""
        with np.errstate(invalid="ignore"):
            return np.isfinite(self.values) & (self.values <= self.limits)

    def assessed(self) -> np.ndarray:
        return np.isfinite(self.values)

    def speed_passes(self) -> np.ndarray:
        """(n,) bool: every assessed quantity of every bogie within its limit, and the run ran."""
        ok = np.array([reached_end(s) for s in self.run_status], dtype=bool)
        return ok & np.all(self.passed | ~self.assessed(), axis=(1, 2)) & np.any(self.assessed(), axis=(1, 2))

    def failures(self) -> list[str]:
        """'criterion (bogie) at V m/s: value > limit' for every failed check."""
        out = []
        for i, v in enumerate(self.speeds):
            if not reached_end(self.run_status[i]):
                out.append(f"run at {v:g} m/s: {self.run_messages[i]}")
                continue
            for j, b in enumerate(self.bogies):
                for k, c in enumerate(self.criteria):
                    if self.assessed()[i, j, k] and not self.passed[i, j, k]:
                        s = CRITERIA[c]["scale"]
                        unit = "" if CRITERIA[c]["unit"] == "-" else f" {CRITERIA[c]['unit']}"
                        out.append(f"{c} ({b}) at {v:g} m/s: {s * self.values[i, j, k]:.4g} > "
                                   f"{s * self.limits[i, j, k]:.4g}{unit}")
        return out

    def quantities(self) -> list[str]:
        """The criteria with a value at some speed and bogie (a vehicle without bogie frames has no
        frame acceleration): those :meth:`plot` draws."""
        return [c for k, c in enumerate(self.criteria) if np.any(np.isfinite(self.values[:, :, k]))]

    def rows(self) -> tuple[list[str], list[list[str]], list[str]]:
        """The pass/fail table: header, a row per speed and bogie (each quantity as value/limit and
        ok or FAIL, in the units of :data:`CRITERIA`; "-" where not assessed), and a note per speed
        whose run did not end "ok" (its message: kept out of the cells, it would widen a column)."""
        from railhunt.text import plain

        head = ["speed [m/s]", "[km/h]", "bogie"] + [f"{c} [{CRITERIA[c]['unit']}]" for c in self.criteria] + ["f0 [Hz]"]
        rows, notes = [], []
        for i, sp in enumerate(self.speeds):
            for j, b in enumerate(self.bogies):
                cells = [f"{sp:.4g}", f"{3.6 * sp:.0f}", b]
                for k, c in enumerate(self.criteria):
                    val, lim = self.values[i, j, k], self.limits[i, j, k]
                    scale = CRITERIA[c]["scale"]
                    cells.append("-" if not np.isfinite(val) else
                                 f"{scale * val:.3g}/{scale * lim:.3g} {'ok' if val <= lim else 'FAIL'}")
                cells.append(f"{self.f0[i, j]:.2f}")
                rows.append(cells)
            if self.run_status[i] != "ok":
                notes.append(f"{sp:.4g} m/s ({3.6 * sp:.0f} km/h): {plain(self.run_messages[i])}")
        return head, rows, notes

    def to_xarray(self):
        import xarray as xr

        ds = xr.Dataset(coords={"speed": ("speed", self.speeds, {"units": "m/s"}),
                                "bogie": ("bogie", list(self.bogies))})
        for k, c in enumerate(self.criteria):
            unit = CRITERIA[c]["si"]
            ds[c] = (("speed", "bogie"), self.values[:, :, k], {"units": unit, "long_name": CRITERIA[c]["label"]})
            ds[f"{c}_limit"] = (("speed", "bogie"), self.limits[:, :, k], {"units": unit})
            ds[f"{c}_passed"] = (("speed", "bogie"), self.passed[:, :, k].astype(np.int8), {"units": "1"})
        ds["f0"] = (("speed", "bogie"), self.f0, {"units": "Hz"})
        if self.step_difference is not None and np.any(np.isfinite(self.step_difference)):
            for k, c in enumerate(self.criteria):
                ds[f"{c}_step_difference"] = (("speed", "bogie"), self.step_difference[:, :, k], {"units": "1"})
        ds["speed_passed"] = ("speed", self.speed_passes().astype(np.int8), {"units": "1"})
        ds["run_status"] = ("speed", np.array(self.run_status, dtype=str))
        if self.wall_s is not None:
            ds["wall_s"] = ("speed", np.asarray(self.wall_s, dtype=float), {"units": "s"})
            ds["realtime_factor"] = ("speed", np.asarray(self.realtime_factor, dtype=float), {"units": "-"})
        ds.attrs.update(vehicle=self.vehicle, track=self.track_label, status=self.status, message=self.message,
                        standard="EN 14363 / UIC 518 (values as cited in railhunt.standards.en14363)")
        return ds

    def plot(self, name: str | None = None):
        """The figure of one quantity against speed, or (``name`` None) a dict of all."""
        from railhunt.plots.assessment import plot_assessment, plot_criterion

        return plot_assessment(self) if name is None else plot_criterion(self, name)

    def save(self, out_dir, plots: bool = True) -> list[Path]:
        """assessment.nc, assessment.csv (one row per speed) and plots/<quantity>.png, atomically."""
        from railhunt.fileio import write_csv_atomic, write_netcdf_atomic

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        ds = self.to_xarray()
        files = [write_netcdf_atomic(ds, out / "assessment.nc"),
                 write_csv_atomic(ds.drop_vars(["run_status"]), out / "assessment.csv", dim="speed")]
        if plots:
            from railhunt.plots.vehicle import save_figure

            (out / "plots").mkdir(exist_ok=True)
            for name, fig in self.plot().items():
                files.append(save_figure(fig, out / "plots" / f"{name}.png"))
        return files


#: Largest relative difference of an assessed value between the step and half of it that
#: ``check_step`` accepts [-].
STEP_TOLERANCE = 0.05


def _step_note(res, checked: bool) -> str:
    """'' when the step was checked and every value agrees with half the step within
    :data:`STEP_TOLERANCE`; else what is not shown."""
    if not checked:
        return ("the step's accuracy is not shown over the irregular section (the automatic step is checked on "
                "the perfect lead-in only; check_step / --check-step repeats each run at half the step)")
    d = res.step_difference
    worst = [float(np.max(col[np.isfinite(col)])) if np.any(np.isfinite(col)) else math.nan
             for col in np.moveaxis(d, 2, 0)]
    bad = [f"{c} {100 * w:.0f} %" for c, w in zip(res.criteria, worst) if np.isfinite(w) and w > STEP_TOLERANCE]
    if bad:
        return (f"at half the step the values change by more than {100 * STEP_TOLERANCE:g} %: " + ", ".join(bad) +
                " (largest over speeds and bogies)")
    return ""


def _collect(vehicle_name, spec, speeds, sweep, check_step: bool = False) -> AssessmentResult:
    ds = sweep.dataset
    n = len(speeds)
    bogies = list(ds["bogie"].values) if "bogie" in ds.coords else []
    names = list(CRITERIA)
    values = np.full((n, len(bogies), len(names)), np.nan)
    limits = np.full_like(values, np.nan)
    f0 = np.full((n, len(bogies)), np.nan)
    notes = np.full(values.shape, "", dtype=object)
    status, messages = [], []
    wall, rtf = np.full(n, np.nan), np.full(n, np.nan)
    sdiff = np.full(values.shape, np.nan)
    got = {float(v): i for i, v in enumerate(ds["speed"].values)} if "speed" in ds.coords else {}
    for i, v in enumerate(speeds):
        if float(v) in got:
            r = ds.isel(speed=got[float(v)])
            values[i] = r["value"].values
            limits[i] = r["limit"].values
            f0[i] = r["f0"].values
            notes[i] = r["note"].values
            status.append(str(r["run_status"].values))
            messages.append(str(r["run_message"].values))
            wall[i] = float(r["wall_s"].values)
            rtf[i] = float(r["realtime_factor"].values)
            sdiff[i] = r["step_difference"].values
        else:
            status.append("failed")
            messages.append(sweep.failed.get(v, "no result"))
    res = AssessmentResult(vehicle=vehicle_name, track_label=spec.label, speeds=np.asarray(speeds, dtype=float),
                           bogies=bogies, criteria=names, values=values, limits=limits, f0=f0, run_status=status,
                           run_messages=messages, notes=notes, wall_s=wall, realtime_factor=rtf,
                           sweep_message=sweep.message, step_difference=sdiff)
    ran = [reached_end(s) for s in status]
    frames_missing = "bogie_acc_rms" in names and bogies and np.all(np.isnan(values[:, :, names.index("bogie_acc_rms")]))
    if not any(ran):
        res.status, res.message = "failed", f"failed: no speed ran ({messages[0] if messages else ''})"
        return res
    passes = res.speed_passes()
    fails = res.failures()
    verdict = ("passes at every speed" if passes.all() else
               f"fails at {', '.join(f'{v:g}' for v in res.speeds[~passes])} m/s")
    res.message = f"{vehicle_name} on {spec.label}: {verdict}"
    if fails:
        res.message += f" (first: {fails[0]})"
    unassessed = [n for k, n in enumerate(names) if np.any(np.isnan(values[np.array(ran)][:, :, k]))
                  and not (frames_missing and n == "bogie_acc_rms")]
    step_note = _step_note(res, check_step)
    if step_note:
        res.message += f"; {step_note}"
    if any(st != "ok" for st in status) or step_note or unassessed:
        res.status = "warning"
        more = [f"{v:g} m/s: {m}" for v, m, s in zip(speeds, messages, status) if s != "ok"]
        more += [f"not assessed: {', '.join(unassessed)}"] if unassessed else []
        if more:
            res.message += "; " + "; ".join(more)
    elif frames_missing:
        res.message += "; no bogie frames: no bogie-frame acceleration"
    return res


def assess(vehicle="y25_empty", speeds=(20.0,), spec: TrackSpec = TrackSpec(), *, parameters: dict | None = None,
           dt: float | None = None, f0: float | None = None, scheduler=None, n_workers: int | None = None,
           out_dir=None, progress=None, compare_straight: bool = True, check_step: bool = False) -> AssessmentResult:
    """The EN 14363 assessment of a vehicle at every speed over the track of ``spec``.

    Parameters
    ----------
    vehicle : str, Path, VehicleDescription or VehicleModel
        Built-in vehicle name or description file; or a vehicle already described or assembled
        (each run then builds its model from that description).
    speeds : sequence of float
        [m/s].
    spec : TrackSpec
        The irregular track and its curve.
    parameters : dict, optional
        Parameter values over the description's (SI); a vehicle name or file only.
    dt : float, optional
        RK4 step [s] (default the automatic one, checked by step doubling on the perfect track's lead-in).
    f0 : float, optional
        Centre frequency of the stability band-pass [Hz] (default: each signal's own peak).
    scheduler, n_workers, out_dir, progress
        As for :func:`railhunt.dynamics.sweep.run_sweep` (``out_dir``: the per-speed files, resumable).
    compare_straight : bool
        In a curve, also assess the same track straight, and say where the vehicle passes on
        straight track and fails in the curve.
    check_step : bool
        Repeat every run at half its step: the status is "ok" only when every assessed value
        agrees within :data:`STEP_TOLERANCE` (unchecked, the status is "warning" and the message
        says so).
    """
    from railhunt.dynamics.sweep import run_sweep, task_fingerprint
    from railhunt.vehicle.description import VehicleDescription, load_description
    from railhunt.vehicle.model import VehicleModel

    speeds = [float(v) for v in speeds]
    if not speeds or any(not (math.isfinite(v) and v > 0) for v in speeds):
        raise RailhuntInputError("speeds must be finite and > 0 [m/s]")
    digest = None
    if isinstance(vehicle, (VehicleModel, VehicleDescription)):
        # an assembled vehicle (the report's, with its --set, --contact and flexible track): every
        # run builds a model of its own from the description (a run sets the model's track), and
        # the resumable files are told apart by what the right-hand side reads, not by a repr
        if parameters:
            raise RailhuntInputError("assess: parameters apply to a vehicle name or file, not to a model")
        model = vehicle if isinstance(vehicle, VehicleModel) else VehicleModel(vehicle)
        desc, vehicle, digest = model.description, model.description, model.digest()
    else:
        desc = load_description(vehicle, parameters=parameters or None)   # a bad file fails here, once
        vehicle = str(vehicle)
    spec.irregularities()                                                 # and a bad track

    def one(s, where):
        kwargs = dict(vehicle=vehicle, parameters=parameters, spec=s, dt=dt, f0=f0, check_step=check_step)
        fp = None if digest is None else task_fingerprint(assess_speed_task, dict(kwargs, vehicle=f"model {digest}"))
        with tempfile.TemporaryDirectory() as tmp:
            sw = run_sweep(assess_speed_task, speeds, out_dir=where or tmp, scheduler=scheduler,
                           n_workers=n_workers, progress=progress, dim="speed", fingerprint=fp, **kwargs)
        return _collect(desc.name, s, speeds, sw, check_step)

    curved = math.isfinite(spec.curve_radius)
    res = one(spec, None if out_dir is None else (Path(out_dir) / "curve" if curved else Path(out_dir)))
    if compare_straight and curved:
        import dataclasses

        straight = dataclasses.replace(spec, curve_radius=math.inf, cant=0.0)
        compare_with_straight(res, one(straight, None if out_dir is None else Path(out_dir) / "straight"))
    return res


def compare_with_straight(curved: AssessmentResult, straight: AssessmentResult) -> list[float]:
    """Attach the straight-track assessment to the curve's, and say in the curve's message at which
    speeds [m/s] the vehicle passes on straight track but fails in the curve (returned)."""
    curved.comparison = straight
    ran = [reached_end(st) for st in curved.run_status]
    only_curve = [float(v) for v, a, b, r in zip(curved.speeds, curved.speed_passes(), straight.speed_passes(), ran)
                  if b and r and not a]
    if only_curve:
        curved.message += (f"; passes on straight track but fails in the curve at "
                           f"{', '.join(f'{v:g}' for v in only_curve)} m/s")
    return only_curve
