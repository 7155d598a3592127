"""The RSGEO hypothesis of docs/seed-comparison.md §2, run: the rigid formulation on a table whose
contact jumps are spread as DTU's RSGEO spreads them (an elastic approach q0 of 60-90 µm on the
tread), against the seed's small cycle from 20.9 m/s.

The rigid table is spread by the Hertz approach at ``contact.rigid_spreading_load`` x the static
wheel load; on the S1002/UIC60 tread the approach at the static load is 33-49 µm (the unspread
table's Hertz constants at |y| <= 2 mm, 25.6 kN), so a load L spreads over 33-49 L^(2/3) µm:
L = 2.5 gives 61-90 µm (RSGEO's q0), L = 2 and 3 bracket it, L = 0 is the raw (unspread) table.

Usage: python benchmarks/rsgeo_spread.py [L ...]  (one core; about 2 min per load and start,
idle). Prints, per load: the approach range, the linear critical speed, and per start (1 and
5 mm) the wheelset oscillation at 15-28 m/s and the onset of a cycle.
"""
import sys
import time

import numpy as np

from railhunt.studies.speed_sweep import limit_cycles
from railhunt.studies.vehicle_hunting import linear_stability
from railhunt.vehicle.parameters import load_parameters
from railhunt.vehicle.wagon import WagonModel, static_wheel_load, wagon_contact_table


def tread_approach_um(p) -> tuple[float, float]:
    """Range of the static Hertz approach of the unspread table's points at |y| <= 2 mm [µm]."""
    raw = wagon_contact_table(p.replace(**{"contact.rigid_spreading_load": 0.0}))
    w = static_wheel_load(p)
    near = np.abs(raw.y) <= 2.0
    c = np.concatenate([raw.data[f"hertz_constant_{s}"][near] for s in ("left", "right")])
    d = 1e3 * (w / c) ** (2 / 3)
    return float(d.min()), float(d.max())


def main(loads):
    base = load_parameters().replace(**{"contact.formulation": "rigid"})
    lo, hi = tread_approach_um(base)
    print(f"static tread approach {lo:.1f}-{hi:.1f} um", flush=True)
    speeds = np.arange(15.0, 28.0 + 1e-9, 1.0)
    for load in loads:
        p = base.replace(**{"contact.rigid_spreading_load": float(load)})
        t0 = time.perf_counter()
        model = WagonModel(p)
        lin = linear_stability(model, 2.0, 60.0, n_grid=30)
        print(f"L = {load:g} (approach {lo * load ** (2 / 3):.0f}-{hi * load ** (2 / 3):.0f} um): "
              f"linear {lin.critical_speed:.2f} m/s ({lin.status}), {time.perf_counter() - t0:.0f} s", flush=True)
        for a in (1e-3, 5e-3):
            t0 = time.perf_counter()
            sw = limit_cycles(model, speeds, perturb_y=a, scheduler="serial")
            osc = 1e3 * sw.wheelset_oscillation()
            st = sw.stopped()
            row = ", ".join(f"{v:g}:{'stop' if v in st else f'{o:.2f}'}" for v, o in zip(speeds, osc))
            print(f"  start {1e3 * a:g} mm: onset {sw.onset_speed():g} m/s; wheelset oscillation [mm] {row}; "
                  f"{time.perf_counter() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main([float(x) for x in sys.argv[1:]] or [2.5, 2.0, 3.0])
