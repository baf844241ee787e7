"""Write the headline figures of an evaluation's ``results.json`` as a small JSON for ``docs/``.

Keeps, per protocol, planner and class: trials, success rate with its interval, AP, Spearman,
accuracy, median planning time and the outcome reasons; drops the curves. The command that
produced the run is recorded beside the figures::

    python scripts/summarise_results.py results/main/results.json \\
        docs/results/main_job.json --command "suctionkit evaluate --out results/main"
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

KEEP = ("trials", "attempts", "success_rate", "ap", "spearman", "accuracy", "reasons")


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
    args = parser.parse_args(argv)
    results = json.loads(args.results.read_text())
    payload = {
        "command": args.command,
        "config": results.get("config"),
        "protocols": summarise(results),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(payload, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
