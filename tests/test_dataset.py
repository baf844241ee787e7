"""Dex-Net 3.0 dataset generation and the authors' tensor layout."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from dataset_helpers import MeshSpec, write_tiny_objects

from suctionkit.dataset import DatasetConfig, generate_dataset, layout, open_dataset, write_dataset
from suctionkit.dataset.generate import (
    FIELDS,
    MANIFEST_NAME,
    Task,
    compute_object_grasps,
    compute_task,
    read_manifest,
)
from suctionkit.dataset.layout import DatasetError
from suctionkit.dataset.presets import PRESETS
from suctionkit.errors import ConfigError
from suctionkit.mesh import create_box

TINY = DatasetConfig(
    grasps_per_object=120, stable_poses=2, images_per_pose=2, seed=1, datapoints_per_file=64
)


def _digest(root: Path) -> str:
    files = sorted((root / "tensors").glob("*.npz")) + sorted((root / "splits").rglob("*.npz"))
    return hashlib.sha256(b"".join(f.name.encode() + f.read_bytes() for f in files)).hexdigest()


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("tiny")
    specs = write_tiny_objects(root / "objects", broken=True)
    summary = generate_dataset(specs, root / "out", TINY)
    return specs, root / "out", summary


def test_tiny_end_to_end(tiny):
    specs, out, summary = tiny
    ds = open_dataset(out)
    assert ds.num_datapoints == summary.num_datapoints > 50
    assert set(FIELDS) <= set(ds.fields)
    assert all(n <= 64 for n in ds.datapoints_per_file)
    im = ds.load("depth_ims_tf_table", 0)
    assert im.dtype == np.float32 and im.shape[1:] == (32, 32, 1)
    assert np.all(np.isfinite(im)) and im.max() < 1.0 and np.median(im) > 0.3
    poses = ds.load_field("hand_poses")
    assert poses.shape == (ds.num_datapoints, 7) and poses.dtype == np.float32
    # Depth (column 2) is the camera distance; the approach angle (column 4) is within the limit.
    assert 0.3 < poses[:, 2].min() and poses[:, 2].max() < 0.8
    assert 0.0 <= poses[:, 4].min() and poses[:, 4].max() <= np.deg2rad(30.0) + 1e-6
    # Distance to the visible centroid: non-negative, within the small objects' extent.
    distance = ds.load_field("centroid_distance_m")
    assert distance.shape == (ds.num_datapoints,) and distance.dtype == np.float32
    assert distance.min() >= 0 and distance.max() < 0.2 and np.median(distance) > 1e-3
    # The visible radius: one value per image (one object), a few millimetres to centimetres.
    radius = ds.load_field("visible_radius_m")
    assert radius.shape == (ds.num_datapoints,) and radius.dtype == np.float32
    assert 2e-3 < radius.min() and radius.max() < 0.15
    image_of = ds.load_field("image_labels")
    for k in np.unique(image_of):
        assert np.ptp(radius[image_of == k]) == 0
    rwr = ds.load_field("robust_suction_wrench_resistance")
    seal = ds.load_field("seal").astype(bool)
    assert rwr.min() >= 0 and rwr.max() <= 1
    assert np.all(rwr[~seal] <= 0.5)  # a grasp that does not seal rarely survives perturbation
    positive = seal & (rwr > ds.config["label_threshold"])
    assert 0 < positive.sum() < len(positive), "both label classes are present"
    assert ds.config["positive_fraction"] == pytest.approx(positive.mean())
    # Splits are 80/20 partitions of every datapoint.
    for name in ("image_wise", "object_wise"):
        train, val = ds.split(name)
        assert len(np.intersect1d(train, val)) == 0
        assert len(train) + len(val) == ds.num_datapoints
    train, val = ds.split("image_wise")
    images = ds.load_field("image_labels")
    assert not set(images[train]) & set(images[val]), "an image is in one split only"
    # The broken mesh is skipped, named, and listed in the card.
    assert "broken" in summary.skipped_objects
    card = (out / "README.md").read_text()
    assert "broken" in card and "positive fraction" in card
    assert not (out / "shards").exists()


def test_layout_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    arrays = {
        "depth_ims_tf_table": rng.random((130, 32, 32, 1), dtype=np.float32),
        "hand_poses": rng.random((130, 7)).astype(np.float32),
        "obj_labels": np.arange(130, dtype=np.int32),
    }
    write_dataset(
        tmp_path,
        arrays,
        {"note": "x"},
        datapoints_per_file=50,
        splits={"image_wise": (np.arange(100), np.arange(100, 130))},
    )
    ds = open_dataset(tmp_path)
    assert ds.datapoints_per_file == [50, 50, 30]
    for name, a in arrays.items():
        back = ds.load_field(name)
        assert back.dtype == a.dtype and np.array_equal(back, a)
    files, local = ds.locate([0, 49, 50, 129])
    assert files.tolist() == [0, 0, 1, 2] and local.tolist() == [0, 49, 0, 29]
    got = np.concatenate(
        [b["obj_labels"] for b in ds.iter_batches(batch_size=16, shuffle=True, seed=3)]
    )
    assert sorted(got.tolist()) == list(range(130)) and got.tolist() != list(range(130))
    # The same arrays give the same bytes.
    write_dataset(tmp_path / "again", arrays, {"note": "x"}, datapoints_per_file=50)
    for f in (tmp_path / "tensors").glob("*.npz"):
        assert f.read_bytes() == (tmp_path / "again" / "tensors" / f.name).read_bytes()


def test_opens_a_folder_in_the_authors_layout(tmp_path):
    """Authors' folders: np.savez_compressed files, a config without file sizes."""
    (tmp_path / "tensors").mkdir()
    for k, n in enumerate((100, 100, 17)):
        np.savez_compressed(
            tmp_path / "tensors" / f"hand_poses_{k:05d}.npz", np.full((n, 7), k, np.float32)
        )
        np.savez_compressed(
            tmp_path / "tensors" / f"robust_suction_wrench_resistance_{k:05d}.npz",
            np.full(n, 0.1 * k, np.float32),
        )
    (tmp_path / "config.json").write_text(
        json.dumps({"datapoints_per_file": 100, "fields": {"hand_poses": {"dtype": "float32"}}})
    )
    ds = open_dataset(tmp_path)
    assert ds.num_datapoints == 217 and ds.fields[0] == "hand_poses"
    assert ds.load("hand_poses", 2).shape == (17, 7)


