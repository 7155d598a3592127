"""Chaos of any vehicle's hunting (seed §4.2): the class of motion (Poincaré section, largest
Lyapunov exponent) at chosen speeds, and the lowest speed at which a fixed-step run stops, on any
:class:`~railhunt.vehicle.model.VehicleModel` (the Y25's :class:`~railhunt.vehicle.wagon.WagonModel`
included).

Seed §4.2: "after about 52 m/s oscillations are chaotic. These chaotic motions diverge at a speed of
about 56.3 m/s with a time step of 5.0E-5 sec ... Chaotic behaviour appears around 42 m/s and after
52 m/s." This module measures the same things with the generic machinery of
:mod:`railhunt.dynamics.chaos`:

* :func:`motion_at_speed` — one constant-speed run from every wheelset ``perturb_y`` to the left
  (``method="rk4_split"``: :func:`railhunt.studies.vehicle_hunting.run`, dry friction by the split
  scheme, the automatic step with its check or a fixed ``dt``; ``method="rk4"``: the seed's
  integrator, classical RK4 on the whole right-hand side with the friction states integrated with
  their rates, seed eq. (6), :func:`railhunt.studies.chunked_run.run_in_chunks`); a Poincaré section
  of the motion after the transient (the leading wheelset's lateral velocity through zero
  downwards; recorded: its lateral displacement and that of the vehicle's frequency body, the
  rearmost bogie frame, else the rearmost wheelset; the Y25's bogie 2); the largest Lyapunov
  exponent of the full system by Benettin's two-trajectory method started on the attractor,
  integrated with error control on the kernel's right-hand side; and the class (stationary,
  periodic, quasi-periodic, chaotic) from :func:`railhunt.dynamics.chaos.classify_motion`
  (:func:`motion_verdict`).
* :func:`chaos_scan` — that over many speeds, in this process or on Dask
  (:func:`railhunt.dynamics.sweep.run_sweep`, saved run by run, resumable).
* :func:`divergence_speed` — for each time step, the lowest speed at which the fixed-step run stops.

Doubt: the thresholds (:data:`LYAPUNOV_TOL` 0.1 1/s, the 5 µm separation :data:`LYAPUNOV_D0`) were
measured on the Y25's flange cycles; on a vehicle whose motion has other scales they are a choice,
not a measurement.

Non-smooth elements and the Lyapunov estimate
---------------------------------------------
The Kolsch dry-friction rate (seed eq. (6)), dK/dt = C0·ẋ·(1 − ½(sign(ẋK) + 1)|2K/F_D|^m), is
*continuous* across its switching surface ẋK = 0, and the clearance stops are piecewise linear
(continuous force); for a vector field that is continuous across a switching surface the saltation
matrix of the variational equations, S = I + (f⁺ − f⁻)nᵀ/(nᵀf⁻) (Müller 1995, "Calculation of
Lyapunov exponents for dynamic systems with discontinuities", Chaos, Solitons & Fractals 5,
1671–1681), is the identity. The elastic wheel–rail contact with the Kelvin–Voigt normal law
(``contact.normal_damping_law = "kelvin_voigt"``) is not continuous: its normal force N = max(0, C
δ^1.5 + c δ̇) (docs/equations.md §W7) jumps by c·δ̇ when a contact closes — at the flange root and
the flange, where the gap closes with the lateral motion (dg/dy ≈ 0.17 and 0.9 in the table, ẏ up
to ~0.1 m/s), by up to a few kN. Two trajectories a separation d apart close it at times ~d/δ̇
apart, and their separation jumps by the saltation. Fixed-step RK4 does not locate the event: at
the seed's 5e-5 s the state moves ~5 µm per step, as much as the Benettin separation, so the two
trajectories mostly meet the jump within the same step and the two-trajectory estimate misses the
saltation (:mod:`railhunt.dynamics.chaos`, with the impact Van der Pol oscillator as a reference: a
stable cycle for which fixed-step RK4 gives +0.38 at every step). Measured on the Y25's elastic
(Kelvin–Voigt) 40 m/s flange cycle (start: 15 s "rk4_split" + 5 s RK4 from the 5 mm perturbation;
d0 = 0.05; 20 s after 2 s alignment): RK4 gives λ = 8.3 ± 0.4 1/s at 5e-5 s, 6.3 ± 0.3 at 2.5e-5 s,
3.4 ± 0.4 at 1e-5 s and 1.7 ± 0.5 at 5e-6 s — falling with the step, never converged — at every d0
from 0.005 to 0.5 and every renormalisation interval from 1 step to 100 ms; Dormand–Prince with
error control (rtol 1e-8) gives 0.06 ± 0.17 1/s. Two trajectories 0.04 µm apart in the lateral
coordinates stay within 0.16 µm of each other over 10 s with Dormand–Prince (rtol 1e-8) and
separate to 30 µm with RK4 at 5e-5 s (1.6 µm at 5e-6 s): the model's cycle is stable, the
sensitivity belongs to the discretisation. It stays small against the motion (the RK4 run's
Poincaré points scatter by 8 µm in wheelset 1's y, 1.2e-3 of the 6.4 mm amplitude), which is why
the section looked periodic while λ said chaos.

The default Hunt–Crossley normal law is continuous at first touch, and on it fixed-step RK4 and
error control agree (tests/test_chaos.py). Either way the Lyapunov run integrates the reference and
the companion trajectory with error control (:func:`~railhunt.dynamics.chaos.lyapunov_dopri5`, rtol
:data:`LYAPUNOV_RTOL`, renormalised every :data:`LYAPUNOV_INTERVAL`); ``lyapunov_method="rk4"``
keeps the seed's integrator for comparison. The motion itself (the run and its Poincaré section) is
integrated with a fixed RK4 step (the seed's 5e-5 s in the report, :data:`MOTION_DT`), whose cycle
agrees with the fine-step and error-controlled ones at the motion's scale.

The separation is d0 = 0.05 in the norm of :func:`lyapunov_scale`, 5 µm in the coordinates — the
resolution at which the Poincaré points are counted (``point_tol`` = 1e-3 of a ~5 mm amplitude) and
small against the millimetre scales of the non-smooth elements (flange, clearance stops, the stick
displacement F_D/C_h ≈ 2 mm of the primary friction), so a finite-size exponent (Aurell, Boffetta,
Crisanti, Paladin & Vulpiani 1997, J. Phys. A 30, 1–26) at the scale of the classification; on the
40 m/s cycle d0 = 0.005 gave the same (0.13 ± 0.28 1/s over 5 s). The norm (:func:`lyapunov_scale`,
from the assembled vehicle's state kinds) weights 0.1 mm (mrad) of a coordinate like 1 mm/s
(mrad/s) of a rate and 1 kN (kN m) of a friction state: with a scale of 1 N the friction states
dominate the norm, and an element that creeps towards saturation in steady slip, whose rate decays
algebraically, then shows up as a slow spurious contraction.

The renormalisation interval (10 ms) keeps the growth between renormalisations below exp(λ·10 ms) ≈
1.1 for λ up to 10 1/s; 2 ms gave the same estimate. The initial separation direction is not the
most unstable one; its misalignment c biases the estimate by ln(c)/T. It starts as the flow
direction plus a generic one (:func:`_start_direction`), and the first ``lyapunov_align`` seconds
of renormalisations are discarded (the separation aligns with the most unstable direction at the
rate of the gap between the two largest exponents); λ is the mean log-growth after it, over whole
periods of the section (:func:`_aligned_estimate`).
"""
from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field
import numpy as np

