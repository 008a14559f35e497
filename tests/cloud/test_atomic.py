"""The package's atomic .npz writer, used by every model file."""

from __future__ import annotations

import numpy as np
import pytest

from graspkit.cloud import _fileio
from graspkit.cloud import io as gio


def test_atomic_savez_round_trip_and_suffix(tmp_path) -> None:
    p = gio.atomic_savez(tmp_path / "model", a=np.arange(3))
    assert p.name == "model.npz"
    with np.load(p, allow_pickle=False) as z:
        np.testing.assert_array_equal(z["a"], [0, 1, 2])


def test_atomic_savez_interrupted_keeps_old_file(tmp_path, monkeypatch) -> None:
    p = tmp_path / "m.npz"
    gio.atomic_savez(p, a=np.zeros(2))
    before = p.read_bytes()

    def boom(fh, chunk):
        raise OSError("disk full")

    monkeypatch.setattr(_fileio, "_write_chunk", boom)
    with pytest.raises(OSError):
        gio.atomic_savez(p, a=np.ones(5))
    assert p.read_bytes() == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["m.npz"]


def test_planners_reject_a_zero_up() -> None:
    from graspkit.errors import InvalidParameterError
    from graspkit.haf import run_haf

    with pytest.raises(InvalidParameterError, match="up"):
        run_haf(np.random.default_rng(0).uniform(0, 0.1, (200, 3)), up=(0, 0, 0))
