"""Tests of graspkit.cloud.sac: the one sample-consensus kernel and its seven estimators."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graspkit.cloud import Cloud
from graspkit.cloud.sac import METHODS, SACInfo, SACParams, extract_models, fit
from graspkit.cloud.models import CylinderParams, PlaneModel, PlaneParams
from graspkit.errors import InvalidCloudError, InvalidParameterError, UnknownMethodError
from graspkit.transforms import pose_from_rt, rot_x, rot_z, transform_points

# --------------------------------------------------------------------------------------------
# synthetic scenes with known answers
# --------------------------------------------------------------------------------------------
PLANE_NORMAL = np.array([0.3, -0.2, 0.93]) / np.linalg.norm([0.3, -0.2, 0.93])
PLANE_D = -0.1


def _basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def plane_scene(n=3000, outliers=0.3, noise=0.002, seed=0):
    """A 1 m x 1 m plane with Gaussian noise plus uniform outliers in a 1.2 m cube."""
    rng = np.random.default_rng(seed)
    n_in = int(round(n * (1 - outliers)))
    u, v = _basis(PLANE_NORMAL)
    ab = rng.uniform(-0.5, 0.5, (n_in, 2))
    pts = -PLANE_D * PLANE_NORMAL + ab[:, :1] * u + ab[:, 1:] * v
    pts += rng.normal(0.0, noise, (n_in, 1)) * PLANE_NORMAL
    out = rng.uniform(-0.6, 0.6, (n - n_in, 3))
    X = np.vstack([pts, out])
    label = np.r_[np.ones(n_in, bool), np.zeros(n - n_in, bool)]
    perm = rng.permutation(n)
    return X[perm], label[perm]


CAN_RADIUS = 0.0385  # tennis-ball can (thesis: cylindrical items such as the tennis-ball container)
CAN_AXIS = np.array([0.1, 0.2, 1.0]) / np.linalg.norm([0.1, 0.2, 1.0])
CAN_CENTER = np.array([0.2, 0.1, 0.8])


def cylinder_scene(n=3000, outliers=0.3, noise=0.001, normal_noise=0.03, seed=0, radius=CAN_RADIUS):
    """A partial view (about 200 degrees) of a 25 cm can, with normals, plus uniform outliers."""
    rng = np.random.default_rng(seed)
    n_in = int(round(n * (1 - outliers)))
    u, v = _basis(CAN_AXIS)
    th = rng.uniform(-1.75, 1.75, n_in)
    z = rng.uniform(-0.125, 0.125, n_in)
    radial = np.cos(th)[:, None] * u + np.sin(th)[:, None] * v
    pts = CAN_CENTER + z[:, None] * CAN_AXIS + (radius + rng.normal(0, noise, n_in))[:, None] * radial
    nrm = radial + rng.normal(0, normal_noise, (n_in, 3))
    out = CAN_CENTER + rng.uniform(-0.15, 0.15, (n - n_in, 3))
    out_n = rng.normal(size=(n - n_in, 3))
    X = np.vstack([pts, out])
    N = np.vstack([nrm, out_n])
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    label = np.r_[np.ones(n_in, bool), np.zeros(n - n_in, bool)]
    perm = rng.permutation(n)
    return X[perm], N[perm], label[perm]


def f1(mask: np.ndarray, label: np.ndarray) -> float:
    tp = np.count_nonzero(mask & label)
    return 2.0 * tp / max(np.count_nonzero(mask) + np.count_nonzero(label), 1)


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(min(1.0, abs(float(a @ b)) / np.linalg.norm(a) / np.linalg.norm(b)))))


# --------------------------------------------------------------------------------------------
# planted plane: every estimator, 0-60 % outliers
# --------------------------------------------------------------------------------------------
# LMedS breaks down at 50 % outliers (its median then lies among the outliers): tested up to 40 %.
PLANE_CASES = [(m, o) for m in METHODS for o in (0.0, 0.3, 0.6) if not (m == "lmeds" and o > 0.4)]
PLANE_CASES += [("lmeds", 0.4)]


@pytest.mark.parametrize("method,outliers", PLANE_CASES)
def test_planted_plane_recovered(method, outliers):
    X, label = plane_scene(n=3000, outliers=outliers, seed=1)
    params, mask, info = fit(X, "plane", method=method, threshold=0.01, rng=3)
    assert isinstance(params, PlaneParams) and isinstance(info, SACInfo)
    assert info.found and info.method == method
    score = f1(mask, label)
    # stated tolerances: normal within 0.5 degree, offset within 2 mm, inlier F1 >= 0.95
    assert angle_deg(params.normal, PLANE_NORMAL) < 0.5, f"{method} @ {outliers:.0%}: normal off"
    assert abs(abs(params.d) - abs(PLANE_D)) < 2e-3
    assert score >= 0.95, f"{method} @ {outliers:.0%} outliers: inlier F1 = {score:.3f}"
    assert info.n_inliers == np.count_nonzero(mask)
    assert 1 <= info.iterations <= 1000 and info.draws >= info.iterations


def test_plane_point_property_and_array_roundtrip():
    X, _ = plane_scene(n=1000, outliers=0.0, seed=2)
    params, _, _ = fit(X, "plane", rng=0)
    assert abs(params.signed_distance(params.point[None])[0]) < 1e-12
    rebuilt = PlaneModel().from_array(params.as_array())
    np.testing.assert_allclose(rebuilt.as_array(), params.as_array())


def test_same_seed_same_result():
    X, _ = plane_scene(n=2000, outliers=0.5, seed=4)
    for method in METHODS:
        a = fit(X, "plane", method=method, rng=11)
        b = fit(X, "plane", method=method, rng=11)
        np.testing.assert_array_equal(a[0].as_array(), b[0].as_array())
        np.testing.assert_array_equal(a[1], b[1])
        assert a[2].iterations == b[2].iterations


def test_nan_rows_are_never_inliers_and_mask_covers_input():
    X, label = plane_scene(n=2000, outliers=0.2, seed=5)
    X = X.copy()
    X[::7] = np.nan
    params, mask, info = fit(X, "plane", rng=0)
    assert mask.shape == (len(X),)
    assert not mask[::7].any()
    assert info.n_points == len(X) - len(X[::7])
    assert f1(mask, label & np.isfinite(X).all(axis=1)) > 0.95


def test_cloud_input_and_open3d_like_input():
    X, _ = plane_scene(n=1000, outliers=0.1, seed=6)
    p1, m1, _ = fit(Cloud(X), "plane", rng=1)
    p2, m2, _ = fit(X.tolist(), "plane", rng=1)
    np.testing.assert_allclose(p1.as_array(), p2.as_array())
    np.testing.assert_array_equal(m1, m2)


# --------------------------------------------------------------------------------------------
# degenerate input and bad parameters
# --------------------------------------------------------------------------------------------
def test_collinear_cloud_gives_empty_result_without_looping():
    t = np.linspace(0, 1, 200)
    X = np.column_stack([t, 2 * t, -t])
    params, mask, info = fit(X, "plane", method="ransac", max_iterations=50, rng=0)
    assert params is None and not mask.any() and not info.found
    assert "degenerate" in info.reason
    assert info.draws <= 10 * 50


def test_cloud_smaller_than_minimal_sample():
    params, mask, info = fit(np.eye(3)[:2], "plane")
    assert params is None and mask.shape == (2,) and not mask.any()
    assert "fewer than the minimal sample" in info.reason


def test_all_points_identical():
    params, mask, info = fit(np.ones((50, 3)), "plane")
    assert params is None and not mask.any()
    assert "identical" in info.reason


def test_no_model_with_enough_inliers():
    X, _ = plane_scene(n=300, outliers=1.0, seed=7)
    params, mask, info = fit(X, "plane", method="ransac", threshold=0.001, min_inliers=100, rng=0)
    assert params is None and not mask.any()
    assert "min_inliers=100" in info.reason


@pytest.mark.parametrize("threshold", [0.0, -0.01, float("nan"), float("inf")])
def test_bad_threshold_raises(threshold):
    X, _ = plane_scene(n=100)
    with pytest.raises(InvalidParameterError, match="threshold"):
        fit(X, "plane", threshold=threshold)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"max_iterations": 0}, "max_iterations"),
        ({"confidence": 1.0}, "confidence"),
        ({"confidence": 0.0}, "confidence"),
        ({"batch_size": 0}, "batch_size"),
    ],
)
def test_bad_parameters_raise(kwargs, match):
    X, _ = plane_scene(n=100)
    with pytest.raises(InvalidParameterError, match=match):
        fit(X, "plane", **kwargs)


def test_unknown_method_and_model_list_valid_ones():
    X, _ = plane_scene(n=100)
    with pytest.raises(UnknownMethodError, match="prosac"):
        fit(X, "plane", method="magsac")
    with pytest.raises(UnknownMethodError, match="cylinder"):
        fit(X, "torus")


def test_bad_points_raise():
    with pytest.raises(InvalidCloudError):
        fit(np.zeros((3, 10)), "plane")


def test_sac_params_object():
    X, label = plane_scene(n=2000, outliers=0.4, seed=8)
    sp = SACParams(method="msac", threshold=0.01, max_iterations=200)
    params, mask, info = fit(X, "plane", sac_params=sp, rng=0)
    assert info.method == "msac" and f1(mask, label) > 0.95
    with pytest.raises(UnknownMethodError):
        SACParams(method="nope")


# --------------------------------------------------------------------------------------------
# iterative extraction
# --------------------------------------------------------------------------------------------
def test_extract_models_finds_planes_largest_first():
    rng = np.random.default_rng(0)
    floor = np.column_stack([rng.uniform(-1, 1, (3000, 2)), rng.normal(0, 0.002, 3000)])
    wall = np.column_stack([rng.normal(1.2, 0.002, 1500), rng.uniform(-1, 1, (1500, 2))])
    noise = rng.uniform(-1, 1.2, (300, 3))
    X = np.vstack([wall, floor, noise])
    models = extract_models(X, "plane", threshold=0.01, n_models=3, rng=1)
    assert len(models) >= 2
    (p0, m0), (p1, m1) = models[:2]
    assert angle_deg(p0.normal, [0, 0, 1]) < 1.0 and angle_deg(p1.normal, [1, 0, 0]) < 1.0
    assert m0.sum() >= m1.sum() and not (m0 & m1).any()


# --------------------------------------------------------------------------------------------
# planted cylinder: every estimator, 0-60 % outliers; the tennis-ball can
# --------------------------------------------------------------------------------------------
CYL_CASES = [(m, o) for m in METHODS for o in (0.0, 0.3, 0.6) if not (m == "lmeds" and o > 0.4)]


@pytest.mark.parametrize("method,outliers", CYL_CASES)
def test_planted_cylinder_recovered(method, outliers):
    X, N, label = cylinder_scene(n=3000, outliers=outliers, seed=1)
    params, mask, info = fit(X, "cylinder", method=method, normals=N, threshold=0.01, rng=2)
    assert isinstance(params, CylinderParams)
    score = f1(mask, label)
    # stated tolerances: radius within 1 mm, axis within 1 degree, axis through the can, F1 >= 0.95
    assert abs(params.radius - CAN_RADIUS) < 1e-3, f"{method} @ {outliers:.0%}: r = {params.radius:.4f}"
    assert angle_deg(params.axis, CAN_AXIS) < 1.0
    assert np.linalg.norm(np.cross(params.point_on_axis - CAN_CENTER, CAN_AXIS)) < 2e-3
    assert score >= 0.95, f"{method} @ {outliers:.0%} outliers: inlier F1 = {score:.3f}"


def test_tennis_ball_can_radius_with_estimated_normals():
    """The thesis's cylindrical item: r = 3.85 cm found within 3 mm from PCA normals (k = 20)."""
    from graspkit.cloud.normals import estimate_normals

    X, _, label = cylinder_scene(n=4000, outliers=0.3, noise=0.0015, seed=3)
    normals, _ = estimate_normals(X, k=20, viewpoint=None)
    params, mask, info = fit(X, "cylinder", normals=normals, threshold=0.01, rng=0)
    assert abs(params.radius - CAN_RADIUS) < 3e-3, f"radius {params.radius * 100:.2f} cm"
    assert angle_deg(params.axis, CAN_AXIS) < 3.0
    # PCA normals are noisy (several degrees), so at w = 0.1 the angle term rejects many surface
    # points; a looser threshold with a smaller weight keeps them (F1 0.53 -> 0.99).
    params, mask, info = fit(X, "cylinder", normals=normals, threshold=0.02, normal_distance_weight=0.05, rng=0)
    assert abs(params.radius - CAN_RADIUS) < 3e-3
    assert f1(mask, label) >= 0.95, f"F1 = {f1(mask, label):.3f}"


