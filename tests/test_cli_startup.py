"""Start-up of the command line (issue 26, item 6): the package and the CLI module import none of
the heavy modules, and a bad vehicle file is refused before any of them is imported.

Structural tests (what a fresh process has imported), not timings: ``benchmarks/startup.py``
measures the times against the targets.
"""
import json
import subprocess
import sys

import pytest

from railhunt.vehicle.description import description_path

#: Modules whose import costs tenths of a second to seconds (or compiles kernels).
HEAVY = ("matplotlib", "xarray", "dask", "distributed", "scipy", "numba", "pandas", "h5py",
         "railhunt.report.page", "railhunt.report.seed", "railhunt.vehicle.kernel", "railhunt.vehicle.model", "railhunt.studies.simulate")

_PROBE = """
import json, sys
try:
{body}
finally:
    print(json.dumps(sorted(m for m in {heavy!r} if m in sys.modules)))
"""


def _heavy_imported(body: str, *args):
    """Run ``body`` in a fresh interpreter; (the heavy modules it imported, the process)."""
    code = _PROBE.format(body="\n".join("    " + line for line in body.splitlines()), heavy=HEAVY)
    proc = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, timeout=120)
    return json.loads(proc.stdout.strip().splitlines()[-1]), proc


@pytest.mark.parametrize("module", ["railhunt", "railhunt.cli"])
def test_import_is_light(module):
    heavy, proc = _heavy_imported(f"import {module}")
    assert proc.returncode == 0, proc.stderr
    assert heavy == [], f"import {module} imports {heavy}"


def test_help_is_light():
    heavy, proc = _heavy_imported("from railhunt.cli import main\nmain(sys.argv[1:])", "--help")
    assert proc.returncode == 0, proc.stderr
    assert "simulate" in proc.stdout and "report" in proc.stdout
    assert heavy == [], f"railhunt --help imports {heavy}"


UNKNOWN_KEY = (('name = "wheelset1"\n', 'name = "wheelset1"\nbogus_key = 3\n'), ["unknown key 'bogus_key'"])
NEGATIVE_MASS = (("mass = { value = 1380.0", "mass = { value = -1380.0"), ["mass must be positive"])


@pytest.mark.parametrize("command, change, words", [
    ("simulate", *UNKNOWN_KEY), ("simulate", *NEGATIVE_MASS),
    *[(command, *NEGATIVE_MASS) for command in ("sweep", "critical-speed", "report", "continue")],
])
def test_bad_vehicle_file_is_refused_before_heavy_work(tmp_path, command, change, words):
    """``railhunt COMMAND --vehicle bad.toml``: exit code 2 and one line, before the kernels,
    the studies or the plotting are imported."""
    text = description_path("wickens_wheelset").read_text()
    assert change[0] in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(change[0], change[1], 1))
    heavy, proc = _heavy_imported("from railhunt.cli import main\nmain(sys.argv[1:])",
                                  command, "--vehicle", bad, "--out", tmp_path / "out")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("railhunt: error: "), proc.stderr
    for w in words:
        assert w in lines[0], lines[0]
    assert heavy == [], f"a bad vehicle file is refused only after importing {heavy}"


def test_bad_parameter_file_is_refused_before_heavy_work(tmp_path):
    """The Y25's ``railhunt simulate --params bad.toml`` (an unknown key): exit code 2 and one
    line, before the kernels are imported."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[primary]\nbogus = 1\n")
    heavy, proc = _heavy_imported("from railhunt.cli import main\nmain(sys.argv[1:])",
                                  "simulate", "--params", bad, "--out", tmp_path / "out")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "unknown parameter key 'primary.bogus'" in lines[0], proc.stderr
    assert heavy == [], f"a bad parameter file is refused only after importing {heavy}"


def test_report_sections_have_one_definition():
    """The CLI's help reads the report's sections from the light module that the report uses."""
    from railhunt.report import builder, sections

    assert builder.SECTIONS is sections.SECTIONS


_CACHE_STATS = """
from numba.core.registry import CPUDispatcher
hits = misses = 0
for name, mod in list(sys.modules.items()):
    if name.startswith("railhunt"):
        for value in vars(mod).values():
            if isinstance(value, CPUDispatcher):
                hits += sum(value.stats.cache_hits.values())
                misses += sum(value.stats.cache_misses.values())
print(json.dumps({"hits": hits, "misses": misses}))
"""


@pytest.mark.slow
def test_warm_up_fills_the_caches_that_simulate_loads(tmp_path):
    """``railhunt warm-up`` on empty caches compiles; ``railhunt simulate`` in a new process then
    loads every kernel and integrator from the cache (numba's own hit and miss counts)."""
    import os

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"), RAILHUNT_CACHE=str(tmp_path / "tables"))
    cli = "from railhunt.cli import main\nmain(sys.argv[1:])"
    warm = subprocess.run([sys.executable, "-c", "import sys\n" + cli, "warm-up"], capture_output=True, text=True,
                          env=env, timeout=1800)
    assert warm.returncode == 0, warm.stderr
    assert any((tmp_path / "numba").rglob("*.nbi")) and any((tmp_path / "tables").iterdir())
    for args in (["simulate", "--duration", "0.05", "--no-plots"], ["simulate", "--vehicle", "wickens_wheelset",
                                                                      "--duration", "0.05", "--no-plots"]):
        code = "import json, sys\ntry:\n    " + cli.replace("\n", "\n    ") + "\nexcept SystemExit as exc:\n" \
               "    assert not exc.code, exc.code\n" + _CACHE_STATS
        proc = subprocess.run([sys.executable, "-c", code, *args, "--out", str(tmp_path / "out")], capture_output=True,
                              text=True, env=env, timeout=600)
        assert proc.returncode == 0, proc.stderr
        stats = json.loads(proc.stdout.strip().splitlines()[-1])
        assert stats["hits"] > 0 and stats["misses"] == 0, (args, stats)
