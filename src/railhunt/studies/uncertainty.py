"""Uncertainty of the critical speeds of any described vehicle (issue 27, item 1).

Parameters of a vehicle description (its ``[parameters]`` names, dotted for nested tables, as
``--set`` takes them) are given distributions (:class:`~railhunt.dynamics.uncertainty.Uncertain`);
every sample of them assembles ``VehicleModel(vehicle, parameters=...)`` and computes the
quantities of interest (:data:`QOIS`): the linear critical speed (eigenvalues,
:func:`~railhunt.studies.vehicle_hunting.linear_stability`) and the nonlinear one (the large
cycle followed down, :func:`~railhunt.studies.vehicle_hunting.nonlinear_critical_speed`, called
through :func:`nonlinear_critical_speed_of` only). Mean, quantiles and Sobol' indices and their
convergence come from :func:`railhunt.dynamics.uncertainty.analyse` (chaospy, SALib).

The samples run as one sweep on Dask (:func:`railhunt.dynamics.sweep.run_sweep`): each sample's
result is a file named by its parameter values, written atomically as it finishes, so that the
same study run again loads the samples it has and computes only the others; a study with more
samples reuses those of a smaller one (the designs are nested).
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from railhunt.dynamics import uncertainty as U
from railhunt.dynamics.sweep import run_sweep
from railhunt.errors import RailhuntInputError

#: Uncertain parameters at most: a sample's file is named by its values (19 characters each at
#: most, within the 255 of a file name) [-].
MAX_PARAMETERS = 12
#: Significant digits of a sample's parameter values in its file name, and so in its run [-].
KEY_DIGITS = 12


#: Options added after the first studies were run → the quantity they belong to: they enter a
#: sample's fingerprint only where that quantity is computed (so older runs are still loaded).
LATER_OPTIONS = {"onset_amplitude": "onset", "onset_tol": "onset", "onset_duration": "onset",
                 "onset_hi_factor": "onset", "nonlinear_start": "nonlinear", "nonlinear_probes": "nonlinear",
                 "dt": "nonlinear", "warm_start": "nonlinear"}


@dataclass(frozen=True)
class QoIOptions:
    """How the quantities of interest are computed (one set for every sample).

    Attributes
    ----------
    v_lo, v_hi : float
        Speed range of the linear critical speed's search [m/s]; the nonlinear critical speed is
        followed down to ``v_lo``.
    n_grid : int
        Speeds of the linear search's grid.
    linear_xtol : float
        Tolerance of the linear critical speed [m/s] (its resolution).
    nonlinear_step, nonlinear_tol, nonlinear_duration : float
        The nonlinear critical speed's speed step [m/s], bisection tolerance [m/s] (its
        resolution) and run length per speed [s].
    nonlinear_start_factor : float
        The nonlinear search starts at this × the sample's linear critical speed (at ``v_hi``
        where there is none) [-].
    nonlinear_start : float, optional
        The nonlinear search's start speed [m/s], for every sample (None: ``nonlinear_start_factor``).
    nonlinear_probes : bool
        The nonlinear search also follows the cycles of perturbed starts (every cycle met,
        :func:`~railhunt.studies.vehicle_hunting.nonlinear_critical_speed`); without, only the one
        it starts on (faster, and it may miss a lower cycle: its message says so).
    onset_amplitude : float
        The onset's start: every wheelset this far to the left [m]; a sample's value of the
        pseudo-parameter :data:`START_AMPLITUDE` replaces it.
    onset_tol, onset_duration : float
        The onset's bisection tolerance [m/s] (its resolution) and run length [s]
        (:func:`railhunt.studies.vehicle_onset.hunting_onset`).
    onset_hi_factor : float
        The onset's bracket runs from the nonlinear critical speed less its tolerance to this ×
        the linear critical speed [-].
    dt : float, optional
        Fixed step of the nonlinear critical speed's and the onset's runs [s] (None: automatic,
        sized and checked by step doubling per run).
    warm_start : bool
        The nonlinear critical speed and the onset of every sample start from the nominal
        sample's (:mod:`railhunt.studies.uncertainty_warm`: its cycles continued in the
        parameters, the onset bisected from a bracket about the nominal's, each checked and
        widened, cold where a continuation is not accepted).
    """

    v_lo: float = 10.0
    v_hi: float = 250.0
    n_grid: int = 31
    linear_xtol: float = 1e-3
    nonlinear_step: float = 5.0
    nonlinear_tol: float = 0.25
    nonlinear_duration: float = 10.0
    nonlinear_start_factor: float = 1.05
    nonlinear_start: float | None = None
    nonlinear_probes: bool = True
    onset_amplitude: float = 5e-3
    onset_tol: float = 0.25
    onset_duration: float = 10.0
    onset_hi_factor: float = 1.05
    dt: float | None = None
    warm_start: bool = False

    def __post_init__(self):
        if not (math.isfinite(self.v_lo) and math.isfinite(self.v_hi) and 0 < self.v_lo < self.v_hi):
            raise RailhuntInputError(f"the speed range must satisfy 0 < low < high [m/s], got {self.v_lo:g}:{self.v_hi:g}")
        for name in ("linear_xtol", "nonlinear_step", "nonlinear_tol", "nonlinear_duration", "nonlinear_start_factor",
                     "onset_amplitude", "onset_tol", "onset_duration", "onset_hi_factor"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise RailhuntInputError(f"{name} must be positive, got {v:g}")
        if self.nonlinear_start is not None and not (math.isfinite(self.nonlinear_start) and
                                                      self.v_lo < self.nonlinear_start <= self.v_hi):
            raise RailhuntInputError(f"the nonlinear search's start must lie in the speed range ({self.v_lo:g}, "
                                     f"{self.v_hi:g}] m/s, got {self.nonlinear_start!r}")
        if self.dt is not None and not (math.isfinite(self.dt) and self.dt > 0):
            raise RailhuntInputError(f"the time step dt must be positive [s], got {self.dt!r}")
        if self.n_grid < 3:
            raise RailhuntInputError(f"n_grid must be at least 3, got {self.n_grid}")


@dataclass(frozen=True)
class QuantityOfInterest:
    """One output of a sample: ``compute(model, options, found) -> (value, message)``, ``found``
    holding the values of the quantities computed before it in the same sample (by name)."""

    name: str
    label: str
    unit: str
    compute: Callable
    resolution: Callable          # options → resolution [unit]
    needs: tuple = ()


def _linear(model, options: QoIOptions, found: dict):
    from railhunt.studies.vehicle_hunting import linear_stability

    r = linear_stability(model, options.v_lo, options.v_hi, n_grid=options.n_grid, xtol=options.linear_xtol)
    return (r.critical_speed if r.status != "failed" else math.nan), r.message


def nonlinear_search(model, v_start: float, options: QoIOptions):
    """The one call of :func:`~railhunt.studies.vehicle_hunting.nonlinear_critical_speed` (its
    whole result), from the cycles at ``v_start`` [m/s] down."""
    from railhunt.studies.vehicle_hunting import nonlinear_critical_speed

    return nonlinear_critical_speed(model, v_start, options.v_lo, step=options.nonlinear_step, tol=options.nonlinear_tol,
                                    duration=options.nonlinear_duration, probes=options.nonlinear_probes, dt=options.dt)


def nonlinear_critical_speed_of(model, v_start: float, options: QoIOptions):
    """(critical speed [m/s], NaN where it failed; and its message, which names any contradiction a
    "warning" result has) of :func:`nonlinear_search`."""
    r = nonlinear_search(model, v_start, options)
    return (r.critical_speed if r.status != "failed" else math.nan), r.message + _probes_note(options)


def _probes_note(options: QoIOptions) -> str:
    return "" if options.nonlinear_probes else "; only the cycle of the start followed (no perturbed probes)"


def _nonlinear_start(options: QoIOptions, found: dict) -> float:
    v_lin = found.get("linear", math.nan)
    return float(options.nonlinear_start if options.nonlinear_start is not None else
                 options.nonlinear_start_factor * v_lin if math.isfinite(v_lin) else options.v_hi)


def _nonlinear(model, options: QoIOptions, found: dict):
    v0 = _nonlinear_start(options, found)
    anchor = found.get(ANCHOR)
    if options.warm_start and anchor is not None:
        from railhunt.studies.uncertainty_warm import warm_nonlinear_critical_speed

        w = warm_nonlinear_critical_speed(model, anchor, options.v_lo, step=options.nonlinear_step,
                                          tol=options.nonlinear_tol, duration=options.nonlinear_duration, dt=options.dt,
                                          cold=lambda: nonlinear_search(model, v0, options))
        return (w.critical_speed if w.status != "failed" else math.nan), w.message + (_probes_note(options) if w.cold
                                                                                     else "")
    return nonlinear_critical_speed_of(model, v0, options)


#: Key of the nominal sample's :class:`~railhunt.studies.uncertainty_warm.Anchor` among a
#: sample's found quantities (warm starts).
ANCHOR = "_anchor"


#: The pseudo-parameter of the onset's start: every wheelset this far to the left [m]. It may be
#: uncertain like a parameter of the description (``--vary start.amplitude=0.004:0.006``).
START_AMPLITUDE = "start.amplitude"


def _onset(model, options: QoIOptions, found: dict):
    """The onset for the start of ``options.onset_amplitude``, bracketed by the sample's own
    nonlinear critical speed (less its tolerance: below it no cycle lives) and linear one (×
    ``onset_hi_factor``: above it every start grows)."""
    from railhunt.studies.vehicle_onset import hunting_onset

    v_nl, v_lin = found.get("nonlinear", math.nan), found.get("linear", math.nan)
    lo = v_nl - options.nonlinear_tol if math.isfinite(v_nl) else options.v_lo
    hi = options.onset_hi_factor * v_lin if math.isfinite(v_lin) else options.v_hi
    lo, hi = max(lo, options.v_lo), min(hi, options.v_hi)
    if not lo < hi:
        return math.nan, (f"failed: no bracket for the onset (nonlinear critical speed {v_nl:.2f} m/s at or above "
                          f"{options.onset_hi_factor:g} x the linear {v_lin:.2f} m/s)")
    start = {f"{w.name}_y": float(options.onset_amplitude) for w in model.description.wheelsets}
    anchor = found.get(ANCHOR)
    guess = anchor.values.get("onset", math.nan) if anchor is not None else math.nan
    if options.warm_start and math.isfinite(guess):
        from railhunt.studies.uncertainty_warm import ONSET_WIDTH_TOLS, warm_hunting_onset

        r = warm_hunting_onset(model, guess, lo, hi, width=ONSET_WIDTH_TOLS * options.onset_tol, perturbation=start,
                               tol=2.0 * options.onset_tol, duration=options.onset_duration, dt=options.dt)
        return (r.speed if r.status != "failed" else math.nan), r.message
    # both ends run first (a scan step of the whole range), then bisection to ± onset_tol
    r = hunting_onset(model, lo, hi, perturbation=start, step=hi - lo, tol=2.0 * options.onset_tol,
                      duration=options.onset_duration, dt=options.dt)
    return (r.speed if r.status != "failed" else math.nan), r.message


#: The quantities of interest by name; a new one is an entry here (``needs``: computed first).
QOIS = {
    "linear": QuantityOfInterest("linear", "linear critical speed", "m/s", _linear, lambda o: o.linear_xtol),
    "nonlinear": QuantityOfInterest("nonlinear", "nonlinear critical speed", "m/s", _nonlinear,
                                    lambda o: o.nonlinear_tol, needs=("linear",)),
    "onset": QuantityOfInterest("onset", "onset of hunting for the start", "m/s", _onset,
                                lambda o: o.onset_tol, needs=("linear", "nonlinear")),
}


def _qoi_order(qois) -> list[str]:
    """The quantities to compute in a sample, those they need first."""
    order = []

    def add(name):
        if name not in QOIS:
            raise RailhuntInputError(f"unknown quantity of interest {name!r} (known: {', '.join(QOIS)})")
        for n in QOIS[name].needs:
            add(n)
        if name not in order:
            order.append(name)

    for q in qois:
        add(q)
    return order


# -- one sample -----------------------------------------------------------------------------------

def sample_key(values) -> str:
    """A sample's name: its parameter values with :data:`KEY_DIGITS` digits, joined by ``_``."""
    return "_".join(f"{float(v):.{KEY_DIGITS}g}" for v in values)