def test_cylinder_needs_normals():
    X, _, _ = cylinder_scene(n=200)
    with pytest.raises(InvalidParameterError, match="normals"):
        fit(X, "cylinder")
    with pytest.raises(InvalidParameterError, match="shape"):
        fit(X, "cylinder", normals=np.zeros((10, 3)))


def test_cylinder_radius_limits_and_axis_constraint():
    X, N, _ = cylinder_scene(n=2000, outliers=0.2, seed=4)
    p, _, _ = fit(X, "cylinder", normals=N, radius_limits=(0.03, 0.05), rng=0)
    assert 0.03 <= p.radius <= 0.05
    # an axis far from the can's: no valid hypothesis at all, hence an empty result
    side = np.cross(CAN_AXIS, [1.0, 0.0, 0.0])
    p, mask, info = fit(X, "cylinder", normals=N, axis=side, eps_angle=0.05, rng=0, max_iterations=50)
    assert p is None or angle_deg(p.axis, side) <= np.degrees(0.05) + 1e-6
    p, _, _ = fit(X, "cylinder", normals=N, axis=CAN_AXIS + [0.02, 0, 0], eps_angle=0.1, rng=0)
    assert angle_deg(p.axis, CAN_AXIS) < 1.0


def test_nan_normals_rows_are_ignored():
    X, N, label = cylinder_scene(n=2000, outliers=0.2, seed=5)
    N = N.copy()
    N[::5] = np.nan
    p, mask, _ = fit(X, "cylinder", normals=N, rng=0)
    assert not mask[::5].any()
    assert abs(p.radius - CAN_RADIUS) < 1e-3


