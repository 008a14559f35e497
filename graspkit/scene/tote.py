"""The ARC'17 tote and storage bin as geometry (the type is :class:`graspkit.workspace.Tote`).

World frame of every scene: z up, metres, the container's inner floor centre at the origin, so the
floor is the plane z = 0 and the inner volume is ``|x| <= sx/2, |y| <= sy/2, 0 <= z <= sz``.

References
----------
Thesis section 4.1 (picking from the ARC'17 tote and storage system); docs/scenes.md (dimensions
and their sources).
"""

from __future__ import annotations

from ..workspace import ARC_BIN, ARC_TOTE, Tote

__all__ = ["Tote", "ARC_TOTE", "ARC_BIN", "HEAP_ABOVE_RIM_M"]

#: How far above the rim a crowded tote may heap, m (``PlacementParams.overfill_m``; the default
#: camera height keeps such a heap beyond the sensor's near range).
HEAP_ABOVE_RIM_M = 0.12
