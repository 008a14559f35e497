"""Tests of graspkit.cloud.models: estimate / residuals / refit / degeneracy of each model."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from graspkit.cloud.models import (
    CylinderModel,
    CylinderParams,
    LineModel,
    LineParams,
    PlaneModel,
    PlaneParams,
    PreparedPoints,
    SphereModel,
    SphereParams,
    make_model,
)
from graspkit.errors import InvalidParameterError, UnknownMethodError

rng0 = np.random.default_rng(0)


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


# --------------------------------------------------------------------------------------------
# parameter dataclasses
# --------------------------------------------------------------------------------------------
def test_params_roundtrip_and_validation():
    cases = [
        (PlaneModel(), PlaneParams([0, 0, 2.0], -0.5)),
        (CylinderModel(), CylinderParams([1, 2, 3], [0, 3.0, 0], 0.04)),
        (SphereModel(), SphereParams([1, 2, 3], 0.1)),
        (LineModel(), LineParams([0, 0, 1], [1, 1, 0])),
    ]
    for model, params in cases:
        arr = params.as_array()
        assert arr.shape == (model.n_params,)
        np.testing.assert_allclose(model.from_array(arr).as_array(), arr)
    assert np.allclose(PlaneParams([0, 0, 2.0], -0.5).normal, [0, 0, 1])  # normalised
    np.testing.assert_allclose(PlaneParams([0, 0, 1], -0.5).point, [0, 0, 0.5])
    with pytest.raises(InvalidParameterError, match="normal"):
        PlaneParams([0, 0, 0], 1.0)
    with pytest.raises(InvalidParameterError, match="axis"):
        CylinderParams([0, 0, 0], [np.nan, 0, 1], 0.1)


def test_plane_orientation_towards_viewpoint():
    p = PlaneParams([0, 0, 1], -1.0)  # z = 1
    assert p.oriented_towards([0, 0, 0]).normal[2] == -1.0
    assert p.oriented_towards([0, 0, 5]) is p


def test_make_model_errors():
    with pytest.raises(UnknownMethodError, match="sphere"):
        make_model("cone")
    with pytest.raises(InvalidParameterError, match="bad option"):
        make_model("plane", radius_limits=(0, 1))
    with pytest.raises(InvalidParameterError, match="normal_distance_weight"):
        make_model("cylinder", normal_distance_weight=1.5)
    with pytest.raises(InvalidParameterError, match="radius_limits"):
        make_model("cylinder", radius_limits=(0.2, 0.1))
    with pytest.raises(InvalidParameterError, match="eps_angle"):
        make_model("plane", axis=(0, 0, 1), eps_angle=0.0)
    with pytest.raises(InvalidParameterError, match="need an axis"):
        make_model("plane", eps_angle=0.1)


# --------------------------------------------------------------------------------------------
# plane
# --------------------------------------------------------------------------------------------
def test_plane_estimate_exact_and_degenerate():
    m = PlaneModel()
    p = m.estimate(np.array([[0, 0, 1.0], [1, 0, 1], [0, 1, 1]]))
    assert isinstance(p, PlaneParams) and abs(abs(p.normal[2]) - 1) < 1e-12 and abs(abs(p.d) - 1) < 1e-12
    assert m.estimate(np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2.0]])) is None  # collinear
    assert m.estimate(np.ones((3, 3))) is None  # coincident
    assert m.is_degenerate(np.array([[0, 0, 0], [1, 1, 1], [3, 3, 3.0]]))
    with pytest.raises(InvalidParameterError, match="shape"):
        m.estimate(np.zeros((2, 3)))


def test_plane_batched_matches_single():
    m = PlaneModel()
    S = rng0.normal(size=(50, 3, 3))
    S[7] = [[0, 0, 0], [1, 0, 0], [2, 0, 0]]
    arr, valid = m.estimate(S)
    assert arr.shape == (50, 4) and valid.shape == (50,) and not valid[7] and valid.sum() == 49
    for h in (0, 13, 49):
        np.testing.assert_allclose(arr[h], m.estimate(S[h]).as_array())
    np.testing.assert_array_equal(m.is_degenerate(S), ~valid)


def test_plane_residuals_single_and_batched():
    m = PlaneModel()
    pts = rng0.normal(size=(100, 3))
    p = PlaneParams(_unit([1, 2, 3]), 0.3)
    r = m.residuals(p, pts)
    np.testing.assert_allclose(r, np.abs(pts @ p.normal + 0.3))
    stack = np.vstack([p.as_array(), PlaneParams([0, 0, 1], 0).as_array()])
    R = m.residuals(stack, pts)
    assert R.shape == (2, 100)
    np.testing.assert_allclose(R[1], np.abs(pts[:, 2]))


def test_plane_normal_weighted_residual():
    m = PlaneModel(normal_distance_weight=0.25)
    pts = np.array([[0, 0, 0.1], [0, 0, 0.0]])
    nrm = np.array([[0, 0, 1.0], [1, 0, 0]])
    r = m.residuals(PlaneParams([0, 0, 1], 0), pts, nrm)
    np.testing.assert_allclose(r, [0.75 * 0.1, 0.25 * np.pi / 2])
    np.testing.assert_allclose(m.residuals(PlaneParams([0, 0, 1], 0), pts), [0.1, 0.0])  # no normals


def test_plane_refit_is_total_least_squares():
    n = _unit([0.2, -0.1, 1])
    u = _unit(np.cross(n, [1, 0, 0]))
    v = np.cross(n, u)
    ab = rng0.uniform(-1, 1, (500, 2))
    pts = 0.4 * n + ab[:, :1] * u + ab[:, 1:] * v + rng0.normal(0, 1e-3, (500, 1)) * n
    p = PlaneModel().refit(pts, init=PlaneParams(n, -0.4))
    assert np.degrees(np.arccos(p.normal @ n)) < 0.1 and abs(p.d + 0.4) < 1e-3
    assert PlaneModel().refit(np.outer(np.arange(10.0), [1, 1, 1])) is None  # collinear


def test_plane_from_normals_sample():
    m = PlaneModel(from_normals=True)
    assert m.min_samples == 1 and m.needs_normals
    p = m.estimate(np.array([[0, 0, 2.0]]), np.array([[0, 0, 3.0]]))
    np.testing.assert_allclose(p.as_array(), [0, 0, 1, -2])
    with pytest.raises(InvalidParameterError, match="needs the normals"):
        m.estimate(np.array([[0, 0, 2.0]]))


def test_plane_axis_constraint_rejects_tilted_planes():
    m = PlaneModel(axis=(0, 0, 1), eps_angle=np.deg2rad(5))
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    tilted = np.array([[0, 0, 0], [1, 0, 0.5], [0, 1, 0.0]])
    assert m.estimate(flat) is not None and m.estimate(tilted) is None


# --------------------------------------------------------------------------------------------
# cylinder
# --------------------------------------------------------------------------------------------
def _cyl_points(c, a, r, thetas, heights):
    a = _unit(a)
    u = _unit(np.cross(a, [1, 0, 0] if abs(a[0]) < 0.9 else [0, 1, 0]))
    v = np.cross(a, u)
    radial = np.cos(thetas)[:, None] * u + np.sin(thetas)[:, None] * v
    return c + heights[:, None] * a + r * radial, radial


def test_cylinder_estimate_exact_from_two_points_and_normals():
    c, a, r = np.array([0.1, -0.2, 0.5]), _unit([0.3, 0.1, 1]), 0.0385
    P, N = _cyl_points(c, a, r, np.array([0.3, 2.0]), np.array([-0.05, 0.08]))
    p = CylinderModel().estimate(P, N)
    assert isinstance(p, CylinderParams)
    assert abs(p.radius - r) < 1e-12 and abs(abs(p.axis @ a) - 1) < 1e-12
    assert np.linalg.norm(np.cross(p.point_on_axis - c, a)) < 1e-12
    # parallel normals (two points on one generatrix): degenerate
    P2, N2 = _cyl_points(c, a, r, np.array([0.3, 0.3]), np.array([-0.05, 0.08]))
    assert CylinderModel().estimate(P2, N2) is None
    assert CylinderModel().is_degenerate(P2, N2)


def test_cylinder_residual_mixes_distance_and_normal_angle():
    c, a, r = np.zeros(3), np.array([0, 0, 1.0]), 0.05
    m = CylinderModel(normal_distance_weight=0.2)
    pts = np.array([[0.06, 0, 0], [0.05, 0, 0.3], [0, 0.05, 0]])
    nrm = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # radial, axial (90 deg), inward (0 deg)
    res = m.residuals(CylinderParams(c, a, r), pts, nrm)
    np.testing.assert_allclose(res, [0.8 * 0.01, 0.2 * np.pi / 2, 0.0], atol=1e-12)
    np.testing.assert_allclose(m.residuals(CylinderParams(c, a, r), pts), [0.01, 0, 0], atol=1e-12)


def test_cylinder_batched_residuals_match_brute_force():
    m = CylinderModel(normal_distance_weight=0.1)
    pts = rng0.normal(size=(300, 3))
    nrm = rng0.normal(size=(300, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    hyps = [CylinderParams(rng0.normal(size=3), rng0.normal(size=3), 0.3) for _ in range(4)]
    R = m.residuals(np.vstack([h.as_array() for h in hyps]), pts, nrm)
    for h, row in zip(hyps, R):
        q = pts - h.point_on_axis
        radial = q - np.outer(q @ h.axis, h.axis)
        dist = np.linalg.norm(radial, axis=1)
        ang = np.arccos(np.clip(np.abs(np.einsum("ij,ij->i", nrm, radial) / dist), 0, 1))
        np.testing.assert_allclose(row, 0.1 * ang + 0.9 * np.abs(dist - 0.3), atol=1e-9)


def test_cylinder_refit_recovers_from_a_perturbed_start():
    c, a, r = np.array([0.0, 0.1, 0.7]), _unit([0.1, 0.8, 0.6]), 0.0385
    th = rng0.uniform(-1.5, 1.5, 2000)
    P, _ = _cyl_points(c, a, r, th, rng0.uniform(-0.1, 0.1, 2000))
    P += rng0.normal(0, 5e-4, P.shape)
    init = CylinderParams(c + [0.004, -0.003, 0.002], _unit(a + [0.05, 0, 0.03]), 0.033)
    p = CylinderModel().refit(P, init=init)
    assert abs(p.radius - r) < 3e-4 and np.degrees(np.arccos(abs(p.axis @ a))) < 0.5
    # the refit's axis point is the inliers' centroid projected on the axis
    assert abs((P.mean(0) - p.point_on_axis) @ p.axis) < 1e-9
    assert CylinderModel().refit(P) is None  # needs a start
    assert CylinderModel(radius_limits=(0.05, 0.1)).refit(P, init=init) is None  # outside the limits


def test_cylinder_constraints_in_estimate():
    c, a, r = np.zeros(3), np.array([0, 0, 1.0]), 0.05
    P, N = _cyl_points(c, a, r, np.array([0.0, 1.5]), np.array([0.0, 0.1]))
    assert CylinderModel(radius_limits=(0.06, 0.1)).estimate(P, N) is None
    assert CylinderModel(axis=(1, 0, 0), eps_angle=0.2).estimate(P, N) is None
    assert CylinderModel(axis=(0, 0.05, 1), eps_angle=0.1).estimate(P, N) is not None
    assert CylinderModel(axis=(1, 0, 0), angle_range=(1.4, np.pi / 2)).estimate(P, N) is not None


# --------------------------------------------------------------------------------------------
# sphere and line
# --------------------------------------------------------------------------------------------
def test_sphere_estimate_refit_and_degenerate():
    c, r = np.array([0.3, -0.1, 0.2]), 0.07
    d = rng0.normal(size=(400, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    P = c + r * d
    p = SphereModel().estimate(P[:4])
    assert np.allclose(p.center, c, atol=1e-10) and abs(p.radius - r) < 1e-10
    np.testing.assert_allclose(SphereModel().residuals(p, P), 0, atol=1e-10)
    coplanar = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]])
    assert SphereModel().estimate(coplanar) is None
    q = SphereModel().refit(P + rng0.normal(0, 1e-3, P.shape))
    assert np.linalg.norm(q.center - c) < 1e-3 and abs(q.radius - r) < 1e-3


def test_line_estimate_residuals_refit():
    m = LineModel()
    p = m.estimate(np.array([[0, 0, 0], [0, 0, 2.0]]))
    np.testing.assert_allclose(np.abs(p.direction), [0, 0, 1])
    np.testing.assert_allclose(m.residuals(p, np.array([[3, 4, 7.0]])), [5.0])
    assert m.estimate(np.array([[1, 1, 1], [1, 1, 1.0]])) is None
    t = np.linspace(0, 1, 50)
    q = m.refit(np.outer(t, [1, 2, 2]) + rng0.normal(0, 1e-4, (50, 3)))
    assert abs(abs(q.direction @ _unit([1, 2, 2])) - 1) < 1e-6


# --------------------------------------------------------------------------------------------
# blocked evaluation equals the full one; batched estimate equals single (property)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", [PlaneModel(normal_distance_weight=0.3), CylinderModel(), SphereModel(normal_distance_weight=0.1), LineModel()])
def test_prepared_blocks_match_full_evaluation(model):
    pts = rng0.normal(size=(1000, 3))
    nrm = rng0.normal(size=(1000, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    S = pts[rng0.integers(0, 1000, (8, model.min_samples))]
    arr, valid = model.estimate(S, nrm[:8 * model.min_samples].reshape(8, model.min_samples, 3))
    arr = arr[valid]
    full = model.residuals(arr, pts, nrm)
    prep = PreparedPoints(pts, nrm)
    parts = [model._residuals_batch(arr, bp, bp.scratch("r", len(arr))).copy() for bp in prep.blocks(128)]
    np.testing.assert_allclose(np.hstack(parts), full, atol=1e-12)


coords = arrays(np.float64, (6, 3, 3), elements=st.floats(-1, 1, allow_nan=False, width=64))


@settings(max_examples=25, deadline=None)
@given(coords)
def test_batched_plane_estimate_matches_single_property(S):
    m = PlaneModel()
    arr, valid = m.estimate(S)
    for h in range(len(S)):
        single = m.estimate(S[h])
        assert (single is not None) == bool(valid[h])
        if single is not None:
            np.testing.assert_allclose(arr[h], single.as_array(), atol=1e-12)
            # all three sample points lie on their plane
            np.testing.assert_allclose(m.residuals(single, S[h]), 0, atol=1e-9)


# -- single-model helpers (plane/cylinder residuals, linear cylinder refit, refit caps) ----------
def test_plane_and_cylinder_residuals_are_distances():
    from graspkit.cloud.models import cylinder_residuals, plane_residuals

    pts = np.array([[0.0, 0, 0.3], [0.1, 0, -0.2]])
    np.testing.assert_allclose(plane_residuals(np.array([0.0, 0, 1]), -0.1, pts), [0.2, 0.3])
    cyl = CylinderParams([0.0, 0, 0], [0.0, 0, 1], 0.05)
    ring = np.array([[0.05, 0, 0.1], [0.0, 0.08, -0.3]])
    np.testing.assert_allclose(cylinder_residuals(cyl, ring), [0.0, 0.03], atol=1e-15)
    # with normals: a normal along the radial direction adds no angle, a tangent one adds pi/2
    nrm = np.array([[1.0, 0, 0], [1.0, 0, 0]])
    res = cylinder_residuals(cyl, ring, nrm, 0.5)
    np.testing.assert_allclose(res, [0.0, 0.5 * np.pi / 2 + 0.5 * 0.03], atol=1e-12)


def test_refit_cylinder_linear_recovers_a_tilted_cylinder():
    from graspkit.cloud.models import refit_cylinder_linear

    rng = np.random.default_rng(0)
    axis = np.array([0.3, 0.1, 1.0]) / np.linalg.norm([0.3, 0.1, 1.0])
    u = np.cross(axis, [1.0, 0, 0]); u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    t, h = rng.uniform(0, 2 * np.pi, 400), rng.uniform(-0.05, 0.05, 400)
    radial = np.outer(np.cos(t), u) + np.outer(np.sin(t), v)
    centre = np.array([0.2, -0.1, 0.5])
    pts = centre + 0.04 * radial + np.outer(h, axis)
    cyl = refit_cylinder_linear(pts, radial)
    assert cyl.radius == pytest.approx(0.04, abs=1e-9)
    assert abs(cyl.axis @ axis) == pytest.approx(1.0, abs=1e-9)
    off = cyl.point_on_axis - centre
    assert np.linalg.norm(off - (off @ axis) * axis) < 1e-9
    assert refit_cylinder_linear(pts[:4], radial[:4]) is None


def test_even_subset_and_refit_caps():
    from graspkit.cloud.models import REFIT_MAX_POINTS, even_subset

    np.testing.assert_array_equal(even_subset(5, 10), np.arange(5))
    idx = even_subset(1001, 11)
    assert len(idx) == 11 and idx[0] == 0 and idx[-1] == 1000 and (np.diff(idx) == 100).all()
    assert REFIT_MAX_POINTS == {"inliers": 50_000, "iterative": 20_000}