def sample_values(key: str) -> list[float]:
    return [float(v) for v in key.split("_")]


def _with_values(fixed: dict, names, values) -> dict:
    out = copy.deepcopy(fixed)
    for name, v in zip(names, values):
        if name == START_AMPLITUDE:
            continue
        node = out
        parts = name.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = float(v)
    return out


def uncertainty_task(sample: str, *, vehicle: str, names: tuple, fixed: dict, qois: tuple,
                     options: QoIOptions, anchor: dict | None = None):
    """One sample: the vehicle assembled with the sample's values and each quantity of interest
    (an xarray.Dataset of scalars: ``<qoi>`` [unit], ``<qoi>_message``, ``wall_s``). ``anchor``:
    the nominal sample's :meth:`~railhunt.studies.uncertainty_warm.Anchor.to_dict`, which
    ``options.warm_start`` starts from (the nominal sample itself is its values)."""
    from railhunt.vehicle.model import VehicleModel

    t0 = time.perf_counter()
    found, messages = {}, {}
    if anchor is not None:
        from railhunt.studies.uncertainty_warm import Anchor

        anchor = Anchor.from_dict(anchor)
        if anchor.key == sample:
            return _sample_dataset(sample, qois, anchor.values, anchor.messages, anchor.wall_s)
        found[ANCHOR] = anchor
    values = sample_values(sample)
    if START_AMPLITUDE in names:
        options = replace(options, onset_amplitude=values[list(names).index(START_AMPLITUDE)])
    try:
        model = VehicleModel(vehicle, parameters=_with_values(fixed, names, values))
    except RailhuntInputError as exc:       # e.g. a sampled stiffness below zero
        model, messages = None, {q: f"not assembled: {exc}" for q in qois}
    for q in qois:
        if model is None:
            found[q] = math.nan
            continue
        try:
            found[q], messages[q] = QOIS[q].compute(model, options, found)
        except RailhuntInputError as exc:   # no static equilibrium, a run's bad input: this sample has no value
            found[q], messages[q] = math.nan, f"failed: {exc}"
    return _sample_dataset(sample, qois, found, messages, time.perf_counter() - t0)


