"""The Y25's critical speeds against track gauge for both tread models (docs/contact-conformal.md).

    PYTHONPATH=src python benchmarks/contact_conformal.py run --what linear
    PYTHONPATH=src python benchmarks/contact_conformal.py run --what nonlinear --gauges 1432,1435,1438
    PYTHONPATH=src python benchmarks/contact_conformal.py report
    PYTHONPATH=src python benchmarks/contact_conformal.py split

``run`` appends one row per (tread model, gauge) to ``docs/contact-conformal-<what>.csv``
(written atomically; rows already there are skipped, so a killed run resumes). Linear: the
eigenvalues about the centred equilibrium (``railhunt critical-speed --quick``'s linear part,
15 speeds from 2 to 60 m/s, then bisection; where the wagon is stable up to 60 m/s, 15 speeds
from 60 to 150 m/s). Nonlinear: the search of ``railhunt critical-speed --quick``
(:func:`railhunt.studies.vehicle_critical_speeds.critical_speeds`: every cycle met followed down
from 1.05 × the linear critical speed, its end bisected to 0.25 m/s). ``report`` writes the table
(markdown, between the markers of docs/contact-conformal.md) and the figure docs/contact-conformal.png.
"""
from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CSVS = {q: ROOT / "docs" / f"contact-conformal-{q}.csv" for q in ("linear", "nonlinear")}
DOC = ROOT / "docs" / "contact-conformal.md"
FIG = ROOT / "docs" / "contact-conformal.png"
MODELS = ("two_ellipse", "mutual_influence")
GAUGES = tuple(1432.0 + 0.5 * k for k in range(13))
FIELDS = ("tread_model", "gauge_mm", "quantity", "speed_m_s", "uncertainty_m_s", "status", "message", "wall_s")


def _read(what=None, part=None):
    """Rows of the CSVs of ``what`` (every quantity if None); of one worker's file with ``part``."""
    rows = []
    for q, path in CSVS.items():
        if what is not None and q != what:
            continue
        paths = [path] + sorted(path.parent.glob(f"{path.stem}-*.csv"))
        if part is not None:
            paths = [_part_path(q, part)]
        for p in paths:
            if p.is_file():
                with open(p, newline="") as fh:
                    rows += list(csv.DictReader(fh))
    return rows


def _part_path(what, part):
    path = CSVS[what]
    return path if not part else path.with_name(f"{path.stem}-{part}.csv")


def _write(rows, what, part=""):
    from railhunt.fileio import atomic_path

    with atomic_path(_part_path(what, part), ".csv.tmp") as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, FIELDS)
            w.writeheader()
            for r in sorted(rows, key=lambda r: (r["quantity"], r["tread_model"], float(r["gauge_mm"]))):
                w.writerow(r)


def _params(model: str, gauge_mm: float):
    import dataclasses

    from railhunt.vehicle.parameters import load_parameters

    p = load_parameters()
    return dataclasses.replace(p, contact=dataclasses.replace(p.contact, tread_model=model, gauge=gauge_mm * 1e-3))


def _one(model: str, gauge: float, quantity: str) -> dict:
    from railhunt.studies import vehicle_critical_speeds as VC
    from railhunt.studies.vehicle_hunting import linear_stability
    from railhunt.vehicle.wagon import WagonModel

    p = _params(model, gauge)
    t0 = time.perf_counter()
    if quantity == "linear":
        r = linear_stability(WagonModel(p), 2.0, 60.0, n_grid=15)
        if r.status == "stable":      # no instability up to 60 m/s: search on, 60-150 m/s, 15 speeds
            r2 = linear_stability(WagonModel(p), 60.0, 150.0, n_grid=15)
            r2.message = f"{r2.message} (searched 60-150 m/s: {r.message})"
            r = r2
        v, u, status, msg = r.critical_speed, math.nan, r.status, r.message
    else:
        r = VC.critical_speeds(WagonModel(p), quick=True, onset=False, second_saddle=False).nonlinear
        v, u, status, msg = r.critical_speed, r.uncertainty, r.status, r.message
    return dict(tread_model=model, gauge_mm=f"{gauge:.1f}", quantity=quantity, speed_m_s=f"{v:.4f}",
                uncertainty_m_s=f"{u:.4f}", status=status, message=str(msg).replace("\n", " "),
                wall_s=f"{time.perf_counter() - t0:.1f}")


