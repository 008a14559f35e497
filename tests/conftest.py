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