from railhunt.dynamics.chaos import (LyapunovResult, MotionClass, classify_motion, lyapunov_dopri5,
                                     lyapunov_rk4, poincare_section)
from railhunt.errors import RailhuntInputError, positive_values
from railhunt.solver.threads import copy_for_thread, run_threads
from railhunt.studies.hunting_threshold import HUNTING_THRESHOLD
from railhunt.text import speed_g, stopped
from railhunt.vehicle import kernel as K

__all__ = ["MotionResult", "motion_at_speed", "motion_task", "motion_verdict", "motion_dataset", "ChaosScanResult",
           "chaos_scan", "DivergenceResult", "divergence_speed", "lyapunov_scale", "recorded_states",
           "MOTION_CLASSES", "MOTION_METHODS"]

#: Classes of motion, in the order of the plots' colours.
MOTION_CLASSES = ("stationary", "periodic", "quasi-periodic", "chaotic", "uncertain", "stopped")
#: Integrators of the motion run: "rk4_split" (RK4, dry friction solved at the end of every step;
#: the vehicle's automatic step unless ``dt``) and "rk4" (the seed's: RK4 on everything, friction
#: states with their rates, seed eq. (6); ``dt`` default :data:`MOTION_DT`).
MOTION_METHODS = ("rk4_split", "rk4")
#: Separation of the Benettin trajectories in the norm of :func:`lyapunov_scale` [-]: 5 µm in the
#: coordinates, a finite-size exponent (module docstring).
LYAPUNOV_D0 = 0.05
#: RK4 steps between renormalisations (``lyapunov_method="rk4"``).
LYAPUNOV_RENORMALISE = 20
#: Relative tolerance of the error-controlled Lyapunov run [-] (measured on the Y25's 40 m/s flange
#: cycle, Kelvin–Voigt contact: 1e-6 does not resolve the contact events at the separation d0 and
#: gives +4.7 1/s; 1e-7, 1e-8 and 1e-9 give −0.06, +0.02 and +0.03 ± 0.2 1/s over 5 s).
LYAPUNOV_RTOL = 1e-8
#: Time between renormalisations of the error-controlled run [s] (2 ms gave the same estimate).
LYAPUNOV_INTERVAL = 0.01
#: Largest number of Poincaré points kept per speed in a scan.
MAX_SECTION_POINTS = 400
#: λ_max above which (and above 3 standard errors) a motion is chaotic [1/s]. On a periodic or
#: quasi-periodic attractor λ_max = 0; the finite-size estimate over T = 30 s deviates by O(1/T)
#: ≈ 0.03 1/s plus its fluctuation. 0.1 1/s is an e-fold in 10 s (~30 hunting periods). Measured
#: with the defaults on the Y25's elastic flange cycles (seed integrator): +0.006 … +0.05 1/s
#: (standard errors 0.01–0.09) on the periodic ones at 30–42 m/s, +1.4 … +2.5 1/s on the chaotic
#: ones at 46–56 m/s (Kelvin–Voigt contact); docs/seed-comparison.md §3 on the default contact.
LYAPUNOV_TOL = 0.1
#: Speeds of the report's scan as fractions of the linear critical speed (quick, full): on the Y25
#: (39.7 m/s) 30, 46, 52 and 56 m/s, the Y25 report's quick speeds, and 30–56 m/s.
QUICK_FRACTIONS = (0.75, 1.15, 1.3, 1.4)
FULL_FRACTIONS = (0.75, 0.95, 1.05, 1.15, 1.25, 1.3, 1.35, 1.4)
#: Step of the report's motion runs [s] (the seed's RK4 step, §4.2). Measured on the Y25's quick scan
#: (29.8, 45.6, 51.6, 55.6 m/s): at 5e-5 s periodic, chaotic (λ 4.79 1/s), quasi-periodic (0.083),
#: periodic (0.031); at the automatic 0.5 ms step of the split scheme quasi-periodic (0.124),
#: chaotic (4.29), quasi-periodic (0.038), quasi-periodic (0.056). Why the coarser step's sections
#: look quasi-periodic is not shown.
MOTION_DT = 5e-5
#: Averaging time of the Lyapunov estimate after its alignment [s] (:func:`motion_at_speed`).
LYAPUNOV_TIME = 30.0
#: Range of the divergence runs as fractions of the linear critical speed (the Y25's 52–57 m/s).
DIVERGENCE_FRACTIONS = (1.3, 1.45)


