"""Tests of graspkit.cloud.normals: PCA normals, curvature, orientation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from graspkit.cloud.normals import NormalParams, _smallest_eigvec, estimate_normals, orient_normals
from graspkit.cloud.types import Cloud
from graspkit.errors import InvalidCloudError, InvalidParameterError


def _read_pcd(path):
    from graspkit import read_cloud

    return read_cloud(path).points


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unsigned angle between lines (sign ignored), degrees."""
    cos = np.abs(np.sum(a * b, axis=-1)) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)
    return np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _noisy_plane(normal, n=3000, size=0.2, noise=5e-4, seed=0, centre=(0.1, -0.2, 0.8)):
    rng = np.random.default_rng(seed)
    normal = _unit(normal)
    u = np.cross(normal, [1.0, 0, 0] if abs(normal[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    ab = rng.uniform(-size / 2, size / 2, (n, 2))
    return np.asarray(centre) + ab[:, :1] * u + ab[:, 1:] * v + rng.normal(scale=noise, size=(n, 1)) * normal


def _sphere(n=4000, r=0.03, seed=0, centre=(0.0, 0.0, 0.5)):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.asarray(centre) + r * d, d


def _reference_normals(pts, neighbourhoods):
    """Per-point np.linalg.eigh of the neighbourhood covariance (the slow, obvious way)."""
    normals, curv = [], []
    for nb in neighbourhoods:
        q = pts[nb] - pts[nb].mean(axis=0)
        w, v = np.linalg.eigh(q.T @ q / len(nb))
        normals.append(v[:, 0])
        curv.append(w[0] / w.sum())
    return np.array(normals), np.array(curv)


directions = st.tuples(*[st.floats(-1, 1) for _ in range(3)]).filter(lambda v: np.linalg.norm(v) > 0.1)


# -- synthetic surfaces with known answers ---------------------------------------------------------
@settings(max_examples=25, deadline=None)
@given(directions, st.integers(0, 10_000))
def test_plane_normals_are_unit_and_match_the_plane(normal, seed):
    pts = _noisy_plane(normal, n=1500, seed=seed)
    n, curv = estimate_normals(pts, k=20)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    assert np.median(_angle_deg(n, _unit(normal))) < 2.0
    assert np.percentile(_angle_deg(n, _unit(normal)), 95) < 6.0
    assert np.median(curv) < 0.01


@pytest.mark.parametrize("kw", [{"k": 20}, {"radius": 0.015}, {"radius": 0.015, "max_nn": 30}])
def test_plane_normal_every_search_mode(kw):
    normal = _unit([0.3, -0.2, 1.0])
    n, curv = estimate_normals(_noisy_plane(normal), **kw)
    assert np.median(_angle_deg(n, normal)) < 2.0
    assert np.median(curv) < 0.01


def test_sphere_gives_radial_normals_and_curvature_grows_as_radius_shrinks():
    pts, radial = _sphere(r=0.03)
    n, curv = estimate_normals(pts, k=20, viewpoint=None)
    assert np.percentile(_angle_deg(n, radial), 95) < 3.0
    # same point density and the same 6 mm neighbourhood: curvature grows as 1 / R^2
    _, curv_big = estimate_normals(pts, radius=0.006)
    small, _ = _sphere(n=4000 // 9, r=0.01)
    _, curv_small = estimate_normals(small, radius=0.006)
    _, curv_plane = estimate_normals(_noisy_plane([0, 0, 1.0], noise=0.0, n=5000), radius=0.006)
    for c in (curv_big, curv_small, curv_plane):  # NaN only for the odd point with < 3 neighbours
        assert np.isnan(c).mean() < 0.01
    assert np.nanmedian(curv_plane) < 1e-9
    assert np.nanmedian(curv_small) > 4 * np.nanmedian(curv_big)
    assert np.nanmedian(curv_big) > 1e-4


def test_matches_per_point_eigh_reference_in_each_mode():
    rng = np.random.default_rng(7)
    pts = rng.normal(scale=0.02, size=(400, 3)) + [0.3, 0.1, 0.6]
    tree = cKDTree(pts)
    _, knn = tree.query(pts, k=12)
    balls = tree.query_ball_point(pts, 0.012)
    _, hyb = tree.query(pts, k=8, distance_upper_bound=0.012)
    hybrid = [row[row < len(pts)] for row in hyb]
    cases = [({"k": 12}, list(knn)), ({"radius": 0.012}, balls), ({"radius": 0.012, "max_nn": 8}, hybrid)]
    for kw, nbs in cases:
        n, curv = estimate_normals(pts, viewpoint=None, **kw)
        ok = np.array([len(nb) >= 3 for nb in nbs])
        ref_n, ref_c = _reference_normals(pts, [nb for nb in nbs if len(nb) >= 3])
        assert np.isnan(n[~ok]).all() and np.isnan(curv[~ok]).all()
        assert np.max(_angle_deg(n[ok], ref_n)) < 1e-4, kw
        np.testing.assert_allclose(curv[ok], ref_c, atol=1e-9)


def test_closed_form_eigen_solver_against_lapack_including_degenerate_cases():
    rng = np.random.default_rng(11)
    mats = []
    for _ in range(2000):
        r, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        w = rng.choice([rng.uniform(0, 1, 3), [1.0, 1.0, 1e-6], [1.0, 1e-6, 1e-6], [1.0, 1.0, 1.0], [0.3, 0.3, 0.0]])
        mats.append(r @ np.diag(w) @ r.T)
    mats = np.array(mats)
    w_ref, v_ref = np.linalg.eigh(mats)
    c = np.stack([mats[:, 0, 0], mats[:, 0, 1], mats[:, 0, 2], mats[:, 1, 1], mats[:, 1, 2], mats[:, 2, 2]])
    n, curv = _smallest_eigvec(c)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(curv, w_ref[:, 0] / w_ref.sum(axis=1), atol=1e-9)
    # where the smallest eigenvalue is simple, the eigenvector is defined and must agree
    simple = (w_ref[:, 1] - w_ref[:, 0]) > 1e-3 * w_ref[:, 2]
    assert np.max(_angle_deg(n[simple], v_ref[simple, :, 0])) < 1e-5
    # otherwise any unit vector of the eigenspace is right: check the residual
    resid = np.einsum("nij,nj->ni", mats, n) - w_ref[:, :1] * n
    assert np.abs(resid).max() < 1e-6
    zero_n, zero_c = _smallest_eigvec(np.zeros((6, 2)))
    assert np.isnan(zero_n).all() and np.isnan(zero_c).all()


# -- orientation ---------------------------------------------------------------------------------
def test_normals_face_the_viewpoint_and_orient_to_overrides_it():
    pts = _noisy_plane([0, 0, 1.0], centre=(0, 0, 0))
    n_up, _ = estimate_normals(pts, viewpoint=(0, 0, 2.0))
    assert (n_up[:, 2] > 0).all()
    n_down, _ = estimate_normals(pts, viewpoint=(0, 0, -2.0))
    assert (n_down[:, 2] < 0).all()
    n_dir, _ = estimate_normals(pts, viewpoint=(0, 0, 2.0), orient_to=(0, 0, -5.0))
    assert (n_dir[:, 2] < 0).all()
    flipped = orient_normals(n_down, pts, (0, 0, 2.0))
    np.testing.assert_allclose(flipped, -n_down)
    # a sphere seen from outside: every normal has a non-negative component towards the sensor
    sph, _ = _sphere(r=0.05, centre=(0, 0, 1.0))
    n, _ = estimate_normals(sph, viewpoint=(0.0, 0.0, 0.0))
    assert (np.einsum("ij,ij->i", -sph, n) >= 0).all()


def test_orient_normals_checks_shapes_and_keeps_nan_rows():
    pts = np.array([[0, 0, 1.0], [np.nan] * 3])
    nrm = np.array([[0, 0, 1.0], [np.nan] * 3])
    out = orient_normals(nrm, pts, (0, 0, 0))
    np.testing.assert_allclose(out[0], [0, 0, -1.0])
    assert np.isnan(out[1]).all()
    with pytest.raises(InvalidParameterError, match="one row per point"):
        orient_normals(nrm[:1], pts, (0, 0, 0))
    with pytest.raises(InvalidParameterError, match="viewpoint"):
        orient_normals(nrm, pts, (0, 0))


# -- rows, NaN and degenerate input ---------------------------------------------------------------
def test_nan_rows_stay_aligned_and_isolated_points_get_nan():
    pts = _noisy_plane([0, 0, 1.0], n=500)
    organized = np.vstack([pts[:250], np.full((10, 3), np.nan), pts[250:]])
    cloud = Cloud(organized, width=51, height=10)
    n, curv = estimate_normals(cloud)
    assert n.shape == (510, 3) and curv.shape == (510,)
    assert np.isnan(n[250:260]).all() and np.isnan(curv[250:260]).all()
    assert np.isfinite(n[:250]).all() and np.isfinite(n[260:]).all()
    lonely = np.vstack([pts, [[5.0, 5.0, 5.0]]])
    n, curv = estimate_normals(lonely, radius=0.04)
    assert np.isnan(n[-1]).all() and np.isnan(curv[-1])
    assert np.isfinite(n[:-1]).all()


def test_small_clouds_use_all_points_or_give_nan():
    n, _ = estimate_normals(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0], [1, 1, 0]]) * 0.01, k=20, viewpoint=(0, 0, 1))
    np.testing.assert_allclose(n, np.tile([0, 0, 1.0], (4, 1)), atol=1e-12)
    n, curv = estimate_normals(np.array([[0, 0, 0], [1, 0, 0.0]]) * 0.01)
    assert np.isnan(n).all() and np.isnan(curv).all()


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"k": 2}, "k must be an integer >= 3"),
        ({"k": 2.5}, "k must be an integer"),
        ({"radius": 0.0}, "radius must be finite and > 0"),
        ({"radius": -1.0}, "radius"),
        ({"max_nn": 10}, "max_nn is only used with radius"),
        ({"radius": 0.01, "max_nn": 1}, "max_nn must be an integer >= 3"),
        ({"viewpoint": (0, 0)}, "viewpoint must be 3 finite numbers"),
        ({"orient_to": (0, 0, 0)}, "non-zero direction"),
    ],
)
def test_bad_parameters_raise_typed_errors(kw, match):
    with pytest.raises(InvalidParameterError, match=match):
        estimate_normals(np.random.default_rng(0).normal(size=(30, 3)), **kw)


