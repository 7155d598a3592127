import os
from pathlib import Path

import pytest

# the run cache (railhunt.solver.run_cache) stays off in the tests, so that every test computes
# what it checks; tests/test_run_cache.py switches it on in a temporary directory
os.environ.setdefault("RAILHUNT_NO_CACHE", "1")
import railhunt  # noqa: E402,F401  (before numpy: its BLAS threads, railhunt/__init__.py)

REPO = Path(__file__).resolve().parents[1]
REFERENCE = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    """Reference data of the tests (standards and benchmark files, each with its source in its header)."""
    if not REFERENCE.is_dir():
        pytest.fail(f"reference data not found at {REFERENCE}")
    return REFERENCE
