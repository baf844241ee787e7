"""The trial runner with a fake planner and a fake, fast judge: reproducible, shared scenes,
exactly-once trials across interruptions, truncated lines and worker crashes, config checks."""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from evaluation.config import EvaluationConfig
from evaluation.protocols import compute_reachable, sample_stable_pose
from evaluation.records import (
    CONFIG_FILE,
    TRIALS_FILE,
    ResumeError,
    RunError,
    load_trial_records,
    record_key,
)
from evaluation.runner import run_evaluation
from evaluation.scenes import derive_rng
from suctionkit.errors import ConfigError
from suctionkit.geometry import invert_transform, make_transform
from suctionkit.grasp import SuctionGrasps

OBJECTS = {
    "basic": [("cube", "basic"), ("slab", "basic")],
    "typical": [("mug", "typical")],
}


class FakePlanner:
    """Quality is a function of the image only, so equal qualities mean equal images.
    A planner named ``model*`` claims to need the object model."""

    def __init__(self, name):
        self.name = name
        self.requires_model = name.startswith("model")

    def plan(self, obs, rng):
        if self.name == "boom":
            raise RuntimeError("planner exploded")
        q = float(abs(np.sin(obs.depth.sum() * 7.0)))
        if self.name == "picky" and q < 0.5:
            return SimpleNamespace(grasp=SuctionGrasps.empty("world"), quality=None)
        offset = rng.uniform(-0.01, 0.01) if self.name == "jitter" else 0.0
        point = obs.T_world_object[:3, 3] + [offset, 0.0, 0.05]
        grasp = SuctionGrasps.from_arrays([point], [[0, 0, -1]], frame="world")
        return SimpleNamespace(grasp=grasp, quality=q)

    def score(self, obs, grasps):
        # Prefers grasps near the top of the object: z of the contact point.
        return np.clip(grasps.points[:, 2] * 10.0, 0.0, 1.0)


class FakeBackend:
    """Same methods as SimulationBackend; optional faults after a number of judged trials."""

    def __init__(self, interrupt_after=None, exit_marker=None):
        self.interrupt_after = interrupt_after
        self.exit_marker = exit_marker
        self.executed = 0

    def list_objects(self, object_set):
        return OBJECTS[object_set]

    def load_object(self, object_set, name):
        poses = np.stack([np.eye(4), make_transform(translation=[0, 0, 0.02])])
        return SimpleNamespace(name=name, stable_poses=poses)

    def settle(self, obj, rng):
        return make_transform(translation=[*rng.uniform(-0.1, 0.1, 2), 0.0])

    def render(self, obj, T_world_object, camera_rng, noise_rng):
        T_world_camera = make_transform(translation=[0, 0, camera_rng.uniform(0.5, 0.7)])
        return noise_rng.normal(size=(4, 4)), T_world_camera

    def observation(self, depth, obj, T_world_object, planner):
        return SimpleNamespace(depth=depth, T_world_object=T_world_object)

    def create_planner(self, name, params):
        return FakePlanner(name)

    def execute(self, obj, T_world_object, grasp_world, rng):
        if self.exit_marker is not None and not Path(self.exit_marker).exists():
            Path(self.exit_marker).write_text("died once")
            os._exit(3)  # a worker killed mid-run
        self.executed += 1
        if self.interrupt_after is not None and self.executed > self.interrupt_after:
            raise KeyboardInterrupt
        z = float(grasp_world.points[0, 2])
        success = bool(rng.random() < 0.3 + 5.0 * z)
        return {"success": success, "reason": "success" if success else "dropped_lifting",
                "phase": "transport" if success else "lift", "z": np.float64(z)}  # fmt: skip

    def sample_mesh_grasps(self, obj, n, rng):
        approaches = rng.normal(size=(n, 3))
        points = rng.uniform(0.0, 0.05, size=(n, 3))
        return SuctionGrasps.from_arrays(points, approaches, frame="object")


def make_config(**kw):
    base = dict(object_sets=("basic", "typical"), planners=("steady", "jitter"), trials=3, seed=7)
    base.update(kw)
    return EvaluationConfig(**base)


def strip_times(records):
    return sorted(
        ({k: v for k, v in r.items() if k != "planning_time_s"} for r in records),
        key=record_key,
    )


