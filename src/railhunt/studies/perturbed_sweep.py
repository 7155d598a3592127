"""Perturbed constant-speed runs of any vehicle over a range of speeds, as the report's sweep: per
speed and body the oscillation amplitude, the offset at which dry friction may hold it, the hunting
frequency and the running-safety maxima; and from it the hunting frequency beside Klingel's (seed
§4.2–4.3, Figs. 11 and 17).

Every run is :func:`railhunt.studies.simulate.simulate_vehicle` (the vehicle's automatic step with
its check, or a fixed one) from the static equilibrium with every wheelset moved laterally, so
that the sweep has the outputs of ``railhunt simulate`` at every speed.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from railhunt.studies.hunting_threshold import HUNTING_THRESHOLD
from railhunt.run_status import reached_end

#: The averaging window of every amplitude and safety maximum [s] (the Y25 sweep's, seed Fig. 11).
WINDOW = 5.0
#: Amplitude of the fixed-conicity Klingel curve [mm] (EN 15302 quotes λ at 3 mm).
REFERENCE_AMPLITUDE_MM = 3.0
#: Safety maxima of each run kept per speed: column name → key of ``SimulationResult.safety``.
SAFETY_COLUMNS = {"y_over_q_2m_max": "y_over_q_2m_max", "track_shifting_force_2m_max": "track_shifting_force_2m_max_N",
                  "bogie_acceleration_max": "bogie_lateral_acceleration_max_m_s2",
                  "carbody_acceleration_max": "carbody_lateral_acceleration_max_m_s2",
                  "nadal_limit": "nadal_limit", "prudhomme_limit": "prudhomme_limit_N"}


@dataclass
class PerturbedSweep:
    """Perturbed constant-speed runs of one vehicle against speed.

    Attributes
    ----------
    speeds : ndarray (n,)
        Speeds [m/s].
    bodies, wheelsets, frames : tuple of str
        Every body with a lateral position (wheelsets first), the wheelsets, the bogie frames.
    oscillation, offset : ndarray (n, n_bodies)
        Half the peak-to-peak lateral motion and its centre over the last :data:`WINDOW` s [m]
        (NaN where the run stopped).
    frequency_hz : ndarray (n,)
        Dominant frequency of ``frequency_body``'s lateral motion (Welch) [Hz]; NaN where it does
        not oscillate.
    safety : dict
        Column (:data:`SAFETY_COLUMNS`) → ndarray (n,) of the run's maxima over the window.
    status, message : list of str
        Per run.
    dt : ndarray (n,)
        The step of each run [s]; ``step_notes`` what the check said where it did not show it.
    """

    vehicle: str
    speeds: np.ndarray
    bodies: tuple
    wheelsets: tuple
    frames: tuple
    frequency_body: str
    oscillation: np.ndarray
    offset: np.ndarray
    frequency_hz: np.ndarray
    safety: dict
    status: list
    message: list
    dt: np.ndarray
    duration: float
    perturb_y: float
    step_notes: dict = field(default_factory=dict)

    def column(self, body: str) -> np.ndarray:
        return self.oscillation[:, self.bodies.index(body)]

    def wheelset_oscillation(self) -> np.ndarray:
        """Largest wheelset oscillation at each speed [m] (NaN where the run stopped)."""
        w = self.oscillation[:, [self.bodies.index(b) for b in self.wheelsets]]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.nanmax(w, axis=1)

    def hunting_mask(self, threshold: float = HUNTING_THRESHOLD) -> np.ndarray:
        """Speeds of the hunting range: from the lowest speed of the contiguous run of speeds, around
        the largest wheelset oscillation, at which a wheelset oscillates by more than ``threshold``
        [m], every speed above it that does (as
        :meth:`railhunt.studies.speed_sweep.LimitCycleResult.hunting_mask`). A very slow run can
        still be decaying after the sweep's duration (creep damping grows like 1/V); it is not
        hunting."""
        w = self.wheelset_oscillation()
        ok = np.array([reached_end(s) for s in self.status], dtype=bool) & np.isfinite(w)
        above = ok & (w > threshold)
        mask = np.zeros(w.size, dtype=bool)
        if not above.any():
            return mask
        lo = int(np.nanargmax(np.where(ok, w, -np.inf)))
        while lo > 0 and above[lo - 1]:
            lo -= 1
        mask[lo:] = above[lo:]
        return mask

    def hunting_kind(self) -> list[str]:
        """Per speed: "primary" (a bogie frame carries the largest oscillation: seed §4.2),
        "secondary" (a wheelset does), the other body's name, "stationary" or "stopped"."""
        out = []
        hunting = self.hunting_mask()
        for k in range(self.speeds.size):
            if not reached_end(self.status[k]):
                out.append("stopped")
                continue
            if not hunting[k]:
                out.append("stationary")
                continue
            best = self.bodies[int(np.nanargmax(self.oscillation[k]))]
            out.append("primary" if best in self.frames else "secondary" if best in self.wheelsets else best)
        return out

    def stopped(self) -> dict:
        """Speed [m/s] → message of every run that stopped ("warning": it reached its end, its
        automatic step's accuracy not shown)."""
        return {float(v): m for v, s, m in zip(self.speeds, self.status, self.message) if not reached_end(s)}

    def to_xarray(self):
        import xarray as xr

        ds = xr.Dataset(
            {"oscillation": (("speed", "body"), self.oscillation,
                             {"units": "m", "long_name": f"half peak-to-peak lateral motion, last {WINDOW:g} s"}),
             "offset": (("speed", "body"), self.offset,
                        {"units": "m", "long_name": f"centre of the lateral motion, last {WINDOW:g} s"}),
             "frequency_hz": ("speed", self.frequency_hz,
                              {"units": "Hz", "long_name": f"dominant frequency of {self.frequency_body} lateral"}),
             "status": ("speed", np.array(self.status, dtype=object)),
             "message": ("speed", np.array(self.message, dtype=object)),
             "dt": ("speed", self.dt, {"units": "s"}),
             "hunting_kind": ("speed", np.array(self.hunting_kind(), dtype=object))},
            coords={"speed": ("speed", self.speeds, {"units": "m/s"}), "body": list(self.bodies)},
            attrs={"vehicle": self.vehicle, "duration_s": self.duration, "perturb_y_m": self.perturb_y,
                   "window_s": WINDOW})
        units = {"track_shifting_force_2m_max": "N", "prudhomme_limit": "N", "bogie_acceleration_max": "m/s^2",
                 "carbody_acceleration_max": "m/s^2"}
        for k, v in self.safety.items():
            ds[k] = ("speed", v, {"units": units.get(k, "1")})
        return ds

    def plot(self):
        from railhunt.plots.report_studies import plot_perturbed_sweep

        return plot_perturbed_sweep(self)


