"""Start-up of the command line (issue 26, item 6): what a command costs around its own work.

Figures, each from ``--repeat`` runs in fresh processes (the runs of the source trees given are
interleaved, so that a load on the machine falls on all of them alike): the median wall time, the
shortest, and the median CPU time of the process (user + system, its threads included; on a busy
machine the wall time grows with the load, the CPU time much less):

* ``import railhunt`` and ``import railhunt.cli`` inside the process (wall only) [s];
* ``railhunt --help`` [s] (target 0.3 s);
* the one-line error of a bad vehicle file, ``railhunt simulate --vehicle bad.toml --out x``, with
  an unknown key and with a negative mass [s] (target 0.5 s); the exit code must be 2;
* the overhead of ``railhunt simulate --duration 1`` around its integration: the command's time
  minus the integration's own wall time (``wall_s`` of its summary.json), warm caches [s] (target
  1 s); for the Y25 wagon with its figures, without them (``--no-plots``), and for ``--vehicle
  wickens_wheelset``;
* with ``--cold``: the same ``simulate --duration 1`` with nothing cached (a fresh
  ``NUMBA_CACHE_DIR`` and ``RAILHUNT_CACHE``: every kernel compiled, the contact table built) and
  then again, warm from those caches.

Run: ``python benchmarks/startup.py --src ../old/src --src src`` (one column per source tree,
put first on ``PYTHONPATH``; default: this checkout's ``src``). A benchmark, not a test: the
figures depend on the machine and its load.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
CLI = "from railhunt.cli import main; main()"
HEAVY = ("matplotlib", "xarray", "dask", "scipy", "numba", "railhunt.report.page")
TARGETS = {"railhunt --help": 0.3, "bad vehicle file (unknown key): error": 0.5,
           "bad vehicle file (negative mass): error": 0.5, "simulate Y25: overhead": 1.0,
           "simulate Y25 --no-plots: overhead": 1.0, "simulate --vehicle wickens_wheelset: overhead": 1.0}


def _env(src: Path, **extra) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(src) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.update(extra)
    return env


class Timed:
    """A finished process: its ``wall`` and ``cpu`` (user + system) times [s], exit code and output."""

    def __init__(self, cmd: list[str], env: dict):
        with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
            t0 = time.perf_counter()
            proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=err, text=True)
            _, status, usage = os.wait4(proc.pid, 0)
            self.wall = time.perf_counter() - t0
            proc.returncode = self.returncode = os.waitstatus_to_exitcode(status)
            self.cpu = usage.ru_utime + usage.ru_stime
            out.seek(0)
            err.seek(0)
            self.stdout, self.stderr = out.read(), err.read()


def _run(src: Path, args: list[str], **env) -> Timed:
    return Timed([sys.executable, "-c", CLI, *args], _env(src, **env))


def _in_process(src: Path, module: str) -> float:
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    out = subprocess.run([sys.executable, "-c", code], env=_env(src), capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


def _heavy_after_cli(src: Path) -> str:
    code = f"import sys, railhunt.cli; print(','.join(m for m in {HEAVY!r} if m in sys.modules) or 'none')"
    return subprocess.run([sys.executable, "-c", code], env=_env(src), capture_output=True, text=True).stdout.strip()


def _bad_files(where: Path) -> dict[str, Path]:
    """Two bad copies of the built-in Wickens wheelset: an unknown key, a negative mass."""
    good = (HERE / "src/railhunt/data/vehicles/wickens_wheelset.toml").read_text()
    files = {"unknown key": good.replace('name = "wheelset1"\n', 'name = "wheelset1"\nbogus_key = 3\n', 1),
             "negative mass": good.replace("mass = { value = 1380.0", "mass = { value = -1380.0", 1)}
    out = {}
    for what, text in files.items():
        assert text != good, what
        out[what] = where / f"bad_{what.replace(' ', '_')}.toml"
        out[what].write_text(text)
    return out


def _error_run(src: Path, bad: Path, out: Path) -> Timed:
    run = _run(src, ["simulate", "--vehicle", str(bad), "--out", str(out)])
    lines = run.stderr.strip().splitlines()
    if run.returncode != 2 or len(lines) != 1 or not lines[0].startswith("railhunt: error:"):
        raise SystemExit(f"{src}: {bad.name}: exit {run.returncode}, stderr {run.stderr!r}")
    return run


def _simulate(src: Path, out: Path, extra: list[str], **env) -> tuple[Timed, float]:
    """The run of ``simulate --duration 1`` and its integration's own wall time [s]."""
    shutil.rmtree(out, ignore_errors=True)
    run = _run(src, ["simulate", "--duration", "1", "--out", str(out), *extra], **env)
    if run.returncode != 0:
        raise SystemExit(f"{src}: simulate {' '.join(extra)} failed ({run.returncode}): {run.stderr[-2000:]}")
    return run, float(json.loads((out / "summary.json").read_text())["wall_s"])


