"""Heap datasets (``DatasetConfig(scene="heap")``): labels on the touched object, the tool's
collisions with neighbours, determinism across workers, resume, and the preset's objects."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from dataset_helpers import write_tiny_objects

pytest.importorskip("pybullet")

from suctionkit.dataset import DatasetConfig, generate_dataset, open_dataset  # noqa: E402
from suctionkit.dataset.generate import MANIFEST_NAME, read_manifest  # noqa: E402
from suctionkit.dataset.heap import (  # noqa: E402
    TOOL,
    compute_heap_labels,
    plan_heap_tasks,
)
from suctionkit.errors import ConfigError  # noqa: E402
from suctionkit.grasp import SuctionGrasps  # noqa: E402
from suctionkit.heap import create_heap_scene  # noqa: E402
from suctionkit.mesh import create_box  # noqa: E402

LABELS = DatasetConfig(scene="heap", grasp_source="image", target_mass_kg="object", seed=0)
TINY_HEAPS = DatasetConfig(
    scene="heap", grasp_source="image", heaps=4, objects_per_heap=3, min_objects_per_heap=2,
    images_per_heap=2, grasps_per_image=25, noise="carmine", target_mass_kg="object", seed=3,
    datapoints_per_file=40,
)  # fmt: skip


def _at(x, y, z=0.0):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _down(points):
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    return SuctionGrasps(points, np.tile([0.0, 0.0, -1.0], (len(points), 1)), "world")


def _two_boxes(tall_height_m=0.05):
    """A low wide box (index 0, 3 cm tall, top at z = 0.03) and a box beside it (index 1) whose
    -x face is at x = 0.02, both standing on the bin's floor."""
    low = create_box((0.08, 0.08, 0.03), mass_kg=0.1, name="low")
    tall = create_box((0.04, 0.04, tall_height_m), mass_kg=0.3, name="tall")
    return create_heap_scene(
        [low, tall], [_at(-0.02, 0.0, 0.015), _at(0.04, 0.0, tall_height_m / 2)]
    )


def test_grasps_are_labelled_on_the_object_they_touch():
    scene = _two_boxes(tall_height_m=0.03)  # two tops at the same height, 2 cm apart
    grasps = _down([[-0.03, 0.0, 0.031], [0.045, 0.0, 0.031]])
    labels = compute_heap_labels(scene, grasps, LABELS, np.random.default_rng(0))
    assert labels.touched.tolist() == [0, 1] and labels.object_index.tolist() == [0, 1]
    assert labels.sealed.all() and np.all(labels.rwr > 0.5)
    assert not labels.collision.any() and not labels.straddle.any()
    # A grasp over the gap between them: the lip lands on both, so it is labelled 0.
    seam = compute_heap_labels(scene, _down([[0.021, 0.0, 0.031]]), LABELS,
                               np.random.default_rng(0))  # fmt: skip
    assert seam.straddle[0] and not seam.sealed[0] and seam.rwr[0] == 0


def test_a_neighbour_in_the_cups_path_zeroes_the_label():
    # On the low box's top, 8.2 mm from the tall neighbour's face: the lip (7.5 mm) lands on
    # the low box alone, but the cup body (9 mm) comes down on the neighbour first.
    gap = 0.0082
    assert TOOL.cup_body_radius_m > gap > 0.0075
    point = [[0.02 - gap, 0.0, 0.03]]
    blocked = compute_heap_labels(_two_boxes(0.05), _down(point), LABELS,
                                  np.random.default_rng(0))  # fmt: skip
    assert blocked.touched[0] == 0 and blocked.collision[0] and not blocked.straddle[0]
    assert not blocked.sealed[0] and blocked.rwr[0] == 0
    # The same grasp with the neighbour no taller than the low box is a good grasp.
    clear = compute_heap_labels(_two_boxes(0.03), _down(point), LABELS,
                                np.random.default_rng(0))  # fmt: skip
    assert not clear.collision[0] and clear.sealed[0] and clear.rwr[0] > 0.5


def test_the_bin_wall_in_the_cups_path_zeroes_the_label():
    # The default bin's +x wall is at x = 0.15, 6 cm tall; a box 3 cm tall stands against it.
    box = create_box((0.06, 0.06, 0.03), mass_kg=0.1, name="by_the_wall")
    scene = create_heap_scene([box], [_at(0.15 - 0.03, 0.0, 0.015)])
    labels = compute_heap_labels(scene, _down([[0.15 - 0.006, 0.0, 0.03], [0.12, 0.0, 0.03]]),
                                 LABELS, np.random.default_rng(0))  # fmt: skip
    assert labels.collision.tolist() == [True, False]
    assert labels.sealed.tolist() == [False, True]


def test_tool_clearance_is_the_judges_tool():
    from evaluation.sim.judge import JudgeConfig

    judge = JudgeConfig()
    tool = judge.tool
    for name in ("cup_body_radius_m", "cup_length_m", "shaft_radius_m", "shaft_length_m"):
        assert getattr(TOOL, name) == getattr(tool, name), name
    assert (TOOL.standoff_m, TOOL.contact_search_m, TOOL.collision_tolerance_m) == (
        judge.standoff_m, judge.contact_search_m, judge.collision_tolerance_m)  # fmt: skip


def _digest(root: Path) -> str:
    files = sorted((root / "tensors").glob("*.npz")) + sorted((root / "splits").rglob("*.npz"))
    return hashlib.sha256(b"".join(f.name.encode() + f.read_bytes() for f in files)).hexdigest()


@pytest.fixture(scope="module")
def heap_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("heaps")
    specs = write_tiny_objects(root / "objects")
    generate_dataset(specs, root / "one", TINY_HEAPS, workers=1, val_objects=["pill"])
    return specs, root


