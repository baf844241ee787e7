"""``suctionkit evaluate``: option handling, resume rules, and a tiny real evaluation end to end."""

from __future__ import annotations

import argparse
import json

import pytest

from evaluation.config import EvaluationConfig, ExecutionNoise
from suctionkit.cli import main
from suctionkit.noise import DepthNoise


def parse(argv):
    from suctionkit.cli import evaluate

    parser = argparse.ArgumentParser()
    evaluate.add_arguments(parser)
    return parser.parse_args(argv)


def test_defaults_cover_every_registered_planner():
    import planners
    from planners.registry import get_spec
    from suctionkit.cli.evaluate import resolve_config

    config = resolve_config(parse([]))
    assert config.protocols == ("novel",)
    assert config.object_sets == ("basic", "typical", "adversarial")
    assert config.trials == 3 and config.seed == 0
    assert set(config.planners) == set(planners.available())
    assert config.model_planners == ()
    assert config.depth_noise == DepthNoise(gamma_enabled=False, gp_sigma_m=0.002)
    gp = resolve_config(parse(["--depth-noise", "gp"])).depth_noise
    assert gp == DepthNoise(gamma_enabled=False)
    assert resolve_config(parse(["--depth-noise", "paper"])).depth_noise == DepthNoise()
    assert config.execution_noise == ExecutionNoise() and config.execution_noise.enabled
    off = resolve_config(parse(["--execution-noise", "0"])).execution_noise
    assert off == ExecutionNoise().scaled(0) and not off.enabled
    assert resolve_config(parse(["--execution-noise", "2"])).execution_noise == ExecutionNoise(
    ).scaled(2)  # fmt: skip
    with pytest.raises(SystemExit):
        parse(["--execution-noise", "-1"])
    both = resolve_config(parse(["--protocol", "all"]))
    assert both.protocols == ("novel", "known-best", "known-random")
    assert both.model_planners and all(get_spec(n).requires_model for n in both.model_planners)
    assert set(both.model_planners) < set(both.planners)


def test_options_reach_the_config():
    from suctionkit.cli.evaluate import resolve_config

    config = resolve_config(
        parse(["--object-sets", "adversarial", "--planners", "centroid", "--trials", "5",
               "--seed", "3", "--max-objects", "2", "--protocol", "known-best",
               "--mesh-grasps", "50", "--planner-param", "centroid.num_candidates=20",
               "--planner-param", "centroid.name_tag=x"])
    )  # fmt: skip
    assert config.planner_params == {"centroid": {"num_candidates": 20, "name_tag": "x"}}
    assert config.object_sets == ("adversarial",)
    assert config.protocols == ("known-best",)
    assert config.planners == () and config.model_planners == ("centroid",)
    assert (config.trials, config.seed, config.max_objects, config.num_mesh_grasps) == (5, 3, 2, 50)


def test_bad_options_exit_with_a_message(capsys):
    with pytest.raises(SystemExit):
        main(["evaluate", "--trials", "0"])
    assert "--trials" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["evaluate", "--planner-param", "centroid=3"])
    assert "PLANNER.PARAM=VALUE" in capsys.readouterr().err


