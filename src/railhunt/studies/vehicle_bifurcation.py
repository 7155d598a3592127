"""A bifurcation diagram of any vehicle by simulation (seed §4.1, Fig. 15): at every speed the local
maxima of one body's lateral displacement, from two families of runs, one started off the cycle
(every wheelset 5 mm to the left of the static equilibrium) and one started on the large cycle
(from the state a run settled in at a speed above the linear critical speed). Where the two end on
different motions, two attractors coexist.

The body is the vehicle's frequency body (:mod:`railhunt.studies.outputs`: the rearmost bogie
frame, the Y25's bogie 2; without frames the rearmost wheelset). Both families run as ensembles
(:func:`railhunt.studies.vehicle_hunting.run_many`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railhunt.text import speed_g

#: Difference of the largest wheelset oscillation of the two families [m] above which they end on
#: different attractors. Half the hunting threshold: on the Y25, runs of 25 s near a bifurcation
#: still differ by up to ~0.35 mm from transients (measured at 20.75 m/s: 2.53 mm after 25 s,
#: 2.24 mm after 50 s), while its distinct cycles differ by ~0.8 mm (21 m/s: 2.5 and 3.3 mm, stable
#: over 100 s).
COEXISTENCE_THRESHOLD = 5e-4
#: Local maxima kept per run.
MAX_PEAKS = 40
#: Window of the maxima and oscillations at the end of every run [s].
WINDOW = 5.0


@dataclass
class VehicleBifurcation:
    """Local maxima [m] of ``body``'s lateral displacement per speed, off and on the cycle."""

    vehicle: str
    body: str
    speeds: np.ndarray
    off_maxima: np.ndarray           # (n, MAX_PEAKS), NaN-padded
    on_maxima: np.ndarray
    off_oscillation: np.ndarray      # largest wheelset half peak-to-peak [m] (NaN: the run stopped)
    on_oscillation: np.ndarray
    on_cycle_speed: float
    threshold: float = COEXISTENCE_THRESHOLD
    status: str = "ok"
    message: str = ""

    def maxima(self, branch: str) -> np.ndarray:
        return self.off_maxima if branch == "off" else self.on_maxima

    def coexisting(self) -> np.ndarray:
        return np.abs(self.on_oscillation - self.off_oscillation) > self.threshold

    def coexistence_range(self) -> tuple[float, float]:
        """Lowest and highest speed at which the two families end apart [m/s] (NaN: nowhere)."""
        v = self.speeds[self.coexisting()]
        return (float(v.min()), float(v.max())) if v.size else (math.nan, math.nan)

    def to_xarray(self):
        import xarray as xr

        return xr.Dataset({"off_maxima": (("speed", "peak"), self.off_maxima, {"units": "m"}),
                           "on_maxima": (("speed", "peak"), self.on_maxima, {"units": "m"}),
                           "off_oscillation": ("speed", self.off_oscillation, {"units": "m"}),
                           "on_oscillation": ("speed", self.on_oscillation, {"units": "m"})},
                          coords={"speed": ("speed", self.speeds, {"units": "m/s"})},
                          attrs={"vehicle": self.vehicle, "body": self.body, "on_cycle_speed_m_s": self.on_cycle_speed,
                                 "status": self.status, "message": self.message})

    def plot(self):
        from railhunt.plots.report_studies import plot_vehicle_bifurcation

        return plot_vehicle_bifurcation(self)


def last_maxima(t, y, window: float = WINDOW, n: int = MAX_PEAKS) -> np.ndarray:
    """The last ``n`` local maxima of y over the last ``window`` seconds
    (:func:`railhunt.dynamics.bifurcation.local_maxima`, refined by a parabola), NaN-padded to ``n``."""
    from railhunt.dynamics.bifurcation import local_maxima

    out = np.full(n, np.nan)
    _, peaks = local_maxima(t, y, t_min=float(t[-1]) - window)
    peaks = np.asarray(peaks)[-n:]
    out[:peaks.size] = peaks
    return out


def bifurcation_diagram(model, speeds, *, on_cycle_speed: float, duration: float = 20.0, dt: float | None = None,
                        progress=None) -> VehicleBifurcation:
    """Runs of ``duration`` [s] at each speed [m/s], off the cycle (5 mm) and on it (from the state a
    perturbed run of ``duration`` settled in at ``on_cycle_speed``); ``dt`` [s] fixes the step."""
    from railhunt.studies import vehicle_hunting as H
    from railhunt.studies.outputs import from_model

    speeds = np.asarray([float(v) for v in speeds])
    body = from_model(model).frequency_body
    i_body = model.index(f"{body}_y")
    i_ws = [model.index(f"{w.name}_y") for w in model.description.wheelsets]
    pert = {f"{w.name}_y": 5e-3 for w in model.description.wheelsets}
    start = H.run(model, float(on_cycle_speed), duration, perturbation=pert, dt=dt)
    say = (lambda v, r: progress(v, r)) if progress else None

    def family(runs):
        peaks, osc = [], []
        for r in runs:
            ok = r.status == "ok"
            peaks.append(last_maxima(r.t, r.states[:, i_body]) if ok else np.full(MAX_PEAKS, np.nan))
            w = r.t >= r.t[-1] - WINDOW
            osc.append(float(np.max(0.5 * np.ptp(r.states[w][:, i_ws], axis=0))) if ok else math.nan)
        return np.array(peaks), np.array(osc)

    off_p, off_o = family(H.run_many(model, speeds, duration, perturbation=pert, dt=dt, progress=say))
    if start.status == "ok":
        on_p, on_o = family(H.run_many(model, speeds, duration, x0s=[start.states[-1]] * speeds.size, dt=dt,
                                       progress=say))
    else:
        on_p, on_o = np.full_like(off_p, np.nan), np.full_like(off_o, np.nan)
    res = VehicleBifurcation(model.name, body, speeds, off_p, on_p, off_o, on_o, float(on_cycle_speed))
    lo, hi = res.coexistence_range()
    if start.status != "ok":
        res.status = "partial"
        res.message = f"partial: the run at {speed_g(on_cycle_speed)} that starts the cycle family {start.status}"
    else:
        res.message = (f"ok: {speeds.size} speeds, off the cycle and on it (from {speed_g(on_cycle_speed)}); "
                       + (f"two attractors from {speed_g(lo)} to {speed_g(hi)}" if math.isfinite(lo)
                          else "the two families end on the same motion at every speed"))
    return res