def test_bad_points_and_params_dataclass():
    with pytest.raises(InvalidCloudError, match="transpose"):
        estimate_normals(np.zeros((3, 40)))
    assert NormalParams().k == 20 and NormalParams().viewpoint == (0.0, 0.0, 0.0)
    with pytest.raises(InvalidParameterError, match="k must be"):
        NormalParams(k=1)


# -- real data -------------------------------------------------------------------------------------
def test_real_cloud_normals_are_unit_smooth_and_match_reference(real_data):
    pts = _read_pcd(real_data / "clouds" / "haf" / "pcd2.pcd")
    assert pts.shape == (5088, 3)
    up = np.array([0, 0, 1.0])
    n, curv = estimate_normals(pts, k=20, orient_to=up)
    assert np.isfinite(n).all() and np.isfinite(curv).all()
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    assert (n @ up >= 0).all()
    # a real object surface: mostly smooth, neighbouring normals agree
    tree = cKDTree(pts)
    _, nb = tree.query(pts, k=8)
    assert np.median(_angle_deg(n[:, None, :], n[nb[:, 1:]])) < 10.0
    assert np.median(curv) < 0.05
    # exact against per-point eigh on a subset
    sub = np.arange(0, len(pts), 25)
    _, knn = tree.query(pts[sub], k=20)
    ref_n, ref_c = _reference_normals(pts, list(knn))
    assert np.max(_angle_deg(n[sub], ref_n)) < 1e-4
    np.testing.assert_allclose(curv[sub], ref_c, atol=1e-9)


