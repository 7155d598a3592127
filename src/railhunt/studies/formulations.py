"""The two wheel–rail contact formulations side by side on a hunting cycle below flange contact.

Issue 7 asks that the rigid formulation (the seed's §3: lift and roll follow the lateral
displacement, normal forces are constraint forces, on the table of the wheelset loaded by its
static load) and the elastic one (free lift and roll, Hertz points, docs/equations.md §W7) agree,
below flange contact, on the hunting frequency and amplitude. :func:`compare_formulations` runs
both from the same perturbation at the same speed and reports, per formulation, the wheelsets'
and bogies' oscillation, the hunting frequency, the largest wheelset displacement (to show the
cycle stays below flange contact, :func:`flange_contact_onset`) and their relative differences.

Where the default wagon has such cycles (docs/seed-comparison.md §1): a small cycle just above
each formulation's linear critical speed (0.2 mm; rigid from 37 m/s, elastic from 40 m/s) and, in
a narrow speed window below the flange cycle's onset, a cycle of 2.5–4.4 mm (rigid 25.3–26.5 m/s,
elastic 26.3–27 m/s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railhunt.errors import RailhuntInputError
from railhunt.studies.hunting_threshold import HUNTING_THRESHOLD
from railhunt.run_status import reached_end
from railhunt.studies.simulate import simulate_vehicle
from railhunt.text import speed_g
from railhunt.vehicle import kernel as K
from railhunt.vehicle.layout import BODIES
from railhunt.vehicle.parameters import WagonParameters, load_parameters
from railhunt.vehicle.wagon import WagonModel

__all__ = ["FORMULATIONS", "FLANGE_ANGLE", "flange_contact_onset", "hunting_frequency", "FormulationComparison",
           "compare_formulations", "quasi_static_contact"]

FORMULATIONS = ("rigid", "elastic")
#: Contact angle from which a point counts as a flange point [rad]: the tread's points of the
#: S1002/UIC60 1:40 table have at most 0.13 rad, the flange root's 0.27 rad and more.
FLANGE_ANGLE = 0.2
WHEELSETS = tuple(b for b in BODIES if b.startswith("wheelset"))
BOGIES = ("bogie1", "bogie2")


def flange_contact_onset(model: WagonModel) -> float:
    """The smallest wheelset displacement |y| at which a flange point can carry load [m].

    A point of the model's table (its point slots, docs/equations.md §W7) with a contact angle of
    at least :data:`FLANGE_ANGLE` whose gap at the rigid pose is within its own Hertz approach at
    the static wheel load, δ0 = (N0/C)^(2/3) (Johnson, Contact Mechanics §4.2): below this
    displacement no flange-root or flange point touches the rail in either formulation (the rigid
    formulation's loaded table starts its flange-root jump there too). Both wheels are searched
    (each towards its own flange).

    Parameters
    ----------
    model : WagonModel
        The Y25 wagon (its first contact table; all its wheelsets share it).

    Returns
    -------
    float
        |y| [m] (inf when no flange point reaches the rail inside the table).
    """
    from railhunt.vehicle import wheel_contact as W

    rw = model.assembly.rw[0]
    tab = model.tab
    y = rw[K.RW_Y0] + model.table_step(0) * np.arange(tab.shape[0])
    n0 = rw[K.RW_N0]
    onset = math.inf
    for side, toward in ((0, 1.0), (1, -1.0)):      # the left wheel flanges at y > 0, the right at y < 0
        for slot in range(2):
            c = W.T_ELASTIC + (2 * side + slot) * W.T_PER_POINT
            gap, ang, hertz = tab[:, c + W.T_E_GAP], tab[:, c + W.T_E_ANGLE], tab[:, c + W.T_E_HERTZ]
            delta0 = (n0 / np.maximum(hertz, 1e-300)) ** (2.0 / 3.0)
            hit = (toward * y > 0) & (ang >= FLANGE_ANGLE) & (gap <= delta0)
            if hit.any():
                onset = min(onset, float(np.min(np.abs(y[hit]))))
    return onset


@dataclass
class FormulationComparison:
    """Both contact formulations at one speed from one perturbation.

    Attributes
    ----------
    dataset : xarray.Dataset
        Along ``formulation`` ("rigid", "elastic"): ``wheelset_oscillation`` and
        ``bogie_oscillation`` [m] (largest half peak-to-peak lateral motion over the last ``last``
        seconds), ``max_abs_wheelset_y`` [m] over that window, ``frequency_hz`` (of bogie 2's lateral
        motion, :func:`hunting_frequency`; NaN when stationary), ``hunts`` (1/0), ``status``, ``message``;
        ``lateral`` (formulation, time, body) [m] over the window; attributes ``speed_m_s``,
        ``flange_contact_onset_m``.
    speed : float
        [m/s]
    status, message : str
        "ok" when both runs went through; "stopped" when one stopped (e.g. the rigid formulation
        unloading a wheel at the flange); "warning" when a run's automatic step's accuracy is not
        shown (its message says why).
    """

    dataset: object
    speed: float
    status: str = "ok"
    message: str = ""

    def value(self, name: str, formulation: str) -> float:
        return float(self.dataset[name].sel(formulation=formulation).values)

    @property
    def below_flange(self) -> bool:
        """Both formulations hunt and their wheelsets stay below flange contact."""
        ds = self.dataset
        return bool(np.all(ds["hunts"].values == 1)
                    and np.all(ds["max_abs_wheelset_y"].values < ds.attrs["flange_contact_onset_m"]))

    def relative_difference(self, name: str) -> float:
        """|elastic − rigid| / rigid of a per-formulation quantity [-]."""
        a, b = self.value(name, "rigid"), self.value(name, "elastic")
        return abs(b - a) / abs(a) if a else math.inf

    def to_xarray(self):
        ds = self.dataset.copy()
        ds.attrs.update(status=self.status, message=self.message)
        return ds

    def plot(self, **kwargs):
        """Lateral motion of wheelset 1 and bogie 2 in both formulations (:mod:`railhunt.plots.studies`)."""
        from railhunt.plots import studies as plots_studies

        return plots_studies.plot_formulation_comparison(self, **kwargs)


def _oscillation(r, bodies, window):
    return max(float(0.5 * np.ptp(r.lateral(b)[window])) for b in bodies)


def hunting_frequency(t, y) -> float:
    """Mean frequency of an oscillation from its upward crossings of its mean [Hz].

    (number of crossings − 1) / (time from the first to the last), the crossings interpolated
    linearly (:func:`railhunt.dynamics.chaos.poincare_section`): for a periodic motion this is
    exact up to the interpolation error, where a spectral peak over a few seconds is resolved
    only to a fraction of its bin (0.2 Hz for 5 s). NaN with fewer than three crossings.
    """
    from railhunt.dynamics.chaos import poincare_section

    y = np.asarray(y, dtype=float)
    sec = poincare_section(np.asarray(t, dtype=float), y - np.mean(y), coordinate=0, value=0.0, direction=1)
    if sec.times.size < 3:
        return math.nan
    return float((sec.times.size - 1) / (sec.times[-1] - sec.times[0]))


def compare_formulations(speed: float, params: WagonParameters | None = None, *, perturb_y: float = 0.005,
                         duration: float = 40.0, last: float = 10.0, method: str = "auto", dt=None,
                         starts: dict | None = None, models: dict | None = None) -> FormulationComparison:
    """Run both contact formulations at one constant speed and compare their hunting.

    Parameters
    ----------
    speed : float
        Vehicle speed [m/s].
    params : WagonParameters, optional
        Default: the embedded empty Y25 wagon; ``contact.formulation`` is set per run.
    perturb_y : float
        Initial lateral displacement of every wheelset from each formulation's own settled state [m].
    duration : float
        Simulated time of each run [s].
    last : float
        Window at the end over which the oscillation and frequency are measured [s].
    method, dt
        Scheme and step of :func:`railhunt.studies.simulate.simulate_vehicle` (default the
        automatic step, sized and checked by step doubling).
    starts : dict, optional
        formulation → initial state (overrides ``perturb_y`` for that formulation).
    models : dict, optional
        formulation → prepared :class:`WagonModel` (saves rebuilding the tables).

    Returns
    -------
    FormulationComparison
    """
    import xarray as xr

    speed = float(speed)
    if not (math.isfinite(speed) and speed > 0):
        raise RailhuntInputError(f"speed must be finite and > 0 [m/s], got {speed!r}")
    if not (0 < last < duration):
        raise RailhuntInputError(f"the window must be inside the run: 0 < last < duration [s], got {last!r}")
    base = params or load_parameters()
    models = dict(models or {})
    starts = dict(starts or {})
    rows, series, onset, dts = [], [], math.inf, []
    t_ref = None
    for form in FORMULATIONS:
        model = models.get(form) or WagonModel(base.replace(**{"contact.formulation": form}))
        if model.formulation != form:
            raise RailhuntInputError(f"the model given for {form!r} has the {model.formulation!r} formulation")
        onset = min(onset, flange_contact_onset(model))
        r = simulate_vehicle(model, speed, duration, perturb_y=perturb_y, method=method, dt=dt, x0=starts.get(form))
        ok = r.success
        dts.append(math.nan if r.dt is None else r.dt)
        w = r.window(last)
        if ok:
            ws, bg = _oscillation(r, WHEELSETS, w), _oscillation(r, BOGIES, w)
            ymax = max(float(np.max(np.abs(r.lateral(b)[w]))) for b in WHEELSETS)
            hunts = ws > HUNTING_THRESHOLD
            f = hunting_frequency(r.t[w], r.lateral("bogie2")[w]) if hunts else None
        else:
            ws = bg = ymax = math.nan
            hunts, f = False, None
        rows.append((form, ws, bg, ymax, math.nan if f is None else f, int(hunts), r.status, r.message))
        t_w = r.t[w] - r.t[w][0] if ok else None
        if t_ref is None and t_w is not None:
            t_ref = t_w
        series.append(np.column_stack([r.lateral(b)[w] for b in BODIES]) if ok else None)
    n_t = t_ref.size if t_ref is not None else 0
    lat = np.full((len(FORMULATIONS), n_t, len(BODIES)), np.nan)
    for k, s in enumerate(series):
        if s is not None and n_t:
            m = min(n_t, s.shape[0])
            lat[k, :m] = s[:m]
    col = list(zip(*rows))
    ds = xr.Dataset(
        {"wheelset_oscillation": ("formulation", np.array(col[1]), {"units": "m", "long_name": "largest wheelset half peak-to-peak lateral motion"}),
         "bogie_oscillation": ("formulation", np.array(col[2]), {"units": "m", "long_name": "largest bogie half peak-to-peak lateral motion"}),
         "max_abs_wheelset_y": ("formulation", np.array(col[3]), {"units": "m", "long_name": "largest wheelset |y| in the window"}),
         "frequency_hz": ("formulation", np.array(col[4]), {"units": "Hz", "long_name": "hunting frequency of bogie 2 (mean-crossing period)"}),
         "hunts": ("formulation", np.array(col[5], dtype=np.int32), {"units": "1"}),
         "dt": ("formulation", np.array(dts), {"units": "s", "long_name": "integration step (NaN: adaptive)"}),
         "status": ("formulation", list(col[6])), "message": ("formulation", list(col[7])),
         "lateral": (("formulation", "time", "body"), lat, {"units": "m", "long_name": "lateral displacement"})},
        coords={"formulation": list(FORMULATIONS), "body": list(BODIES),
                "time": ("time", t_ref if t_ref is not None else np.empty(0), {"units": "s", "long_name": f"time in the last {last:g} s"})},
        attrs={"speed_m_s": speed, "perturb_y_m": float(perturb_y), "duration_s": float(duration),
               "window_s": float(last), "method": method, "flange_contact_onset_m": float(onset)})
    res = FormulationComparison(ds, speed)
    parts = []
    for form, ws, bg, ymax, f, hunts, st, msg in rows:
        if not reached_end(st):
            parts.append(f"{form} stopped: {msg}")
            continue
        if st == "warning":
            parts.append(f"{form} {msg}")
        parts.append(f"{form} {'hunts' if hunts else 'stationary'}: wheelsets {1e3 * ws:.3g} mm, bogies {1e3 * bg:.3g} mm"
                     + (f", {f:.3g} Hz" if hunts else "") + f", max |y| {1e3 * ymax:.3g} mm")
    stopped = any(not reached_end(st) for *_, st, _ in rows)
    below = not stopped and res.below_flange
    tail = (f"; differences: frequency {100 * res.relative_difference('frequency_hz'):.1f} %, wheelset amplitude "
            f"{100 * res.relative_difference('wheelset_oscillation'):.0f} %, bogie amplitude "
            f"{100 * res.relative_difference('bogie_oscillation'):.0f} %" if below else "")
    res.status = "stopped" if stopped else "warning" if any(st == "warning" for *_, st, _ in rows) else "ok"
    res.message = (f"{res.status} at {speed_g(speed)}: " + "; ".join(parts)
                   + f" (flange contact from {1e3 * onset:.2f} mm" + (", both below it" if below else "") + ")" + tail)
    return res


def quasi_static_contact(model: WagonModel, ys, speed: float = 42.0):
    """Contact yaw moment and lateral force on wheelsets displaced by y, from the kernel itself.

    Every wheelset of the settled wagon is moved laterally by y (bogies and carbody centred, no
    velocities); each wheelset's spin rate (and, elastic, its vertical position and roll) is then
    solved so that their accelerations vanish: the wheelset rolls at its displaced position as
    it would in a slow (quasi-static) passage of a hunting cycle. At that state the kernel's
    right-hand side gives, for wheelset 1, the yaw moment I_z ψ̈ (the suspension exerts none on a
    wheelset displaced without yaw: only the contact does; zero with creep off) — the longitudinal
    creep forces of the rolling-radius difference, i.e. the effective conicity the formulation
    sees — and its auxiliary outputs the lateral contact force (normal and creep forces; with
    creep off the gravitational stiffness).

    Parameters
    ----------
    model : WagonModel
        Either formulation.
    ys : array_like
        Lateral displacements [m].
    speed : float
        [m/s].

    Returns
    -------
    xarray.Dataset
        ``yaw_moment`` (y) [N m] and ``lateral_force`` (y) [N] of wheelset 1's contact (track
        frame), ``residual`` (y) [1/s²] the largest acceleration left in the solved coordinates;
        attributes ``formulation``, ``speed_m_s``.
    """
    import xarray as xr
    from scipy.optimize import least_squares

    ys = np.atleast_1d(np.asarray(ys, dtype=float))
    a = model.assembly
    x0 = model.static_equilibrium(speed)
    free, acc = [], []
    for i in range(model.n_wheelsets):
        iw = a.iw[i]
        free.append(int(iw[K.IW_SPIN]))
        acc.append(int(iw[K.IW_SPIN]))
        if model.formulation == "elastic":
            free += [int(iw[K.IW_Z]), int(iw[K.IW_ROLL])]
            acc += [int(iw[K.IW_ZD]), int(iw[K.IW_ROLLD])]
    iw, rw = a.iw[0], a.rw[0]
    lat = [model.aux_index(f"wheelset1_{side}_lateral_force") for side in ("left", "right")]
    out = np.zeros((ys.size, 3))
    for k, y in enumerate(ys):
        x = model.place_wheelsets(x0, y)

        def residual(v):
            xx = x.copy()
            xx[free] = v
            return model.rhs(0.0, xx, speed)[acc]

        sol = least_squares(residual, x[free], x_scale=1e-3, xtol=1e-15, ftol=1e-15, gtol=1e-15)
        x[free] = sol.x
        d = model.rhs(0.0, x, speed)
        out[k] = (d[iw[K.IW_YAWD]] * rw[K.RW_IZ], model.aux[lat[0]] + model.aux[lat[1]], np.max(np.abs(sol.fun)))
    return xr.Dataset(
        {"yaw_moment": ("y", out[:, 0], {"units": "N m", "long_name": "contact yaw moment on wheelset 1"}),
         "lateral_force": ("y", out[:, 1], {"units": "N", "long_name": "lateral contact force on wheelset 1"}),
         "residual": ("y", out[:, 2], {"units": "1/s2", "long_name": "largest acceleration left in the solved coordinates"})},
        coords={"y": ("y", ys, {"units": "m", "long_name": "lateral displacement of every wheelset"})},
        attrs={"formulation": model.formulation, "speed_m_s": float(speed)})
