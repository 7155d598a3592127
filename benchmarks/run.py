"""Real-time factor of the Y25 wagon: 20 s at 25 m/s on one core (issue 3), through the run every
vehicle gets (:func:`railhunt.studies.simulate.simulate_vehicle`, in chunks, as ``railhunt simulate``).

Run: ``make bench`` (or ``.venv/bin/python benchmarks/run.py``). Each method runs once to compile
(and fill the numba cache), then is timed over ``--repeat`` runs; the best wall time counts. The
automatic step's wall time includes its checks (step doubling over the first 0.5 s, the end check
over the last 0.5 s and any run made again at half the step); the run cache is off, so that no
repeat reads a segment an earlier one saved. Also prints the cost of one right-hand-side evaluation.
"""
import argparse
import json

import numpy as np

import rhs_timing
from railhunt.solver import run_cache
from railhunt.studies.simulate import simulate_vehicle
from railhunt.vehicle import kernel as K
from railhunt.vehicle import layout as L
from railhunt.vehicle.wagon import WagonModel


def rhs_cost(model, n=200_000):
    x = model.static_equilibrium(25.0)
    x[L.ws(0, 1)] = 0.003
    x[L.N_DOF + L.ws(0, 1)] = 0.05
    model.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
    return rhs_timing.rhs_cost(K.vehicle_rhs, x, model.args([0.0], [25.0]), n=n, repeat=1)


def amplitudes(result, last=5.0):
    """Half peak-to-peak [mm] of wheelset 1 and bogie 1 lateral over the last ``last`` seconds."""
    sel = result.t >= result.t[-1] - last
    out = []
    for k in (L.ws(0, 1), L.bogie(0, 0)):
        x = result.states[sel, k]
        out.append(500.0 * (x.max() - x.min()))
    return np.array(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--speed", type=float, default=25.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--contact", choices=("rigid", "elastic", "both"), default="both")
    a = ap.parse_args()
    forms = ("rigid", "elastic") if a.contact == "both" else (a.contact,)
    run_cache.set_enabled(False)
    # the elastic wagon is stationary at 25 m/s (its hunting starts at 25.9 m/s): also time it
    # on its flange cycle at 40 m/s, where the amplitudes are a real check of the step
    runs = [(f, a.speed) for f in forms] + ([("elastic", 40.0)] if "elastic" in forms and a.speed != 40.0 else [])
    rows = []
    for form, speed in runs:
        a.speed = speed
        model = WagonModel(formulation=form)
        cases = [("rk4", dict(method="rk4", dt=5e-5)), ("dopri5", dict(method="dopri5", rtol=1e-6)),
                 ("rk4_split", dict(method="rk4_split", dt=5e-4)), ("rk4_split", dict(method="rk4_split", dt=1e-3)),
                 ("auto", dict(method="auto"))]
        print(f"--- {form} contact at {speed:g} m/s: right-hand side {1e6 * rhs_cost(model):.2f} µs per evaluation")
        ref = None
        for name, kw in cases:
            simulate_vehicle(model, a.speed, 1.0, **kw)           # compile / load the cache
            best = None
            for _ in range(a.repeat if name != "rk4" else 1):
                r = simulate_vehicle(model, a.speed, a.duration, **kw)
                best = r if best is None or r.wall_s < best.wall_s else best
            amp = amplitudes(best)
            if ref is None:
                ref = amp            # the fine-step RK4 run is the reference of the others
            dev = 100.0 * np.max(np.abs(amp - ref) / np.maximum(ref, 1e-3))
            opt = ", ".join(f"{k} {v:g}" for k, v in kw.items() if k != "method") or f"dt auto {1e3 * best.dt:g} ms"
            rows.append(dict(contact=form, method=name, options=opt, wall_s=best.wall_s,
                             realtime_factor=best.realtime_factor, n_rhs=best.n_rhs, status=best.status,
                             amplitude_mm=amp.tolist(), deviation_from_fine_step_percent=dev))
            print(f"{name:10s} {opt:14s} {a.duration:g} s at {a.speed:g} m/s in {best.wall_s:6.2f} s wall: "
                  f"real-time factor {best.realtime_factor:6.1f}  ({best.n_rhs} rhs, {best.status}); "
                  f"amplitudes wheelset 1 {amp[0]:.3f} mm, bogie 1 {amp[1]:.3f} mm, {dev:.2f} % from RK4 5e-5 s")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
