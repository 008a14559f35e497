"""Shared test fixtures.

The real clouds, the ARC'17 depth capture and the item catalog the tests read travel with the
project in ``tests/data`` (see ``tests/data/README.md`` for their sources and licences).  Set
``GRASPKIT_DATA`` to another folder with the same layout to run the tests on it instead.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

BUNDLED_DATA = Path(__file__).resolve().parent / "data"


def real_data_folder() -> Path:
    """The real-data folder: ``$GRASPKIT_DATA`` if set, else the bundled ``tests/data``."""
    env = os.environ.get("GRASPKIT_DATA")
    folder = Path(env).expanduser().resolve() if env else BUNDLED_DATA
    if not folder.is_dir():
        raise RuntimeError(f"GRASPKIT_DATA={env!r} is not a folder")
    return folder


@pytest.fixture(scope="session")
def real_data() -> Path:
    """Path of the real data folder (clouds/, rgbd/, arc2017_items/items.json)."""
    return real_data_folder()


# Fuzz profiles of the reader and planner-input fuzz tests (tests/cloud/test_io_fuzz.py,
# tests/test_planner_fuzz.py): "fast" (seeded, 50 cases per test) in every run, "nightly"
# (10,000 cases per test, fresh random cases) with GRASPKIT_FUZZ=nightly.
from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile("fast", max_examples=50, derandomize=True, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.register_profile("nightly", max_examples=10_000, derandomize=False, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
if os.environ.get("GRASPKIT_FUZZ", "fast") not in ("fast", "nightly"):
    raise RuntimeError(f"GRASPKIT_FUZZ={os.environ['GRASPKIT_FUZZ']!r}: use 'fast' (the default) or 'nightly'")