def _sample_dataset(sample: str, qois, found: dict, messages: dict, wall_s: float):
    import xarray as xr

    data = {}
    for q in qois:
        data[q] = ((), float(found[q]), {"units": QOIS[q].unit})
        data[f"{q}_message"] = ((), str(messages[q]))
    data["wall_s"] = ((), float(wall_s), {"units": "s"})
    return xr.Dataset(data, attrs={"sample": sample})


def nominal_anchor(sample: str, *, vehicle: str, names: tuple, fixed: dict, qois: tuple, options: QoIOptions):
    """The nominal sample ``sample`` computed cold, with what warm starts need of it
    (:class:`~railhunt.studies.uncertainty_warm.Anchor`: its values and messages, the starts of
    its cycles' continuations)."""
    from railhunt.studies.uncertainty_warm import Anchor, anchor_rungs
    from railhunt.vehicle.model import VehicleModel

    t0 = time.perf_counter()
    values = sample_values(sample)
    cold = replace(options, warm_start=False)
    if START_AMPLITUDE in names:
        cold = replace(cold, onset_amplitude=values[list(names).index(START_AMPLITUDE)])
    found, messages, rungs, ends = {}, {}, [], []
    try:
        model = VehicleModel(vehicle, parameters=_with_values(fixed, names, values))
    except RailhuntInputError as exc:
        raise RailhuntInputError(f"the nominal sample ({sample}) of a warm-started study: not assembled: {exc}") from None
    for q in qois:
        try:
            if q == "nonlinear":
                r = nonlinear_search(model, _nonlinear_start(cold, found), cold)
                found[q] = r.critical_speed if r.status != "failed" else math.nan
                messages[q] = r.message + _probes_note(cold)
                rungs, ends = anchor_rungs(model, r, cold.nonlinear_tol)
            else:
                found[q], messages[q] = QOIS[q].compute(model, cold, found)
        except RailhuntInputError as exc:
            found[q], messages[q] = math.nan, f"failed: {exc}"
    return Anchor(key=sample, values={q: float(found[q]) for q in qois}, messages=messages, rungs=rungs,
                  cycle_ends=ends, wall_s=time.perf_counter() - t0)