def keys_in_file(out):
    return [record_key(r) for r in load_trial_records(Path(out) / TRIALS_FILE)]


def test_derive_rng_depends_on_every_part():
    draws = {
        args: derive_rng(*args).random()
        for args in [(0, "mug", 1, 2), (1, "mug", 1, 2), (0, "cup", 1, 2), (0, "mug", 2, 2),
                     (0, "mug", 1, 3)]
    }  # fmt: skip
    assert len(set(draws.values())) == len(draws)
    assert derive_rng(0, "mug", 1, 2).random() == draws[(0, "mug", 1, 2)]


def test_run_is_reproducible_and_complete(tmp_path):
    config = make_config()
    a = run_evaluation(config, tmp_path / "a", backend=FakeBackend())
    b = run_evaluation(config, tmp_path / "b", backend=FakeBackend())
    # 3 objects x 3 trials x 2 planners
    assert len(a) == 18
    assert strip_times(a) == strip_times(b)
    assert sorted(keys_in_file(tmp_path / "a")) == sorted(record_key(r) for r in a)
    saved = EvaluationConfig.load_json(tmp_path / "a" / CONFIG_FILE)
    assert saved == config or saved.to_dict() == config.to_dict()
    # another seed gives other scenes
    c = run_evaluation(make_config(seed=8), tmp_path / "c", backend=FakeBackend())
    assert [r["T_world_object"] for r in strip_times(c)] != [
        r["T_world_object"] for r in strip_times(a)
    ]


def test_planners_share_the_scene_and_the_judge(tmp_path):
    records = run_evaluation(make_config(), tmp_path, backend=FakeBackend())
    by_trial = {}
    for r in records:
        by_trial.setdefault((r["object"], r["trial"]), []).append(r)
    for (_, _), pair in by_trial.items():
        steady, jitter = sorted(pair, key=lambda r: r["planner"])[::-1]
        assert steady["T_world_object"] == jitter["T_world_object"]
        assert steady["T_world_camera"] == jitter["T_world_camera"]
        assert steady["quality"] == jitter["quality"]  # the same noisy image
    # Trials differ from one another.
    assert len({json.dumps(r["T_world_object"]) for r in records}) == 9
    first = records[0]
    assert set(first) >= {"object", "class", "trial", "T_world_object", "T_world_camera",
                          "grasp", "quality", "success", "reason", "phase", "planning_time_s",
                          "seed", "outcome"}  # fmt: skip
    assert first["outcome"]["z"] == pytest.approx(first["grasp"]["point"][2])


def test_subset_of_planners_sees_the_same_trials(tmp_path):
    both = run_evaluation(make_config(), tmp_path / "both", backend=FakeBackend())
    alone = run_evaluation(make_config(planners=("jitter",)), tmp_path / "one", FakeBackend())
    jitter = [r for r in strip_times(both) if r["planner"] == "jitter"]
    assert jitter == strip_times(alone)


def test_interrupt_then_resume_runs_every_trial_exactly_once(tmp_path):
    config = make_config()
    with pytest.raises(KeyboardInterrupt):
        run_evaluation(config, tmp_path, backend=FakeBackend(interrupt_after=7))
    assert len(keys_in_file(tmp_path)) == 7
    with pytest.raises(KeyboardInterrupt):  # a second interruption
        run_evaluation(config, tmp_path, backend=FakeBackend(interrupt_after=4), resume=True)
    assert len(keys_in_file(tmp_path)) == 11
    records = run_evaluation(config, tmp_path, backend=FakeBackend(), resume=True)
    keys = keys_in_file(tmp_path)
    assert len(keys) == len(set(keys)) == 18
    reference = run_evaluation(config, tmp_path / "ref", backend=FakeBackend())
    assert strip_times(records) == strip_times(reference)


def test_truncated_last_line_is_dropped_and_rerun(tmp_path, caplog):
    config = make_config()
    full = run_evaluation(config, tmp_path, backend=FakeBackend())
    path = tmp_path / TRIALS_FILE
    data = path.read_bytes()
    last_start = data.rstrip(b"\n").rfind(b"\n") + 1
    path.write_bytes(data[: last_start + 25])  # half of the last record, no newline
    assert len(load_trial_records(path)) == 17
    records = run_evaluation(config, tmp_path, backend=FakeBackend(), resume=True)
    assert "truncated" in caplog.text
    keys = keys_in_file(tmp_path)
    assert len(keys) == len(set(keys)) == 18
    assert path.read_bytes().count(b"\n") == 18  # repaired: every line complete
    assert strip_times(records) == strip_times(full)


