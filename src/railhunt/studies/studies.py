"""Three studies of the wagon's hunting (seed §4.3–4.4): frequency versus speed, a bifurcation
diagram from runs on and off the large limit cycle, and the effect of the impact stiffness K_clear.

Every study is a function returning a result object with ``status``, ``message``,
``.to_xarray()`` and ``.plot()`` (drawn by :mod:`railhunt.plots.studies`). The runs are those of
:mod:`railhunt.studies.hunting` (Dask sweeps of :func:`~railhunt.studies.hunting.run_summary_task`);
the impact-stiffness study distributes one task per K_clear with the same machinery.
"""
from __future__ import annotations

import contextlib
import json
import math
import tempfile
import time
import warnings
from dataclasses import dataclass

import numpy as np

from railhunt.studies.hunting import (HUNTING_THRESHOLD, LimitCycleResult, _params_json, limit_cycles,
                                       model_from_json, nonlinear_critical_speed, state_scale)
from railhunt.studies.simulate import BODIES, simulate, positive_values
from railhunt.errors import RailhuntInputError
from railhunt.text import speed_g, speed_range
from railhunt.vehicle import kernel as K
from railhunt.vehicle import layout as L
from railhunt.vehicle.parameters import WagonParameters, load_parameters
from railhunt.vehicle.wagon import WagonModel

__all__ = ["FrequencyResult", "frequency_versus_speed", "BifurcationResult", "bifurcation_diagram",
           "ImpactStiffnessResult", "impact_stiffness_study", "impact_stiffness_task",
           "clearance_penetration", "rk4_step_limit"]

#: Reference amplitude of the fixed-conicity Klingel curve [mm] (EN 15302 quotes λ at 3 mm).
REFERENCE_AMPLITUDE_MM = 3.0
#: Difference of the wheelsets' oscillation amplitudes [m] above which the two branches of
#: :func:`bifurcation_diagram` are different attractors. Half the hunting threshold: runs of 25 s
#: near a bifurcation still differ by up to ~0.35 mm from transients (measured at 20.75 m/s:
#: 2.53 mm after 25 s, 2.24 mm after 50 s), while distinct cycles of this wagon differ by ~0.8 mm
#: (21 m/s: 2.5 and 3.3 mm, stable over 100 s).
COEXISTENCE_THRESHOLD = 5e-4
#: The seed's RK4 step [s] (seed §4.2: 5e-5 s).
SEED_DT = 5e-5


# --- 1. frequency versus speed (seed §4.3, Fig. 17) ---------------------------------------------------
@dataclass
class FrequencyResult:
    """Dominant hunting frequency versus speed beside Klingel's kinematic frequency (seed Fig. 17).

    Attributes
    ----------
    speeds : ndarray (n,)
        Speeds [m/s].
    frequency_hz : ndarray (n,)
        Dominant frequency of bogie 2's lateral motion (Welch, last 5 s of each run) [Hz]; NaN where
        the wagon is stationary or the run failed.
    wheelset_amplitude_mm : ndarray (n,)
        Mean over the four wheelsets of the oscillation amplitude (half peak-to-peak, last 5 s) [mm].
    conicity : ndarray (n,)
        Equivalent conicity (EN 15302) of the contact table at ``wheelset_amplitude_mm`` [-]; NaN where
        that amplitude is below ``min_amplitude_mm`` (default 1 mm, the hunting threshold).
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

    def ratio(self) -> np.ndarray:
        """Measured over Klingel (amplitude-dependent conicity) frequency [-]."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.frequency_hz / self.klingel_hz

    def to_xarray(self):
        import xarray as xr

        return xr.Dataset(
            {"frequency_hz": ("speed", self.frequency_hz,
                              {"units": "Hz", "long_name": "dominant frequency of bogie 2 lateral (Welch)"}),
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
                   "title": "hunting frequency versus speed (seed Fig. 17)"})

    def plot(self, **kwargs):
        from railhunt.plots import studies as plots_studies

        return plots_studies.plot_frequency_versus_speed(self, **kwargs)