def lyapunov_scale(model) -> np.ndarray:
    """Scale of each state in the Lyapunov norm: 1e-4 m or rad for coordinates, 1e-3 m/s or rad/s
    for rates, 1e3 N or N m for first-order (friction) states (module docstring), from the
    assembled vehicle's state kinds."""
    return np.array([1e-4, 1e-3, 1e3])[model.state_kinds()]


def recorded_states(model, coordinate: str | None = None) -> tuple[str, list[str]]:
    """(section state, recorded coordinates): the leading wheelset's lateral velocity; its lateral
    displacement and ``coordinate`` (default the frequency body's lateral displacement,
    :mod:`railhunt.studies.outputs`), which must be a displacement [m]."""
    from railhunt.studies.outputs import from_model

    lead = max(model.description.wheelsets, key=lambda w: w.position[0]).name
    if coordinate is None:
        coordinate = f"{from_model(model).frequency_body}_y"
    rec = [f"{lead}_y"] + ([coordinate] if coordinate != f"{lead}_y" else [])
    units = {n: u for n, u, _ in model.state_table()}
    for n in rec + [f"{lead}_y_rate"]:
        if n not in units:
            raise RailhuntInputError(f"coordinate {n!r} is not a state of {model.name} (see its state table)")
    for n in rec:
        if units[n] != "m":
            raise RailhuntInputError(f"coordinate {n!r} must be a displacement [m], it is in {units[n]}")
    return f"{lead}_y_rate", rec


