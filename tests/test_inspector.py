"""The inspector's pure drawing functions, on micro-scenes whose answers are known on paper."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from suctionkit.errors import GraspError
from suctionkit.inspector import drawing


@dataclass(frozen=True)
class FakeSeal:
    """The fields of a ``SealResult`` the drawing functions read."""

    valid: np.ndarray
    sealed: np.ndarray
    max_stretch: np.ndarray
    reason_names: list
    perimeter: np.ndarray
    rim: np.ndarray
    apex: np.ndarray
    perimeter_stretch: np.ndarray
    flexion_stretch: np.ndarray
    cone_stretch: np.ndarray


def flat_cup(n=8, k=3, r=0.0075, h=0.015, z=0.0):
    """An undeformed cup seated on the plane at height z: a regular n-gon, rim on the chords."""
    phi = 2 * np.pi * np.arange(n) / n
    vertices = np.stack([r * np.cos(phi), r * np.sin(phi), np.full(n, z)], axis=1)
    t = np.arange(k + 1) / (k + 1)
    nxt = np.roll(vertices, -1, axis=0)
    rim = (vertices[:, None] * (1 - t)[None, :, None] + nxt[:, None] * t[None, :, None]).reshape(
        -1, 3
    )
    apex = np.array([0.0, 0.0, z + h])
    return vertices[None], rim[None], apex[None]


def fake_seal(perimeter, rim, apex, stretch=0.0, sealed=True, reason="sealed"):
    n = perimeter.shape[1]
    s = np.full((1, n), stretch)
    return FakeSeal(
        valid=np.array([True]),
        sealed=np.array([sealed]),
        max_stretch=np.array([abs(stretch)]),
        reason_names=[reason],
        perimeter=perimeter,
        rim=rim,
        apex=apex,
        perimeter_stretch=s.copy(),
        flexion_stretch=s.copy(),
        cone_stretch=s.copy(),
    )


def test_quality_colors_run_from_red_through_amber_to_green():
    c = drawing.compute_quality_colors([0.0, 0.5, 1.0, -3.0, 7.0, np.nan]).astype(int)
    assert c.shape == (6, 3)
    assert c[0, 0] > 200 and c[0, 1] < 50  # red
    assert c[2, 1] > 150 and c[2, 0] < 50  # green
    assert c[1, 0] > 200 and c[1, 1] > 150  # amber: red and green both high
    np.testing.assert_array_equal(c[3], c[0])  # clipped below
    np.testing.assert_array_equal(c[4], c[2])  # clipped above
    np.testing.assert_array_equal(c[5], drawing.UNKNOWN_RGB)
    # Green rises over the lower half, red falls over the upper half.
    low = drawing.compute_quality_colors(np.linspace(0.0, 0.5, 11)).astype(int)
    high = drawing.compute_quality_colors(np.linspace(0.5, 1.0, 11)).astype(int)
    assert np.all(np.diff(low[:, 1]) > 0) and np.all(np.diff(high[:, 0]) < 0)


def test_stretch_colors_are_green_within_the_limit_and_red_beyond_for_either_sign():
    c = drawing.compute_stretch_colors([0.0, 0.099, -0.099, 0.101, -0.3, np.nan], 0.1)
    c = c.astype(int)
    assert np.all(c[:3, 1] > c[:3, 0])  # green dominates within the limit
    np.testing.assert_array_equal(c[1], c[2])  # only the magnitude counts
    np.testing.assert_array_equal(c[3], drawing.SPRING_OVER_RGB)
    np.testing.assert_array_equal(c[4], drawing.SPRING_OVER_RGB)
    np.testing.assert_array_equal(c[5], drawing.UNKNOWN_RGB)
    assert drawing.compute_stretch_colors(np.zeros((2, 5)), 0.1).shape == (2, 5, 3)
    with pytest.raises(GraspError, match="limit"):
        drawing.compute_stretch_colors([0.0], 0.0)


def test_grasp_arrows_end_at_the_contact_and_start_outside_along_minus_approach():
    p = np.array([[0.0, 0.0, 0.05], [0.1, 0.0, 0.0]])
    v = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    arrows = drawing.compute_grasp_arrows(p, v, 0.04)
    assert arrows.shape == (2, 2, 3)
    np.testing.assert_allclose(arrows[:, 1], p)
    np.testing.assert_allclose(arrows[0, 0], [0.0, 0.0, 0.09])
    np.testing.assert_allclose(arrows[1, 0], [0.06, 0.0, 0.0])
    assert drawing.compute_grasp_arrows(np.zeros((0, 3)), np.zeros((0, 3)), 0.04).shape == (
        0,
        2,
        3,
    )
    with pytest.raises(GraspError, match="same shape"):
        drawing.compute_grasp_arrows(p, v[:1], 0.04)


def test_springs_of_an_undeformed_flat_cup_have_their_rest_lengths():
    from suctionkit.cup import SuctionCup

    cup = SuctionCup()
    n, k = cup.num_vertices, cup.num_spring_samples
    perimeter, rim, apex = flat_cup(n, k, cup.radius_m, cup.height_m)
    springs = drawing.compute_seal_springs(fake_seal(perimeter, rim, apex))
    m = n * (k + 1) + 2 * n
    assert springs.points.shape == (1, m, 2, 3) and springs.stretch.shape == (1, m)
    assert springs.kind.shape == (m,) and springs.spring.shape == (m,)
    lengths = np.linalg.norm(springs.points[0, :, 1] - springs.points[0, :, 0], axis=1)
    perim = springs.kind == 0
    # Each perimeter spring is drawn in k + 1 pieces that add up to the chord.
    per_spring = np.bincount(springs.spring[perim], weights=lengths[perim], minlength=n)
    np.testing.assert_allclose(per_spring, cup.perimeter_rest_length_m, rtol=1e-12)
    np.testing.assert_allclose(lengths[springs.kind == 1], cup.flexion_rest_length_m, rtol=1e-12)
    np.testing.assert_allclose(lengths[springs.kind == 2], cup.cone_rest_length_m, rtol=1e-12)
    # The rim is closed: the last piece ends at v_0, and cone springs all end at the apex.
    np.testing.assert_allclose(springs.points[0, perim][-1, 1], perimeter[0, 0])
    np.testing.assert_allclose(springs.points[0, springs.kind == 2, 1], np.repeat(apex, n, 0))
    # Flexion spring i runs from v_i to v_{i+2}.
    flex = springs.points[0, springs.kind == 1]
    np.testing.assert_allclose(flex[:, 1], np.roll(perimeter[0], -2, axis=0))


def test_each_segment_carries_the_stretch_of_its_own_spring():
    perimeter, rim, apex = flat_cup(n=6, k=2)
    seal = fake_seal(perimeter, rim, apex)
    seal.perimeter_stretch[0, 4] = 0.2
    seal.flexion_stretch[0, 1] = -0.15
    seal.cone_stretch[0, 5] = 0.05
    springs = drawing.compute_seal_springs(seal, index=0)
    hot = springs.stretch[0] != 0
    assert hot.sum() == 3 + 1 + 1  # a perimeter spring is 3 pieces
    assert set(zip(springs.kind[hot].tolist(), springs.spring[hot].tolist())) == {
        (0, 4),
        (1, 1),
        (2, 5),
    }
    # The hot perimeter pieces start at v_4 and end at v_5.
    pieces = springs.points[0, hot & (springs.kind == 0)]
    np.testing.assert_allclose(pieces[0, 0], perimeter[0, 4])
    np.testing.assert_allclose(pieces[-1, 1], perimeter[0, 5])


def test_spring_segments_reject_mismatched_shapes():
    perimeter, rim, apex = flat_cup(n=8, k=3)
    s = np.zeros((1, 8))
    with pytest.raises(GraspError, match="rim"):
        drawing.compute_spring_segments(rim[:, :-1], perimeter, apex, s, s, s)
    with pytest.raises(GraspError, match="cone_stretch"):
        drawing.compute_spring_segments(rim, perimeter, apex, s, s, s[:, :7])
    with pytest.raises(GraspError, match="apex"):
        drawing.compute_spring_segments(rim, perimeter, apex[0], s, s, s)


def test_quality_order_is_best_first_with_nan_last_and_stable_ties():
    order = drawing.compute_quality_order([0.2, np.nan, 0.9, 0.2, 1.0])
    assert order.tolist() == [4, 2, 0, 3, 1]
    assert drawing.compute_quality_order([]).tolist() == []


def test_nearest_point_to_a_click_ray():
    points = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.0, 1.0]])
    # A ray straight down through x = 0.04 passes closest to the second point.
    assert drawing.compute_nearest_to_ray(points, [0.04, 0, 2], [0, 0, -3]) == 1
    # Points behind the origin count by their distance to the origin: the ray from (0, 0, 0.5)
    # going up hits point 2 and has point 0 behind it.
    assert drawing.compute_nearest_to_ray(points, [0.0, 0.0, 0.5], [0, 0, 1]) == 2
    assert drawing.compute_nearest_to_ray(np.zeros((0, 3)), [0, 0, 0], [0, 0, 1]) == -1
    assert drawing.compute_nearest_to_ray(points, [0, 0, 0], [0, 0, 0]) == -1


def test_colorized_depth_is_black_where_missing_and_brighter_when_farther():
    depth = np.array([[0.5, 0.6, 0.7], [0.0, np.nan, 0.55]], dtype=np.float32)
    image = drawing.colorize_depth(depth)
    assert image.shape == (2, 3, 3) and image.dtype == np.uint8
    np.testing.assert_array_equal(image[1, :2], 0)
    luminance = image.astype(float) @ [0.299, 0.587, 0.114]
    assert luminance[0, 0] < luminance[0, 1] < luminance[0, 2]
    assert np.all(drawing.colorize_depth(np.zeros((4, 4))) == 0)
    with pytest.raises(GraspError, match="depth_m"):
        drawing.colorize_depth(np.zeros(5))


def test_seal_report_names_the_verdict_reason_and_springs_over_the_limit():
    perimeter, rim, apex = flat_cup()
    good = drawing.format_seal_report(fake_seal(perimeter, rim, apex, 0.03), 0, 0.1)
    assert "**Seals**" in good and "`sealed`" in good
    assert "3.0 % vs limit 10.0 % (within)" in good
    bad_seal = fake_seal(perimeter, rim, apex, 0.0, sealed=False, reason="stretch")
    bad_seal.cone_stretch[0, :3] = 0.25
    bad_seal.max_stretch[0] = 0.25
    bad = drawing.format_seal_report(bad_seal, 0, 0.1)
    assert "**No seal**" in bad and "`stretch`" in bad
    assert "25.0 % vs limit 10.0 % (over)" in bad
    assert "| cone | 25.0 % | 3 of 8 |" in bad
    assert "| perimeter | 0.0 % | 0 of 8 |" in bad


def test_drawn_springs_reproduce_the_contact_models_stretches_on_a_curved_surface():
    """On a cylinder's side every spring family stretches; the drawn segments, measured,
    give back the stretches ``compute_seal`` reports (so each segment is its spring)."""
    from suctionkit.contact import compute_seal
    from suctionkit.cup import SuctionCup
    from suctionkit.grasp import SuctionGrasps
    from suctionkit.mesh import create_cylinder

    cup = SuctionCup()
    cylinder = create_cylinder(radius_m=0.008, height_m=0.1, sections=256)
    grasps = SuctionGrasps.from_arrays([[0.008, 0.0, 0.0]], [[-1.0, 0.0, 0.0]])
    seal = compute_seal(cylinder, grasps, cup=cup, rng=np.random.default_rng(3))
    springs = drawing.compute_seal_springs(seal, 0)
    lengths = np.linalg.norm(springs.points[0, :, 1] - springs.points[0, :, 0], axis=1)
    n = cup.num_vertices
    perim = springs.kind == 0
    per_spring = np.bincount(springs.spring[perim], weights=lengths[perim], minlength=n)
    measured = {
        "perimeter": per_spring / cup.perimeter_rest_length_m - 1,
        "flexion": lengths[springs.kind == 1] / cup.flexion_rest_length_m - 1,
        "cone": lengths[springs.kind == 2] / cup.cone_rest_length_m - 1,
    }
    for name, value in measured.items():
        reported = getattr(seal, f"{name}_stretch")[0]
        assert np.ptp(reported) > 1e-4, name  # the surface really stretches this family
        np.testing.assert_allclose(value, reported, atol=1e-9, err_msg=name)
    # The colours follow: red exactly on the segments of springs beyond the limit.
    over_limit = np.abs(springs.stretch[0]) > cup.max_stretch
    assert 0 < over_limit.sum() < len(over_limit)
    colors = drawing.compute_stretch_colors(springs.stretch[0], cup.max_stretch)
    np.testing.assert_array_equal(np.all(colors == drawing.SPRING_OVER_RGB, axis=1), over_limit)


# ------------------------------------------------------------------------ sources and CLI
def make_trial_record(obj, planner="planarity_centroid", seed=7, trial=3, success=True):
    """A record as the evaluation runner writes it, planned on the trial's own scene."""
    import planners
    from evaluation.backend import SimulationBackend
    from evaluation.records import make_record
    from evaluation.scenes import (
        STREAM_CAMERA,
        STREAM_NOISE,
        STREAM_PLAN,
        TrialScene,
        TrialUnit,
        compute_stable_hash,
        derive_rng,
    )

    name = obj.name
    T_world_object = obj.stable_poses[0]
    backend = SimulationBackend()
    depth, T_world_camera = backend.render(
        obj,
        T_world_object,
        derive_rng(seed, name, trial, STREAM_CAMERA),
        derive_rng(seed, name, trial, STREAM_NOISE),
    )
    p = planners.create(planner)
    plan = p.plan(
        backend.observation(depth, obj, T_world_object, p),
        derive_rng(seed, name, trial, STREAM_PLAN, compute_stable_hash(planner)),
    )
    unit = TrialUnit("novel", "basic", name, "basic", trial, ((planner, trial),))
    scene = TrialScene(unit, seed, obj, T_world_object, T_world_camera)
    outcome = {"success": success, "reason": "lifted" if success else "no_seal"}
    return make_record(scene, planner, trial, outcome, plan.grasp, plan.quality, 0.1), plan