# --------------------------------------------------------------------------------------------
# equivariance under rigid transforms, reproducibility
# --------------------------------------------------------------------------------------------
rigid = st.tuples(
    st.floats(-np.pi, np.pi), st.floats(-np.pi, np.pi), st.floats(-np.pi, np.pi), st.floats(-2, 2), st.floats(-2, 2), st.floats(-2, 2)
)


def _pose(params6):
    a, b, c, tx, ty, tz = params6
    R = rot_z(a) @ rot_x(b) @ rot_z(c)
    return pose_from_rt(R, np.array([tx, ty, tz])), R


@settings(max_examples=12, deadline=None)
@given(rigid, st.sampled_from(["prosac", "msac", "lmeds"]))
def test_plane_fit_is_equivariant_under_rigid_transforms(params6, method):
    X, _ = plane_scene(n=1500, outliers=0.3, seed=9)
    T, R = _pose(params6)
    p0, m0, _ = fit(X, "plane", method=method, rng=5)
    p1, m1, _ = fit(transform_points(T, X), "plane", method=method, rng=5)
    n_expected = R @ p0.normal
    assert angle_deg(p1.normal, n_expected) < 0.05
    # the transformed plane contains the transformed point of the original plane
    q = transform_points(T, p0.point[None])
    assert abs(p1.signed_distance(q)[0]) < 1e-4
    assert np.count_nonzero(m0 != m1) <= 3  # borderline points may flip by rounding


