"""Choose planarity_centroid's planarity threshold on VALIDATION objects, never on the test set.

The validation objects are generated with a seed other than the bundled set's 0 (the bundled
``fixtures/objects`` are the test set)::

    suctionkit objects generate --seed 2 --count 40 --classes basic,typical --out /tmp/val_seed2
    python scripts/tune_planarity_centroid.py /tmp/val_seed2

Runs the novel-object protocol (default sensor and execution noise) with each threshold and
prints the success rate per class; the default is the threshold with the highest success over
all validation trials (ties: the smaller threshold). Writes the table as JSON (``--json``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

# `python scripts/x.py` puts scripts/ first on sys.path; nothing there shadows a package, but
# keep the repository root importable when run from elsewhere.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from evaluation.config import EvaluationConfig  # noqa: E402
from evaluation.runner import run_evaluation  # noqa: E402
from suctionkit.errors import ObjectSetError  # noqa: E402
from suctionkit.objects.folder import read_validation_manifest  # noqa: E402

THRESHOLDS_MM = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("objects", help="folder of generated validation objects (seed != 0)")
    parser.add_argument("--trials", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0, help="trial seed")
    parser.add_argument("--thresholds-mm", default=",".join(map(str, THRESHOLDS_MM)))
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    try:
        manifest = read_validation_manifest(args.objects)
    except ObjectSetError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rows = []
    for t_mm in (float(x) for x in args.thresholds_mm.split(",")):
        config = EvaluationConfig(
            planners=("planarity_centroid",),
            object_sets=(str(Path(args.objects).resolve()),),
            trials=args.trials,
            seed=args.seed,
            planner_params={"planarity_centroid": {"planarity_threshold_m": t_mm * 1e-3}},
        )
        with tempfile.TemporaryDirectory() as out:
            records = run_evaluation(config, out, workers=args.workers)
        by_class: dict[str, list[bool]] = {}
        for r in records:
            by_class.setdefault(r["class"], []).append(bool(r["success"]))
        row = {"threshold_mm": t_mm, "trials": len(records),
               "success": sum(r["success"] for r in records) / len(records)}  # fmt: skip
        row.update({c: sum(v) / len(v) for c, v in sorted(by_class.items())})
        rows.append(row)
        cells = "  ".join(f"{c} {row[c]:.2f}" for c in sorted(by_class))
        print(f"{t_mm:4.1f} mm  all {row['success']:.3f}  {cells}  ({len(records)} trials)",
              flush=True)  # fmt: skip
    best = max(rows, key=lambda r: (r["success"], -r["threshold_mm"]))
    print(f"best: {best['threshold_mm']} mm (success {best['success']:.3f})")
    if args.json:
        args.json.write_text(json.dumps({"objects": str(args.objects), "seed_of_objects":
                                         manifest.get("seed"), "trials": args.trials,
                                         "rows": rows, "best_mm": best["threshold_mm"]},
                                        indent=1) + "\n")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