def test_trial_records_parse_grasp_poses_and_missing_values():
    from suctionkit.inspector.sources import TrialRecord

    record = {
        "protocol": "novel",
        "object_set": "basic",
        "object": "box_cube",
        "class": "basic",
        "planner": "centroid",
        "trial": 4,
        "seed": 2,
        "T_world_object": np.eye(4).tolist(),
        "T_world_camera": None,
        "grasp": {"point": [0.0, 0.0, 0.05], "approach": [0.0, 0.0, -2.0]},
        "quality": 0.75,
        "success": False,
        "reason": "dropped",
        "error": None,
    }
    t = TrialRecord.from_dict(record, index=9)
    assert (t.index, t.trial, t.seed, t.object_name, t.planner) == (9, 4, 2, "box_cube", "centroid")
    assert t.T_world_camera is None and t.T_world_object.shape == (4, 4)
    np.testing.assert_allclose(t.grasp.approaches, [[0.0, 0.0, -1.0]])
    assert t.grasp.frame == "world" and t.grasp.qualities.tolist() == [0.75]
    assert "FAIL" in t.label and "`dropped`" in t.summary_markdown()
    empty = TrialRecord.from_dict({**record, "grasp": None, "quality": None}, index=0)
    assert len(empty.grasp) == 0 and np.isnan(empty.quality)


