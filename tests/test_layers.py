"""The package's layers (README "What it does"): a lower layer never imports a higher one at
module level, and only plots/, report/ and the command line draw (import matplotlib). Imports
inside a function (a result's ``.plot()`` reaching its figure) are the allowed way up."""
import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "railhunt"
FORBIDDEN = {
    "profiles": {"contact", "vehicle", "solver", "dynamics", "studies", "plots", "report", "cli", "cli_vehicle"},
    "contact": {"vehicle", "solver", "dynamics", "studies", "plots", "report", "cli", "cli_vehicle"},
    "solver": {"vehicle", "dynamics", "studies", "plots", "report", "cli", "cli_vehicle"},
    "vehicle": {"dynamics", "studies", "plots", "report", "cli", "cli_vehicle"},
    "dynamics": {"vehicle", "studies", "plots", "report", "cli", "cli_vehicle"},
    "studies": {"plots", "report", "cli", "cli_vehicle"},
}
DRAWING = {"plots", "report", "cli.py", "cli_vehicle.py"}


def _top_level_imports(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for node in tree.body:
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.append(node.module)
            if node.module == "railhunt":
                out += [f"railhunt.{a.name}" for a in node.names]
    return out


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_lower_layers_do_not_import_higher_ones(layer):
    for path in sorted((SRC / layer).rglob("*.py")):
        for mod in _top_level_imports(path):
            parts = mod.split(".")
            if parts[0] == "railhunt" and len(parts) > 1:
                assert parts[1] not in FORBIDDEN[layer], f"{path.relative_to(SRC)} imports {mod}"


def test_only_the_presentation_layers_draw():
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC)
        if rel.parts[0] in DRAWING:
            continue
        for mod in _top_level_imports(path):
            assert not mod.startswith("matplotlib"), f"{rel} imports {mod}"