def perturbed_sweep(model, speeds, *, duration: float = 20.0, perturb_y: float = 0.005, dt: float | None = None,
                    progress=None) -> PerturbedSweep:
    """Run ``model`` (a :class:`~railhunt.vehicle.model.VehicleModel`) at each speed [m/s] for
    ``duration`` [s] from its static equilibrium with every wheelset ``perturb_y`` [m] to the left
    (:func:`~railhunt.studies.simulate.simulate_vehicle`; ``dt`` [s] fixes the step, default the
    automatic one). ``progress(speed, result)`` after each run."""
    from railhunt.studies.simulate import simulate_vehicle

    speeds = np.asarray([float(v) for v in speeds])
    rows, freq, status, message, dts, notes = [], [], [], [], [], {}
    safety = {k: [] for k in SAFETY_COLUMNS}
    bodies = wheelsets = frames = None
    fbody = ""
    for v in speeds:
        r = simulate_vehicle(model, float(v), duration, perturb_y=perturb_y, dt=dt)
        lay = r.layout
        bodies, wheelsets, frames, fbody = tuple(lay.bodies), tuple(lay.wheelsets), tuple(lay.frames), lay.frequency_body
        ok = r.success           # "warning": it reached its end, its step's accuracy not shown (said below)
        osc, off = r.oscillation_amplitudes(WINDOW), r.offsets(WINDOW)
        rows.append(([osc[b] if ok else math.nan for b in bodies], [off[b] if ok else math.nan for b in bodies]))
        f = r.dominant_frequency(last=WINDOW) if ok else None
        freq.append(math.nan if f is None else f)
        sf = r.safety(WINDOW)
        for k, key in SAFETY_COLUMNS.items():
            safety[k].append(float(sf[key]) if ok or k.endswith("limit") else math.nan)
        status.append(r.status)
        message.append(r.message)
        dts.append(float(r.options.get("dt", math.nan)))
        if getattr(r, "step", None) is not None and not r.step.shown:
            notes[float(v)] = r.step.note()
        if progress:
            progress(float(v), r)
    return PerturbedSweep(model.name, speeds, bodies, wheelsets, frames, fbody,
                          np.array([a for a, _ in rows]), np.array([o for _, o in rows]), np.array(freq),
                          {k: np.array(v) for k, v in safety.items()}, status, message, np.array(dts),
                          float(duration), float(perturb_y), notes)