def _anchor_of_study(out_dir, fp: str, sample: str, **kwargs):
    """The nominal's :class:`~railhunt.studies.uncertainty_warm.Anchor`, from ``out_dir``'s
    ``anchor_<fingerprint>.json`` when a run of the same study wrote it, else computed (and
    written there)."""
    from railhunt.fileio import jsonable, write_text_atomic
    from railhunt.studies.uncertainty_warm import Anchor

    path = Path(out_dir) / f"anchor_{fp}.json" if out_dir is not None else None
    if path is not None and path.is_file():
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
            if d.get("key") == sample:
                return Anchor.from_dict(d)
        except (ValueError, KeyError, TypeError):       # unreadable: computed again
            pass
    anchor = nominal_anchor(sample, **kwargs)
    if path is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        d = anchor.to_dict()
        write_text_atomic(path, json.dumps(jsonable({k: (v.tolist() if isinstance(v, np.ndarray) else v)
                                                     for k, v in d.items()})))
    return anchor


# -- the study ------------------------------------------------------------------------------------

@dataclass
class UncertaintyResult:
    """The study's outcome.

    Attributes
    ----------
    vehicle : str
        The vehicle's name.
    method : str
        The design (:data:`railhunt.dynamics.uncertainty.METHODS`).
    inputs : list of Uncertain
        The uncertain parameters (with their units).
    qois : list of str
        The quantities of interest analysed.
    x : ndarray (n_runs, D)
        Each run's parameter values [their units] (as evaluated: :data:`KEY_DIGITS` digits).
    outputs : dict
        Quantity → ndarray (n_runs,) of values [its unit] (NaN: none).
    messages : dict
        Quantity → list of each run's message.
    statistics : dict
        Quantity → :class:`~railhunt.dynamics.uncertainty.Statistics`.
    computed, loaded : int
        Samples computed in this call, and loaded from the files of an earlier one.
    failed : dict
        Sample → error of a run that raised (not a run without a value, which is a result).
    status, message : str
        "ok" when every quantity converged; else the worst of "unconverged", "partial", "failed".
    """

    vehicle: str
    method: str
    inputs: list
    qois: list
    x: np.ndarray
    outputs: dict
    messages: dict
    statistics: dict
    options: QoIOptions
    computed: int
    loaded: int
    failed: dict = field(default_factory=dict)
    wall_s: float = 0.0
    status: str = "ok"
    message: str = ""

    @property
    def units(self) -> dict:
        return {q: QOIS[q].unit for q in self.qois}

    def labels(self) -> dict:
        return {q: QOIS[q].label for q in self.qois}

    def to_xarray(self):
        """Samples, outputs, statistics, indices and their convergence in one Dataset."""
        import xarray as xr

        names = [u.name for u in self.inputs]
        qn = list(self.qois)
        st = [self.statistics[q] for q in qn]
        n_lv = max(len(s.levels) for s in st)

        def levels(attr, shape):
            out = np.full((len(qn), n_lv) + shape, np.nan)
            for i, s in enumerate(st):
                v = getattr(s, attr)
                if v is not None:
                    out[i, :len(s.levels)] = v
            return out

        def per_param(attr):
            return np.array([getattr(s, attr) if getattr(s, attr) is not None else np.full(len(names), np.nan)
                             for s in st])

        units = [QOIS[q].unit for q in qn]
        qunit = units[0] if len(set(units)) == 1 else "see qoi_unit"
        data = {
            "input": (("sample", "parameter"), self.x, {"description": "each run's parameter values (units: "
                                                        "parameter_unit)"}),
            "qoi_unit": ("qoi", units),
            "qoi_label": ("qoi", [QOIS[q].label for q in qn]),
            "parameter_unit": ("parameter", [u.unit or "-" for u in self.inputs]),
            "distribution": ("parameter", [u.describe() for u in self.inputs]),
            "mean": ("qoi", [s.mean for s in st], {"units": qunit, "method": "polynomial chaos"}),
            "sd": ("qoi", [s.sd for s in st], {"units": qunit, "long_name": "standard deviation"}),
            "quantile_value": (("qoi", "quantile"), np.array([s.quantiles for s in st]), {"units": qunit}),
            "sample_mean": ("qoi", [s.sample_mean for s in st], {"units": qunit}),
            "sample_sd": ("qoi", [s.sample_sd for s in st], {"units": qunit}),
            "sample_quantile_value": (("qoi", "quantile"), np.array([s.sample_quantiles for s in st]),
                                      {"units": qunit}),
            "first_order": (("qoi", "parameter"), per_param("first_order"), {"units": "-", "method": "polynomial chaos"}),
            "total": (("qoi", "parameter"), per_param("total"), {"units": "-", "method": "polynomial chaos"}),
            "salib_first_order": (("qoi", "parameter"), per_param("salib_first_order"), {"units": "-"}),
            "salib_total": (("qoi", "parameter"), per_param("salib_total"), {"units": "-"}),
            "salib_first_order_conf": (("qoi", "parameter"), per_param("salib_first_order_conf"), {"units": "-"}),
            "salib_total_conf": (("qoi", "parameter"), per_param("salib_total_conf"), {"units": "-"}),
            "order": ("qoi", [s.order for s in st]),
            "loo_error": ("qoi", [s.loo_error for s in st], {"units": "-", "long_name": "leave-one-out error / variance"}),
            "n_used": ("qoi", [s.n_used for s in st]),
            "status": ("qoi", [s.status for s in st]),
            "message": ("qoi", [s.message for s in st]),
            "level_runs": (("qoi", "level"), levels("levels", ())),
            "level_order": (("qoi", "level"), levels("level_order", ())),
            "level_mean": (("qoi", "level"), levels("level_mean", ()), {"units": qunit}),
            "level_sd": (("qoi", "level"), levels("level_sd", ()), {"units": qunit}),
            "level_quantile_value": (("qoi", "level", "quantile"), levels("level_quantiles", (3,)), {"units": qunit}),
            "level_first_order": (("qoi", "level", "parameter"), levels("level_first_order", (len(names),))),
            "level_total": (("qoi", "level", "parameter"), levels("level_total", (len(names),))),
            "level_salib_total": (("qoi", "level", "parameter"), levels("level_salib_total", (len(names),))),
            "surrogate": (("qoi", "surrogate_point"), np.array([s.surrogate for s in st]), {"units": qunit}),
        }
        for q in qn:
            data[q] = ("sample", self.outputs[q], {"units": QOIS[q].unit, "long_name": QOIS[q].label})
        ds = xr.Dataset(data, coords={"sample": np.arange(self.x.shape[0]), "parameter": names, "qoi": qn,
                                      "quantile": list(U.QUANTILES)})
        ds.attrs.update(vehicle=self.vehicle, method=self.method, status=self.status, message=self.message,
                        computed=self.computed, loaded=self.loaded, wall_s=self.wall_s,
                        options=json.dumps(self.options.__dict__))
        return ds

    def samples_dataset(self):
        """One variable per parameter and per quantity along ``sample`` (for a CSV table)."""
        import xarray as xr

        data = {u.name: ("sample", self.x[:, j], {"units": u.unit or "-"}) for j, u in enumerate(self.inputs)}
        for q in self.qois:
            data[q] = ("sample", self.outputs[q], {"units": QOIS[q].unit})
        return xr.Dataset(data, coords={"sample": ("sample", np.arange(self.x.shape[0]), {"units": "-"})})

    def plot(self):
        from railhunt.plots.uncertainty import plot_uncertainty

        return plot_uncertainty(self)


