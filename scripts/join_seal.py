"""Copy a generated dataset with its ``seal`` field joined to another dataset's seal, datapoint
by datapoint: the labels of one contact model's wrench resistance where *both* contact models
say the cup seals::

    python scripts/join_seal.py data/dexnet3-image-c48-mass data/dexnet3-image-c48 \\
        data/dexnet3-image-c48-mass-sealand

The two datasets must hold the same datapoints: the same objects, poses, images and grasps,
which ``suctionkit dataset generate`` gives for one preset and crop whatever the contact model
(its grasp draws do not read the model). That is checked file by file on every field that
identifies a datapoint (``ALIGN_FIELDS``), and a mismatch is refused by file and field before
anything is written. The joined seal is ``base.seal & other.seal``; every other tensor is a hard
link to the base's file (no copy, no change), and the splits are the base's. ``config.json``
records both sources and the new seal and positive fractions under ``seal_join``. An existing
destination is never overwritten.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np

from suctionkit.dataset.layout import (
    CARD_NAME,
    CONFIG_NAME,
    NPZ_KEY,
    SPLITS_DIR,
    TENSORS_DIR,
    open_dataset,
    save_json,
    save_npz,
    tensor_path,
)

SEAL = "seal"
QUALITY = "robust_suction_wrench_resistance"
ALIGN_FIELDS = ("obj_labels", "pose_labels", "image_labels", "grasp_labels", "hand_poses")
"""Fields that identify a datapoint; they must be equal in the two datasets, file by file."""


def check_aligned(base, other, base_dir: Path, other_dir: Path) -> None:
    """Refuse (SystemExit naming the file and field) unless the datasets hold the same
    datapoints in the same files."""
    if base.datapoints_per_file != other.datapoints_per_file:
        raise SystemExit(
            f"{other_dir}: {other.num_datapoints} datapoints in {other.num_files} files, "
            f"{base_dir} has {base.num_datapoints} in {base.num_files}: not the same datapoints"
        )
    for name, ds, folder in ((SEAL, base, base_dir), (SEAL, other, other_dir)):
        if name not in ds.config.get("fields", {}):
            raise SystemExit(f"{folder}: no {name!r} field to join")
    fields = [f for f in ALIGN_FIELDS if f in base.config["fields"]]
    missing = [f for f in fields if f not in other.config["fields"]]
    if missing or not fields:
        raise SystemExit(f"{other_dir}: lacks {missing or list(ALIGN_FIELDS)}; cannot align")
    for k in range(base.num_files):
        for field in fields:
            if not np.array_equal(base.load(field, k), other.load(field, k)):
                raise SystemExit(
                    f"{tensor_path(other_dir, field, k)} differs from "
                    f"{tensor_path(base_dir, field, k)}: the datasets do not hold the same "
                    "datapoints (same preset, crop and objects?)"
                )


def join_seal(base_dir: Path, other_dir: Path, out: Path, threshold: float = 0.2) -> dict:
    """Write the joined dataset to ``out``; return its ``seal_join`` record."""
    if out.exists():
        raise SystemExit(f"{out}: already exists; choose a new folder")
    base, other = open_dataset(base_dir), open_dataset(other_dir)
    check_aligned(base, other, base_dir, other_dir)
    tmp = out.with_name(f".{out.name}.partial")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / TENSORS_DIR).mkdir(parents=True)
    counts = {"base_seal": 0, "other_seal": 0, "joined_seal": 0, "positive": 0, "total": 0}
    for k in range(base.num_files):
        a = base.load(SEAL, k) > 0
        b = other.load(SEAL, k) > 0
        joined = a & b
        save_npz(tensor_path(tmp, SEAL, k), {NPZ_KEY: joined.astype(base.load(SEAL, k).dtype)})
        quality = np.nan_to_num(base.load(QUALITY, k)) if QUALITY in base.config["fields"] else 1
        counts["base_seal"] += int(a.sum())
        counts["other_seal"] += int(b.sum())
        counts["joined_seal"] += int(joined.sum())
        counts["positive"] += int((joined & (quality > threshold)).sum())
        counts["total"] += int(a.size)
    for src in sorted((base_dir / TENSORS_DIR).iterdir()):
        if not src.name.startswith(f"{SEAL}_"):
            os.link(src, tmp / TENSORS_DIR / src.name)
    shutil.copytree(base_dir / SPLITS_DIR, tmp / SPLITS_DIR)
    if (base_dir / CARD_NAME).is_file():
        shutil.copy2(base_dir / CARD_NAME, tmp / CARD_NAME)
    n = max(counts["total"], 1)
    record = {
        "base": str(base_dir),
        "seal_source": str(other_dir),
        "rule": "seal = base.seal & seal_source.seal; every other field is the base's",
        "base_seal_fraction": counts["base_seal"] / n,
        "source_seal_fraction": counts["other_seal"] / n,
        "joined_seal_fraction": counts["joined_seal"] / n,
        f"positive_fraction_at_{threshold}": counts["positive"] / n,
        "command": "python scripts/join_seal.py " + " ".join(map(str, (base_dir, other_dir, out))),
    }
    config = dict(base.config)
    config["seal_join"] = record
    save_json(tmp / CONFIG_NAME, config)
    os.replace(tmp, out)
    return record


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("base", type=Path, help="the dataset whose fields are kept")
    parser.add_argument("seal_source", type=Path, help="the dataset whose seal is joined")
    parser.add_argument("out", type=Path)
    args = parser.parse_args(argv)
    record = join_seal(args.base, args.seal_source, args.out)
    json.dump(record, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