def sweep_speeds(top: float, n: int) -> np.ndarray:
    """About ``n`` speeds from one step up to the first multiple of the step at or above ``top``
    [m/s], the step the smallest round number (1, 2 or 5 times a power of ten) [m/s] not below
    0.9 × top / n."""
    raw = top / n
    mag = 10.0 ** math.floor(math.log10(raw))
    step = min(m * mag for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= 0.9 * raw)
    return np.round(step * np.arange(1, math.ceil(top / step - 1e-9) + 1), 9)


def contact_tables(model) -> list:
    """(name, formulation, ContactTable) of every rolled contact table of the assembled vehicle."""
    return [(k[0], k[1], t) for k, t in model.assembly.tables.items() if t is not None]


@dataclass
class FrequencyResult:
    """Dominant hunting frequency versus speed beside Klingel's kinematic frequency (seed Fig. 17).

    Attributes
    ----------
    speeds : ndarray (n,)
        Speeds [m/s].
    frequency_hz : ndarray (n,)
        Dominant frequency of the sweep's frequency body's lateral motion (Welch, last 5 s of each
        run) [Hz]; NaN where the vehicle does not hunt or the run failed.
    wheelset_amplitude_mm : ndarray (n,)
        Mean over the wheelsets of the oscillation amplitude (half peak-to-peak, last 5 s) [mm].
    conicity : ndarray (n,)
        Equivalent conicity (EN 15302) of the contact table at ``wheelset_amplitude_mm`` [-]; NaN where
        that amplitude is below ``min_amplitude_mm`` (default 1 mm: below it the equivalent
        conicity of these profiles rises steeply and the run is barely hunting).
    klingel_hz : ndarray (n,)
        Klingel's frequency with ``conicity`` [Hz].
    reference_amplitude_mm : float
        Fixed amplitude of the second Klingel curve [mm].
    conicity_reference : float
        Equivalent conicity at ``reference_amplitude_mm`` [-].
    klingel_reference_hz : ndarray (n,)
        Klingel's frequency with ``conicity_reference`` [Hz].
    r0_m, b0_m : float
        Nominal rolling radius and half the tape-circle distance [m].
    status, message : str
    frequency_body : str
        The body whose lateral motion gives ``frequency_hz`` (the sweep's).
    """

    speeds: np.ndarray
    frequency_hz: np.ndarray
    wheelset_amplitude_mm: np.ndarray
    conicity: np.ndarray
    klingel_hz: np.ndarray
    reference_amplitude_mm: float
    conicity_reference: float
    klingel_reference_hz: np.ndarray
    r0_m: float
    b0_m: float
    status: str = "ok"
    message: str = ""
    frequency_body: str = ""

    def ratio(self) -> np.ndarray:
        """Measured over Klingel (amplitude-dependent conicity) frequency [-]."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.frequency_hz / self.klingel_hz

    def to_xarray(self):
        import xarray as xr

        return xr.Dataset(
            {"frequency_hz": ("speed", self.frequency_hz,
                              {"units": "Hz", "long_name": "dominant lateral frequency (Welch)"}),
             "wheelset_amplitude": ("speed", self.wheelset_amplitude_mm,
                                    {"units": "mm", "long_name": "mean wheelset oscillation amplitude, last 5 s"}),
             "conicity": ("speed", self.conicity,
                          {"units": "1", "long_name": "equivalent conicity at the wheelset amplitude (EN 15302)"}),
             "klingel_hz": ("speed", self.klingel_hz,
                            {"units": "Hz", "long_name": "Klingel frequency at the wheelset amplitude's conicity"}),
             "klingel_reference_hz": ("speed", self.klingel_reference_hz,
                                      {"units": "Hz", "long_name": f"Klingel frequency at the conicity for "
                                                                   f"{self.reference_amplitude_mm:g} mm"})},
            coords={"speed": ("speed", self.speeds, {"units": "m/s"})},
            attrs={"reference_amplitude_mm": self.reference_amplitude_mm,
                   "conicity_reference": self.conicity_reference, "r0_m": self.r0_m, "b0_m": self.b0_m,
                   "status": self.status, "message": self.message,
                   "title": "hunting frequency versus speed"})

    def plot(self, **kwargs):
        from railhunt.plots import studies as plots_studies

        return plots_studies.plot_frequency_versus_speed(self, **kwargs)


def frequency_versus_speed(sweep: PerturbedSweep, model, *, reference_amplitude_mm: float = REFERENCE_AMPLITUDE_MM,
                           min_amplitude_mm: float = 1.0):
    """The sweep's hunting frequency beside Klingel's kinematic frequency f = V/(2π) √(λ/(r0 b0))
    (Klingel 1883; :func:`railhunt.dynamics.spectrum.klingel_frequency`), with λ the equivalent
    conicity (EN 15302) of the vehicle's first contact table at the wheelsets' mean oscillation
    amplitude, and at ``reference_amplitude_mm`` [mm]; r0 the first wheelset's nominal rolling
    radius, b0 half the table's tape-circle distance; NaN conicities where the vehicle has no
    rolled table. Frequencies only where the vehicle hunts (:meth:`PerturbedSweep.hunting_mask`):
    a slow run still decaying after the sweep's duration has a spectral peak too, but it is not a
    limit cycle. ``min_amplitude_mm`` [mm]: no amplitude-dependent conicity below it.

    The seed (Fig. 17) finds the frequency rising with speed, but not proportionally. Doubt: a
    vehicle's frequency is not expected to follow Klingel (the bogie frame, the suspension and
    flange contact change it; seed §4.3); the comparison shows by how much."""
    from railhunt.dynamics.spectrum import klingel_frequency
    from railhunt.text import speed_g

    tables = contact_tables(model)
    v = sweep.speeds
    f = np.where(sweep.hunting_mask(), sweep.frequency_hz, np.nan)
    osc = sweep.oscillation[:, [sweep.bodies.index(b) for b in sweep.wheelsets]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        amp_mm = 1e3 * np.nanmean(osc, axis=1)
    lam = np.full(v.size, np.nan)
    lam_ref = math.nan
    r0 = model.rolling_radius(0)
    b0 = math.nan
    if tables:
        table = tables[0][2]
        b0 = 0.5e-3 * float(table.attrs.get("tape_circle_distance_mm", math.nan))
        hunting = np.isfinite(amp_mm) & (amp_mm >= float(min_amplitude_mm))
        if hunting.any():
            lam[hunting] = table.conicity(amp_mm[hunting])[0]
        lam_ref = float(table.conicity([float(reference_amplitude_mm)])[0][0])
    kl = klingel_frequency(v, lam, r0, b0)
    kl_ref = klingel_frequency(v, lam_ref, r0, b0)
    k = np.flatnonzero(np.isfinite(f))
    if k.size:
        msg = (f"ok: {k.size} speeds with a dominant frequency ({sweep.frequency_body}); {f[k[0]]:.2f} Hz at "
               f"{speed_g(v[k[0]])} to {f[k[-1]]:.2f} Hz at {speed_g(v[k[-1]])}")
        msg += (f"; Klingel at {reference_amplitude_mm:g} mm (λ = {lam_ref:.3f}): {kl_ref[k[0]]:.2f} to "
                f"{kl_ref[k[-1]]:.2f} Hz" if np.isfinite(lam_ref) else "; no rolled contact table for Klingel's")
    else:
        msg = "no-hunting: the sweep has no speed with a dominant frequency"
    return FrequencyResult(v, f, amp_mm, lam, np.asarray(kl, dtype=float), float(reference_amplitude_mm), lam_ref,
                           np.asarray(kl_ref, dtype=float) * np.ones(v.size), r0, b0,
                           status="ok" if k.size else "no-hunting", message=msg, frequency_body=sweep.frequency_body)