@settings(max_examples=6, deadline=None)
@given(rigid)
def test_cylinder_fit_is_equivariant_under_rigid_transforms(params6):
    X, N, _ = cylinder_scene(n=1500, outliers=0.3, seed=10)
    T, R = _pose(params6)
    p0, m0, _ = fit(X, "cylinder", normals=N, rng=5)
    p1, m1, _ = fit(transform_points(T, X), "cylinder", normals=N @ R.T, rng=5)
    assert abs(p1.radius - p0.radius) < 1e-5
    assert angle_deg(p1.axis, R @ p0.axis) < 0.05
    c0 = transform_points(T, p0.point_on_axis[None])[0]
    assert np.linalg.norm(np.cross(p1.point_on_axis - c0, p1.axis)) < 1e-4
    assert np.count_nonzero(m0 != m1) <= 3


def test_same_seed_same_cylinder_and_generator_input():
    X, N, _ = cylinder_scene(n=1500, outliers=0.4, seed=11)
    a = fit(X, "cylinder", normals=N, method="rmsac", rng=3)
    b = fit(X, "cylinder", normals=N, method="rmsac", rng=np.random.default_rng(3))
    np.testing.assert_array_equal(a[0].as_array(), b[0].as_array())
    np.testing.assert_array_equal(a[1], b[1])