def test_corrupt_middle_line_is_an_error(tmp_path):
    run_evaluation(make_config(), tmp_path, backend=FakeBackend())
    path = tmp_path / TRIALS_FILE
    lines = path.read_text().splitlines(keepends=True)
    lines[3] = "{not json\n"
    path.write_text("".join(lines))
    with pytest.raises(RunError, match="line 4"):
        load_trial_records(path)


def test_resume_with_another_config_is_refused(tmp_path):
    run_evaluation(make_config(), tmp_path, backend=FakeBackend(interrupt_after=None))
    with pytest.raises(ResumeError, match=r"\['seed', 'trials'\].*saved 3, requested 4"):
        run_evaluation(make_config(trials=4, seed=1), tmp_path, FakeBackend(), resume=True)
    with pytest.raises(RunError, match="--resume"):
        run_evaluation(make_config(), tmp_path, backend=FakeBackend())
    assert len(keys_in_file(tmp_path)) == 18  # nothing lost


def test_unknown_config_key_and_bad_values():
    with pytest.raises(ConfigError, match="no field\\(s\\) \\['trails'\\]"):
        EvaluationConfig.from_dict({"trails": 3})
    with pytest.raises(ConfigError, match="JudgeConfig has no field"):
        EvaluationConfig.from_dict({"judge": {"lift_hieght_m": 0.1}})
    with pytest.raises(ConfigError, match="SuctionToolConfig.cup_radius_m=-1"):
        EvaluationConfig(judge={"tool": {"cup_radius_m": -1}})
    with pytest.raises(ConfigError, match="DepthNoise.gp_sigma_m"):
        EvaluationConfig(depth_noise={"gp_sigma_m": -0.1})
    with pytest.raises(ConfigError, match="through execution_noise"):
        EvaluationConfig(judge={"position_noise_m": 0.001})
    with pytest.raises(ConfigError, match="ExecutionNoise.position_m"):
        EvaluationConfig(execution_noise={"position_m": -1.0})
    with pytest.raises(ConfigError, match="trials=0"):
        EvaluationConfig(trials=0)
    with pytest.raises(ConfigError, match="unknown \\['bogus'\\]"):
        EvaluationConfig(protocols=("novel", "bogus"))


def test_planner_failures_and_empty_plans_are_recorded(tmp_path):
    config = make_config(planners=("boom", "picky", "steady"), object_sets=("typical",))
    records = run_evaluation(config, tmp_path, backend=FakeBackend())
    by = {(r["planner"], r["trial"]): r for r in records}
    assert all(by[("boom", t)]["reason"] == "planner_error" for t in range(3))
    assert "planner exploded" in by[("boom", 0)]["error"]
    for t in range(3):
        picky, steady = by[("picky", t)], by[("steady", t)]
        if steady["quality"] < 0.5:
            assert picky["reason"] == "no_grasp" and picky["grasp"] is None
            assert picky["success"] is False
        else:
            assert picky["outcome"] == steady["outcome"]  # same grasp, same judge randomness


