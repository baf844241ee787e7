"""Fit the contact model's *seal* to executed grasps: which cup's nominal seal best tells the
grasps the judge sealed from those it did not::

    python scripts/calibrate_seal.py results/r19base-heldout_s38_bt2/trials.jsonl ... \\
        --json docs/results/seal_calibration_round13.json \\
        --contact-model docs/results/seal_cup_round13.json

``suctionkit calibrate`` fits the whole model to the AP of Q against success. A failed seal is a
narrower question: the judge tests its own dense-ray, conforming-lip seal, and on the held-out
Adversarial objects most failures are that test's (``no_seal``, most with reason
``lip_shape``). This script reads the trials (validation objects only: a test-set object is
refused, as by ``suctionkit calibrate``), keeps the rows whose grasp reached the seal test
(success, ``no_seal`` or a drop; a collision ends a trial before it), moves each grasp along its
approach onto the mesh as the dataset labels do (``project_along_approach``), and computes the
nominal seal (roll 0) for every cup of a grid over ``num_vertices``, ``num_spring_samples``,
``max_stretch`` and ``height_m`` (the rest is the shipped cup). The cup with the highest
Matthews correlation between its seal and the judge's, pooled over all rows, is the best; ties
go to the earlier grid point. ``--contact-model FILE`` writes that cup as a contact-model file
for ``suctionkit dataset generate --seal-contact-model``. ``--grid NAME=V1,V2,...`` (repeatable)
replaces one axis of the default grid, for example ``--grid max_stretch=0.05,0.03,0.02``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

SEAL_TESTED = {"success", "no_seal", "dropped_lifting", "dropped_transport"}
"""Trial reasons of grasps that reached the judge's seal test."""
GRID = {
    "num_vertices": (8, 16),
    "num_spring_samples": (3,),
    "max_stretch": (0.2, 0.15, 0.1, 0.075, 0.05),
    "height_m": (0.01125, 0.02, 0.03, 0.04),
}
"""The default grid; the shipped cup (8, 3, 0.2, 0.01125) is its first point of each axis."""


def read_rows(paths) -> tuple[list[dict], dict]:
    """The seal-tested rows of the trials, with object-frame grasps, and the objects by key."""
    from evaluation.calibration import _load_object, check_validation_object
    from suctionkit.geometry import invert_transform

    cache: dict = {}
    rows = []
    for path in paths:
        for line in Path(path).read_text().splitlines():
            if not line.strip():
                continue
            rec = json.loads(line)
            check_validation_object(rec)
            if rec.get("grasp") is None or rec.get("reason") not in SEAL_TESTED:
                continue
            key, (obj, name, cls, _) = _load_object(rec, cache)
            pose = rec.get("T_world_object_given") or rec.get("T_world_object")
            T_inv = invert_transform(np.asarray(pose, dtype=np.float64))
            point = T_inv[:3, :3] @ np.asarray(rec["grasp"]["point"]) + T_inv[:3, 3]
            approach = T_inv[:3, :3] @ np.asarray(rec["grasp"]["approach"])
            rows.append(
                {
                    "key": key,
                    "class": cls,
                    "point": point,
                    "approach": approach,
                    "judge_sealed": rec["reason"] != "no_seal",
                }
            )
    if not rows:
        raise SystemExit(f"no grasp that reached the seal test in {list(map(str, paths))}")
    return rows, {k: v[0] for k, v in cache.items()}


def compute_row_seals(rows, objects, cup) -> np.ndarray:
    """(N,) bool: the cup's nominal seal (roll 0) of each row's grasp, projected onto the mesh."""
    from suctionkit.contact.seal import compute_seal
    from suctionkit.dataset.generate import project_along_approach
    from suctionkit.grasp import SuctionGrasps

    by_object = defaultdict(list)
    for i, row in enumerate(rows):
        by_object[row["key"]].append(i)
    sealed = np.zeros(len(rows), dtype=bool)
    for key, idx in by_object.items():
        obj = objects[key]
        grasps = SuctionGrasps.from_arrays(
            [rows[i]["point"] for i in idx], [rows[i]["approach"] for i in idx], frame="object"
        )
        sealed[idx] = compute_seal(obj, project_along_approach(obj, grasps), cup).sealed
    return sealed


