"""Write the validation tables of the documentation (docs/validation/tables/*.md).

Every table sets railhunt's number beside an outside reference: a standard's case, a benchmark
file, a closed form, the code a model comes from, or the paper. The comparisons are those the
tests hold (each table names its test); this script computes them again, quickly, and writes them
as markdown tables that docs/validation.md includes. Run from the repository root:

    make validation-tables        # .venv/bin/python docs/validation/make_tables.py

(about a minute on one core; ``--only en15302,manchester`` writes some). The tables of
:data:`FROM_FILES` compute nothing: they are read from result files, docs/readme_numbers.json
(``make readme-numbers`` regenerates it, and these tables with it) and docs/validation/chaos_scan.json
(``python benchmarks/chaos_scan.py``); tests/test_docs_tables.py fails when one differs from its file.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
TABLES = Path(__file__).resolve().parent / "tables"
DATA = REPO / "tests" / "data"
sys.path.insert(0, str(REPO / "tests"))        # the tests' own helpers: one implementation of each comparison


def _table(head, rows) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def en15302() -> str:
    """EN 15302 Annex E: tan γe from the standard's Δr(y) (tests/test_conicity.py)."""
    from test_conicity import CASES, E0, R0, TIGHT, _conicity_ref, _delta_r

    from railhunt.contact.conicity import equivalent_conicity

    rows = []
    for case in CASES:
        y, dr = _delta_r(DATA, case)
        ref = _conicity_ref(DATA, case)
        amp, tan_ref, upper, lower = ref.T
        tan = equivalent_conicity(y, dr, amp, r0=R0, e0=E0)
        ok = np.isfinite(tan)
        dev = np.abs(tan[ok] - tan_ref[ok])
        inside = bool(np.all((tan[ok] <= upper[ok]) & (tan[ok] >= lower[ok])))
        k3 = int(np.argmin(np.abs(amp - 3.0)))
        rows.append((case, f"{amp[ok].min():g}–{amp[ok].max():g}", f"{tan_ref[k3]:.3f}", f"{tan[k3]:.4f}",
                     f"{dev.max():.4f}", f"{TIGHT[case]:g}", "yes" if inside else "**no**"))
    return _table(["case", "amplitudes [mm]", "tan γe at 3 mm, reference", "railhunt", "max deviation",
                   "test bound", "inside Annex F tolerance"], rows)


def manchester() -> str:
    """The Manchester contact benchmark's profile points against the built-in profiles
    (tests/test_profiles.py)."""
    from test_profiles import normal_distance

    from railhunt.profiles import s1002, s1002_radius_increase, uic60

    wheel = s1002()
    y, z = np.loadtxt(DATA / "s1002_points_manchester.txt", unpack=True)
    s1002_err = np.max(np.abs(wheel.height(-y) - (-z)))
    s1002_fn = np.max(np.abs(s1002_radius_increase(-y) - z))
    rail = uic60(inclination=40)
    yr, dr = np.loadtxt(DATA / "uic60_points_manchester_canted_1in40.txt", unpack=True)
    py = np.union1d(np.linspace(rail.y_min, rail.y_max, 300001), rail.y)
    dist = np.max(np.abs(normal_distance(yr, -dr, py, rail.height(py))))
    rows = [("S1002 wheel, height at the file's points", y.size, f"{s1002_err:.1e}", "1e-4"),
            ("S1002 wheel, analytic sections (radius increase)", y.size, f"{s1002_fn:.1e}", "2e-6"),
            ("UIC60 rail inclined 1:40, normal distance", yr.size, f"{dist:.4f}", "0.01")]
    return _table(["profile", "points", "largest difference [mm]", "test bound [mm]"], rows)


def wickens() -> str:
    """Wickens' critical speed and Klingel's frequency on the assembled wheelset (tests/test_vehicles.py)."""
    from test_vehicles import klingel_on_the_assembly, wickens_on_the_assembly

    res, v_exact, w_exact = wickens_on_the_assembly()
    f, fk = klingel_on_the_assembly(30.0)
    f_near = float(f[np.argmin(np.abs(f - fk))])
    rows = [("critical speed [m/s]", "Wickens 2003 §2.2, finite creep", f"{v_exact:.4f}", f"{res.critical_speed:.4f}",
             f"{abs(res.critical_speed / v_exact - 1):.1e}", "1 %"),
            ("frequency at it [Hz]", "the same", f"{w_exact / (2 * math.pi):.4f}", f"{res.frequency_hz:.4f}",
             f"{abs(res.frequency_hz / (w_exact / (2 * math.pi)) - 1):.1e}", "1 %"),
            ("kinematic frequency at 30 m/s, no springs [Hz]", "Klingel 1883", f"{fk:.4f}", f"{f_near:.4f}",
             f"{abs(f_near / fk - 1):.1e}", "1 %")]
    return _table(["quantity", "closed form", "reference", "railhunt", "relative difference", "test bound"], rows)


