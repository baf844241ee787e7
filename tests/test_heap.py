"""Heaps in a bin: settling, segmentation, planners and the judge among neighbours, the bin
protocol. Micro-scenes of boxes whose answers are known on paper."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pybullet")

from planners.base import Observation  # noqa: E402
from suctionkit.camera import CameraIntrinsics, create_look_at  # noqa: E402
from suctionkit.grasp import SuctionGrasps  # noqa: E402
from suctionkit.heap import (  # noqa: E402
    BinConfig,
    compute_bin_mask,
    compute_objects_in_bin,
    create_heap_scene,
    sample_heap,
)
from suctionkit.mesh import create_box  # noqa: E402
from suctionkit.render import render_depth  # noqa: E402


def _boxes(spec):
    """Boxes standing on the floor: ``spec`` is ``[(extents, (x, y))]``."""
    objects, poses = [], []
    for k, (extents, (x, y)) in enumerate(spec):
        objects.append(create_box(extents, mass_kg=0.1, name=f"box{k}"))
        T = np.eye(4)
        T[:3, 3] = (x, y, extents[2] / 2)
        poses.append(T)
    return objects, np.stack(poses)


def _top_view(scene, height_m=0.7, scale=0.5):
    intrinsics = CameraIntrinsics.primesense().resize(scale)
    T = create_look_at([0.0, 0.0, height_m], [0.0, 0.0, 0.0], up=(0, 1, 0))
    return render_depth(scene, intrinsics, T)


def _label_at(labels, depth, point_world):
    p_cam = np.linalg.inv(depth.T_world_camera) @ np.append(point_world, 1.0)
    u, v = np.rint(depth.intrinsics.project(p_cam[None, :3])[0]).astype(int)
    return labels[v, u]


# ----------------------------------------------------------------------------- settling
def test_heap_settles_inside_the_bin_and_is_deterministic_per_seed():
    config = BinConfig()
    boxes = [create_box((0.05, 0.04, 0.03), mass_kg=0.1, name=f"b{i}") for i in range(3)]
    heap = sample_heap(boxes, np.random.default_rng(3), config)
    again = sample_heap(boxes, np.random.default_rng(3), config)
    other = sample_heap(boxes, np.random.default_rng(4), config)
    np.testing.assert_array_equal(heap.poses, again.poses)
    assert not np.allclose(heap.poses, other.poses)
    assert compute_objects_in_bin(heap, config).all()
    hx, hy = config.inner_size_m[0] / 2, config.inner_size_m[1] / 2
    for k in range(len(heap)):
        v = heap.vertices_world(k)
        assert v[:, 2].min() > -2e-3  # resting on the floor or on each other, not through it
        assert np.abs(v[:, 0]).max() < hx + 2e-3 and np.abs(v[:, 1]).max() < hy + 2e-3
    assert heap.fixtures.shape == (4, 2, 3)


def test_walls_are_rendered_but_are_not_object_pixels():
    objects, poses = _boxes([((0.05, 0.05, 0.03), (0.0, 0.0))])
    depth = _top_view(create_heap_scene(objects, poses))
    wall_top = np.array([0.0, BinConfig().inner_size_m[1] / 2 + 0.005, BinConfig().wall_height_m])
    labels = depth.mask.astype(int)
    assert _label_at(labels, depth, wall_top) == 0
    assert _label_at(labels, depth, np.array([0.0, 0.0, 0.03])) == 1
    z_wall = depth.T_world_camera[2, 3] - BinConfig().wall_height_m
    p_cam = np.linalg.inv(depth.T_world_camera) @ np.append(wall_top, 1.0)
    u, v = np.rint(depth.intrinsics.project(p_cam[None, :3])[0]).astype(int)
    assert depth.depth_m[v, u] == pytest.approx(z_wall, abs=1e-4)
    bin_mask = compute_bin_mask(depth, BinConfig())
    assert not bin_mask[v, u] and bin_mask[depth.mask].all()


# ----------------------------------------------------------------------------- segmentation
@pytest.mark.parametrize(
    "spec",
    [
        [((0.05, 0.04, 0.04), (-0.03, 0.0)), ((0.05, 0.04, 0.04), (0.03, 0.0))],  # 1 cm apart
        [((0.05, 0.04, 0.03), (-0.025, 0.0)), ((0.05, 0.04, 0.05), (0.025, 0.0))],  # touching
    ],
    ids=["gap", "touching-different-heights"],
)
def test_segmentation_separates_two_boxes_side_by_side(spec):
    from suctionkit.noise import DepthNoise, apply_depth_noise
    from suctionkit.segmentation import segment_objects

    objects, poses = _boxes(spec)
    clean = _top_view(create_heap_scene(objects, poses))
    depth = apply_depth_noise(
        clean, np.random.default_rng(0), DepthNoise(gamma_enabled=False, gp_sigma_m=0.002)
    )
    labels = segment_objects(depth, depth.mask, compute_bin_mask(depth, BinConfig()))
    assert labels.max() == 2
    tops = [np.array([x, y, e[2]]) for e, (x, y) in spec]
    a, b = (_label_at(labels, depth, t) for t in tops)
    assert {a, b} == {1, 2}
    # Each segment is about its box's top face: 5 x 4 cm at 0.66-0.67 m, 262.5 px focal.
    for (e, _), label, top in zip(spec, (a, b), tops):
        expected = e[0] * e[1] * (262.5 / (0.7 - top[2])) ** 2
        assert (labels == label).sum() == pytest.approx(expected, rel=0.2)


def test_centroid_planner_on_a_two_box_heap_uses_the_centroid_of_the_box_under_its_grasp():
    import planners
    from planners.pointcloud import compute_object_cloud

    spec = [((0.06, 0.04, 0.03), (-0.05, 0.0)), ((0.04, 0.04, 0.05), (0.05, 0.02))]
    objects, poses = _boxes(spec)
    depth = _top_view(create_heap_scene(objects, poses))
    obs = Observation(depth, bin_mask=compute_bin_mask(depth, BinConfig()))
    plan = planners.create("centroid").plan(obs, rng=0)
    p = plan.grasp.points[0]
    k = int(np.argmin([abs(p[0] - x) for _, (x, _) in spec]))
    (e, (x, y)) = spec[k]
    # The visible centroid of a box seen from above is its top face's centre.
    assert np.linalg.norm(p - [x, y, e[2]]) < 4e-3
    cloud = compute_object_cloud(obs)
    camera_points = obs.to_frame(plan.candidates, "camera").points
    centroids = (
        np.linalg.inv(depth.T_world_camera)
        @ np.array([[x0, y0, ex[2], 1.0] for ex, (x0, y0) in spec]).T
    )
    got = cloud.compute_centroids_at(camera_points)
    for i, q in enumerate(plan.candidates.points):  # each candidate: its own box
        j = int(np.argmin([abs(q[0] - x0) for _, (x0, _) in spec]))
        assert np.linalg.norm(got[i] - centroids[:3, j]) < 5e-3  # sides seen add a little
    # Each box's visible radius: the RMS radius of its w x l top face, sqrt((w^2 + l^2) / 12).
    radii = cloud.compute_radii_at(camera_points)
    for i, q in enumerate(plan.candidates.points):
        (ex, _) = spec[int(np.argmin([abs(q[0] - x0) for _, (x0, _) in spec]))]
        assert radii[i] == pytest.approx(np.hypot(ex[0], ex[1]) / np.sqrt(12), rel=0.15)
    # The dataset's fields for a heap are the planner's inputs, from the same segmentation.
    from suctionkit.dataset.heap import compute_segment_stats_at

    pixels = depth.intrinsics.project(camera_points)
    c, r = compute_segment_stats_at(depth, depth.mask, obs.bin_mask, pixels)
    assert np.allclose(c, got, atol=1e-9) and np.allclose(r, radii, atol=1e-9)
    # Without the heap flag the planner would aim at the centroid of both boxes together.
    single = planners.create("centroid").plan(Observation(depth), rng=0)
    assert single.quality < plan.quality


# ----------------------------------------------------------------------------- the judge
def _down(point, approach=(0.0, 0.0, -1.0)):
    a = np.asarray(approach, float)
    return SuctionGrasps(np.asarray([point], float), (a / np.linalg.norm(a))[None], "world")


def test_a_shaft_that_would_hit_a_tall_neighbour_is_a_collision():
    from evaluation.sim.heap import simulate_heap_pick

    spec = [((0.05, 0.05, 0.03), (-0.03, 0.0)), ((0.04, 0.05, 0.15), (0.03, 0.0))]
    objects, poses = _boxes(spec)
    # Tilted 20 degrees: the tool comes down from above the tall box, its shaft through it.
    tilt = np.radians(20.0)
    approach = (-np.sin(tilt), 0.0, -np.cos(tilt))
    grasp = _down((-0.03, 0.0, 0.03), approach)
    pick = simulate_heap_pick(objects, poses, grasp)
    assert pick.outcome.reason == "collision"
    assert pick.outcome.seal_details["shaft_penetration_m"] > 0.005
    assert pick.in_bin.all()
    np.testing.assert_allclose(pick.poses_after[:, :3, 3], poses[:, :3, 3], atol=2e-3)
    # The same grasp with the tall box out of the way is no collision.
    alone = simulate_heap_pick(objects[:1], poses[:1], grasp)
    assert alone.outcome.reason != "collision"


def test_a_clean_pick_removes_only_the_picked_object():
    from evaluation.sim.heap import simulate_heap_pick

    spec = [((0.05, 0.05, 0.03), (-0.06, 0.0)), ((0.05, 0.05, 0.05), (0.06, 0.0))]
    objects, poses = _boxes(spec)
    pick = simulate_heap_pick(objects, poses, _down((-0.06, 0.0, 0.03)))
    assert pick.outcome.success, pick.outcome.reason
    assert pick.touched == 0 and pick.outcome.seal_details["touched_object"] == 0
    assert pick.in_bin.tolist() == [False, True]
    np.testing.assert_allclose(pick.poses_after[1], poses[1], atol=2e-3)


def test_a_lip_across_two_objects_does_not_seal():
    from evaluation.sim.heap import simulate_heap_pick

    # Two equal boxes 2 mm apart: a cup centred over the gap straddles both.
    spec = [((0.05, 0.05, 0.04), (-0.026, 0.0)), ((0.05, 0.05, 0.04), (0.026, 0.0))]
    objects, poses = _boxes(spec)
    pick = simulate_heap_pick(objects, poses, _down((0.0, 0.0, 0.04)))
    assert pick.outcome.reason == "no_seal"
    assert pick.in_bin.all()


# ----------------------------------------------------------------------------- the protocol
@pytest.fixture(scope="module")
def box_folder(tmp_path_factory):
    import trimesh

    folder = tmp_path_factory.mktemp("boxes") / "basic"
    folder.mkdir()
    for name, extents in (("small", (0.04, 0.03, 0.03)), ("flat", (0.06, 0.05, 0.02)),
                          ("cube", (0.04, 0.04, 0.04))):  # fmt: skip
        trimesh.creation.box(extents=extents).export(folder / f"{name}.stl")
    return str(folder.parent)


BIN_FIELDS = (
    "bin", "pick", "objects_before", "objects_remaining", "picked_object", "picked_object_set",
    "picked_class", "removed_objects", "consecutive_failures", "bin_done", "stop_reason",
    "bin_objects", "heap_after", "success", "reason", "outcome", "planning_time_s", "grasp",
)  # fmt: skip


def test_bin_protocol_on_a_tiny_bin_records_picks_and_metrics(box_folder, tmp_path):
    from evaluation.config import EvaluationConfig
    from evaluation.report import write_report
    from evaluation.runner import run_evaluation

    config = EvaluationConfig(
        protocols=("bin",), object_sets=(box_folder,), planners=("planarity_centroid",),
        bins=1, objects_per_bin=3, max_consecutive_failures=2,
    )  # fmt: skip
    records = run_evaluation(config, tmp_path)
    assert records and all(r["protocol"] == "bin" for r in records)
    for r in records:
        missing = [f for f in BIN_FIELDS if f not in r]
        assert not missing, missing
    assert [r["pick"] for r in records] == list(range(len(records)))
    assert records[0]["objects_before"] == 3
    for a, b in zip(records, records[1:]):
        assert b["objects_before"] == a["objects_remaining"]
    last = records[-1]
    assert last["bin_done"] and last["stop_reason"] in ("cleared", "failures", "budget")
    assert len(records) <= config.pick_budget
    for r in records:
        if r["success"]:
            assert r["picked_object"] in r["removed_objects"]
    results = write_report(records, tmp_path, config.to_dict())
    overall = results["protocols"]["bin"]["overall"]["planarity_centroid"]
    successes = sum(r["success"] for r in records)
    assert overall["success_rate"]["rate"] == pytest.approx(successes / len(records))
    assert overall["cleared_fraction"] == pytest.approx(successes / 3)
    time_s = sum(r["planning_time_s"] or 0.0 for r in records) + config.cycle_time_s * sum(
        r["reason"] not in ("no_grasp", "planner_error", "setup_error") for r in records
    )
    assert overall["picks_per_hour"] == pytest.approx(3600 * successes / time_s)
    assert (tmp_path / "bin_picks_over_time.png").exists()
    assert "Bin picking" in (tmp_path / "report.md").read_text()
    saved = json.loads((tmp_path / "results.json").read_text())
    assert set(saved["protocols"]["bin"]["overall"]["planarity_centroid"]) >= {
        "success_rate", "cleared_fraction", "picks_per_hour",
    }  # fmt: skip


def test_bin_protocol_resumes_a_bin_where_it_stopped(box_folder, tmp_path):
    from evaluation.config import EvaluationConfig
    from evaluation.runner import run_evaluation

    config = EvaluationConfig(
        protocols=("bin",), object_sets=(box_folder,), planners=("centroid",),
        bins=1, objects_per_bin=3,
    )  # fmt: skip
    full = run_evaluation(config, tmp_path / "full")
    if len(full) < 2:
        pytest.skip("the bin finished in one pick")
    part = tmp_path / "part"
    run_evaluation(config, part)
    lines = (part / "trials.jsonl").read_text().splitlines(keepends=True)
    (part / "trials.jsonl").write_text(lines[0])
    resumed = run_evaluation(config, part, resume=True)

    def strip(rs):
        return [{k: v for k, v in r.items() if k != "planning_time_s"} for r in rs]

    assert strip(sorted(resumed, key=lambda r: r["pick"])) == strip(full)


# ----------------------------------------------------------------------------- check_planner
def _planner_names():
    import planners

    return list(planners.available())


@pytest.mark.parametrize("name", _planner_names())
def test_every_planner_passes_the_heap_case(name):
    """Image planners plan on the heap's image; known-model planners get every box's model."""
    import planners
    from planners.testing import check_heap

    plan = check_heap(planners.create(name))
    assert len(plan.grasp) == 1


def test_bin_metrics_of_hand_made_picks():
    from evaluation.metrics import compute_bin_metrics

    def pick(b, k, success, reason, t):
        return {"bin": b, "pick": k, "success": success, "reason": reason,
                "planning_time_s": t, "bin_objects": [["s", "a", "c"], ["s", "b", "c"]],
                "stop_reason": None}  # fmt: skip

    records = [
        pick(0, 0, True, "success", 1.0),
        pick(0, 1, False, "no_grasp", 2.0),  # planning only, no robot cycle
        pick(0, 2, True, "success", 1.0),
        pick(1, 0, False, "no_seal", 0.5),
    ]
    records[2]["stop_reason"], records[3]["stop_reason"] = "cleared", "failures"
    m = compute_bin_metrics(records, cycle_time_s=10.0)
    assert (m["bins"], m["objects"], m["picks"], m["successes"]) == (2, 4, 4, 2)
    assert m["cleared_fraction"] == 0.5 and m["bins_cleared"] == 1
    assert m["time_s"] == pytest.approx(4.5 + 3 * 10.0)
    assert m["picks_per_hour"] == pytest.approx(3600 * 2 / 34.5)
    assert m["stop_reasons"] == {"cleared": 1, "failures": 1}
    assert m["picks_over_time"]["successes"] == [1, 1, 2, 2]
    assert m["picks_over_time"]["time_s"] == pytest.approx([11.0, 13.0, 24.0, 34.5])


def test_bin_protocol_does_not_depend_on_the_worker_count(box_folder, tmp_path):
    from evaluation.config import EvaluationConfig
    from evaluation.runner import run_evaluation

    config = EvaluationConfig(
        protocols=("bin",), object_sets=(box_folder,), planners=("centroid", "planarity"),
        bins=2, objects_per_bin=2, picks_per_object=1.0,
    )  # fmt: skip

    def strip(rs):
        rows = [{k: v for k, v in r.items() if k != "planning_time_s"} for r in rs]
        return sorted(rows, key=lambda r: (r["object"], r["planner"], r["pick"]))

    one = run_evaluation(config, tmp_path / "one", workers=1)
    two = run_evaluation(config, tmp_path / "two", workers=2)
    assert strip(one) == strip(two)


# ----------------------------------------------------------------------------- the inspector
@pytest.fixture(scope="module")
def bin_run(box_folder, tmp_path_factory):
    """A tiny bin run: one bin of the three boxes, cleared by two planners."""
    from evaluation.config import EvaluationConfig
    from evaluation.runner import run_evaluation

    config = EvaluationConfig(
        protocols=("bin",), object_sets=(box_folder,), planners=("planarity_centroid", "centroid"),
        bins=1, objects_per_bin=3, max_consecutive_failures=2,
    )  # fmt: skip
    folder = tmp_path_factory.mktemp("bin_run")
    records = run_evaluation(config, folder)
    return folder, config, records


def test_a_bin_run_rebuilds_the_heap_and_the_image_of_every_pick(bin_run):
    """Each pick's heap is the previous pick's heap_after (the bin's settled heap for the
    first), seen by the pick's recorded camera, and re-planning it with the pick's randomness
    gives the executed grasp back."""
    from suctionkit.inspector.app import compute_candidates
    from suctionkit.inspector.heaps import load_bin_run, sample_fresh_heap

    folder, config, records = bin_run
    run = load_bin_run(folder)
    assert run.planners == ["planarity_centroid", "centroid"] and run.bins("centroid") == [0]
    for planner in run.planners:
        picks = run.picks_of(planner, 0)
        mine = [r for r in records if r["planner"] == planner]
        assert [p.pick for p in picks] == [r["pick"] for r in mine] == list(range(len(mine)))
        assert len(picks) >= 2  # a first pick and at least one rebuilt from a heap_after
        for k, pick in enumerate(picks):
            view = run.create_view(pick)
            record = pick.record
            assert len(view.objects) == record["objects_before"]
            if k > 0:
                after = picks[k - 1].record["heap_after"]
                assert list(view.present) == after["present"]
                np.testing.assert_array_equal(view.T_world_objects, after["poses"])
            np.testing.assert_array_equal(view.T_world_camera, record["T_world_camera"])
            # The object the cup touched is in the rebuilt heap, in its recorded pose.
            touched = [
                i for i, n in enumerate(view.object_names)
                if n == record["picked_object"]
                and np.array_equal(view.T_world_objects[i], record["T_world_object"])
            ]  # fmt: skip
            assert len(touched) == 1, (planner, k)
            assert 1 <= view.segments.max() <= len(view.objects) + 2
            assert set(np.unique(view.cloud_segments)) <= set(np.unique(view.segments))
            params = config.planner_params.get(planner, {})
            c = compute_candidates(view, planner, run.plan_rng(pick), params)
            assert c.error == "" and c.chosen >= 0
            np.testing.assert_allclose(
                c.grasps.points[c.chosen], record["grasp"]["point"], rtol=0, atol=1e-12
            )
    # A fresh heap of the run's config is the run's bin 0 before its first pick.
    first = run.create_view(run.picks_of("centroid", 0)[0])
    fresh = sample_fresh_heap(run.config)
    assert fresh.object_names == first.object_names
    np.testing.assert_array_equal(fresh.T_world_objects, first.T_world_objects)
    np.testing.assert_array_equal(fresh.depth.depth_m, first.depth.depth_m)


def test_bin_run_folders_without_bin_records_or_a_previous_pick_are_named(bin_run, tmp_path):
    from suctionkit.errors import ConfigError
    from suctionkit.inspector.heaps import load_bin_run

    folder, _, records = bin_run
    with pytest.raises(ConfigError, match=rf"{tmp_path}.*no trials.jsonl"):
        load_bin_run(tmp_path)
    novel = {**records[0], "protocol": "novel", "object": "box_cube"}
    (tmp_path / "trials.jsonl").write_text(json.dumps(novel) + "\n")
    with pytest.raises(ConfigError, match=rf"{tmp_path}.*no bin-protocol records.*'novel'"):
        load_bin_run(tmp_path)
    lines = (folder / "trials.jsonl").read_text().splitlines(keepends=True)
    (tmp_path / "trials.jsonl").write_text("".join(lines))
    with pytest.raises(ConfigError, match="no config.json"):
        load_bin_run(tmp_path)
    (tmp_path / "config.json").write_text((folder / "config.json").read_text())
    (tmp_path / "trials.jsonl").write_text("".join(lines[1:]))  # pick 0 of the first planner lost
    run = load_bin_run(tmp_path)
    pick = run.picks_of(records[0]["planner"], 0)[0]
    assert pick.pick == 1
    with pytest.raises(ConfigError, match="no record of bin-000 pick 0 by planarity_centroid"):
        run.create_view(pick)


def test_bin_inspector_steps_through_a_runs_picks_and_planners(bin_run):
    from suctionkit.errors import ConfigError
    from suctionkit.inspector.heap_app import PICKED_RGB, BinInspector
    from suctionkit.inspector.heaps import load_bin_run

    folder, _, records = bin_run
    run = load_bin_run(folder)
    with pytest.raises(ConfigError, match="has no picks by it; its planners are"):
        BinInspector(run=run, planner="fc_gqcnn", port=0)
    inspector = BinInspector(run=run, port=0)
    try:
        mine = [r for r in records if r["planner"] == "planarity_centroid"]
        assert inspector.pick.pick == 0 and inspector.view.pick == 0
        assert f"1 of {len(mine)} picks" in inspector.gui_pick_text.content
        inspector.gui_next.value = True  # as a click in the browser does
        assert inspector.pick.pick == 1 and len(inspector.view.objects) == mine[1]["objects_before"]
        assert "`bin-000` pick 1" in inspector.gui_pick_text.content
        label = inspector.server.scene.get_handle_by_name("/chosen_label")
        outcome = "success" if mine[1]["success"] else "failure"
        assert label.text == f"executed: {outcome} ({mine[1]['reason']})"
        # One mesh per object in the bin, the touched one highlighted.
        meshes = [
            inspector.server.scene.get_handle_by_name(f"/heap/object_{i}")
            for i in range(len(inspector.view.objects))
        ]
        assert all(m is not None for m in meshes)
        assert sum(tuple(m.color) == PICKED_RGB for m in meshes) == 1
        assert inspector.server.scene.get_handle_by_name(f"/heap/object_{len(meshes)}") is None
        inspector.gui_pick.value = len(mine) - 1
        assert inspector.gui_next.disabled and "the bin ends here" in (
            inspector.gui_pick_text.content
        )
        inspector.gui_planner.value = "centroid"  # another planner: its bin from the start
        assert inspector.pick.planner == "centroid" and inspector.pick.pick == 0
        assert "`centroid`" in inspector.gui_plan_text.content
    finally:
        inspector.close()
