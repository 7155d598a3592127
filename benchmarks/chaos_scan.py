"""The seed's §4.2 chaos scan on the default contact (Hunt–Crossley normal law, creep with the
elastic part of the normal force): the class of the Y25's motion and its largest Lyapunov exponent
at each speed, with the exponent's convergence in the error-control tolerance where it says chaos.

The motion is the seed's integrator (RK4 at 5e-5 s on everything, friction states with their rates;
``--method rk4_split``: the report's split scheme at the same step) from the 5 mm perturbation, 30
s, 15 s transient; the exponent is Benettin's with both trajectories error-controlled
(Dormand–Prince, rtol 1e-8 by default, renormalised every 10 ms;
:func:`railhunt.studies.vehicle_chaos.motion_at_speed` on the Y25 of :func:`railhunt.load_model`).
Where the class is chaotic or quasi-periodic, the exponent is computed again at rtol 1e-9: an
exponent that is the model's, not the tolerance's, agrees within the standard errors
(``check_rtol`` of :func:`~railhunt.studies.vehicle_chaos.motion_at_speed`: the same run, the
Lyapunov run repeated from the same start).

Usage: python benchmarks/chaos_scan.py [--speeds 28:57:1] [--method rk4] [--out docs/validation/chaos_scan.json]
(one core: about a minute per speed and tolerance, idle). Prints a markdown table and writes the
numbers to --out (atomically).
"""
import argparse
import json
import time

import numpy as np

from railhunt import load_model
from railhunt.fileio import write_text_atomic
from railhunt.studies.vehicle_chaos import MOTION_DT, MOTION_METHODS, motion_at_speed


def _speeds(text):
    a, b, c = (float(x) for x in text.split(":"))
    return np.round(np.arange(a, b + 1e-9, c), 6)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", default="28:57:1")
    ap.add_argument("--check-rtol", type=float, default=1e-9)
    ap.add_argument("--method", default="rk4", choices=MOTION_METHODS,
                    help="integrator of the motion: rk4 (the seed's, friction states with their rates) or rk4_split")
    ap.add_argument("--out", default="docs/validation/chaos_scan.json")
    a = ap.parse_args()
    model = load_model()
    kw = dict(method=a.method, dt=MOTION_DT)
    rows = []
    print("| V [m/s] | class | λ_max, rtol 1e-8 [1/s] | λ_max, rtol %.0e [1/s] | distinct section points | wall [s] |" % a.check_rtol)
    print("|---|---|---|---|---|---|")
    for v in _speeds(a.speeds):
        t0 = time.perf_counter()
        m = motion_at_speed(model, float(v), check_rtol=a.check_rtol, **kw)
        row = {"speed_m_s": float(v), "label": m.label, "status": m.status,
               "lyapunov_per_s": m.lyapunov_exponent, "lyapunov_se_per_s": m.lyapunov_standard_error,
               "crossings": int(m.section_times.size),
               "distinct_points": int(m.classification.n_distinct) if m.classification is not None
               and hasattr(m.classification, "n_distinct") else None, "message": m.message}
        if m.check_label:           # chaotic, quasi-periodic or uncertain: the exponent again at --check-rtol
            row.update(check_rtol=a.check_rtol, check_label=m.check_label, check_lyapunov_per_s=m.check_lyapunov_exponent,
                       check_lyapunov_se_per_s=m.check_lyapunov_standard_error)
        row["wall_s"] = time.perf_counter() - t0
        rows.append(row)
        chk = (f"{row['check_lyapunov_per_s']:.3f} ± {row['check_lyapunov_se_per_s']:.3f}"
               if "check_lyapunov_per_s" in row else "—")
        print(f"| {v:g} | {m.label} | {m.lyapunov_exponent:.3f} ± {m.lyapunov_standard_error:.3f} | {chk} "
              f"| {row['distinct_points']} of {row['crossings']} | {row['wall_s']:.0f} |", flush=True)
        write_text_atomic(a.out, json.dumps({"source": "benchmarks/chaos_scan.py", "method": a.method, "rows": rows}, indent=1,
                                            default=float))


if __name__ == "__main__":
    main()