def frequency_versus_speed(sweep: LimitCycleResult, params: WagonParameters | None = None, *,
                           model: WagonModel | None = None,
                           reference_amplitude_mm: float = REFERENCE_AMPLITUDE_MM,
                           min_amplitude_mm: float = 1.0) -> FrequencyResult:
    """Hunting frequency versus speed from a sweep, with Klingel's kinematic frequency (seed §4.3).

    Parameters
    ----------
    sweep : LimitCycleResult
        A perturbed constant-speed sweep (:func:`railhunt.studies.hunting.limit_cycles`); its
        ``frequency_hz`` (bogie 2, Welch over the last 5 s) is the measured curve.
    params : WagonParameters, optional
        The wagon the sweep ran (default: the embedded empty Y25 wagon); only its contact table,
        r0 and b0 are used.
    model : WagonModel, optional
        A prepared model (its ``table`` is the contact table); saves rebuilding it.
    reference_amplitude_mm : float
        Amplitude of the fixed-conicity Klingel curve [mm] (default 3 mm, the amplitude at which
        EN 15302 quotes the equivalent conicity).
    min_amplitude_mm : float
        Wheelset amplitude below which no amplitude-dependent conicity is evaluated [mm] (default
        1 mm: below it the equivalent conicity of these profiles rises
        steeply and the run is decaying or barely hunting).

    Returns
    -------
    FrequencyResult

    Notes
    -----
    Klingel (1883): f = V/(2π)·sqrt(λ/(r0·b0)) (:func:`railhunt.dynamics.spectrum.klingel_frequency`).
    Two conicities are used:

    * λ(A) = the EN 15302 equivalent conicity of the contact table at the wheelsets' oscillation
      amplitude A at that speed (mean over the four wheelsets of half the peak-to-peak lateral
      motion over the last 5 s) — the kinematic frequency of a wheelset on these profiles at the
      amplitude it actually hunts with. NaN where A < ``min_amplitude_mm`` (the wagon does not
      hunt, or barely: there is no amplitude to linearise at).
    * λ(A_ref) at ``reference_amplitude_mm`` for every speed: a straight line through the origin.

    The seed (Fig. 17) finds the frequency rising with speed, but not proportionally. Doubt: the
    wagon's frequency is not expected to follow Klingel (the bogie frame, the suspension and flange
    contact change it; seed §4.3); the comparison shows by how much.
    """
    from railhunt.dynamics.spectrum import klingel_frequency

    if model is None:
        model = WagonModel(params or load_parameters())
    g = model.params.geometry
    r0, b0 = float(g.wheel_radius), float(g.half_tape_circle_distance)
    v = np.asarray(sweep.speeds, dtype=float)
    f = np.asarray(sweep.dataset["frequency_hz"].values, dtype=float)
    # only where the wagon hunts: a slow run still decaying after the sweep's duration has a
    # spectral peak too, but it is not a limit cycle
    f = np.where(sweep.hunting_mask(), f, np.nan)
    osc = np.vstack([sweep.oscillation(f"wheelset{i}") for i in range(1, 5)])
    with warnings.catch_warnings():          # all-NaN columns (failed runs) give NaN silently
        warnings.simplefilter("ignore", RuntimeWarning)
        amp_mm = 1e3 * np.nanmean(osc, axis=0)
    hunting = np.isfinite(amp_mm) & (amp_mm >= float(min_amplitude_mm))
    lam = np.full(v.size, np.nan)
    if hunting.any():
        lam[hunting] = model.table.conicity(amp_mm[hunting])[0]
    lam_ref = float(model.table.conicity([float(reference_amplitude_mm)])[0][0])
    kl = klingel_frequency(v, lam, r0, b0)              # NaN where λ is NaN
    kl_ref = klingel_frequency(v, lam_ref, r0, b0)
    n_f = int(np.sum(np.isfinite(f)))
    status = "ok" if n_f else "no-hunting"
    if n_f:
        k = np.flatnonzero(np.isfinite(f))
        msg = (f"ok: {n_f} speeds with a dominant frequency; {f[k[0]]:.2f} Hz at {speed_g(v[k[0]])} to {f[k[-1]]:.2f} "
               f"Hz at {speed_g(v[k[-1]])}; Klingel at {reference_amplitude_mm:g} mm (λ = {lam_ref:.3f}): "
               f"{kl_ref[k[0]]:.2f} to {kl_ref[k[-1]]:.2f} Hz")
    else:
        msg = "no-hunting: the sweep has no speed with a dominant frequency"
    return FrequencyResult(v, f, amp_mm, lam, kl, float(reference_amplitude_mm), lam_ref, kl_ref, r0, b0,
                           status=status, message=msg)


