"""How soft or porous a segment looks by geometry alone (also the Picker's feature).

References
----------
Thesis sections 4.1.1 (porous and soft items fail with the vacuum) and 5.2.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from typing import Any

import numpy as np

from ..cloud.types import PointsLike, as_points
from .._validate import as_rng, check_up

__all__ = ["SOFTNESS_RAMPS", "softness"]

_VOXEL = 0.004
_THRESH = 0.005

# The last few scores, by the segment's bytes: one pick decision asks for the same segment's score
# twice (CNA's default pinch judges its soft chance, the Picker weighs the cup by it).
_MEMO: OrderedDict[bytes, tuple[float, dict[str, float]]] = OrderedDict()
_MEMO_LOCK = threading.Lock()
_MEMO_SIZE = 8
_MEMO_MAX_POINTS = 1_000_000

#: The geometric features of :func:`softness`, with the ramp (low, high) that maps each to [0, 1].
SOFTNESS_RAMPS: dict[str, tuple[float, float]] = {
    "roughness": (0.01, 0.03),       # median PCA surface variation (15 neighbours, 4 mm voxels)
    "plane_residual_m": (0.0015, 0.003),  # RMS residual of the best plane's 5 mm inliers
    "hole_fraction": (0.2, 0.5),     # empty 1 cm cells inside the footprint's convex hull
}


def softness(points: PointsLike, *, up: Any = (0.0, 0.0, 1.0), rng: Any = 0) -> tuple[float, dict[str, float]]:
    """How soft or porous a segment looks by geometry alone, in [0, 1].

    Three features, each mapped to [0, 1] by a linear ramp (:data:`SOFTNESS_RAMPS`, judgement
    values: a rigid face under 1 mm of sensor noise sits at the low end, a wrinkled cloth or a
    mesh bag at the high end).  The score is ``max(min(roughness, plane residual), holes)``:
    roughness alone also rises with sensor noise and sharp edges, and the plane residual alone
    with any curved face (a can), so a surface counts as soft only when it is both rough and off
    its best plane; holes count on their own.

    * ``roughness``: the median surface variation ``l0 / (l0 + l1 + l2)`` of the PCA over each
      point's 15 neighbours, on 4 mm voxels: wrinkles, folds and fluff.
    * ``plane_residual_m``: the RMS distance of the best plane's inliers (5 mm) to it: a flat
      rigid face fits to within the noise; cloth and bags spread over the whole threshold.
    * ``hole_fraction``: the share of 1 cm cells inside the convex hull of the footprint (the
      segment seen along ``up``) that hold no point: mesh, netting, perforations and the
      dropouts of fuzzy or dark porous material.

    Parameters
    ----------
    points : (N, 3) float
        The segment, metres (N >= 10).
    up : (3,) float
    rng : None, int or Generator
        Seeds the plane fit (default 0: deterministic).

    Returns
    -------
    score : float
        In [0, 1].
    features : dict of str to float
        The three raw features.
    """
    pts = as_points(points, min_points=10)
    u = check_up(up)
    key = None
    if len(pts) <= _MEMO_MAX_POINTS and isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        h = hashlib.blake2b(np.ascontiguousarray(pts).tobytes(), digest_size=16)
        h.update(np.asarray(u, dtype=np.float64).tobytes() + repr((pts.shape, rng)).encode())
        key = h.digest()
        with _MEMO_LOCK:
            hit = _MEMO.get(key)
            if hit is not None:
                _MEMO.move_to_end(key)
                return hit[0], dict(hit[1])
    out = _softness(pts, u, rng)
    if key is not None:  # a seeded score (rng=None or a Generator draws afresh: nothing to reuse)
        with _MEMO_LOCK:
            _MEMO[key] = (out[0], dict(out[1]))
            while len(_MEMO) > _MEMO_SIZE:
                _MEMO.popitem(last=False)
    return out


def _softness(pts: np.ndarray, u: np.ndarray, rng: Any) -> tuple[float, dict[str, float]]:
    from scipy.spatial import Delaunay, QhullError

    from ..cloud.filters import voxel_downsample
    from ..cloud.normals import estimate_normals
    from ..cloud.sac import fit
    from ..transforms import orthonormal_axis

    down = voxel_downsample(pts, _VOXEL) if len(pts) > 200 else pts
    if len(down) < 10:
        down = pts
    _, curv = estimate_normals(down, k=min(15, len(down)), viewpoint=None, orient_to=u)
    c = curv[np.isfinite(curv)]
    rough = float(np.median(c)) if len(c) else 0.0
    plane, mask, _ = fit(down, "plane", method="ransac", threshold=_THRESH, max_iterations=200, rng=as_rng(rng))
    if plane is not None and mask.sum() >= 3:
        resid = float(np.sqrt(np.mean((down[mask] @ plane.normal + plane.d) ** 2)))
    else:
        resid = _THRESH
    e1 = orthonormal_axis(u)
    uv = np.column_stack([pts @ e1, pts @ np.cross(u, e1)])
    ij = np.floor(uv / 0.01).astype(np.int64)
    ij -= ij.min(axis=0)
    span = int(ij[:, 1].max()) + 1
    flat = np.unique(ij[:, 0] * span + ij[:, 1])  # one sort of packed keys, not a row-wise unique
    cells = np.column_stack([flat // span, flat % span])
    holes = 0.0
    if len(cells) >= 4:
        lo, hi = cells.min(axis=0), cells.max(axis=0)
        gi, gj = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1), indexing="ij")
        grid = np.column_stack([gi.ravel(), gj.ravel()])
        try:
            inside = Delaunay(cells.astype(np.float64)).find_simplex(grid.astype(np.float64)) >= 0
        except QhullError:
            inside = np.ones(len(grid), dtype=bool)
        occupied = np.zeros(tuple(hi - lo + 1), dtype=bool)
        occupied[cells[:, 0] - lo[0], cells[:, 1] - lo[1]] = True
        n_in = int(inside.sum())
        if n_in:
            holes = float(1.0 - occupied.ravel()[inside].sum() / n_in)
    feats = {"roughness": rough, "plane_residual_m": resid, "hole_fraction": max(holes, 0.0)}
    r = {k: float(np.clip((feats[k] - a) / (b - a), 0.0, 1.0)) for k, (a, b) in SOFTNESS_RAMPS.items()}
    return max(min(r["roughness"], r["plane_residual_m"]), r["hole_fraction"]), feats