def test_cli_resolves_run_folders_trial_numbers_and_object_names(tmp_path):
    from suctionkit.cli.inspect import _split_run, _start_index
    from suctionkit.errors import ConfigError
    from suctionkit.inspector.sources import TrialRecord

    (tmp_path / "trials.jsonl").write_text("")
    assert _split_run(str(tmp_path), None) == (str(tmp_path), None)
    assert _split_run(f"{tmp_path}#5", None) == (str(tmp_path), "5")
    assert _split_run(str(tmp_path / "trials.jsonl"), None) == (str(tmp_path), None)
    assert _split_run("basic/box_cube", None) == (None, None)
    assert _split_run("mug", "some/run") == ("some/run", "mug")
    base = {"object": "mug", "object_set": "typical", "grasp": None}
    trials = [TrialRecord.from_dict({**base, "object": n}, i) for i, n in enumerate("aab")]
    assert _start_index(trials, None) == 0
    assert _start_index(trials, "2") == 2
    assert _start_index(trials, "b") == 2
    assert _start_index(trials, "typical/a") == 0
    with pytest.raises(ConfigError, match="out of range"):
        _start_index(trials, "3")
    with pytest.raises(ConfigError, match=r"\['a', 'b'\]"):
        _start_index(trials, "c")


def test_cli_reports_a_bad_source_and_exits_2(capsys, tmp_path):
    import argparse

    from suctionkit.cli import inspect as cli

    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    assert cli.run(parser.parse_args(["no_such_object_xyz", "--port", "0"])) == 2
    assert "no_such_object_xyz" in capsys.readouterr().err
    assert cli.run(parser.parse_args(["missing.stl", "--port", "0"])) == 2
    assert "no such mesh file" in capsys.readouterr().err
    assert cli.run(parser.parse_args(["--run", str(tmp_path), "--port", "0"])) == 2
    assert "no trials.jsonl" in capsys.readouterr().err
    (tmp_path / "trials.jsonl").write_text("")
    assert cli.run(parser.parse_args(["--run", str(tmp_path), "--port", "0"])) == 2
    assert "holds no trials" in capsys.readouterr().err
    broken = tmp_path / "broken.obj"
    broken.write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    assert cli.run(parser.parse_args([str(broken), "--port", "0"])) == 2
    assert "broken.obj" in capsys.readouterr().err