def measure(srcs: list[Path], repeat: int, cold: bool):
    """figure → per source tree: [(wall, cpu), ...] of its runs; and the text figures."""
    rows: dict[str, list[list[tuple[float, float]]]] = {}
    texts = {"heavy modules after import railhunt.cli": [_heavy_after_cli(s) for s in srcs]}

    def add(name, k, wall, cpu=math.nan):
        rows.setdefault(name, [[] for _ in srcs])[k].append((wall, cpu))

    with tempfile.TemporaryDirectory(prefix="railhunt-startup-") as tmp:
        tmp = Path(tmp)
        bad = _bad_files(tmp)
        for s in srcs:                          # warm: the numba cache and the contact table
            _simulate(s, tmp / "warm", [])
            _simulate(s, tmp / "warm", ["--vehicle", "wickens_wheelset", "--no-plots"])
        for _ in range(repeat):
            for k, s in enumerate(srcs):
                add("import railhunt (in process)", k, _in_process(s, "railhunt"))
                add("import railhunt.cli (in process)", k, _in_process(s, "railhunt.cli"))
                run = _run(s, ["--help"])
                add("railhunt --help", k, run.wall, run.cpu)
                for what, path in bad.items():
                    run = _error_run(s, path, tmp / "x")
                    add(f"bad vehicle file ({what}): error", k, run.wall, run.cpu)
        for _ in range(max(3, repeat // 2)):
            for k, s in enumerate(srcs):
                for label, extra in (("Y25", []), ("Y25 --no-plots", ["--no-plots"]),
                                     ("--vehicle wickens_wheelset", ["--vehicle", "wickens_wheelset"])):
                    run, integration = _simulate(s, tmp / "sim", extra)
                    add(f"simulate {label}: overhead", k, run.wall - integration, run.cpu - integration)
                    add(f"simulate {label}: wall", k, run.wall, run.cpu)
                    add(f"simulate {label}: integration", k, integration)
        if cold:
            for k, s in enumerate(srcs):
                caches = {"NUMBA_CACHE_DIR": str(tmp / f"numba{k}"), "RAILHUNT_CACHE": str(tmp / f"tables{k}")}
                for label in ("cold", "warm"):
                    run, integration = _simulate(s, tmp / "sim", [], **caches)
                    add(f"simulate Y25 {label} (fresh caches): wall", k, run.wall, run.cpu)
                    add(f"simulate Y25 {label} (fresh caches): integration", k, integration)
    return rows, texts


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--src", action="append", type=Path, help="source tree (…/src), repeatable")
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (simulate: max(3, repeat // 2))")
    ap.add_argument("--cold", action="store_true", help="also time simulate with nothing cached (compiles: minutes)")
    a = ap.parse_args()
    srcs = [s.resolve() for s in (a.src or [HERE / "src"])]
    load0 = os.getloadavg()
    rows, texts = measure(srcs, a.repeat, a.cold)

    width = max(len(n) for n in [*rows, *texts]) + 2
    cw = max(32, *(len(str(s)) for s in srcs)) + 2
    print(f"{'[s]: wall median (shortest) cpu median':{width}}{'target':>7}" + "".join(f"{str(s):>{cw}}" for s in srcs))
    for name, per in rows.items():
        t = TARGETS.get(name)
        cells = []
        for runs in per:
            walls, cpus = [w for w, _ in runs], [c for _, c in runs if not math.isnan(c)]
            med = statistics.median(walls)
            mark = "" if t is None else ("  ok" if med <= t else "  MISS")
            cells.append(f"{med:.3f} ({min(walls):.3f})" + (f" {statistics.median(cpus):.3f}" if cpus else "") + mark)
        print(f"{name:{width}}{'' if t is None else f'{t:g}':>7}" + "".join(f"{c:>{cw}}" for c in cells))
    for name, vals in texts.items():
        print(f"{name:{width}}{'':>7}" + "".join(f"{v:>{cw}}" for v in vals))
    load1 = os.getloadavg()
    print(f"({a.repeat} runs each, simulate {max(3, a.repeat // 2)}; {sys.executable}; {os.cpu_count()} cores; "
          f"1-min load average {load0[0]:.2f} at the start, {load1[0]:.2f} at the end; ok/MISS: the median wall "
          "time against the target)")


if __name__ == "__main__":
    main()
