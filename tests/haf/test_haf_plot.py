"""The HAF figure (thesis Fig. 3.4) renders, and the CLI reaches it."""

from __future__ import annotations

import pytest

pytest.importorskip("matplotlib")

from graspkit.cli import main  # noqa: E402
from graspkit.haf import plot, run_haf  # noqa: E402
from graspkit.haf.synthetic import box, height_field_cloud  # noqa: E402


def test_plot_writes_png(tmp_path) -> None:
    pts = height_field_cloud([box((0.0, 0.0), (0.15, 0.02, 0.04), 0.3)], table=False, rng=0)
    out = tmp_path / "haf.png"
    fig = plot(pts, out, gripper="pincher")
    assert out.is_file() and out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(fig.axes) >= 2


def test_plot_of_empty_result(tmp_path) -> None:
    pts = height_field_cloud([box((0.0, 0.0), (0.10, 0.10, 0.06))], table=False, rng=1)
    res = run_haf(pts, gripper="pincher")
    out = tmp_path / "empty.png"
    from graspkit.haf.plot import plot_haf

    plot_haf(pts, out, gripper="pincher", result=res)
    assert out.is_file()


def test_cli_plan_with_plot(real_data, tmp_path, capsys) -> None:
    out = tmp_path / "cli.png"
    rc = main(["plan", str(real_data / "clouds" / "haf" / "pcd2.pcd"), "--method", "haf", "--plot", str(out)])
    assert rc == 0
    assert out.is_file()
    assert "haf / pincher" in capsys.readouterr().out