def test_scipy_fallback_gives_the_same_normals(monkeypatch):
    from graspkit.cloud import filters

    pts = _noisy_plane([0.2, 0.1, 1.0], n=800, seed=4)
    fast = [estimate_normals(pts, k=15), estimate_normals(pts, radius=0.02, max_nn=12)]
    monkeypatch.setattr(filters, "_PyKDTree", None)
    slow = [estimate_normals(pts, k=15), estimate_normals(pts, radius=0.02, max_nn=12)]
    for (n_a, c_a), (n_b, c_b) in zip(fast, slow):
        assert np.max(_angle_deg(n_a, n_b)) < 1e-6
        np.testing.assert_allclose(c_a, c_b, atol=1e-12)


def test_real_kinect_scene_voxelised_then_normals_find_the_table(real_data):
    """mOSD test0: organized 640x480 Kinect frame, camera frame, labels 1-9 = table."""
    from graspkit import read_cloud
    from graspkit.cloud.filters import voxel_grid

    cloud = read_cloud(real_data / "clouds" / "pcl" / "test0.pcd")
    assert cloud.is_organized and not cloud.finite_mask.all()
    vox = voxel_grid(cloud, 0.005, fields=["label"])  # NaN rows skipped, labels by majority
    label = vox.fields["label"]
    assert set(np.unique(label)) <= set(np.unique(cloud.fields["label"]))
    table = (label >= 1) & (label <= 9)
    assert 1000 < table.sum() < len(label)
    q = vox.points[table] - vox.points[table].mean(axis=0)
    plane_normal = np.linalg.eigh(q.T @ q)[1][:, 0]
    assert np.percentile(np.abs(q @ plane_normal), 99) < 0.01  # table voxels lie on the table

    normals, curv = estimate_normals(vox.points, k=20)  # viewpoint: the camera at the origin
    assert np.isfinite(normals).all()
    assert (np.einsum("ij,ij->i", -vox.points, normals) >= 0).all()  # every normal faces the camera
    assert np.median(_angle_deg(normals[table], plane_normal)) < 6.0
    assert np.median(curv[table]) < 0.02


