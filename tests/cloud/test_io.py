"""Tests of graspkit.cloud.io: every shared real cloud, round trips, depth back-projection."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import graspkit
from graspkit.cloud.io import ENCODINGS, cloud_from_depth, read_cloud, read_depth_image, write_cloud
from graspkit.cloud.types import Cloud
from graspkit.errors import CloudFormatError, InvalidParameterError, InvalidPoseError

# name -> (points, organized, extra fields) as documented in tests/data/README.md
REAL_CLOUDS = {
    "haf/pcd1.pcd": (2935, False, set()),
    "haf/pcd2.pcd": (5088, False, set()),
    "haf/pcd3.pcd": (3853, False, set()),
    "haf/pcd4.pcd": (200, False, set()),
    "haf/pcd5.pcd": (200, False, set()),
    "haf/pcd6.pcd": (208, False, set()),
    "haf/pcd7.pcd": (208, False, set()),
    "haf/pcd8.pcd": (416, False, set()),
    "haf/pcd9.pcd": (624, False, set()),
    "haf/pcd10.pcd": (819, False, set()),
    "haf/pcd11.pcd": (2288, False, set()),
    "haf/pcd12.pcd": (6864, False, set()),
    "haf/plastic_mug2.pcd": (9549, False, set()),
    "haf/table1_mult_obj_rcs_1428580506606673.pcd": (102876, False, set()),
    "gpd/krylon.pcd": (4467, False, {"rgb"}),
    "pcl/milk.pcd": (12575, False, {"rgb", "alpha"}),
    "pcl/test0.pcd": (307200, True, {"label", "rgb", "alpha"}),
    "pcl/test31.pcd": (307200, True, {"label", "rgb", "alpha"}),
}


def test_every_shared_cloud_is_listed(real_data):
    found = {p.relative_to(real_data / "clouds").as_posix() for p in (real_data / "clouds").rglob("*.pcd")}
    assert found == set(REAL_CLOUDS)


@pytest.mark.parametrize("name", sorted(REAL_CLOUDS))
def test_real_cloud_loads(real_data, name):
    n, organized, fields = REAL_CLOUDS[name]
    cloud = read_cloud(real_data / "clouds" / name)
    assert isinstance(cloud, Cloud)
    assert len(cloud) == n
    assert cloud.points.shape == (n, 3) and cloud.points.dtype == np.float64
    assert set(cloud.fields) == fields
    assert cloud.is_organized == organized
    if organized:
        assert (cloud.width, cloud.height) == (640, 480)
        assert 0 < cloud.finite_mask.sum() < n  # NaN kept where the Kinect saw nothing
    else:
        assert cloud.finite_mask.all()
    lo, hi = cloud.bounds()
    assert (hi - lo).max() > 0.01 and np.all(np.abs(cloud.bounds()) < 5.0)  # metres, not mm
    for arr in cloud.fields.values():
        assert len(arr) == n and arr.flags.writeable


def test_haf_clouds_sit_on_the_table(real_data):
    # robot frame, z up, table at z = 0 and removed
    for name in ("pcd1.pcd", "pcd2.pcd", "pcd3.pcd"):
        z = read_cloud(real_data / "clouds" / "haf" / name).points[:, 2]
        assert z.min() > -0.01 and z.max() < 0.5


def test_pcd2_values_match_the_text(real_data):
    cloud = read_cloud(real_data / "clouds" / "haf" / "pcd2.pcd")
    # first data row of the file, stored as TYPE F SIZE 4
    np.testing.assert_array_equal(cloud.points[0], np.float32([0.0007522106, 0.05926216, 0.1454237]))


def test_osd_labels_and_colours(real_data):
    cloud = read_cloud(real_data / "clouds" / "pcl" / "test0.pcd")
    label = cloud.fields["label"]
    assert label.dtype == np.uint32
    fin = cloud.finite_mask
    assert np.all(label[~fin] == 0)  # 0 = invalid
    objects = np.unique(label[label >= 20] // 10)
    assert len(objects) >= 2  # boxes on a table
    assert np.any((label >= 1) & (label <= 9))  # table
    rgb = cloud.fields["rgb"]
    assert rgb.dtype == np.uint8 and rgb.shape == (307200, 3)
    assert rgb[fin].std() > 10  # a real image, not a constant
    # camera frame, z forward: the scene lies in front of the sensor
    assert np.nanmin(cloud.points[:, 2]) > 0.3


def test_viewpoint_is_parsed(tmp_path):
    text = (
        "# .PCD v.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
        "VIEWPOINT 1 2 3 0 1 0 0\nPOINTS 2\nDATA ascii\n0 0 0\n1 1 1\n"
    )
    p = tmp_path / "vp.pcd"
    p.write_text(text)
    cloud = read_cloud(p)
    np.testing.assert_array_equal(cloud.viewpoint, [1, 2, 3, 0, 1, 0, 0])
    write_cloud(tmp_path / "vp2.pcd", cloud)
    np.testing.assert_array_equal(read_cloud(tmp_path / "vp2.pcd").viewpoint, [1, 2, 3, 0, 1, 0, 0])


def test_top_level_reexports():
    assert graspkit.read_cloud is read_cloud
    assert graspkit.write_cloud is write_cloud
    assert graspkit.cloud_from_depth is cloud_from_depth


# ---------------------------------------------------------------------------------------------
# round trips
# ---------------------------------------------------------------------------------------------
ALL_ENCODINGS = [(suffix, enc) for suffix, encs in ENCODINGS.items() for enc in encs]


def _expected(arr: np.ndarray, coords_dtype: str, suffix: str) -> np.ndarray:
    if suffix in (".npy", ".npz"):
        return arr
    return arr.astype(coords_dtype).astype(np.float64)


@st.composite
def clouds(draw, suffix: str):
    n_rows = draw(st.integers(1, 6))
    n_cols = draw(st.integers(1, 7))
    organized = draw(st.booleans()) and n_rows > 1 and n_cols > 1
    n = n_rows * n_cols
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-2, 2, (n, 3))
    if organized:
        pts[rng.random(n) < 0.3] = np.nan  # "no return" pixels
    fields = {}
    if suffix == ".npy":
        return Cloud(pts, {}, n_cols if organized else 0, n_rows if organized else 1)
    if draw(st.booleans()):
        nrm = rng.normal(size=(n, 3))
        fields["normals"] = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    if draw(st.booleans()):
        fields["rgb"] = rng.integers(0, 256, (n, 3), dtype=np.uint8)
        if draw(st.booleans()):
            fields["alpha"] = rng.integers(0, 256, n, dtype=np.uint8)
    if draw(st.booleans()):
        fields["label"] = rng.integers(0, 2**32, n, dtype=np.uint32)
    if draw(st.booleans()):
        fields["curvature"] = rng.random(n).astype(np.float32)
    if draw(st.booleans()):
        fields["intensity"] = rng.normal(size=n)  # float64
    if draw(st.booleans()):
        fields["feature"] = rng.integers(-30000, 30000, (n, draw(st.integers(2, 4))), dtype=np.int16)
    if suffix != ".ply" and draw(st.booleans()):
        fields["stamp"] = rng.integers(-(2**62), 2**62, n, dtype=np.int64)
    vp = np.array([0.1, -0.2, 0.3, 1, 0, 0, 0]) if draw(st.booleans()) else np.array([0, 0, 0, 1, 0, 0, 0.0])
    return Cloud(pts, fields, n_cols if organized else 0, n_rows if organized else 1, vp)


@pytest.mark.parametrize("suffix,encoding", ALL_ENCODINGS)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_round_trip(tmp_path, suffix, encoding, data):
    cloud = data.draw(clouds(suffix))
    coords_dtype = data.draw(st.sampled_from(["float32", "float64"]))
    path = tmp_path / f"c{suffix}"
    write_cloud(path, cloud, encoding, coords_dtype=coords_dtype)
    back = read_cloud(path)
    assert (back.width, back.height) == (cloud.width, cloud.height)
    np.testing.assert_array_equal(back.points, _expected(cloud.points, coords_dtype, suffix))
    assert set(back.fields) == set(cloud.fields)
    for name, arr in cloud.fields.items():
        got = back.fields[name]
        want = _expected(arr, coords_dtype, suffix) if name == "normals" else arr
        assert got.shape == want.shape, name
        assert got.dtype == want.dtype, name
        np.testing.assert_array_equal(got, want, err_msg=name)
    if suffix != ".npy":
        np.testing.assert_array_equal(back.viewpoint, cloud.viewpoint)


def test_round_trip_real_organized_cloud_with_nan(real_data, tmp_path):
    cloud = read_cloud(real_data / "clouds" / "pcl" / "test0.pcd")
    for encoding in ENCODINGS[".pcd"]:
        path = tmp_path / f"t_{encoding}.pcd"
        write_cloud(path, cloud, encoding)
        back = read_cloud(path)
        assert back.is_organized and (back.width, back.height) == (640, 480)
        np.testing.assert_array_equal(back.points, cloud.points)  # NaN in the same places
        for name in cloud.fields:
            np.testing.assert_array_equal(back.fields[name], cloud.fields[name])


def test_binary_compressed_is_column_wise_lzf(tmp_path):
    import struct

    import lzf

    pts = np.arange(12, dtype=np.float64).reshape(4, 3)
    path = tmp_path / "c.pcd"
    write_cloud(path, Cloud(pts, {"label": np.arange(4, dtype=np.uint32)}), "binary_compressed")
    raw = path.read_bytes()
    start = raw.index(b"DATA binary_compressed\n") + len("DATA binary_compressed\n")
    csize, usize = struct.unpack_from("<II", raw, start)
    assert usize == 4 * 16 and csize == len(raw) - start - 8
    soa = np.frombuffer(lzf.decompress(raw[start + 8 :], usize), dtype="<f4", count=12)
    # x of every point, then y, then z
    np.testing.assert_array_equal(soa, pts.T.ravel())


def test_ascii_rgb_written_as_uint32_bits_like_pcl(tmp_path):
    rgb = np.array([[255, 0, 0], [0, 255, 0], [1, 2, 3]], dtype=np.uint8)
    path = tmp_path / "c.pcd"
    write_cloud(path, Cloud(np.zeros((3, 3)), {"rgb": rgb}), "ascii")
    text = path.read_text()
    assert "FIELDS x y z rgb" in text and "\n0 0 0 4294901760\n" in text  # 0xFFFF0000: opaque red
    np.testing.assert_array_equal(read_cloud(path).fields["rgb"], rgb)


def test_packed_rgb_float_and_padding(tmp_path):
    # a float-typed rgb as PCL's PointXYZRGB stores it, and an "_" padding field
    rgb_bits = np.array([0x00FF8001, 0x00102030], dtype=np.uint32)
    rows = np.zeros(2, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("pad", "V4"), ("rgb", "<u4")])
    rows["x"] = [1, 2]
    rows["rgb"] = rgb_bits
    header = (
        "VERSION 0.7\nFIELDS x y z _ rgb\nSIZE 4 4 4 4 4\nTYPE F F F U F\nCOUNT 1 1 1 1 1\n"
        "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary\n"
    )
    path = tmp_path / "pad.pcd"
    path.write_bytes(header.encode() + rows.tobytes())
    cloud = read_cloud(path)
    assert set(cloud.fields) == {"rgb"}
    np.testing.assert_array_equal(cloud.points[:, 0], [1, 2])
    np.testing.assert_array_equal(cloud.fields["rgb"], [[255, 128, 1], [16, 32, 48]])
    # old-style ASCII with the float value of the bits
    floats = rgb_bits.view(np.float32)
    ascii_text = header.replace("DATA binary", "DATA ascii").replace("x y z _ rgb", "x y z rgb")
    ascii_text = ascii_text.replace("SIZE 4 4 4 4 4", "SIZE 4 4 4 4").replace("TYPE F F F U F", "TYPE F F F F")
    ascii_text = ascii_text.replace("COUNT 1 1 1 1 1", "COUNT 1 1 1 1")
    ascii_text += "".join(f"{i + 1} 0 0 {float(v):.9g}\n" for i, v in enumerate(floats))
    path.write_text(ascii_text)
    np.testing.assert_array_equal(read_cloud(path).fields["rgb"], [[255, 128, 1], [16, 32, 48]])


def test_count_greater_than_one_and_normals(tmp_path):
    text = (
        "VERSION .7\nFIELDS x y z normal_x normal_y normal_z curvature hist\nSIZE 4 4 4 4 4 4 4 2\n"
        "TYPE F F F F F F F U\nCOUNT 1 1 1 1 1 1 1 3\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n"
        "0 0 0 0 0 1 0.5 1 2 3\n1 1 1 1 0 0 0.25 4 5 6\n"
    )
    path = tmp_path / "n.pcd"
    path.write_text(text)
    cloud = read_cloud(path)
    np.testing.assert_array_equal(cloud.normals, [[0, 0, 1], [1, 0, 0]])
    np.testing.assert_array_equal(cloud.fields["curvature"], np.float32([0.5, 0.25]))
    assert cloud.fields["hist"].dtype == np.uint16
    np.testing.assert_array_equal(cloud.fields["hist"], [[1, 2, 3], [4, 5, 6]])


def test_ply_reads_faces_big_endian_and_float_colours(tmp_path):
    verts = np.array([(0, 0, 0, 0.0, 1.0, 0.5), (1, 0, 0, 1, 0, 0), (0, 1, 0, 0, 0, 1)],
                     dtype=[("x", ">f4"), ("y", ">f4"), ("z", ">f4"), ("red", ">f4"), ("green", ">f4"), ("blue", ">f4")])
    header = (
        "ply\nformat binary_big_endian 1.0\ncomment a mesh\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\nproperty float red\nproperty float green\nproperty float blue\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
    )
    face = bytes([3]) + np.array([0, 1, 2], ">i4").tobytes()
    path = tmp_path / "m.ply"
    path.write_bytes(header.encode() + verts.tobytes() + face)
    cloud = read_cloud(path)
    np.testing.assert_array_equal(cloud.points, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(cloud.fields["rgb"], [[0, 255, 128], [255, 0, 0], [0, 0, 255]])
    ascii_ply = (
        "ply\nformat ascii 1.0\nelement camera 1\nproperty float f\nelement vertex 2\nproperty double x\n"
        "property double y\nproperty double z\nproperty uchar quality\nelement face 1\n"
        "property list uchar int vertex_indices\nend_header\n7\n0.5 1 2 9\n3 4 5 10\n3 0 1 1\n"
    )
    path.write_text(ascii_ply)
    cloud = read_cloud(path)
    np.testing.assert_array_equal(cloud.points, [[0.5, 1, 2], [3, 4, 5]])
    np.testing.assert_array_equal(cloud.fields["quality"], np.uint8([9, 10]))


def test_npy_organized_and_npz_plain_arrays(tmp_path):
    grid = np.random.default_rng(1).random((4, 5, 3))
    np.save(tmp_path / "g.npy", grid)
    cloud = read_cloud(tmp_path / "g.npy")
    assert (cloud.width, cloud.height) == (5, 4)
    np.testing.assert_array_equal(cloud.grid(), grid)
    pts = grid.reshape(-1, 3)
    np.savez(tmp_path / "p.npz", points=pts, normals=pts, intensity=np.arange(20.0))
    cloud = read_cloud(tmp_path / "p.npz")
    assert not cloud.is_organized and set(cloud.fields) == {"normals", "intensity"}


def test_npy_object_array_is_refused_without_pickle(tmp_path):
    np.save(tmp_path / "o.npy", np.array([[1, 2, 3]], dtype=object), allow_pickle=True)
    with pytest.raises(CloudFormatError, match="o.npy"):
        read_cloud(tmp_path / "o.npy")
    np.savez(tmp_path / "o.npz", points=np.array([[1, 2, 3]], dtype=object))
    with pytest.raises(CloudFormatError, match="o.npz"):
        read_cloud(tmp_path / "o.npz")
    np.savez(tmp_path / "nopoints.npz", xyz=np.zeros((3, 3)))
    with pytest.raises(CloudFormatError, match="'points'"):
        read_cloud(tmp_path / "nopoints.npz")


def test_unknown_suffix_is_sniffed_or_refused(tmp_path):
    write_cloud(tmp_path / "a.pcd", np.eye(3))
    (tmp_path / "a.dat").write_bytes((tmp_path / "a.pcd").read_bytes())
    np.testing.assert_array_equal(read_cloud(tmp_path / "a.dat").points, np.eye(3))
    (tmp_path / "b.xyz").write_text("1 2 3\n")
    with pytest.raises(CloudFormatError, match="unsupported file type '.xyz'"):
        read_cloud(tmp_path / "b.xyz")
    with pytest.raises(FileNotFoundError):
        read_cloud(tmp_path / "missing.pcd")


def test_write_validates_encoding_and_suffix(tmp_path):
    pts = np.eye(3)
    with pytest.raises(InvalidParameterError, match=r"encoding 'binary_compressed' is not valid for \.ply"):
        write_cloud(tmp_path / "a.ply", pts, "binary_compressed")
    with pytest.raises(InvalidParameterError, match="valid: binary, ascii, binary_compressed"):
        write_cloud(tmp_path / "a.pcd", pts, "zip")
    with pytest.raises(InvalidParameterError, match="coords_dtype"):
        write_cloud(tmp_path / "a.pcd", pts, coords_dtype="int32")
    with pytest.raises(CloudFormatError, match="cannot write file type '.xyz'"):
        write_cloud(tmp_path / "a.xyz", pts)
    with pytest.raises(CloudFormatError, match="'name'"):
        write_cloud(tmp_path / "a.pcd", Cloud(pts, {"name": np.array(["a", "b", "c"])}))
    assert list(tmp_path.iterdir()) == []  # nothing written on error


def test_write_accepts_arrays_and_keeps_permissions(tmp_path):
    path = tmp_path / "a.pcd"
    write_cloud(path, [[0, 0, 0], [1, 2, 3]])
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # as open() would make it, not mkstemp's 0600
    path.chmod(0o640)
    write_cloud(path, [[1, 1, 1]])
    assert path.stat().st_mode & 0o777 == 0o640  # an existing file keeps its mode
    np.testing.assert_array_equal(read_cloud(path).points, [[1, 1, 1]])
    assert [p.name for p in tmp_path.iterdir()] == ["a.pcd"]  # no temporary left behind


# ---------------------------------------------------------------------------------------------
# depth images
# ---------------------------------------------------------------------------------------------
K_TOY = np.array([[100.0, 0, 2.0], [0, 100.0, 1.5], [0, 0, 1]])


def test_cloud_from_depth_pinhole():
    depth = np.full((4, 5), 2000, dtype=np.uint16)
    depth[0, 0] = 0
    cloud = cloud_from_depth(depth, K_TOY, depth_scale=1e-3)
    assert cloud.is_organized and (cloud.width, cloud.height) == (5, 4)
    g = cloud.grid()
    assert np.isnan(g[0, 0]).all() and np.isfinite(g[1:]).all()
    np.testing.assert_allclose(g[3, 4], [(4 - 2.0) * 2 / 100, (3 - 1.5) * 2 / 100, 2.0])
    # projecting back gives the pixel
    p = g[2, 1]
    np.testing.assert_allclose(K_TOY @ (p / p[2]), [1, 2, 1])


def test_cloud_from_depth_float_nonfinite_and_pose():
    depth = np.array([[1.0, np.nan], [np.inf, -1.0]])
    T = np.eye(4)
    T[:3, 3] = [1, 2, 3]
    cloud = cloud_from_depth(depth, K_TOY, cam2world=T)
    assert cloud.finite_mask.tolist() == [True, False, False, False]
    np.testing.assert_allclose(cloud.points[0], [1 - 0.02, 2 - 0.015, 4.0])
    np.testing.assert_allclose(cloud.viewpoint, [1, 2, 3, 1, 0, 0, 0])


@pytest.mark.parametrize(
    "kwargs,error,match",
    [
        ({"depth": np.zeros((2, 2), np.uint16)}, InvalidParameterError, "needs depth_scale"),
        ({"depth_scale": 0}, InvalidParameterError, "depth_scale"),
        ({"depth_scale": np.nan}, InvalidParameterError, "depth_scale"),
        ({"K": np.eye(2)}, InvalidParameterError, "3x3"),
        ({"K": np.diag([-1.0, 1, 1])}, InvalidParameterError, "focal"),
        ({"K": [[1, 0, 0], [0, 1, 0], [1, 0, 1]]}, InvalidParameterError, "upper triangular"),
        ({"depth": np.zeros(4)}, InvalidParameterError, r"\(H, W\)"),
        ({"depth": np.zeros((2, 2, 3))}, InvalidParameterError, r"\(H, W\)"),
        ({"cam2world": np.diag([2.0, 1, 1, 1])}, InvalidPoseError, "rotation"),
        ({"cam2world": np.eye(3)}, InvalidPoseError, "4, 4"),
        ({"color": np.zeros((2, 2, 3))}, InvalidParameterError, "uint8"),
    ],
)
def test_cloud_from_depth_rejects_bad_input(kwargs, error, match):
    args = {"depth": np.ones((2, 2)), "K": K_TOY, "depth_scale": None, "cam2world": None}
    args.update(kwargs)
    with pytest.raises(error, match=match):
        cloud_from_depth(**args)


def _arc(real_data):
    d = real_data / "rgbd" / "arc2017_princeton_bin"
    K = np.loadtxt(d / "camera-0.intrinsics.txt")
    cam2world = np.loadtxt(d / "camera-0.pose.txt")
    return d, K, cam2world


def test_read_depth_image_arc_png(real_data, tmp_path):
    d, _, _ = _arc(real_data)
    depth = read_depth_image(d / "input-0.depth.png")
    assert depth.dtype == np.uint16 and depth.shape == (480, 640)
    assert 0.2 < (depth == 0).mean() < 0.5 and 5000 < np.median(depth[depth > 0]) < 11000  # 0.1 mm units
    np.save(tmp_path / "d.npy", depth)
    np.testing.assert_array_equal(read_depth_image(tmp_path / "d.npy"), depth)
    with pytest.raises(CloudFormatError, match="one channel"):
        read_depth_image(d / "input-0.color.png")
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    with pytest.raises(CloudFormatError, match="bad.png"):
        read_depth_image(tmp_path / "bad.png")


@pytest.mark.parametrize("image", ["background-0.depth.png", "input-0.depth.png"])
def test_arc_bin_back_projects_to_a_level_floor(real_data, image):
    d, K, cam2world = _arc(real_data)
    bin_bottom = np.loadtxt(d / "bin-position.txt")
    cloud = cloud_from_depth(d / image, K, depth_scale=1e-4, cam2world=cam2world, color=None)
    assert (cloud.width, cloud.height) == (640, 480)
    pts = cloud.finite().points
    # the floor: the dominant height (1 cm histogram mode) of the points near the bin's middle
    near = np.linalg.norm(pts[:, :2] - bin_bottom[:2], axis=1) < 0.15
    z = pts[near, 2]
    hist, edges = np.histogram(z, bins=np.arange(-0.5, 0.3, 0.01))
    floor = edges[hist.argmax()] + 0.005
    # bin-position.txt puts the middle-bottom at z = -0.22; with the published K, pose and
    # 0.1 mm depth units the floor comes out ~5 cm lower (mode -0.275, median -0.270).
    assert abs(floor - bin_bottom[2]) < 0.07
    assert -0.30 < floor < -0.24
    flat = pts[near & (np.abs(pts[:, 2] - floor) < 0.015)]
    normal = np.linalg.svd(flat - flat.mean(axis=0), full_matrices=False)[2][2]
    assert abs(normal[2]) > np.cos(np.radians(8))  # level in world (measured tilt: 4.6 deg)
    assert np.linalg.norm(np.median(flat[:, :2], axis=0) - bin_bottom[:2]) < 0.08


@pytest.mark.parametrize("rows", ["1 2 3 7 9\n4 5 6 7 8\n", "1 2 3 9\n4 5 6 8\n"])
def test_ascii_padding_with_or_without_values(tmp_path, rows):
    header = "FIELDS x y z _ label\nSIZE 4 4 4 4 1\nTYPE F F F F U\nCOUNT 1 1 1 1 1\nPOINTS 2\nDATA ascii\n"
    path = tmp_path / "p.pcd"
    path.write_text(header + rows)
    cloud = read_cloud(path)
    np.testing.assert_array_equal(cloud.points, [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_array_equal(cloud.fields["label"], np.uint8([9, 8]))


@pytest.mark.parametrize(
    "header,rows,match",
    [
        ("FIELDS x y z\nPOINTS 2\nDATA ascii\n", "0 0 0\n1 abc 1\n", "bad value 'abc'"),
        ("FIELDS x y z l\nTYPE F F F U\nSIZE 4 4 4 1\nPOINTS 1\nDATA ascii\n", "0 0 0 300\n", r"'l'.*\[0, 255\]"),
        ("FIELDS x y z\nPOINTS 2\nDATA ascii\n", "0 0 0\n1 1\n", "POINTS says 2 but the data has 2 rows and 5 values"),
        ("FIELDS x y\nPOINTS 1\nDATA ascii\n", "0 0\n", "no 'z' field"),
        ("FIELDS x y z\nWIDTH 3\nHEIGHT 2\nPOINTS 5\nDATA ascii\n", "", r"3 x 2 = 6 but POINTS says 5"),
        ("FIELDS x y z\nSIZE 4 4\nPOINTS 1\nDATA ascii\n", "0 0 0\n", "SIZE has 2 entries but FIELDS has 3"),
        ("FIELDS x y z\nCOUNT 2 1 1\nPOINTS 1\nDATA ascii\n", "0 0 0 0\n", "x, y, z must have COUNT 1"),
        ("FIELDS x y z\nPOINTS 1\nDATA binary_scompressed\n", "", "unsupported DATA 'binary_scompressed'"),
        ("FIELDS x y z\nPOINTS 1\n", "0 0 0\n", "no 'DATA"),
        ("FIELDS x y z\nVIEWPOINT 0 0 0 1\nPOINTS 1\nDATA ascii\n", "0 0 0\n", "VIEWPOINT must be 7"),
    ],
)
def test_pcd_errors_say_what_is_wrong(tmp_path, header, rows, match):
    path = tmp_path / "bad.pcd"
    path.write_text(header + rows)
    with pytest.raises(CloudFormatError, match=match) as err:
        read_cloud(path)
    assert str(err.value).startswith("bad.pcd: ")
