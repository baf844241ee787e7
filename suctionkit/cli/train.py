"""``suctionkit train``: train a GQ-CNN on a tensor dataset (ours or the authors' layout).

Example::

    suctionkit train --dataset /data/dexnet3 --out runs/gqcnn-dn3 --epochs 8

Writes ``model.safetensors`` + ``model.json`` (the model card: architecture, normalisation, the
dataset's card and preset, this command, the seed, and image-wise / object-wise validation
metrics), ``metrics.csv``/``metrics.json`` per epoch, ``curves.png`` and ``pr.png``. Run the same
command again to resume after the last finished epoch (or with a larger ``--epochs`` to extend).
``--export PATH`` also copies the final checkpoint to ``PATH.safetensors`` + ``PATH.json``.
Needs the ``learn`` extra.
"""

from __future__ import annotations

import argparse
import logging
import shlex
import sys
from pathlib import Path

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--dataset", required=True, type=Path, help="tensor dataset folder")
    parser.add_argument("--out", required=True, type=Path, help="run folder (created; resumed)")
    parser.add_argument(
        "--architecture",
        default=None,
        help="network (default: the CPU-efficient gqcnn-cpu-of; gqcnn-3.0 is the paper's)",
    )
    parser.add_argument("--epochs", type=int, help="passes over the training data (default 10)")
    parser.add_argument(
        "--split",
        choices=("both", "image_wise", "object_wise"),
        help="validation split (default both: image-wise and object-wise from one run)",
    )
    parser.add_argument(
        "--threshold",
        type=float,
        help="label: seal and robust wrench resistance > THRESHOLD (default: the dataset's "
        "label_threshold)",
    )
    parser.add_argument(
        "--target",
        choices=("binary", "robustness"),
        help="what the loss fits: binary (default, the authors': the thresholded label) or "
        "robustness (the label's sample mean, so more robust grasps rank higher)",
    )
    parser.add_argument("--batch-size", type=int, help="default 64 (the authors')")
    parser.add_argument("--learning-rate", type=float, help="default 0.01 (the authors')")
    parser.add_argument("--seed", type=int, help="default 0")
    parser.add_argument(
        "--threads",
        type=int,
        help="torch threads (default: the CPUs this process may use; on a busy machine 1 is "
        "faster: measured 1,156 samples/s on 1 thread and 78 on 2 at load 5.5 on 2 cores)",
    )
    parser.add_argument(
        "--max-train", type=int, help="train on a random subset of this many datapoints"
    )
    parser.add_argument(
        "--max-val", type=int, help="validate on a random subset of this many per split"
    )
    parser.add_argument(
        "--noise",
        choices=("auto", "none", "paper", "carmine", "gp"),
        help="online depth noise (default auto: the evaluation sensor's on a noise-free "
        "dataset, none on a dataset whose images already carry noise)",
    )
    parser.add_argument("--no-noise", action="store_true", help="no online noise (= --noise none)")
    parser.add_argument(
        "--force-noise",
        action="store_true",
        help="allow online noise on a dataset that already has noise (noise twice)",
    )
    parser.add_argument(
        "--init-weights",
        metavar="MODEL",
        help="fine-tune: start from this checkpoint (a path, or a shipped model such as "
        "gqcnn-dn3) instead of random weights; --architecture defaults to its architecture",
    )
    parser.add_argument(
        "--ema-decay",
        type=float,
        metavar="D",
        help="export an exponential moving average of the weights (and batch-norm statistics), "
        "updated every step with decay D (for example 0.9998), instead of the last step's",
    )
    parser.add_argument("--no-symmetry", action="store_true", help="no online flips")
    parser.add_argument("--no-resume", action="store_true", help="refuse to reuse --out's state")
    parser.add_argument("--export", type=Path, help="also save the checkpoint as PATH.*")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from suctionkit.errors import ConfigError, MissingExtraError

    try:
        from suctionkit.learn import TrainConfig, load_model, save_model, train
    except MissingExtraError as exc:
        print(f"suctionkit train: {exc}", file=sys.stderr)
        return 2
    settings = {
        "architecture": args.architecture,
        "epochs": args.epochs,
        "split": args.split,
        "threshold": args.threshold,
        "target": args.target,
        "batch_size": args.batch_size,
        "learning_rate": args.learning_rate,
        "seed": args.seed,
        "num_threads": args.threads,
        "max_train_datapoints": args.max_train,
        "max_val_datapoints": args.max_val,
        "noise": args.noise,
        "init_weights": args.init_weights,
        "ema_decay": args.ema_decay,
    }
    settings = {k: v for k, v in settings.items() if v is not None}
    if args.init_weights is not None and args.architecture is None:
        from suctionkit.learn.checkpoint import checkpoint_paths, load_card
        from suctionkit.learn.training import resolve_init_weights

        try:
            stem = resolve_init_weights(args.init_weights)
            settings["architecture"] = load_card(checkpoint_paths(stem)[1])["architecture"]
        except ConfigError as exc:
            print(f"suctionkit train: {exc}", file=sys.stderr)
            return 2
    if args.no_noise:
        if args.noise not in (None, "none"):
            print("suctionkit train: --no-noise contradicts --noise " + args.noise, file=sys.stderr)
            return 2
        settings["noise"] = "none"
    if args.force_noise:
        settings["force_noise"] = True
    if args.no_symmetry:
        settings["symmetrize"] = False
    if not args.dataset.is_dir():
        print(f"suctionkit train: --dataset {args.dataset} is not a folder", file=sys.stderr)
        return 2
    if args.no_resume and (args.out / "state" / "state.json").exists():
        print(
            f"suctionkit train: --out {args.out} holds a run and --no-resume was given; choose "
            "another folder",
            file=sys.stderr,
        )
        return 2
    command = _command_line(args)
    try:
        config = TrainConfig(**settings)
        card = train(args.dataset, args.out, config, command=command, progress=not args.no_progress)
    except ConfigError as exc:
        print(f"suctionkit train: {exc}", file=sys.stderr)
        return 2
    if args.export:
        model, _ = load_model(args.out / "model")
        save_model(args.export, model, card)
    m = card["metrics"]
    for split in m["val_accuracy"]:
        print(
            f"{split}: val accuracy {m['val_accuracy'][split]:.4f}, "
            f"val AP {m['val_ap'][split]:.4f} ({m['val_count'][split]} datapoints)"
        )
    print(f"checkpoint: {Path(args.out) / 'model.safetensors'} (+ model.json)")
    return 0


def _command_line(args: argparse.Namespace) -> str:
    """The command as it would be typed, rebuilt from the parsed options (for the card)."""
    parts = ["suctionkit", "train"]
    for name in (
        "dataset",
        "out",
        "architecture",
        "epochs",
        "split",
        "threshold",
        "target",
        "batch_size",
        "learning_rate",
        "seed",
        "threads",
        "max_train",
        "max_val",
        "noise",
        "init_weights",
        "ema_decay",
        "export",
    ):
        value = getattr(args, name, None)
        if value is not None:
            parts += ["--" + name.replace("_", "-"), shlex.quote(str(value))]
    for name in ("no_noise", "force_noise", "no_symmetry", "no_resume", "no_progress"):
        if getattr(args, name, False):
            parts.append("--" + name.replace("_", "-"))
    return " ".join(parts)