# --------------------------------------------------------------------------------------------
# estimator specifics
# --------------------------------------------------------------------------------------------
def test_prosac_uses_the_ranking():
    X, label = plane_scene(n=3000, outliers=0.6, seed=12)
    good = fit(X, "plane", method="prosac", scores=label.astype(float), rng=0, batch_size=8)
    assert good[2].iterations <= 16  # top-ranked points are all inliers: stops after a batch or two
    bad = fit(X, "plane", method="prosac", scores=-label.astype(float), rng=0, batch_size=8)
    assert bad[2].iterations > good[2].iterations
    assert f1(bad[1], label) > 0.95  # the sets grow to the whole cloud, so it still succeeds
    with pytest.raises(InvalidParameterError, match="scores"):
        fit(X, "plane", scores=np.ones(5))


def test_prosac_default_ranking_uses_cloud_curvature():
    X, label = plane_scene(n=2000, outliers=0.5, seed=13)
    curvature = np.where(label, 0.001, 0.2)
    with_curv = fit(Cloud(X, {"curvature": curvature}), "plane", rng=0, batch_size=8)
    assert with_curv[2].iterations <= 16 and f1(with_curv[1], label) > 0.95


def test_randomized_estimators_pretest_before_full_scoring():
    X, label = plane_scene(n=3000, outliers=0.5, seed=14)
    for method in ("rransac", "rmsac"):
        _, mask, info = fit(X, method=method, rng=0)
        assert info.n_evaluated < info.iterations / 2
        assert f1(mask, label) > 0.95


def test_lmeds_derives_its_threshold_from_the_robust_sigma():
    X, label = plane_scene(n=3000, outliers=0.2, noise=0.002, seed=15)
    _, mask, info = fit(X, method="lmeds", threshold=0.5, rng=0)  # the threshold is not used
    assert 0.001 < info.sigma < 0.004
    assert info.threshold == pytest.approx(2.5 * info.sigma)
    assert f1(mask, label) > 0.95


def test_adaptive_termination_and_iteration_cap():
    X, _ = plane_scene(n=2000, outliers=0.0, seed=16)
    _, _, info = fit(X, method="ransac", batch_size=8, rng=0)
    assert info.converged and info.iterations <= 16
    X, _ = plane_scene(n=2000, outliers=0.9, seed=16)
    _, _, info = fit(X, method="ransac", max_iterations=10, rng=0)
    assert info.iterations == 10 and not info.converged and "max_iterations" in info.reason