def check_inputs(vehicle, inputs, settings: dict | None = None):
    """The description of ``vehicle`` (with ``settings``) and the inputs with their units; a name
    that is not a number of its ``[parameters]``, a unit that is not the description's, a
    parameter both fixed and uncertain or given twice are one-line errors."""
    from railhunt.vehicle.description import load_description

    desc = load_description(vehicle, parameters=settings or None)
    if not inputs:
        raise RailhuntInputError("no uncertain parameter: give --vary KEY=LO:HI or a file of [uncertain.<name>] tables")
    if len(inputs) > MAX_PARAMETERS:
        raise RailhuntInputError(f"at most {MAX_PARAMETERS} uncertain parameters, got {len(inputs)}")
    seen = set()
    fixed = _flat(settings or {})
    out = []
    for u in inputs:
        if u.name in seen:
            raise RailhuntInputError(f"uncertain parameter '{u.name}' is given twice")
        seen.add(u.name)
        if u.name in fixed:
            raise RailhuntInputError(f"'{u.name}' is both uncertain and set (--set {u.name}=...)")
        if u.name == START_AMPLITUDE:
            if u.unit and u.unit != "m":
                raise RailhuntInputError(f"uncertain parameter '{u.name}' is in m, got {u.unit}")
            if not u.low > 0:
                raise RailhuntInputError(f"uncertain parameter '{u.name}' needs a positive lower bound [m], "
                                         f"got {u.low:g}")
            out.append(replace(u, unit="m"))
            continue
        node = desc.parameters
        for part in u.name.split("."):
            if not isinstance(node, dict) or part not in node:
                raise RailhuntInputError(f"unknown parameter '{u.name}' of {desc.name} (the names of its [parameters])")
            node = node[part]
        if isinstance(node, bool) or not isinstance(node, (int, float)):
            raise RailhuntInputError(f"parameter '{u.name}' of {desc.name} is not a number ({node!r})")
        unit = desc.units.get(u.name, "")
        if u.unit and unit and u.unit != unit:
            u = _in_unit(u, unit)
        out.append(replace(u, unit=unit or u.unit))
    return desc, out