#: The independent transcription of tests/data/cooperrider/MODEL.md (tests/reference/cooperrider_dytsi.py),
#: integrated by SciPy's BDF: benchmarks/cooperrider_reference.py "critical" and "cycle --speed 90"
#: (numbers recorded in its docstring; 487 + 289 s of plain Python, so not recomputed here).
COOPERRIDER_REFERENCE = {"linear critical speed [m/s]": 109.01, "frequency at it [Hz]": 4.694,
                         "wheelset1_y at 90 m/s [mm]": 6.319, "frame1_y at 90 m/s [mm]": 10.169,
                         "wheelset3_y at 90 m/s [mm]": 6.777, "frame2_y at 90 m/s [mm]": 10.841}


def cooperrider() -> str:
    """The Cooperrider car against the transcription of the code it comes from (DYTSI)."""
    from railhunt.studies import vehicle_hunting as H
    from railhunt.vehicle.model import VehicleModel

    car = VehicleModel("cooperrider")
    lin = H.linear_stability(car, 100.0, 115.0, n_grid=6)
    names = ["wheelset1_y", "frame1_y", "wheelset3_y", "frame2_y"]
    start = {f"wheelset{i}_y": 6e-3 for i in range(1, 5)} | {"frame1_y": 4e-3, "frame2_y": 4e-3}
    cyc = H.limit_cycles(car, [115.0, 90.0], duration=15.0, window=5.0, names=names, perturbation=start)
    ours = {"linear critical speed [m/s]": lin.critical_speed, "frequency at it [Hz]": lin.frequency_hz}
    for k, n in enumerate(names):
        ours[f"{n} at 90 m/s [mm]"] = 1e3 * cyc.amplitudes[-1][k]
    rows = [(key, f"{ref:g}", f"{ours[key]:.3f}", f"{ours[key] - ref:+.3f}")
            for key, ref in COOPERRIDER_REFERENCE.items()]
    return _table(["quantity", "transcription of MODEL.md", "railhunt", "difference"], rows)


def paper() -> str:
    """The Y25 wagon's critical speeds beside the paper's, from docs/readme_numbers.json."""
    everything = _numbers()
    numbers, PAPER = everything["y25"], everything["paper"]
    what = {"linear_critical_speed_m_s": "linear critical speed (eigenvalues, friction sticking)",
            "nonlinear_critical_speed_m_s": "nonlinear critical speed (lowest sustained cycle)",
            "hunting_onset_m_s": "onset of hunting of the perturbed wagon (5 mm)",
            "saddle_node_upper_m_s": "second saddle node (jump to the large cycle)"}
    quantity = {"linear_critical_speed_m_s": "linear", "nonlinear_critical_speed_m_s": "nonlinear",
                "hunting_onset_m_s": "onset"}
    rows = []
    for key, label in what.items():
        v, u = numbers.get(key), numbers.get(key.replace("_m_s", "_uncertainty_m_s"))
        ours = "—" if v is None else (f"{v:.2f} ± {u:.2f}" if u else f"{v:.2f}")
        rows.append((label, ours, _band(numbers, quantity.get(key)), f"{PAPER[key]:g}" if key in PAPER else "—"))
    return _table(["speed [m/s]", "railhunt (`railhunt critical-speed`)", "its 5–95 % band (`--bands`)", "the paper"],
                  rows)


# -- tables read from result files (no computation: the tests check that they equal the files) ------
#: The commands' results: `make readme-numbers` writes it (docs/readme_numbers.py).
NUMBERS = REPO / "docs" / "readme_numbers.json"
#: The Y25's chaos scan: `python benchmarks/chaos_scan.py` writes it.
CHAOS_SCAN = REPO / "docs" / "validation" / "chaos_scan.json"
VEHICLES = {"y25": "empty Y25 wagon (`y25_empty`)", "cooperrider": "Cooperrider car (`cooperrider`)"}


def _numbers() -> dict:
    return json.loads(NUMBERS.read_text(encoding="utf-8"))


def _pm(v, u, digits=2) -> str:
    if v is None:
        return "—"
    return f"{v:.{digits}f} ± {u:.{digits}f} m/s" if u else f"{v:.{digits}f} m/s"


def _bracket(b) -> str:
    return f" ({b[0]:.2f}–{b[1]:.2f})" if b and None not in b else ""


def _band(s: dict, quantity) -> str:
    """A quantity's 5-95 % band and the inputs it is over, as ``critical-speed --bands`` wrote it."""
    from railhunt.studies.bands import words

    e = s.get(quantity) if quantity else None
    if not isinstance(e, dict) or "band" not in e:
        return "—"
    lo, hi = e["band"]
    top = f"{hi:.1f}" if hi is not None else f"above {e.get('band_above'):g}"
    return f"{lo:.1f}–{top} m/s over {', '.join(words(n) for n in e['over'])}"


