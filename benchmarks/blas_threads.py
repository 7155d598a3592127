"""The eigenvalues of the Y25's Jacobian with one BLAS thread and with OpenBLAS's default (one per
core), each in a fresh process, and the linear critical speed's stage both ways.

railhunt sets OPENBLAS_NUM_THREADS=1 (and MKL's) when it is imported before numpy
(src/railhunt/__init__.py). Run from the repository::

    .venv/bin/python benchmarks/blas_threads.py

Both ways run side by side in one call; on shared cores (other jobs running) the threaded eig
is the one that suffers.
"""
import json
import os
import subprocess
import sys

PROBE = r"""
import json, os, time
import numpy as np, scipy.linalg as sl
from railhunt.cli_vehicle import load_model
from railhunt.dynamics.linear import jacobian
from railhunt.studies import vehicle_hunting as H
from railhunt.vehicle import kernel as K
m = load_model(None, None, None, None)
J = jacobian(K.vehicle_rhs, m.static_equilibrium(speed=30.0), m.args([0.0], [30.0]))
sl.eig(J)
t = time.perf_counter()
for _ in range(10):
    sl.eig(J)
eig = (time.perf_counter() - t) / 10
t = time.perf_counter()
r = H.linear_stability(m, 10.0, 250.0, n_grid=49)
print(json.dumps({"n": J.shape[0], "eig_s": eig, "linear_stage_s": time.perf_counter() - t,
                  "critical_speed": r.critical_speed}))
"""


def probe(threads):
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    env.pop("OPENBLAS_NUM_THREADS", None)
    env.pop("MKL_NUM_THREADS", None)
    if threads is not None:
        env["OPENBLAS_NUM_THREADS"] = env["MKL_NUM_THREADS"] = str(threads)
    # numpy first, so that railhunt's default does not apply and the environment decides
    out = subprocess.run([sys.executable, "-c", "import numpy\n" + PROBE], env=env, capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    print(f"{'BLAS threads':>14} {'eig of the Jacobian':>20} {'linear stage':>13}  critical speed")
    for threads in (1, None):
        r = probe(threads)
        print(f"{threads or 'default':>14} {1e3 * r['eig_s']:17.2f} ms {r['linear_stage_s']:11.2f} s  "
              f"{r['critical_speed']:.6f} m/s ({r['n']} states)")
