"""Scene export: glTF and PLY files that trimesh loads back with every part."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import graspkit
from graspkit.errors import InvalidParameterError
from graspkit.grippers import PINCHER, VACUUM
from graspkit.scene.tote import ARC_TOTE
from graspkit.viz.export import export_scene, gripper_mesh, score_colors


@pytest.fixture(scope="module")
def planned(real_data):
    cloud = graspkit.read_cloud(real_data / "clouds/haf/pcd2.pcd")
    return cloud, graspkit.plan_grasps(cloud, method="cna", gripper="vacuum", rng=0)


def test_glb_has_the_cloud_the_tote_and_one_node_per_grasp(planned, tmp_path):
    cloud, grasps = planned
    path = export_scene(tmp_path / "scene.glb", cloud, grasps, top=5, tote=ARC_TOTE)
    scene = trimesh.load(path)
    assert isinstance(scene, trimesh.Scene)
    names = sorted(scene.graph.nodes_geometry)
    assert names == ["cloud", "grasp_000", "grasp_001", "grasp_002", "grasp_003", "grasp_004", "tote"]
    assert len(scene.geometry["cloud"].vertices) == len(cloud.finite())
    best = scene.geometry["grasp_000"]
    # the best cup's lip centre is the best grasp's contact point
    lip = np.asarray(best.vertices)
    assert np.linalg.norm(lip.mean(axis=0) - grasps[0].position) < 0.05
    c0, c4 = best.visual.face_colors[0, :3], scene.geometry["grasp_004"].visual.face_colors[0, :3]
    assert not np.array_equal(c0, c4)  # coloured by score


def test_ply_is_one_coloured_mesh(planned, tmp_path):
    cloud, grasps = planned
    path = export_scene(tmp_path / "scene.ply", cloud, grasps, top=3)
    mesh = trimesh.load(path, process=False)
    v, f = gripper_mesh(VACUUM)
    assert len(mesh.vertices) == len(cloud.finite()) + 3 * len(v)
    assert len(mesh.faces) == 3 * len(f)
    assert mesh.visual.vertex_colors.shape == (len(mesh.vertices), 4)


def test_gripper_meshes_follow_the_spec():
    v, _ = gripper_mesh(PINCHER, width=0.02)
    assert np.isclose(v[:, 0].max(), 0.01 + PINCHER.finger_thickness)  # finger outer face
    assert np.isclose(v[:, 1].max(), PINCHER.finger_depth / 2)
    assert v[:, 2].max() <= 1e-12  # the gripper stays behind the contact (tool z = approach)
    v, _ = gripper_mesh(VACUUM)
    assert np.isclose(np.hypot(v[:, 0], v[:, 1]).max(), VACUUM.cup_radius, atol=1e-9)


def test_colours_and_bad_arguments(planned, tmp_path):
    cols = score_colors([0.0, 0.5, 1.0])
    assert cols.shape == (3, 3) and tuple(cols[0]) == (68, 1, 84) and tuple(cols[-1]) == (253, 231, 37)
    cloud, grasps = planned
    with pytest.raises(InvalidParameterError, match=r"'\.obj' is not supported \(valid: \.glb, \.ply\)"):
        export_scene(tmp_path / "scene.obj", cloud, grasps)
    with pytest.raises(InvalidParameterError, match="top must be >= 0"):
        export_scene(tmp_path / "scene.glb", cloud, grasps, top=-1)
    empty = export_scene(tmp_path / "empty.glb", cloud, graspkit.Grasps.empty("none"))
    assert sorted(trimesh.load(empty).graph.nodes_geometry) == ["cloud"]
