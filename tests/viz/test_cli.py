"""``graspkit info/plan/view`` on bags, with JSON lines, PoseArray bags and scene export."""

from __future__ import annotations

import json

import numpy as np
import pytest

import graspkit
from graspkit.cli import main
from graspkit.cloud._bag_write import write_bag

T0 = 1_700_000_000_000_000_000


@pytest.fixture(scope="module")
def bag(real_data, tmp_path_factory):
    cloud = graspkit.read_cloud(real_data / "clouds/haf/pcd2.pcd")
    path = tmp_path_factory.mktemp("bags") / "scene.mcap"
    recs = [("/camera/depth/points", T0 + i * 10**8, cloud) for i in range(3)] + [("/other/points", T0, cloud)]
    return write_bag(path, recs, frame_id="camera_link")


def test_info_lists_cloud_topics(bag, capsys):
    assert main(["info", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "/camera/depth/points" in out and "/other/points" in out and "camera_link" in out
    line = next(ln for ln in out.splitlines() if ln.startswith("/camera/depth/points"))
    assert line.split()[1] == "3"


def test_plan_one_message(bag, capsys):
    assert main(["plan", str(bag), "--topic", "/camera/depth/points", "--index", "2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["info"]["frame_id"] == "camera_link"
    assert data["info"]["stamp"] == {"sec": T0 // 10**9, "nanosec": 2 * 10**8}


def test_plan_all_to_jsonl_and_a_pose_array_bag(bag, tmp_path, capsys):
    out, bag_out = tmp_path / "grasps.jsonl", tmp_path / "grasps.mcap"
    assert main(["plan", str(bag), "--topic", "/camera/depth/points", "--all", "--out", str(out),
                 "--bag-out", str(bag_out)]) == 0
    assert "3 cloud(s)" in capsys.readouterr().out
    lines = [json.loads(ln) for ln in out.read_text().splitlines()]
    assert [r["index"] for r in lines] == [0, 1, 2] and all(r["frame_id"] == "camera_link" for r in lines)
    ref = graspkit.plan_grasps(graspkit.read_cloud(bag, topic="/camera/depth/points"), rng=0)
    np.testing.assert_allclose([g["position"] for g in lines[0]["grasps"]], ref.positions)
    # read the PoseArrays back with rosbags itself
    from rosbags.rosbag2.storage_mcap import McapReader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    reader = McapReader(bag_out)
    reader.open()
    try:
        msgs = [(t, store.deserialize_cdr(raw, c.msgtype)) for c, t, raw in reader.messages(reader.connections)]
    finally:
        reader.close()
    assert [t for t, _ in msgs] == [T0, T0 + 10**8, T0 + 2 * 10**8]
    first = msgs[0][1]
    assert first.header.frame_id == "camera_link" and len(first.poses) == len(ref)
    q = first.poses[0].orientation
    np.testing.assert_allclose([q.x, q.y, q.z, q.w], ref.quats_xyzw[0])


def test_plan_export_and_errors(bag, tmp_path, capsys, real_data):
    scene = tmp_path / "scene.glb"
    assert main(["plan", str(bag), "--topic", "/other/points", "--export", str(scene), "--tote", "tote"]) == 0
    assert scene.stat().st_size > 1000
    assert main(["plan", str(bag)]) == 2
    assert "2 PointCloud2 topics" in capsys.readouterr().err
    assert main(["plan", str(real_data / "clouds/haf/pcd2.pcd"), "--topic", "/x"]) == 2
    assert "apply to ROS bags" in capsys.readouterr().err


def test_view_serves_and_stops(bag, capsys):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    assert main(["view", str(bag), "--topic", "/other/points", "--port", str(port), "--serve-seconds", "0"]) == 0
    assert f"http://127.0.0.1:{port}" in capsys.readouterr().out
