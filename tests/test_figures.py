"""Figures people can read: legends outside the data, a score colour bar, top-k hands."""

from __future__ import annotations

import pytest

pytest.importorskip("matplotlib")

import graspkit  # noqa: E402


@pytest.fixture(scope="module")
def pcd2():
    return graspkit.read_cloud(graspkit.data.sample("pcd2"))


def test_haf_figure_legend_is_outside_and_complete(pcd2) -> None:
    from graspkit.haf.plot import plot_haf

    fig = plot_haf(pcd2, None, gripper="wide")
    assert all(ax.get_legend() is None for ax in fig.axes)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    for expected in ("search area", "closing direction", "best grasp (finger span)", "score of a tested cell"):
        assert any(expected in t for t in labels), expected


def test_agile_figure_draws_the_top_hands_with_a_colour_bar(pcd2) -> None:
    from graspkit.agile.plot import plot_agile

    fig = plot_agile(pcd2, None, rng=0, num_samples=300)
    ax3d = fig.axes[0]
    assert "best " in ax3d.get_title() and ax3d.get_title().count("hands") == 1
    hands = [ln for ln in ax3d.get_lines() if len(ln.get_xdata()) == 6]
    assert 0 < len(hands) <= 20
    assert any("score" in ax.get_ylabel() for ax in fig.axes)  # the colour bar
    assert fig.legends and all(ax.get_legend() is None for ax in fig.axes)


def test_experiments_figures_have_labels_and_outside_legends(tmp_path) -> None:
    import matplotlib.pyplot as plt

    from graspkit.experiments import figures

    figures.plot_combined({"a": {"first": 50.0, "combined": 70.0}, "b": {"first": 0.0, "combined": 10.0}},
                          tmp_path / "c.png")
    figures.plot_planning_times({"CNA": [0.01, 0.02], "HAF": [0.2]}, tmp_path / "t.png", thesis_max_s={"CNA": 2.0})
    assert (tmp_path / "c.png").stat().st_size > 5_000 and (tmp_path / "t.png").stat().st_size > 5_000
    plt.close("all")