#: Start speeds of the ramp that computed the CSV's first nonlinear rows, tried in turn [m/s].
START_SPEEDS = (30.0, 35.0, 40.0, 45.0, 50.0)


def _retry(message: str) -> bool:
    """A ramp row that found no cycle (none from its start, or it derailed on the way in)."""
    return "failed" in message and ("no limit cycle to start from" in message or "derailed" in message)


def _no_cycle(message: str) -> bool:
    return _retry(message) and f"from {START_SPEEDS[-1]:g} to" not in message


def _done(what):
    """Keys computed already (a ramp row that found no cycle from 30 m/s only is computed again)."""
    return {(r["tread_model"], float(r["gauge_mm"]), r["quantity"]) for r in _read(what) if not _no_cycle(r["message"])}


def _best(rows):
    """One row per key: a computed speed over a failed attempt."""
    out = {}
    for r in rows:
        key = (r["tread_model"], float(r["gauge_mm"]), r["quantity"])
        if key not in out or (not math.isfinite(float(out[key]["speed_m_s"])) and math.isfinite(float(r["speed_m_s"]))):
            out[key] = r
    return list(out.values())


def run(what: str, gauges, models, part=""):
    for gauge in gauges:
        for model in models:
            if (model, gauge, what) in _done(what):
                continue          # done, by this worker or another
            row = _one(model, gauge, what)
            print(",".join(row[f] for f in FIELDS[:6]), row["wall_s"], flush=True)
            if (model, gauge, what) in _done(what):
                continue          # another worker did it meanwhile
            rows = [r for r in _read(what, part) if (r["tread_model"], float(r["gauge_mm"])) != (model, gauge)]
            rows.append(row)
            _write(rows, what, part)


def _table(rows):
    rows = _best(rows)
    by = {(r["tread_model"], float(r["gauge_mm"]), r["quantity"]): r for r in rows}
    out = io.StringIO()
    out.write("| gauge [mm] | linear, two-ellipse [m/s] | linear, mutual influence [m/s] | nonlinear, two-ellipse [m/s] "
              "| nonlinear, mutual influence [m/s] |\n|---|---|---|---|---|\n")
    for g in GAUGES:
        cells = []
        for q in ("linear", "nonlinear"):
            for m in MODELS:
                r = by.get((m, g, q))
                if r is None:
                    cells.append("not run")
                    continue
                v, u = float(r["speed_m_s"]), float(r["uncertainty_m_s"])
                text = "none" if not math.isfinite(v) else (f"{v:.2f}" if q == "linear" or not math.isfinite(u)
                                                            else f"{v:.2f} ± {u:.2f}")
                if r["status"] != "ok":
                    text += f" ({r['status']})"
                cells.append(text)
        out.write(f"| {g:.1f} | " + " | ".join(cells) + " |\n")
    out.write("\n" + _continuity(by))
    return out.getvalue()