def test_plane_axis_constraint_and_angle_range():
    rng = np.random.default_rng(0)
    floor = np.column_stack([rng.uniform(-1, 1, (1000, 2)), rng.normal(0, 0.002, 1000)])
    wall = np.column_stack([rng.normal(1.2, 0.002, 2000), rng.uniform(-1, 1, (2000, 2))])
    X = np.vstack([floor, wall])
    p, _, _ = fit(X, "plane", axis=(0, 0, 1), eps_angle=0.1, rng=0)  # perpendicular to z: the floor
    assert angle_deg(p.normal, [0, 0, 1]) < 1.0
    p, _, _ = fit(X, "plane", axis=(0, 0, 1), angle_range=(np.pi / 2 - 0.1, np.pi / 2), rng=0)  # parallel to z
    assert angle_deg(p.normal, [1, 0, 0]) < 1.0


def test_plane_from_point_and_normal():
    X, label = plane_scene(n=2000, outliers=0.3, seed=17)
    N = np.tile(PLANE_NORMAL, (len(X), 1)) + np.random.default_rng(0).normal(0, 0.02, (len(X), 3))
    p, mask, info = fit(X, "plane", from_normals=True, normals=N, rng=0)
    assert angle_deg(p.normal, PLANE_NORMAL) < 0.5 and f1(mask, label) > 0.95


def test_sphere_and_line():
    rng = np.random.default_rng(1)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    S = np.vstack([[0.1, 0.2, 0.3] + 0.05 * d + rng.normal(0, 5e-4, (2000, 3)), rng.uniform(-0.2, 0.5, (1000, 3))])
    for method in ("prosac", "msac", "mlesac"):
        p, mask, _ = fit(S, "sphere", method=method, threshold=0.003, rng=0)
        assert np.linalg.norm(p.center - [0.1, 0.2, 0.3]) < 1e-3 and abs(p.radius - 0.05) < 1e-3
        assert f1(mask, np.r_[np.ones(2000, bool), np.zeros(1000, bool)]) > 0.95
    t = rng.uniform(0, 1, 500)
    L = np.vstack([np.outer(t, [1, 2, 2]) / 3 + rng.normal(0, 1e-3, (500, 3)), rng.uniform(0, 1, (500, 3))])
    p, mask, _ = fit(L, "line", threshold=0.005, rng=0)
    assert angle_deg(p.direction, [1, 2, 2]) < 0.5 and mask[:500].mean() > 0.98


class _HorizontalPlane:
    """A user model: planes z = h, from one point (not batched, duck-typed)."""

    min_samples = 1

    def estimate(self, sample, normals=None):
        return np.array([sample[0, 2]])

    def residuals(self, params, points, normals=None):
        return np.abs(points[:, 2] - params[0])

    def refit(self, points, normals=None, init=None):
        return np.array([np.median(points[:, 2])])


def test_user_model_plugs_in():
    rng = np.random.default_rng(2)
    X = np.vstack([np.column_stack([rng.uniform(0, 1, (600, 2)), 0.3 + rng.normal(0, 1e-3, 600)]), rng.uniform(0, 1, (400, 3))])
    params, mask, info = fit(X, _HorizontalPlane(), method="msac", threshold=0.005, rng=0)
    assert abs(params[0] - 0.3) < 1e-3 and mask[:600].mean() > 0.98 and info.model == "_HorizontalPlane"
    with pytest.raises(InvalidParameterError, match="only apply to a model given by name"):
        fit(X, _HorizontalPlane(), axis=(0, 0, 1))
    with pytest.raises(InvalidParameterError, match="lacks"):
        fit(X, object())


# --------------------------------------------------------------------------------------------
# real clouds (mOSD Kinect scenes, tests/data/clouds/pcl)
# --------------------------------------------------------------------------------------------
def test_real_test0_largest_plane_is_the_table(real_data):
    import graspkit

    cloud = graspkit.read_cloud(real_data / "clouds" / "pcl" / "test0.pcd")
    label = cloud.fields["label"].astype(int).ravel()
    table = (label >= 1) & (label <= 9)
    params, mask, info = fit(cloud, "plane", threshold=0.01, rng=0)
    score = f1(mask, table)
    assert score >= 0.95, f"table inlier F1 = {score:.3f}"
    models = extract_models(cloud, "plane", threshold=0.01, n_models=2, rng=0)
    assert f1(models[0][1], table) >= 0.95  # the largest extracted plane is the table too


