"""CNA stages 3-6 (graspkit.cna.candidates): centroid, candidate contacts, comfortable roll."""

import numpy as np

from graspkit.cna.candidates import comfortable_frames, near_centroid, thin_candidates


def test_near_centroid_is_a_ball():
    pts = np.array([[0.0, 0, 0], [0.01, 0, 0], [0.03, 0, 0], [0, 0.02, 0.0]])
    np.testing.assert_array_equal(near_centroid(pts, np.zeros(3), 0.02), [True, True, False, True])


def test_thin_candidates_keeps_points_apart():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-0.05, 0.05, (2000, 3))
    kept = thin_candidates(pts, np.arange(len(pts)), 0.01)
    assert 0 < len(kept) < len(pts) and set(kept) <= set(range(len(pts)))
    cells = np.floor((pts - pts.min(axis=0)) / 0.01).astype(int)
    kept_cells = {tuple(c) for c in cells[kept]}
    assert len(kept_cells) == len(kept)  # one candidate per grid cell ...
    assert kept_cells == {tuple(c) for c in cells}  # ... and every occupied cell keeps one


def test_comfortable_frames_are_rotations_with_z_along_the_approach():
    app = np.array([[0, 0, -1.0], [0.6, 0, -0.8]])
    R = comfortable_frames(app, np.array([0, 0, 1.0]), np.array([1.0, 0, 0]))
    R = R[..., :3, :3] if R.shape[-1] == 4 else R
    np.testing.assert_allclose(R[:, :, 2], app, atol=1e-12)
    np.testing.assert_allclose(np.einsum("mij,mik->mjk", R, R), np.tile(np.eye(3), (2, 1, 1)), atol=1e-12)