def test_open_refuses_what_is_not_a_dataset(tmp_path):
    with pytest.raises(DatasetError, match="does not exist"):
        open_dataset(tmp_path / "nope")
    with pytest.raises(DatasetError, match="no tensors/"):
        open_dataset(tmp_path)
    (tmp_path / "tensors").mkdir()
    np.savez(tmp_path / "tensors" / "a_00000.npz", np.zeros(3))
    np.savez(tmp_path / "tensors" / "a_00001.npz", np.zeros(3))
    np.savez(tmp_path / "tensors" / "b_00000.npz", np.zeros(3))
    with pytest.raises(DatasetError, match="missing some files"):
        open_dataset(tmp_path)


def test_same_seed_same_bytes_for_one_and_two_workers(tiny, tmp_path):
    specs, out, _ = tiny
    generate_dataset(specs, tmp_path / "two", TINY, workers=2)
    assert _digest(tmp_path / "two") == _digest(out)


@pytest.mark.slow
def test_same_seed_same_bytes_on_a_local_ray_runtime(tiny, tmp_path):
    pytest.importorskip("ray")
    specs, out, _ = tiny
    generate_dataset(specs, tmp_path / "ray", TINY, workers=2, backend="ray")
    assert _digest(tmp_path / "ray") == _digest(out)


def test_other_configuration_is_refused(tiny, tmp_path):
    specs, out, _ = tiny
    with pytest.raises(DatasetError, match="pass --resume"):
        generate_dataset(specs, out, TINY)
    with pytest.raises(DatasetError, match=r"another configuration \(differs in \['seed'\]\)"):
        generate_dataset(specs, out, TINY.replace(seed=2), resume=True)
    summary = generate_dataset(specs, out, TINY, resume=True)  # complete: nothing to do
    assert summary.tasks_run == 0
    (tmp_path / "junk.txt").write_text("mine")
    with pytest.raises(DatasetError, match="not empty"):
        generate_dataset(specs, tmp_path, TINY)


def test_full_disk_names_the_folder_and_keeps_finished_shards(tiny, tmp_path, monkeypatch):
    specs, out, _ = tiny
    real_fsync, calls = os.fsync, {"n": 0}

    def fsync(fd):
        calls["n"] += 1
        if calls["n"] == 6:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(layout.os, "fsync", fsync)
    with pytest.raises(DatasetError, match=r"shards.*disk full"):
        generate_dataset(specs, tmp_path / "full", TINY)
    monkeypatch.setattr(layout.os, "fsync", real_fsync)
    done = read_manifest(tmp_path / "full" / MANIFEST_NAME)
    assert done, "tasks finished before the disk filled are in the manifest"
    assert not list((tmp_path / "full" / "shards").glob(".*.tmp")), "no partial shard is left"
    generate_dataset(specs, tmp_path / "full", TINY, resume=True)
    assert _digest(tmp_path / "full") == _digest(out)


