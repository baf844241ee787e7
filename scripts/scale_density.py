"""Copy a folder of generated objects with every density (and the recorded mass) multiplied
by a factor: the same shapes, heavier or lighter, for measuring how planners depend on mass::

    python scripts/scale_density.py data/heldout_s26 data/heldout_s26_x2 2
    python scripts/scale_density.py data/heldout_s32 data/heldout_s32_bt2 2 --classes basic,typical

``--classes`` scales only the objects of the named classes and leaves the others as they were.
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


def scale_folder(src: Path, dst: Path, factor: float, classes=None) -> int:
    """Write the scaled copy; return the number of objects scaled. ``classes``: only objects of
    these classes are scaled (all where None)."""
    if not factor > 0:
        raise SystemExit(f"factor {factor}: a positive number")
    manifest = src / "manifest.json"
    if not manifest.is_file():
        raise SystemExit(f"{src}: no manifest.json (a suctionkit objects generate folder?)")
    if dst.exists():
        raise SystemExit(f"{dst}: already exists; choose a new folder")
    data = json.loads(manifest.read_text())
    present = {obj.get("class") for obj in data["objects"]}
    if classes is not None:
        classes = set(classes)
        missing = sorted(classes - present)
        if missing:
            raise SystemExit(
                f"{manifest}: --classes {','.join(missing)} not in the folder "
                f"(it has {', '.join(sorted(map(str, present)))})"
            )
    chosen = [obj for obj in data["objects"] if classes is None or obj.get("class") in classes]
    for obj in chosen:
        if "density_kg_m3" not in obj:
            raise SystemExit(f"{manifest}: object {obj.get('name')!r} has no density_kg_m3")
    shutil.copytree(src, dst)
    for obj in chosen:
        obj["density_kg_m3"] = round(obj["density_kg_m3"] * factor, 1)
        if "mass_kg" in obj.get("computed", {}):
            obj["computed"]["mass_kg"] = round(obj["computed"]["mass_kg"] * factor, 5)
    data["density_scale"] = {"factor": factor, "source": str(src)}
    if classes is not None:
        data["density_scale"]["classes"] = sorted(classes)
    (dst / "manifest.json").write_text(json.dumps(data, indent=1) + "\n")
    return len(chosen)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("src", type=Path)
    parser.add_argument("dst", type=Path)
    parser.add_argument("factor", type=float)
    parser.add_argument(
        "--classes", help="comma-separated classes to scale (default: every object)"
    )
    args = parser.parse_args(argv)
    classes = None if args.classes is None else [c for c in args.classes.split(",") if c]
    n = scale_folder(args.src, args.dst, args.factor, classes)
    which = "" if classes is None else f" of {','.join(classes)}"
    print(f"wrote {args.dst}: {n} objects{which} with densities x {args.factor:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
