"""The README's numbers are those of docs/readme_numbers.json (``make readme-numbers`` regenerates it
from ``railhunt uncertainty`` and ``railhunt critical-speed --bands`` on the Y25 wagon and the
Cooperrider car).

The README's headline table and its quoted time of ``make run`` must be exactly what
docs/readme_numbers.py makes of the file; the speeds its Python example claims in comments must be
the file's, to the digits shown (tests/test_readme_example.py checks that the code gives them)."""
import importlib.util
import json
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text(encoding="utf-8")
NUMBERS = json.loads((REPO / "docs" / "readme_numbers.json").read_text(encoding="utf-8"))


def _module():
    spec = importlib.util.spec_from_file_location("readme_numbers", REPO / "docs" / "readme_numbers.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_headline_table_is_the_numbers_file():
    table = _module().readme_table(NUMBERS)
    assert table in README, "README's headline table differs from docs/readme_numbers.json:\n" + table


def test_run_time_is_the_numbers_file():
    assert _module().run_time_text(NUMBERS) in README


def test_bands_time_is_the_numbers_file():
    text = _module().bands_time_text(NUMBERS)
    assert text and text in README


@pytest.mark.parametrize("vehicle", ["y25", "cooperrider"])
@pytest.mark.parametrize("quantity", ["linear", "nonlinear", "onset"])
def test_each_speed_has_its_band(vehicle, quantity):
    # issue 27: the README's critical speeds stand with their 5-95 % bands, by the precision rule
    entry = NUMBERS[vehicle][quantity]
    assert entry["band"][0] is not None and entry["text"] in _module().readme_table(NUMBERS)
    lo, hi = entry["band"][0], entry["band"][1] if entry["band"][1] is not None else float("inf")
    assert lo < hi and "±" not in entry["text"]


def test_the_table_fails_on_a_changed_number():
    # the check above can fail: one number moved by 0.01 m/s gives another table
    changed = json.loads(json.dumps(NUMBERS))
    changed["y25"]["saddle_node_upper_m_s"] += 0.01
    assert _module().readme_table(changed) not in README
    changed = json.loads(json.dumps(NUMBERS))
    changed["cooperrider"]["onset"]["text"] = changed["cooperrider"]["onset"]["text"].replace("66.7", "66.8")
    assert _module().readme_table(changed) not in README


@pytest.mark.parametrize("key", ["linear_critical_speed_m_s", "nonlinear_critical_speed_m_s"])
def test_python_example_claims_are_the_numbers_file(key):
    # README "## Python": "...critical_speed   # 109.0 m/s" (linear) and "# 52.19 m/s" (nonlinear)
    section = README[README.index("## Python"):]
    claims = [float(m) for m in re.findall(r"critical_speed\s+#\s*([\d.]+)\s*m/s", section)]
    assert len(claims) == 2, claims
    claimed = claims[0 if key.startswith("linear") else 1]
    digits = len(str(claimed).split(".")[1])
    assert round(NUMBERS["cooperrider"][key], digits) == pytest.approx(claimed, abs=1e-9)


def test_readme_is_short():
    assert len(README.splitlines()) <= 125