def score(predicted: np.ndarray, judged: np.ndarray) -> dict:
    """Agreement of a predicted seal with the judge's: MCC, precision, recall, rates."""
    from sklearn.metrics import matthews_corrcoef

    tp = int(np.sum(predicted & judged))
    return {
        "n": int(len(judged)),
        "predicted_seal_rate": float(predicted.mean()),
        "judge_seal_rate": float(judged.mean()),
        "precision": tp / max(int(predicted.sum()), 1),
        "recall": tp / max(int(judged.sum()), 1),
        "mcc": float(matthews_corrcoef(judged, predicted)) if 0 < judged.mean() < 1 else 0.0,
    }


def calibrate_seal(paths, grid=None) -> dict:
    """Score every cup of ``grid`` (default :data:`GRID`) on the trials; return the record."""
    from dataclasses import replace

    from suctionkit.contact.model import ContactModel, load_contact_model

    grid = GRID if grid is None else grid
    rows, objects = read_rows(paths)
    judged = np.array([r["judge_sealed"] for r in rows])
    classes = np.array([r["class"] for r in rows])
    base = ContactModel().cup

    def evaluate(cup) -> dict:
        predicted = compute_row_seals(rows, objects, cup)
        entry = score(predicted, judged)
        entry["by_class"] = {
            c: score(predicted[classes == c], judged[classes == c]) for c in sorted(set(classes))
        }
        return entry

    names = list(grid)
    results = []
    for values in itertools.product(*(grid[n] for n in names)):
        params = dict(zip(names, values))
        results.append({"cup": params, **evaluate(replace(base, **params))})
    best = max(results, key=lambda r: r["mcc"])  # max keeps the first of equal scores
    label_cup = load_contact_model("docs/results/contact_model_cr48_labels.json").cup
    return {
        "what": "agreement of the contact model's nominal seal (roll 0, grasps projected onto "
        "the mesh) with the judge's seal test, on executed grasps of validation objects",
        "trials": [str(p) for p in paths],
        "rows": len(rows),
        "objects": len(objects),
        "grid": {n: list(v) for n, v in grid.items()},
        "shipped_default_cup": evaluate(base),
        "label_model_cup": evaluate(label_cup),
        "best": best,
        "results": results,
    }


def parse_grid(items) -> dict:
    """:data:`GRID` with the axes of ``items`` ("NAME=V1,V2,...") replaced."""
    grid = dict(GRID)
    for item in items:
        name, _, values = item.partition("=")
        if name not in GRID or not values:
            raise SystemExit(
                f"--grid {item!r}: use NAME=V1,V2,... with NAME one of {', '.join(GRID)}"
            )
        cast = int if name in ("num_vertices", "num_spring_samples") else float
        try:
            grid[name] = tuple(cast(v) for v in values.split(","))
        except ValueError:
            raise SystemExit(f"--grid {item!r}: {name} takes {cast.__name__} values") from None
    return grid


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("trials", nargs="+", type=Path, help="trials.jsonl files")
    parser.add_argument("--json", type=Path, required=True, help="write the whole grid here")
    parser.add_argument(
        "--contact-model", type=Path, help="write the best cup as a contact-model file here"
    )
    parser.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=V1,V2,...",
        help="replace one axis of the default grid (repeatable)",
    )
    args = parser.parse_args(argv)
    record = calibrate_seal(args.trials, grid=parse_grid(args.grid))
    record["command"] = "python scripts/calibrate_seal.py " + " ".join(
        [str(p) for p in args.trials]
        + [f"--grid {g}" for g in args.grid]
        + ["--json", str(args.json)]
        + (["--contact-model", str(args.contact_model)] if args.contact_model else [])
    )
    args.json.write_text(json.dumps(record, indent=1) + "\n")
    if args.contact_model:
        model = {
            "command": record["command"],
            "note": f"the seal cup chosen by {args.json}: the best Matthews correlation with the "
            "judge's seal; read by --seal-contact-model (or --contact-model) as a calibration",
            "best": {"contact_model": {"cup": record["best"]["cup"]}},
        }
        args.contact_model.write_text(json.dumps(model, indent=1) + "\n")
    for name in ("shipped_default_cup", "label_model_cup", "best"):
        r = record[name]
        print(
            f"{name:20s} {json.dumps(r.get('cup', ''))} MCC {r['mcc']:.3f} precision "
            f"{r['precision']:.3f} recall {r['recall']:.3f} (predicted "
            f"{r['predicted_seal_rate']:.3f}, judge {r['judge_seal_rate']:.3f}, n {r['n']})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