# --- 2. bifurcation diagram: on and off the limit cycle ------------------------------------------------
@dataclass
class BifurcationResult:
    """Local maxima of bogie 2's lateral displacement versus speed, from two families of runs.

    Attributes
    ----------
    off, on : LimitCycleResult
        "Off the cycle": perturbed equilibrium (5 mm on every wheelset); "on the cycle": started
        from ``start_state`` on the large limit cycle.
    on_cycle_speed : float
        Speed of the run that gave ``start_state`` [m/s].
    start_state : ndarray (84,)
        State at the end of that run.
    threshold : float
        Difference of the wheelsets' oscillation amplitudes [m] above which two branches are
        different attractors.
    status, message : str
    """

    off: LimitCycleResult
    on: LimitCycleResult
    on_cycle_speed: float
    start_state: np.ndarray
    threshold: float = COEXISTENCE_THRESHOLD
    status: str = "ok"
    message: str = ""

    @property
    def speeds(self) -> np.ndarray:
        return self.off.speeds

    def amplitude_difference(self) -> np.ndarray:
        """|oscillation on − oscillation off| of the wheelsets (largest of the four) per speed [m];
        NaN where a run failed."""
        return np.abs(self.on.wheelset_oscillation() - self.off.wheelset_oscillation())

    def coexisting(self) -> np.ndarray:
        """Boolean per speed: the two branches end on different attractors."""
        d = self.amplitude_difference()
        return np.isfinite(d) & (d > self.threshold)

    def coexistence_range(self) -> tuple[float, float]:
        """(lowest, highest) speed of the sweep with coexisting attractors [m/s]; NaNs if none.

        The interval's ends are resolved to the spacing of ``speeds``; speeds inside it need not
        all show two attractors (see :meth:`coexisting`)."""
        c = self.coexisting()
        if not c.any():
            return (math.nan, math.nan)
        v = self.speeds[c]
        return (float(v.min()), float(v.max()))

    def maxima(self, branch: str) -> np.ndarray:
        """Local maxima (speed, k) of bogie 2 lateral over the last 5 s [m] of branch "on"/"off"."""
        return np.asarray({"on": self.on, "off": self.off}[branch].dataset["maxima"].values)

    def diagram(self):
        """The same data as a :class:`railhunt.dynamics.bifurcation.BifurcationDiagram`."""
        from railhunt.dynamics.bifurcation import BifurcationDiagram

        mx = np.stack([self.maxima("off"), self.maxima("on")], axis=1)
        st = np.stack([self.off.dataset["status"].values.astype(str),
                       self.on.dataset["status"].values.astype(str)], axis=1)
        return BifurcationDiagram(self.speeds, ["off the cycle", "on the cycle"], mx, parameter_name="speed",
                                  coordinate_name="bogie2 lateral", parameter_units="m/s", coordinate_units="m",
                                  run_status=st, status=self.status, message=self.message)

    def to_xarray(self):
        import xarray as xr

        ds = xr.concat([self.off.dataset, self.on.dataset], dim="branch", coords="minimal", compat="override",
                       join="outer")
        ds = ds.assign_coords(branch=("branch", ["off", "on"]))
        ds["coexisting"] = ("speed", self.coexisting().astype(np.int8),
                            {"units": "1", "long_name": "two attractors (1) or one (0)"})
        ds["amplitude_difference"] = ("speed", self.amplitude_difference(),
                                      {"units": "m", "long_name": "|on − off| wheelset oscillation amplitude"})
        ds["start_state"] = ("state", np.asarray(self.start_state),
                             {"long_name": f"start of the 'on' branch: end of a run at {self.on_cycle_speed:g} m/s"})
        lo, hi = self.coexistence_range()
        ds.attrs.update(status=self.status, message=self.message, on_cycle_speed_m_s=self.on_cycle_speed,
                        threshold_m=self.threshold, coexistence_lo_m_s=lo, coexistence_hi_m_s=hi,
                        title="bifurcation diagram: bogie 2 lateral maxima, on and off the limit cycle")
        return ds

    def plot(self, **kwargs):
        from railhunt.plots import studies as plots_studies

        return plots_studies.plot_bifurcation(self, **kwargs)