def test_segment_colors_are_grey_for_the_background_and_one_colour_per_label():
    labels = np.array([[0, 1, 2], [2, 11, 0]], dtype=np.int32)
    c = drawing.compute_segment_colors(labels)
    assert c.shape == (2, 3, 3) and c.dtype == np.uint8
    np.testing.assert_array_equal(c[0, 0], drawing.BACKGROUND_RGB)
    np.testing.assert_array_equal(c[1, 2], drawing.BACKGROUND_RGB)
    np.testing.assert_array_equal(c[0, 2], c[1, 0])  # same label, same colour
    assert not np.array_equal(c[0, 1], c[0, 2])  # neighbouring labels differ
    np.testing.assert_array_equal(c[1, 1], c[0, 1])  # tab10 repeats after ten labels
    assert not any(np.array_equal(c[0, k], drawing.BACKGROUND_RGB) for k in (1, 2))
    with pytest.raises(GraspError, match="integers >= 0"):
        drawing.compute_segment_colors(np.array([0.5]))
    with pytest.raises(GraspError, match="integers >= 0"):
        drawing.compute_segment_colors(np.array([-1]))


def test_cli_bin_options_name_the_bad_input_and_exit_2(capsys, tmp_path):
    import argparse
    import json

    from suctionkit.cli import inspect as cli

    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)

    def run(*argv):
        code = cli.run(parser.parse_args([*argv, "--port", "0"]))
        return code, capsys.readouterr().err

    code, err = run("basic/box_cube", "--objects-per-bin", "3")
    assert code == 2 and "--objects-per-bin" in err and "needs --bin" in err
    code, err = run("--bin", "basic/box_cube")
    assert code == 2 and "'basic/box_cube' is not a run folder" in err
    code, err = run("--bin", "--results", str(tmp_path))
    assert code == 2 and str(tmp_path) in err and "no trials.jsonl" in err
    novel = {"protocol": "novel", "object": "box_cube", "planner": "centroid", "trial": 0}
    (tmp_path / "trials.jsonl").write_text(json.dumps(novel) + "\n")
    code, err = run("--bin", "--results", str(tmp_path))
    assert code == 2 and str(tmp_path) in err and "no bin-protocol records" in err
    code, err = run("--bin", str(tmp_path), "--object-sets", "basic")
    assert code == 2 and "--object-sets choose a fresh heap's objects" in err
    code, err = run("--bin", "--planner", "no_such_planner")
    assert code == 2 and "unknown planner 'no_such_planner'" in err
    with pytest.raises(SystemExit):
        parser.parse_args(["--bin", "--objects-per-bin", "0"])
    assert "expected an integer >= 1" in capsys.readouterr().err