def _continuity(by):
    """Continuity of the linear critical speed against gauge, and the models' nonlinear difference."""
    out = io.StringIO()
    out.write("| measure | two-ellipse | mutual influence |\n|---|---|---|\n")
    lin = {m: [float(by[(m, g, "linear")]["speed_m_s"]) if (m, g, "linear") in by else math.nan for g in GAUGES]
           for m in MODELS}
    jumps = {m: [abs(b - a) for a, b in zip(v[:-1], v[1:]) if math.isfinite(a) and math.isfinite(b)]
             for m, v in lin.items()}
    out.write("| linear: sum of the changes between neighbouring gauges [m/s] | "
              + " | ".join(f"{sum(jumps[m]):.1f}" for m in MODELS) + " |\n")
    out.write("| linear: largest change between neighbouring gauges [m/s] | "
              + " | ".join(f"{max(jumps[m]):.1f}" for m in MODELS) + " |\n")
    inner = [k for k, g in enumerate(GAUGES) if 1432.5 <= g <= 1436.0]
    out.write("| linear, 1432.5-1436 mm (two points loaded at y = 0): largest change [m/s] | "
              + " | ".join(f"{max(abs(lin[m][k + 1] - lin[m][k]) for k in inner[:-1]):.1f}" for m in MODELS)
              + " |\n")
    diffs = []
    for g in GAUGES:
        a, b = by.get((MODELS[0], g, "nonlinear")), by.get((MODELS[1], g, "nonlinear"))
        if a and b and a["status"] == "ok" and b["status"] == "ok":
            diffs.append((abs(float(b["speed_m_s"]) - float(a["speed_m_s"])), g,
                          float(a["uncertainty_m_s"]) + float(b["uncertainty_m_s"])))
    if diffs:
        d, g, u = max(diffs)
        out.write(f"\nLargest difference of the nonlinear critical speeds between the models: {d:.2f} m/s "
                  f"(at {g:.1f} mm; the two ± add up to {u:.2f} m/s), over the {len(diffs)} gauges where both "
                  "ramps ended with status ok.\n")
    return out.getvalue()


def report():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from railhunt.fileio import atomic_path

    rows = _best(_read())
    table = _table(rows)
    text = DOC.read_text(encoding="utf-8")
    a, b = "<!-- table:begin -->", "<!-- table:end -->"
    if a in text and b in text:
        text = text[:text.index(a) + len(a)] + "\n" + table + text[text.index(b):]
        with atomic_path(DOC, ".md.tmp") as tmp:
            Path(tmp).write_text(text, encoding="utf-8")
    else:
        print(table)
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    style = {"two_ellipse": ("C0", "two-ellipse"), "mutual_influence": ("C3", "mutual influence")}
    for q, marker, ls in (("linear", "o", "-"), ("nonlinear", "s", "--")):
        for m in MODELS:
            pts = sorted((float(r["gauge_mm"]), float(r["speed_m_s"]), float(r["uncertainty_m_s"])) for r in rows
                         if r["tread_model"] == m and r["quantity"] == q)
            if not pts:
                continue
            g, v, u = zip(*pts)
            u = [x if math.isfinite(x) else 0.0 for x in u]
            ax.errorbar(g, v, yerr=u, color=style[m][0], marker=marker, ls=ls, ms=4, capsize=2,
                        label=f"{q}, {style[m][1]}")
    ax.set_xlabel("track gauge [mm]")
    ax.set_ylabel("critical speed [m/s]")
    ax.set_title("Y25 empty, S1002 / UIC60 1:40, elastic contact")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(FIG, ".png.tmp") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    print(table)


def _pressed(table, k, n0, e_star, coupled):
    """Sink [m] and the two points' normal forces [N] of the left wheel of row k pressed by n0."""
    import numpy as np
    from scipy.optimize import brentq

    from railhunt.contact.conformal import coupled_normal_forces
    from railhunt.vehicle.contact_points import point_slots
    from railhunt.vehicle.tables import tread_point_distance

    sl = point_slots(table, "left")
    dist = tread_point_distance(sl)
    g, c, ang = sl[k, :, 0], sl[k, :, 8], sl[k, :, 2]
    nz = np.cos(ang)

    def forces(z):
        d = z * nz - g
        if coupled:
            return coupled_normal_forces(d[0], d[1], c[0], c[1], dist[k], e_star, math.cos(ang[0] - ang[1]))
        return tuple(c[i] * max(d[i], 0.0) ** 1.5 for i in range(2))
    z = brentq(lambda z: np.dot(forces(z), nz) - n0, 1e-7, 1e-3, xtol=1e-13)
    return z, forces(z), dist[k], float(np.max(g[g < 0.5])) if np.any(g < 0.5) else math.nan