def bifurcation_diagram(speeds, params: WagonParameters | None = None, *, scheduler=None, out_dir=None,
                        on_cycle_speed: float = 30.0, duration: float = 25.0, perturb_y: float = 0.005,
                        method: str = "rk4_split", threshold: float = COEXISTENCE_THRESHOLD,
                        progress=None) -> BifurcationResult:
    """Bifurcation diagram of the wagon from runs started off and on the large limit cycle.

    Seed §4.3–4.4 and Conclusions: between 21 and 24 m/s two limit cycles coexist, reached
    depending on the initial conditions. Two branches of constant-speed runs are computed over
    ``speeds``:

    * "off the cycle": the settled wagon with every wheelset displaced by ``perturb_y``
      (:func:`~railhunt.studies.hunting.limit_cycles`);
    * "on the cycle": every run starts from the state at the end of one perturbed run of
      ``duration`` at ``on_cycle_speed`` (on the large limit cycle).

    The local maxima of bogie 2's lateral displacement over the last 5 s of each run are the
    diagram's points. A speed has coexisting attractors when the two branches' wheelset oscillation
    amplitudes (the largest of the four wheelsets, half peak-to-peak) differ by more than
    ``threshold``.

    Measured on the default wagon (25 s runs): with ``perturb_y`` = 5 mm both branches end on the
    same attractor at every speed from 10 to 57 m/s — a 5 mm kick already lands in the basin of the
    larger cycle. A smaller kick separates them: at 21 m/s 0.5 mm gives a wheelset amplitude of
    2.5 mm, 5 mm or the 30 m/s cycle give 3.3 mm (both stable over 100 s). Pass a small
    ``perturb_y`` (e.g. 0.5e-3) for the seed's "two limit cycles".

    Parameters
    ----------
    speeds : sequence of float
        Speeds [m/s].
    params : WagonParameters, optional
        Default: the embedded empty Y25 wagon.
    scheduler : None, "serial", str or distributed.Client
        As for :func:`~railhunt.studies.hunting.limit_cycles`; None starts one local cluster used
        by both branches.
    out_dir : path, optional
        Run files go to ``out_dir/off`` and ``out_dir/on`` (an interrupted study resumes).
    on_cycle_speed : float
        Speed of the run that puts the wagon on the large limit cycle [m/s].
    duration : float
        Simulated time per run [s] (seed: 25).
    perturb_y : float
        Initial lateral displacement of every wheelset, off-cycle branch and start run [m].
    method : str
        Integration method of :func:`~railhunt.studies.simulate.simulate`.
    threshold : float
        Amplitude difference that separates two attractors [m].
    progress : callable, optional
        ``progress(done, total)`` over both branches.

    Returns
    -------
    BifurcationResult
    """
    from pathlib import Path

    speeds = [float(v) for v in speeds]
    if not speeds:
        raise RailhuntInputError("bifurcation_diagram needs at least one speed [m/s]")
    params = params or load_parameters()
    model = model_from_json(_params_json(params))
    start_run = simulate(model=model, speed=float(on_cycle_speed), duration=duration, perturb_y=perturb_y,
                         method=method)
    if start_run.status != "ok":
        raise RailhuntInputError(f"the run at on_cycle_speed = {on_cycle_speed:g} m/s did not end on a limit "
                                 f"cycle: {start_run.message}")
    osc = start_run.oscillation_amplitudes()
    if max(osc[f"wheelset{i}"] for i in range(1, 5)) <= HUNTING_THRESHOLD:
        raise RailhuntInputError(f"no limit cycle at on_cycle_speed = {on_cycle_speed:g} m/s to start the "
                                 f"'on the cycle' branch from")
    start = start_run.states[-1].copy()
    n = len(speeds)

    def prog(offset):
        if progress is None:
            return None
        return lambda done, total: progress(offset + done, 2 * n)

    from railhunt.dynamics.sweep import local_cluster

    with contextlib.ExitStack() as stack:
        # one local cluster for both branches (None: start it here, not once per branch)
        sched = stack.enter_context(local_cluster()) if scheduler is None else scheduler
        sub = (lambda name: None) if out_dir is None else (lambda name: Path(out_dir) / name)
        off = limit_cycles(speeds, params, duration=duration, perturb_y=perturb_y, method=method,
                           out_dir=sub("off"), scheduler=sched, progress=prog(0))
        on = limit_cycles(speeds, params, duration=duration, perturb_y=perturb_y, method=method,
                          out_dir=sub("on"), scheduler=sched, progress=prog(n), start=start)
    res = BifurcationResult(off, on, float(on_cycle_speed), start, threshold=float(threshold))
    res.status = "ok" if off.status == "ok" and on.status == "ok" else "partial"
    lo, hi = res.coexistence_range()
    res.message = (f"{res.status}: two attractors at {speed_range(lo, hi)} "
                   f"({int(res.coexisting().sum())} of {n} speeds)" if math.isfinite(lo)
                   else f"{res.status}: one attractor at every speed ({n} speeds)")
    return res


# --- 3. impact stiffness K_clear (seed §4.4, Figs. 18–21) --------------------------------------------
def clearance_penetration(result, params: WagonParameters | None = None) -> np.ndarray:
    """How far the primary suspension goes beyond its clearance at every output time [m].

    Parameters
    ----------
    result : SimulationResult
        A run (its ``primary("displacement")``, frame relative to axle box [m]).
    params : WagonParameters, optional
        Default: ``result.params``.

    Returns
    -------
    ndarray (n,)
        max over the 24 elements of the distance beyond the play [m]; ≤ 0 where no stop is engaged.

    Notes
    -----
    Seed §2.2: lateral ±10 mm, longitudinal 4 mm (one-sided), vertical 55 mm in compression. Doubt:
    the longitudinal stop is one-sided towards the bogie centre (kernel); here |d| > 4 mm is
    counted, an upper bound of the engagement (not reached in our runs: |d_x| < 2.4 mm).
    """
    P = (params or result.params).primary
    d = result.primary("displacement")
    pen_x = np.abs(d[:, 0::3]) - P.longitudinal.clearance
    pen_y = np.abs(d[:, 1::3]) - P.lateral.clearance
    pen_z = -d[:, 2::3] - P.vertical.clearance
    return np.max(np.hstack([pen_x, pen_y, pen_z]), axis=1)


