"""Chaos of the hunting wagon: Lyapunov exponents, Poincaré sections, classes, divergence speed.

Seed §4.2: "after about 52 m/s oscillations are chaotic. These chaotic motions diverge at a speed of
about 56.3 m/s with a time step of 5.0E-5 sec ... Chaotic behaviour appears around 42 m/s and after
52 m/s." This module measures the same things on railhunt's wagon with the generic machinery of
:mod:`railhunt.dynamics.chaos`:

* :func:`motion_at_speed` — one constant-speed run with the seed's integrator (classical RK4 at
  5e-5 s, friction states integrated with their rates, seed eq. (6)); a Poincaré section of the
  motion after the transient; the largest Lyapunov exponent of the full system (84 states rigid,
  100 elastic) by Benettin's two-trajectory method started on the attractor, integrated with
  error control; and the class (stationary, periodic, quasi-periodic, chaotic) from
  :func:`railhunt.dynamics.chaos.classify_motion`.
* :func:`chaos_scan` — that over many speeds on Dask (:func:`railhunt.dynamics.sweep.run_sweep`).
* :func:`divergence_speed` — for each time step, the lowest speed at which the RK4 run stops.

Non-smooth elements and the Lyapunov estimate
---------------------------------------------
The Kolsch dry-friction rate (seed eq. (6)), dK/dt = C0·ẋ·(1 − ½(sign(ẋK) + 1)|2K/F_D|^m), is
*continuous* across its switching surface ẋK = 0, and the clearance stops are piecewise linear
(continuous force); for a vector field that is continuous across a switching surface the
saltation matrix of the variational equations, S = I + (f⁺ − f⁻)nᵀ/(nᵀf⁻) (Müller 1995,
"Calculation of Lyapunov exponents for dynamic systems with discontinuities", Chaos, Solitons &
Fractals 5, 1671–1681), is the identity. The elastic wheel–rail contact is not continuous: its
normal force N = max(0, C δ^1.5 + c δ̇) (docs/equations.md §W7) jumps by c·δ̇ when a contact
closes — at the flange root and the flange, where the gap closes with the lateral motion
(dg/dy ≈ 0.17 and 0.9 in the table, ẏ up to ~0.1 m/s), by up to a few kN. Two trajectories a
separation d apart close it at times ~d/δ̇ apart, and their separation jumps by the saltation.
Fixed-step RK4 does not locate the event: at the seed's 5e-5 s the state moves ~5 µm per step,
as much as the Benettin separation, so the two trajectories mostly meet the jump within the same
step and the two-trajectory estimate misses the saltation (:mod:`railhunt.dynamics.chaos`, with
the impact Van der Pol oscillator as a reference: a stable cycle for which fixed-step RK4 gives
+0.38 at every step). Measured on the elastic 40 m/s flange cycle (start: 15 s "rk4_split" + 5 s
RK4 from the 5 mm perturbation; d0 = 0.05; 20 s after 2 s alignment): RK4 gives λ = 8.3 ± 0.4
1/s at 5e-5 s, 6.3 ± 0.3 at 2.5e-5 s, 3.4 ± 0.4 at 1e-5 s and 1.7 ± 0.5 at 5e-6 s — falling with
the step, never converged — at every d0 from 0.005 to 0.5 and every renormalisation interval
from 1 step to 100 ms; Dormand–Prince with error control (rtol 1e-8) gives 0.06 ± 0.17 1/s. Two
trajectories 0.04 µm apart in the lateral coordinates stay within 0.16 µm of each other over
10 s with Dormand–Prince (rtol 1e-8) and separate to 30 µm with RK4 at 5e-5 s (1.6 µm at
5e-6 s): the model's cycle is stable, the sensitivity belongs to the discretisation. It stays
small against the motion (the RK4 run's Poincaré points scatter by 8 µm in wheelset 1's y, 1.2e-3
of the 6.4 mm amplitude), which is why the section looked periodic while λ said chaos.

So the Lyapunov run integrates the reference and the companion trajectory with error control
(:func:`~railhunt.dynamics.chaos.lyapunov_dopri5`, rtol :data:`LYAPUNOV_RTOL`, renormalised
every :data:`LYAPUNOV_INTERVAL`); ``lyapunov_method="rk4"`` keeps the seed's integrator for
comparison. The motion itself (the run and its Poincaré section) is still integrated with RK4 at
the seed's step, whose cycle agrees with the fine-step and error-controlled ones at the motion's
scale.

The separation is d0 = 0.05 in the norm of :func:`lyapunov_scale`, 5 µm in the coordinates — the
resolution at which the Poincaré points are counted (``point_tol`` = 1e-3 of a ~5 mm amplitude)
and small against the millimetre scales of the non-smooth elements (flange, clearance stops, the
stick displacement F_D/C_h ≈ 2 mm of the primary friction), so a finite-size exponent (Aurell,
Boffetta, Crisanti, Paladin & Vulpiani 1997, J. Phys. A 30, 1–26) at the scale of the
classification; on the 40 m/s cycle d0 = 0.005 gave the same (0.13 ± 0.28 1/s over 5 s).
The norm (:func:`lyapunov_scale`) weights 0.1 mm (mrad) of a coordinate like 1 mm/s (mrad/s) of a
rate and 1 kN (kN m) of a friction state: with ``state_scale`` (1 N) the friction states dominate
the norm, and an element that creeps towards saturation in steady slip, whose rate decays
algebraically, then shows up as a slow spurious contraction.

The renormalisation interval (10 ms) keeps the growth between renormalisations below
exp(λ·10 ms) ≈ 1.1 for λ up to 10 1/s; 2 ms gave the same estimate. The initial separation
direction is not the most unstable one; its misalignment c biases the estimate by ln(c)/T. It
starts as the flow direction plus a generic one (:func:`_start_direction`), and the first
``lyapunov_align`` seconds of renormalisations are discarded (the separation aligns with the most
unstable direction at the rate of the gap between the two largest exponents); λ is the mean
log-growth after it, over whole periods of the section (:func:`_aligned_estimate`).
"""
from __future__ import annotations

