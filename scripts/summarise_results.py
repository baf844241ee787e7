"""Write the headline figures of an evaluation's ``results.json`` as a small JSON for ``docs/``.

Keeps, per protocol, planner and class: trials, success rate with its interval, AP, Spearman,
accuracy, median planning time and the outcome reasons; drops the curves. The command that
produced the run is recorded beside the figures, and paths inside the current directory (the
repository root) are written relative to it, so that no machine path reaches ``docs/``::

    python scripts/summarise_results.py results/main/results.json \\
        docs/results/main_job.json --command "suctionkit evaluate --out results/main"
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

KEEP = ("trials", "attempts", "success_rate", "ap", "spearman", "accuracy", "reasons")


def failure_details(trials_path: Path) -> dict:
    """Per protocol, planner and class: failures by outcome and the judge's finer cause (the seal's
    reason of a ``no_seal``, the ``failure_mode`` of a drop), from a run's ``trials.jsonl``."""
    out: dict = {}
    for line in trials_path.read_text().splitlines():
        if not line.strip():
            continue
        record = json.loads(line)
        outcome = record.get("outcome") or {}
        reason = outcome.get("reason")
        if outcome.get("success") or reason is None:
            continue
        if reason == "no_seal":
            cause = (outcome.get("seal_details") or {}).get("reason")
        else:
            cause = outcome.get("failure_mode")
        key = f"{reason}/{cause}" if cause else reason
        counts = out.setdefault(record["protocol"], {}).setdefault(record["planner"], {})
        by_class = counts.setdefault(record["class"], {})
        by_class[key] = by_class.get(key, 0) + 1
    return out


def summarise(results: dict) -> dict:
    out = {}
    for name, protocol in results["protocols"].items():
        rows = {}
        for planner, by_class in protocol.get("by_class", {}).items():
            for cls, m in by_class.items():
                row = {k: m[k] for k in KEEP if k in m}
                if isinstance(m.get("planning_time_s"), dict):
                    row["planning_time_s"] = {
                        k: v for k, v in m["planning_time_s"].items() if not isinstance(v, list)
                    }
                rows.setdefault(planner, {})[cls] = row
        overall = {
            planner: {k: m[k] for k in KEEP if k in m}
            for planner, m in (protocol.get("overall") or {}).items()
            if isinstance(m, dict)
        }
        out[name] = {"by_class": rows, "overall": overall}
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--command", required=True, help="the command that made the run")
    parser.add_argument("--note", default=None, help="a remark stored beside the figures")
    parser.add_argument(
        "--trials",
        type=Path,
        default=None,
        help="the run's trials.jsonl: add failures by the judge's finer cause",
    )
    args = parser.parse_args(argv)
    results = json.loads(args.results.read_text())
    payload = {
        "command": args.command,
        "config": results.get("config"),
        "protocols": summarise(results),
    }
    if args.trials is not None:
        payload["failure_details"] = failure_details(args.trials)
    if args.note:
        payload["note"] = args.note
    text = json.dumps(payload, indent=1).replace(json.dumps(str(Path.cwd()) + "/")[1:-1], "")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
