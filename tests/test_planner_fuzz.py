"""Fuzz the planners' inputs with degenerate clouds.

Every planner, with both grippers, on identical, collinear, coplanar, huge, tiny, NaN-holed and
random clouds (arrays and Clouds) must: raise nothing but a :class:`~graspkit.errors.GraspkitError`,
return proper rigid poses, and leave its input unmodified.  The hypothesis profile (tests/conftest.py)
runs 50 seeded cases per test; ``GRASPKIT_FUZZ=nightly`` runs 10,000.
"""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import graspkit
from graspkit.cloud.types import MAX_COORD_M, Cloud
from graspkit.errors import GraspkitError, InvalidCloudError

FUZZ = settings(settings.get_profile(os.environ.get("GRASPKIT_FUZZ", "fast")))
PLANS = [("centroid", "vacuum"), ("centroid", "pincher"), ("cna", "vacuum"), ("cna", "pincher"),
         ("haf", "pincher"), ("haf", "wide"), ("agile", "pincher"), ("clutter", "vacuum"), ("clutter", "pincher")]
ORTHO_TOL = 1e-6


def _degenerate(kind: str, n: int, scale: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    centre = rng.uniform(-1, 1, 3) * scale
    if kind == "identical":
        return np.tile(centre, (n, 1))
    if kind == "collinear":
        return centre + np.outer(rng.uniform(-1, 1, n), rng.normal(size=3)) * 0.05 * scale
    if kind == "coplanar":
        a, b = rng.normal(size=(2, 3))
        return centre + (np.outer(rng.uniform(-1, 1, n), a) + np.outer(rng.uniform(-1, 1, n), b)) * 0.05 * scale
    if kind == "two_clusters":
        return centre + np.repeat([[0, 0, 0], [0.03, 0, 0]], (n + 1) // 2, axis=0)[:n] * scale
    return centre + rng.normal(size=(n, 3)) * 0.03 * scale  # "random"


CLOUDS = st.builds(
    _degenerate,
    kind=st.sampled_from(["identical", "collinear", "coplanar", "two_clusters", "random"]),
    n=st.integers(1, 120),
    scale=st.sampled_from([1e-9, 1e-4, 1.0, 10.0, 1e3]),
    seed=st.integers(0, 2**32 - 1),
)


def _check_plan(points, method: str, gripper: str) -> None:
    before = np.array(points.points if isinstance(points, Cloud) else points, copy=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # UnitsWarning for the large scales
        try:
            g = graspkit.plan_grasps(points, method, gripper, rng=0)
        except GraspkitError:
            g = None
    after = points.points if isinstance(points, Cloud) else points
    np.testing.assert_array_equal(after, before)  # input unmodified (NaN in place too)
    if g is None:
        return
    if not len(g):
        assert g.reason, "an empty result says why"
        return
    R = g.poses[:, :3, :3]
    assert np.isfinite(g.poses).all()
    err = np.abs(np.einsum("mji,mjk->mik", R, R) - np.eye(3)).max()
    assert err < ORTHO_TOL, f"{method}/{gripper}: rotation not orthonormal (error {err:.2e})"
    assert np.allclose(np.linalg.det(R), 1.0, atol=ORTHO_TOL)
    np.testing.assert_array_equal(g.poses[:, 3], np.tile([0.0, 0.0, 0.0, 1.0], (len(g), 1)))


@FUZZ
@given(points=CLOUDS, plan=st.sampled_from(PLANS), as_cloud=st.booleans(), nan_rows=st.integers(0, 5),
       seed=st.integers(0, 1000))
def test_degenerate_inputs(points, plan, as_cloud, nan_rows, seed):
    pts = points.copy()
    if nan_rows:
        rows = np.random.default_rng(seed).integers(0, len(pts), nan_rows)
        pts[rows, seed % 3] = np.nan
    _check_plan(Cloud(pts) if as_cloud else pts, *plan)


@pytest.mark.parametrize("method,gripper", PLANS)
@pytest.mark.parametrize("n", [1, 2, 3, 10])
def test_identical_points(method, gripper, n):
    _check_plan(np.tile([0.01, 0.02, 0.5], (n, 1)), method, gripper)


@pytest.mark.parametrize("method,gripper", PLANS)
def test_out_of_bound_coordinates_are_refused(method, gripper):
    pts = _degenerate("random", 50, 1.0, 0) + [0.0, 0.0, 1e300]
    for given_ in (pts, Cloud(pts)):
        with pytest.raises(InvalidCloudError, match=f"<= {MAX_COORD_M:g} m"):
            graspkit.plan_grasps(given_, method, gripper)