def centred():
    """Per gauge, the centred wheel's second point: its gap and its load in both models (markdown)."""
    import numpy as np

    from railhunt.contact.conformal import contact_modulus
    from railhunt.vehicle.tables import profile_contact_table

    n0 = 20900 * 9.81 / 8
    e_star = contact_modulus(8e10, 0.28)
    print("| gauge [mm] | second point's gap at y = 0 [µm] | smaller point's load, two-ellipse [kN] | smaller point's load, mutual influence [kN] |"
          "\n|---|---|---|---|")
    for gauge in GAUGES:
        t = profile_contact_table("s1002", "uic60", 40.0, gauge * 1e-3, 1.5, 0.46, 0.012, 5e-5, n0, 8e10, 0.28)
        k = int(np.argmin(np.abs(t.y)))
        _, f0, _, gap = _pressed(t, k, n0, e_star, False)
        _, f1, _, _ = _pressed(t, k, n0, e_star, True)
        small = [min(f0), min(f1)]
        print(f"| {gauge:.1f} | {gap * 1e6:.1f} | {small[0] / 1e3:.2f} | {small[1] / 1e3:.2f} |")


def split():
    """Load split of a centred-gauge wheel between its two tread points, both models (markdown).

    The wheel pressed vertically by the static wheel load at each y (the table's rigid pose,
    roll held): the sink solved so that the points' vertical forces add up to N0.
    """
    import numpy as np
    from scipy.optimize import brentq

    from railhunt.contact.conformal import contact_modulus, coupled_normal_forces
    from railhunt.vehicle.contact_points import point_slots
    from railhunt.vehicle.tables import profile_contact_table, tread_point_distance

    n0 = 20900 * 9.81 / 8
    t = profile_contact_table("s1002", "uic60", 40.0, 1.435, 1.5, 0.46, 0.012, 5e-5, n0, 8e10, 0.28)
    sl = point_slots(t, "left")
    dist = tread_point_distance(sl)
    e_star = contact_modulus(8e10, 0.28)
    print("| y [mm] | distance [mm] | second gap [µm] | two-ellipse N1, N2 [kN] | mutual influence N1, N2 [kN] "
          "| sink two-ellipse / mutual [µm] |\n|---|---|---|---|---|---|")
    for y in (-0.6, -0.3, 0.0, 0.2, 0.3, 0.6, 1.2):
        k = int(np.argmin(np.abs(t.y - y)))
        g, c, ang = sl[k, :, 0], sl[k, :, 8], sl[k, :, 2]
        nz = np.cos(ang)
        res = []
        for coupled in (False, True):
            def forces(z):
                d = z * nz - g
                if coupled:
                    return coupled_normal_forces(d[0], d[1], c[0], c[1], dist[k], e_star, math.cos(ang[0] - ang[1]))
                return tuple(c[i] * max(d[i], 0.0) ** 1.5 for i in range(2))
            z = brentq(lambda z: np.dot(forces(z), nz) - n0, 1e-7, 1e-3, xtol=1e-13)
            res.append((z, forces(z)))
        (z0, f0), (z1, f1) = res
        print(f"| {t.y[k]:.2f} | {dist[k] * 1e3:.2f} | {max(g) * 1e6:.1f} | {f0[0] / 1e3:.2f}, {f0[1] / 1e3:.2f} | "
              f"{f1[0] / 1e3:.2f}, {f1[1] / 1e3:.2f} | {z0 * 1e6:.1f} / {z1 * 1e6:.1f} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--what", choices=("linear", "nonlinear"), required=True)
    r.add_argument("--gauges", default=",".join(f"{g:.1f}" for g in GAUGES), help="comma list [mm]")
    r.add_argument("--models", default=",".join(MODELS))
    r.add_argument("--part", default="", help="a second worker writes its own CSV, <name>-PART.csv")
    sub.add_parser("report")
    sub.add_parser("split")
    sub.add_parser("centred")
    a = ap.parse_args(argv)
    if a.cmd == "run":
        run(a.what, [float(g) for g in a.gauges.split(",")], a.models.split(","), a.part)
    elif a.cmd == "split":
        split()
    elif a.cmd == "centred":
        centred()
    else:
        report()


if __name__ == "__main__":
    sys.exit(main())
