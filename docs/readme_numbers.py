"""The numbers of the README's headline table, regenerated from the commands that compute them.

    make readme-numbers                      # runs the four commands (8-15 min), writes docs/readme_numbers.json
    python docs/readme_numbers.py --from DIR --wall 118 20   # collects DIR/y25 and DIR/cooperrider
    python docs/readme_numbers.py --table    # prints the README's table from docs/readme_numbers.json

For each vehicle, first ``railhunt uncertainty`` (:data:`UNCERTAINTY`: the Y25 over gauge, μ, the
start's amplitude and the contact's normal damping; the Cooperrider car over its nine suspension
parameters ±10 %), then ``railhunt critical-speed --bands`` on its output (the built-in Y25 wagon:
what ``make run`` does, and ``--vehicle cooperrider``), one chain for both
(:func:`railhunt.studies.vehicle_critical_speeds.critical_speeds`). Their ``critical_speed.json``
files, each speed with its 5-95 % band and its text by the precision rule
(:func:`railhunt.studies.bands.band_entry`), are copied into docs/readme_numbers.json with each
command's wall time, and the Y25's branch_down.png into docs/_static/readme_branch_down.png (the
README's figure). ``tests/test_readme_numbers.py`` fails when the README's table or its quoted
times differ from what :func:`readme_table` and :func:`run_time_text` make of that file.
"""
from __future__ import annotations

import argparse
import json
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

DOCS = Path(__file__).resolve().parent
NUMBERS = DOCS / "readme_numbers.json"
FIGURE = DOCS / "_static" / "readme_branch_down.png"
COMMANDS = {"y25": [], "cooperrider": ["--vehicle", "cooperrider"]}
#: The uncertainty studies whose bands the table gives (docs/uncertainty.md, "Whole studies").
UNCERTAINTY = {
    "y25": ["--vehicle", "y25_empty", "--vary", "contact.gauge=1.432:1.438",
            "--vary", "contact.friction_coefficient=0.2:0.45", "--vary", "start.amplitude=0.004:0.006",
            "--vary", "contact.normal_damping=5e4:2e5", "--qoi", "linear,nonlinear,onset",
            "--nonlinear-start", "30", "--no-probes", "--speeds", "10:120", "--samples", "16", "--workers", "2"],
    "cooperrider": ["--vehicle", "cooperrider", "--uncertain", "src/railhunt/data/cooperrider_uncertain.toml",
                    "--qoi", "linear,nonlinear,onset", "--samples", "24", "--workers", "2"],
}
#: The paper's values (its §4.1 and §5): the critical speed 61.2 km/h = 17 m/s; the limit cycle of the
#: perturbed runs from 20.9 m/s; their jump to the large cycle, refined to 24.1 m/s [m/s].
PAPER = {"nonlinear_critical_speed_m_s": 17.0, "hunting_onset_m_s": 20.9, "saddle_node_upper_m_s": 24.1,
         "source": "Critical speed and limit cycles in the empty Y25-freight wagon, §4.1 and §5"}


def _railhunt() -> list[str]:
    exe = Path(sys.executable).with_name("railhunt")
    return [str(exe)] if exe.exists() else [shutil.which("railhunt") or "railhunt"]


def _timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=DOCS.parent)
    return time.perf_counter() - t0


def _samples(args: list[str]) -> int:
    return int(args[args.index("--samples") + 1])


def run_commands(out: Path) -> dict:
    """For each vehicle, its uncertainty study into ``out/uq-<name>`` (a new one: an earlier
    output there is removed, since the study resumes from it), then ``critical-speed --bands``
    into ``out/<name>``; return its critical_speed.json with both wall times. Every run is
    computed (``--no-cache``), so that the times are the computations', not the run cache's."""
    numbers = {}
    for name, extra in COMMANDS.items():
        uq = out / f"uq-{name}"
        shutil.rmtree(uq, ignore_errors=True)
        uq_wall = _timed(_railhunt() + ["uncertainty", *UNCERTAINTY[name], "--no-cache", "--no-plots",
                                        "--out", str(uq)])
        wall = _timed(_railhunt() + ["critical-speed", *extra, "--bands", str(uq), "--no-cache",
                                     "--out", str(out / name)])
        numbers[name] = collect(out / name)
        numbers[name].update(command_wall_s=wall, command=" ".join(["railhunt", "critical-speed", *extra]),
                             uncertainty_wall_s=uq_wall, uncertainty_samples=_samples(UNCERTAINTY[name]),
                             uncertainty_command=" ".join(["railhunt", "uncertainty", *UNCERTAINTY[name]]))
    return numbers


def collect(folder: Path) -> dict:
    return json.loads((Path(folder) / "critical_speed.json").read_text(encoding="utf-8"))


def _speed(v, u=None, digits=2) -> str:
    if v is None:
        return "—"
    return f"{v:.{digits}f} ± {u:.{digits}f} m/s" if u else f"{v:.{digits}f} m/s"


