"""scripts/validation_choice.py: the declared rule from exact counts, and no test-set runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from script_helpers import load_script


def fake_run(root: Path, counts: dict, object_sets=("val_s2",), planner="gqcnn") -> str:
    """A results.json with ``counts[class] = (successes, trials, ap)``."""
    rows = {
        c: {"success_rate": {"successes": s, "trials": n}, "trials": n, "ap": ap}
        for c, (s, n, ap) in counts.items()
    }
    root.mkdir(parents=True)
    results = {
        "config": {"object_sets": list(object_sets)},
        "protocols": {"novel": {"by_class": {planner: rows}}},
    }
    (root / "results.json").write_text(json.dumps(results))
    return str(root)


def test_a_candidate_passes_only_with_more_success_and_ap_within_tolerance(tmp_path, capsys):
    vc = load_script("validation_choice")

    def counts(basic, typical, adversarial):
        return {"basic": basic, "typical": typical, "adversarial": adversarial}

    base = counts((80, 100, 0.95), (60, 100, 0.80), (50, 100, 0.90))
    better = counts((82, 100, 0.94), (60, 100, 0.80), (50, 100, 0.89))
    worse_ap = counts((90, 100, 0.95), (70, 100, 0.80), (50, 100, 0.85))
    runs = {
        name: ",".join(fake_run(tmp_path / f"{name}{i}", c) for i in range(2))
        for name, c in (("base", base), ("better", better), ("worse_ap", worse_ap))
    }
    out = tmp_path / "choice.json"
    args = [f"{k}={v}" for k, v in runs.items()] + ["--json", str(out)]
    assert vc.main(args) == 0
    result = json.loads(out.read_text())
    assert result["summaries"]["base"]["mean_basic_typical"] == 70.0
    assert result["verdicts"]["better"] == {
        "passes": True,
        "basic_typical_gain": 1.0,
        "ap_drop": {"basic": 1.0, "typical": 0.0, "adversarial": 1.0},
    }
    # 10 points more success, but 5 points less Adversarial AP: refused.
    assert result["verdicts"]["worse_ap"]["passes"] is False
    assert result["command"].startswith("python scripts/validation_choice.py base=")
    assert "worse_ap fails against base" in capsys.readouterr().out


def test_a_margin_refuses_a_gain_below_it(tmp_path):
    vc = load_script("validation_choice")
    base = {"basic": (80, 100, 0.95), "typical": (60, 100, 0.80), "adversarial": (50, 100, 0.9)}
    plus1 = {**base, "basic": (82, 100, 0.95)}  # B+T +1.0
    plus_half = {**base, "basic": (81, 100, 0.95)}  # B+T +0.5
    named = (("b", base), ("p1", plus1), ("ph", plus_half))
    runs = {n: fake_run(tmp_path / n, c) for n, c in named}
    out = tmp_path / "choice.json"
    args = [f"{k}={v}" for k, v in runs.items()] + ["--min-gain", "1", "--json", str(out)]
    assert vc.main(args) == 0
    verdicts = json.loads(out.read_text())["verdicts"]
    assert verdicts["p1"]["passes"] is True
    assert verdicts["ph"] == {
        "passes": False,
        "basic_typical_gain": 0.5,
        "ap_drop": {"basic": 0.0, "typical": 0.0, "adversarial": 0.0},
    }
    # Without the margin, +0.5 passes.
    assert vc.main([f"{k}={v}" for k, v in runs.items()] + ["--json", str(out)]) == 0
    assert json.loads(out.read_text())["verdicts"]["ph"]["passes"] is True


def test_runs_on_the_test_set_are_refused(tmp_path):
    vc = load_script("validation_choice")
    counts = {c: (1, 2, 0.5) for c in ("basic", "typical", "adversarial")}
    val = fake_run(tmp_path / "val", counts)
    test = fake_run(tmp_path / "test", counts, object_sets=("basic", "typical", "adversarial"))
    with pytest.raises(SystemExit, match="test object set"):
        vc.main([f"a={val}", f"b={test}"])
    with pytest.raises(SystemExit, match="no planner 'fc_gqcnn'"):
        vc.main([f"a={val}", f"b={val}:fc_gqcnn"])


def fake_trials(root: Path, outcomes: dict, planner="gqcnn") -> str:
    """A run with ``outcomes[class][object] = [success, ...]``: its trials.jsonl and the
    results.json of the same counts (AP 0.9 on every class)."""
    counts = {
        c: (sum(sum(v) for v in objs.values()), sum(len(v) for v in objs.values()), 0.9)
        for c, objs in outcomes.items()
    }
    fake_run(root, counts, planner=planner)
    rows = [
        {"protocol": "novel", "planner": planner, "class": c, "object": o, "success": bool(x)}
        for c, objs in outcomes.items()
        for o, xs in objs.items()
        for x in xs
    ]
    (root / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return str(root)


def test_the_paired_bootstrap_brackets_the_gain_and_pairs_the_objects(tmp_path):
    vc = load_script("validation_choice")

    def outcomes(basic_hits, typical_hits):
        # 10 objects a class, 4 trials each; object i succeeds on the first hits[i] trials.
        return {
            "basic": {f"b{i}": [t < basic_hits[i] for t in range(4)] for i in range(10)},
            "typical": {f"t{i}": [t < typical_hits[i] for t in range(4)] for i in range(10)},
            "adversarial": {"a0": [True, False]},
        }

    base_hits = [2, 3, 1, 3, 0, 2, 3, 1, 2, 2]  # at most 3 of 4: +1 fits
    base = fake_trials(tmp_path / "base", outcomes(base_hits, base_hits))
    same = fake_trials(tmp_path / "same", outcomes(base_hits, base_hits))
    # One more success on every object of both classes: +25 points on each, on every draw.
    plus = [h + 1 for h in base_hits]
    better = fake_trials(tmp_path / "better", outcomes(plus, plus))
    out = tmp_path / "choice.json"
    args = [f"base={base}", f"same={same}", f"better={better}", "--bootstrap", "500"]
    assert vc.main(args + ["--min-gain", "1", "--json", str(out)]) == 0
    verdicts = json.loads(out.read_text())["verdicts"]
    assert verdicts["same"]["bootstrap"]["gain_ci95"] == [0.0, 0.0]
    assert verdicts["same"]["bootstrap"]["share_reaching_min_gain"] == 0.0
    assert verdicts["better"]["basic_typical_gain"] == 25.0
    assert verdicts["better"]["bootstrap"]["gain_ci95"] == [25.0, 25.0]
    assert verdicts["better"]["bootstrap"]["share_reaching_min_gain"] == 1.0
    # A candidate that helps half the objects and hurts the others straddles 0.
    mixed_hits = [h + 1 if i % 2 else max(h - 1, 0) for i, h in enumerate(base_hits)]
    mixed = fake_trials(tmp_path / "mixed", outcomes(mixed_hits, mixed_hits))
    assert (
        vc.main([f"base={base}", f"mixed={mixed}", "--bootstrap", "500", "--json", str(out)]) == 0
    )
    low, high = json.loads(out.read_text())["verdicts"]["mixed"]["bootstrap"]["gain_ci95"]
    assert low < 0 < high
    # Different objects cannot be paired.
    other = fake_trials(
        tmp_path / "other",
        {**outcomes(base_hits, base_hits), "basic": {"zz": [True, True]}},
    )
    with pytest.raises(SystemExit, match="not the same basic objects"):
        vc.main([f"base={base}", f"other={other}", "--bootstrap", "10"])


def test_sets_of_one_class_are_scored_on_that_class(tmp_path, capsys):
    vc = load_script("validation_choice")
    base = {"typical": (150, 180, 0.96)}
    plus3 = {"typical": (156, 180, 0.95)}  # +3.34 points (rounded means), AP 1 lower
    plus3_ap = {"typical": (156, 180, 0.93)}  # the same gain, AP 3 lower
    named = (("b", base), ("c", plus3), ("d", plus3_ap))
    runs = {n: ",".join(fake_run(tmp_path / f"{n}{i}", c) for i in range(2)) for n, c in named}
    out = tmp_path / "choice.json"
    args = [f"{k}={v}" for k, v in runs.items()]
    args += ["--score-classes", "typical", "--min-gain", "3", "--json", str(out)]
    assert vc.main(args) == 0
    result = json.loads(out.read_text())
    assert result["score_classes"] == ["typical"]
    assert result["summaries"]["b"] == {
        "typical_by_set": [83.33, 83.33],
        "mean_typical": 83.33,
        "mean_ap": {"typical": 96.0},
    }
    assert result["verdicts"]["c"] == {
        "passes": True,
        "typical_gain": 3.34,
        "ap_drop": {"typical": 1.0},
    }
    assert result["verdicts"]["d"]["passes"] is False
    assert "c passes against b: T +3.34" in capsys.readouterr().out
    # Scoring Basic + Typical (the default) on Typical-only runs is refused by name.
    with pytest.raises(SystemExit, match=r"no \['basic'\] objects"):
        vc.main([f"{k}={v}" for k, v in runs.items()])
    with pytest.raises(SystemExit):
        vc.main([f"{k}={v}" for k, v in runs.items()] + ["--score-classes", "plates"])


def test_a_negative_margin_is_a_non_inferiority_rule(tmp_path):
    vc = load_script("validation_choice")
    base = {"basic": (80, 100, 0.95), "typical": (60, 100, 0.80), "adversarial": (50, 100, 0.9)}
    level = dict(base)  # B+T +0.0
    minus_half = {**base, "basic": (79, 100, 0.95)}  # B+T -0.5
    minus_one = {**base, "basic": (78, 100, 0.95)}  # B+T -1.0
    named = (("b", base), ("level", level), ("mh", minus_half), ("m1", minus_one))
    runs = {n: fake_run(tmp_path / n, c) for n, c in named}
    out = tmp_path / "choice.json"
    args = [f"{k}={v}" for k, v in runs.items()] + ["--min-gain", "-0.5", "--json", str(out)]
    assert vc.main(args) == 0
    verdicts = json.loads(out.read_text())["verdicts"]
    assert verdicts["level"]["passes"] is True
    assert verdicts["mh"]["passes"] is True
    assert verdicts["m1"] == {
        "passes": False,
        "basic_typical_gain": -1.0,
        "ap_drop": {"basic": 0.0, "typical": 0.0, "adversarial": 0.0},
    }
    # Without a margin a level candidate does not pass: strictly higher is needed.
    assert vc.main([f"b={runs['b']}", f"level={runs['level']}", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["verdicts"]["level"]["passes"] is False
