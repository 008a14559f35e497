"""A small centroid trial run shared by the trial and report tests."""

from __future__ import annotations

import pytest

from graspkit.evaluate import TrialResults, isolated_trials

ITEMS = ["composition_book", "mesh_cup"]


@pytest.fixture(scope="session")
def centroid_run() -> TrialResults:
    """Centroid + vacuum on two items, two attempts each (seed 7)."""
    return isolated_trials("centroid", ITEMS, "vacuum", attempts=2, rng=7, progress=False)