def rk4_step_limit(model: WagonModel, states, speed: float) -> tuple[float, float, float]:
    """Largest stable RK4 step over a set of states [s], from the Jacobian's spectral radius.

    Parameters
    ----------
    model : WagonModel
        The wagon (its K_clear is in ``model.p``).
    states : array_like (m, 84)
        States at which to linearise (e.g. on the limit cycle, stops engaged).
    speed : float
        Constant speed [m/s].

    Returns
    -------
    dt_full, rho_full, rho_mech : float
        2.785/max|λ| of the full right-hand side with the dry-friction states as rate equations (what
        fixed-step "rk4" integrates) [s]; that max|λ| [1/s]; and max|λ| of the mechanical block
        (friction states frozen, what "rk4_split" steps explicitly) [1/s].

    Notes
    -----
    Real-axis stability reach of RK4, 2.785 (Hairer & Wanner II, §IV.2;
    :func:`railhunt.solver.rk4_stable_step`). Jacobian by central differences
    (:func:`railhunt.dynamics.linear.jacobian`) with :func:`~railhunt.studies.hunting.state_scale`.
    A state right at a stop's edge (a kink of the force) gives a one-sided mixture; the states used
    are inside the stop's range. Doubt: the spectral radius of the block with frozen friction states
    is only an indicator for "rk4_split" (its friction update is implicit in the displacement).
    """
    from railhunt.dynamics.linear import jacobian
    from railhunt.solver import rk4_stable_step

    states = np.atleast_2d(np.asarray(states, dtype=float))
    model.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
    args = model.args([0.0], [float(speed)])
    scale = state_scale(model.formulation)
    mech = np.nonzero(L.state_kinds(model.formulation) != 2)[0]
    rho = rho_m = 0.0
    for x in states:
        jac = jacobian(K.vehicle_rhs, x, args, scale=scale)
        rho = max(rho, float(np.max(np.abs(np.linalg.eigvals(jac)))))
        rho_m = max(rho_m, float(np.max(np.abs(np.linalg.eigvals(jac[np.ix_(mech, mech)])))))
    return rk4_stable_step(rho), rho, rho_m


def _probe_states(pen, window, n_probe):
    """Indices of up to ``n_probe`` engaged samples inside ``window`` (evenly spread), always
    including the deepest one; the deepest sample alone when none is engaged."""
    idx = np.flatnonzero(window)
    deepest = int(idx[np.argmax(pen[idx])])
    eng = idx[pen[idx] > 0]
    if eng.size == 0:
        return np.array([deepest]), False
    pick = eng[np.unique(np.linspace(0, eng.size - 1, min(n_probe, eng.size)).round().astype(int))]
    return np.unique(np.append(pick, deepest)), True


