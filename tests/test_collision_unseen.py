"""The space the camera did not see: the swept tool must stay above the observed height map."""

import numpy as np
import pytest

from graspkit.collision import UNSEEN, SweepParams, UnseenSpace, swept_collisions
from graspkit.grasp import Grasps
from graspkit.grippers import PINCHER, VACUUM
from graspkit.robust import rank_robust
from graspkit.transforms import pose_from_rt

UP = np.array([0.0, 0.0, 1.0])
TOP = 0.12  # the box's top
SEEN_WALL = 0.10  # the camera sees the tote's walls up to here; they reach 0.33 m


def _grid(x0, x1, y0, y1, z, step=0.005):
    x, y = np.meshgrid(np.arange(x0, x1 + 1e-9, step), np.arange(y0, y1 + 1e-9, step))
    return np.c_[x.ravel(), y.ravel(), np.full(x.size, z)]


def _wall_x(x, y0, y1, z1, step=0.005):
    y, z = np.meshgrid(np.arange(y0, y1 + 1e-9, step), np.arange(0.0, z1 + 1e-9, step))
    return np.c_[np.full(y.size, x), y.ravel(), z.ravel()]


@pytest.fixture
def tote():
    """A 0.6 x 0.4 m tote floor and its walls seen up to SEEN_WALL; a 10 x 10 x 12 cm box in it."""
    floor = _grid(-0.3, 0.3, -0.2, 0.2, 0.0)
    box = _grid(0.15, 0.25, -0.05, 0.05, TOP)
    floor = floor[~((floor[:, 0] > 0.148) & (floor[:, 0] < 0.252) & (np.abs(floor[:, 1]) < 0.052))]
    walls = np.concatenate([_wall_x(-0.3, -0.2, 0.2, SEEN_WALL), _wall_x(0.3, -0.2, 0.2, SEEN_WALL),
                            _wall_x(-0.2, -0.3, 0.3, SEEN_WALL)[:, [1, 0, 2]],
                            _wall_x(0.2, -0.3, 0.3, SEEN_WALL)[:, [1, 0, 2]]])
    return box, np.concatenate([floor, walls])


def _tilted(deg, at, toward=+1.0):
    """A pose whose approach leans ``deg`` from straight down; the tool body rises towards +x (toward=+1)."""
    a = np.radians(deg)
    z = np.array([-toward * np.sin(a), 0.0, -np.cos(a)])
    x = np.array([0.0, 1.0, 0.0])
    return pose_from_rt(np.stack([x, np.cross(z, x), z], axis=1), at)


def test_blocked_height_of_floor_item_walls_and_beyond(tote):
    box, obstacles = tote
    space = UnseenSpace(obstacles, UP, item=box, support=0.0, dilate=0)
    q = np.array([[-0.1, 0.0, 0.0], [0.2, 0.0, 0.0], [0.3, 0.0, 0.0], [0.45, 0.0, 0.0]])
    h = space.blocked_height(q)
    assert h[0] == pytest.approx(0.0, abs=1e-9)  # the floor
    assert h[1] == pytest.approx(0.0, abs=1e-9)  # the item's columns: down to its support only
    assert h[2] == pytest.approx(SEEN_WALL, abs=1e-9)  # the wall, as high as it was seen
    assert h[3] == np.inf  # beyond the frame: unknown


def test_a_tilted_tool_leaving_the_frame_under_the_unseen_wall_is_caught(tote):
    box, obstacles = tote
    space = UnseenSpace(obstacles, UP, item=box, support=0.0)
    # 70 degrees from straight down at the box's top, the body rising over the +x wall: the
    # fingers cross x = 0.3 about 0.05 m above the part of the wall the camera saw
    pose = _tilted(70.0, [0.2, 0.0, TOP])[None]
    assert not swept_collisions(pose, PINCHER, obstacles).hit[0]  # the observed points alone miss it
    res = swept_collisions(pose, PINCHER, obstacles, unseen=space)
    assert res.hit[0] and res.reason[0] == UNSEEN
    # straight down onto the same box: clear of everything
    down = _tilted(0.0, [0.2, 0.0, TOP])[None]
    assert not swept_collisions(down, PINCHER, obstacles, unseen=space).hit[0]
    assert not swept_collisions(down, VACUUM, obstacles, unseen=space).hit[0]