def test_known_protocols_rank_and_classify(tmp_path):
    config = make_config(
        protocols=("known-best", "known-random"), model_planners=("steady",), planners=(),
        object_sets=("typical",), trials=4, num_mesh_grasps=50, num_stable_poses=2,
    )  # fmt: skip
    records = run_evaluation(config, tmp_path, backend=FakeBackend())
    best = [r for r in records if r["protocol"] == "known-best"]
    rand = [r for r in records if r["protocol"] == "known-random"]
    assert len(best) == len(rand) == 8  # 1 object x 2 poses x 4 trials
    assert sorted(r["trial"] for r in best) == list(range(8))
    # known-best: the highest-z reachable grasp, the same grasp on the object (as the planner
    # was given its pose) in every trial of a pose, with the object moved to a new planar
    # position and rotation each time, and aligned by hand anew.
    for pose in range(2):
        rows = [r for r in best if r["trial"] // 4 == pose]
        in_object = {
            tuple(np.round(invert_transform(np.array(r["T_world_object_given"]))
                           @ [*r["grasp"]["point"], 1.0], 9))
            for r in rows
        }  # fmt: skip
        assert len(in_object) == 1
        assert len({json.dumps(r["T_world_object"]) for r in rows}) == 4
        assert len({round(r["grasp"]["point"][2], 9) for r in rows}) == 1  # planar moves only
        assert all(r["grasp"]["approach"][2] <= -np.cos(np.deg2rad(60)) + 1e-9 for r in rows)
        assert rows[0]["quality"] >= max(r["quality"] for r in rand if r["trial"] // 4 == pose)
    # known-random: distinct grasps, and the quality is the planner's score of that grasp.
    assert len({json.dumps(r["grasp"]) for r in rand}) == 8
    for r in rand:
        assert r["quality"] == pytest.approx(min(r["grasp"]["point"][2] * 10, 1.0))


def test_hand_alignment_error_is_planar_and_can_be_turned_off(tmp_path):
    """Known-model planners get the true pose moved in the table plane by the alignment error
    (default 2 mm / 2 degrees); scaled to 0 they get the true pose."""
    from evaluation.config import ExecutionNoise

    def run(noise, out):
        config = make_config(
            protocols=("known-best", "novel"), model_planners=("model_steady",),
            planners=("model_steady", "steady"), object_sets=("typical",), trials=20,
            num_mesh_grasps=30, num_stable_poses=1, execution_noise=noise,
        )  # fmt: skip
        return run_evaluation(config, out, backend=FakeBackend())

    records = run(ExecutionNoise(), tmp_path / "on")
    model = [r for r in records if r["model_known"]]
    assert all(r["T_world_object_given"] is None for r in records if not r["model_known"])
    offsets, turns = [], []
    for r in model:
        T, G = np.array(r["T_world_object"]), np.array(r["T_world_object_given"])
        delta = G @ invert_transform(T)
        np.testing.assert_allclose(delta[2], [0, 0, 1, 0], atol=1e-12)  # stays on the table
        offsets.append(delta[:2, 3])
        turns.append(np.arctan2(delta[1, 0], delta[0, 0]))
    turns = np.array(turns)
    assert 0.015 < turns.std() < 0.06 and np.abs(turns).max() > 1e-4
    off = records_off = run(ExecutionNoise().scaled(0), tmp_path / "off")
    for r in (r for r in off if r["model_known"]):
        np.testing.assert_allclose(r["T_world_object_given"], r["T_world_object"], atol=1e-12)
    assert records_off and json.loads((tmp_path / "off" / CONFIG_FILE).read_text())[
        "execution_noise"] == ExecutionNoise().scaled(0).to_dict()  # fmt: skip


def test_execution_noise_is_in_config_json_and_reaches_the_judge(tmp_path):
    from evaluation.backend import SimulationBackend
    from evaluation.config import ExecutionNoise

    config = make_config(object_sets=("basic",), trials=1)
    run_evaluation(config, tmp_path, backend=FakeBackend())
    saved = json.loads((tmp_path / CONFIG_FILE).read_text())
    assert saved["execution_noise"] == ExecutionNoise().to_dict()
    assert saved["execution_noise"]["position_m"] > 0
    judge = SimulationBackend.from_config(config).judge
    assert judge.position_noise_m == config.execution_noise.position_m > 0
    assert judge.approach_noise_rad == config.execution_noise.approach_rad > 0
    twice = ExecutionNoise().scaled(2.0)
    default = ExecutionNoise()
    assert twice.alignment_rotation_rad == pytest.approx(2 * default.alignment_rotation_rad)
    # A run saved before execution noise existed had none.
    old = {k: v for k, v in config.to_dict().items() if k != "execution_noise"}
    assert not EvaluationConfig.from_dict(old).execution_noise.enabled


def test_known_random_shares_outcomes_between_planners(tmp_path):
    config = make_config(
        protocols=("known-random",), model_planners=("steady", "jitter"), planners=(),
        object_sets=("typical",), trials=3, num_mesh_grasps=20, num_stable_poses=1,
    )  # fmt: skip
    backend = FakeBackend()
    records = run_evaluation(config, tmp_path, backend=backend)
    assert backend.executed == 3  # each drawn grasp judged once for both planners
    by = {(r["planner"], r["trial"]): r for r in records}
    for t in range(3):
        assert by[("steady", t)]["outcome"] == by[("jitter", t)]["outcome"]


def test_stable_pose_and_reachability_micro_scene():
    obj = SimpleNamespace(stable_poses=np.stack([np.eye(4), make_transform(translation=[0, 0, 1])]))
    T = sample_stable_pose(obj, 3, np.random.default_rng(0))  # 3 % 2 -> pose 1
    assert T[2, 3] == pytest.approx(1.0)
    assert np.all(np.abs(T[:2, 3]) <= 0.1)
    # Turned about the centre of mass: it lands within the planar range wherever it sits.
    off = SimpleNamespace(stable_poses=np.eye(4)[None], center_of_mass=np.array([0.5, 0, 0]))
    for seed in range(5):
        T = sample_stable_pose(off, 0, np.random.default_rng(seed))
        com = T[:3, :3] @ off.center_of_mass + T[:3, 3]
        assert np.all(np.abs(com[:2]) <= 0.1) and com[2] == pytest.approx(0.0)
    assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3))
    c45 = np.cos(np.deg2rad(45))
    grasps = SuctionGrasps.from_arrays(
        [[0, 0, 0.05], [0, 0, 0.05], [0, 0, 0.05], [0, 0, 0.0]],
        [[0, 0, -1], [c45, 0, -c45], [1, 0, 0], [0, 0, -1]],  # down, 45 deg, sideways, at table
        frame="world",
    )
    np.testing.assert_array_equal(compute_reachable(grasps, 60), [True, True, False, False])
    np.testing.assert_array_equal(compute_reachable(grasps, 30), [True, False, False, False])


