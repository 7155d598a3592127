"""One time-domain run of any assembled vehicle (the Y25 among them): :func:`simulate_vehicle`
and its :class:`SimulationResult`, whose outputs are read through :mod:`railhunt.studies.outputs`.

The run settles the vehicle in its static equilibrium at its speed, perturbs it (a lateral
displacement of every wheelset on its rails) or starts from a given state, and integrates in
chunks of simulated time (:mod:`railhunt.studies.chunked_run`), so that a progress callback can be
called and a checkpoint written between chunks (a long run resumes from its checkpoint). A run
that leaves the physical range (derailment, an unloaded wheel, a non-finite state) stops and says
when and where; its data up to that moment are kept, and never contain NaN.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railhunt.errors import RailhuntInputError, positive_values  # noqa: F401 (the studies import it from here)
from railhunt import __version__
from railhunt.fileio import jsonable, write_csv_atomic, write_netcdf_atomic, write_text_atomic
from railhunt.text import kmh
from railhunt.studies.outputs import OutputLayout, from_model, y25_layout
from railhunt.run_status import reached_end
from railhunt.vehicle import kernel as K
from railhunt.vehicle import layout as L
from railhunt.vehicle.layout import BODIES, body_of_state  # noqa: F401 (the studies' names for them)
from railhunt.vehicle.parameters import WagonParameters, to_dict

PRIMARY_LABELS = tuple(f"wheelset{i + 1}_{s}_{d}" for i in range(4) for s in L.SIDES for d in L.DIRECTIONS)

#: Oscillation amplitude [m] (half the peak-to-peak lateral motion of a wheelset) above which a run
#: oscillates (hunts): the one threshold of every vehicle (railhunt.studies.hunting_threshold).
from railhunt.studies.hunting_threshold import HUNTING_THRESHOLD  # noqa: E402
#: Default sampling of the saved history [s] (200 Hz).
OUTPUT_INTERVAL = 5e-3


def _finite_positive(name, value, unit):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise RailhuntInputError(f"{name} must be a number [{unit}], got {value!r}") from None
    if not math.isfinite(v):
        raise RailhuntInputError(f"{name} must be finite [{unit}], got {value!r}")
    if v <= 0.0:
        raise RailhuntInputError(f"{name} must be > 0 [{unit}], got {v:g}")
    return v


@dataclass
class SimulationResult:
    """Outcome of a time-domain run of any :class:`~railhunt.vehicle.model.VehicleModel`
    (:func:`simulate_vehicle`).

    Attributes
    ----------
    t : ndarray (n,)
        Output times [s].
    states : ndarray (n, n_state)
        States (``layout.states`` gives names and units).
    aux : ndarray (n, n_aux)
        The kernel's auxiliary outputs: wheel forces, suspension displacements and forces, ...
        (``layout`` says where each is).
    status : str
        "ok", or "derailed", "wheel_unloaded", "diverged" when the run stopped early.
    message : str
        One line: what happened, when and where.
    params : WagonParameters or None
        The Y25's parameters (None for a described vehicle: ``layout.parameters`` holds its values).
    stop : dict or None
        Where a stopped run stopped: ``time_s`` [s], ``body`` (e.g. "wheelset3"), ``where``
        (e.g. "right wheel"), ``quantity`` (e.g. "normal force") and its ``value`` in ``unit``;
        None for a run that reached its end.
    resumed_from : float
        Simulated time [s] at which this run took over from a checkpoint (0: from the start).
    layout : OutputLayout
        Where each output is (:mod:`railhunt.studies.outputs`); default the Y25's.
    """

    t: np.ndarray
    states: np.ndarray
    aux: np.ndarray
    status: str
    message: str
    speed_t: np.ndarray
    speed_v: np.ndarray
    static_state: np.ndarray
    static_aux: np.ndarray
    params: WagonParameters | None
    method: str
    options: dict
    wall_s: float
    n_steps: int = 0
    n_rhs: int = 0
    tmat: np.ndarray = field(default=None, repr=False)
    flange_angle: float = math.nan          # [rad], the largest contact angle of the contact table
    stop: dict | None = None
    resumed_from: float = 0.0
    layout: OutputLayout | None = field(default=None, repr=False)

    def __post_init__(self):
        if self.layout is None:         # a result made without a model: the Y25's layout
            formulation = self.params.contact.formulation if self.params is not None else "rigid"
            self.layout = y25_layout(formulation, self.tmat, self.flange_angle,
                                     to_dict(self.params) if self.params is not None else None)

    @property
    def success(self) -> bool:
        """The run reached its end ("ok"; "warning": it did, but its automatic step's accuracy is
        not shown, as the message says)."""
        return reached_end(self.status)

    @property
    def simulated_s(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second [-] (of the time this call computed: a resumed
        run's checkpoint does not count)."""
        computed = self.simulated_s - self.resumed_from
        return computed / self.wall_s if self.wall_s > 0 else math.inf

    @property
    def speed(self) -> np.ndarray:
        """Vehicle speed at the output times [m/s]."""
        return self.aux[:, self.layout.speed_aux]

    @property
    def bodies(self) -> tuple:
        """The bodies with a lateral position: wheelsets first (``BODIES`` for the Y25)."""
        return self.layout.bodies

    @property
    def wheelsets(self) -> tuple:
        return self.layout.wheelsets

    def lateral(self, body: str) -> np.ndarray:
        """Lateral displacement of a body (:attr:`bodies`) at the output times [m]."""
        return self.layout.lateral(self.states, body)

    def wheel(self, quantity: str) -> np.ndarray:
        """A per-wheel auxiliary quantity (``layout.WHEEL_AUX``), shape (n, n_wheels)."""
        return self.aux[:, self.layout.wheel_aux[:, L.WHEEL_AUX.index(quantity)]]

    def primary(self, quantity: str) -> np.ndarray:
        """Primary-suspension ``"displacement"`` [m] or ``"force"`` [N] of the elements at the
        wheelsets, shape (n, n_primary) (the Y25: 24, wheelset, side, direction)."""
        return self.elements("primary", quantity)

    def elements(self, group: str, quantity: str) -> np.ndarray:
        """``"displacement"`` [m] or ``"force"`` [N] of the recorded elements of a group ("primary"
        or "secondary"), shape (n, n_elements)."""
        return self.aux[:, [getattr(e, quantity) for e in self.layout.group(group)]]

    def window(self, last: float = 5.0) -> np.ndarray:
        """Boolean mask of the last ``last`` seconds (the whole run when it is shorter)."""
        return self.t >= self.t[-1] - last

    def amplitudes(self, last: float = 5.0) -> dict[str, float]:
        """max |y| over the last ``last`` seconds per body [m]."""
        w = self.window(last)
        return {b: float(np.max(np.abs(self.lateral(b)[w]))) for b in self.bodies}

    def oscillation_amplitudes(self, last: float = 5.0) -> dict[str, float]:
        """Half the peak-to-peak lateral motion over the last ``last`` seconds per body [m]
        (without the offset at which dry friction may hold a body)."""
        w = self.window(last)
        return {b: float(0.5 * np.ptp(self.lateral(b)[w])) for b in self.bodies}

    def offsets(self, last: float = 5.0) -> dict[str, float]:
        """Centre of the lateral motion over the last ``last`` seconds per body, ½(max + min) [m]:
        where dry friction holds a body that does not oscillate (max |y| = |offset| + oscillation)."""
        w = self.window(last)
        return {b: float(0.5 * (np.max(self.lateral(b)[w]) + np.min(self.lateral(b)[w]))) for b in self.bodies}

    def oscillates(self, last: float = 5.0) -> bool:
        """Whether a wheelset oscillates over the last seconds (half peak-to-peak > HUNTING_THRESHOLD)."""
        osc = self.oscillation_amplitudes(last)
        return self.success and max(osc[w] for w in self.wheelsets) > HUNTING_THRESHOLD

    def dominant_frequency(self, body: str | None = None, last: float = 5.0,
                           min_amplitude: float = HUNTING_THRESHOLD):
        """Dominant frequency of a body's lateral motion over the last seconds [Hz] (Welch), or None
        when the body does not oscillate (half its peak-to-peak motion below ``min_amplitude`` [m]).
        Default body: ``layout.frequency_body`` (the rearmost bogie frame; the Y25's bogie 2).

        A stopped run's last sample is at the stop time, off the output grid; the spectrum
        uses the uniformly spaced samples before it."""
        from railhunt.dynamics.spectrum import dominant_frequency

        body = body or self.layout.frequency_body
        w = self.window(last)
        if self.stop is not None and self.t.size > 2:
            w[-1] = False
        y = self.lateral(body)[w]
        if y.size < 16 or 0.5 * np.ptp(y) < min_amplitude:
            return None
        return float(dominant_frequency(self.t[w], y, min_frequency_hz=0.2).frequency_hz)

    # -- running safety (railhunt.studies.safety) ---------------------------------------------
    @property
    def sliding_length(self) -> float:
        """Length of track over which Y/Q and ΣY are averaged for their limits (EN 14363) [m]
        (:data:`~railhunt.studies.safety.SLIDING_LENGTH`), so that a figure of the run needs no study."""
        from railhunt.studies import safety

        return safety.SLIDING_LENGTH

    @property
    def light_wheel_fraction(self) -> float:
        """Fraction of its static vertical force below which a wheel's Y/Q is left out [-]
        (:data:`~railhunt.studies.safety.LIGHT_WHEEL_FRACTION`), for the figure of the run."""
        from railhunt.studies import safety

        return safety.LIGHT_WHEEL_FRACTION

    def static_wheel_load(self) -> float:
        """Mean static vertical wheel force Q0 [N] (half the mean static axle load)."""
        return float(np.mean(self.static_wheel_loads()))

    def loaded_wheels(self) -> np.ndarray:
        """Per sample and wheel (n, n_wheels): whether the wheel carries at least
        :data:`~railhunt.studies.safety.LIGHT_WHEEL_FRACTION` of its static vertical force."""
        from railhunt.studies import safety

        return safety.loaded(self.wheel("vertical_force"), self.static_wheel_loads())

    def y_over_q(self, length: float | None = None) -> np.ndarray:
        """Derailment quotient per wheel (n, n_wheels) [-], positive when the rail pushes the wheel
        towards the track centre (:func:`~railhunt.studies.safety.guiding_y_over_q`; NaN where
        Q ≤ 0). With ``length`` [m] its sliding mean over that much track (EN 14363: 2 m), taken
        over the samples where the wheel is loaded (:meth:`loaded_wheels`); NaN where the window
        holds none."""
        from railhunt.studies import safety

        yq = safety.guiding_y_over_q(self.wheel("lateral_force"), self.wheel("vertical_force"))
        if length is None:
            return yq
        return safety.sliding_mean_over_distance(self.t, self.speed, np.where(self.loaded_wheels(), yq, np.nan),
                                                 length)

    def track_shifting_force(self, length: float | None = 2.0) -> np.ndarray:
        """ΣY per wheelset (n, n_wheelsets) [N], the sum of its wheels' Y (track frame, positive
        towards the left rail), as a sliding mean over ``length`` metres of track (EN 14363: 2 m;
        None: at each sample)."""
        from railhunt.studies import safety

        sy = safety.axle_sum(self.wheel("lateral_force"))
        return sy if length is None else safety.sliding_mean_over_distance(self.t, self.speed, sy, length)

    def lateral_velocity(self, body: str) -> np.ndarray:
        """Lateral velocity of a body (:attr:`bodies`) at the output times [m/s]."""
        return self.layout.lateral_velocity(self.states, body)

    def lateral_acceleration(self, body: str) -> np.ndarray:
        """Lateral acceleration of a body (centre of mass) [m/s²], from the saved velocity
        (:func:`~railhunt.studies.safety.lateral_acceleration`)."""
        from railhunt.studies import safety

        return safety.lateral_acceleration(self.t, self.lateral_velocity(body))

    def safety(self, last: float | None = 5.0, category: str | None = None) -> dict:
        """Largest running-safety values over the last ``last`` seconds (None: the whole run), with
        their limits: Y/Q (instantaneous and 2 m mean) against Nadal, |ΣY|_2m against Prud'homme,
        the bogie-frame and carbody lateral accelerations. Keys carry their units.

        Y/Q counts only where the wheel is loaded (Q ≥ 5 % of its static value,
        :data:`~railhunt.studies.safety.LIGHT_WHEEL_FRACTION`): the quotient of a nearly unloaded
        wheel grows without bound and is not a derailment quotient. How many wheel samples were
        left out, and how many had no load at all (Y/Q undefined), is in the dict. ``category``
        (default the vehicle's, ``layout.category``) sets Prud'homme's α."""
        from railhunt.studies import safety

        lay = self.layout
        category = category or lay.category
        w = self.window(last) if last is not None else np.ones(self.t.size, dtype=bool)
        q0 = self.static_wheel_load()
        alpha = safety.PRUDHOMME_ALPHA[category]
        labels = lay.wheel_labels
        q = self.wheel("vertical_force")[w]
        loaded = self.loaded_wheels()[w]
        yq = np.where(loaded, self.y_over_q()[w], np.nan)
        yq2 = self.y_over_q(safety.SLIDING_LENGTH)[w]
        sy2 = np.abs(self.track_shifting_force(safety.SLIDING_LENGTH)[w])
        t = self.t[w]

        def peak(a, names):
            """(largest value, its column's name, its time [s]); NaN, None, None without a finite value."""
            if not a.size or not np.any(np.isfinite(a)):
                return math.nan, None, None
            k, j = np.unravel_index(int(np.nanargmax(a)), a.shape)
            return float(a[k, j]), names[j], float(t[k])

        def top(bodies):
            vals = [float(np.max(np.abs(self.lateral_acceleration(b)[w]))) if np.any(w) else math.nan for b in bodies]
            return max(vals) if vals else math.nan

        yq_max, yq_wheel, yq_time = peak(yq, labels)
        yq2_max, yq2_wheel, _ = peak(yq2, labels)
        sy_max, sy_axle, sy_time = peak(sy2, list(lay.wheelsets))
        notes = []
        if not math.isfinite(lay.flange_angle):
            notes.append("no flange angle (a conical contact has no flange): no Nadal limit")
        if not lay.frames:
            notes.append("no bogie frames")
        if not lay.carbodies:
            notes.append("no carbody")
        unloaded = int(np.count_nonzero(~(q > 0)))
        light = int(np.count_nonzero((q > 0) & ~loaded))
        if unloaded or light:
            notes.append(f"Y/Q left out for {unloaded + light} of {q.size} wheel samples: {unloaded} with no load "
                         f"(Q <= 0, Y/Q undefined), {light} with Q below {100 * safety.LIGHT_WHEEL_FRACTION:g} % "
                         "of the wheel's static load")
        return {
            "window_s": None if last is None else float(last),
            "y_over_q_max": yq_max,
            "y_over_q_max_wheel": yq_wheel,
            "y_over_q_max_time_s": yq_time,
            "y_over_q_2m_max": yq2_max,
            "y_over_q_2m_max_wheel": yq2_wheel,
            "y_over_q_rule": (f"Y/Q counted where the wheel's Q >= {100 * safety.LIGHT_WHEEL_FRACTION:g} % of its "
                              "static Q; the 2 m mean over those samples"),
            "wheel_samples": int(q.size),
            "unloaded_wheel_samples": unloaded,
            "light_wheel_samples": light,
            "y_over_q_2m_nan_samples": int(np.count_nonzero(np.isnan(yq2))),
            "nadal_limit": float(safety.nadal_limit(lay.flange_angle, safety.NADAL_MU)),
            "flange_angle_deg": float(np.degrees(lay.flange_angle)),
            "nadal_mu": safety.NADAL_MU,
            "track_shifting_force_2m_max_N": sy_max,
            "track_shifting_force_2m_max_wheelset": sy_axle,
            "track_shifting_force_2m_max_time_s": sy_time,
            "prudhomme_limit_N": float(safety.prudhomme_limit(q0, alpha)),
            "prudhomme_alpha": alpha,
            "vehicle_category": category,
            "static_wheel_load_N": q0,
            "bogie_lateral_acceleration_max_m_s2": top(lay.frames),
            "carbody_lateral_acceleration_max_m_s2": top(lay.carbodies),
            "lateral_acceleration_max_m_s2": {b: top([b]) for b in lay.frames + lay.carbodies},
            "notes": notes,
        }

    def static_wheel_loads(self) -> list[float]:
        """Vertical wheel loads Q of the wheels after settling [N], in wheel order."""
        k = L.WHEEL_AUX.index("vertical_force")
        return [float(v) for v in self.static_aux[self.layout.wheel_aux[:, k]]]

    @property
    def dt(self):
        """The integration step [s] (given or automatic); None for dopri5."""
        d = self.options.get("dt")
        return float(d) if isinstance(d, (int, float)) else None

    def summary(self) -> dict:
        """The run's key figures (what ``summary.json`` holds)."""
        return {
            "vehicle": self.layout.vehicle,
            "status": self.status,
            "message": self.message,
            "max_abs_y_last5s_m": self.amplitudes(5.0),
            "oscillation_last5s_m": self.oscillation_amplitudes(5.0),
            "offset_last5s_m": self.offsets(5.0),
            # a stopped run ends in the motion that stopped it, not in a steady state (oscillates()
            # is False for it)
            "dominant_frequency_hz": self.dominant_frequency() if self.oscillates(5.0) else None,
            "dominant_frequency_body": self.layout.frequency_body,
            "stop": self.stop,
            "resumed_from_s": self.resumed_from,
            "static_wheel_loads_N": self.static_wheel_loads(),
            "safety_last5s": self.safety(5.0),
            "safety_whole_run": self.safety(None),
            "simulated_s": self.simulated_s,
            "wall_s": self.wall_s,
            "realtime_factor": self.realtime_factor,
            "method": self.method,
            "options": self.options,
            "dt_s": self.dt,
            # how the step was chosen and whether its accuracy was shown (studies.step)
            "step": step.to_dict() if (step := getattr(self, "step", None)) is not None else None,
            "start_speed_m_s": float(self.speed_v[0]),
            "start_speed_km_h": kmh(self.speed_v[0]),
            "output_rate_hz": float(1.0 / np.median(np.diff(self.t))) if self.t.size > 1 else None,
        }

    def to_xarray(self):
        """All outputs as an :class:`xarray.Dataset` with names, units and descriptions."""
        import xarray as xr

        lay = self.layout
        # the states in one constructor: a Dataset merges on every item set (0.09 s for 110 states)
        states = {name: ("time", self.states[:, k], {"units": unit, "long_name": doc})
                  for k, (name, unit, doc) in enumerate(lay.states)}
        states.update({name: ("time", self.states[:, idx] @ coef, {"units": unit, "long_name": doc})
                       for name, unit, doc, idx, coef in lay.derived})
        ds = xr.Dataset(states, coords={"time": ("time", self.t, {"units": "s", "long_name": "time"}),
                                        "wheel": ("wheel", lay.wheel_labels)})
        for name, unit in zip(L.WHEEL_AUX, L.WHEEL_AUX_UNITS):
            ds[name] = (("time", "wheel"), self.wheel(name),
                        {"units": unit, "long_name": _WHEEL_WORDS.get(name, f"wheel {name.replace('_', ' ')}")})
        ds["lateral_force"].attrs.update(long_name="Y, lateral force of the rail on the wheel (normal + creep)",
                                         sign_convention="track frame, positive towards the left rail: a wheel "
                                                         "pressed against its rail has Y < 0 on the left, > 0 on the right")
        ds["vertical_force"].attrs.update(long_name="Q, vertical force of the rail on the wheel (normal + creep)",
                                          sign_convention="positive upwards (a loaded wheel has Q > 0)")
        self._safety_variables(ds)
        for group in ("primary", "secondary"):
            els = lay.group(group)
            if not els:
                continue
            dim = f"{group}_element"
            ds.coords[dim] = (dim, [e.name for e in els])
            ds.coords[f"{dim}_kind"] = (dim, [e.kind for e in els])
            ds.coords[f"{dim}_direction"] = (dim, [e.direction for e in els])
            where = "at the wheelsets" if group == "primary" else "between the other bodies"
            for name, unit in (("displacement", "m"), ("force", "N")):
                ds[f"{group}_{name}"] = (("time", dim), self.elements(group, name), {
                    "units": unit, "long_name": f"{group} suspension element {name} ({where})",
                    "sign_convention": "displacement: the second body's point relative to the first's, along "
                                       "the element's direction; force: acts as +f on the first body, -f on the "
                                       "second (a spring pulls them back together)"})
        if lay.pivots:
            ds.coords["pivot"] = ("pivot", [n for n, _ in lay.pivots])
            ds["pivot_load"] = (("time", "pivot"), self.aux[:, [k for _, k in lay.pivots]],
                                {"units": "N", "long_name": "vertical centre-pivot load"})
        if lay.bearers:
            ds.coords["bearer"] = ("bearer", [n for n, _ in lay.bearers])
            ds["side_bearer_load"] = (("time", "bearer"), self.aux[:, [k for _, k in lay.bearers]],
                                      {"units": "N", "long_name": "side-bearer vertical load"})
        ds["speed"] = ("time", self.speed, {"units": "m/s", "long_name": "vehicle speed"})
        summ = self.summary()
        params = to_dict(self.params) if self.params is not None else lay.parameters
        ds.attrs.update(railhunt_version=__version__, vehicle=lay.vehicle, description=lay.source,
                        status=self.status, message=self.message, method=self.method,
                        options=json.dumps(self.options), parameters=json.dumps(params, default=str),
                        realtime_factor=float(self.realtime_factor), wall_s=float(self.wall_s),
                        title="railhunt simulation", summary=json.dumps(summ))
        return ds

    def _safety_variables(self, ds) -> None:
        """Y/Q, ΣY and lateral accelerations, with the limits and conventions in the attributes."""
        from railhunt.studies import safety

        lay = self.layout
        sf = self.safety(None)
        ds.coords["axle"] = ("axle", list(lay.wheelsets))
        conv = ("−Y/Q on left wheels, +Y/Q on right wheels: positive when the rail pushes the wheel "
                "towards the track centre")
        nadal = dict(nadal_limit=sf["nadal_limit"], flange_angle_deg=sf["flange_angle_deg"], nadal_mu=safety.NADAL_MU,
                     limit_source="Nadal (tan γ − μ)/(1 + μ tan γ); γ the largest contact angle of the contact "
                                  "table, μ = 0.36 as behind EN 14363's limit 1.2")
        ds["y_over_q"] = (("time", "wheel"), self.y_over_q(),
                          {"units": "1", "long_name": "derailment quotient Y/Q (NaN where Q <= 0)",
                           "sign_convention": conv, **nadal})
        ds["y_over_q_2m"] = (("time", "wheel"), self.y_over_q(safety.SLIDING_LENGTH),
                             {"units": "1", "long_name": "Y/Q, sliding mean over 2 m of track (EN 14363)",
                              "sign_convention": conv, "rule": sf["y_over_q_rule"], **nadal})
        sy = dict(sign_convention="track frame, positive towards the left rail (force of the rails on the wheelset)",
                  prudhomme_limit_N=sf["prudhomme_limit_N"], prudhomme_alpha=sf["prudhomme_alpha"],
                  vehicle_category=sf["vehicle_category"], static_wheel_load_N=sf["static_wheel_load_N"],
                  limit_source="Prud'homme, EN 14363 §7.5 / UIC 518: α (10 + 2 Q0/3) kN, Q0 the static wheel "
                               "force [kN], α = 0.85 for freight wagons, 1 for other vehicles")
        ds["track_shifting_force"] = (("time", "axle"), self.track_shifting_force(None),
                                      {"units": "N", "long_name": "ΣY per wheelset (left + right wheel)", **sy})
        ds["track_shifting_force_2m"] = (
            ("time", "axle"), self.track_shifting_force(safety.SLIDING_LENGTH),
            {"units": "N", "long_name": "ΣY per wheelset (left + right wheel), sliding mean over 2 m of track", **sy})
        acc = {"units": "m/s2", "sign_convention": "positive towards the left rail"}
        if lay.frames:
            ds.coords["bogie"] = ("bogie", list(lay.frames))
            ds["bogie_lateral_acceleration"] = (
                ("time", "bogie"), np.column_stack([self.lateral_acceleration(b) for b in lay.frames]),
                {**acc, "long_name": "bogie-frame lateral acceleration at its centre of mass (unfiltered)"})
        doc = "carbody lateral acceleration at its centre of mass (unfiltered)"
        if len(lay.carbodies) == 1:
            ds["carbody_lateral_acceleration"] = ("time", self.lateral_acceleration(lay.carbodies[0]),
                                                  {**acc, "long_name": doc})
        elif lay.carbodies:
            ds.coords["carbody"] = ("carbody", list(lay.carbodies))
            ds["carbody_lateral_acceleration"] = (
                ("time", "carbody"), np.column_stack([self.lateral_acceleration(b) for b in lay.carbodies]),
                {**acc, "long_name": doc})

    def figures(self) -> dict:
        """The figures of this run (:data:`FIGURES`): the primary loops only for a vehicle with
        Kolsch elements at its wheelsets."""
        return {k: v for k, v in FIGURES.items() if k != "loops" or self.layout.has_kolsch_primaries}

    def plot(self, kind: str = "lateral", **kwargs):
        """Draw the run (``kind`` = "lateral", "phase", "loops" or "safety"); see :mod:`railhunt.plots.vehicle`."""
        from railhunt.plots import vehicle as plots_vehicle

        return plots_vehicle.plot_simulation(self, kind=kind, **kwargs)

    def save(self, out_dir, plots: bool = True, csv: bool = True) -> Path:
        """Write ``result.nc``, ``result.csv`` (the time histories, one column per quantity with its
        unit), ``summary.json`` and the plots (:meth:`figures`) into ``out_dir`` (atomically)."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        ds = self.to_xarray()
        write_netcdf_atomic(ds, out / "result.nc")
        if csv:
            write_csv_atomic(ds, out / "result.csv")
        write_text_atomic(out / "summary.json", json.dumps(jsonable(self.summary()), indent=2))
        if plots:
            from railhunt.plots import vehicle as plots_vehicle

            for kind, fname in self.figures().items():
                fig = plots_vehicle.plot_simulation(self, kind=kind)
                plots_vehicle.save_figure(fig, out / fname)
        return out


#: Long names of the per-wheel outputs in result.nc.
_WHEEL_WORDS = {"normal_force": "normal force of the contact", "creep_force_x": "longitudinal creep force (contact frame)",
                "creep_force_y": "lateral creep force (contact frame)", "spin_moment": "spin creep moment",
                "creepage_x": "longitudinal creepage", "creepage_y": "lateral creepage", "creepage_spin": "spin creepage",
                "normal_yaw_moment": "yaw moment of the normal force about the wheelset centre"}


#: Figures of :meth:`SimulationResult.save`: kind → file name.
FIGURES = {"lateral": "lateral.png", "phase": "phase_portrait.png", "loops": "primary_loops.png",
           "safety": "safety.png"}


def _stop_message(code: int, t_stop: float, x, layout: OutputLayout) -> tuple[str, str, dict]:
    """Status, one-line message and the ``stop`` record (when, which body, which quantity)."""
    from railhunt.text import body_name

    if code >= K.STOP_WHEEL_UNLOADED:
        w = code - K.STOP_WHEEL_UNLOADED
        body, side = layout.wheelsets[w // 2], L.SIDES[w % 2]
        stop = dict(time_s=float(t_stop), body=body, where=f"{side} wheel", quantity="normal force",
                    value=0.0, unit="N")
        y = layout.lateral(np.asarray(x, dtype=float)[None, :], body)[0]
        return "wheel_unloaded", (f"wheel unloaded: {body_name(body)} {side} wheel normal force <= 0 N "
                                  f"at t = {t_stop:.4f} s (wheelset lateral {1e3 * y:.2f} mm)"), stop
    if code >= K.STOP_DERAILED:
        i = code - K.STOP_DERAILED
        body = layout.wheelsets[i]
        y_mm = 1e3 * float(layout.lateral(np.asarray(x, dtype=float)[None, :], body)[0])
        stop = dict(time_s=float(t_stop), body=body, where="", quantity="lateral displacement",
                    value=y_mm, unit="mm")
        return "derailed", (f"derailed: {body_name(body)} lateral displacement {y_mm:.2f} mm beyond "
                            f"the contact table (±{1e3 * layout.derailment_limits[i]:.2f} mm) at t = {t_stop:.4f} s"), stop
    names = layout.states
    k = int(np.argmax(np.abs(np.where(np.isfinite(x), x, 0.0))))
    stop = dict(time_s=float(t_stop), body=body_of_state(names[k][0]), where="", quantity=names[k][0],
                value=float(x[k]), unit=names[k][1])
    return "diverged", (f"diverged: non-finite state at t = {t_stop:.4f} s; the largest state before was "
                        f"{names[k][0]} = {x[k]:.4g} {names[k][1]}"), stop


def simulate_vehicle(model, speed: float, duration: float, *, perturb_y: float = 0.005, method: str = "auto",
                     dt: float | None = None, rtol: float | None = None, atol: float | None = None,
                     output_interval: float = OUTPUT_INTERVAL, curve=None, progress=None, checkpoint=None,
                     resume: str = "auto", chunk: float = 1.0, check_step: bool = True, x0=None) -> SimulationResult:
    """Simulate any assembled vehicle (the Y25's :class:`~railhunt.vehicle.wagon.WagonModel`
    included) at constant speed on its track (straight and ideal by default): the run of
    ``railhunt simulate`` and of every speed of ``railhunt sweep``.

    The run starts from the static equilibrium with every wheelset moved laterally by
    ``perturb_y`` on its rails (:meth:`~railhunt.vehicle.model.VehicleModel.place_wheelsets`), or
    from a given state ``x0``, and is integrated in chunks (:func:`railhunt.studies.chunked_run.run_in_chunks`: progress,
    checkpoints, resuming).

    Parameters
    ----------
    model : VehicleModel
    speed : float
        Forward speed [m/s].
    duration : float
        Simulated time [s].
    perturb_y : float
        Initial lateral displacement of every wheelset [m], inside its contact table.
    method : {"auto", "rk4_split", "rk4", "dopri5"}
        "auto": RK4 with the dry friction solved at the end of every step, at ``dt`` or at the
        automatic step, sized and checked by step doubling (its :class:`~railhunt.studies.step.StepChoice`
        is ``result.step``; the message says when its accuracy is not shown). "rk4": RK4 on the
        whole right-hand side at a given ``dt``. "dopri5": adaptive, error-controlled (``rtol``, ``atol``).
    dt : float, optional
        Fixed step [s], a whole fraction of ``output_interval``; default automatic.
    rtol, atol : float, optional
        Tolerances of "dopri5" [-], [state units] (default 1e-6, 1e-9).
    output_interval : float
        Spacing of the saved samples [s].
    curve : (float, float), optional
        (radius [m], cant [rad]) of a curve without end to run in (docs/curves.md).
    progress : callable, optional
        ``progress(t_done, duration)`` after every chunk.
    checkpoint : path, optional
        A file the run saves itself to after every chunk; a run with the same vehicle, start and
        options resumes from it (``resume="require"``: it must).
    check_step : bool
        Refuse a given ``dt`` above RK4's stability limit at the static equilibrium.
    x0 : array_like, optional
        Initial state (``model.n_state`` values, e.g. a state on a cycle; ``perturb_y`` is then not
        used). The automatic step is then sized without it: one instant of a flange impact says
        little of the step its cycle needs (:func:`railhunt.studies.vehicle_hunting.choose_step`);
        the step-doubling check runs from it.
    """
    from railhunt.studies import chunked_run as C
    from railhunt.studies import vehicle_hunting as H

    if curve is not None:
        model.set_track(curve_radius=curve[0], cant=curve[1])

    speed = _finite_positive("speed", speed, "m/s")
    duration = _finite_positive("duration", duration, "s")
    output_interval = _finite_positive("output interval", output_interval, "s")
    if dt is not None:
        dt = _finite_positive("time step dt", dt, "s")
    lim = min(model.derailment_limit(i) for i in range(model.n_wheelsets))
    if not (math.isfinite(perturb_y) and abs(perturb_y) < lim):
        raise RailhuntInputError(f"the perturbation must be smaller than {1e3 * lim:g} mm in size (the contact table's "
                                 f"half range), got {1e3 * perturb_y:g} mm")
    C.scheme(model, method)             # an unknown method before any work
    layout = from_model(model)
    static = model.static_equilibrium(speed=speed)
    static_aux = model.auxiliary(0.0, static, speed)
    given = x0 is not None
    if given:
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (model.n_state,) or not np.all(np.isfinite(x0)):
            raise RailhuntInputError(f"the initial state must be {model.n_state} finite values ({model.name}), "
                                     f"got shape {x0.shape}")
    else:
        x0 = model.place_wheelsets(static, perturb_y)
    r = C.run_in_chunks(model, speed, duration, x0, method=method, dt=dt, rtol=rtol, atol=atol,
                        output_interval=output_interval, chunk=chunk, progress=progress, checkpoint=checkpoint,
                        resume=resume, check_step=check_step, stop_reasons=H.stop_reasons(model),
                        size_at_start=not given)
    t, x = r.t, r.x
    args = model.args([0.0], [speed])
    aux = np.empty((t.size, len(model.assembly.aux_names)))
    model.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
    K.auxiliary_history(t, np.ascontiguousarray(x), args, aux)
    status, message, stop = "ok", f"ok: {duration:g} s simulated at {speed:g} m/s", None
    if r.status != "ok":
        last = x[-1] if x.shape[0] else x0
        if r.status_code > 0 or r.status == "nonfinite":
            status, message, stop = _stop_message(r.status_code if r.status_code > 0 else -1, r.t_stop, last, layout)
        else:
            status, message = "diverged", f"diverged: {r.message}"
    if r.step is not None and r.step.rule == "automatic" and not r.step.shown and status == "ok":
        status, message = "warning", f"warning: {message[4:]}; {r.step.note()}"
    shown_at_end = r.extra.get("end_check_passed")
    if shown_at_end is False and reached_end(status):
        status = "warning"
        message = (f"{message}; the step's accuracy on the settled motion is not shown: {r.options['end_check']}"
                   if message.startswith("warning") else
                   f"warning: {message[4:]}; the step's accuracy on the settled motion is not shown: "
                   f"{r.options['end_check']}")
    res = SimulationResult(t=t, states=x, aux=aux, status=status, message=message, speed_t=np.array([0.0]),
                           speed_v=np.array([speed]), static_state=static, static_aux=static_aux,
                           params=getattr(model, "params", None), method=r.method, options=r.options,
                           wall_s=r.wall_s, n_steps=r.n_steps, n_rhs=r.n_rhs, tmat=getattr(model, "tmat", None),
                           stop=stop, resumed_from=r.resumed_from, flange_angle=layout.flange_angle, layout=layout)
    res.step = r.step
    res.step_shown = r.step is not None and r.step.shown and shown_at_end is not False
    return res
