"""The automatic step and a run's cost at low speeds, and the mode that sets them (docs/speed.md,
"Low speeds").

Run: ``NUMBA_NUM_THREADS=1 RAILHUNT_NO_CACHE=1 .venv/bin/python benchmarks/low_speed_step.py
[--vehicle y25_empty] [--speeds 1,2,3,4,6,10,20] [--duration 20] [--no-runs]``.

Per speed: the largest |λ| of the assembled right-hand side at the static equilibrium (dry
friction off, as the step's sizing takes it) and |λ|·V [m/s²], the state that moves most in that
mode, the automatic step's sized candidate [s], and (unless ``--no-runs``) the step and CPU time
of a ``--duration`` s run from the default 5 mm start (:func:`railhunt.studies.vehicle_hunting.run`,
after one short run to compile).
"""
import argparse
import time

from railhunt.studies import step as S
from railhunt.studies import vehicle_hunting as H
from railhunt.vehicle.model import VehicleModel


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--vehicle", default="y25_empty")
    ap.add_argument("--speeds", default="1,2,3,4,6,10,20")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--no-runs", action="store_true")
    a = ap.parse_args()
    model = VehicleModel(a.vehicle)
    speeds = [float(v) for v in a.speeds.split(",")]
    if not a.no_runs:
        H.run(model, speeds[-1], 0.5)
    print(f"{'V [m/s]':>8} {'|λ| [1/s]':>10} {'|λ|V [m/s²]':>12} {'stiffest state':>22} {'sized dt [s]':>12}"
          + ("" if a.no_runs else f" {'run dt [s]':>10} {'CPU [s]':>8} {'real-time':>9}"))
    for v in speeds:
        lam, _, where = S.stiffest_mode(model, model.static_equilibrium(speed=v), v)
        rho = abs(lam)
        line = f"{v:8g} {rho:10.0f} {rho * v:12.0f} {where:>22} {H.auto_step(model, v):12.3g}"
        if not a.no_runs:
            c0 = time.process_time()
            r = H.run(model, v, a.duration)
            cpu = time.process_time() - c0
            line += f" {r.dt:10.3g} {cpu:8.2f} {a.duration / cpu:8.1f}×"
        print(line)


if __name__ == "__main__":
    main()
