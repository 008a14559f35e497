"""``Picker().plan`` on the whole tote frame (no segment, no name) in the tote-emptying protocol.

What a user gets who hands the Picker a whole frame: with its default ``scene_extent`` the Picker sees a
frame wider than any item and plans it in clutter mode; ``off`` (``scene_extent=None``) plans the frame
as one segment, as before.  The totes are those of ``dense_clutter`` (seeded, the same for both).

Run::

    python benchmarks/whole_frame_picker.py on 4     # or: off 4  (the mode, then the number of totes)
"""
import sys
import time
from dataclasses import dataclass

import numpy as np

from graspkit.cloud.types import Cloud
from graspkit.experiments.clear_tote import DENSE_ITEMS, clear_tote
from graspkit.strategy.picker import Picker


@dataclass
class WholeFramePicker:
    """A tote-emptying policy: the Picker on the frame's finite points, no name."""

    scene_extent: object = "default"
    name: str = "picker:whole-frame"

    def plan(self, frame, scene, rng, exclude=()):
        pts = frame.cloud.points
        cloud = Cloud(pts[np.isfinite(pts).all(axis=1)])
        kw = {} if self.scene_extent == "default" else {"scene_extent": self.scene_extent}
        t0 = time.perf_counter()
        plan = Picker(rng=rng, **kw).plan(cloud)
        return plan.grasps, {"planner_s": time.perf_counter() - t0, "item_hint": None}


if __name__ == "__main__":
    mode, rounds = sys.argv[1], int(sys.argv[2])
    pol = WholeFramePicker(None if mode == "off" else "default", name=f"picker:whole-frame:{mode}")
    print(mode, clear_tote(pol, DENSE_ITEMS, rounds=rounds, rng=0).summary())
