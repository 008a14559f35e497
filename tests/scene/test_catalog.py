"""Tests of graspkit.scene.catalog: the 40 ARC'17 items, Table 4.1/4.6, flags and item models."""

from __future__ import annotations

import json

import numpy as np
import pytest

from graspkit.errors import InvalidParameterError, UnknownItemError
from graspkit.scene import catalog as cat
from graspkit.scene.catalog import get_item, item_mesh, item_stable_poses, load_catalog, register_item


def test_forty_items_with_official_data(real_data):
    items = load_catalog(include_registered=False)
    assert len(items) == 40
    official = json.loads((real_data / "arc2017_items" / "items.json").read_text())
    for rec in official:
        spec = items[rec["name"]]
        assert spec.type == rec["type"]
        assert spec.dimensions_m == pytest.approx(tuple(rec["dimensions_m"]))
        assert spec.weight_kg == pytest.approx(rec["weight_kg"])
        assert (spec.mesh_path is not None) == (rec["mesh"] is not None)


def test_table_4_1_counts_follow_the_rows():
    items = load_catalog(include_registered=False).values()
    # the rows of Table 4.1 mark 11 Pincher and 24 vacuum items (its footer says 25/40 for vacuum)
    assert sum(s.pincher for s in items) == 11
    assert sum(s.vacuum for s in items) == 24
    both = {s.name for s in items if s.pincher and s.vacuum}
    assert both == {"expo_eraser", "duct_tape"}
    neither = {s.name for s in items if not s.pincher and not s.vacuum}
    assert neither == {
        "epsom_salts", "fiskars_scissors", "hanes_socks", "band_aid_tape", "mesh_cup",
        "poland_spring_water", "ice_cube_tray",
    }


def test_table_4_6_no_grasp_reasons():
    reasons = {s.name: s.no_grasp_reason for s in load_catalog().values() if s.no_grasp_reason}
    assert reasons == {
        "band_aid_tape": "Unavailable item",
        "epsom_salts": "Too heavy",
        "mesh_cup": "Too large for Pincher, unfeasible texture for vacuum",
        "poland_spring_water": "Too large for Pincher, unfeasible texture for vacuum",
        "fiskars_scissors": "Small and flat, too small for vacuum",
        "hanes_socks": "Too heavy",
    }


def test_material_flags_have_reasons():
    items = load_catalog()
    assert items["mesh_cup"].porous and items["marbles"].porous
    assert items["table_cloth"].flimsy
    assert items["black_fashion_gloves"].has_label and items["pie_plates"].has_label
    assert not items["windex"].porous
    for spec in items.values():
        for flag in ("porous", "deformable", "flimsy", "has_label"):
            if getattr(spec, flag):
                assert len(spec.flag_reasons.get(flag, "")) > 10, (spec.name, flag)


def test_unknown_item_lists_close_matches():
    with pytest.raises(UnknownItemError, match="expo_eraser"):
        get_item("expo_erasr")


@pytest.mark.parametrize("name", sorted(load_catalog(include_registered=False)))
def test_every_item_model_is_usable(name):
    spec = get_item(name)
    mesh = item_mesh(name)
    assert np.isfinite(mesh.vertices).all() and len(mesh.faces) > 0
    assert mesh.is_watertight
    assert mesh.convex_hull.volume > 0
    assert mesh.volume > 0
    assert np.allclose(mesh.center_mass, 0.0, atol=1e-6)
    if spec.scan_scaled:
        # boxes, cylinders and scaled scans match the official dimensions
        assert np.sort(mesh.extents) == pytest.approx(np.sort(spec.dimensions_m), abs=0.02)
    tfs, probs = item_stable_poses(name)
    assert len(probs) >= 1 and probs.sum() == pytest.approx(1.0)
    lowest = np.einsum("ij,nj->ni", tfs[0][:3, :3], mesh.vertices)[:, 2].min() + tfs[0][2, 3]
    assert lowest == pytest.approx(0.0, abs=1e-6)


SCANNED = sorted(n for n, s in load_catalog(include_registered=False).items() if s.mesh_path)


def test_sixteen_scans_nine_used():
    assert len(SCANNED) == 16
    used = {n for n in SCANNED if get_item(n).shape == "mesh"}
    assert used == {
        "balloons", "band_aid_tape", "burts_bees_baby_wipes", "duct_tape", "glue_sticks", "hand_weight",
        "scotch_sponges", "toilet_brush", "white_facecloth",
    }
    for name in set(SCANNED) - used:  # rigid packages modelled by their primitive, with the reason
        assert "scan_mesh" in get_item(name).flag_reasons["scan"]


@pytest.mark.parametrize("name", SCANNED)
def test_every_repaired_scan_is_usable(name):
    spec = get_item(name)
    scan = cat.scan_mesh(name)
    assert np.isfinite(scan.vertices).all() and scan.is_watertight and scan.volume > 0
    assert np.allclose(scan.center_mass, 0.0, atol=1e-6)
    if spec.scan_scaled:
        assert scan.extents == pytest.approx(spec.dimensions_m, abs=0.02)
    else:  # toilet_brush keeps its scanned size, which the docs state
        assert np.sort(scan.extents) == pytest.approx([0.064, 0.074, 0.298], abs=0.01)
    # the repaired solid is not a blown-up blob: it fits well inside the scan's official box
    assert scan.volume < 1.01 * np.prod(scan.extents)


def test_scan_mesh_of_an_unscanned_item():
    with pytest.raises(UnknownItemError, match="no scanned mesh"):
        cat.scan_mesh("windex")


def test_item_mesh_is_a_copy():
    a = item_mesh("crayons")
    a.apply_translation((1.0, 0.0, 0.0))
    assert np.allclose(item_mesh("crayons").center_mass, 0.0, atol=1e-6)


def test_register_item_from_trimesh():
    import trimesh

    box = trimesh.creation.box(extents=(0.05, 0.08, 0.02))
    box.apply_translation((0.3, 0.0, 0.0))
    try:
        spec = register_item("test_block", box, weight_kg=0.1, vacuum=True, porous=True, porous_reason="foam block")
        assert get_item("test_block") is spec
        assert spec.vacuum and spec.porous and spec.flag_reasons["porous"] == "foam block"
        assert np.allclose(item_mesh("test_block").center_mass, 0.0, atol=1e-9)
        assert "test_block" in load_catalog()
        with pytest.raises(InvalidParameterError, match="ARC'17"):
            register_item("crayons", box, weight_kg=0.1)
        with pytest.raises(InvalidParameterError, match="weight_kg"):
            register_item("bad", box, weight_kg=-1.0)
    finally:
        cat.unregister_item("test_block")
    with pytest.raises(UnknownItemError):
        get_item("test_block")


def test_register_item_from_a_mesh_file_with_repair(tmp_path):
    import trimesh

    from graspkit.scene import make_scene

    path = tmp_path / "mug.ply"
    trimesh.creation.cylinder(radius=0.04, height=0.1, sections=24).export(path)
    try:
        spec = register_item("test_mug", path, weight_kg=0.3, pincher=True, repair=True)
        mesh = item_mesh("test_mug")
        assert mesh.is_watertight
        assert np.sort(mesh.extents) == pytest.approx([0.08, 0.08, 0.1], abs=0.005)
        assert spec.mesh_path == str(path) and spec.shape == "mesh"
        scene = make_scene(["test_mug", "crayons"], rng=0)
        assert scene.items[0].spec is spec
    finally:
        cat.unregister_item("test_mug")
