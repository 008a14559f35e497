"""Tests of graspkit/cna/plot.py and the ``graspkit plan --plot`` route to it."""

from __future__ import annotations

import numpy as np
import pytest
from .conftest import sample_box

pytest.importorskip("matplotlib")

import graspkit.cna  # noqa: E402
from graspkit.cli import main  # noqa: E402


def test_plot_writes_a_figure(tmp_path):
    pts = sample_box((0.0, 0.0, 0.015), (0.2, 0.15, 0.03), n=4000, rng=0)
    out = tmp_path / "cna.png"
    fig = graspkit.cna.plot(pts, out, rng=0)
    assert out.stat().st_size > 20_000
    axes = fig.get_axes()
    assert len(axes) == 2
    assert axes[1].get_legend() is None  # the legend is the figure's, outside the axes
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("plane" in t for t in labels) and any("centroid" in t for t in labels)
    assert any("approach" in t for t in labels)


def test_plot_of_a_cloud_without_grasp_still_renders(tmp_path):
    wall = np.column_stack([np.zeros(2000), np.random.default_rng(0).uniform(-0.1, 0.1, (2000, 2))])
    fig = graspkit.cna.plot(wall, tmp_path / "none.png", rng=0)
    assert "no grasp" in fig.get_axes()[1].get_title()


def test_cli_plan_with_plot(real_data, tmp_path, capsys):
    out = tmp_path / "pcd2.png"
    code = main(["plan", str(real_data / "clouds" / "haf" / "pcd2.pcd"), "--method", "cna", "--plot", str(out),
                 "--param", "scoring=thesis"])
    assert code == 0 and out.stat().st_size > 20_000
    assert "cna / vacuum" in capsys.readouterr().out