def _aligned_estimate(lyap: LyapunovResult, align: float, period: float = math.nan, n_batches: int = 10):
    """(λ, standard error) from the renormalisations after the first ``align`` seconds [1/s].

    The log-growths are summed in ``n_batches`` batches of equal length; with a finite ``period``
    [s] (the section's return time) each batch spans a whole number of periods and the remainder
    at the end is dropped. Reason: on a limit cycle the aligned separation is the flow direction
    f(x), whose length varies along the orbit, so the log-growth over a stretch of time is
    ln|f(x_end)|/|f(x_start)| — zero over whole periods, but O(1) over arbitrary ones (measured on
    the Y25: ±0.1 1/s over 10 s batches at 30 m/s), which would inflate both the estimate and its
    error.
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
    ln(1/c) ≈ 2.3 for a generic direction alone (c ≈ 1/√84 on the Y25), which decays only as fast
    as the least-damped transversal mode (slow where sticking friction elements are nearly
    undamped).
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
    """Outcome of :func:`motion_at_speed`: the class of a vehicle's motion at one speed.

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
    options : dict
    status, message : str
        ``status`` is "ok", or the run's stop status ("derailed", "wheel_unloaded", "diverged").
    check_label, check_lyapunov_exponent, check_lyapunov_standard_error : str, float, float
        With ``check_rtol``: the class and the exponent ± its error [1/s] of the Lyapunov run
        repeated at that tolerance ("" and NaN where it was not repeated).
    lyapunov_converged : bool or None
        Whether the two estimates agree within 3 combined standard errors (None: not checked).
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
    options: dict = field(default_factory=dict)
    wall_s: float = 0.0
    status: str = "ok"
    message: str = ""
    check_label: str = ""
    check_lyapunov_exponent: float = math.nan
    check_lyapunov_standard_error: float = math.nan
    lyapunov_converged: bool | None = None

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
        if self.check_label:
            ds.attrs.update(check_label=self.check_label, check_lyapunov_exponent_per_s=self.check_lyapunov_exponent,
                            check_lyapunov_standard_error_per_s=self.check_lyapunov_standard_error,
                            lyapunov_converged=int(bool(self.lyapunov_converged)))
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


@dataclass
class _Run:
    """A constant-speed run of :func:`_run`: samples, how it ended, its step."""

    t: np.ndarray
    states: np.ndarray
    status: str
    message: str
    t_stop: float
    dt: float
    wall_s: float
    note: str = ""              # the automatic step's note where its accuracy is not shown


def _run(model, speed: float, duration: float, *, x0, perturb_y: float, dt, method: str,
         output_interval: float) -> _Run:
    """One run at ``speed`` [m/s] over ``duration`` [s] from ``x0`` (default the static
    equilibrium with every wheelset ``perturb_y`` [m] to the left) by ``method``
    (:data:`MOTION_METHODS`)."""
    from railhunt.studies import vehicle_hunting as H

    if method == "rk4_split":
        pert = None if x0 is not None else {f"{w.name}_y": perturb_y for w in model.description.wheelsets}
        r = H.run(model, speed, duration, x0=None if x0 is None else np.array(x0, dtype=float),
                  perturbation=pert, dt=dt, output_interval=output_interval)
        note = r.step.note() if r.step is not None and not r.step.shown else ""
        return _Run(r.t, r.states, r.status, r.message, float(r.t_stop), float(r.dt), r.wall_s, note)
    from railhunt.studies.chunked_run import run_in_chunks

    if x0 is None:
        x0 = model.place_wheelsets(model.static_equilibrium(speed=speed), perturb_y)
    dt = MOTION_DT if dt is None else H.positive_step(dt)
    r = run_in_chunks(model, speed, duration, np.array(x0, dtype=float), method="rk4", dt=dt,
                      output_interval=output_interval, stop_reasons=H.stop_reasons(model))
    return _Run(r.t, r.x, r.status, r.message, float(r.t_stop), dt, r.wall_s)


