"""Success and AP per planner, class and object family, pooled over validation runs.

Generated objects are named ``<family>_s<seed>_<index>`` (``suctionkit objects generate``), so a
family's trials can be pooled over several sets. Each run's ``trials.jsonl`` is read; a trial of
a test-set object (``fixtures/objects``, ``random_urdfs`` 900-999) is refused, as by
``suctionkit calibrate``: the test set is reported per class only, never per object or family::

    python scripts/per_family.py results/r23pc-heldout_s54_bt2 results/r23base-heldout_s54_bt2 \\
        --out per_family.json
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

FAMILY_NAME = re.compile(r"^(?P<family>.+)_s\d+_\d+$")
"""A generated object's name; the family is everything before ``_s<seed>_<index>``."""


def family_of(name: str) -> str:
    """The family of a generated object's name; a name of another form is its own family."""
    match = FAMILY_NAME.match(name)
    return match.group("family") if match else name


def read_trials(paths) -> list[dict]:
    """Every trial record of the runs (a run folder or its ``trials.jsonl``), checked to be of
    validation objects."""
    from evaluation.calibration import check_validation_object

    records = []
    for path in map(Path, paths):
        trials = path / "trials.jsonl" if path.is_dir() else path
        if not trials.is_file():
            raise SystemExit(f"{path}: no trials.jsonl (is it an evaluation's output folder?)")
        for line in trials.read_text().splitlines():
            if line.strip():
                record = json.loads(line)
                check_validation_object(record)
                records.append(record)
    if not records:
        raise SystemExit(f"no trials in {[str(p) for p in paths]}")
    return records


def summarise(records) -> dict:
    """``{planner: {class: {"all": row, family: row, ...}}}``; a row holds successes, trials,
    success percent and AP percent of the trials' predicted qualities (``None`` where every
    trial has one outcome)."""
    from evaluation.metrics import compute_average_precision

    groups: dict = {}
    for r in records:
        by_class = groups.setdefault(r["planner"], {}).setdefault(r["class"], {})
        for key in ("all", family_of(str(r["object"]))):
            q = r.get("quality")
            by_class.setdefault(key, []).append(
                (np.nan if q is None else float(q), bool(r["success"]))
            )
    out: dict = {}
    for planner, by_class in sorted(groups.items()):
        for cls, by_key in sorted(by_class.items()):
            for key, rows in sorted(by_key.items(), key=lambda kv: (kv[0] != "all", kv[0])):
                q = np.array([row[0] for row in rows])
                s = np.array([row[1] for row in rows])
                ap = compute_average_precision(q, s) if 0 < s.sum() < len(s) else float("nan")
                out.setdefault(planner, {}).setdefault(cls, {})[key] = {
                    "successes": int(s.sum()),
                    "trials": len(s),
                    "success_pct": round(100.0 * s.mean(), 2),
                    "ap_pct": None if np.isnan(ap) else round(100.0 * ap, 2),
                }
    return out


def format_table(summary: dict) -> str:
    lines = [f"{'planner':<20} {'class':<12} {'family':<22} {'trials':>6} {'success':>8} {'AP':>6}"]
    for planner, by_class in summary.items():
        for cls, by_key in by_class.items():
            for key, row in by_key.items():
                ap = "-" if row["ap_pct"] is None else f"{row['ap_pct']:.1f}"
                lines.append(
                    f"{planner:<20} {cls:<12} {key:<22} {row['trials']:>6} "
                    f"{row['success_pct']:>7.1f}% {ap:>6}"
                )
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="evaluation output folders")
    parser.add_argument("--out", type=Path, default=None, help="write the figures as JSON")
    args = parser.parse_args(argv)
    summary = summarise(read_trials(args.runs))
    print(format_table(summary))
    if args.out is not None:
        args.out.write_text(json.dumps(summary, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