def _in_unit(u, unit: str):
    """``u`` with its numbers converted from its own unit to ``unit``, the description's (SI:
    :func:`railhunt.vehicle.units.to_si`); a unit of another dimension is a one-line error."""
    from railhunt.vehicle.units import to_si

    where = f"uncertain parameter '{u.name}'"
    factor, si = to_si(1.0, u.unit, where)
    if si != unit:
        raise RailhuntInputError(f"{where} is given in {u.unit} ({si}), the description's unit is {unit}")
    # the units of a vehicle convert by a factor (no offsets): the bounds, the mean and the spread alike
    return replace(u, low=u.low * factor, high=u.high * factor, mean=u.mean * factor, sd=u.sd * factor, unit=unit)


def check_sampled_values(vehicle, inputs, samples: int, method: str, settings: dict | None = None) -> None:
    """Every uncertain parameter at each end of its range (the others at their description's values)
    must make a valid description: a range that reaches a negative mass is a one-line error before
    anything runs, not a study whose runs all fail. An end is the distribution's bound where it is
    finite, else the most extreme value the design of ``samples`` runs by ``method`` samples."""
    from railhunt.vehicle.description import load_description

    x = None
    for j, u in enumerate(inputs):
        if u.name == START_AMPLITUDE:
            continue
        ends = []
        for side, bound, pick in (("lower", u.low, np.min), ("upper", u.high, np.max)):
            if math.isfinite(bound):
                ends.append((f"its {side} bound", float(bound)))
            else:
                if x is None:
                    x = np.array([sample_values(sample_key(row)) for row in U.design(inputs, samples, method)])
                ends.append((f"the {'lowest' if side == 'lower' else 'highest'} value sampled", float(pick(x[:, j]))))
        for which, value in ends:
            try:
                load_description(vehicle, parameters=_with_values(settings or {}, (u.name,), (value,)))
            except RailhuntInputError as exc:
                raise RailhuntInputError(f"uncertain parameter '{u.name}' at {value:g} {u.unit} ({which}): {exc}") from None


def check_design(qois, samples: int, method: str, order: int) -> list[str]:
    """The quantities asked for (a comma list or a sequence), checked with the design's size,
    method and order; a mistake is a one-line error."""
    if method not in U.METHODS:
        raise RailhuntInputError(f"the method must be one of {', '.join(U.METHODS)}, got {method!r}")
    if isinstance(qois, str):
        qois = [q.strip() for q in qois.split(",") if q.strip()]
    if not qois:
        raise RailhuntInputError(f"no quantity of interest (known: {', '.join(QOIS)})")
    _qoi_order(qois)
    if isinstance(samples, bool) or not (isinstance(samples, (int, np.integer)) and samples >= 8):
        raise RailhuntInputError(f"the number of samples must be an integer of at least 8, got {samples!r}")
    if method == "saltelli" and samples & (samples - 1):
        raise RailhuntInputError(f"Saltelli's design needs a power of 2 of base samples (its Sobol' sequence), got {samples}")
    if isinstance(order, bool) or not (isinstance(order, (int, np.integer)) and 1 <= order <= 12):
        raise RailhuntInputError(f"the order of the polynomial chaos must be an integer from 1 to 12, got {order!r}")
    return list(dict.fromkeys(qois))


