"""scripts/per_family.py: success and AP per family, pooled over runs; test-set trials refused."""

from __future__ import annotations

import json

import pytest
from script_helpers import load_script

from suctionkit.objects.sources import ObjectSetError


def _record(obj, planner, cls, quality, success, tmp_path):
    return {
        "mesh": str(tmp_path / f"{obj}.obj"),
        "object": obj,
        "class": cls,
        "planner": planner,
        "quality": quality,
        "success": success,
    }


def test_families_are_pooled_over_sets_and_ranked_by_their_own_qualities(tmp_path):
    """Two sets' objects of one family pool into one row; the AP of a family whose successes
    all score above its failures is 100, of one where they all score below it is its success
    rate's floor (here 50 %); the class row pools both families."""
    pf = load_script("per_family")
    runs = []
    for seed in (54, 55):
        rows = [
            _record(f"spiky_s{seed}_0001", "gqcnn", "adversarial", 0.9, True, tmp_path),
            _record(f"spiky_s{seed}_0001", "gqcnn", "adversarial", 0.1, False, tmp_path),
            _record(f"slab_s{seed}_0004", "gqcnn", "adversarial", 0.1, True, tmp_path),
            _record(f"slab_s{seed}_0004", "gqcnn", "adversarial", 0.9, False, tmp_path),
        ]
        run = tmp_path / f"run{seed}"
        run.mkdir()
        (run / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
        runs.append(run)
    out = tmp_path / "per_family.json"
    assert pf.main([str(r) for r in runs] + ["--out", str(out)]) == 0
    summary = json.loads(out.read_text())["gqcnn"]["adversarial"]
    assert summary["spiky"] == {"successes": 2, "trials": 4, "success_pct": 50.0, "ap_pct": 100.0}
    assert summary["slab"]["trials"] == 4 and summary["slab"]["ap_pct"] == 50.0
    assert summary["all"]["trials"] == 8 and summary["all"]["successes"] == 4


def test_a_family_with_one_outcome_has_no_ap():
    pf = load_script("per_family")
    rows = [
        {"planner": "p", "class": "basic", "object": "box_s3_0000", "quality": q, "success": True}
        for q in (0.2, 0.8)
    ]
    assert pf.summarise(rows)["p"]["basic"]["box"]["ap_pct"] is None


def test_a_trial_of_the_bundled_test_set_is_refused(tmp_path):
    pf = load_script("per_family")
    run = tmp_path / "run"
    run.mkdir()
    record = {
        "object_set": "adversarial",
        "object": "mug",
        "class": "adversarial",
        "planner": "gqcnn",
        "quality": 0.5,
        "success": True,
    }
    (run / "trials.jsonl").write_text(json.dumps(record) + "\n")
    with pytest.raises(ObjectSetError, match="test set"):
        pf.read_trials([run])


def test_a_folder_without_trials_is_named(tmp_path):
    pf = load_script("per_family")
    with pytest.raises(SystemExit, match="no trials.jsonl"):
        pf.read_trials([tmp_path])