def motion_at_speed(model, speed: float, *, duration: float = 30.0, transient: float = 15.0, dt: float | None = None,
                    method: str = "rk4_split", lyapunov_time: float = LYAPUNOV_TIME, lyapunov_align: float = 5.0,
                    coordinate: str | None = None, perturb_y: float = 0.005, output_interval: float = 1e-3,
                    d0: float = LYAPUNOV_D0, lyapunov_method: str = "dopri5", lyapunov_rtol: float = LYAPUNOV_RTOL,
                    lyapunov_interval: float = LYAPUNOV_INTERVAL, renormalise_every: int = LYAPUNOV_RENORMALISE,
                    amplitude_tol: float = HUNTING_THRESHOLD, lyapunov_tol: float = LYAPUNOV_TOL,
                    point_tol: float = 1e-3, check_rtol: float | None = None, x0=None) -> MotionResult:
    """Classify the motion of ``model`` at a constant speed (seed §4.2).

    Parameters
    ----------
    model : VehicleModel
        Any assembled vehicle.
    speed : float
        Vehicle speed [m/s].
    duration : float
        Simulated time of the run [s].
    transient : float
        Time discarded before the Poincaré section [s].
    dt : float, optional
        Step of the run [s]: with "rk4_split" default the vehicle's automatic step (sized and
        checked; the message says where its accuracy is not shown), with "rk4" default
        :data:`MOTION_DT` (the seed's 5e-5 s). Also the step of ``lyapunov_method="rk4"``.
    method : {"rk4_split", "rk4"}
        Integrator of the run (:data:`MOTION_METHODS`).
    lyapunov_time : float
        Averaging time of the Lyapunov estimate after alignment [s]; 0 skips it (the section alone).
    lyapunov_align : float
        Time of renormalisations discarded first, while the separation aligns [s].
    coordinate : str, optional
        State recorded at the crossings besides the leading wheelset's lateral displacement, a
        displacement [m] (default the frequency body's lateral displacement: the Y25's
        ``bogie2_y``); it is the ordinate of the scan's diagram.
    perturb_y : float
        Initial lateral displacement of every wheelset [m] (ignored with ``x0``).
    output_interval : float
        Sampling of the run [s]; the section is interpolated linearly between samples, with an
        error ≤ Δt²/8·|ÿ| ≈ 2e-7 m for 5 mm at 3 Hz and 1 ms (below ``point_tol``·amplitude).
    d0 : float
        Benettin separation [-] in the norm of :func:`lyapunov_scale` (module docstring).
    lyapunov_method : {"dopri5", "rk4"}
        Integrator of the two Benettin trajectories: "dopri5" (error-controlled, ``lyapunov_rtol``,
        renormalised every ``lyapunov_interval`` [s]; resolves the contact's switching events,
        module docstring) or "rk4" (the fixed step ``dt``, default :data:`MOTION_DT`, renormalised
        every ``renormalise_every`` steps: the exponent of that discretisation, which for a
        normal force that jumps at first touch is not the model's).
    lyapunov_rtol : float
        Relative tolerance of "dopri5" [-] (absolute: 1e-3 × it, in state units).
    lyapunov_interval : float
        Time between renormalisations with "dopri5" [s].
    renormalise_every : int
        RK4 steps between renormalisations with "rk4".
    amplitude_tol : float
        Below this half peak-to-peak motion the vehicle is stationary [m] (no Lyapunov run).
    lyapunov_tol : float
        Threshold of "chaotic" [1/s] (see :data:`LYAPUNOV_TOL`).
    point_tol : float
        Section points closer than point_tol·amplitude are one [-].
    check_rtol : float, optional
        Where the class is chaotic, quasi-periodic or uncertain, repeat the "dopri5" Lyapunov run
        from the same start at this tolerance [-] (e.g. 1e-9): an exponent that is the model's, not
        the tolerance's, agrees within the standard errors; the message says where it does not.
    x0 : array_like, optional
        Start state (default: the perturbed static equilibrium).

    Returns
    -------
    MotionResult

    Notes
    -----
    The Lyapunov run starts from the run's final state (on the attractor after ``duration``) and
    integrates the reference and a companion trajectory of the kernel's right-hand side with the
    friction states as rate states (seed eq. (6)), by default with error control. A derailment or a
    non-finite state ends it with status "diverged" ("rk4" does not check for derailment).
    """
    wall0 = time.perf_counter()
    speed = float(speed)
    if not (math.isfinite(speed) and speed > 0):
        raise RailhuntInputError(f"speed must be finite and > 0 [m/s], got {speed!r}")
    if not (0 <= transient < duration):
        raise RailhuntInputError(f"transient must be in [0, duration) [s], got {transient!r}")
    if lyapunov_time < 0 or lyapunov_align < 0:
        raise RailhuntInputError("lyapunov_time and lyapunov_align must be >= 0 [s]")
    if method not in MOTION_METHODS:
        raise RailhuntInputError(f"method must be one of {', '.join(MOTION_METHODS)}, not {method!r}")
    if lyapunov_method not in ("dopri5", "rk4"):
        raise RailhuntInputError(f"lyapunov_method must be 'dopri5' or 'rk4', not {lyapunov_method!r}")
    section, rec = recorded_states(model, coordinate)
    i_sec = model.index(section)
    i_rec = [model.index(n) for n in rec]
    options = dict(duration=duration, transient=transient, dt=dt, method=method, lyapunov_time=lyapunov_time,
                   lyapunov_align=lyapunov_align, section=section, coordinate=rec[-1], d0=d0,
                   lyapunov_method=lyapunov_method, lyapunov_rtol=lyapunov_rtol, lyapunov_interval=lyapunov_interval,
                   renormalise_every=renormalise_every, perturb_y=perturb_y, output_interval=output_interval)
    r = _run(model, speed, duration, x0=x0, perturb_y=perturb_y, dt=dt, method=method,
             output_interval=output_interval)
    options["run_dt"] = r.dt
    w = r.t >= transient
    t_w = r.t[w]
    series = r.states[w][:, i_rec]
    empty = np.empty((0, len(rec)))
    if r.status != "ok" or t_w.size < 3:
        return MotionResult(speed, "stopped", math.nan, math.nan, math.nan, math.nan, np.empty(0), empty, rec,
                            t_w, series, options=options, wall_s=time.perf_counter() - wall0, status=r.status,
                            message=stopped(r.message))
    sec = poincare_section(t_w, r.states[w], coordinate=i_sec, value=0.0, direction=-1)
    pts = sec.points[:, i_rec]
    amplitude = float(np.max(0.5 * np.ptp(series, axis=0)))
    freq = float(1.0 / np.mean(np.diff(sec.times))) if sec.times.size >= 2 else math.nan
    lyap = None
    lam = se = math.nan
    if lyapunov_time > 0 and amplitude >= amplitude_tol:
        model.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
        args = model.args([0.0], [speed])
        x_start = np.ascontiguousarray(r.states[-1])
        scale = lyapunov_scale(model)
        t_start = float(r.t[-1])
        direction = _start_direction(x_start, args, scale, t_start)
        def controlled(rtol):
            return lyapunov_dopri5(K.vehicle_rhs, x_start, args, interval=lyapunov_interval,
                                   t_total=lyapunov_align + lyapunov_time, t0=t_start, d0=d0, rtol=rtol,
                                   atol=1e-3 * rtol, scale=scale, direction=direction, check=K.vehicle_check)

        if lyapunov_method == "dopri5":
            lyap = controlled(lyapunov_rtol)
        else:
            lyap = lyapunov_rk4(K.vehicle_rhs, x_start, args, dt=MOTION_DT if dt is None else float(dt),
                                t_total=lyapunov_align + lyapunov_time, t0=t_start, d0=d0,
                                renormalise_every=renormalise_every, scale=scale, direction=direction)
        if lyap.status == "ok":
            lam, se = _aligned_estimate(lyap, lyapunov_align, 1.0 / freq if freq > 0 else math.nan)
    cls, msg = motion_verdict(speed, amplitude, lyap, lam, se, pts, freq, amplitude_tol=amplitude_tol,
                              lyapunov_tol=lyapunov_tol, point_tol=point_tol)   # stationary: the section alone
    check = {}
    if (check_rtol is not None and lyap is not None and lyapunov_method == "dopri5"
            and cls.label in ("chaotic", "quasi-periodic", "uncertain")):
        options["check_rtol"] = float(check_rtol)
        lyap2 = controlled(float(check_rtol))
        lam2 = se2 = math.nan
        if lyap2.status == "ok":
            lam2, se2 = _aligned_estimate(lyap2, lyapunov_align, 1.0 / freq if freq > 0 else math.nan)
        cls2, _ = motion_verdict(speed, amplitude, lyap2, lam2, se2, pts, freq, amplitude_tol=amplitude_tol,
                                 lyapunov_tol=lyapunov_tol, point_tol=point_tol)
        converged = bool(abs(lam - lam2) <= 3 * math.hypot(se, se2))      # False with a NaN
        check = dict(check_label=cls2.label, check_lyapunov_exponent=lam2, check_lyapunov_standard_error=se2,
                     lyapunov_converged=converged)
        msg += (f"; at rtol {check_rtol:g}: {cls2.label}, λ_max = {lam2:.3g} ± {se2:.2g} 1/s"
                + ("" if converged else f" (λ_max not converged in the tolerance: rtol {lyapunov_rtol:g} and "
                                        f"{check_rtol:g} differ by more than 3 standard errors)"))
    if r.note:
        msg += f"; {r.note}"
    return MotionResult(speed, cls.label, lam, se, amplitude, freq, sec.times, pts, rec, t_w, series,
                        classification=cls, lyapunov=lyap, options=options, wall_s=time.perf_counter() - wall0,
                        status="ok", message=msg, **check)


