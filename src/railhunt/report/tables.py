"""Tables of results as rows of strings, for the command line and the report alike."""
from __future__ import annotations

import numpy as np

from railhunt.text import kmh


def _num(v, digits: int) -> str:
    return "—" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def _limit(values) -> float:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v[0]) if v.size else float("nan")


def _largest_offset(offsets, bodies) -> str:
    """``"-2.54 (bogie1)"``: the largest offset [m → mm] and whose; "0.00" when none reaches 0.005 mm."""
    o = np.asarray(offsets, dtype=float)
    if not np.any(np.isfinite(o)):
        return "—"
    j = int(np.nanargmax(np.abs(o)))
    return "0.00" if abs(1e3 * o[j]) < 0.005 else f"{1e3 * o[j]:.2f} ({bodies[j]})"


def sweep_table(res) -> tuple[list[str], list[list[str]]]:
    """Header and rows of a limit-cycle sweep (:class:`~railhunt.studies.speed_sweep.LimitCycleResult`).

    Per speed (m/s and km/h): the oscillation amplitude of every body (half the peak-to-peak lateral
    motion over the last seconds), the largest offset (the centre of a body's motion, where dry
    friction may hold it; signed, towards the left rail positive), the hunting frequency (only where
    the wagon hunts), the running-safety maxima (Y/Q and |ΣY| as 2 m means, bogie-frame and carbody
    lateral accelerations) with the limits in the header, and the kind of hunting.
    """
    from railhunt.studies.simulate import BODIES

    BODIES = list(getattr(res, "bodies", BODIES))      # a described vehicle's own bodies
    nadal = _limit(res.safety_column("nadal_limit"))
    prud = _limit(res.safety_column("prudhomme_limit"))
    header = (["V [m/s]", "V [km/h]"] + [f"{b} [mm]" for b in BODIES]
              + ["largest offset [mm]", "f [Hz]", f"Y/Q 2 m (Nadal {_num(nadal, 2)})",
                 f"ΣY 2 m [kN] (Prud'homme {_num(1e-3 * prud, 1)})", "bogie ÿ [m/s²]", "carbody ÿ [m/s²]", "hunting"])
    osc = np.column_stack([res.oscillation(b) for b in BODIES])
    off = np.column_stack([res.offset(b) for b in BODIES])
    freq = res.frequencies()
    yq = res.safety_column("y_over_q_2m_max")
    sy = res.safety_column("track_shifting_force_2m_max")
    ab = res.safety_column("bogie_acceleration_max")
    ac = res.safety_column("carbody_acceleration_max")
    kinds = res.hunting_kind()
    rows = []
    for k, v in enumerate(res.speeds):
        rows.append([f"{v:g}", f"{kmh(v):.0f}"] + [_num(1e3 * a, 2) for a in osc[k]]
                    + [_largest_offset(off[k], BODIES),
                       _num(freq[k], 2), _num(yq[k], 2), _num(1e-3 * sy[k], 1), _num(ab[k], 2), _num(ac[k], 2),
                       kinds[k]])
    return header, rows