def test_knn_normals_on_a_plane_with_a_shared_tree():
    from scipy.spatial import cKDTree

    from graspkit.cloud.normals import knn_normals

    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-0.1, 0.1, (300, 2)), np.zeros(300)])
    n = knn_normals(cKDTree(pts), pts, 10, query=np.arange(0, 300, 7))
    assert n.shape == (43, 3)
    np.testing.assert_allclose(np.abs(n[:, 2]), 1.0, atol=1e-9)


def _split_cloud(n=9000, seed=3):
    """A curved, noisy surface large enough to be split over threads (row blocks, two halves)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-0.15, 0.15, (n, 2))
    z = 0.6 + 0.8 * (xy[:, 0] ** 2 + 0.5 * xy[:, 1] ** 2) + rng.normal(scale=3e-4, size=n)
    return np.column_stack([xy, z])


def test_threaded_split_gives_the_bits_of_one_piece(monkeypatch):
    from graspkit.cloud import _split

    pts = _split_cloud()
    assert len(_split.row_blocks(len(pts), 20)) > 1 or _split.n_workers() == 1
    modes = [{"k": 20}, {"radius": 0.01}, {"radius": 0.01, "max_nn": 15}]
    split = [estimate_normals(pts, **kw) for kw in modes]
    monkeypatch.setattr(_split, "n_workers", lambda: 1)
    assert _split.row_blocks(len(pts), 20) == [(0, len(pts))] and _split.split_halves(pts, 0.01) is None
    whole = [estimate_normals(pts, **kw) for kw in modes]
    (n_a, c_a), (n_b, c_b) = split[0], whole[0]
    assert np.array_equal(n_a, n_b) and np.array_equal(c_a, c_b)  # k-NN: row blocks change no bit
    for (n_a, c_a), (n_b, c_b) in zip(split[1:], whole[1:]):  # radius: sums in another order
        assert np.max(_angle_deg(n_a, n_b)) < 1e-5  # arccos resolves ~1e-6 deg near 1
        np.testing.assert_allclose(c_a, c_b, atol=1e-12)


def test_hybrid_on_a_large_cloud_matches_the_bounded_knn_reference():
    pts = _split_cloud(n=6000, seed=5)
    tree = cKDTree(pts)
    _, hyb = tree.query(pts, k=15, distance_upper_bound=0.01)
    nbs = [row[row < len(pts)] for row in hyb]
    saturated = np.array([len(nb) == 15 for nb in nbs])
    assert 0.2 < saturated.mean() < 1.0  # both kinds of row: capped by max_nn and by the radius
    n, curv = estimate_normals(pts, radius=0.01, max_nn=15, viewpoint=None)
    ok = np.array([len(nb) >= 3 for nb in nbs])
    ref_n, ref_c = _reference_normals(pts, [nb for nb in nbs if len(nb) >= 3])
    assert np.max(_angle_deg(n[ok], ref_n)) < 1e-4
    np.testing.assert_allclose(curv[ok], ref_c, atol=1e-9)


def test_row_blocks_and_halves_cover_the_cloud(monkeypatch):
    from graspkit.cloud import _split

    monkeypatch.setattr(_split, "n_workers", lambda: 2)
    blocks = _split.row_blocks(30_000, per_row=20)
    assert blocks[0][0] == 0 and blocks[-1][1] == 30_000 and len(blocks) >= 4
    assert all(a[1] == b[0] for a, b in zip(blocks, blocks[1:]))
    assert _split.row_blocks(1000, per_row=20) == [(0, 1000)] and _split.row_blocks(0) == []
    pts = _split_cloud(n=8000, seed=1)
    first, band, second = _split.split_halves(pts, 0.01)
    assert len(first) + len(second) == len(pts) and not np.intersect1d(first, second).size
    assert np.isin(band, second).all()
    # every pair closer than the margin lies inside one part: (first + band) or second
    pairs = cKDTree(pts).query_pairs(0.01, output_type="ndarray")
    part_a = np.zeros(len(pts), bool)
    part_a[first] = part_a[band] = True
    in_b = np.zeros(len(pts), bool)
    in_b[second] = True
    assert (part_a[pairs].all(axis=1) | in_b[pairs].all(axis=1)).all()
    monkeypatch.setattr(_split, "n_workers", lambda: 1)
    assert _split.run_parallel(lambda x: x * 2, [1, 2, 3]) == [2, 4, 6]


def test_split_inside_a_pool_thread_runs_inline(monkeypatch):
    from graspkit.cloud import _split

    monkeypatch.setattr(_split, "n_workers", lambda: 2)
    inner = _split.run_parallel(lambda x: _split.run_parallel(lambda y: y + x, [1, 2]), [10, 20])
    assert inner == [[11, 12], [21, 22]]  # no deadlock: the nested call does not wait on the pool


def test_smallest_eigvecs_match_lapack_up_to_sign() -> None:
    from graspkit.cloud.normals import smallest_eigvecs

    gen = np.random.default_rng(3)
    a = gen.normal(size=(500, 3, 3))
    a = a @ a.transpose(0, 2, 1)
    a[:3] = 0.0  # zero matrices: (1, 0, 0), as eigh gives
    a[3:6] = np.eye(3)  # repeated eigenvalues go to LAPACK
    a[6:9] = np.diag([1.0, 1.0, 1e-9])  # a flat patch
    n = smallest_eigvecs(a)
    _, v = np.linalg.eigh(a)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", n[6:], v[6:, :, 0])), 1.0, atol=1e-9)
    np.testing.assert_allclose(n[:3], np.tile([1.0, 0.0, 0.0], (3, 1)))
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