def motion_dataset(r: MotionResult):
    """A :class:`MotionResult` as one speed of a :class:`ChaosScanResult` dataset: ``label``,
    ``lyapunov_exponent`` [1/s], ``lyapunov_standard_error`` [1/s], ``amplitude`` [m],
    ``frequency_hz``, ``n_points``, ``n_distinct``, ``section_points`` (k, coordinate) [m]
    (NaN-padded to :data:`MAX_SECTION_POINTS`), ``status``, ``message``, ``wall_s``, and the
    ``check_rtol`` repetition's ``check_label``, ``check_lyapunov_exponent`` and
    ``check_lyapunov_standard_error`` [1/s] ("" and NaN where none)."""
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
         "check_label": ((), r.check_label),
         "check_lyapunov_exponent": ((), r.check_lyapunov_exponent,
                                     {"units": "1/s", "long_name": "largest Lyapunov exponent at check_rtol"}),
         "check_lyapunov_standard_error": ((), r.check_lyapunov_standard_error, {"units": "1/s"}),
         "section_points": (("k", "coordinate"), pts, {"units": "m", "long_name": "Poincaré section points"})},
        coords={"coordinate": list(r.section_names)})


# --- many speeds ------------------------------------------------------------------------------------
def motion_task(speed, *, recipe: str, digest: str, **kw):
    """One :func:`motion_at_speed` of the vehicle of ``recipe``
    (:func:`railhunt.studies.speed_sweep.model_recipe`) as :func:`motion_dataset` (a sweep task)."""
    from railhunt.studies.speed_sweep import model_from_recipe

    model = model_from_recipe(recipe)
    if model.digest() != digest:
        raise RuntimeError("the chaos scan's worker built another vehicle than the scan's from its recipe")
    ds = motion_dataset(motion_at_speed(model, float(speed), **kw))
    ds.attrs["speed_m_s"] = float(speed)
    return ds


