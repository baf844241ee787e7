"""scripts/summarise_results.py: finer failure causes and no machine paths in what it writes."""

from __future__ import annotations

import json

from script_helpers import load_script


def test_failure_details_count_seal_reasons_and_drop_modes(tmp_path):
    rim_miss = {"success": False, "reason": "no_seal", "seal_details": {"reason": "rim_miss"}}
    records = [
        {"outcome": {"success": True, "reason": "success"}},
        {"outcome": rim_miss},
        {"outcome": rim_miss},
        {
            "outcome": {
                "success": False,
                "reason": "dropped_transport",
                "failure_mode": "peel",
                "seal_details": {"reason": "sealed"},
            }
        },  # fmt: skip
        {"outcome": {"success": False, "reason": "no_grasp"}},
    ]
    path = tmp_path / "trials.jsonl"
    path.write_text(
        "".join(
            json.dumps({"protocol": "novel", "planner": "p", "class": "typical"} | r) + "\n"
            for r in records
        )
    )
    details = load_script("summarise_results").failure_details(path)
    assert details == {
        "novel": {
            "p": {"typical": {"no_seal/rim_miss": 2, "dropped_transport/peel": 1, "no_grasp": 1}}
        }  # fmt: skip
    }


def test_paths_under_the_working_directory_are_written_relative(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    results = {"config": {"object_sets": [str(tmp_path / "data" / "val")]}, "protocols": {}}
    (tmp_path / "results.json").write_text(json.dumps(results))
    script = load_script("summarise_results")
    script.main(["results.json", "out.json", "--command", "suctionkit evaluate"])
    written = json.loads((tmp_path / "out.json").read_text())
    assert written["config"]["object_sets"] == ["data/val"]
    assert written["command"] == "suctionkit evaluate"