def impact_stiffness_task(kclear, *, params_json: str, speed: float = 25.0, duration: float = 25.0,
                          stop_speed: float = 33.0, last: float = 5.0, n_probe: int = 24,
                          dt_safety: float = 0.5, critical: bool = True, ramp_rate: float = 0.02,
                          start_speed: float = 30.0, refine_tol: float = 0.1, refine_duration: float = 30.0,
                          critical_method: str = "rk4", probe_method: str = "rk4_split"):
    """One K_clear of :func:`impact_stiffness_study`, as an :class:`xarray.Dataset` (a sweep task).

    Steps: (1) a probe run at ``speed`` ("rk4_split"); if no clearance stop engages on its limit
    cycle, a second probe at ``stop_speed``; the RK4 step limit over the engaged states of the
    last ``last`` seconds (:func:`rk4_step_limit`), and over states spread across the cycle at
    ``speed``; (2) the limit cycle at ``speed`` with "rk4" at dt = min(seed's 5e-5 s,
    ``dt_safety`` × the smaller limit), a whole fraction of the 5 ms output interval; (3) the
    nonlinear critical speed (:func:`~railhunt.studies.hunting.nonlinear_critical_speed`) when
    ``critical``, at the step of (2) with "rk4" (the automatic step with "rk4_split").
    Parameters as in :func:`impact_stiffness_study`.
    """
    import xarray as xr

    from railhunt.vehicle.parameters import from_dict

    kclear = float(kclear)
    base = from_dict(json.loads(params_json), source="study parameters")
    p_k = base.replace(**{"primary.impact_stiffness": kclear})
    model = WagonModel(p_k)
    walls = {}
    out_int = 5e-3

    # (1) step limits
    w0 = time.perf_counter()
    probe = simulate(model=model, speed=float(speed), duration=duration, method=probe_method)
    if probe.status != "ok":
        raise RailhuntInputError(f"K_clear = {kclear:g} N/m: the probe run at {speed:g} m/s stopped: {probe.message}")
    win = probe.window(last)
    pen = clearance_penetration(probe)
    idx_c = np.flatnonzero(win)[np.linspace(0, int(win.sum()) - 1, n_probe).round().astype(int)]
    dt_cycle, rho_cycle, rho_m_cycle = rk4_step_limit(model, probe.states[idx_c], speed)
    idx, engaged_at_speed = _probe_states(pen, win, n_probe)
    eng_run, eng_speed, engaged = probe, float(speed), engaged_at_speed
    if not engaged_at_speed:
        probe2 = simulate(model=model, speed=float(stop_speed), duration=duration, method=probe_method)
        if probe2.status == "ok":
            pen2 = clearance_penetration(probe2)
            idx2, engaged2 = _probe_states(pen2, probe2.window(last), n_probe)
            if engaged2:
                eng_run, eng_speed, engaged, idx, pen = probe2, float(stop_speed), True, idx2, pen2
    dt_eng, rho_eng, rho_m_eng = rk4_step_limit(model, eng_run.states[idx], eng_speed)
    pen_max = float(np.max(pen[eng_run.window(last)]))
    eng_osc = eng_run.oscillation_amplitudes(last)
    walls["step_limit"] = time.perf_counter() - w0

    # (2) the limit cycle at `speed` with plain RK4 below the limit
    w0 = time.perf_counter()
    dt_target = min(SEED_DT, dt_safety * min(dt_cycle, dt_eng))
    dt = out_int / math.ceil(out_int / dt_target)
    run = simulate(model=model, speed=float(speed), duration=duration, method="rk4", dt=dt,
                   output_interval=out_int)
    walls["limit_cycle"] = time.perf_counter() - w0
    ok = run.status == "ok"
    amp = run.amplitudes(last) if ok else {b: math.nan for b in BODIES}
    osc = run.oscillation_amplitudes(last) if ok else {b: math.nan for b in BODIES}
    osc_probe = probe.oscillation_amplitudes(last)
    w = run.window(last)
    t_loop = run.t[w] - run.t[w][0]
    disp = run.primary("displacement")[w]
    force = run.primary("force")[w]
    lateral = np.column_stack([run.lateral(b)[w] for b in BODIES])
    pen_run = float(np.max(clearance_penetration(run)[w])) if ok else math.nan

    # (3) the nonlinear critical speed
    ncs_speed = ncs_unc = ncs_ramp = math.nan
    ncs_status, ncs_msg = "skipped", "skipped"
    if critical:
        w0 = time.perf_counter()
        ncs = nonlinear_critical_speed(model=model, start_speed=start_speed, rate=ramp_rate, refine_tol=refine_tol,
                                       refine_duration=refine_duration, method=critical_method,
                                       dt=dt if critical_method == "rk4" else None)
        walls["critical_speed"] = time.perf_counter() - w0
        ncs_speed, ncs_unc, ncs_ramp = ncs.speed, ncs.uncertainty, ncs.ramp_estimate
        ncs_status, ncs_msg = ncs.status, ncs.message
    from railhunt.studies.simulate import PRIMARY_LABELS

    n_loop = t_loop.size
    ds = xr.Dataset(
        {"step_limit_rk4": ((), float(min(dt_cycle, dt_eng)),
                            {"units": "s", "long_name": "largest stable RK4 step: cycle and engaged stops"}),
         "step_limit_engaged": ((), dt_eng, {"units": "s", "long_name": "RK4 step limit at engaged-stop states"}),
         "step_limit_cycle": ((), dt_cycle, {"units": "s", "long_name": f"RK4 step limit over the cycle at {speed:g} m/s"}),
         "rho_engaged": ((), rho_eng, {"units": "1/s", "long_name": "max |λ| at engaged-stop states"}),
         "rho_mechanics_engaged": ((), rho_m_eng, {"units": "1/s", "long_name": "max |λ| of the mechanical block, engaged"}),
         "rho_cycle": ((), rho_cycle, {"units": "1/s", "long_name": "max |λ| over the cycle"}),
         "rho_mechanics_cycle": ((), rho_m_cycle, {"units": "1/s", "long_name": "max |λ| of the mechanical block, cycle"}),
         "engaged_speed": ((), eng_speed, {"units": "m/s", "long_name": "speed of the engaged-stop states"}),
         "engaged": ((), int(engaged), {"units": "1", "long_name": "a stop engaged on the probed cycle (1)"}),
         "engaged_at_speed": ((), int(engaged_at_speed), {"units": "1", "long_name": f"a stop engaged at {speed:g} m/s"}),
         "penetration": ((), pen_max, {"units": "m", "long_name": "deepest stop penetration, probed cycle"}),
         "penetration_at_speed": ((), pen_run, {"units": "m", "long_name": f"deepest stop penetration (≤0: none) at {speed:g} m/s"}),
         "dt": ((), dt, {"units": "s", "long_name": "RK4 step of the limit-cycle run"}),
         "amplitude": ("body", [amp[b] for b in BODIES], {"units": "m", "long_name": f"max |y|, last {last:g} s, rk4"}),
         "oscillation": ("body", [osc[b] for b in BODIES], {"units": "m", "long_name": "half peak-to-peak, rk4"}),
         "oscillation_probe": ("body", [osc_probe[b] for b in BODIES],
                               {"units": "m", "long_name": f"half peak-to-peak, {probe_method} probe at {speed:g} m/s"}),
         "oscillation_engaged": ("body", [eng_osc[b] for b in BODIES],
                                 {"units": "m", "long_name": "half peak-to-peak on the engaged-stop cycle"}),
         "loop_time": ("loop_t", t_loop, {"units": "s", "long_name": f"time in the last {last:g} s"}),
         "primary_displacement": (("loop_t", "primary_element"), disp.reshape(n_loop, 24),
                                  {"units": "m", "long_name": "primary suspension displacement (frame − box)"}),
         "primary_force": (("loop_t", "primary_element"), force.reshape(n_loop, 24),
                           {"units": "N", "long_name": "primary suspension force"}),
         "lateral": (("loop_t", "body"), lateral, {"units": "m", "long_name": "lateral displacement, rk4 run"}),
         "critical_speed": ((), float(ncs_speed), {"units": "m/s", "long_name": "nonlinear critical speed"}),
         "critical_speed_uncertainty": ((), float(ncs_unc), {"units": "m/s"}),
         "critical_speed_ramp": ((), float(ncs_ramp), {"units": "m/s", "long_name": "ramp estimate"}),
         "status": ((), run.status), "message": ((), run.message),
         "critical_status": ((), ncs_status), "critical_message": ((), ncs_msg)},
        coords={"body": list(BODIES), "primary_element": list(PRIMARY_LABELS)},
        attrs={"kclear_N_m": kclear, "wall_s": json.dumps(walls), "speed_m_s": float(speed)})
    for k, v in walls.items():
        ds[f"wall_{k}"] = ((), float(v), {"units": "s"})
    return ds