@dataclass
class ChaosScanResult:
    """Class of motion and largest Lyapunov exponent versus speed.

    Attributes
    ----------
    dataset : xarray.Dataset
        :func:`motion_dataset` variables along ``speed``.
    coordinate : str
        The recorded coordinate drawn against speed.
    section : str
        The state whose downward zero crossings are the section.
    status, message : str
    """

    dataset: object
    coordinate: str = "bogie2_y"
    section: str = "wheelset1_y_rate"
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
        ds.attrs.update(chaos_onset_m_s=self.chaos_onset(), status=self.status, message=self.message,
                        section=self.section)
        return ds

    def plot(self, **kwargs):
        """Poincaré values versus speed coloured by class, and λ_max versus speed."""
        from railhunt.plots import chaos as plots_chaos

        return plots_chaos.plot_chaos_scan(self, **kwargs)


def _announced(progress, value, fn, *args, **kw):
    """A call of ``fn(*args, **kw)`` that first reports ``progress(value)``."""
    def call():
        if progress:
            progress(value)
        return fn(*args, **kw)
    return call


def chaos_scan(model, speeds, *, scheduler=None, n_workers: int | None = None, out_dir=None, progress=None,
               threads: int | None = None, **kw) -> ChaosScanResult:
    """:func:`motion_at_speed` at every speed.

    Parameters
    ----------
    model : VehicleModel
        Any assembled vehicle.
    speeds : sequence of float
        Speeds [m/s].
    scheduler : None, "serial", str or distributed.Client
        None (and no ``n_workers``): in this process, the speeds on ``threads`` threads, each on a
        copy of the model (:meth:`~railhunt.vehicle.model.VehicleModel.thread_copy`; the same runs,
        so the same answer as one after the other), ``progress(speed)`` as each starts. Otherwise
        the speeds run through :func:`railhunt.dynamics.sweep.run_sweep` (``"serial"``: in this
        process; a scheduler's address or a Client; None with ``n_workers``: a local cluster), each
        saved as it finishes (to ``out_dir``; a rerun resumes), the vehicle rebuilt in the workers
        from its recipe, and ``progress(done, total)``.
    n_workers : int, optional
        Workers of the local cluster.
    out_dir : path, optional
        With a scheduler: where each speed's result is saved (default a temporary directory).
    threads : int, optional
        Threads of the in-process scan (default :func:`railhunt.solver.threads.default_threads`).
    **kw
        Passed to :func:`motion_at_speed` (``duration``, ``dt``, ``method``, ``lyapunov_time``, ...).

    Returns
    -------
    ChaosScanResult
    """
    import xarray as xr

    speeds = positive_values("speeds", speeds, "m/s")
    section, rec = recorded_states(model, kw.get("coordinate"))
    failed = ""
    if scheduler is None and n_workers is None:
        pieces = run_threads([_announced(progress, v, motion_at_speed, copy_for_thread(model, threads), v, **kw)
                              for v in speeds], threads)
        pieces = [motion_dataset(p) for p in pieces]
        ds = xr.concat(pieces, dim="speed").assign_coords(speed=("speed", speeds, {"units": "m/s"}))
        status = "ok"
    else:
        from railhunt.dynamics.sweep import run_sweep
        from railhunt.studies.speed_sweep import model_recipe

        with tempfile.TemporaryDirectory(prefix="railhunt-chaos-") as tmp:
            sw = run_sweep(motion_task, speeds, out_dir=out_dir or tmp, scheduler=scheduler, n_workers=n_workers,
                           progress=progress, dim="speed", recipe=model_recipe(model), digest=model.digest(),
                           **kw)
            ds = sw.dataset.load()
        status = "ok" if sw.status == "ok" else sw.status
        failed = sw.message if sw.failed else ""
        if "label" not in ds:
            return ChaosScanResult(ds, coordinate=rec[-1], section=section, status="failed",
                                   message=f"failed: {sw.message}")
    res = ChaosScanResult(ds, coordinate=rec[-1], section=section, status=status)
    onset = res.chaos_onset()
    counts = {c: res.labels.count(c) for c in MOTION_CLASSES if c in res.labels}
    res.message = (f"{status}: {len(speeds)} speeds ({', '.join(f'{n} {c}' for c, n in counts.items())}); "
                   + (f"chaotic from {speed_g(onset)}" if math.isfinite(onset) else "no chaotic speed")
                   + (f"; {failed}" if failed else ""))
    return res


