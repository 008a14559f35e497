"""The robust pick against the nominal pick in graspkit's simulator, seeded, with counts.

Three items the nominal pick is known to get wrong under the arm's error: a thin flat soft item
(CNA + Pincher on a 3 cm bag of balloons, where the tips stop above the material or reach the
floor), a small part (CNA + vacuum on a roll of tape, where the lip overhangs) and a heavy bottle
(CNA + vacuum on a 0.76 kg spray bottle, where a seal off the centre of mass peels off).

The nominal pick is the thesis's: the planner's own order and the fixed 1 cm pinch depth
(``rank="nominal", soft=False``).  The robust pick is the defaults.  Both get the rest of the frame
as ``obstacles``.  Each attempt renders one scene and segments the item twice: cleanly (the item's
pixels alone) and with the simulator's default 2 px of leakage onto its surroundings.  Both picks
plan on the same segment with the same seed; the first grasp of each is executed ``EXECUTIONS``
times with the simulator's 1 cm / 2 deg error (the same executed errors for both).  The scenes and
errors are those of ``isolated_trials(..., rng=SEED)``'s first attempts.
"""

import numpy as np
import pytest

from graspkit import plan_grasps
from graspkit.evaluate.outcome import OutcomeParams, evaluate_poses
from graspkit.evaluate.trials import ImprecisionParams, _attempt_rngs, frame_obstacles, perturb_poses
from graspkit.evaluate.world import make_world
from graspkit.grippers import get_gripper
from graspkit.scene import make_scene, render, segment

SEED = 0
ATTEMPTS = 4
EXECUTIONS = 20
LEAKAGES = (0, 2)  # a clean segment, and the simulator's default leakage (px)
ERROR = ImprecisionParams(position_error_m=0.01, angle_error_deg=2.0)
CASES = [("balloons", "pincher"), ("band_aid_tape", "vacuum"), ("windex", "vacuum")]
PICKS = {"nominal": {"rank": "nominal", "soft": False}, "robust": {}}


def _successes(item: str, gripper: str, leakage_px: int) -> dict[str, int]:
    """Lifted executions of each pick's first grasp, over ATTEMPTS scenes x EXECUTIONS errors."""
    spec = get_gripper(gripper)
    params = OutcomeParams()
    counts = {"nominal": 0, "robust": 0}
    for attempt in range(ATTEMPTS):
        r_scene, r_render, r_seg, r_plan, r_exec = _attempt_rngs(SEED, item, attempt)
        scene = make_scene([item], rng=r_scene)
        frame = render(scene, None, rng=r_render)
        cloud = segment(frame, scene.items[0].label, leakage_px=leakage_px, rng=r_seg)
        obstacles = frame_obstacles(frame, cloud)
        world = make_world(scene=scene, item_index=0, label_radius=params.label_radius)
        plan_seed, exec_seed = int(r_plan.integers(2 ** 31)), int(r_exec.integers(2 ** 31))
        for pick, kw in PICKS.items():
            grasps = plan_grasps(cloud, method="cna", gripper=spec, rng=plan_seed, obstacles=obstacles, **kw)
            assert len(grasps), (item, pick, grasps.reason)
            executed = perturb_poses(np.repeat(grasps.poses[:1], EXECUTIONS, axis=0), ERROR, exec_seed)
            counts[pick] += int(evaluate_poses(world, executed, spec, params).success.sum())
    return counts


@pytest.fixture(scope="module")
def counts() -> dict[tuple[str, int], dict[str, int]]:
    return {(item, leak): _successes(item, gripper, leak) for item, gripper in CASES for leak in LEAKAGES}


def test_robust_pick_is_never_worse_than_the_nominal_one(counts):
    for key, c in counts.items():
        assert c["robust"] >= c["nominal"], (key, c)


def test_robust_pick_beats_the_nominal_one_on_each_item(counts):
    for item, _ in CASES:
        robust = sum(counts[item, leak]["robust"] for leak in LEAKAGES)
        nominal = sum(counts[item, leak]["nominal"] for leak in LEAKAGES)
        assert robust > nominal, (item, robust, nominal)
    # the pinned counts of this seed (out of ATTEMPTS x EXECUTIONS = 80 per item and segmentation)
    assert counts == PINNED, counts


PINNED = {("balloons", 0): {"nominal": 77, "robust": 80}, ("balloons", 2): {"nominal": 78, "robust": 80},
          ("band_aid_tape", 0): {"nominal": 24, "robust": 25}, ("band_aid_tape", 2): {"nominal": 23, "robust": 37},
          ("windex", 0): {"nominal": 75, "robust": 80}, ("windex", 2): {"nominal": 80, "robust": 80}}
