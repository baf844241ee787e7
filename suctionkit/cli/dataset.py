"""``suctionkit dataset``: generate a Dex-Net 3.0 dataset, describe it, look at it.

Examples
--------
::

    suctionkit dataset generate --objects my_meshes --out data/mine --grasps-per-object 200 \\
        --stable-poses 2 --images-per-pose 2 --seed 1
    suctionkit dataset generate --preset dexnet3 --out data/dexnet3 --workers 2
    suctionkit dataset generate --preset dexnet3 --out data/dexnet3 --backend ray --address auto
    suctionkit dataset generate --preset dexnet3 --out data/dexnet3 --resume
    suctionkit dataset info data/dexnet3
    suctionkit dataset show data/dexnet3 --out grid.png

The bundled ``fixtures/objects`` and pybullet's ``random_urdfs`` 900-999 are test objects: the
presets never use them, and a folder given with ``--objects`` should not hold them either.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from suctionkit.cli.objectargs import add_repair_argument, object_folder, positive_int
    from suctionkit.dataset.generate import GRASP_SOURCES, NOISE_MODELS, SCENES
    from suctionkit.dataset.presets import PRESETS

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.description = __doc__
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    gen = sub.add_parser("generate", help="generate a dataset from meshes or a preset")
    src = gen.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--objects",
        type=object_folder,
        metavar="DIR",
        help="a folder of meshes (obj, stl, ply, glb/gltf, off); see `suctionkit objects list DIR`",
    )
    src.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        help="a named configuration with its training and validation objects",
    )
    gen.add_argument("--out", required=True, metavar="DIR", help="output folder (new or empty)")
    gen.add_argument("--grasps-per-object", type=positive_int, metavar="N")
    gen.add_argument(
        "--stable-poses",
        type=positive_int,
        metavar="P",
        help="most probable stable poses per object",
    )
    gen.add_argument("--images-per-pose", type=positive_int, metavar="K")
    gen.add_argument(
        "--crop-px",
        type=positive_int,
        metavar="PX",
        help="side of the image crop each 32 px thumbnail is resampled from (default 96, the "
        "paper's; a network's architecture names the crop it reads, e.g. gqcnn-cpu-of-c48)",
    )
    gen.add_argument("--seed", type=int, default=None, metavar="S")
    gen.add_argument(
        "--noise",
        choices=NOISE_MODELS,
        default=None,
        help="depth noise at generation: none (the default for mesh grasps: noise "
        "is added in training), paper, or a sensor preset (carmine, gp)",
    )
    gen.add_argument(
        "--grasp-source",
        choices=GRASP_SOURCES,
        default=None,
        help="mesh: the paper's surface grasps (default); image: each image's own "
        "grasps, drawn as the image planners draw their candidates",
    )
    gen.add_argument(
        "--grasps-per-image",
        type=positive_int,
        metavar="N",
        help="grasps drawn per image with --grasp-source image (default 60)",
    )
    gen.add_argument(
        "--scene",
        choices=SCENES,
        default=None,
        help="single: one object per image (default); heap: objects settled in "
        "a bin, each image's grasps labelled on the object they touch (needs "
        "--grasp-source image)",
    )
    gen.add_argument(
        "--heaps", type=positive_int, metavar="N", help="heaps with --scene heap (default 100)"
    )
    gen.add_argument(
        "--objects-per-heap",
        type=positive_int,
        metavar="K",
        help="most objects in a heap (default 6)",
    )
    gen.add_argument(
        "--min-objects-per-heap",
        type=positive_int,
        metavar="K",
        help="fewest objects in a heap (default: --objects-per-heap)",
    )
    gen.add_argument(
        "--images-per-heap", type=positive_int, metavar="N", help="images per heap (default 10)"
    )
    gen.add_argument(
        "--bin-config",
        type=Path,
        default=None,
        metavar="FILE",
        help="the bin as a JSON of suctionkit.heap.BinConfig fields (default: the "
        "bin protocol's bin)",
    )
    gen.add_argument(
        "--target-mass",
        type=_target_mass,
        default=None,
        metavar="KG|object",
        help="mass of the target wrench: kilograms (the authors' 1) or 'object' "
        "(each object's own; the default, the calibrated contact model's)",
    )
    gen.add_argument(
        "--threshold",
        type=float,
        default=None,
        help="the binary label threshold stored for training (default 0.2)",
    )
    gen.add_argument(
        "--contact-model",
        type=Path,
        default=None,
        metavar="FILE",
        help="label with this contact model: a calibration.json of `suctionkit "
        "calibrate` (its best parameters) or a plain contact-model JSON "
        "(docs/calibration.md)",
    )
    gen.add_argument(
        "--seal-contact-model",
        type=Path,
        default=None,
        metavar="FILE",
        help="a second contact model (same formats as --contact-model) whose cup must seal "
        "too: the stored seal is both models' seal; nothing else changes",
    )
    gen.add_argument(
        "--footprint-input",
        action="store_true",
        help="also store footprint_rms_m, the cup footprint's planarity under the evaluation "
        "sensor's noise (the gqcnn-cpu-of-cr48-fp pose input); nothing else changes",
    )
    gen.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1, metavar="W")
    gen.add_argument("--backend", choices=("local", "ray"), default="local")
    gen.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="Ray cluster address (with --backend ray; default: a local runtime)",
    )
    gen.add_argument("--resume", action="store_true", help="continue an interrupted run")
    gen.add_argument("--no-progress", action="store_true", help="no progress bar")
    gen.add_argument(
        "--objects-cache",
        metavar="DIR",
        default=None,
        help="where a preset's generated objects are written (default OUT/objects)",
    )
    add_repair_argument(gen)

    info = sub.add_parser("info", help="counts and label histogram of a dataset")
    info.add_argument("dataset", metavar="DIR")
    show = sub.add_parser("show", help="a grid of positive and negative thumbnails")
    show.add_argument("dataset", metavar="DIR")
    show.add_argument("--out", required=True, metavar="PNG")
    show.add_argument(
        "--count", type=positive_int, default=16, help="thumbnails per class (default 16)"
    )
    show.add_argument("--seed", type=int, default=0)
    show.add_argument("--threshold", type=float, default=None)


def _target_mass(text: str):
    if text == "object":
        return text
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(
            f"--target-mass {text!r}: give a positive number of kilograms or 'object'"
        )
    return value


def _load_bin_config(path: Path) -> dict:
    import json

    from suctionkit.errors import ConfigError
    from suctionkit.heap import BinConfig

    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(f"--bin-config {path}: cannot read a JSON object ({exc})") from None
    return BinConfig.from_dict(data).to_dict()


def run(args) -> int:
    from suctionkit.errors import SuctionKitError

    try:
        return {"generate": _generate, "info": _info, "show": _show}[args.action](args)
    except SuctionKitError as exc:
        print(f"suctionkit dataset {args.action}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted; finished tasks are kept: rerun with --resume", file=sys.stderr)
        return 130


def _generate(args) -> int:
    from tqdm import tqdm

    from suctionkit.dataset import DatasetConfig, generate_dataset
    from suctionkit.dataset.presets import build_preset_objects, get_preset
    from suctionkit.objects import load_object_folder
    from suctionkit.objects.folder import refuse_held_out

    out = Path(args.out).expanduser().resolve()
    val_names = None
    card = {
        "command": "suctionkit dataset " + shlex.join(sys.argv[2:])
        if sys.argv[1:2] == ["dataset"]
        else shlex.join(["suctionkit", *sys.argv[1:]])
    }
    if args.preset:
        preset = get_preset(args.preset)
        config = preset.config
        cache = Path(args.objects_cache or out.parent / f"{out.name}-objects")
        print(f"preparing the {preset.name} objects in {cache} ...", file=sys.stderr)
        specs, val_names = build_preset_objects(preset, cache, args.repair)
        card |= {
            "preset": preset.name,
            "description": preset.description,
            "val_objects_rule": "the preset's validation objects (generated with their "
            "own seed, and random_urdfs 800-899)",
        }
        skipped = []
    else:
        config = DatasetConfig()
        refuse_held_out(args.objects, "a dataset (training data)")
        objects = load_object_folder(args.objects, repair=args.repair)
        specs = list(objects)
        skipped = list(objects.skipped)
        for file, reason in skipped:
            print(f"warning: skipping {file}: {reason}", file=sys.stderr)
    changes = {
        "grasps_per_object": args.grasps_per_object,
        "stable_poses": args.stable_poses,
        "images_per_pose": args.images_per_pose,
        "crop_px": args.crop_px,
        "seed": args.seed,
        "noise": args.noise,
        "grasp_source": args.grasp_source,
        "grasps_per_image": args.grasps_per_image,
        "label_threshold": args.threshold,
        "scene": args.scene,
        "heaps": args.heaps,
        "objects_per_heap": args.objects_per_heap,
        "min_objects_per_heap": args.min_objects_per_heap,
        "images_per_heap": args.images_per_heap,
        "target_mass_kg": args.target_mass,
    }
    if args.bin_config is not None:
        changes["bin"] = _load_bin_config(args.bin_config)
    if args.scene == "heap" and args.grasp_source is None:  # a heap's grasps come from images
        changes["grasp_source"] = "image"
    if args.contact_model is not None:
        from suctionkit.contact.model import load_contact_model

        changes["contact_model"] = load_contact_model(args.contact_model).to_dict()
    if args.seal_contact_model is not None:
        from suctionkit.contact.model import load_contact_model

        changes["seal_contact_model"] = load_contact_model(args.seal_contact_model).to_dict()
    if args.footprint_input:
        changes["footprint_input"] = True
    config = config.replace(**{k: v for k, v in changes.items() if v is not None})
    total = config.heaps if config.scene == "heap" else len(specs) * config.stable_poses
    bar = tqdm(total=total, unit="task", disable=args.no_progress, file=sys.stderr, desc="dataset")

    def progress(done: int, _total: int) -> None:
        bar.n = done
        bar.refresh()

    start = time.perf_counter()
    summary = generate_dataset(
        specs,
        out,
        config,
        workers=args.workers,
        backend=args.backend,
        address=args.address,
        resume=args.resume,
        val_objects=val_names,
        progress=progress,
        card_extra=card | ({"skipped_files": skipped} if skipped else {}),
    )
    bar.close()
    seconds = time.perf_counter() - start
    for name, reason in summary.skipped_objects.items():
        print(f"warning: skipped object {name}: {reason}", file=sys.stderr)
    rate = summary.num_datapoints / seconds if seconds > 0 else float("nan")
    print(
        f"{out}: {summary.num_datapoints:,} datapoints from {len(specs)} objects, positive "
        f"fraction {summary.positive_fraction:.3f} (seal and RWR > {config.label_threshold}), "
        f"{seconds:.1f} s ({rate:,.0f} datapoints/s; {summary.tasks_run} tasks run, "
        f"{summary.tasks_skipped_resume} already done)"
    )
    return 0


def _info(args) -> int:
    import numpy as np

    from suctionkit.dataset import open_dataset

    ds = open_dataset(args.dataset)
    print(f"{ds.root}: {ds.num_datapoints:,} datapoints in {ds.num_files} files")
    for name in ds.fields:
        spec = ds.config.get("fields", {}).get(name, {})
        print(f"  {name}: {spec.get('dtype', '?')}")
    for split in ds.split_names:
        train, val = ds.split(split)
        print(f"  split {split}: {len(train):,} train / {len(val):,} val")
    if "robust_suction_wrench_resistance" in ds.fields:
        rwr = ds.load_field("robust_suction_wrench_resistance")
        seal = ds.load_field("seal").astype(bool) if "seal" in ds.fields else rwr > 0
        threshold = ds.config.get("label_threshold", 0.2)
        print(
            f"  seal fraction {seal.mean():.3f}; positive fraction "
            f"{np.mean(seal & (rwr > threshold)):.3f} at threshold {threshold}"
        )
        counts, edges = np.histogram(rwr[seal], bins=10, range=(0, 1))
        peak = max(counts.max(), 1)
        print("  robust wrench resistance of sealed datapoints:")
        for c, lo in zip(counts, edges[:-1]):
            print(f"    {lo:.1f}-{lo + 0.1:.1f} {c:>9,} {'#' * int(40 * c / peak)}")
    if "obj_labels" in ds.fields:
        print(f"  objects: {len(np.unique(ds.load_field('obj_labels')))}")
    return 0


def _show(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from suctionkit.dataset import open_dataset
    from suctionkit.dataset.layout import DatasetError

    ds = open_dataset(args.dataset)
    rwr = ds.load_field("robust_suction_wrench_resistance")
    seal = ds.load_field("seal").astype(bool) if "seal" in ds.fields else rwr > 0
    threshold = (
        args.threshold if args.threshold is not None else ds.config.get("label_threshold", 0.2)
    )
    label = seal & (rwr > threshold)
    rng = np.random.default_rng(args.seed)
    picks = {}
    for value, title in ((True, "positive"), (False, "negative")):
        pool = np.flatnonzero(label == value)
        if len(pool) == 0:
            raise DatasetError(f"{ds.root}: no {title} datapoints at threshold {threshold}")
        picks[title] = np.sort(rng.choice(pool, size=min(args.count, len(pool)), replace=False))
    cols = int(np.ceil(np.sqrt(args.count)))
    rows = int(np.ceil(args.count / cols))
    fig = plt.figure(figsize=(2 * 1.5 * cols + 0.6, 1.6 * rows + 0.9))
    panels = fig.subfigures(1, 2, wspace=0.05)
    poses = ds.load_field("hand_poses")
    for panel, (title, idx) in zip(panels, picks.items()):
        panel.suptitle(
            f"{title}: seal and RWR > {threshold}"
            if title == "positive"
            else f"{title}: no seal or RWR <= {threshold}",
            fontsize=9,
        )
        axes = panel.subplots(rows, cols, squeeze=False)
        for ax in axes.ravel():
            ax.axis("off")
        files, local = ds.locate(idx)
        for j, (f, i, g) in enumerate(zip(files, local, idx)):
            im = ds.load("depth_ims_tf_table", int(f))[int(i), ..., 0]
            ax = axes[j // cols, j % cols]
            ax.imshow(im, cmap="viridis")
            ax.plot([im.shape[1] / 2 - 0.5], [im.shape[0] / 2 - 0.5], "r+", ms=6)
            ax.set_title(
                f"{rwr[g]:.2f}{'' if seal[g] else ' no seal'} {np.rad2deg(poses[g, 4]):.0f}°",
                fontsize=7,
            )
    fig.text(
        0.5,
        0.005,
        f"{ds.root.name}: depth thumbnails (approach down the middle column), "
        "robust wrench resistance and approach angle",
        ha="center",
        fontsize=8,
    )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    print(f"wrote {out}")
    return 0
