"""Top-view clouds of boxes and cylinders on a table, with known geometry.

Used by the HAF tests (bars and boxes of known width) and as a label-free source of training
windows with the geometric labels of :func:`graspkit.training.haf_windows.geometric_labels`.  A scene is a
height field sampled on a fine grid, as a camera straight above would see it, plus Gaussian
depth noise; the table is z = 0.

References
----------
Thesis section 3.1.1 (top-down views of objects on a table).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidParameterError

__all__ = ["Primitive", "box", "lying_cylinder", "standing_cylinder", "height_field_cloud", "random_scene"]


@dataclass(frozen=True)
class Primitive:
    """One object: ``kind`` in {"box", "lying_cylinder", "standing_cylinder"}.

    ``size`` is (length along its own x, width along its own y, height) for boxes,
    (length, diameter, diameter) for lying cylinders, (diameter, diameter, height) for standing
    cylinders; ``center`` (x, y) and ``yaw`` (rad) place it on the table.
    """

    kind: str
    center: tuple[float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    meta: dict = field(default_factory=dict)

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Top-surface height (m) above the table at points ``x, y``; 0 outside."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        dx, dy = x - self.center[0], y - self.center[1]
        u, v = c * dx + s * dy, -s * dx + c * dy
        L, W, H = self.size
        if self.kind == "box":
            return np.where((np.abs(u) <= L / 2) & (np.abs(v) <= W / 2), H, 0.0)
        if self.kind == "lying_cylinder":
            r = W / 2
            inside = (np.abs(u) <= L / 2) & (np.abs(v) < r)
            return np.where(inside, r + np.sqrt(np.maximum(r * r - v * v, 0.0)), 0.0)
        if self.kind == "standing_cylinder":
            return np.where(u * u + v * v <= (L / 2) ** 2, H, 0.0)
        raise InvalidParameterError(f"unknown primitive kind {self.kind!r}")


def box(center: tuple[float, float], size: tuple[float, float, float], yaw: float = 0.0) -> Primitive:
    """A box lying on the table."""
    return Primitive("box", tuple(center), tuple(size), float(yaw))  # type: ignore[arg-type]


def lying_cylinder(center: tuple[float, float], length: float, diameter: float, yaw: float = 0.0) -> Primitive:
    """A cylinder lying on the table, its axis along its own x."""
    return Primitive("lying_cylinder", tuple(center), (length, diameter, diameter), float(yaw))  # type: ignore[arg-type]


def standing_cylinder(center: tuple[float, float], diameter: float, height: float) -> Primitive:
    """An upright cylinder."""
    return Primitive("standing_cylinder", tuple(center), (diameter, diameter, height), 0.0)  # type: ignore[arg-type]


def height_field_cloud(
    objects: list[Primitive],
    *,
    extent: float = 0.5,
    spacing: float = 0.003,
    noise: float = 0.001,
    table: bool = True,
    dropout: float = 0.0,
    rng: None | int | np.random.Generator = None,
) -> np.ndarray:
    """``(N, 3)`` points of the objects' top surfaces (and the table) seen from straight above.

    Parameters
    ----------
    objects : list of Primitive
    extent : float
        Side (m) of the square area sampled, centred at the origin.
    spacing : float
        Sample spacing (m).
    noise : float
        Standard deviation of the height noise (m).
    table : bool
        Keep the table points (z ~ 0); ``False`` removes them, as in the haf_grasping clouds.
    dropout : float
        Fraction of samples dropped at random.
    """
    from .._validate import as_rng

    g = as_rng(rng)
    n = int(round(extent / spacing))
    ax = (np.arange(n) + 0.5) * spacing - extent / 2
    x, y = np.meshgrid(ax, ax, indexing="ij")
    x, y = x.ravel(), y.ravel()
    h = np.zeros_like(x)
    for ob in objects:  # loop over the few objects of a scene
        h = np.maximum(h, ob.height(x, y))
    keep = np.ones(len(x), dtype=bool) if table else h > 0
    if dropout > 0:
        keep &= g.random(len(x)) >= dropout
    z = h + noise * g.standard_normal(len(x))
    return np.stack([x[keep], y[keep], z[keep]], axis=1)


def random_scene(rng: None | int | np.random.Generator = None, *, n_objects: tuple[int, int] = (1, 4),
                 extent: float = 0.36) -> list[Primitive]:
    """A random arrangement of boxes and cylinders of everyday sizes (1-20 cm), overlaps allowed."""
    from .._validate import as_rng

    g = as_rng(rng)
    k = int(g.integers(n_objects[0], n_objects[1] + 1))
    out = []
    for _ in range(k):
        c = tuple(g.uniform(-extent / 2, extent / 2, 2))
        kind = g.choice(["box", "box", "lying_cylinder", "standing_cylinder"])
        yaw = float(g.uniform(0, np.pi))
        if kind == "box":
            size = (float(g.uniform(0.02, 0.2)), float(np.exp(g.uniform(np.log(0.008), np.log(0.15)))),
                    float(g.uniform(0.01, 0.15)))
            out.append(box(c, size, yaw))
        elif kind == "lying_cylinder":
            out.append(lying_cylinder(c, float(g.uniform(0.04, 0.25)), float(np.exp(g.uniform(np.log(0.01), np.log(0.12)))), yaw))
        else:
            out.append(standing_cylinder(c, float(np.exp(g.uniform(np.log(0.015), np.log(0.12)))), float(g.uniform(0.02, 0.2))))
    return out
