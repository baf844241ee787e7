"""``suctionkit analyze``: score a GQ-CNN checkpoint on a tensor dataset.

Example::

    suctionkit analyze --weights fixtures/models/gqcnn-dn3 --dataset data/mine --split object_wise

Prints accuracy, average precision, the positive rate and the always-negative accuracy overall
and per object class, and writes ``analysis.json`` (also per object, and the calibration
table), ``pr.png`` and ``calibration.png`` into ``--out``. The dataset may be one of ours or in
the authors' layout. ``--weights`` also takes a shipped model's name (``gqcnn-dn3``). Needs the
``learn`` extra.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

SPLIT_CHOICES = ("all", "image_wise", "object_wise")  # suctionkit.learn.analysis.ANALYSIS_SPLITS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--weights",
        required=True,
        help="checkpoint NAME.safetensors, NAME.json or NAME, or a shipped model's name",
    )
    parser.add_argument("--dataset", required=True, type=Path, help="tensor dataset folder")
    parser.add_argument(
        "--split",
        choices=SPLIT_CHOICES,
        default="all",
        help="all datapoints (default), or the val part of the image_wise or object_wise split",
    )
    parser.add_argument(
        "--out",
        type=Path,
        help="folder for analysis.json, pr.png and calibration.png (default "
        "runs/analyze/<weights name>-<split>)",
    )
    parser.add_argument(
        "--threshold",
        type=float,
        help="label: seal and robust wrench resistance > THRESHOLD (default: the checkpoint's "
        "training threshold)",
    )
    parser.add_argument("--threads", type=int, help="torch threads (default: torch's)")


def run(args: argparse.Namespace) -> int:
    from suctionkit.errors import ConfigError, MissingExtraError

    try:
        import torch

        from suctionkit.learn import SHIPPED_MODELS, shipped_model_path
        from suctionkit.learn.analysis import analyze_model, save_analysis
    except (MissingExtraError, ImportError) as exc:
        print(f"suctionkit analyze: {exc}", file=sys.stderr)
        return 2
    if args.threads:
        torch.set_num_threads(args.threads)
    weights = Path(args.weights)
    if args.weights in SHIPPED_MODELS and not weights.exists():
        weights = shipped_model_path(args.weights)
    if not args.dataset.is_dir():
        print(f"suctionkit analyze: --dataset {args.dataset} is not a folder", file=sys.stderr)
        return 2
    try:
        result = analyze_model(weights, args.dataset, split=args.split, threshold=args.threshold)
    except ConfigError as exc:
        print(f"suctionkit analyze: {exc}", file=sys.stderr)
        return 2
    out = args.out or Path("runs") / "analyze" / f"{weights.with_suffix('').name}-{args.split}"
    paths = save_analysis(result, out)
    print(
        f"{result['weights']} on {result['dataset']} ({args.split}, label threshold "
        f"{result['threshold']:g} from the {result['threshold_source']})"
    )
    print(f"{'group':24} {'count':>7} {'accuracy':>8} {'AP':>6} {'positive':>8} {'always-neg':>10}")
    rows = [("all", result["overall"])] + [
        (f"class {name}", m) for name, m in result["per_class"].items()
    ]
    for name, m in rows:
        ap = "-" if m.get("ap") is None else f"{m['ap']:.4f}"
        print(
            f"{name[:24]:24} {m['count']:7d} {m['accuracy']:8.4f} {ap:>6} "
            f"{m['positive_rate']:8.4f} {m['always_negative_accuracy']:10.4f}"
        )
    overall = result["overall"]
    ap = "undefined (one class only)" if overall.get("ap") is None else f"{overall['ap']:.4f}"
    print(
        f"AP {ap}, calibration error (ECE) {overall['calibration']['ece']:.4f}, "
        f"{len(result['per_object'])} objects in analysis.json"
    )
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