def test_holes_are_filled_from_their_neighbours_and_space_under_a_seen_surface_is_blocked():
    floor = _grid(-0.3, 0.3, -0.2, 0.2, 0.0)
    wall = _wall_x(0.2, -0.2, 0.2, 0.3)
    wall = wall[~((np.abs(wall[:, 1]) < 0.03) & (np.abs(wall[:, 2] - 0.1) < 0.03))]  # a 6 cm dropout
    hole = (np.abs(floor[:, 0] + 0.1) < 0.012) & (np.abs(floor[:, 1]) < 0.012)  # and one in the floor
    obstacles = np.concatenate([floor[~hole], wall])
    space = UnseenSpace(obstacles, UP, dilate=0)
    assert space.blocked_height(np.array([-0.1, 0.0, 0.0])) == pytest.approx(0.0, abs=1e-9)  # not unknown
    assert space.blocked_height(np.array([0.2, 0.0, 0.1])) == pytest.approx(0.3, abs=1e-9)
    # a cup approaching along -x inside the tote, its shaft through the wall's dropout at 0.1 m:
    # the observed points miss it, the wall's column does not
    side = pose_from_rt(np.stack([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]], axis=1), [0.1, 0.0, 0.1])
    assert not swept_collisions(side[None], VACUUM, obstacles).hit[0]
    assert swept_collisions(side[None], VACUUM, obstacles, unseen=space).reason[0] == UNSEEN
    # a shelf seen from above at 0.12 m: a finger sliding under it comes through unseen space
    shelf = _grid(-0.25, -0.05, -0.1, 0.1, 0.12)
    space = UnseenSpace(np.concatenate([floor, shelf]), UP, dilate=0)
    under = pose_from_rt(np.stack([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], axis=1), [-0.1, 0.0, 0.06])
    assert space.blocked_height(np.array([-0.1, 0.0, 0.06])) == pytest.approx(0.12, abs=1e-9)
    assert swept_collisions(under[None], PINCHER, None, unseen=space).reason[0] == UNSEEN


def test_rank_robust_drops_what_leaves_the_frame_and_counts_it(tote):
    box, obstacles = tote
    poses = np.stack([_tilted(70.0, [0.2, 0.0, TOP]), _tilted(0.0, [0.2, 0.0, TOP - 0.01]),
                      _tilted(45.0, [0.2, 0.0, TOP], toward=-1.0)])
    grasps = Grasps.from_poses(poses, np.array([3.0, 1.0, 2.0]), np.full(3, PINCHER.max_opening),
                               method="test", gripper="pincher")
    out = rank_robust(grasps, box, PINCHER, obstacles=obstacles, rng=0)
    assert out.info["dropped"]["unseen"] == 1  # the body over the +x wall; the one over the tote stays
    assert len(out) == 2
    kept = rank_robust(grasps, box, PINCHER, obstacles=obstacles, rng=0, sweep=SweepParams(unseen=False))
    assert kept.info["dropped"]["unseen"] == 0 and len(kept) == 3


def test_beyond_a_walled_frame_is_blocked_beyond_a_table_only_its_edge(tote):
    box, obstacles = tote
    assert UnseenSpace(obstacles, UP, item=box, support=0.0).beyond == np.inf  # a tote: walls out of view
    table = _grid(0.05, 0.35, -0.15, 0.15, 0.0)
    table = table[~((table[:, 0] > 0.148) & (table[:, 0] < 0.252) & (np.abs(table[:, 1]) < 0.052))]
    space = UnseenSpace(table, UP, item=box, support=0.0)
    assert space.beyond == pytest.approx(0.0, abs=1e-9)  # a table goes on as its edge does
    # the tilted grasp whose body leaves the table patch is free there, and caught in the tote
    pose = _tilted(70.0, [0.2, 0.0, TOP])[None]
    assert not swept_collisions(pose, PINCHER, table, unseen=space).hit[0]


def test_a_large_frame_is_mapped_from_a_spread_subset_close_to_the_whole(monkeypatch):
    import graspkit.visibility as collision

    step = 0.0015  # about a depth camera's density at 0.5-1 m
    box = _grid(0.15, 0.25, -0.05, 0.05, TOP, step)
    walls = [_wall_x(s * 0.3, -0.2, 0.2, SEEN_WALL, step) for s in (-1, 1)]
    walls += [_wall_x(s * 0.2, -0.3, 0.3, SEEN_WALL, step)[:, [1, 0, 2]] for s in (-1, 1)]
    frame = np.concatenate([_grid(-0.3, 0.3, -0.2, 0.2, 0.0, step)] + walls)
    assert len(frame) > 2 * collision.MAP_POINTS
    sub = UnseenSpace(frame, UP, item=box, support=0.0)
    monkeypatch.setattr(collision, "MAP_POINTS", len(frame) + 1)
    whole = UnseenSpace(frame, UP, item=box, support=0.0)
    assert sub.shape == whole.shape and sub.beyond == whole.beyond
    np.testing.assert_allclose(sub.height, whole.height, atol=2e-3)


def test_bad_inputs_are_named(tote):
    from graspkit.errors import InvalidParameterError

    box, obstacles = tote
    with pytest.raises(InvalidParameterError, match="up"):
        UnseenSpace(obstacles, (0.0, 0.0, 0.0))
    with pytest.raises(InvalidParameterError, match="cell"):
        UnseenSpace(obstacles, UP, cell=0.0)
    with pytest.raises(InvalidParameterError, match="dilate"):
        UnseenSpace(obstacles, UP, dilate=-1)
    with pytest.raises(InvalidParameterError, match="obstacles"):
        UnseenSpace(np.zeros((3, 2)), UP)
    with pytest.raises(InvalidParameterError, match="item"):
        UnseenSpace(obstacles, UP, item=np.zeros(5))
    # non-finite rows are dropped, not mapped
    noisy = np.concatenate([obstacles, np.full((3, 3), np.nan)])
    np.testing.assert_array_equal(UnseenSpace(noisy, UP, item=box).height, UnseenSpace(obstacles, UP, item=box).height)
