"""Cost of shooting and continuation: reference branches and a branch of the Y25 wagon (issue 10).

Run: ``.venv/bin/python benchmarks/continuation.py [--points 50] [--workers 2] [--json FILE]``.

Reports, after one warm-up (compilation) where it matters:

* the subcritical Hopf normal form from its stable cycle through the fold to the Hopf point, and
  the cubic-spring wheelset from its Hopf point to 75 m/s (wall time, orbits, runs of one period);
* the Cooperrider car: a branch of ``--points`` orbits down from its cycle at 90 m/s (symmetric
  orbits by the half-period map, the automatic map step 1.25 ms), start included (10 s settling
  simulation and Newton's method);
* the Y25 wagon by the same chain (its default Hunt–Crossley contact, which continuation needs): one linearisation (one run of one period per active state, the period and the speed) with 1 and with ``--workers``
  threads, the start (20 s settling simulation and Newton's method at 29 m/s), and a branch of
  ``--points`` orbits from the large cycle entered at 30 m/s and settled at 20 m/s, down through
  the fold (start included: two 20 s settling runs and Newton's method).

Targets of issue 10: 50 orbits in ≤ 3 min on the Cooperrider car and in ≤ 10 min on the wagon, on
2 cores. Every branch prints its orbits, its wall time and orbits per minute.
"""
import argparse
import json
import time

import numpy as np


def reference_branches():
    from railhunt.dynamics.continuation import continue_periodic_orbits
    from railhunt.dynamics.hopf import continue_from_hopf, hopf_point
    from railhunt.dynamics.periodic import ShootingProblem, coordinate_section, find_periodic_orbit
    from railhunt.dynamics.systems import hopf_snlc_rhs
    from railhunt.dynamics.systems_periodic import (cubic_wheelset_args, cubic_wheelset_jac, cubic_wheelset_rhs,
                                                    hopf_snlc_jac)

    out = {}
    for attempt in range(2):          # the first compiles
        pb = ShootingProblem(hopf_snlc_rhs, lambda mu: (mu, 0.0, 0.0, 1.0), 2, coordinate_section(2, 1, 0.0),
                             n_steps=1000, jac=hopf_snlc_jac, parameter_name="mu")
        t = time.perf_counter()
        orb = find_periodic_orbit(pb, np.array([0.95, 0.0]), 6.0, -0.1)
        br = continue_periodic_orbits(pb, orb, direction=-1, ds=0.05, ds_max=0.1, p_min=-0.3, p_max=0.05,
                                      max_points=80)
        out["hopf_normal_form"] = dict(wall_s=time.perf_counter() - t, points=len(br.points), runs=pb.n_runs,
                                       folds=[f.parameter for f in br.folds()])
        pw = ShootingProblem(cubic_wheelset_rhs, cubic_wheelset_args, 4, coordinate_section(4, 2, 0.0), n_steps=400,
                             jac=cubic_wheelset_jac, scale=[1e-3, 1e-3, 1e-2, 1e-2], parameter_name="speed")
        t = time.perf_counter()
        h = hopf_point(cubic_wheelset_rhs, cubic_wheelset_args, lambda v: np.zeros(4), 5.0, 100.0)
        bw = continue_from_hopf(pw, h, ds=0.1, ds_max=5.0, p_min=1.0, p_max=75.0, max_points=80)
        out["cubic_wheelset"] = dict(wall_s=time.perf_counter() - t, points=len(bw.points), runs=pw.n_runs,
                                     hopf_m_s=h.parameter)
    return out


def rate(points, wall_s):
    """Orbits per minute."""
    return 60.0 * points / wall_s if wall_s > 0 else float("nan")


def cooperrider(points, workers):
    from railhunt.studies.vehicle_continuation import vehicle_branch
    from railhunt.vehicle.description import description_path, load_description
    from railhunt.vehicle.model import VehicleModel

    model = VehicleModel(load_description(description_path("cooperrider")))
    t = time.perf_counter()
    br = vehicle_branch(model, from_speed=90.0, to_speed=40.0, max_points=points, workers=workers)
    wall = time.perf_counter() - t
    return dict(wall_s=wall, points=len(br.points), continuation_s=br.wall_s, runs=br.n_runs,
                orbits_per_min=rate(len(br.points), wall), symmetric=bool(br.extra.get("symmetric")),
                speed_range=[float(br.parameter.min()), float(br.parameter.max())], message=br.message,
                folds=[f.parameter for f in br.folds()])