@dataclass
class ImpactStiffnessResult:
    """Effect of the clearance-stop stiffness K_clear (seed §4.4, Figs. 18–21).

    Attributes
    ----------
    dataset : xarray.Dataset
        Per ``kclear`` [N/m]: ``step_limit_rk4`` [s] (and its parts ``step_limit_engaged``,
        ``step_limit_cycle``, spectral radii ``rho_*`` [1/s]), ``engaged_speed`` [m/s],
        ``penetration`` [m], ``dt`` [s], ``amplitude``/``oscillation`` (body) [m] at ``speed``,
        ``primary_displacement``/``primary_force`` (loop_t, primary_element) [m], [N] over the last
        5 s, ``lateral`` (loop_t, body) [m], ``critical_speed`` [m/s] with ``critical_speed_uncertainty``, wall times ``wall_*`` [s].
    speed : float
        Speed of the limit cycles [m/s].
    status, message : str
    """

    dataset: object
    speed: float
    status: str = "ok"
    message: str = ""
    wall_s: float = 0.0

    @property
    def kclears(self) -> np.ndarray:
        return self.dataset["kclear"].values

    def step_limits(self) -> np.ndarray:
        """Largest stable RK4 step per K_clear [s]."""
        return self.dataset["step_limit_rk4"].values

    def critical_speeds(self) -> np.ndarray:
        """Nonlinear critical speed per K_clear [m/s]."""
        return self.dataset["critical_speed"].values

    def amplitudes(self, body: str) -> np.ndarray:
        """max |y| over the last 5 s at ``speed`` per K_clear [m]."""
        return self.dataset["amplitude"].sel(body=body).values

    def to_xarray(self):
        ds = self.dataset.copy()
        ds.attrs.update(status=self.status, message=self.message, speed_m_s=self.speed,
                        title="impact stiffness study (seed §4.4, Figs. 18–21)")
        return ds

    def plot(self, kind: str = "loops", **kwargs):
        """``kind`` = "loops" (Figs. 18, 20), "lateral" amplitudes (Fig. 19), "critical" (Fig. 21),
        "step" (step limits)."""
        from railhunt.plots import studies as plots_studies

        return plots_studies.plot_impact_stiffness(self, kind=kind, **kwargs)


