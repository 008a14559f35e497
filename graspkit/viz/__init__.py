"""Looking at grasps: scene export to glTF / PLY, and a live 3D viewer in the browser (viser).

``export`` needs only trimesh (a core dependency); ``viewer`` needs the ``graspkit[viz]`` extra.
See docs/viewer.md.
"""

from __future__ import annotations

__all__ = ["export", "viewer", "cli"]