import functools
import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railhunt.dynamics.chaos import (LyapunovResult, MotionClass, classify_motion, lyapunov_dopri5,
                                     lyapunov_rk4, poincare_section)
from railhunt.studies.simulate import SimulationResult, simulate, positive_values
from railhunt.errors import RailhuntInputError
from railhunt.text import speed_g, stopped
from railhunt.vehicle import kernel as K
from railhunt.vehicle import layout as L
from railhunt.vehicle.parameters import WagonParameters, from_dict, load_parameters, to_dict
from railhunt.vehicle.wagon import WagonModel


def _params_json(params: WagonParameters | None) -> str:
    import json

    return json.dumps(to_dict(params if params is not None else load_parameters()), sort_keys=True)


@functools.lru_cache(maxsize=8)
def model_from_json(params_json: str) -> WagonModel:
    """A wagon model for a parameter set given as JSON (cached per process, for sweep workers)."""
    import json

    return WagonModel(from_dict(json.loads(params_json), source="sweep parameters"))

__all__ = ["MotionResult", "motion_at_speed", "motion_task", "ChaosScanResult", "chaos_scan",
           "DivergenceResult", "divergence_speed", "divergence_task", "MOTION_CLASSES"]

#: Classes of motion, in the order of the plots' colours.
MOTION_CLASSES = ("stationary", "periodic", "quasi-periodic", "chaotic", "uncertain", "stopped")
#: Separation of the Benettin trajectories in the norm of :func:`lyapunov_scale` [-]: 5 µm in the
#: coordinates, a finite-size exponent (module docstring).
LYAPUNOV_D0 = 0.05
#: RK4 steps between renormalisations (``lyapunov_method="rk4"``).
LYAPUNOV_RENORMALISE = 20
#: Relative tolerance of the error-controlled Lyapunov run [-] (measured on the 40 m/s flange cycle:
#: 1e-6 does not resolve the contact events at the separation d0 and gives +4.7 1/s; 1e-7, 1e-8 and
#: 1e-9 give −0.06, +0.02 and +0.03 ± 0.2 1/s over 5 s).
LYAPUNOV_RTOL = 1e-8
#: Time between renormalisations of the error-controlled run [s] (2 ms gave the same estimate).
LYAPUNOV_INTERVAL = 0.01
#: Largest number of Poincaré points kept per speed in a scan.
MAX_SECTION_POINTS = 400
#: Half peak-to-peak motion below which a run is stationary [m]: the hunting threshold of
#: railhunt.studies.hunting_threshold (0.1 mm); below the critical speed dry friction stops the motion.
AMPLITUDE_TOL = 1e-4
#: λ_max above which (and above 3 standard errors) a motion is chaotic [1/s]. On a periodic or
#: quasi-periodic attractor λ_max = 0; the finite-size estimate over T = 30 s deviates by O(1/T)
#: ≈ 0.03 1/s plus its fluctuation. 0.1 1/s is an e-fold in 10 s (~30 hunting periods). Measured
#: with the defaults on the elastic flange cycles: +0.006 … +0.05 1/s (standard errors 0.01–0.09)
#: on the periodic ones at 30–42 m/s, +1.4 … +2.5 1/s on the chaotic ones at 46–56 m/s.
LYAPUNOV_TOL = 0.1

_NAMES = [n for n, _, _ in L.state_table()]
_UNITS = {n: u for n, u, _ in L.state_table()}


def _state_index(name: str, what: str) -> int:
    try:
        return _NAMES.index(name)
    except ValueError:
        raise RailhuntInputError(f"{what} {name!r} is not a state name (see railhunt.vehicle.layout.state_table)") \
            from None


def _model(params, model) -> WagonModel:
    if model is not None:
        return model
    if params is None or isinstance(params, (str, Path)):
        params = load_parameters(params)
    return model_from_json(_params_json(params))


