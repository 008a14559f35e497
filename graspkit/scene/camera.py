"""A pinhole depth camera over the tote: ray-cast depth and labels, sensor noise, segments.

Rendering casts one ray per pixel centre against the scene's combined mesh with trimesh's ray
engine (Embree through ``embreex`` when installed).  The hit triangle gives the item label and the
surface normal; the depth is the exact ray-plane distance of that triangle.  Noise then follows a
structured-light / time-of-flight sensor: axial Gaussian noise growing with depth, dropout at
grazing angles and next to depth discontinuities, and depth quantisation.

Camera frame: OpenCV (x right, y down, z forward along the optical axis).

References
----------
Thesis section 4.1 (the vision pipeline hands the grasp planner an item's point cloud);
docs/scenes.md (intrinsics and noise parameters with their sources).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..cloud.types import Cloud
from ..errors import InvalidParameterError, InvalidPoseError
from .._validate import as_rng
from .scene import Scene
from .tote import ARC_TOTE, HEAP_ABOVE_RIM_M, Tote

__all__ = [
    "Camera",
    "NoiseParams",
    "Render",
    "render",
    "segment",
    "SENSOR_MODELS",
    "SENSOR_NOISE",
]

#: Pinhole models: (width, height, fx, fy, cx, cy, near_m, far_m).  See docs/scenes.md.
SENSOR_MODELS: dict[str, tuple[int, int, float, float, float, float, float, float]] = {
    # SR300 depth intrinsics of the real MIT-Princeton ARC'17 capture (camera-0.intrinsics.txt)
    "sr300": (640, 480, 619.871277, 619.871338, 314.241211, 238.906021, 0.2, 1.5),
    # Kinect v2 depth (IR) camera: the widely used factory intrinsics of one device (distortion ignored)
    "kinect2": (512, 424, 365.456, 365.456, 254.878, 205.395, 0.5, 4.5),
    # Kinect v2 depth registered to the 1920 x 1080 colour camera, libfreenect2's default colour parameters
    "kinect2_hd": (1920, 1080, 1081.372, 1081.372, 959.5, 539.5, 0.5, 4.5),
}


@dataclass(frozen=True)
class NoiseParams:
    """Depth-sensor noise.

    Attributes
    ----------
    depth_sigma_a : float
        Constant part of the axial noise standard deviation, m.
    depth_sigma_b : float
        Quadratic part, 1/m: ``sigma(z) = a + b z^2`` with z the depth in m.
    depth_sigma_angle_exp : float
        Growth with the incidence angle theta (ray to surface normal):
        ``sigma(z, theta) = (a + b z^2) / cos(theta)^k``; 0 = no angle effect.
    dropout_angle_deg : float
        Pixels whose ray meets the surface at more than this angle from the normal return nothing.
    dropout_ramp_deg : float
        Below the threshold, the dropout probability rises linearly over this many degrees.
    edge_jump_m : float
        A depth step larger than this (absolute, m) between 4-neighbours is a discontinuity ...
    edge_jump_rel : float
        ... or larger than this fraction of the depth.
    edge_dropout_prob : float
        Probability that a pixel next to a discontinuity (on either side) returns nothing.
    quantisation_m : float
        Depth step, m (0 = none).
    """

    depth_sigma_a: float = 0.00022
    depth_sigma_b: float = 0.0001
    depth_sigma_angle_exp: float = 1.75
    dropout_angle_deg: float = 78.0
    dropout_ramp_deg: float = 8.0
    edge_jump_m: float = 0.01
    edge_jump_rel: float = 0.02
    edge_dropout_prob: float = 0.5
    quantisation_m: float = 0.000125

    def __post_init__(self) -> None:
        checks = {
            "depth_sigma_a": self.depth_sigma_a >= 0,
            "depth_sigma_b": self.depth_sigma_b >= 0,
            "depth_sigma_angle_exp": self.depth_sigma_angle_exp >= 0,
            "dropout_angle_deg": 0 < self.dropout_angle_deg <= 90,
            "dropout_ramp_deg": self.dropout_ramp_deg >= 0,
            "edge_jump_m": self.edge_jump_m > 0,
            "edge_jump_rel": self.edge_jump_rel >= 0,
            "edge_dropout_prob": 0 <= self.edge_dropout_prob <= 1,
            "quantisation_m": self.quantisation_m >= 0,
        }
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise InvalidParameterError(
                f"NoiseParams out of range: {', '.join(f'{k}={getattr(self, k)!r}' for k in bad)} "
                "(sigmas, ramp, quantisation >= 0; 0 < dropout_angle_deg <= 90; edge_jump_m > 0; "
                "0 <= edge_dropout_prob <= 1)"
            )

    def sigma(self, z: np.ndarray, cos_incidence: np.ndarray | float = 1.0) -> np.ndarray:
        """Axial noise standard deviation (m) at depth ``z`` (m) and incidence cosine ``cos_incidence``.

        The cosine is floored at that of ``dropout_angle_deg`` (steeper returns are dropped anyway).
        """
        base = self.depth_sigma_a + self.depth_sigma_b * np.asarray(z, float) ** 2
        if self.depth_sigma_angle_exp == 0:
            return base
        floor = np.cos(np.radians(min(self.dropout_angle_deg, 89.0)))
        c = np.maximum(np.asarray(cos_incidence, float), floor)
        return base / c**self.depth_sigma_angle_exp

    @classmethod
    def for_sensor(cls, model: str) -> "NoiseParams":
        """The documented noise of ``"sr300"`` or ``"kinect2"`` (see docs/scenes.md)."""
        key = "kinect2" if model.startswith("kinect2") else model
        if key not in SENSOR_NOISE:
            raise InvalidParameterError(f"unknown sensor model {model!r}; known: {sorted(SENSOR_MODELS)}")
        return SENSOR_NOISE[key]


#: Documented noise per sensor (docs/scenes.md gives the sources and the judgement).
SENSOR_NOISE: dict[str, NoiseParams] = {
    "sr300": NoiseParams(),
    "kinect2": NoiseParams(
        depth_sigma_a=0.0010,
        depth_sigma_b=0.0010,
        depth_sigma_angle_exp=1.0,
        dropout_angle_deg=80.0,
        dropout_ramp_deg=8.0,
        edge_jump_m=0.02,
        edge_jump_rel=0.02,
        edge_dropout_prob=0.6,
        quantisation_m=0.001,
    ),
}


@dataclass(frozen=True)
class Camera:
    """A pinhole depth camera.

    Attributes
    ----------
    K : (3, 3) float
        Intrinsic matrix (pixels).
    width, height : int
        Image size, pixels.
    cam2world : (4, 4) float
        Camera pose; camera frame is OpenCV's (z along the optical axis, y down).
    near, far : float
        Valid depth range, m; returns outside it are NaN.
    model : str
        Sensor name, for the default noise.
    """

    K: np.ndarray
    width: int
    height: int
    cam2world: np.ndarray
    near: float = 0.2
    far: float = 1.5
    model: str = "sr300"

    def __post_init__(self) -> None:
        K = np.asarray(self.K, float)
        pose = np.asarray(self.cam2world, float)
        if K.shape != (3, 3) or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise InvalidParameterError(f"K must be a 3x3 intrinsic matrix with fx, fy > 0, got {self.K!r}")
        if pose.shape != (4, 4):
            raise InvalidPoseError(f"cam2world must be 4x4, got shape {pose.shape}")
        r = pose[:3, :3]
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            raise InvalidPoseError("cam2world rotation is not a proper rotation matrix")
        if int(self.width) < 1 or int(self.height) < 1:
            raise InvalidParameterError(f"image size must be positive, got {self.width} x {self.height}")
        if not 0 < self.near < self.far:
            raise InvalidParameterError(f"need 0 < near < far, got near={self.near}, far={self.far}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "cam2world", pose)

    @classmethod
    def from_model(cls, model: str, cam2world: np.ndarray) -> "Camera":
        """A camera of a named sensor (``"sr300"``, ``"kinect2"``, ``"kinect2_hd"``) at ``cam2world``."""
        if model not in SENSOR_MODELS:
            raise InvalidParameterError(f"unknown camera model {model!r}; known: {sorted(SENSOR_MODELS)}")
        w, h, fx, fy, cx, cy, near, far = SENSOR_MODELS[model]
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        return cls(K, w, h, cam2world, near, far, model)

    @classmethod
    def above_tote(
        cls, tote: Tote | None = ARC_TOTE, *, model: str = "sr300", height: float | None = None
    ) -> "Camera":
        """A camera above the tote's centre looking straight down (image x = world x).

        Parameters
        ----------
        tote : Tote or None
            Container; None = a bare floor (0.6 x 0.4 m field of interest).
        model : str
            ``"sr300"`` (default), ``"kinect2"`` or ``"kinect2_hd"``.
        height : float, optional
            Optical centre above the floor, m.  Default: the whole floor in view with a 10 %
            margin, and the highest heap a crowded tote may hold (the rim plus
            :data:`graspkit.scene.tote.HEAP_ABOVE_RIM_M`) at least ``near + 2 cm`` away.
        """
        if model not in SENSOR_MODELS:
            raise InvalidParameterError(f"unknown camera model {model!r}; known: {sorted(SENSOR_MODELS)}")
        w, h, fx, fy, _, _, near, _ = SENSOR_MODELS[model]
        sx, sy, sz = tote.inner_size if tote is not None else (0.6, 0.4, 0.0)
        if height is None:
            fit = max(0.5 * sx * fx / (0.5 * w), 0.5 * sy * fy / (0.5 * h)) * 1.1
            heap = sz + (HEAP_ABOVE_RIM_M if tote is not None else 0.0)
            height = max(fit, heap + near + 0.02)
        if not np.isfinite(height) or height <= 0:
            raise InvalidParameterError(f"camera height must be > 0 m, got {height!r}")
        pose = np.eye(4)
        pose[:3, :3] = np.diag([1.0, -1.0, -1.0])
        pose[2, 3] = float(height)
        return cls.from_model(model, pose)

    @property
    def position(self) -> np.ndarray:
        """``(3,)`` optical centre in the world frame, m."""
        return self.cam2world[:3, 3].copy()

    def rays(self) -> np.ndarray:
        """``(H*W, 3)`` camera-frame ray directions through the pixel centres, with z = 1."""
        return self._ray_cache()[0].copy()

    def _ray_cache(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Camera-frame rays, world-frame rays (both z_cam = 1) and their inverse lengths (cached)."""
        cache = self.__dict__.get("_rays")
        if cache is None:
            u, v = np.meshgrid(np.arange(self.width, dtype=float), np.arange(self.height, dtype=float))
            x = (u.ravel() - self.K[0, 2]) / self.K[0, 0]
            y = (v.ravel() - self.K[1, 2]) / self.K[1, 1]
            cam = np.column_stack([x, y, np.ones_like(x)])
            world = _rotate(cam, self.cam2world[:3, :3])
            inv_len = 1.0 / np.sqrt(x * x + y * y + 1.0)
            for a in (cam, world, inv_len):
                a.setflags(write=False)
            cache = (cam, world, inv_len)
            object.__setattr__(self, "_rays", cache)
        return cache

    def project(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points to pixel coordinates ``(N, 2)`` (u, v) and depths ``(N,)``, m."""
        p = np.asarray(points_world, float).reshape(-1, 3)
        world2cam = np.linalg.inv(self.cam2world)
        pc = p @ world2cam[:3, :3].T + world2cam[:3, 3]
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = np.column_stack([self.K[0, 0] * pc[:, 0] / z + self.K[0, 2], self.K[1, 1] * pc[:, 1] / z + self.K[1, 2]])
        return uv, z


@dataclass
class Render:
    """A rendered frame.

    Attributes
    ----------
    depth : (H, W) float
        Depth along the optical axis, m; NaN = no return.
    labels : (H, W) int
        Item label per pixel (0 = tote / background / no hit); kept for pixels that lost their
        depth to noise, so ``labels`` is the ground-truth mask.
    cloud : Cloud
        Organized H x W cloud in the WORLD frame, NaN for no return, field ``"label"`` (int32).
    camera : Camera
        The camera used.
    clean_depth : (H, W) float
        Noise-free depth (NaN = no hit / out of range), m.
    face_index : (H, W) int
        Index of the hit triangle in the scene's combined mesh (``Scene.combined()``), -1 = none.
    cos_incidence : (H, W) float
        Cosine of the angle between the ray and the surface normal (0 where nothing was hit).
    """

    depth: np.ndarray
    labels: np.ndarray
    cloud: Cloud
    camera: Camera
    clean_depth: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]
    face_index: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]
    cos_incidence: np.ndarray = field(repr=False, default=None)  # type: ignore[assignment]
    _face_normals: np.ndarray | None = field(repr=False, default=None)

    @property
    def normals(self) -> np.ndarray:
        """``(H, W, 3)`` world-frame normal of the hit triangle, facing the camera; NaN = no hit."""
        out = np.full(self.face_index.shape + (3,), np.nan)
        hit = self.face_index >= 0
        if self._face_normals is not None and hit.any():
            fn = self._face_normals[self.face_index[hit]]
            rays = self.camera._ray_cache()[1].reshape(self.face_index.shape + (3,))[hit]
            flip = np.einsum("ij,ij->i", fn, rays) > 0
            fn[flip] *= -1.0
            out[hit] = fn
        return out

    @property
    def valid(self) -> np.ndarray:
        """``(H, W)`` bool: pixels with a depth return."""
        return np.isfinite(self.depth)


class _RayEngine:
    """First-hit triangle of many rays: Embree (``embreex``) directly, else trimesh's ray engine.

    Vertices are shifted to their centroid before the float32 conversion Embree needs.
    """

    def __init__(self, mesh: Any):
        self.mesh = mesh
        self.origin = np.asarray(mesh.vertices, float).mean(axis=0)
        try:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh
        except ImportError:  # pragma: no cover - embreex has wheels for the supported platforms
            self._scene = None
            self._fallback = mesh.ray
        else:
            self._scene = rtcore_scene.EmbreeScene()
            verts = (np.asarray(mesh.vertices, float) - self.origin).astype(np.float32)
            TriangleMesh(scene=self._scene, vertices=verts, indices=np.asarray(mesh.faces, dtype=np.int32))

    def first(self, origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """``(N,)`` index of the first triangle hit by rays from ``origin`` along ``directions``, -1 = none."""
        n = len(directions)
        if self._scene is None:  # pragma: no cover
            return self._fallback.intersects_first(np.broadcast_to(origin, (n, 3)), directions)
        o = np.empty((n, 3), np.float32)
        o[:] = (np.asarray(origin, float) - self.origin).astype(np.float32)
        d = np.ascontiguousarray(directions, dtype=np.float32)
        return np.asarray(self._scene.run(o, d), dtype=np.int64)


def _ray_engine(scene: Scene) -> _RayEngine:
    """The cached ray engine of the scene's combined mesh."""
    mesh, _ = scene.combined()
    with scene._lock:
        eng = scene._cache.get("ray")
        if eng is None:
            eng = _RayEngine(mesh)
            scene._cache["ray"] = eng
    return eng


def _rotate(v: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """``v @ rot.T`` for ``(N, 3)`` without BLAS (threaded skinny matmuls are slow on shared cores)."""
    return v[:, 0:1] * rot[:, 0] + v[:, 1:2] * rot[:, 1] + v[:, 2:3] * rot[:, 2]


def _cast(scene: Scene, camera: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Clean depth ``(N,)``, label ``(N,)``, hit face ``(N,)`` (-1 = none) and ``cos`` of incidence ``(N,)``."""
    mesh, face_labels = scene.combined()
    _, d_world, inv_len = camera._ray_cache()
    origin = camera.cam2world[:3, 3]
    tri = _ray_engine(scene).first(origin, d_world)
    fn, offset = _planes(scene)
    num = offset - fn @ origin  # per face: n . (p0 - origin)
    hit = tri >= 0
    ti = np.where(hit, tri, 0)
    denom = np.einsum("ij,ij->i", fn[ti], d_world)
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = num[ti] / denom  # the ray parameter = depth, since the camera-frame rays have z = 1
    hit &= np.isfinite(depth) & (depth > 0)
    depth[~hit] = np.nan
    labels = np.where(hit, face_labels[ti], 0).astype(np.int32)
    cosang = np.where(hit, np.abs(denom) * inv_len, 0.0)
    return depth, labels, np.where(hit, tri, -1), cosang


def _planes(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Face normals ``(F, 3)`` and plane offsets ``n . p0`` ``(F,)`` of the combined mesh (cached)."""
    mesh, _ = scene.combined()
    with scene._lock:
        planes = scene._cache.get("planes")
        if planes is None:
            fn = np.asarray(mesh.face_normals, float)
            p0 = np.asarray(mesh.vertices, float)[np.asarray(mesh.faces)[:, 0]]
            planes = (fn, np.einsum("ij,ij->i", fn, p0))
            scene._cache["planes"] = planes
    return planes


def _apply_noise(
    depth: np.ndarray, cosang: np.ndarray, shape: tuple[int, int], noise: NoiseParams, rng: np.random.Generator
) -> np.ndarray:
    """Noisy copy of a clean ``(N,)`` depth vector (NaN = dropped)."""
    h, w = shape
    out = depth.copy()
    valid = np.isfinite(out)
    # 1. grazing-angle dropout (probability ramps up over dropout_ramp_deg below the threshold)
    ang = np.degrees(np.arccos(np.clip(cosang, 0.0, 1.0)))
    thr = noise.dropout_angle_deg
    ramp = max(noise.dropout_ramp_deg, 1e-9)
    p_angle = np.clip((ang - (thr - ramp)) / ramp, 0.0, 1.0) if noise.dropout_ramp_deg > 0 else (ang > thr).astype(float)
    drop = valid & (rng.random(out.shape) < p_angle)
    # 2. dropout next to depth discontinuities (both sides)
    grid = out.reshape(h, w)
    edge = np.zeros((h, w), bool)
    filled = np.where(np.isfinite(grid), grid, np.inf)
    for a, b in (((slice(None), slice(1, None)), (slice(None), slice(None, -1))),
                 ((slice(1, None), slice(None)), (slice(None, -1), slice(None)))):
        za, zb = filled[a], filled[b]
        with np.errstate(invalid="ignore"):
            jump = np.abs(za - zb)
            near = np.minimum(za, zb)
            step = (jump > noise.edge_jump_m) | (jump > noise.edge_jump_rel * near)
        step &= np.isfinite(near)  # a hit next to a miss counts too (inf jump, finite near side)
        edge[a] |= step
        edge[b] |= step
    drop |= valid & edge.ravel() & (rng.random(out.shape) < noise.edge_dropout_prob)
    # 3. axial Gaussian noise, 4. quantisation
    out = out + rng.standard_normal(out.shape) * noise.sigma(np.where(valid, out, 0.0), np.where(valid, cosang, 1.0))
    if noise.quantisation_m > 0:
        out = np.round(out / noise.quantisation_m) * noise.quantisation_m
    out[drop | ~valid] = np.nan
    return out


def render(
    scene: Scene,
    camera: Camera | None = None,
    *,
    noise: NoiseParams | None | str = "default",
    rng: None | int | np.random.Generator = None,
) -> Render:
    """Render depth, labels and an organized world-frame cloud of a scene.

    Parameters
    ----------
    scene : Scene
        From :func:`~graspkit.scene.make_scene`.
    camera : Camera, optional
        Default: :meth:`Camera.above_tote` of the scene's tote (SR300).
    noise : NoiseParams or None
        Sensor noise; ``None`` = a perfect sensor; default = the camera model's documented noise.
    rng : None, int or numpy Generator
        Seed of the noise.

    Returns
    -------
    Render
        ``depth`` (H, W) m with NaN for no return, ``labels`` (H, W), ``cloud`` (organized H x W,
        world frame, field ``"label"``).

    References
    ----------
    Thesis section 4.1.3 (clouds as the vision pipeline sees them).
    """
    if not isinstance(scene, Scene):
        raise InvalidParameterError(f"render needs a Scene, got {type(scene).__name__}")
    cam = camera if camera is not None else Camera.above_tote(scene.tote)
    if isinstance(noise, str):
        if noise != "default":
            raise InvalidParameterError(f"noise must be NoiseParams, None or 'default', got {noise!r}")
        noise = NoiseParams.for_sensor(cam.model)
    gen = as_rng(rng)
    depth, labels, faces, cosang = _cast(scene, cam)
    out_of_range = ~((depth >= cam.near) & (depth <= cam.far))
    depth[out_of_range] = np.nan
    noisy = depth if noise is None else _apply_noise(depth, cosang, (cam.height, cam.width), noise, gen)
    pts = cam._ray_cache()[1] * noisy[:, None] + cam.cam2world[:3, 3]
    cloud_labels = np.where(np.isfinite(noisy), labels, 0).astype(np.int32)
    q = _quat_wxyz(cam.cam2world[:3, :3])
    viewpoint = np.concatenate([cam.cam2world[:3, 3], q])
    cloud = Cloud(pts, {"label": cloud_labels}, width=cam.width, height=cam.height, viewpoint=viewpoint)
    shape = (cam.height, cam.width)
    return Render(
        depth=noisy.reshape(shape),
        labels=labels.reshape(shape),
        cloud=cloud,
        camera=cam,
        clean_depth=depth.reshape(shape),
        face_index=faces.reshape(shape),
        cos_incidence=cosang.reshape(shape),
        _face_normals=_planes(scene)[0],
    )


def _quat_wxyz(rot: np.ndarray) -> np.ndarray:
    from ..transforms import quat_wxyz_from_matrix

    return np.asarray(quat_wxyz_from_matrix(rot), float).reshape(4)


def segment(
    render: Render,
    label: int,
    *,
    leakage_px: int = 2,
    rng: None | int | np.random.Generator = None,
    leak_keep_prob: float = 0.5,
) -> Cloud:
    """The points a vision pipeline would hand over for one item: its mask plus leakage.

    The item's ground-truth mask is dilated by ``leakage_px`` pixels; every valid point of the item
    is kept, and each valid point of the dilated border (neighbouring items, the tote) is kept with
    probability ``leak_keep_prob``.

    Parameters
    ----------
    render : Render
        A rendered frame.
    label : int
        The item's label (``scene.items[i].label``).
    leakage_px : int
        Border width in pixels (0 = a perfect segment).
    rng : None, int or numpy Generator
        Seed of the leakage draw.
    leak_keep_prob : float
        Probability that a border point leaks into the segment.

    Returns
    -------
    Cloud
        Unorganized, finite points only, world frame, fields ``"label"`` (the true label of each
        point) and ``"pixel"`` (flat pixel index).  Empty when the item is not visible.

    References
    ----------
    Thesis section 4.1 (the stow task's segments "can include parts of other objects").
    """
    from scipy import ndimage

    if int(leakage_px) < 0:
        raise InvalidParameterError(f"leakage_px must be >= 0, got {leakage_px}")
    if not 0.0 <= leak_keep_prob <= 1.0:
        raise InvalidParameterError(f"leak_keep_prob must be in [0, 1], got {leak_keep_prob}")
    if int(label) < 1:
        raise InvalidParameterError(f"label must be an item label >= 1, got {label}")
    gen = as_rng(rng)
    mask = render.labels == int(label)
    valid = render.valid
    keep = mask & valid
    if leakage_px > 0 and mask.any():
        ring = ndimage.binary_dilation(mask, iterations=int(leakage_px)) & ~mask & valid
        draw = gen.random(ring.shape) < leak_keep_prob
        keep |= ring & draw
    idx = np.flatnonzero(keep.ravel())
    pts = render.cloud.points[idx]
    lab = render.labels.ravel()[idx].astype(np.int32)
    return Cloud(pts, {"label": lab, "pixel": idx.astype(np.int64)}, viewpoint=render.cloud.viewpoint)
