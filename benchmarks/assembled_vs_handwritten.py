"""Cost of one right-hand-side evaluation: the assembled Y25 against the hand-written kernel it
replaced (tests/reference/y25_kernel.py), in one compiled loop each, at the same states (issue 9:
"not slower").

Run: ``.venv/bin/python benchmarks/assembled_vs_handwritten.py`` (one core; best of 5).
"""
import sys
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from railhunt.vehicle import kernel as K                   # noqa: E402
from railhunt.vehicle.wagon import WagonModel             # noqa: E402
from reference import y25_kernel as RK                    # noqa: E402
from reference.y25_handwritten import HandWrittenWagon    # noqa: E402
from rhs_timing import rhs_cost                            # noqa: E402


def _cost(rhs, x, args):
    return 1e6 * rhs_cost(rhs, x, args, repeat=5)


def main():
    for form in ("rigid", "elastic"):
        new, old = WagonModel(formulation=form), HandWrittenWagon(formulation=form)
        x = new.place_wheelsets(new.static_equilibrium(25.0), 3e-3)
        x[26] = 0.05
        new.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
        old.p[RK.P_FRICTION_MODE] = RK.FRICTION_RATE
        a, b = _cost(K.vehicle_rhs, x, new.args([0.0], [25.0])), _cost(RK.wagon_rhs, x, old.args([0.0], [25.0]))
        print(f"{form:8s} assembled {a:.2f} µs, hand-written {b:.2f} µs, ratio {a / b:.2f}")


if __name__ == "__main__":
    main()