def _flat(tree, prefix=""):
    out = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _fingerprint(desc, names, fixed, qois, options) -> str:
    """Identity of what a sample's result depends on besides its values: the description file's
    text, the parameters' names, the fixed settings, the quantities and their options (files it
    refers to, such as a contact table, are not read)."""
    text = Path(desc.source).read_text(encoding="utf-8") if Path(desc.source).is_file() else desc.source
    # options added later enter only where their quantity is computed: the runs of a study without
    # it keep the fingerprint they had before the option existed
    # (an automatic step, dt None, is the one runs had before dt was an option)
    # (a cold study, warm_start False, is the one runs had before warm starts were an option)
    opts = {k: v for k, v in options.__dict__.items() if LATER_OPTIONS.get(k, qois[0]) in qois
            and not (k == "dt" and v is None) and not (k == "warm_start" and not v)}
    blob = json.dumps({"description": hashlib.sha256(text.encode()).hexdigest(), "names": list(names),
                       "fixed": fixed, "qois": list(qois), "options": opts}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def uncertainty_study(vehicle, inputs, *, qois=("linear",), samples: int = 64, method: str = "pce",
                      order: int = U.DEFAULT_ORDER, options: QoIOptions | None = None, settings: dict | None = None,
                      out_dir=None, scheduler=None, n_workers: int | None = None,
                      progress: Callable | None = None) -> UncertaintyResult:
    """Distribution, quantiles and Sobol' indices of critical speeds over uncertain parameters.

    Parameters
    ----------
    vehicle : str or Path
        A built-in vehicle or a description file.
    inputs : sequence of Uncertain
        The uncertain parameters (names of the description's ``[parameters]``, dotted for
        nested tables; values in SI).
    qois : sequence of str
        Quantities of interest (:data:`QOIS`): "linear", "nonlinear", "onset" (the onset's start:
        ``options.onset_amplitude``, or the pseudo-parameter :data:`START_AMPLITUDE` among ``inputs``).
    samples : int
        "pce": runs (points of the Sobol' sequence); "saltelli": base samples, a power of 2
        (``samples × (D + 2)`` runs).
    method : str
        "pce" or "saltelli" (:mod:`railhunt.dynamics.uncertainty`).
    order : int
        Largest order of the polynomial chaos.
    options : QoIOptions
        How each quantity is computed.
    settings : dict, optional
        Nested values of other parameters, fixed for every sample (``--set``).
    out_dir : path, optional
        Directory of the samples' files (``run_<values>.nc``); a rerun loads them.
    scheduler, n_workers, progress
        As :func:`railhunt.dynamics.sweep.run_sweep` (None: a local Dask cluster; "serial").
    """
    t0 = time.perf_counter()
    options = options or QoIOptions()
    wanted = check_design(qois, samples, method, order)
    run_qois = _qoi_order(wanted)
    desc, inputs = check_inputs(vehicle, list(inputs), settings)
    names = tuple(u.name for u in inputs)
    if START_AMPLITUDE in names and "onset" not in wanted:
        raise RailhuntInputError(f"'{START_AMPLITUDE}' is the onset's start: it needs --qoi onset")
    fixed = copy.deepcopy(settings or {})

    x_design = U.design(inputs, samples, method)
    keys = [sample_key(row) for row in x_design]
    x = np.array([sample_values(k) for k in keys])            # the values each run has
    check_sampled_values(vehicle, inputs, samples, method, fixed)
    unique = list(dict.fromkeys(keys))                        # Saltelli with one input repeats B as AB
    fp = _fingerprint(desc, names, fixed, run_qois, options)
    common = dict(vehicle=str(desc.source), names=names, fixed=fixed, qois=tuple(run_qois), options=options)
    anchor = None
    if options.warm_start and ({"nonlinear", "onset"} & set(run_qois)):
        # the nominal first, cold, in this process: every other sample starts from it
        anchor = _anchor_of_study(out_dir, fp, sample_key([u.centre for u in inputs]), **common).to_dict()
    res = run_sweep(uncertainty_task, unique, out_dir=out_dir, scheduler=scheduler, n_workers=n_workers,
                    progress=progress, dim="sample", fingerprint=fp, anchor=anchor, **common)
    ds = res.dataset
    got = {str(k): i for i, k in enumerate(ds["sample"].values)} if "sample" in ds.coords else {}
    outputs, messages = {}, {}
    for q in wanted:
        vals, msgs = [], []
        for k in keys:
            if k in got:
                vals.append(float(ds[q].values[got[k]]))
                msgs.append(str(ds[f"{q}_message"].values[got[k]]))
            else:
                vals.append(math.nan)
                msgs.append(f"failed: {res.failed.get(k, 'no result')}")
        outputs[q], messages[q] = np.array(vals), msgs
    statistics = {q: U.analyse(inputs, x, outputs[q], method=method, order=order, name=QOIS[q].label,
                               unit=QOIS[q].unit, resolution=QOIS[q].resolution(options)) for q in wanted}
    result = UncertaintyResult(vehicle=desc.name, method=method, inputs=inputs, qois=wanted, x=x, outputs=outputs,
                               messages=messages, statistics=statistics, options=options,
                               computed=len(res.recomputed), loaded=len(res.loaded), failed=dict(res.failed))
    _judge(result)
    result.wall_s = time.perf_counter() - t0
    return result


_RANK = {"ok": 0, "unconverged": 1, "partial": 2, "failed": 3}


def _judge(r: UncertaintyResult) -> None:
    worst = max((s.status for s in r.statistics.values()), key=_RANK.get)
    if r.failed:
        worst = "failed" if not any(s.n_used for s in r.statistics.values()) else max(worst, "partial", key=_RANK.get)
    r.status = worst
    runs = r.x.shape[0]
    parts = [f"{r.status}: {r.vehicle}, {len(r.inputs)} uncertain parameter{'s' if len(r.inputs) > 1 else ''}, "
             f"{runs} runs ({r.method})"]
    if r.failed:
        first = next(iter(r.failed.items()))
        parts.append(f"{len(r.failed)} runs raised, the first ({first[0]}): {first[1]}")
    bad = [s.message for s in r.statistics.values() if s.status != "ok"]
    parts += bad
    r.message = "; ".join(parts)


def _fmt(v) -> str:
    return "" if v is None or not np.isfinite(v) else f"{v:.9g}"


def statistics_csv(result: UncertaintyResult) -> str:
    """One row per quantity: runs, expansion order and error, mean, sd, quantiles (of the
    expansion and of the runs themselves) in the row's unit, first-order and total indices (and
    SALib's with their 95 % half-widths)."""
    names = [u.name for u in result.inputs]
    saltelli = result.method == "saltelli"
    quant = [f"q{int(100 * p):02d}" for p in U.QUANTILES]
    header = (["quantity", "unit", "status", "runs", "runs_with_value", "order", "loo_error [-]", "mean", "sd"] + quant
              + ["sample_mean", "sample_sd"] + [f"sample_{q}" for q in quant]
              + [f"S1_{n} [-]" for n in names] + [f"ST_{n} [-]" for n in names])
    if saltelli:
        header += [f"{k}_{n} [-]" for k in ("salib_S1", "salib_S1_conf", "salib_ST", "salib_ST_conf") for n in names]
    lines = [",".join(header)]
    for q in result.qois:
        s = result.statistics[q]
        row = [q, QOIS[q].unit, s.status, str(s.n_runs), str(s.n_used), str(s.order), _fmt(s.loo_error),
               _fmt(s.mean), _fmt(s.sd)] + [_fmt(v) for v in s.quantiles]
        row += [_fmt(s.sample_mean), _fmt(s.sample_sd)] + [_fmt(v) for v in s.sample_quantiles]
        row += [_fmt(v) for v in s.first_order] + [_fmt(v) for v in s.total]
        if saltelli:
            for arr in (s.salib_first_order, s.salib_first_order_conf, s.salib_total, s.salib_total_conf):
                row += [_fmt(v) for v in arr]
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def convergence_csv(result: UncertaintyResult) -> str:
    """One row per quantity and level (the first N/8, N/4, N/2, N runs): the expansion's order,
    mean, sd and quantiles in the row's unit, and the indices."""
    names = [u.name for u in result.inputs]
    saltelli = result.method == "saltelli"
    header = (["quantity", "unit", "runs", "order", "mean", "sd"] + [f"q{int(100 * p):02d}" for p in U.QUANTILES]
              + [f"S1_{n} [-]" for n in names] + [f"ST_{n} [-]" for n in names]
              + ([f"salib_ST_{n} [-]" for n in names] if saltelli else []))
    lines = [",".join(header)]
    for q in result.qois:
        s = result.statistics[q]
        for k, n in enumerate(s.levels):
            row = [q, QOIS[q].unit, str(int(n)), str(int(s.level_order[k])), _fmt(s.level_mean[k]), _fmt(s.level_sd[k])]
            row += [_fmt(v) for v in s.level_quantiles[k]] + [_fmt(v) for v in s.level_first_order[k]]
            row += [_fmt(v) for v in s.level_total[k]]
            if saltelli:
                row += [_fmt(v) for v in s.level_salib_total[k]]
            lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def summary(result: UncertaintyResult) -> dict:
    """The study's numbers as a JSON-ready dict."""
    out = {"vehicle": result.vehicle, "method": result.method, "status": result.status, "message": result.message,
           "runs": int(result.x.shape[0]), "computed": result.computed, "loaded": result.loaded,
           "wall_s": result.wall_s, "options": result.options.__dict__,
           "inputs": {u.name: u.to_dict() for u in result.inputs}, "quantities": {}}
    for q in result.qois:
        s = result.statistics[q]
        d = {"label": QOIS[q].label, "unit": QOIS[q].unit, "status": s.status, "message": s.message,
             "runs_with_value": s.n_used, "order": s.order, "loo_error": s.loo_error, "mean": s.mean, "sd": s.sd,
             "quantiles": dict(zip([f"q{int(100 * p):02d}" for p in U.QUANTILES], map(float, s.quantiles))),
             "sample_mean": s.sample_mean, "sample_sd": s.sample_sd,
             "sample_quantiles": dict(zip([f"q{int(100 * p):02d}" for p in U.QUANTILES],
                                          map(float, s.sample_quantiles))),
             "first_order": dict(zip(s.parameters, map(float, s.first_order))),
             "total": dict(zip(s.parameters, map(float, s.total)))}
        # runs stable up to the end of the speed range searched: a value above it, not none
        censored = [m.startswith("stable") for m in result.messages[q]]
        if any(censored):
            y = result.outputs[q]
            vals = np.concatenate([y[np.isfinite(y)], np.full(sum(censored), np.inf)])
            d["censored_runs"] = int(sum(censored))
            d["censored_above"] = result.options.v_hi
            d["sample_quantiles_censored"] = {f"q{int(100 * p):02d}": float(np.quantile(vals, p, method="inverted_cdf"))
                                              for p in U.QUANTILES}
        if s.salib_total is not None:
            d["salib_first_order"] = dict(zip(s.parameters, map(float, s.salib_first_order)))
            d["salib_total"] = dict(zip(s.parameters, map(float, s.salib_total)))
            d["salib_total_conf"] = dict(zip(s.parameters, map(float, s.salib_total_conf)))
        out["quantities"][q] = d
    return out
