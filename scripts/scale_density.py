"""Copy a folder of generated objects with every density (and the recorded mass) multiplied
by a factor: the same shapes, heavier or lighter, for measuring how planners depend on mass::

    python scripts/scale_density.py data/heldout_s26 data/heldout_s26_x2 2

The meshes are copied unchanged; only ``manifest.json`` changes, and it says so in its
``density_scale`` key. A folder whose objects carry masses instead of densities is refused by
name, and an existing destination is never overwritten.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path


def scale_folder(src: Path, dst: Path, factor: float) -> int:
    """Write the scaled copy; return the number of objects."""
    if not factor > 0:
        raise SystemExit(f"factor {factor}: a positive number")
    manifest = src / "manifest.json"
    if not manifest.is_file():
        raise SystemExit(f"{src}: no manifest.json (a suctionkit objects generate folder?)")
    if dst.exists():
        raise SystemExit(f"{dst}: already exists; choose a new folder")
    data = json.loads(manifest.read_text())
    for obj in data["objects"]:
        if "density_kg_m3" not in obj:
            raise SystemExit(f"{manifest}: object {obj.get('name')!r} has no density_kg_m3")
    shutil.copytree(src, dst)
    for obj in data["objects"]:
        obj["density_kg_m3"] = round(obj["density_kg_m3"] * factor, 1)
        if "mass_kg" in obj.get("computed", {}):
            obj["computed"]["mass_kg"] = round(obj["computed"]["mass_kg"] * factor, 5)
    data["density_scale"] = {"factor": factor, "source": str(src)}
    (dst / "manifest.json").write_text(json.dumps(data, indent=1) + "\n")
    return len(data["objects"])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("src", type=Path)
    parser.add_argument("dst", type=Path)
    parser.add_argument("factor", type=float)
    args = parser.parse_args(argv)
    n = scale_folder(args.src, args.dst, args.factor)
    print(f"wrote {n} objects to {args.dst} (densities x {args.factor:g})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