def wagon(points, workers, symmetric=False):
    from railhunt.cli_vehicle import load_model
    from railhunt.studies.vehicle_continuation import branch_settings, start_orbit, vehicle_branch

    model = load_model(None)          # the default Y25: Hunt–Crossley contact
    out = {}
    t = time.perf_counter()
    # 29 m/s: since issue 25 the motion settled at 30 m/s does not repeat well enough for Newton's method
    v_lin = 29.0
    st = start_orbit(model, v_lin, branch_settings(model))
    out["start_s"] = time.perf_counter() - t
    out["start"] = st.orbit.message
    sh = st.shooting
    u = sh.pack(st.orbit.state, st.orbit.period)
    for w in sorted({1, workers}):
        sh.workers = w
        sh.linearize(u, v_lin)
        t = time.perf_counter()
        for _ in range(3):
            sh.linearize(u, v_lin)
        out[f"linearize_{w}_threads_s"] = (time.perf_counter() - t) / 3
    out["n_steps_per_period"] = sh.n_steps
    t = time.perf_counter()
    # the large cycle entered at 30 m/s, carried to 20 m/s, followed down through the fold (the
    # branch from 30 m/s itself turns at a fold near 29.9 m/s: docs/continuation.md)
    br = vehicle_branch(model, from_speed=20.0, enter_speed=30.0, to_speed=10.0, max_points=points,
                        workers=workers, symmetric=symmetric)
    wall = time.perf_counter() - t
    out["branch"] = dict(wall_s=wall, points=len(br.points), continuation_s=br.wall_s,
                         orbits_per_min=rate(len(br.points), wall),
                         s_per_point=br.wall_s / max(len(br.points) - 1, 1), runs=br.n_runs,
                         speed_range=[float(br.parameter.min()), float(br.parameter.max())], message=br.message,
                         folds=[f.parameter for f in br.folds()], symmetric=symmetric,
                         stability=[(round(float(p.parameter), 4), int(p.n_unstable)) for p in br.points])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=50, help="orbits on each vehicle's branch")
    ap.add_argument("--workers", type=int, default=2, help="threads for the linearisation columns")
    ap.add_argument("--json", default=None, help="write the figures to this file")
    ap.add_argument("--skip-wagon", action="store_true")
    ap.add_argument("--skip-cooperrider", action="store_true")
    ap.add_argument("--symmetric", action="store_true",
                    help="the wagon's symmetric orbits by the half-period map (vehicle_branch(symmetric=True))")
    a = ap.parse_args()
    res = {"reference": reference_branches()}
    for k, v in res["reference"].items():
        print(f"{k:18s} {v['wall_s']:7.2f} s  {v['points']} orbits  {v['runs']} runs")
    if not a.skip_cooperrider:
        res["cooperrider"] = c = cooperrider(a.points, a.workers)
        print(f"cooperrider branch: {c['points']} orbits in {c['wall_s']:.1f} s ({c['orbits_per_min']:.1f} orbits/min; "
              f"continuation alone {c['continuation_s']:.1f} s), {c['speed_range'][0]:.2f}–{c['speed_range'][1]:.2f} m/s, "
              f"{c['runs']} runs; {c['message']}")
    if not a.skip_wagon:
        res["wagon"] = w = wagon(a.points, a.workers, a.symmetric)
        print(f"wagon start (settle 20 s + Newton) {w['start_s']:.1f} s: {w['start']}")
        for k in sorted(k for k in w if k.startswith("linearize")):
            print(f"wagon {k:24s} {w[k]:.3f} s ({w['n_steps_per_period']} steps per period)")
        b = w["branch"]
        print(f"wagon branch: {b['points']} orbits in {b['wall_s']:.1f} s ({b['orbits_per_min']:.1f} orbits/min; "
              f"continuation alone {b['continuation_s']:.1f} s, {b['s_per_point']:.1f} s per orbit), "
              f"{b['speed_range'][0]:.2f}–{b['speed_range'][1]:.2f} m/s, {b['runs']} runs; {b['message']}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=2, default=float)


if __name__ == "__main__":
    main()