def _bodies(names) -> str:
    from railhunt.text import body_name

    return ", ".join(body_name(b) for b in names or ())


def critical_speeds() -> str:
    """The two vehicles' critical speeds as `railhunt critical-speed` wrote them (docs/readme_numbers.json)."""
    from railhunt.text import body_name

    n = _numbers()
    cols = [n[k] for k in VEHICLES]

    def row(label, f):
        return (label, *(f(s) for s in cols))

    rows = [
        row("linear critical speed (eigenvalues)", lambda s: f"{_pm(s['linear_critical_speed_m_s'], None)}, "
            f"{s['linear_critical_frequency_hz']:.2f} Hz, {body_name(s['linear_critical_mode_body'])} moves most"),
        row("nonlinear critical speed (lowest sustained cycle)", lambda s: _pm(
            s["nonlinear_critical_speed_m_s"], s.get("nonlinear_critical_speed_uncertainty_m_s"))
            + _bracket(s.get("nonlinear_bracket_m_s"))),
        row("bodies hunting on the lowest cycle", lambda s: _bodies(s.get("nonlinear_bodies"))),
        row("hunting frequency on the lowest cycle", lambda s: f"{s['hunting_frequency_hz']:.2f} Hz"),
        row("onset of hunting, every wheelset 5 mm", lambda s: _pm(
            s.get("hunting_onset_m_s"), s.get("hunting_onset_uncertainty_m_s"))
            + _bracket(s.get("hunting_onset_bracket_m_s"))),
        *(row(f"{label}: 5–95 % band over the uncertain inputs", lambda s, q=q: _band(s, q))
          for q, label in (("linear", "linear"), ("nonlinear", "nonlinear"), ("onset", "onset"))),
        row("second saddle node (the small cycle's end)", lambda s: _pm(
            s.get("saddle_node_upper_m_s"), s.get("saddle_node_upper_uncertainty_m_s"))),
        row("runs, simulated time", lambda s: f"{s['runs']}, {s['simulated_s']:.0f} s"),
        row("status", lambda s: s["status"]),
    ]
    return _table(["", *VEHICLES.values()], rows)


def cycles() -> str:
    """Every cycle `railhunt critical-speed` met and followed down in speed, with where it ends."""
    rows = []
    for key, name in VEHICLES.items():
        s = _numbers()[key]
        for b in s["branches"]:
            if b.get("joins") is not None:
                end = b["end"]
            elif b.get("no_cycle_m_s") is not None:
                end = f"ends between {b['no_cycle_m_s']:.2f} and {b['cycle_m_s']:.2f} m/s ({b['end']})"
            else:
                end = b["end"]
            rows.append((name, b["index"], b["origin"], _bodies(b["bodies"]), end, f"{b['frequency_hz']:.2f}",
                         b["runs"]))
    return _table(["vehicle", "cycle", "found from", "bodies hunting", "followed down", "frequency [Hz]", "runs"], rows)


def chaos() -> str:
    """The Y25's class of motion per speed from benchmarks/chaos_scan.py (docs/validation/chaos_scan.json)."""
    scan = json.loads(CHAOS_SCAN.read_text(encoding="utf-8"))
    rows = []
    for r in scan["rows"]:
        check = "—"
        if r.get("check_label"):
            check = f"{r['check_label']}, {r['check_lyapunov_per_s']:.3f} ± {r['check_lyapunov_se_per_s']:.3f}"
        rows.append((f"{r['speed_m_s']:g}", r["label"], f"{r['lyapunov_per_s']:.3f} ± {r['lyapunov_se_per_s']:.3f}",
                     check, f"{r['distinct_points']} of {r['crossings']}", r["status"]))
    return _table(["V [m/s]", "motion", "largest Lyapunov exponent [1/s]",
                   f"repeated at rtol {scan['rows'][0].get('check_rtol', float('nan')):g}: motion, exponent [1/s]",
                   "distinct section points", "status"], rows)


#: The tables read from result files alone (fast; `make readme-numbers` rewrites them with its file).
FROM_FILES = {"paper": paper, "critical-speeds": critical_speeds, "cycles": cycles, "chaos": chaos}
TABLES_MADE = {"en15302": en15302, "manchester": manchester, "wickens": wickens, "cooperrider": cooperrider,
               **FROM_FILES}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=",".join(TABLES_MADE), help="comma-separated tables to write")
    args = ap.parse_args(argv)
    TABLES.mkdir(parents=True, exist_ok=True)
    for name in args.only.split(","):
        text = TABLES_MADE[name]()
        (TABLES / f"{name}.md").write_text(
            f"<!-- written by docs/validation/make_tables.py ({name}); do not edit -->\n" + text, encoding="utf-8")
        print(f"wrote {TABLES / name}.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
