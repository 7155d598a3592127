"""Cost of one right-hand-side evaluation: the assembled Y25 against the hand-written kernel it
replaced (tests/reference/y25_kernel.py), in one compiled loop each, at the same states (issue 9:
"not slower").

Run: ``.venv/bin/python benchmarks/assembled_vs_handwritten.py`` (one core; best of 5).
"""
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from railhunt.vehicle import kernel as K                   # noqa: E402
from railhunt.vehicle.wagon import WagonModel             # noqa: E402
from reference import y25_kernel as RK                    # noqa: E402
from reference.y25_handwritten import HandWrittenWagon    # noqa: E402


@numba.njit
def _new(n, x, args):
    d = np.empty(x.size)
    s = 0.0
    for _ in range(n):
        K.vehicle_rhs(0.0, x, d, args)
        s += d[30]
    return s


@numba.njit
def _old(n, x, args):
    d = np.empty(x.size)
    s = 0.0
    for _ in range(n):
        RK.wagon_rhs(0.0, x, d, args)
        s += d[30]
    return s


def _cost(loop, x, args, n=100_000):
    loop(10, x, args)
    best = np.inf
    for _ in range(5):
        t = time.perf_counter()
        loop(n, x, args)
        best = min(best, (time.perf_counter() - t) / n)
    return 1e6 * best


def main():
    for form in ("rigid", "elastic"):
        new, old = WagonModel(formulation=form), HandWrittenWagon(formulation=form)
        x = new.place_wheelsets(new.static_equilibrium(25.0), 3e-3)
        x[26] = 0.05
        new.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
        old.p[RK.P_FRICTION_MODE] = RK.FRICTION_RATE
        a, b = _cost(_new, x, new.args([0.0], [25.0])), _cost(_old, x, old.args([0.0], [25.0]))
        print(f"{form:8s} assembled {a:.2f} µs, hand-written {b:.2f} µs, ratio {a / b:.2f}")


if __name__ == "__main__":
    main()
