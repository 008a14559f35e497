"""Tests of graspkit.scene.camera: ray-cast depth and labels, sensor noise, segments."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from graspkit.cloud.types import Cloud
from graspkit.errors import InvalidParameterError, InvalidPoseError
from graspkit.scene import (
    ARC_TOTE,
    SENSOR_MODELS,
    Camera,
    NoiseParams,
    Scene,
    SceneItem,
    get_item,
    make_scene,
    render,
    segment,
)

QUIET = NoiseParams(
    depth_sigma_a=0.0, depth_sigma_b=0.0, dropout_angle_deg=90.0, dropout_ramp_deg=0.0,
    edge_dropout_prob=0.0, quantisation_m=0.0,
)


def _plate_scene(tilt_deg: float, size: float = 0.3) -> Scene:
    """A thin plate under the camera, tilted about the world x axis (a hand-made scene item)."""
    plate = trimesh.creation.box(extents=(size, size, 0.004))
    pose = trimesh.transformations.rotation_matrix(np.radians(tilt_deg), [1, 0, 0])
    pose[2, 3] = 0.15
    plate.apply_transform(pose)
    return Scene([SceneItem("robots_dvd", get_item("robots_dvd"), plate, pose, 1)], ARC_TOTE)


def test_empty_tote_depth_is_the_floor_distance():
    cam = Camera.above_tote(ARC_TOTE)
    frame = render(Scene([], ARC_TOTE), cam, noise=None)
    assert frame.depth.shape == (480, 640) and frame.labels.shape == (480, 640)
    centre = frame.depth[140:340, 220:420]
    assert np.allclose(centre, cam.position[2], atol=1e-9)
    assert (frame.labels == 0).all()
    z = frame.cloud.grid()[140:340, 220:420, 2]
    assert np.allclose(z, 0.0, atol=1e-9)


def test_cloud_is_organized_world_frame_with_labels():
    scene = make_scene(5, rng=0, clutter=True)
    frame = render(scene, rng=0)
    cloud = frame.cloud
    assert isinstance(cloud, Cloud) and cloud.is_organized
    assert (cloud.width, cloud.height) == (640, 480)
    assert "label" in cloud.fields and cloud.fields["label"].dtype == np.int32
    finite = cloud.finite_mask
    assert finite.mean() > 0.7
    assert np.array_equal(finite, np.isfinite(frame.depth).ravel())
    assert (cloud.fields["label"][~finite] == 0).all()
    pts = cloud.points[finite]
    inside = (pts[:, 2] > -0.005) & (pts[:, 2] < ARC_TOTE.inner_size[2] + 0.005)
    assert inside.mean() > 0.999  # the rest: noisy returns at grazing angles (sigma grows as 1/cos^k)
    assert pts[:, 2].min() > -0.03
    assert set(np.unique(frame.labels)) <= {0, 1, 2, 3, 4, 5}


def test_labels_match_geometry():
    scene = make_scene(6, rng=1, clutter=True)
    clean = render(scene, noise=None)
    noisy = render(scene, rng=1)
    pts_c = clean.cloud.points
    pts_n = noisy.cloud.points
    lab = clean.labels.ravel()
    rng = np.random.default_rng(0)
    for item in scene.items:
        idx = np.flatnonzero(lab == item.label)
        if len(idx) == 0:
            continue
        idx = rng.choice(idx, size=min(150, len(idx)), replace=False)
        _, dist, _ = trimesh.proximity.closest_point(item.mesh, pts_c[idx])
        assert dist.max() < 1e-5, item.name
        ok = np.isfinite(pts_n[idx]).all(axis=1)
        _, dist_n, _ = trimesh.proximity.closest_point(item.mesh, pts_n[idx][ok])
        assert np.median(dist_n) < 0.002 and dist_n.max() < 0.01, item.name


def test_depth_noise_statistics_match_the_parameters():
    noise = NoiseParams(depth_sigma_a=0.001, depth_sigma_b=0.004, depth_sigma_angle_exp=0.0, dropout_angle_deg=90.0,
                        dropout_ramp_deg=0.0, edge_dropout_prob=0.0, quantisation_m=0.0)
    cam = Camera.above_tote(ARC_TOTE)
    frame = render(Scene([], ARC_TOTE), cam, noise=noise, rng=5)
    z = cam.position[2]
    err = (frame.depth - frame.clean_depth)[140:340, 220:420].ravel()
    assert np.isfinite(err).all()
    sigma = 0.001 + 0.004 * z**2
    assert abs(err.mean()) < 0.05 * sigma
    assert err.std() == pytest.approx(sigma, rel=0.03)


@pytest.mark.parametrize("tilt", [0.0, 60.0])
def test_depth_noise_grows_with_the_incidence_angle(tilt):
    k = 1.5
    noise = NoiseParams(depth_sigma_a=0.001, depth_sigma_b=0.0, depth_sigma_angle_exp=k, dropout_angle_deg=90.0,
                        dropout_ramp_deg=0.0, edge_dropout_prob=0.0, quantisation_m=0.0)
    frame = render(_plate_scene(tilt), noise=noise, rng=2)
    plate = (frame.labels == 1) & (frame.cos_incidence > 0.1)
    err = (frame.depth - frame.clean_depth)[plate]
    expected = 0.001 / frame.cos_incidence[plate] ** k
    assert (err / expected).std() == pytest.approx(1.0, rel=0.05)
    if tilt:
        assert err.std() > 2.0 * 0.001  # cos(60 deg)^-1.5 = 2.8 near the optical axis


def test_quantisation_step():
    noise = NoiseParams(depth_sigma_a=0.0, depth_sigma_b=0.0, dropout_angle_deg=90.0, dropout_ramp_deg=0.0,
                        edge_dropout_prob=0.0, quantisation_m=0.002)
    scene = make_scene("tissue_box", rng=0)
    frame = render(scene, noise=noise)
    d = frame.depth[np.isfinite(frame.depth)]
    assert np.allclose(d / 0.002, np.round(d / 0.002), atol=1e-6)
    assert np.abs(d - frame.clean_depth[np.isfinite(frame.depth)]).max() <= 0.001 + 1e-9


@pytest.mark.parametrize("tilt", [40.0, 72.0, 84.0])
def test_grazing_angle_dropout(tilt):
    noise = NoiseParams(depth_sigma_a=0.0, depth_sigma_b=0.0, dropout_angle_deg=75.0, dropout_ramp_deg=5.0,
                        edge_dropout_prob=0.0, quantisation_m=0.0)
    cam = Camera.above_tote()
    frame = render(_plate_scene(tilt), cam, noise=noise, rng=0)
    plate = frame.labels == 1
    assert plate.sum() > 500
    rays = cam.rays() @ cam.cam2world[:3, :3].T
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    cos = np.abs(np.einsum("ij,ij->i", rays, frame.normals.reshape(-1, 3))).reshape(plate.shape)
    angle = np.degrees(np.arccos(np.clip(cos, 0, 1)))
    lost = ~np.isfinite(frame.depth)
    assert lost[plate & (angle > 75.0)].all()
    assert not lost[plate & (angle < 70.0)].any()
    ramp = plate & (angle > 71.0) & (angle < 74.0)
    if ramp.sum() > 200:  # linear ramp: about (angle - 70) / 5 of these are dropped
        expected = np.mean((angle[ramp] - 70.0) / 5.0)
        assert abs(lost[ramp].mean() - expected) < 0.1


def test_edge_dropout_near_discontinuities():
    scene = make_scene("tissue_box", rng=2)
    keep_all = render(scene, noise=QUIET)
    edges = NoiseParams(**{**QUIET.__dict__, "edge_dropout_prob": 1.0})
    frame = render(scene, noise=edges, rng=0)
    lost = np.isfinite(keep_all.depth) & ~np.isfinite(frame.depth)
    assert lost.sum() > 50
    # every lost pixel has a 4-neighbour more than 1 cm (or 2 %) away in the clean depth
    d = keep_all.clean_depth
    pad = np.pad(d, 1, constant_values=np.nan)
    jumps = np.zeros(d.shape, bool)
    for dv, du in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        nb = pad[1 + dv : 1 + dv + d.shape[0], 1 + du : 1 + du + d.shape[1]]
        with np.errstate(invalid="ignore"):
            jumps |= (np.abs(nb - d) > 0.01) | ~np.isfinite(nb)
    assert jumps[lost].all()
    assert np.array_equal(np.isfinite(keep_all.depth), np.isfinite(keep_all.clean_depth))


def test_render_is_reproducible_with_a_seed():
    scene = make_scene(4, rng=7, clutter=True)
    a, b = render(scene, rng=3), render(scene, rng=3)
    c = render(scene, rng=4)
    assert np.array_equal(a.depth, b.depth, equal_nan=True)
    assert not np.array_equal(a.depth, c.depth, equal_nan=True)


def test_segment_leakage():
    scene = make_scene(6, rng=3, clutter=True)
    frame = render(scene, rng=0)
    visible = [it.label for it in scene.items if (frame.labels == it.label).sum() > 200]
    label = visible[0]
    exact = segment(frame, label, leakage_px=0)
    assert len(exact) == np.sum((frame.labels == label) & frame.valid)
    assert (exact.fields["label"] == label).all()
    assert np.isfinite(exact.points).all()
    leaky = segment(frame, label, leakage_px=3, rng=0)
    assert len(leaky) > len(exact)
    assert (leaky.fields["label"] != label).any()
    # leaked pixels are within 3 px of the item's mask
    from scipy import ndimage

    ring = ndimage.binary_dilation(frame.labels == label, iterations=3).ravel()
    assert ring[leaky.fields["pixel"]].all()
    again = segment(frame, label, leakage_px=3, rng=0)
    assert np.array_equal(again.points, leaky.points)
    assert len(segment(frame, 99)) == 0


def test_camera_models_and_validation():
    assert SENSOR_MODELS["sr300"][:2] == (640, 480)
    k2 = Camera.above_tote(model="kinect2")
    assert (k2.width, k2.height) == (512, 424)
    assert k2.position[2] >= ARC_TOTE.inner_size[2] + k2.near
    frame = render(make_scene("windex", rng=0), k2, rng=0)
    assert frame.depth.shape == (424, 512) and (frame.labels == 1).sum() > 100
    hd = Camera.above_tote(model="kinect2_hd")
    assert hd.rays().shape == (1920 * 1080, 3)
    with pytest.raises(InvalidParameterError, match="camera model"):
        Camera.above_tote(model="webcam")
    with pytest.raises(InvalidPoseError):
        Camera(np.eye(3) * 500, 640, 480, np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(InvalidParameterError, match="dropout_angle_deg"):
        NoiseParams(dropout_angle_deg=120.0)
    # a projected world point lands on the pixel whose ray hit it
    cam = Camera.above_tote()
    frame = render(make_scene("crayons", rng=0), cam, noise=None)
    v, u = 300, 400
    uv, z = cam.project(frame.cloud.grid()[v, u])
    assert uv[0] == pytest.approx([u, v], abs=1e-6) and z[0] == pytest.approx(frame.depth[v, u])


from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=25, deadline=None)
@given(
    u=st.floats(0, 639), v=st.floats(0, 479), z=st.floats(0.2, 1.5),
    roll=st.floats(-3.1, 3.1), tilt=st.floats(-0.5, 0.5),
)
def test_project_inverts_back_projection(u, v, z, roll, tilt):
    pose = trimesh.transformations.euler_matrix(np.pi + tilt, 0.0, roll)
    pose[:3, 3] = [0.1, -0.2, 0.9]
    cam = Camera.from_model("sr300", pose)
    ray = np.array([(u - cam.K[0, 2]) / cam.K[0, 0], (v - cam.K[1, 2]) / cam.K[1, 1], 1.0]) * z
    world = pose[:3, :3] @ ray + pose[:3, 3]
    uv, depth = cam.project(world)
    assert uv[0] == pytest.approx([u, v], abs=1e-6)
    assert depth[0] == pytest.approx(z, abs=1e-9)


_SPEED_STICK = make_scene("speed_stick", rng=0)


@settings(max_examples=5, deadline=None)
@given(sigma_a=st.floats(0.0, 0.003), sigma_b=st.floats(0.0, 0.003), q=st.sampled_from([0.0, 0.0005, 0.001]))
def test_noise_never_moves_points_off_their_ray(sigma_a, sigma_b, q):
    noise = NoiseParams(depth_sigma_a=sigma_a, depth_sigma_b=sigma_b, quantisation_m=q)
    scene = _SPEED_STICK
    cam = Camera.above_tote()
    frame = render(scene, cam, noise=noise, rng=1)
    ok = np.isfinite(frame.depth)
    assert np.isfinite(frame.clean_depth[ok]).all()  # noise only removes returns, never adds them
    pts = frame.cloud.grid()[ok]
    uv, z = cam.project(pts)
    v, u = np.nonzero(ok)
    assert np.allclose(uv, np.column_stack([u, v]), atol=1e-6)
    err = z - frame.clean_depth[ok]
    bound = 6 * noise.sigma(frame.clean_depth[ok], frame.cos_incidence[ok]) + q / 2 + 1e-9
    assert (np.abs(err) <= bound).all()


def _window_sigma(depth: np.ndarray, w: int = 12) -> np.ndarray:
    """``(n, 2)`` median depth and residual std of a quadratic fit, per complete, edge-free w x w window."""
    uu, vv = np.meshgrid(np.arange(w) - w / 2, np.arange(w) - w / 2)
    a = np.column_stack([np.ones(w * w), uu.ravel(), vv.ravel(), uu.ravel() ** 2, vv.ravel() ** 2, (uu * vv).ravel()])
    h, wd = depth.shape[0] // w * w, depth.shape[1] // w * w
    blocks = depth[:h, :wd].reshape(h // w, w, wd // w, w).transpose(0, 2, 1, 3).reshape(-1, w * w)
    blocks = blocks[np.isfinite(blocks).all(axis=1)]
    coef, *_ = np.linalg.lstsq(a, blocks.T, rcond=None)
    res = blocks - (a @ coef).T
    smooth = np.abs(res).max(axis=1) < 0.01  # no depth edge inside the window
    return np.column_stack([np.median(blocks[smooth], axis=1), res[smooth].std(axis=1)])


def test_sr300_noise_is_the_size_of_the_real_capture(real_data):
    from PIL import Image

    real = np.asarray(Image.open(real_data / "rgbd" / "arc2017_princeton_bin" / "background-0.depth.png"), float) / 1e4
    real[real == 0] = np.nan
    stats = _window_sigma(real)
    floor = stats[(stats[:, 0] > 0.7) & (stats[:, 0] < 0.9)]
    assert len(floor) > 100
    measured = np.median(floor[:, 1])
    # the same windows on a simulated flat floor 0.8 m below an SR300
    pose = np.diag([1.0, -1.0, -1.0, 1.0])
    pose[2, 3] = 0.8
    frame = render(Scene([], None), Camera.from_model("sr300", pose), rng=0)
    simulated = np.median(_window_sigma(frame.depth)[:, 1])
    assert 0.7 < simulated / measured < 1.4, (simulated, measured)


def test_bin_scene_and_camera():
    from graspkit.scene import ARC_BIN

    scene = make_scene(["tissue_box", "windex", "crayons"], rng=0, tote=ARC_BIN)
    assert all(ARC_BIN.contains(it.mesh.vertices).all() for it in scene.items)
    cam = Camera.above_tote(ARC_BIN)
    frame = render(scene, cam, rng=0)
    assert set(np.unique(frame.labels)) == {0, 1, 2, 3}
    # the whole bin floor is in view
    uv, _ = cam.project(np.array([[x, y, 0.0] for x in (-0.31, 0.31) for y in (-0.275, 0.275)]))
    assert (uv[:, 0] > 0).all() and (uv[:, 0] < 640).all() and (uv[:, 1] > 0).all() and (uv[:, 1] < 480).all()
