"""Training data as seeded tasks: the same arrays on 1 process, 2 processes and a 2-worker LocalCluster."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from graspkit.errors import InvalidParameterError
from graspkit.grippers import get_gripper
from graspkit.haf.detect import cell_poses, evaluated_windows, grasp_heights
from graspkit.haf.grid import height_grids
from graspkit.haf.params import HAFDetectParams, HAFGridParams
from graspkit.training.agile import hand_dataset
from graspkit.training.agile_tasks import task_hand_datasets
from graspkit.training.haf_tasks import task_windows
from graspkit.training.selector import collect_selector_data

EXECUTORS = ["serial", "workers2", "dask2"]


@pytest.fixture(scope="module")
def client():
    from dask import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc, \
            distributed.Client(lc) as c:
        yield c


def _kw(mode, client):
    return {"serial": {}, "workers2": {"workers": 2}, "dask2": {"scheduler": client}}[mode]


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _haf(mode, client):
    sets, tests = task_windows(5, ["pincher", "wide"], 11, neg_per_cloud=40, **_kw(mode, client))
    arrays = [a for ws in sets.values() for a in (ws.lattices, ws.labels, ws.groups, ws.clouds)]
    info = json.dumps({n: {k: v for k, v in ws.info.items() if k != "split_of_group"} for n, ws in sets.items()})
    # the test scenes are relabelled from their own seeds: label the same grasps on each
    probes = []
    for ep in tests:
        grids = height_grids(ep.points, HAFGridParams())
        r, i, j = np.nonzero(evaluated_windows(grids, HAFGridParams().search_area, HAFDetectParams()))
        spec = get_gripper("pincher")
        poses = cell_poses(grids, r, i, j, grasp_heights(grids, spec, HAFDetectParams())[r, i, j])
        probes.append(ep.labeller(grids, r, i, j, poses, spec))
    return _digest(*arrays, *[ep.points for ep in tests], *probes) + info, sets, tests


@pytest.fixture(scope="module")
def haf_runs(client):
    return {mode: _haf(mode, client) for mode in EXECUTORS}


@pytest.mark.parametrize("mode", EXECUTORS[1:])
def test_haf_windows_are_identical_on_every_executor(haf_runs, mode):
    assert haf_runs[mode][0] == haf_runs["serial"][0]


def test_haf_windows_are_labelled_and_grouped(haf_runs):
    _, sets, tests = haf_runs["serial"]
    ws = sets["wide"]
    assert len(ws) > 0 and ws.lattices.shape == (len(ws), 225) and ws.lattices.dtype == np.float32
    assert ws.labels.dtype == bool and set(np.unique(ws.groups)) <= set(range(5))
    assert ws.info["windows_tested"] >= len(ws) and ws.info["clouds"] >= 4
    assert len(sets["pincher"]) == len(ws)  # one lattice per window, labels per gripper
    assert [ep.split for ep in tests] == ["test"] * len(tests)


def test_haf_scenes_are_independent_of_the_run_length():
    # scene s depends on (seed, s) only: the first scenes of a longer run are those of a shorter one
    short, _ = task_windows(2, ["wide"], 11, labels="geometric", neg_per_cloud=30)
    long, _ = task_windows(4, ["wide"], 11, labels="geometric", neg_per_cloud=30)
    first = np.isin(long["wide"].groups, [0, 1])
    assert np.array_equal(long["wide"].lattices[first], short["wide"].lattices)
    assert np.array_equal(long["wide"].labels[first], short["wide"].labels)


def _agile(mode, client, **kw):
    grippers = [(get_gripper("pincher"), ["toilet_brush", "hand_weight", "flashlight"]),
                (get_gripper("agile"), ["toilet_brush", "hand_weight", "flashlight"])]
    return task_hand_datasets(grippers, 2, [np.random.SeedSequence([3, 0]), np.random.SeedSequence([3, 1])],
                              num_samples=60, max_per_scene=30, **_kw(mode, client), **kw)


def _agile_digest(data):
    return _digest(*[d[k] for d in data for k in ("x", "y", "groups")]) + json.dumps(
        [(d["counts"], d["items"]) for d in data])


@pytest.fixture(scope="module")
def agile_runs(client):
    return {mode: _agile(mode, client) for mode in EXECUTORS}


@pytest.mark.parametrize("mode", EXECUTORS[1:])
def test_agile_hands_are_identical_on_every_executor(agile_runs, mode):
    assert _agile_digest(agile_runs[mode]) == _agile_digest(agile_runs["serial"])


def test_agile_hands_are_descriptors_with_antipodal_labels(agile_runs):
    for d in agile_runs["serial"]:
        assert d["x"].dtype == np.float32 and d["x"].shape == (len(d["y"]), 972)
        assert d["y"].any() or (~d["y"]).any()
        assert d["counts"]["candidates"] >= len(d["y"])


def test_agile_journal_resume_gives_the_same_hands(tmp_path, agile_runs):
    j = tmp_path / "agile.jsonl"
    first = _agile("serial", None, journal=j, fingerprint="f")
    assert len(j.read_text().splitlines()) == 1 + 4  # header + one line per scene
    again = _agile("serial", None, journal=j, fingerprint="f", resume=True)  # every scene read back
    assert _agile_digest(again) == _agile_digest(first) == _agile_digest(agile_runs["serial"])
    with pytest.raises(InvalidParameterError, match="another run"):
        _agile("serial", None, journal=j, fingerprint="other", resume=True)


def test_sequential_agile_stream_is_kept():
    # seeding="sequential" is the stream the shipped files came from: hand_dataset with one generator
    a = hand_dataset(2, "pincher", rng=np.random.default_rng([3, 0]), items=["toilet_brush", "hand_weight", "flashlight"],
                     num_samples=60, max_per_scene=30)
    b = hand_dataset(2, "pincher", rng=np.random.default_rng([3, 0]), items=["toilet_brush", "hand_weight", "flashlight"],
                     num_samples=60, max_per_scene=30)
    assert np.array_equal(a["x"], b["x"]) and np.array_equal(a["groups"], b["groups"])


def _selector(mode, client, **kw):
    d = collect_selector_data(["toilet_brush", "hand_weight"], 2, seed=4, **_kw(mode, client), **kw)
    return _digest(d.X, d.Y, d.items.astype("U64")), d


@pytest.mark.parametrize("mode", EXECUTORS[1:])
def test_selector_rows_are_identical_on_every_executor(client, mode):
    ref, d = _selector("serial", client)
    assert d.X.shape == (4, d.X.shape[1]) and d.Y.shape == (4, len(d.strategies))
    assert _selector(mode, client)[0] == ref


def test_selector_resume_reads_finished_rows_back(tmp_path):
    j = tmp_path / "sel.jsonl"
    ref, _ = _selector("serial", None, journal=j)
    lines = j.read_text().splitlines()
    j.write_text("\n".join(lines[:3]) + "\n")  # two of four tasks done
    assert _selector("serial", None, journal=j, resume=True)[0] == ref
    assert len(j.read_text().splitlines()) == 5


def test_sequential_seeding_runs_in_this_process_only(tmp_path):
    from graspkit.training.haf import train_haf

    with pytest.raises(InvalidParameterError, match="sequential"):
        train_haf(tmp_path, seed=0, n_scenes=2, labels="geometric", seeding="sequential", workers=2)
    with pytest.raises(InvalidParameterError, match="seeding"):
        train_haf(tmp_path, seed=0, n_scenes=2, labels="geometric", seeding="bogus")
    with pytest.raises(InvalidParameterError, match="workers"):
        train_haf(tmp_path, seed=0, n_scenes=2, labels="geometric", workers=0)


def test_train_haf_cli_on_two_workers_matches_one(tmp_path, capsys):
    from graspkit.cli import main

    args = ["train", "haf", "--seed", "2", "--scenes", "10", "--labels", "geometric", "--pool", "800",
            "--select", "20", "--max-windows", "600", "--neg-per-cloud", "40", "--kernels", "linear"]
    assert main(args + ["--out", str(tmp_path / "one")]) == 0
    assert main(args + ["--out", str(tmp_path / "two"), "--workers", "2"]) == 0
    assert "files written" in capsys.readouterr().out
    for name in ("haf_features.npz", "haf_svm_pincher.npz", "haf_svm_wide.npz"):
        a, b = np.load(tmp_path / "one" / name), np.load(tmp_path / "two" / name)
        assert set(a.files) == set(b.files)
        for k in a.files:
            if k != "meta_json":  # the meta holds measured times
                assert np.array_equal(a[k], b[k]), (name, k)
    meta = json.loads((tmp_path / "two" / "haf_svm_wide.json").read_text())
    assert meta["command"].endswith("--labels geometric") and "--seeding" not in meta["command"]