def lyapunov_scale(formulation: str = "rigid") -> np.ndarray:
    """Scale of each state in the Lyapunov norm: 1e-4 m or rad for coordinates, 1e-3 m/s or rad/s
    for rates, 1e3 N or N m for friction states (module docstring)."""
    return np.array([1e-4, 1e-3, 1e3])[L.state_kinds(formulation)]


def _aligned_estimate(lyap: LyapunovResult, align: float, period: float = math.nan, n_batches: int = 10):
    """(λ, standard error) from the renormalisations after the first ``align`` seconds [1/s].

    The log-growths are summed in ``n_batches`` batches of equal length; with a finite ``period``
    [s] (the section's return time) each batch spans a whole number of periods and the remainder
    at the end is dropped. Reason: on a limit cycle the aligned separation is the flow direction
    f(x), whose length varies along the orbit, so the log-growth over a stretch of time is
    ln|f(x_end)|/|f(x_start)| — zero over whole periods, but O(1) over arbitrary ones (measured:
    ±0.1 1/s over 10 s batches at 30 m/s), which would inflate both the estimate and its error.
    """
    r = np.asarray(lyap.running_estimate)
    if r.size < 2:
        return math.nan, math.nan
    tau = float(lyap.times[1] - lyap.times[0])
    cum = r * tau * np.arange(1, r.size + 1)
    logs = np.diff(np.concatenate([[0.0], cum]))
    n_al = min(int(round(align / tau)), r.size - 1)
    logs = logs[n_al:]
    per_batch = max(1, logs.size // n_batches)
    if math.isfinite(period) and period > 0:
        n_per = period / tau
        k = max(1, int(round(per_batch / n_per)))
        if n_batches * k * n_per > logs.size:          # fewer, shorter batches rather than none
            k = max(1, int(logs.size // (n_batches * n_per)))
        per_batch = max(1, int(round(k * n_per)))
    nb = max(1, min(n_batches, logs.size // per_batch))
    used = logs[:nb * per_batch]
    lam = float(used.sum() / (tau * used.size))
    if nb < 2:
        return lam, math.nan
    means = used.reshape(nb, per_batch).sum(axis=1) / (per_batch * tau)
    return lam, float(np.std(means, ddof=1) / np.sqrt(nb))


def _start_direction(x, args, scale, t) -> np.ndarray:
    """Initial Benettin separation in the scaled norm: the flow direction plus a generic one.

    On a limit cycle the flow direction f(x) is the neutral (largest, λ = 0) direction, so a start
    along it needs no alignment; the generic part (all ones) gives every other direction an O(1/√n)
    share, so that a chaotic attractor's unstable direction grows from the start. With equal
    weights the transient bias on a cycle is at most ln √2 ≈ 0.35 (total log-growth), instead of
    ln(1/c) ≈ 2.3 for a generic direction alone (c ≈ 1/√84), which decays only as fast as the
    least-damped transversal mode (slow here: the sticking friction elements are nearly undamped).
    """
    f = np.empty(x.size)
    K.vehicle_rhs(t, x, f, args)
    f = f / scale
    nf = np.linalg.norm(f)
    g = np.ones(x.size) / math.sqrt(x.size)
    if not (np.isfinite(nf) and nf > 0):
        return g
    return f / nf + g


@dataclass
class MotionResult:
    """Outcome of :func:`motion_at_speed`: the class of the wagon's motion at one speed.

    Attributes
    ----------
    speed : float
        Vehicle speed [m/s].
    label : str
        "stationary", "periodic", "quasi-periodic", "chaotic", "uncertain", or "stopped" (the run
        derailed, unloaded a wheel or diverged before the analysis).
    lyapunov_exponent : float
        Largest Lyapunov exponent after alignment [1/s] (NaN when not computed).
    lyapunov_standard_error : float
        Batch-means standard error of that estimate [1/s].
    amplitude : float
        Half the peak-to-peak motion of the section coordinates after the transient [m].
    frequency_hz : float
        1 / mean interval between section crossings [Hz] (NaN with fewer than two).
    section_times : ndarray (m,)
        Poincaré crossing times [s].
    section_points : ndarray (m, k)
        The recorded coordinates at the crossings [m] (``section_names``).
    section_names : list of str
    t, series : ndarray (n,), (n, k)
        The recorded coordinates after the transient (time [s], values [m]).
    classification : MotionClass or None
    lyapunov : LyapunovResult or None
        The raw Benettin run (alignment included).
    simulation : SimulationResult or None
    options : dict
    status, message : str
        ``status`` is "ok", or the run's stop status ("derailed", "wheel_unloaded", "diverged").
    """

    speed: float
    label: str
    lyapunov_exponent: float
    lyapunov_standard_error: float
    amplitude: float
    frequency_hz: float
    section_times: np.ndarray
    section_points: np.ndarray
    section_names: list
    t: np.ndarray
    series: np.ndarray
    classification: MotionClass | None = None
    lyapunov: LyapunovResult | None = None
    simulation: SimulationResult | None = field(default=None, repr=False)
    options: dict = field(default_factory=dict)
    wall_s: float = 0.0
    status: str = "ok"
    message: str = ""

    def to_xarray(self):
        """Time series, section points and the running Lyapunov estimate as an xarray.Dataset."""
        import xarray as xr

        ds = xr.Dataset(coords={"time": ("time", self.t, {"units": "s"}),
                                "crossing": ("crossing", np.arange(self.section_times.size)),
                                "coordinate": ("coordinate", list(self.section_names))})
        ds["series"] = (("time", "coordinate"), self.series, {"units": "m", "long_name": "recorded coordinates"})
        ds["crossing_time"] = ("crossing", self.section_times, {"units": "s"})
        ds["section_points"] = (("crossing", "coordinate"), self.section_points,
                                {"units": "m", "long_name": "Poincaré section points"})
        if self.lyapunov is not None and self.lyapunov.times.size:
            ds = ds.assign_coords(lyapunov_time=("lyapunov_time", self.lyapunov.times, {"units": "s"}))
            ds["lyapunov_running"] = ("lyapunov_time", self.lyapunov.running_estimate,
                                      {"units": "1/s", "long_name": "running λ_max estimate (from the start)"})
        ds.attrs.update(speed_m_s=self.speed, label=self.label, lyapunov_exponent_per_s=self.lyapunov_exponent,
                        lyapunov_standard_error_per_s=self.lyapunov_standard_error,
                        amplitude_m=self.amplitude, frequency_hz=self.frequency_hz, status=self.status,
                        message=self.message, wall_s=self.wall_s,
                        options=str({k: v for k, v in self.options.items()}))
        return ds

    def plot(self, **kwargs):
        """Time series, Poincaré points and running Lyapunov estimate (:mod:`railhunt.plots.chaos`)."""
        from railhunt.plots import chaos as plots_chaos

        return plots_chaos.plot_motion(self, **kwargs)


def motion_verdict(speed, amplitude, lyap, lam, se, pts, freq, *, amplitude_tol, lyapunov_tol, point_tol):
    """The class of a motion and its message, from its amplitude [m], its Lyapunov run (None: not
    computed), the aligned exponent ``lam`` ± ``se`` [1/s], its section points [m] and frequency [Hz]:
    "uncertain" where the Lyapunov run failed; the section alone where there is no exponent."""
    if lyap is not None and lyap.status != "ok":
        cls = MotionClass("uncertain", amplitude, math.nan, pts.shape[0], 0, "failed",
                          f"failed: Lyapunov run {lyap.message}")
    elif lyap is None:
        # without an exponent: the section alone (λ = 0 stands for "not chaotic by λ")
        cls = classify_motion(amplitude, 0.0, pts, amplitude_tol=amplitude_tol, lyapunov_tol=math.inf,
                              point_tol=point_tol)
    else:
        cls = classify_motion(amplitude, lam, pts, amplitude_tol=amplitude_tol, lyapunov_tol=lyapunov_tol,
                              lyapunov_standard_error=se, point_tol=point_tol)
    msg = (f"{cls.label} at {speed_g(speed)}: λ_max = {lam:.3g} ± {se:.2g} 1/s, amplitude {1e3 * amplitude:.3g} mm, "
           f"{pts.shape[0]} section points ({cls.n_distinct} distinct), {freq:.3g} Hz")
    return cls, msg


def motion_at_speed(speed: float, params: WagonParameters | str | Path | None = None, *,
                    model: WagonModel | None = None, duration: float = 30.0, transient: float = 15.0,
                    dt: float = 5e-5, lyapunov_time: float = 30.0, lyapunov_align: float = 5.0,
                    coordinate: str = "bogie2_y", section: str = "wheelset1_y_rate",
                    section_value: float = 0.0, section_direction: int = -1, perturb_y: float = 0.005,
                    output_interval: float = 1e-3, d0: float = LYAPUNOV_D0,
                    renormalise_every: int = LYAPUNOV_RENORMALISE, lyapunov_method: str = "dopri5",
                    lyapunov_rtol: float = LYAPUNOV_RTOL, lyapunov_interval: float = LYAPUNOV_INTERVAL,
                    amplitude_tol: float = AMPLITUDE_TOL,
                    lyapunov_tol: float = LYAPUNOV_TOL, point_tol: float = 1e-3, x0=None,
                    keep_simulation: bool = True) -> MotionResult:
    """Classify the wagon's motion at a constant speed (seed §4.2).

    Parameters
    ----------
    speed : float
        Vehicle speed [m/s].
    params : WagonParameters or path, optional
        Default: the embedded empty Y25 wagon. Ignored when ``model`` is given.
    model : WagonModel, optional
        A prepared model.
    duration : float
        Simulated time of the run from the perturbed equilibrium [s].
    transient : float
        Time discarded before the Poincaré section [s].
    dt : float
        RK4 step of the run and of the Lyapunov estimate [s] (seed: 5e-5).
    lyapunov_time : float
        Averaging time of the Lyapunov estimate after alignment [s]; 0 skips it.
    lyapunov_align : float
        Time of renormalisations discarded first, while the separation aligns [s].
    coordinate : str
        State recorded at the crossings besides wheelset 1's lateral displacement (default bogie 2
        lateral [m]); it is the ordinate of the scan's diagram.
    section : str
        State whose crossings define the section (default wheelset 1 lateral velocity [m/s]).
    section_value : float
        Section value (unit of ``section``).
    section_direction : {-1, 0, 1}
        Downward (−1: with the default, the maxima of wheelset 1's lateral displacement), upward or
        both.
    perturb_y : float
        Initial lateral displacement of every wheelset [m].
    output_interval : float
        Sampling of the run [s]; the section is interpolated linearly between samples, with an
        error ≤ Δt²/8·|ÿ| ≈ 2e-7 m for 5 mm at 3 Hz and 1 ms (below ``point_tol``·amplitude).
    d0 : float
        Benettin separation [-] in the norm of :func:`lyapunov_scale` (module docstring).
    lyapunov_method : {"dopri5", "rk4"}
        Integrator of the two Benettin trajectories: "dopri5" (error-controlled, ``lyapunov_rtol``,
        renormalised every ``lyapunov_interval`` [s]; resolves the contact's switching events,
        module docstring) or "rk4" (the seed's fixed step ``dt``, renormalised every
        ``renormalise_every`` steps: the exponent of that discretisation, which for the elastic
        contact is not the model's).
    lyapunov_rtol : float
        Relative tolerance of "dopri5" [-] (absolute: 1e-3 × it, in state units).
    lyapunov_interval : float
        Time between renormalisations with "dopri5" [s].
    renormalise_every : int
        RK4 steps between renormalisations with "rk4".
    amplitude_tol : float
        Below this half peak-to-peak motion the wagon is stationary [m].
    lyapunov_tol : float
        Threshold of "chaotic" [1/s] (see :data:`LYAPUNOV_TOL`).
    point_tol : float
        Section points closer than point_tol·amplitude are one [-].
    x0 : array_like, optional
        Start state (default: the perturbed equilibrium).
    keep_simulation : bool
        Keep the :class:`SimulationResult` in the result (memory: ~40 MB for 30 s at 1 ms).

    Returns
    -------
    MotionResult

    Notes
    -----
    The Lyapunov run starts from the run's final state (on the attractor after ``duration``) and
    integrates the reference and a companion trajectory of the same equations as
    ``simulate(method="rk4")`` (friction states as rate states, seed eq. (6)), by default with
    error control. A derailment or a non-finite state ends it with status "diverged" ("rk4" does not
    check for derailment).
    """
    wall0 = time.perf_counter()
    speed = float(speed)
    if not (math.isfinite(speed) and speed > 0):
        raise RailhuntInputError(f"speed must be finite and > 0 [m/s], got {speed!r}")
    if not (0 <= transient < duration):
        raise RailhuntInputError(f"transient must be in [0, duration) [s], got {transient!r}")
    if lyapunov_time < 0 or lyapunov_align < 0:
        raise RailhuntInputError("lyapunov_time and lyapunov_align must be >= 0 [s]")
    if lyapunov_method not in ("dopri5", "rk4"):
        raise RailhuntInputError(f"lyapunov_method must be 'dopri5' or 'rk4', not {lyapunov_method!r}")
    i_sec = _state_index(section, "section")
    rec = [coordinate] if coordinate == "wheelset1_y" else ["wheelset1_y", coordinate]
    i_rec = [_state_index(n, "coordinate") for n in rec]
    for n in rec:
        if _UNITS[n] != "m":
            raise RailhuntInputError(f"coordinate {n!r} must be a displacement [m], it is in {_UNITS[n]}")
    model = _model(params, model)
    options = dict(duration=duration, transient=transient, dt=dt, lyapunov_time=lyapunov_time,
                   lyapunov_align=lyapunov_align, section=section, section_value=section_value,
                   section_direction=section_direction, coordinate=coordinate, d0=d0,
                   renormalise_every=renormalise_every, lyapunov_method=lyapunov_method, lyapunov_rtol=lyapunov_rtol,
                   lyapunov_interval=lyapunov_interval, perturb_y=perturb_y, output_interval=output_interval)
    sim = simulate(model=model, speed=speed, duration=duration, method="rk4", dt=dt, perturb_y=perturb_y,
                   output_interval=output_interval, x0=x0)
    w = sim.t >= transient
    t_w = sim.t[w]
    series = sim.states[w][:, i_rec]
    empty = np.empty((0, len(rec)))
    if sim.status != "ok" or t_w.size < 3:
        return MotionResult(speed, "stopped", math.nan, math.nan, math.nan, math.nan, np.empty(0), empty, rec,
                            t_w, series, simulation=sim if keep_simulation else None, options=options,
                            wall_s=time.perf_counter() - wall0, status=sim.status,
                            message=stopped(sim.message))
    sec = poincare_section(t_w, sim.states[w], coordinate=i_sec, value=section_value,
                           direction=section_direction)
    pts = sec.points[:, i_rec]
    amplitude = float(np.max(0.5 * np.ptp(series, axis=0)))
    freq = float(1.0 / np.mean(np.diff(sec.times))) if sec.times.size >= 2 else math.nan
    lyap = None
    lam = se = math.nan
    if lyapunov_time > 0:
        model.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
        args = model.args([0.0], [speed])
        x_start = np.ascontiguousarray(sim.states[-1])
        scale = lyapunov_scale(model.formulation)
        direction = _start_direction(x_start, args, scale, float(sim.t[-1]))
        if lyapunov_method == "dopri5":
            lyap = lyapunov_dopri5(K.vehicle_rhs, x_start, args, interval=lyapunov_interval,
                                   t_total=lyapunov_align + lyapunov_time, t0=float(sim.t[-1]), d0=d0,
                                   rtol=lyapunov_rtol, atol=1e-3 * lyapunov_rtol, scale=scale, direction=direction,
                                   check=K.vehicle_check)
        else:
            lyap = lyapunov_rk4(K.vehicle_rhs, x_start, args, dt=dt, t_total=lyapunov_align + lyapunov_time,
                                t0=float(sim.t[-1]), d0=d0, renormalise_every=renormalise_every, scale=scale,
                                direction=direction)
        if lyap.status == "ok":
            lam, se = _aligned_estimate(lyap, lyapunov_align, 1.0 / freq if freq > 0 else math.nan)
    cls, msg = motion_verdict(speed, amplitude, lyap, lam, se, pts, freq, amplitude_tol=amplitude_tol,
                              lyapunov_tol=lyapunov_tol, point_tol=point_tol)
    return MotionResult(speed, cls.label, lam, se, amplitude, freq, sec.times, pts, rec, t_w, series,
                        classification=cls, lyapunov=lyap, simulation=sim if keep_simulation else None,
                        options=options, wall_s=time.perf_counter() - wall0, status="ok", message=msg)


def motion_dataset(r: MotionResult):
    """A :class:`MotionResult` as one speed of a :class:`ChaosScanResult` dataset: ``label``,
    ``lyapunov_exponent`` [1/s], ``lyapunov_standard_error`` [1/s], ``amplitude`` [m],
    ``frequency_hz``, ``n_points``, ``n_distinct``, ``section_points`` (k, coordinate) [m]
    (NaN-padded to :data:`MAX_SECTION_POINTS`), ``status``, ``message``, ``wall_s``."""
    import xarray as xr

    pts = np.full((MAX_SECTION_POINTS, len(r.section_names)), np.nan)
    p = r.section_points[-MAX_SECTION_POINTS:]
    pts[:p.shape[0]] = p
    cls = r.classification
    return xr.Dataset(
        {"label": ((), r.label), "status": ((), r.status), "message": ((), r.message),
         "lyapunov_exponent": ((), r.lyapunov_exponent, {"units": "1/s", "long_name": "largest Lyapunov exponent"}),
         "lyapunov_standard_error": ((), r.lyapunov_standard_error, {"units": "1/s"}),
         "amplitude": ((), r.amplitude, {"units": "m", "long_name": "half peak-to-peak after the transient"}),
         "frequency_hz": ((), r.frequency_hz, {"units": "Hz", "long_name": "1 / mean section return time"}),
         "n_points": ((), np.int32(r.section_points.shape[0])),
         "n_distinct": ((), np.int32(cls.n_distinct if cls is not None else 0)),
         "wall_s": ((), float(r.wall_s), {"units": "s"}),
         "section_points": (("k", "coordinate"), pts, {"units": "m", "long_name": "Poincaré section points"})},
        coords={"coordinate": list(r.section_names)})


# --- many speeds ------------------------------------------------------------------------------------
def motion_task(speed, *, params_json: str, **kw):
    """One :func:`motion_at_speed` reduced to an :class:`xarray.Dataset` (a sweep task).

    Variables: ``label``, ``lyapunov_exponent`` [1/s], ``lyapunov_standard_error`` [1/s],
    ``amplitude`` [m], ``frequency_hz``, ``n_points``, ``n_distinct``, ``section_points``
    (k, coordinate) [m] (NaN-padded to :data:`MAX_SECTION_POINTS`), ``status``, ``message``,
    ``wall_s``.
    """
    r = motion_at_speed(float(speed), model=model_from_json(params_json), keep_simulation=False, **kw)
    ds = motion_dataset(r)
    ds.attrs["speed_m_s"] = float(speed)
    return ds


@dataclass
class ChaosScanResult:
    """Class of motion and largest Lyapunov exponent versus speed.

    Attributes
    ----------
    dataset : xarray.Dataset
        :func:`motion_task` variables along ``speed``.
    coordinate : str
        The recorded coordinate drawn against speed.
    status, message : str
    """

    dataset: object
    coordinate: str = "bogie2_y"
    status: str = "ok"
    message: str = ""

    @property
    def speeds(self) -> np.ndarray:
        return np.asarray(self.dataset["speed"].values, dtype=float)

    @property
    def labels(self) -> list[str]:
        return [str(s) for s in self.dataset["label"].values]

    @property
    def lyapunov_exponents(self) -> np.ndarray:
        return np.asarray(self.dataset["lyapunov_exponent"].values, dtype=float)

    def section_values(self, coordinate: str | None = None) -> np.ndarray:
        """Poincaré values of a recorded coordinate per speed, shape (n_speeds, k) [m] (NaN-padded)."""
        return self.dataset["section_points"].sel(coordinate=coordinate or self.coordinate).values

    def chaos_onset(self) -> float:
        """Lowest speed classified chaotic [m/s] (NaN when none is)."""
        idx = [k for k, lab in enumerate(self.labels) if lab == "chaotic"]
        return float(self.speeds[idx[0]]) if idx else math.nan

    def to_xarray(self):
        ds = self.dataset.copy()
        ds.attrs.update(chaos_onset_m_s=self.chaos_onset(), status=self.status, message=self.message)
        return ds

    def plot(self, **kwargs):
        """Poincaré values versus speed coloured by class, and λ_max versus speed."""
        from railhunt.plots import chaos as plots_chaos

        return plots_chaos.plot_chaos_scan(self, **kwargs)


def chaos_scan(speeds, params: WagonParameters | str | Path | None = None, *, scheduler=None, out_dir=None,
               n_workers=None, progress=None, **kw) -> ChaosScanResult:
    """:func:`motion_at_speed` at every speed, in parallel on Dask (saved run by run, resumable).

    Parameters
    ----------
    speeds : sequence of float
        Speeds [m/s].
    params : WagonParameters or path, optional
        Default: the embedded empty Y25 wagon.
    scheduler : None, "serial", str or distributed.Client
        As for :func:`railhunt.dynamics.sweep.run_sweep` (None: a local cluster over all cores).
    out_dir : path, optional
        Where each speed's result is saved as it finishes; a rerun resumes. Default: a temporary
        directory.
    n_workers : int, optional
        Workers of the local cluster.
    progress : callable, optional
        ``progress(done, total)``.
    **kw
        Passed to :func:`motion_at_speed` (``duration``, ``lyapunov_time``, ``coordinate``, ...).

    Returns
    -------
    ChaosScanResult
    """
    from railhunt.dynamics.sweep import run_sweep

    speeds = positive_values("speeds", speeds, "m/s")
    if "model" in kw:
        raise RailhuntInputError("chaos_scan builds its models in the workers; pass params, not model")
    if params is None or isinstance(params, (str, Path)):
        params = load_parameters(params)
    with tempfile.TemporaryDirectory(prefix="railhunt-chaos-") as tmp:
        sw = run_sweep(motion_task, speeds, out_dir=out_dir or tmp, scheduler=scheduler, n_workers=n_workers,
                       progress=progress, dim="speed", params_json=_params_json(params), **kw)
        ds = sw.dataset.load()
    status = "ok" if sw.status == "ok" else sw.status
    res = ChaosScanResult(ds, coordinate=kw.get("coordinate", "bogie2_y"), status=status)
    if "label" not in ds:
        res.message = f"failed: {sw.message}"
        res.status = "failed"
        return res
    onset = res.chaos_onset()
    counts = {c: res.labels.count(c) for c in MOTION_CLASSES if c in res.labels}
    res.message = (f"{status}: {len(speeds)} speeds ({', '.join(f'{n} {c}' for c, n in counts.items())}); "
                   + (f"chaotic from {speed_g(onset)}" if math.isfinite(onset) else "no chaotic speed"))
    if sw.failed:
        res.message += f"; {sw.message}"
    return res


# --- the speed of divergence --------------------------------------------------------------------------
def divergence_task(speed, *, params_json: str, dt: float, duration: float, perturb_y: float = 0.005):
    """One RK4 run at a constant speed reduced to its stop status, as an :class:`xarray.Dataset`.

    Variables: ``status``, ``message``, ``t_stop`` [s] (the end of the data, = ``duration`` when
    the run went through), ``max_abs_y`` [m] (largest wheelset lateral displacement), ``wall_s``.
    """
    import xarray as xr

    model = model_from_json(params_json)
    r = simulate(model=model, speed=float(speed), duration=duration, method="rk4", dt=dt, perturb_y=perturb_y,
                 output_interval=max(5e-3, dt))
    ymax = float(np.max(np.abs(r.states[:, [L.ws(i, 1) for i in range(L.N_WHEELSETS)]])))
    return xr.Dataset({"status": ((), r.status), "message": ((), r.message),
                       "t_stop": ((), float(r.t[-1]), {"units": "s"}),
                       "max_abs_y": ((), ymax, {"units": "m", "long_name": "largest wheelset |y| of the run"}),
                       "wall_s": ((), float(r.wall_s), {"units": "s"})},
                      attrs={"speed_m_s": float(speed), "dt_s": float(dt)})


@dataclass
class DivergenceResult:
    """Lowest speed at which the RK4 run stops, per time step (seed §4.2: 56.3 m/s at 5e-5 s).

    Attributes
    ----------
    dts : list of float
        Time steps [s].
    speeds : ndarray
        Speeds tried [m/s].
    dataset : xarray.Dataset
        ``status``, ``message``, ``t_stop`` [s], ``max_abs_y`` [m] along (dt, speed).
    divergence_speeds : dict
        dt → lowest stopping speed [m/s] (NaN when every run went through).
    status, message : str
    """

    dts: list
    speeds: np.ndarray
    dataset: object
    divergence_speeds: dict
    status: str = "ok"
    message: str = ""

    def stop_message(self, dt: float) -> str:
        """The stop message of the lowest stopping speed at ``dt`` ("" when none stopped)."""
        v = self.divergence_speeds[dt]
        if not math.isfinite(v):
            return ""
        return str(self.dataset["message"].sel(dt=dt, speed=v).values)

    def to_xarray(self):
        ds = self.dataset.copy()
        ds["divergence_speed"] = ("dt", [self.divergence_speeds[d] for d in self.dts],
                                  {"units": "m/s", "long_name": "lowest speed at which the RK4 run stops"})
        ds.attrs.update(status=self.status, message=self.message)
        return ds

    def plot(self, **kwargs):
        from railhunt.plots import chaos as plots_chaos

        return plots_chaos.plot_divergence(self, **kwargs)


def divergence_speed(params: WagonParameters | str | Path | None = None, *, dts=(5e-5, 2.5e-5),
                     speeds=np.arange(50.0, 58.0, 0.5), duration: float = 25.0, perturb_y: float = 0.005,
                     scheduler=None, out_dir=None, n_workers=None, progress=None) -> DivergenceResult:
    """The lowest speed at which a perturbed RK4 run stops, for each time step (seed §4.2).

    Parameters
    ----------
    params : WagonParameters or path, optional
    dts : sequence of float
        RK4 steps [s] (seed: 5e-5; it says < 1e-5 is needed after 56.3 m/s).
    speeds : sequence of float
        Speeds tried [m/s]; every one is run (a stop need not be monotone in speed).
    duration : float
        Simulated time per run [s] (seed: 25).
    perturb_y : float
        Initial lateral displacement of every wheelset [m].
    scheduler, out_dir, n_workers, progress
        As for :func:`chaos_scan`; each time step's runs go to ``out_dir/dt_<dt>``.

    Returns
    -------
    DivergenceResult
        A stop is any status but "ok": "derailed" (|y| beyond the contact table), "wheel_unloaded"
        or "diverged" (non-finite state).
    """
    import xarray as xr

    from railhunt.dynamics.sweep import run_sweep

    dts = positive_values("time steps dts", dts, "s")
    speeds = np.asarray(positive_values("speeds", speeds, "m/s"))
    if params is None or isinstance(params, (str, Path)):
        params = load_parameters(params)
    pj = _params_json(params)
    pieces, found, failed = [], {}, []
    with tempfile.TemporaryDirectory(prefix="railhunt-diverge-") as tmp:
        base = Path(out_dir or tmp)
        for d in dts:
            sw = run_sweep(divergence_task, speeds.tolist(), out_dir=base / f"dt_{d:g}", scheduler=scheduler,
                           n_workers=n_workers, progress=progress, dim="speed", params_json=pj, dt=d,
                           duration=float(duration), perturb_y=float(perturb_y))
            ds = sw.dataset.load().reindex(speed=speeds)
            if sw.failed:
                failed.append(f"dt {d:g}: {sw.message}")
            st = [str(s) for s in ds["status"].values]
            stops = [v for v, s in zip(speeds, st) if s not in ("ok", "nan")]
            found[d] = float(min(stops)) if stops else math.nan
            pieces.append(ds.expand_dims(dt=[d]))
    ds = xr.concat(pieces, dim="dt", combine_attrs="drop_conflicts")
    ds["dt"].attrs["units"] = "s"
    ds["speed"].attrs["units"] = "m/s"
    res = DivergenceResult(dts, speeds, ds, found, status="partial" if failed else "ok")
    parts = [f"dt {d:g} s: " + (f"stops from {speed_g(found[d])}" if math.isfinite(found[d])
                                else f"no stop up to {speed_g(speeds.max())}") for d in dts]
    res.message = f"{res.status}: " + "; ".join(parts) + ("; " + "; ".join(failed) if failed else "")
    return res