def test_process_pool_matches_in_process_and_survives_a_dead_worker(tmp_path):
    config = make_config()
    serial = run_evaluation(config, tmp_path / "serial", backend=FakeBackend())
    marker = tmp_path / "died"
    with pytest.raises(RunError, match="worker process died"):
        run_evaluation(config, tmp_path / "pool", backend=FakeBackend(exit_marker=marker),
                       workers=2)  # fmt: skip
    assert marker.exists()
    before = keys_in_file(tmp_path / "pool")
    assert len(before) < 18
    records = run_evaluation(config, tmp_path / "pool", FakeBackend(), workers=2, resume=True)
    keys = keys_in_file(tmp_path / "pool")
    assert len(keys) == len(set(keys)) == 18 and keys[: len(before)] == before
    assert strip_times(records) == strip_times(serial)


def test_report_tables_figures_and_results(tmp_path):
    from evaluation.report import format_results_table, paper_row_name, write_report

    config = make_config(
        protocols=("novel", "known-best", "known-random"), planners=("planarity", "picky"),
        model_planners=("robust_wrench_resistance",), trials=4, num_mesh_grasps=30,
        num_stable_poses=1,
    )  # fmt: skip
    records = run_evaluation(config, tmp_path, backend=FakeBackend())
    results = write_report(records, tmp_path, config.to_dict())
    novel = results["protocols"]["novel"]
    assert novel["classes"] == ["basic", "typical"]
    basic = novel["by_class"]["planarity"]["basic"]
    assert basic["trials"] == 8  # 2 objects x 4 trials
    assert basic["paper"] == {"ap": 81, "success_rate": 74}
    assert set(novel["by_object"]["planarity"]) == {"cube", "slab", "mug"}
    picky = novel["overall"]["picky"]
    assert picky["reasons"].get("no_grasp", 0) == picky["trials"] - picky["attempts"]
    # The paper's known-model numbers belong to its Adversarial objects only.
    rwr = results["protocols"]["known-random"]["by_class"]["robust_wrench_resistance"]
    assert rwr["typical"]["paper"] == {}
    assert paper_row_name("robust_wrench_resistance") == "RWR"
    assert paper_row_name("gqcnn_adv") == "GQ-CNN (ADV)"
    json.loads((tmp_path / "results.json").read_text())
    md = (tmp_path / "report.md").read_text()
    assert "| planarity | " in md and "(81)" in md and "(74)" in md
    assert "\u2020" not in md  # no known-model planner in the novel protocol here
    assert "Table II" in md and "Table IV" in md and "Rank Correlation" in md
    cube = results["protocols"]["novel"]["by_object"]["planarity"]["cube"]["success_rate"]
    assert f"| cube | basic | {cube['successes']}/4 |" in md  # per-object successes
    for protocol in ("novel", "known-best", "known-random"):
        for kind in ("success_attempt", "precision_recall"):
            png = tmp_path / f"{protocol}_{kind}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert f"]({png.name})" in md
    table = format_results_table(results, "novel")
    assert table.splitlines()[0].split()[:3] == ["planner", "class", "AP"]
    assert len(table.splitlines()) == 2 + 4  # header, rule, 2 planners x 2 classes


