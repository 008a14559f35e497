"""The robust pick against the nominal pick in graspkit's simulator, seeded, with counts.

Three items the nominal ranking is known to get wrong under the arm's error: a thin flat soft item
(CNA + Pincher on a facecloth), a small part (CNA + vacuum on a roll of tape, where the lip
overhangs) and a heavy bottle (CNA + vacuum on a 0.76 kg spray bottle, where a seal off the centre
of mass peels off).  Each attempt renders one scene and segments the item; both rankings plan on
the same segment with the same seed; the first grasp of each is executed ``EXECUTIONS`` times
with the simulator's 1 cm / 2 deg error (the same executed errors for both).  The same scenes,
segments and errors as ``isolated_trials(..., rng=SEED)``'s first attempts.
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
ATTEMPTS = 2
EXECUTIONS = 20
ERROR = ImprecisionParams(position_error_m=0.01, angle_error_deg=2.0)
CASES = [("white_facecloth", "pincher"), ("band_aid_tape", "vacuum"), ("windex", "vacuum")]


def _successes(item: str, gripper: str) -> dict[str, int]:
    """Lifted executions of each ranking's first grasp, over ATTEMPTS scenes x EXECUTIONS errors."""
    spec = get_gripper(gripper)
    params = OutcomeParams()
    counts = {"nominal": 0, "robust": 0}
    for attempt in range(ATTEMPTS):
        r_scene, r_render, r_seg, r_plan, r_exec = _attempt_rngs(SEED, item, attempt)
        scene = make_scene([item], rng=r_scene)
        frame = render(scene, None, rng=r_render)
        cloud = segment(frame, scene.items[0].label, leakage_px=2, rng=r_seg)
        obstacles = frame_obstacles(frame, cloud)
        world = make_world(scene=scene, item_index=0, label_radius=params.label_radius)
        plan_seed, exec_seed = int(r_plan.integers(2 ** 31)), int(r_exec.integers(2 ** 31))
        for rank in counts:
            grasps = plan_grasps(cloud, method="cna", gripper=spec, rng=plan_seed, obstacles=obstacles, rank=rank)
            assert len(grasps), (item, rank, grasps.reason)
            executed = perturb_poses(np.repeat(grasps.poses[:1], EXECUTIONS, axis=0), ERROR, exec_seed)
            counts[rank] += int(evaluate_poses(world, executed, spec, params).success.sum())
    return counts


@pytest.fixture(scope="module")
def counts() -> dict[str, dict[str, int]]:
    return {item: _successes(item, gripper) for item, gripper in CASES}


def test_robust_pick_is_never_worse_than_the_nominal_one(counts):
    for item, c in counts.items():
        assert c["robust"] >= c["nominal"], (item, c)


def test_robust_pick_wins_over_the_three_items(counts):
    robust = sum(c["robust"] for c in counts.values())
    nominal = sum(c["nominal"] for c in counts.values())
    assert robust > nominal, counts
    # the pinned counts of this seed (out of ATTEMPTS x EXECUTIONS = 40 per item)
    assert counts == PINNED, counts


PINNED = {"white_facecloth": {"nominal": 40, "robust": 40}, "band_aid_tape": {"nominal": 9, "robust": 17},
          "windex": {"nominal": 40, "robust": 40}}