def test_a_run_trial_reopens_with_its_own_image_candidates_and_grasp(tmp_path, monkeypatch):
    """From runner-written records, the inspector rebuilds a trial's camera and noise from its
    seed, re-runs the trial's planner with the trial's randomness, and finds the executed grasp
    among the candidates (it would be prepended if the candidates differed)."""
    import json
    from types import SimpleNamespace

    from suctionkit.inspector.app import Inspector
    from suctionkit.inspector.sources import load_run
    from suctionkit.mesh import create_box

    box = create_box((0.07, 0.05, 0.03), mass_kg=0.2, name="box_cube")
    records, plans = zip(*(make_trial_record(box, trial=t, success=t == 3) for t in (3, 4)))
    (tmp_path / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    (tmp_path / "config.json").write_text(json.dumps({"seed": 7}))
    config, trials = load_run(tmp_path)
    assert config == {"seed": 7} and [t.trial for t in trials] == [3, 4]

    inspector = Inspector(
        trials=trials, first_trial=1, load_object=lambda set_name, name: box, port=0, seed=123
    )
    try:
        for position in (1, 0):  # opened at the second trial, then stepped back to the first
            if position == 0:
                inspector.gui_trial.value = trials[0].label
            record, plan = records[position], plans[position]
            np.testing.assert_allclose(inspector.scene.T_world_camera, record["T_world_camera"])
            c = inspector.candidates
            assert len(c) == len(plan.candidates)  # the recorded grasp was found, not added
            np.testing.assert_allclose(c.grasps.points[c.chosen], record["grasp"]["point"])
            assert inspector.selected == c.chosen  # the executed grasp is inspected first
            assert f"trial {record['trial']}" in inspector.gui_trial_text.content
        assert "`lifted`" in inspector.gui_trial_text.content
        label = inspector.server.scene.get_handle_by_name("/chosen_label")
        assert label.text == "executed: success (lifted)"

        # The "arrows shown" slider draws the best k candidates, coloured by quality.
        inspector.gui_shown.value = 5
        arrows = inspector.server.scene.get_handle_by_name("/candidates")
        best5 = c.order[:5]
        np.testing.assert_allclose(arrows.points[:, 1], c.grasps.points[best5], atol=1e-6)
        np.testing.assert_array_equal(
            arrows.colors, drawing.compute_quality_colors(c.grasps.qualities[best5])
        )
        assert "best 5 of" in inspector.gui_plan_text.content

        # A click on the object selects the candidate nearest the click ray.
        target = int(c.order[5])
        point = c.grasps.points[target]
        inspector._on_click(
            SimpleNamespace(ray_origin=point + [0, 0, 0.3], ray_direction=[0, 0, -1])
        )
        assert inspector.selected == target and inspector.rank == 5
        assert "rank 6 of" in inspector.gui_seal_text.content

        # "resample candidates" re-plans the same image with fresh randomness.
        before = c.grasps.points.copy()
        inspector.gui_resample.value = True  # as a click in the browser does
        assert inspector.candidates is not c
        assert inspector.server.scene.get_handle_by_name("/chosen_label") is None
        assert not np.array_equal(inspector.candidates.grasps.points[: len(before)], before)

        # Another planner on the same trial: fresh candidates, its own choice.
        inspector.gui_planner.value = "centroid"
        assert inspector.candidates.planner == "centroid"
        assert "`centroid`" in inspector.gui_plan_text.content

        # A planner that raises leaves the inspector up, saying why, with nothing selected.
        import planners

        def broken(name, **params):
            raise RuntimeError("weights missing")

        monkeypatch.setattr(planners, "create", broken)
        inspector.gui_resample.value = True
        assert len(inspector.candidates) == 0 and inspector.selected == -1
        assert inspector.seal is None
        assert "failed: `RuntimeError: weights missing`" in inspector.gui_plan_text.content
        assert inspector.gui_seal_text.content == "No candidates to inspect."
        assert inspector.server.scene.get_handle_by_name("/selected/springs") is None
    finally:
        inspector.close()


def test_cup_radius_slider_replans_with_that_cup(monkeypatch):
    """The slider's cup reaches the planner (same randomness, so only the cup changes), and
    the selected grasp's seal is seated with it."""
    import planners
    from suctionkit.inspector.app import Inspector
    from suctionkit.mesh import create_box

    given = []
    real = planners.create

    def spy(name, **params):
        given.append(params.get("cup"))
        return real(name, **params)

    monkeypatch.setattr(planners, "create", spy)
    box = create_box((0.07, 0.05, 0.03), mass_kg=0.2, name="box_cube")
    inspector = Inspector(box, planner="planarity_centroid", port=0, seed=5)
    try:
        first = inspector.candidates
        given.clear()
        inspector.gui_radius.value = 12.0
        assert inspector.cup.radius_m == pytest.approx(0.012)
        assert any(c is not None and c.radius_m == pytest.approx(0.012) for c in given)
        assert inspector.candidates is not first
        assert inspector.seal is not None
        seal = inspector.seal
        ring = np.linalg.norm(seal.perimeter[0] - seal.contact_points[0], axis=1)
        assert np.median(ring) == pytest.approx(0.012, rel=0.05)
        inspector.gui_radius.value = 7.5  # back to the first cup: the first plan again
        np.testing.assert_allclose(inspector.candidates.grasps.points, first.grasps.points)
        np.testing.assert_allclose(inspector.candidates.grasps.qualities, first.grasps.qualities)
    finally:
        inspector.close()