def test_kill_then_resume_loses_nothing(tiny, tmp_path):
    specs, out, _ = tiny
    script = textwrap.dedent(
        f"""
        import sys, time
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from dataset_helpers import write_tiny_objects
        from suctionkit.dataset import generate_dataset
        from suctionkit.dataset import generate as g
        from suctionkit.dataset.generate import DatasetConfig
        real = g.compute_task
        def slow(*a, **k):
            time.sleep(0.4)
            return real(*a, **k)
        g.compute_task = slow
        specs = write_tiny_objects(__import__("pathlib").Path({str(tmp_path / "objects")!r}),
                                   broken=True)
        generate_dataset(specs, {str(tmp_path / "run")!r}, DatasetConfig(**{TINY.to_dict()!r}))
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script])
    manifest = tmp_path / "run" / MANIFEST_NAME
    deadline = time.time() + 60
    while time.time() < deadline and len(read_manifest(manifest)) < 3:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = read_manifest(manifest)
    assert 3 <= len(finished) < 8, "killed in the middle of the run"
    assert not (tmp_path / "run" / "tensors").exists() or not list(
        (tmp_path / "run" / "tensors").glob("*.npz")
    )
    specs_here = write_tiny_objects(tmp_path / "objects", broken=True)
    summary = generate_dataset(specs_here, tmp_path / "run", TINY, resume=True)
    assert summary.tasks_skipped_resume >= 3 and summary.tasks_run <= 5
    assert _digest(tmp_path / "run") == _digest(out), "no shard lost, duplicated or corrupt"
    ds = open_dataset(tmp_path / "run")
    assert ds.num_datapoints == open_dataset(out).num_datapoints


def test_box_labels_top_centre_positive_edges_negative():
    """On a box in its most probable pose, grasps near the top centre are labelled positive
    and grasps on the top face's edges negative (the cup overhangs the edge: no seal)."""
    extents = np.array([0.10, 0.08, 0.04])
    obj = create_box(tuple(extents), mass_kg=0.3, name="box")
    config = DatasetConfig(grasps_per_object=3000, stable_poses=1, images_per_pose=3, seed=4)
    arrays, _ = compute_task(obj, Task(0, 0, 0, "box"), config)
    grasps = compute_object_grasps(obj, config)[arrays["grasp_labels"]]
    up = obj.stable_poses[0][:3, :3].T @ np.array([0.0, 0.0, 1.0])  # world up, object frame
    axis = int(np.argmax(np.abs(up)))
    top = grasps.approaches @ up < -0.99  # approached from above: on the top face
    assert axis == 2, "a flat box rests on its largest face"
    offset = np.abs(grasps.points[:, :2] - obj.center_of_mass[:2])
    label = arrays["seal"].astype(bool) & (arrays["robust_suction_wrench_resistance"] > 0.2)
    centre = top & (np.linalg.norm(offset, axis=1) < 0.004)
    edge = top & np.any(offset > extents[:2] / 2 - 0.002, axis=1)
    assert centre.sum() >= 3 and edge.sum() >= 3
    assert label[centre].mean() >= 0.9
    assert label[edge].mean() == 0.0


def test_image_grasps_are_the_planners_candidates_labelled_on_the_mesh():
    """grasp_source="image": a box seen from above. The grasps are the image's own (deprojected
    depth at their pixel, approach along the image normal, pixels on the object); on the top
    face, those over the centre are positive and those at the edges negative."""
    from suctionkit.camera import CameraIntrinsics, create_look_at
    from suctionkit.dataset.generate import compute_image_grasps
    from suctionkit.geometry import invert_transform, transform_points
    from suctionkit.render import render_depth
    from suctionkit.scene import create_scene

    extents = np.array([0.10, 0.08, 0.04])
    obj = create_box(tuple(extents), mass_kg=0.3, name="box")
    config = DatasetConfig(grasp_source="image", grasps_per_image=400, stable_poses=1)
    T_world_object = obj.stable_poses[0]
    top = T_world_object[:3, 3] + [0.0, 0.0, extents[2] / 2]
    T_world_camera = create_look_at(top + [0.0, 0.0, 0.6], top, up=(0.0, 1.0, 0.0))
    intrinsics = CameraIntrinsics.primesense()
    image = render_depth(
        create_scene(obj, T_world_object), intrinsics, T_world_camera, compute_normals=False
    )
    T_camera_object = invert_transform(T_world_camera) @ T_world_object
    seen, rwr, sealed = compute_image_grasps(
        obj, image, T_world_object, T_camera_object, config, np.random.default_rng(0)
    )
    assert 300 <= len(seen) <= 400 and rwr.shape == sealed.shape == (len(seen),)
    u, v = np.rint(seen.pixels).astype(int).T
    assert image.mask[v, u].all(), "every grasp is drawn on an object pixel"
    np.testing.assert_allclose(seen.points[:, 2], image.depth_m[v, u], atol=1e-6)
    assert np.all(seen.approaches[:, 2] >= np.cos(np.deg2rad(30.0)) - 1e-9)
    offset = np.abs(transform_points(invert_transform(T_camera_object), seen.points)[:, :2])
    label = sealed & (rwr > 0.2)
    centre = np.linalg.norm(offset, axis=1) < 0.005
    edge = np.any(offset > extents[:2] / 2 - 0.002, axis=1)
    assert centre.sum() >= 3 and edge.sum() >= 3
    assert label[centre].mean() >= 0.9
    assert label[edge].mean() == 0.0


def test_image_grasps_are_moved_along_the_approach_onto_the_surface():
    """A noisy image puts a grasp millimetres above or inside the true surface; its label is
    that of the point the tool touches moving along the approach. A line that misses the object
    keeps its point."""
    from suctionkit.dataset.generate import project_along_approach
    from suctionkit.grasp import SuctionGrasps

    obj = create_box((0.1, 0.08, 0.04), mass_kg=0.3, name="box")
    top = obj.vertices[:, 2].max()
    points = [[0.01, 0.0, top + 0.003], [0.0, 0.01, top - 0.003], [0.3, 0.0, top]]
    down = [[0.0, 0.0, -1.0]] * 3
    grasps = SuctionGrasps.from_arrays(points, down, frame="object", pixels=np.zeros((3, 2)))
    moved = project_along_approach(obj, grasps)
    np.testing.assert_allclose(moved.points[:2, 2], top, atol=1e-6)
    np.testing.assert_allclose(moved.points[:, :2], np.asarray(points)[:, :2])
    np.testing.assert_array_equal(moved.points[2], points[2])
    np.testing.assert_array_equal(moved.approaches, grasps.approaches)


def test_image_grasp_source_end_to_end_is_deterministic(tmp_path):
    specs = write_tiny_objects(tmp_path / "objects")
    config = TINY.replace(grasp_source="image", grasps_per_image=40, noise="carmine")
    generate_dataset(specs, tmp_path / "a", config)
    generate_dataset(specs, tmp_path / "b", config, workers=2)
    assert _digest(tmp_path / "a") == _digest(tmp_path / "b")
    ds = open_dataset(tmp_path / "a")
    generation = ds.config["generation"]["config"]
    assert generation["grasp_source"] == "image" and generation["noise"] == "carmine"
    images = ds.load_field("image_labels")
    assert np.bincount(images).max() <= 40
    positive = ds.load_field("seal").astype(bool) & (
        ds.load_field("robust_suction_wrench_resistance") > 0.2
    )
    assert 0 < positive.sum() < len(positive)


def test_a_seal_contact_model_only_narrows_the_seal_and_changes_nothing_else(tmp_path):
    """``seal_contact_model``: the stored seal is both cups' seal. It draws nothing from the
    label stream, so every other field, and the wrench resistance, equal the one-seal dataset's;
    a taller, stiffer cup seals fewer of the same grasps."""
    from suctionkit.contact.model import ContactModel

    specs = write_tiny_objects(tmp_path / "objects")
    config = TINY.replace(grasp_source="image", grasps_per_image=40, noise="carmine")
    strict = ContactModel().to_dict()
    strict["cup"].update(height_m=0.03, max_stretch=0.05)
    generate_dataset(specs, tmp_path / "one", config)
    generate_dataset(specs, tmp_path / "both", config.replace(seal_contact_model=strict))
    one, both = open_dataset(tmp_path / "one"), open_dataset(tmp_path / "both")
    assert one.num_datapoints == both.num_datapoints > 50
    for field in FIELDS:
        if field != "seal":
            np.testing.assert_array_equal(both.load_field(field), one.load_field(field), field)
    seal_one, seal_both = one.load_field("seal") > 0, both.load_field("seal") > 0
    assert not np.any(seal_both & ~seal_one), "the second cup never adds a seal"
    assert 0 < seal_both.sum() < seal_one.sum()
    record = both.config["generation"]["config"]
    assert record["seal_contact_model"]["cup"]["height_m"] == 0.03
    assert "seal_contact_model" not in one.config["generation"]["config"]
    with pytest.raises(ConfigError, match=r"SuctionCup has no field\(s\) \['height'\]"):
        DatasetConfig(seal_contact_model={"cup": {"height": 0.03}})


def test_bad_configuration_and_objects(tmp_path):
    with pytest.raises(ConfigError, match="grasps_per_object"):
        DatasetConfig(grasps_per_object=0)
    with pytest.raises(ConfigError, match="noise"):
        DatasetConfig(noise="loud")
    with pytest.raises(ConfigError, match="grasp_source"):
        DatasetConfig(grasp_source="surface")
    with pytest.raises(ConfigError, match="grasps_per_image"):
        DatasetConfig(grasps_per_image=0)
    with pytest.raises(ConfigError, match="unique"):
        generate_dataset([MeshSpec("a", tmp_path / "a.obj")] * 2, tmp_path / "o", TINY)
    with pytest.raises(ConfigError, match="backend"):
        generate_dataset([MeshSpec("a", tmp_path / "a.obj")], tmp_path / "o", TINY, backend="spark")


def test_torch_adapter_streams_batches(tmp_path):
    torch = pytest.importorskip("torch")
    x = np.arange(50, dtype=np.float32)
    write_dataset(tmp_path, {"x": x, "y": (x % 2).astype(np.int32)}, datapoints_per_file=8)
    ds = open_dataset(tmp_path)
    loader = torch.utils.data.DataLoader(
        ds.to_torch(indices=np.arange(40), batch_size=16, shuffle=True, seed=0), batch_size=None
    )
    first = [b["x"] for b in loader]
    second = [b["x"] for b in loader]
    assert [len(b) for b in first] == [16, 16, 8]
    assert sorted(torch.cat(first).tolist()) == list(range(40))
    assert not torch.equal(torch.cat(first), torch.cat(second)), "a new order every epoch"


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_keeps_the_data_discipline(name):
    """Training and validation objects of every preset are DESIGN.md's: generated seeds other
    than 0 (the test set), no seed both trained on and validated on, ``random_urdfs`` 000-799
    to train and 800-899 to validate, never 900-999."""
    from suctionkit.dataset.presets import TEST_RANDOM_URDFS, get_preset

    preset = get_preset(name)
    seeds = {"train": set(), "val": set()}
    for source in preset.sources:
        if source.kind == "generated":
            assert source.seed != 0 and source.count > 0 and source.families != "held-out"
            seeds[source.role].add((source.families, source.seed))
        else:
            urdfs = set(range(source.start, source.stop))
            assert urdfs and not urdfs & set(TEST_RANDOM_URDFS)
            assert urdfs <= set(range(0, 800) if source.role == "train" else range(800, 900))
    assert seeds["train"] and seeds["val"] and not seeds["train"] & seeds["val"]


def test_household_preset_is_dexnet3_image_with_open_containers_added():
    """``dexnet3-image-household`` keeps every ``dexnet3-image`` source as it is and adds the
    household family set's objects; no preset may draw the held-out validation families."""
    from suctionkit.dataset.presets import ObjectSource, get_preset

    home, image = get_preset("dexnet3-image-household"), get_preset("dexnet3-image")
    assert home.config == image.config
    assert home.sources[: len(image.sources)] == image.sources
    added = home.sources[len(image.sources) :]
    assert {(s.role, s.families) for s in added} == {("train", "household"), ("val", "household")}
    assert [s.folder_name for s in added] == ["train_household_s7", "val_household_s8"]
    with pytest.raises(ConfigError, match="held-out ones are for validation"):
        ObjectSource("generated", "train", seed=5, count=3, families="held-out")


def test_full_preset_is_dexnet3_image_on_every_training_object():
    """``dexnet3-image-full`` is ``dexnet3-image`` with DESIGN.md's whole training allotment:
    the same dataset config and validation objects, 600 generated training objects and
    ``random_urdfs`` 000-799."""
    from suctionkit.dataset.presets import get_preset

    full, image = get_preset("dexnet3-image-full"), get_preset("dexnet3-image")
    assert full.config == image.config
    val = [s for s in full.sources if s.role == "val"]
    assert val == [s for s in image.sources if s.role == "val"]
    train = [s for s in full.sources if s.role == "train"]
    assert sum(s.count for s in train if s.kind == "generated") == 600
    urdfs = set().union(*(range(s.start, s.stop) for s in train if s.kind == "random_urdfs"))
    assert urdfs == set(range(800))