def _side_circle_radius(points, normals, up):
    """Reference radius: circle fit of the object's side points projected along the table normal."""
    from scipy.optimize import least_squares

    side = np.abs(normals @ up) < 0.3
    u = np.cross(up, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(up, u)
    Q = np.column_stack([points[side] @ u, points[side] @ v])
    sol = least_squares(lambda x: np.linalg.norm(Q - x[:2], axis=1) - x[2], np.r_[Q.mean(0), 0.05], loss="soft_l1", f_scale=0.003)
    return float(sol.x[2])


def test_real_test31_cylinder_radius_per_object(real_data):
    import graspkit
    from graspkit.cloud.normals import estimate_normals

    cloud = graspkit.read_cloud(real_data / "clouds" / "pcl" / "test31.pcd")
    label = cloud.fields["label"].astype(int).ravel()
    finite = cloud.finite_mask
    table, _, _ = fit(cloud, "plane", rng=0)
    normals, _ = estimate_normals(cloud, k=20)
    objects = sorted(set(np.unique(label[finite] // 10)) - {0, 1})
    assert len(objects) == 3
    upright = dict(axis=table.normal, eps_angle=np.deg2rad(10.0))
    for obj in objects:
        sel = finite & (label // 10 == obj)
        P, N = cloud.points[sel], normals[sel]
        ref = _side_circle_radius(P, N, table.normal)
        # The objects stand on the table, so the axis is constrained to its normal: object 2 is a
        # short wide box whose large lid is explained as well by a ~18 cm cylinder lying in the
        # lid plane (more inliers than its side), which the constraint rules out.
        params, mask, info = fit(P, "cylinder", normals=N, threshold=0.01, radius_limits=(0.005, 0.2), rng=0, **upright)
        assert params is not None, info.reason
        # consistent with the object's points: within 4 mm of the side-point circle, upright on the table
        assert abs(params.radius - ref) < 4e-3, f"object {obj}: r = {params.radius:.4f}, points say {ref:.4f}"
        assert angle_deg(params.axis, table.normal) < 10.0
        dist = np.linalg.norm(np.cross(P[mask] - params.point_on_axis, params.axis), axis=1)
        assert abs(np.median(dist) - params.radius) < 2e-3
        if obj != 2:  # the tall cans need no constraint
            free, _, _ = fit(P, "cylinder", normals=N, threshold=0.01, radius_limits=(0.005, 0.2), rng=0)
            assert abs(free.radius - ref) < 4e-3 and angle_deg(free.axis, table.normal) < 5.0


def test_normals_filter_rows_only_when_the_model_uses_them():
    X, label = plane_scene(n=1500, outliers=0.2, seed=18)
    N = np.tile(PLANE_NORMAL, (len(X), 1))
    N[::3] = np.nan  # e.g. estimate_normals on sparse points
    _, mask, info = fit(Cloud(X, {"normals": N}), "plane", rng=0)  # a plain plane ignores normals
    assert info.n_points == len(X) and mask[::3].any()
    _, mask, info = fit(Cloud(X, {"normals": N}), "plane", normal_distance_weight=0.1, rng=0)
    assert info.n_points == len(X) - len(X[::3]) and not mask[::3].any()


def test_msac_cost_is_truncated_quadratic_in_unit_range():
    from graspkit.cloud.sac import msac_cost

    assert msac_cost(np.zeros(4), 0.01) == 0.0
    assert msac_cost(np.full(3, 0.5), 0.01) == 1.0
    assert msac_cost(np.array([0.005, 1.0]), 0.01) == pytest.approx((0.25 + 1.0) / 2)
    assert msac_cost(np.zeros(0), 0.01) == 1.0
