"""Median and range of object masses per class, for object sets (names, as ``suctionkit
evaluate --object-sets`` takes them) or folders: a property of the objects, read from their
meshes and manifests, never of any result::

    python scripts/set_masses.py typical data/heldout_s26 --json masses.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def masses(name: str) -> dict:
    """``{class: [mass_kg, ...]}`` of one object set or folder, loaded as ``suctionkit
    evaluate`` loads it (the manifest's masses or densities)."""
    from suctionkit.objects.sources import load_object_set

    objects = load_object_set(name)
    out: dict = {}
    for obj_name in objects.names:
        cls = objects.spec(obj_name).object_class
        out.setdefault(cls, []).append(float(objects.load(obj_name).mass_kg))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sets", nargs="+", metavar="SET_OR_FOLDER")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    table = {}
    for folder in args.sets:
        by_class = masses(folder)
        table[str(folder)] = {
            c: {
                "objects": len(m),
                "median_kg": round(float(np.median(m)), 4),
                "min_kg": round(min(m), 4),
                "max_kg": round(max(m), 4),
            }
            for c, m in sorted(by_class.items())
        }
        for c, row in table[str(folder)].items():
            print(
                f"{folder}  {c:12s} {row['objects']:3d} objects, median {row['median_kg']:.3f} kg "
                f"[{row['min_kg']:.3f}, {row['max_kg']:.3f}]"
            )
    if args.json:
        command = "python scripts/set_masses.py " + " ".join(sys.argv[1:] if argv is None else argv)
        args.json.write_text(json.dumps({"command": command, "masses": table}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