def test_error_trials_are_failures_in_every_metric(tmp_path):
    from evaluation.report import compute_results, format_report_markdown

    class BrokenSettle(FakeBackend):
        def settle(self, obj, rng):
            if obj.name == "mug":
                raise ValueError("mesh is not watertight")
            return super().settle(obj, rng)

    records = run_evaluation(make_config(), tmp_path, backend=BrokenSettle())
    errors = [r for r in records if r["reason"] == "setup_error"]
    assert len(errors) == 6 and all(r["object"] == "mug" for r in errors)
    assert "not watertight" in errors[0]["error"] and not any(r["success"] for r in errors)
    results = compute_results(records, make_config().to_dict())
    novel = results["protocols"]["novel"]
    typical = novel["by_class"]["steady"]["typical"]
    assert typical["trials"] == 3 and typical["success_rate"]["successes"] == 0
    assert typical["reasons"] == {"setup_error": 3}
    assert novel["overall"]["steady"]["trials"] == 9 and len(novel["errors"]) == 6
    md = format_report_markdown(results)
    assert "| steady | typical | 3 |" in md and "setup_error" in md


def test_judge_errors_are_failures_with_their_own_reason(tmp_path):
    from evaluation.report import compute_results

    class BrokenJudge(FakeBackend):
        def execute(self, obj, T_world_object, grasp_world, rng):
            if obj.name == "slab":
                raise RuntimeError("pybullet lost the object")
            return super().execute(obj, T_world_object, grasp_world, rng)

    config = make_config(object_sets=("basic",))
    records = run_evaluation(config, tmp_path, backend=BrokenJudge())
    bad = [r for r in records if r["object"] == "slab"]
    assert bad and all(r["reason"] == "judge_error" and r["phase"] == "judge" for r in bad)
    assert all(r["grasp"] is not None and r["quality"] is not None for r in bad)
    overall = compute_results(records, config.to_dict())["protocols"]["novel"]["overall"]
    assert overall["steady"]["trials"] == 6 and overall["steady"]["reasons"]["judge_error"] == 3


def test_simulation_backend_sensor_noise(box):
    """The real renderer behind the backend: 'none' is clean depth; the default keeps the
    correlated noise (sigma 2 mm) but not the Gamma scale, so the median error stays small."""
    from evaluation.backend import SimulationBackend
    from evaluation.config import DEFAULT_DEPTH_NOISE

    T = make_transform(translation=[0.0, 0.0, 0.025])  # the 5 cm tall box resting on z = 0
    from evaluation.config import create_depth_noise

    quiet = SimulationBackend(depth_noise=create_depth_noise("none"))
    clean, T_cam = quiet.render(box, T, np.random.default_rng(1), np.random.default_rng(2))
    noisy, T_cam2 = SimulationBackend().render(
        box, T, np.random.default_rng(1), np.random.default_rng(2)
    )
    np.testing.assert_array_equal(T_cam, T_cam2)  # the camera comes from its own stream
    on = clean.mask & (noisy.depth_m > 0)
    assert on.sum() > 100
    err = noisy.depth_m[on] - clean.depth_m[on]
    sigma = DEFAULT_DEPTH_NOISE["gp_sigma_m"]
    assert 0.6 * sigma < err.std() < 1.5 * sigma and abs(np.median(err)) < 0.5 * sigma
    assert noisy.normals_camera is None  # true normals are not part of the observation


def test_known_model_planners_are_marked(tmp_path):
    from evaluation.report import write_report

    config = make_config(planners=("model_steady", "steady", "picky"), object_sets=("basic",))
    records = run_evaluation(config, tmp_path, backend=FakeBackend())
    assert {r["planner"] for r in records if r["model_known"]} == {"model_steady"}
    write_report(records, tmp_path, config.to_dict())
    md = (tmp_path / "report.md").read_text()
    assert "| model_steady \u2020 |" in md and "| steady |" in md and "\u2020 known-model" in md