# --- the speed of divergence --------------------------------------------------------------------------
@dataclass
class DivergenceResult:
    """Lowest speed at which the fixed-step run stops, per time step (seed §4.2: 56.3 m/s at 5e-5 s).

    Attributes
    ----------
    dts : list of float
        Time steps [s].
    speeds : ndarray
        Speeds tried [m/s].
    dataset : xarray.Dataset
        ``status``, ``message``, ``t_stop`` [s], ``max_abs_y`` [m], ``wall_s`` [s] along (dt, speed).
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
                                  {"units": "m/s", "long_name": "lowest speed at which the fixed-step run stops"})
        ds.attrs.update(status=self.status, message=self.message)
        return ds

    def plot(self, **kwargs):
        from railhunt.plots import chaos as plots_chaos

        return plots_chaos.plot_divergence(self, **kwargs)


def divergence_speed(model, *, speeds, dts=(5e-5,), duration: float = 25.0, perturb_y: float = 0.005,
                     method: str = "rk4_split", progress=None, threads: int | None = None) -> DivergenceResult:
    """The lowest speed [m/s] at which a perturbed fixed-step run stops, for each time step (seed §4.2).

    Parameters
    ----------
    model : VehicleModel
        Any assembled vehicle.
    speeds : sequence of float
        Speeds tried [m/s]; every one is run (a stop need not be monotone in speed).
    dts : sequence of float
        RK4 steps [s] (seed: 5e-5; it says < 1e-5 is needed after 56.3 m/s).
    duration : float
        Simulated time per run [s] (seed: 25).
    perturb_y : float
        Initial lateral displacement of every wheelset [m].
    method : {"rk4_split", "rk4"}
        Integrator of the runs (:data:`MOTION_METHODS`; "rk4" is the seed's).
    progress : callable, optional
        ``progress(speed)`` as each run starts.
    threads : int, optional
        The runs on this many threads, each on a copy of the model (default
        :func:`railhunt.solver.threads.default_threads`; the same runs as one after the other).

    Returns
    -------
    DivergenceResult
        A stop is any status but "ok": a wheelset beyond its contact table (derailment), a wheel
        unloaded, or a non-finite state.
    """
    import xarray as xr

    if method not in MOTION_METHODS:
        raise RailhuntInputError(f"method must be one of {', '.join(MOTION_METHODS)}, not {method!r}")
    dts = positive_values("time steps dts", dts, "s")
    speeds = np.asarray(positive_values("speeds", speeds, "m/s"))
    ws = [model.index(f"{w.name}_y") for w in model.description.wheelsets]
    pieces, found = [], {}
    for d in dts:
        runs = run_threads([_announced(progress, float(v), _run, copy_for_thread(model, threads), float(v), duration,
                                       x0=None, perturb_y=perturb_y, dt=float(d), method=method,
                                       output_interval=max(5e-3, d)) for v in speeds], threads)
        rows = []
        for r in runs:
            ymax = float(np.max(np.abs(r.states[:, ws]))) if r.states.size else math.nan
            t_stop = (r.t_stop if r.status != "ok" and math.isfinite(r.t_stop)
                      else float(r.t[-1]) if r.t.size else 0.0)
            rows.append((r.status, r.message, t_stop, ymax, r.wall_s))
        ds = xr.Dataset({"status": ("speed", np.array([x[0] for x in rows], dtype=object)),
                         "message": ("speed", np.array([x[1] for x in rows], dtype=object)),
                         "t_stop": ("speed", np.array([x[2] for x in rows]), {"units": "s"}),
                         "max_abs_y": ("speed", np.array([x[3] for x in rows]),
                                       {"units": "m", "long_name": "largest wheelset |y| of the run"}),
                         "wall_s": ("speed", np.array([x[4] for x in rows]), {"units": "s"})},
                        coords={"speed": ("speed", speeds, {"units": "m/s"})})
        stops = [v for v, x in zip(speeds, rows) if x[0] != "ok"]
        found[float(d)] = float(min(stops)) if stops else math.nan
        pieces.append(ds.expand_dims(dt=[float(d)]))
    ds = xr.concat(pieces, dim="dt")
    ds["dt"].attrs["units"] = "s"
    res = DivergenceResult([float(d) for d in dts], speeds, ds, found, status="ok")
    res.message = "ok: " + "; ".join(f"dt {d:g} s: " + (f"stops from {speed_g(found[d])}" if math.isfinite(found[d])
                                                         else f"no stop up to {speed_g(speeds.max())}")
                                     for d in res.dts)
    return res