def impact_stiffness_study(kclears=(1e7, 5e7, 1e8, 1e9), params: WagonParameters | None = None, *,
                           speed: float = 25.0, duration: float = 25.0, ramp_rate: float = 0.02,
                           stop_speed: float = 33.0, critical: bool = True, start_speed: float = 30.0,
                           refine_tol: float = 0.1, refine_duration: float = 30.0,
                           critical_method: str = "rk4", n_probe: int = 24, dt_safety: float = 0.5,
                           scheduler=None, out_dir=None, progress=None) -> ImpactStiffnessResult:
    """Time step, limit cycle and nonlinear critical speed for several impact stiffnesses.

    Seed §4.4: K_clear = 1e7 (the default), 5e7, 1e8 and 1e9 N/m; at 25 m/s the stiffer stops
    deflect less after impact (Fig. 18) and change the first bogie's oscillation (Fig. 19, 20); the
    nonlinear critical speed hardly changes (Fig. 21); the time step must fall below 1e-5 s.

    Per K_clear (one task each, distributed like a sweep):

    (a) the largest stable RK4 step, 2.785/max|λ| of the Jacobian (:func:`rk4_step_limit`) over
        states ON the limit cycle with a clearance stop engaged (up to ``n_probe`` of them, last
        5 s). When no stop engages at ``speed`` (our wagon at 25 m/s: the primary lateral deflection
        stays below the 10 mm play), the states come from the limit cycle at ``stop_speed``
        (default 33 m/s, where the deflection exceeds the play). The limit over the cycle at
        ``speed`` is computed as well; ``step_limit_rk4`` is the smaller one.
    (b) the limit cycle at ``speed`` with "rk4" at dt = min(5e-5 s, ``dt_safety`` × limit):
        amplitudes per body and the primary-suspension force–displacement loops (Figs. 18–20).
    (c) the nonlinear critical speed by the ramp of seed §4.1 at ``ramp_rate`` [m/s²] from
        ``start_speed`` and bisection to ``refine_tol`` (when ``critical``), integrated with
        ``critical_method`` at the step of (b) ("rk4", the default), or at the split scheme's
        automatic step ("rk4_split", ~8e-4 s, faster). Why not the split step by default: it is
        stable with engaged stops (below the limit of the mechanical block, see
        ``rho_mechanics_engaged``), but it does not resolve the impacts. On the 28–30 m/s flange
        cycle the wheels lift and land; at K_clear 1e8 and 1e9 N/m ramps of 60 s with either
        scheme derailed at some steps from 1.25e-4 s up (a wheel landing at 0.9–3 MN, then
        flying off the rail), none at 1e-4 s and below, and none at 1e7 and 5e7 N/m
        (docs/seed-comparison.md §4).

    Parameters
    ----------
    kclears : sequence of float
        Impact stiffnesses [N/m].
    params : WagonParameters, optional
        Default: the embedded empty Y25 wagon.
    speed, stop_speed, start_speed : float
        [m/s], as above.
    duration : float
        Simulated time of the constant-speed runs [s].
    ramp_rate : float
        Deceleration of the ramp [m/s²] (seed: 0.02).
    critical : bool
        Compute the nonlinear critical speed (the expensive part).
    refine_tol, refine_duration : float
        Bisection tolerance [m/s] and survival-run length [s] of the critical speed.
    n_probe : int
        Number of states at which the Jacobian is evaluated.
    dt_safety : float
        Fraction of the step limit used at most [-].
    scheduler, out_dir, progress
        As for :func:`railhunt.dynamics.sweep.run_sweep` (``out_dir``: per-K_clear files, resumable).

    Returns
    -------
    ImpactStiffnessResult
    """
    from railhunt.dynamics.sweep import run_sweep

    kclears = positive_values("kclears", kclears, "N/m")
    kw = dict(params_json=_params_json(params), speed=float(speed), duration=float(duration),
              stop_speed=float(stop_speed), n_probe=int(n_probe), dt_safety=float(dt_safety),
              critical=bool(critical), ramp_rate=float(ramp_rate), start_speed=float(start_speed),
              refine_tol=float(refine_tol), refine_duration=float(refine_duration),
              critical_method=critical_method)
    w0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="railhunt-kclear-") as tmp:
        sw = run_sweep(impact_stiffness_task, kclears, out_dir=out_dir or tmp, scheduler=scheduler,
                       progress=progress, dim="kclear", **kw)
        ds = sw.dataset.load()
    wall = time.perf_counter() - w0
    ds["kclear"].attrs.update(units="N/m", long_name="impact stiffness K_clear")
    status = "ok" if not sw.failed else ("failed" if len(sw.failed) == len(kclears) else "partial")
    res = ImpactStiffnessResult(ds, float(speed), status=status, wall_s=wall)
    if status == "failed":
        res.message = "failed: " + "; ".join(f"{k:g}: {m}" for k, m in sw.failed.items())
        return res
    dts = res.step_limits()
    vc = res.critical_speeds()
    parts = [f"{status}: RK4 step limit {dts.max():.3g} s (K_clear {res.kclears[np.argmax(dts)]:g}) to "
             f"{dts.min():.3g} s (K_clear {res.kclears[np.argmin(dts)]:g})"]
    if np.any(np.isfinite(vc)):
        parts.append(f"nonlinear critical speed {np.nanmin(vc):.2f} to {np.nanmax(vc):.2f} m/s")
    # a K_clear whose critical speed is missing is named, so that the range above is not read as
    # covering every stiffness
    crit_status = ds["critical_status"].values
    for k, v, st, msg in zip(res.kclears, vc, crit_status, ds["critical_message"].values):
        if str(st) not in ("ok", "skipped"):
            parts.append(f"K_clear {k:g} N/m: " + ("no critical speed, " if not np.isfinite(v) else "") + str(msg))
    if not np.any(ds["engaged_at_speed"].values):
        # the wheelsets centre themselves when the wagon does not hunt (dry friction may hold the
        # bogie frames off-centre, so their max |y| is no sign of hunting)
        ws = [b for b in ds["body"].values.tolist() if str(b).startswith("wheelset")]
        amp = float(np.nanmax(ds["amplitude"].sel(body=ws).values)) if ws else math.nan
        why = ("the wagon does not hunt there" if not amp > 5e-4 else
               "its primary lateral deflection stays inside the 10 mm play")
        parts.append(f"no clearance stop engages at {speed:g} m/s ({why}); the step limits are taken on the "
                     f"{stop_speed:g} m/s cycle, where the stops engage")
    res.message = "; ".join(parts)
    return res
