"""scripts/compare_planners.py: observed figures as the evaluation computes them, and a paired
bootstrap whose intervals shrink to a point for identical sides and exclude zero for a clear gap."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from script_helpers import load_script

from evaluation.metrics import compute_average_precision


def write_run(root: Path, rows: list[tuple]) -> Path:
    """A run folder whose ``trials.jsonl`` holds ``(planner, class, object, quality, success)``."""
    root.mkdir(parents=True, exist_ok=True)
    with (root / "trials.jsonl").open("w") as f:
        for trial, (planner, cls, obj, quality, success) in enumerate(rows):
            f.write(
                json.dumps(
                    {
                        "protocol": "novel",
                        "object_set": "val",
                        "trial": trial,
                        "planner": planner,
                        "class": cls,
                        "object": obj,
                        "quality": quality,
                        "success": success,
                    }
                )
                + "\n"
            )
    return root


def trials(planner: str, rng, success_rate: float, objects: int = 12, per_object: int = 3):
    rows = []
    for cls in ("basic", "typical", "adversarial"):
        for o in range(objects):
            for _ in range(per_object):
                success = bool(rng.random() < success_rate)
                quality = float(
                    np.clip(0.5 + (0.3 if success else -0.3) + rng.normal(0, 0.2), 0, 1)
                )
                rows.append((planner, cls, f"{cls}_{o}", quality, success))
    return rows


def test_observed_figures_are_the_evaluations_and_identical_sides_differ_by_nothing(tmp_path):
    cp = load_script("compare_planners")
    rng = np.random.default_rng(0)
    rows = trials("gqcnn", rng, 0.7)
    rows.append(("gqcnn", "basic", "basic_0", None, False))  # no grasp: quality 0
    run = write_run(tmp_path / "run", rows + [(p, *r[1:]) for p in ["copy"] for r in rows])
    result = cp.compare([f"{run}:gqcnn"], [f"{run}:copy"], resamples=200)
    basic = [r for r in rows if r[1] == "basic"]
    q = np.array([np.nan if r[3] is None else r[3] for r in basic])
    s = np.array([r[4] for r in basic])
    first = result["observed"]["first"]
    assert first["ap"]["basic"] == round(100 * compute_average_precision(q, s), 2)
    assert first["success_pct"]["basic"] == round(100 * s.mean(), 2)
    assert first["score"] == round(
        (first["success_pct"]["basic"] + first["success_pct"]["typical"]) / 2, 2
    )
    assert result["objects"] == {"basic": 12, "typical": 12, "adversarial": 12}
    boot = result["bootstrap"]
    assert boot["score_ci95"] == [0.0, 0.0]
    assert all(v == [0.0, 0.0] for v in boot["ap_ci95"].values())
    assert boot["share_all"] == 1.0


def test_a_clear_gap_is_resolved_and_a_small_one_is_not(tmp_path):
    cp = load_script("compare_planners")
    rng = np.random.default_rng(1)
    good = write_run(tmp_path / "good", trials("gqcnn", rng, 0.9, objects=30))
    bad = write_run(tmp_path / "bad", trials("gqcnn", rng, 0.4, objects=30))
    close = write_run(tmp_path / "close", trials("gqcnn", rng, 0.88, objects=30))
    clear = cp.compare([str(good)], [str(bad)], resamples=300)["bootstrap"]
    assert clear["score_ci95"][0] > 20
    assert clear["share_score_at_least"] == 1.0
    near = cp.compare([str(good)], [str(close)], resamples=300)["bootstrap"]
    low, high = near["score_ci95"]
    assert low < 0 < high  # 2 points apart on 90 trials a class: not resolved
    assert 0 < near["share_all"] < 1


def test_the_two_sides_must_hold_the_same_objects(tmp_path):
    cp = load_script("compare_planners")
    rng = np.random.default_rng(2)
    a = write_run(tmp_path / "a", trials("gqcnn", rng, 0.7, objects=5))
    b = write_run(tmp_path / "b", trials("gqcnn", rng, 0.7, objects=6))
    with pytest.raises(SystemExit, match="not the same basic objects"):
        cp.compare([str(a)], [str(b)])
    with pytest.raises(
        SystemExit, match=r"no novel trials of planner 'pc'.*planners there: \['gqcnn'\]"
    ):
        cp.compare([str(a)], [f"{a}:pc"])
    with pytest.raises(SystemExit, match="1 runs against 2"):
        cp.compare([str(a)], [str(a), str(b)])
    with pytest.raises(SystemExit, match="trials.jsonl not found"):
        cp.compare([str(tmp_path / "nowhere")], [str(a)])


def test_the_command_line_writes_the_comparison_with_its_command(tmp_path, capsys):
    cp = load_script("compare_planners")
    rng = np.random.default_rng(3)
    run = write_run(tmp_path / "run", trials("gqcnn", rng, 0.8) + trials("pc", rng, 0.6))
    out = tmp_path / "cmp.json"
    assert cp.main([str(run), f"{run}:pc", "--bootstrap", "50", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["command"].startswith("python scripts/compare_planners.py ")
    assert result["bootstrap"]["resamples"] == 50
    assert "difference" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        cp.main([str(run), f"{run}:pc", "--score-classes", "heavy"])