def _nonlinear(s: dict) -> str:
    """The nonlinear critical speed with its uncertainty and end bracket (the same for every vehicle)."""
    lo_hi = s.get("nonlinear_bracket_m_s") or [None, None]
    bracket = f" ({lo_hi[0]:.2f}–{lo_hi[1]:.2f})" if None not in lo_hi else ""
    return _speed(s["nonlinear_critical_speed_m_s"], s.get("nonlinear_critical_speed_uncertainty_m_s")) + bracket


def _banded(s: dict, quantity: str, plain: str) -> str:
    """A speed with its band, by the precision rule (critical_speed.json's entry of ``--bands``),
    or ``plain`` where the command had no bands."""
    entry = s.get(quantity)
    return entry["text"] if isinstance(entry, dict) and "band" in entry else plain


def readme_table(numbers: dict) -> str:
    """The README's headline table (markdown), from the numbers file."""
    y, c, p = numbers["y25"], numbers["cooperrider"], numbers["paper"]

    def linear(s):
        return (_banded(s, "linear", _speed(s["linear_critical_speed_m_s"]))
                + f", {s['linear_critical_frequency_hz']:.2f} Hz")

    def onset(s):
        return _banded(s, "onset", _speed(s.get("hunting_onset_m_s"), s.get("hunting_onset_uncertainty_m_s")))

    rows = [
        ("linear critical speed (eigenvalues)", linear(y), "—", linear(c)),
        ("nonlinear critical speed (lowest sustained cycle)", _banded(y, "nonlinear", _nonlinear(y)),
         f"{p['nonlinear_critical_speed_m_s']:g} m/s", _banded(c, "nonlinear", _nonlinear(c))),
        ("onset of hunting, every wheelset perturbed 5 mm", onset(y), f"{p['hunting_onset_m_s']:g} m/s", onset(c)),
        ("second saddle node (jump to the large cycle)",
         _speed(y.get("saddle_node_upper_m_s"), y.get("saddle_node_upper_uncertainty_m_s")), f"{p['saddle_node_upper_m_s']:g} m/s",
         _speed(c.get("saddle_node_upper_m_s"), c.get("saddle_node_upper_uncertainty_m_s"))),
        ("status of the command", y["status"], "", c["status"]),
    ]
    head = "| | empty Y25 wagon (`y25_empty`) | the paper | Cooperrider car (`cooperrider`) |\n|---|---|---|---|\n"
    return head + "".join(f"| {a} | {b} | {p} | {d} |\n" for a, b, p, d in rows)


def run_time_text(numbers: dict) -> str:
    """The README's sentence on the time of ``make run`` (the Y25 command), from the numbers file."""
    y = numbers["y25"]
    return (f"`make run` took {y['command_wall_s']:.0f} s once installed "
            f"({numbers.get('machine', 'the machine of the last `make readme-numbers`')})")


def bands_time_text(numbers: dict) -> str:
    """The README's sentence on the time of the two uncertainty studies behind the bands."""
    y, c = numbers["y25"], numbers["cooperrider"]
    if "uncertainty_wall_s" not in y or "uncertainty_wall_s" not in c:
        return ""
    return (f"the bands' uncertainty studies took {y['uncertainty_wall_s'] / 60:.0f} min (Y25, "
            f"{y['uncertainty_samples']} samples) and {c['uncertainty_wall_s'] / 60:.0f} min (Cooperrider car, {c['uncertainty_samples']} samples)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Regenerate docs/readme_numbers.json")
    ap.add_argument("--out", type=Path, default=Path("out/readme-numbers"), help="where the commands write")
    ap.add_argument("--from", dest="source", type=Path, help="collect DIR/y25 and DIR/cooperrider, run nothing")
    ap.add_argument("--wall", type=float, nargs=2, metavar=("Y25_S", "COOPERRIDER_S"),
                    help="with --from: the measured wall times of the two commands [s]")
    ap.add_argument("--machine", default=None, help="how the machine was when measured (e.g. '2 cores, loaded')")
    ap.add_argument("--table", action="store_true", help="print the README's table and time from the file")
    args = ap.parse_args(argv)
    if args.table:
        numbers = json.loads(NUMBERS.read_text(encoding="utf-8"))
        print(readme_table(numbers))
        print(run_time_text(numbers))
        print(bands_time_text(numbers))
        return 0
    if args.source:
        numbers = {name: collect(args.source / name) for name in COMMANDS}
        for (name, extra), wall in zip(COMMANDS.items(), args.wall or (None, None)):
            numbers[name]["command_wall_s"] = wall
            numbers[name]["command"] = " ".join(["railhunt", "critical-speed", *extra])
    else:
        numbers = run_commands(args.out)
    import os
    numbers["paper"] = PAPER
    numbers["machine"] = args.machine or f"{os.cpu_count()} cores, {platform.machine()}"
    NUMBERS.write_text(json.dumps(numbers, indent=2) + "\n", encoding="utf-8")
    # the README's figure: the Y25 command's cycles followed down to the nonlinear critical speed
    shutil.copyfile((args.source or args.out) / "y25" / "branch_down.png", FIGURE)
    print(f"wrote {NUMBERS}")
    print(readme_table(numbers))
    print(run_time_text(numbers))
    print(bands_time_text(numbers))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
