"""PointCloud2 from ROS bags: every storage, every layout, read back equal to the PCD reader."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import graspkit
from graspkit.cloud._bag import BagCloud, bag_topics, decode_pointcloud2, iter_bag_clouds, read_bag_cloud
from graspkit.cloud._bag_write import pointcloud2_layout, write_bag
from graspkit.errors import CloudFormatError, InvalidParameterError

import rosbags  # noqa: E402,F401  (a test dependency: missing, the module fails to import)

CLOUDS = {
    "pcd2": "clouds/haf/pcd2.pcd",
    "krylon": "clouds/gpd/krylon.pcd",
    "test0": "clouds/pcl/test0.pcd",  # organized 640 x 480 with NaN, rgba and label
    "table1": "clouds/haf/table1_mult_obj_rcs_1428580506606673.pcd",
}
T0 = 1_700_000_000_250_000_000  # ns


@pytest.fixture(scope="module")
def pcd(real_data):
    return {k: graspkit.read_cloud(real_data / v) for k, v in CLOUDS.items()}


def _same(a, b) -> None:
    assert (a.width, a.height) == (b.width, b.height)
    np.testing.assert_array_equal(a.points, b.points)  # NaN positions equal too
    assert set(a.fields) == set(b.fields)
    for k in b.fields:
        assert a.fields[k].dtype == b.fields[k].dtype, k
        np.testing.assert_array_equal(a.fields[k], b.fields[k])


# (cloud, file name, layout options): every storage, float32 and float64, organized and not,
# padded point_step, big-endian.
CASES = [
    ("pcd2", "a.bag", {}),
    ("pcd2", "a.mcap", {"coords_dtype": "float64"}),
    ("pcd2", "folder", {"big_endian": True}),
    ("krylon", "a.db3", {"pad_bytes": 7}),
    ("krylon", "a.bag", {"big_endian": True, "coords_dtype": "float64", "pad_bytes": 3}),
    ("test0", "a.mcap", {"pad_bytes": 4}),
    ("test0", "a.bag", {"big_endian": True}),
    ("test0", "a.db3", {"coords_dtype": "float64"}),
    ("table1", "folder", {"coords_dtype": "float64", "pad_bytes": 8}),
    ("table1", "a.mcap", {"big_endian": True}),
]


@pytest.mark.parametrize("name,fname,opts", CASES, ids=[f"{c}-{f}-{'-'.join(f'{k}={v}' for k, v in o.items())}" for c, f, o in CASES])
def test_bag_reads_back_as_the_pcd(pcd, tmp_path, name, fname, opts):
    ref = pcd[name]
    path = write_bag(tmp_path / fname, [("/camera/depth/points", T0 + i, ref) for i in range(2)], frame_id="camera_link", **opts)
    cloud = graspkit.read_cloud(path, index=1)
    assert isinstance(cloud, BagCloud)
    _same(cloud, ref)
    assert cloud.frame_id == "camera_link" and cloud.stamp_ns == T0 + 1 and cloud.index == 1
    assert cloud.header == {"frame_id": "camera_link", "stamp": {"sec": T0 // 10**9, "nanosec": T0 % 10**9 + 1}}


def test_pointcloud2_layout_has_the_padding_and_byte_order(pcd):
    fields, step, data = pointcloud2_layout(pcd["krylon"], coords_dtype="float64", big_endian=True, pad_bytes=5)
    assert [f[0] for f in fields] == ["x", "y", "z", "rgb"] and step == 3 * 8 + 4 + 5
    assert data.shape == (len(pcd["krylon"]), step)
    x = data[:, :8].copy().view(">f8").ravel()
    np.testing.assert_array_equal(x, pcd["krylon"].points[:, 0])


@pytest.mark.parametrize("method,gripper", [("cna", "vacuum"), ("haf", "wide")])
def test_grasps_from_the_bag_equal_those_from_the_pcd(pcd, tmp_path, method, gripper):
    ref = pcd["pcd2"]
    path = write_bag(tmp_path / "p.mcap", [("/points", T0, ref)], frame_id="base", big_endian=True, pad_bytes=4)
    a = graspkit.plan_grasps(graspkit.read_cloud(path), method=method, gripper=gripper, rng=0)
    b = graspkit.plan_grasps(ref, method=method, gripper=gripper, rng=0)
    assert len(a) == len(b) > 0
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.scores, b.scores)
    assert a.info["frame_id"] == "base" and a.info["stamp"] == {"sec": T0 // 10**9, "nanosec": T0 % 10**9}
    assert "frame_id" not in b.info
    pa = a.to_pose_array()
    assert pa["header"] == {"frame_id": "base", "stamp": a.info["stamp"]} and len(pa["poses"]) == len(a)


def test_grasps_on_an_organized_bag_cloud_equal_the_pcd(pcd, tmp_path):
    ref = pcd["table1"]
    path = write_bag(tmp_path / "t.db3", [("/points", T0, ref)], pad_bytes=2)
    a = graspkit.plan_grasps(graspkit.read_cloud(path), method="cna", rng=0)
    b = graspkit.plan_grasps(ref, method="cna", rng=0)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.scores, b.scores)


def test_topics_counts_and_frames(pcd, tmp_path):
    recs = [("/a/points", T0 + i, pcd["pcd2"]) for i in range(3)] + [("/b/points", T0 + 5, pcd["krylon"])]
    path = write_bag(tmp_path / "two.bag", recs, frame_id="cam")
    rows = bag_topics(path)
    assert [(r["topic"], r["count"], r["frame_ids"]) for r in rows] == [("/a/points", 3, ["cam"]), ("/b/points", 1, ["cam"])]
    with pytest.raises(CloudFormatError, match=r"2 PointCloud2 topics.*'/a/points', '/b/points'"):
        graspkit.read_cloud(path)
    assert [c.index for c in iter_bag_clouds(path, "/a/points")] == [0, 1, 2]
    assert read_bag_cloud(path, "/a/points", -1).stamp_ns == T0 + 2
    with pytest.raises(InvalidParameterError, match=r"index 3 is out of range.*3 message.*valid -3..2"):
        graspkit.read_cloud(path, topic="/a/points", index=3)
    with pytest.raises(CloudFormatError, match=r"no PointCloud2 topic '/c'.*'/a/points'"):
        graspkit.read_cloud(path, topic="/c")


def test_a_bag_without_clouds_raises(tmp_path):
    g = graspkit.Grasps.from_poses(np.eye(4)[None], scores=[1.0])
    path = write_bag(tmp_path / "poses.mcap", [("/grasps", T0, g.to_pose_array("base", T0))])
    with pytest.raises(CloudFormatError, match=r"no sensor_msgs/msg/PointCloud2 topic.*/grasps \(geometry_msgs/msg/PoseArray\)"):
        graspkit.read_cloud(path)


@pytest.mark.parametrize("fname", ["a.bag", "a.mcap", "a.db3"])
def test_a_truncated_bag_raises(pcd, tmp_path, fname):
    path = write_bag(tmp_path / fname, [("/points", T0 + i, pcd["krylon"]) for i in range(3)])
    raw = path.read_bytes()
    cut = tmp_path / f"cut_{fname}"
    cut.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(CloudFormatError, match=r"cut_a\.(bag|mcap|db3)"):
        graspkit.read_cloud(cut, index=2)


def _message(**changes):
    x = np.arange(12, dtype="<f4")
    msg = dict(height=1, width=4, is_bigendian=False, point_step=12, row_step=48, data=x.view(np.uint8),
               fields=[SimpleNamespace(name=a, offset=4 * i, datatype=7, count=1) for i, a in enumerate("xyz")])
    msg.update(changes)
    return SimpleNamespace(**msg)


def test_decode_checks_the_field_sizes():
    pts, _, w, h = decode_pointcloud2(_message())
    np.testing.assert_array_equal(pts, np.arange(12.0).reshape(4, 3))
    wide_z = [SimpleNamespace(name="x", offset=0, datatype=7, count=1), SimpleNamespace(name="y", offset=4, datatype=7, count=1),
              SimpleNamespace(name="z", offset=8, datatype=8, count=1)]
    with pytest.raises(CloudFormatError, match=r"field 'z' \(f8 x 1 at offset 8\) runs past point_step 12"):
        decode_pointcloud2(_message(fields=wide_z))
    with pytest.raises(CloudFormatError, match=r"data has 44 bytes.*needs 48"):
        decode_pointcloud2(_message(data=np.zeros(44, np.uint8)))
    with pytest.raises(CloudFormatError, match=r"row_step 40 is shorter than width x point_step = 48"):
        decode_pointcloud2(_message(row_step=40))
    ints = [SimpleNamespace(name=a, offset=4 * i, datatype=5, count=1) for i, a in enumerate("xyz")]
    with pytest.raises(CloudFormatError, match=r"field 'x' must be one FLOAT32 or FLOAT64"):
        decode_pointcloud2(_message(fields=ints))
    with pytest.raises(CloudFormatError, match=r"datatype 9 \(valid: 1..8"):
        decode_pointcloud2(_message(fields=[SimpleNamespace(name="x", offset=0, datatype=9, count=1)]))
    with pytest.raises(CloudFormatError, match=r"no field\(s\) \['z'\]"):
        decode_pointcloud2(_message(fields=ints[:0] + [SimpleNamespace(name=a, offset=4 * i, datatype=7, count=1) for i, a in enumerate("xy")]))


def test_a_bag_message_with_wrong_field_sizes_raises(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    fields = [T["sensor_msgs/msg/PointField"](name=a, offset=4 * i, datatype=8, count=1) for i, a in enumerate("xyz")]
    msg = T["sensor_msgs/msg/PointCloud2"](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="cam"),
        height=1, width=4, fields=fields, is_bigendian=False, point_step=12, row_step=48,
        data=np.zeros(48, np.uint8), is_dense=True)
    with Writer(tmp_path / "bad", version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        conn = w.add_connection("/points", "sensor_msgs/msg/PointCloud2", typestore=store)
        w.write(conn, 1, store.serialize_cdr(msg, "sensor_msgs/msg/PointCloud2"))
    with pytest.raises(CloudFormatError, match=r"bad /points\[0\]: field 'z' \(f8 x 1 at offset 8\) runs past point_step 12"):
        graspkit.read_cloud(tmp_path / "bad")


def test_not_a_bag_and_missing_bag(tmp_path):
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag at all")
    with pytest.raises(CloudFormatError, match=r"junk\.bag: not a readable ROS bag"):
        graspkit.read_cloud(junk)
    with pytest.raises(FileNotFoundError):
        graspkit.read_cloud(tmp_path / "missing.mcap")
    with pytest.raises(InvalidParameterError, match="exists already"):
        write_bag(junk, [])


def test_topic_and_index_are_for_bags_only(real_data):
    with pytest.raises(InvalidParameterError, match=r"topic= and index= apply to ROS bags; pcd2\.pcd is not one"):
        graspkit.read_cloud(real_data / "clouds/haf/pcd2.pcd", topic="/points")


@pytest.mark.parametrize("big_endian", [False, True])
def test_float32_packed_rgb_keeps_the_colours(pcd, tmp_path, big_endian):
    ref = pcd["test0"]
    rgb_only = graspkit.cloud.Cloud(ref.points, {"rgb": ref.fields["rgb"]}, ref.width, ref.height)
    fields, _, _ = pointcloud2_layout(rgb_only)
    assert ("rgb", 12, 7, 1) in fields  # one FLOAT32 rgb, as PCL writes it
    path = write_bag(tmp_path / "rgb.bag", [("/points", T0, rgb_only)], big_endian=big_endian)
    back = graspkit.read_cloud(path)
    _same(back, rgb_only)
    assert back.fields["rgb"].max() > 200  # real colours, not zeros


def test_negative_index_out_of_range_names_the_asked_index(pcd, tmp_path):
    path = write_bag(tmp_path / "n.mcap", [("/points", T0 + i, pcd["pcd2"]) for i in range(2)])
    assert graspkit.read_cloud(path, index=-2).stamp_ns == T0
    with pytest.raises(InvalidParameterError, match=r"index -5 is out of range: the topic has 2 message\(s\) \(valid -2..1\)"):
        graspkit.read_cloud(path, index=-5)