def test_heap_dataset_end_to_end(heap_run):
    specs, root = heap_run
    ds = open_dataset(root / "one")
    config = json.loads((root / "one" / "config.json").read_text())
    stats = config["heap_stats"]
    assert stats["heaps"] == 4 and stats["heaps_by_role"] == {"train": 3, "val": 1}
    assert ds.num_datapoints == stats["grasps"] > 0
    assert config["generation"]["config"]["scene"] == "heap"
    heaps = ds.load_field("pose_labels")
    objects = ds.load_field("obj_labels")
    tasks = plan_heap_tasks([s.name for s in specs], ["pill"], TINY_HEAPS)
    for task in tasks:  # every datapoint's object is a member of its heap
        assert set(objects[heaps == task.index]) <= set(task.members)
    # The object-wise validation split is exactly the validation object's datapoints, and
    # validation heaps hold no training object.
    _, val = ds.split("object_wise")
    assert set(objects[val]) == {2} and set(np.flatnonzero(objects == 2)) == set(val)
    assert all((2 in t.members) == (t.role == "val") for t in tasks)
    rwr = ds.load_field("robust_suction_wrench_resistance")
    seal = ds.load_field("seal").astype(bool)
    assert 0 < np.sum(seal & (rwr > 0.3)) < len(rwr)
    assert "heaps of 2-3 objects" in (root / "one" / "README.md").read_text()


def test_heap_dataset_same_bytes_for_one_and_two_workers(heap_run, tmp_path):
    specs, root = heap_run
    generate_dataset(specs, tmp_path / "two", TINY_HEAPS, workers=2, val_objects=["pill"])
    assert _digest(tmp_path / "two") == _digest(root / "one")


def test_heap_dataset_footprint_field_changes_no_other_field(heap_run, tmp_path):
    """``footprint_input`` on heaps: the field is read off the bin's object points and drawn
    from a stream of its own, so every other field equals the run without it."""
    from suctionkit.dataset.generate import FIELDS
    from suctionkit.planarity import FOOTPRINT_RMS_CAP_M

    specs, root = heap_run
    config = TINY_HEAPS.replace(footprint_input=True)
    generate_dataset(specs, tmp_path / "fp", config, workers=1, val_objects=["pill"])
    plain, fp = open_dataset(root / "one"), open_dataset(tmp_path / "fp")
    for field in FIELDS:
        np.testing.assert_array_equal(fp.load_field(field), plain.load_field(field), field)
    rms = fp.load_field("footprint_rms_m")
    assert len(rms) == plain.num_datapoints
    assert np.all(rms <= np.float32(FOOTPRINT_RMS_CAP_M)) and np.any(rms < 2.5e-3)


def test_heap_dataset_resumes_where_it_stopped(heap_run, tmp_path):
    specs, root = heap_run
    out = tmp_path / "run"
    generate_dataset(specs, out, TINY_HEAPS, val_objects=["pill"], keep_shards=True)
    # Forget two heaps (as if the run had been killed before they finished) and resume.
    lines = (out / MANIFEST_NAME).read_text().splitlines()
    (out / MANIFEST_NAME).write_text("\n".join(lines[:2]) + "\n")
    (out / "config.json").write_text(json.dumps({
        **json.loads((out / "config.json").read_text()), "complete": False}))  # fmt: skip
    summary = generate_dataset(specs, out, TINY_HEAPS, val_objects=["pill"], resume=True)
    assert (summary.tasks_run, summary.tasks_skipped_resume) == (2, 2)
    assert len(read_manifest(out / MANIFEST_NAME)) == 4
    assert _digest(out) == _digest(root / "one")
    # Other validation objects make other heaps: resume refuses them.
    from suctionkit.dataset.layout import DatasetError

    with pytest.raises(DatasetError, match="another configuration"):
        generate_dataset(specs, out, TINY_HEAPS, val_objects=["box"], resume=True)


def test_heap_configuration_errors_name_the_input():
    with pytest.raises(ConfigError, match="grasp_source='image'"):
        DatasetConfig(scene="heap")
    with pytest.raises(ConfigError, match="scene='bin'"):
        DatasetConfig(scene="bin", grasp_source="image")
    with pytest.raises(ConfigError, match="min_objects_per_heap=7"):
        DatasetConfig(scene="heap", grasp_source="image", min_objects_per_heap=7)
    with pytest.raises(ConfigError, match="target_mass_kg='heavy'"):
        DatasetConfig(target_mass_kg="heavy")
    with pytest.raises(ConfigError, match="inner_size_m"):
        DatasetConfig(scene="heap", grasp_source="image", bin={"inner_size_m": [0.0, 0.2]})
    # A single-object run's record is what it was before heaps (old runs still resume).
    assert "scene" not in DatasetConfig().to_dict()


def test_heap_preset_uses_training_and_validation_objects_only():
    from suctionkit.dataset.presets import TEST_RANDOM_URDFS, get_preset

    preset = get_preset("dexnet4-heap")
    assert preset.config.scene == "heap" and preset.config.grasp_source == "image"
    assert preset.config.target_mass_kg == "object"
    for source in preset.sources:
        if source.kind == "generated":
            assert source.seed != 0  # seed 0 is the bundled test set
            assert source.seed == (1 if source.role == "train" else 2)
        else:
            urdfs = set(range(source.start, source.stop))
            assert not urdfs & set(TEST_RANDOM_URDFS)
            assert urdfs <= set(range(0, 800) if source.role == "train" else range(800, 900))
    assert {s.kind for s in preset.sources} == {"generated", "random_urdfs"}