def test_unknown_planner_names_the_close_match(capsys, tmp_path):
    rc = main(["evaluate", "--planners", "centriod", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert rc == 2 and "centriod" in err and "centroid" in err


def test_resume_takes_omitted_options_from_the_run_and_refuses_changed_ones(capsys, tmp_path):
    from suctionkit.cli.evaluate import resolve_config

    out = tmp_path / "run"
    out.mkdir()
    saved = resolve_config(parse(["--trials", "4", "--seed", "9", "--planners", "centroid"]))
    saved.save_json(out / "config.json")
    resumed = resolve_config(parse(["--resume", "--out", str(out)]))
    assert resumed == saved or resumed.to_dict() == saved.to_dict()
    (out / "trials.jsonl").write_text("")
    rc = main(["evaluate", "--resume", "--out", str(out), "--trials", "5", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "trials" in err and "saved 4, requested 5" in err
    assert EvaluationConfig.load_json(out / "config.json").trials == 4  # left untouched


def test_resume_needs_out(capsys):
    assert main(["evaluate", "--resume"]) == 2
    assert "--out" in capsys.readouterr().err


def test_tiny_real_evaluation_end_to_end(capsys, tmp_path):
    pytest.importorskip("pybullet")
    out = tmp_path / "run"
    argv = ["evaluate", "--object-sets", "basic", "--max-objects", "1", "--trials", "1",
            "--planners", "centroid,spring_stretch", "--out", str(out),
            "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "centroid" in printed and "spring_stretch" in printed and "AP %" in printed
    records = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    assert sorted(r["planner"] for r in records) == ["centroid", "spring_stretch"]
    assert records[0]["T_world_object"] == records[1]["T_world_object"]
    assert records[0]["T_world_camera"] == records[1]["T_world_camera"]
    assert not any(r["error"] for r in records), [r["error"] for r in records]
    results = json.loads((out / "results.json").read_text())
    assert set(results["protocols"]["novel"]["by_class"]) == {"centroid", "spring_stretch"}
    md = (out / "report.md").read_text()
    assert "Table III" in md
    for name in ("novel_success_attempt.png", "novel_precision_recall.png"):
        assert (out / name).stat().st_size > 1000
    # Resuming a finished run runs nothing and rewrites the same report.
    assert main([*argv, "--resume"]) == 0
    assert len((out / "trials.jsonl").read_text().splitlines()) == 2


def test_bad_planner_hyperparameter_fails_before_any_trial(capsys, tmp_path):
    out = tmp_path / "run"
    rc = main(["evaluate", "--planners", "centroid", "--planner-param", "centroid.bogus=1",
               "--out", str(out), "--no-progress"])  # fmt: skip
    assert rc == 2 and "bogus" in capsys.readouterr().err
    assert not (out / "trials.jsonl").exists()
    rc = main(["evaluate", "--planners", "centroid", "--planner-param", "pc3d.num_candidates=5",
               "--out", str(out), "--no-progress"])  # fmt: skip
    assert rc == 2 and "does not use" in capsys.readouterr().err


@pytest.mark.slow
def test_killed_evaluation_resumes_to_every_trial_exactly_once(tmp_path):
    """SIGKILL a real `suctionkit evaluate` once records appear, then resume it."""
    import os
    import signal
    import subprocess
    import sys
    import time

    pytest.importorskip("pybullet")
    out = tmp_path / "run"
    argv = [sys.executable, "-m", "suctionkit", "evaluate", "--object-sets", "basic",
            "--max-objects", "3", "--trials", "2", "--planners", "centroid,pc3d",
            "--out", str(out), "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    trials = out / "trials.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if trials.exists() and trials.read_bytes().count(b"\n") >= 3:
            break
        time.sleep(0.05)
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = trials.read_bytes().count(b"\n")
    assert 3 <= before < 12  # killed mid-run
    done = subprocess.run([*argv, "--resume"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    records = [json.loads(line) for line in trials.read_text().splitlines()]
    keys = [(r["object"], r["planner"], r["trial"]) for r in records]
    assert len(keys) == len(set(keys)) == 3 * 2 * 2
    assert (out / "report.md").exists()


def test_bin_options_reach_the_config():
    from suctionkit.cli.evaluate import resolve_config

    config = resolve_config(
        parse(["--protocol", "bin", "--bins", "3", "--objects-per-bin", "4", "--max-failures",
               "2", "--picks-per-object", "1.5", "--cycle-time", "5", "--planners", "centroid"])
    )  # fmt: skip
    assert config.protocols == ("bin",) and config.planners == ("centroid",)
    assert (config.bins, config.objects_per_bin, config.max_consecutive_failures) == (3, 4, 2)
    assert config.picks_per_object == 1.5 and config.pick_budget == 6
    assert config.cycle_time_s == 5.0
    assert resolve_config(parse(["--protocol", "bin"])).model_planners == ()


def test_tiny_bin_evaluation_end_to_end(capsys, tmp_path):
    pytest.importorskip("pybullet")
    out = tmp_path / "run"
    argv = ["evaluate", "--protocol", "bin", "--object-sets", "basic", "--max-objects", "3",
            "--bins", "1", "--objects-per-bin", "2", "--planners", "centroid", "--out",
            str(out), "--no-progress", "--workers", "1"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "Cleared %" in printed and "Picks / h" in printed and "centroid" in printed
    records = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    assert records[-1]["bin_done"] and records[0]["objects_before"] == 2
    overall = json.loads((out / "results.json").read_text())["protocols"]["bin"]["overall"]
    assert {"success_rate", "cleared_fraction", "picks_per_hour"} <= set(overall["centroid"])
    assert main([*argv, "--resume"]) == 0
    assert len((out / "trials.jsonl").read_text().splitlines()) == len(records)
