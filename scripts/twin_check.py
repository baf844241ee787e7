"""Is any object of these folders a scaled copy of a test mesh? The copy test of
``tests/test_training_objects.py`` (:mod:`suctionkit.objects.twins`) on folders of objects, for
a new set before it trains or tunes anything::

    python scripts/twin_check.py data/smooth_s83 --json margins.json

Each object's margin is the least, over the bundled test meshes, of the larger of its two
descriptor differences over their tolerances: below 1 the object is a copy. Exits 1 if any
object is one, naming it and the test mesh.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from suctionkit.objects.sources import load_object_set  # noqa: E402
from suctionkit.objects.twins import bundled_descriptors, copy_margin, shape_descriptor  # noqa: E402


def margins(folder, references) -> dict:
    """``{object: (margin, nearest test mesh)}`` of one folder."""
    objects = load_object_set(str(folder))
    out = {}
    for name in objects.names:
        descriptor = shape_descriptor(objects.load(name).trimesh)
        out[name] = min((copy_margin(descriptor, d), ref) for ref, d in references.items())
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="+", type=Path, metavar="FOLDER")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    references = bundled_descriptors()
    table, copies = {}, []
    for folder in args.folders:
        rows = margins(folder, references)
        values = [m for m, _ in rows.values()]
        table[str(folder)] = {
            "objects": len(rows),
            "least_margin": round(min(values), 2),
            "median_margin": round(float(np.median(values)), 2),
            "copies": {
                n: {"test_mesh": ref, "margin": round(m, 2)}
                for n, (m, ref) in rows.items()
                if m < 1
            },
        }
        row = table[str(folder)]
        copies += [
            f"{folder}/{n} copies {c['test_mesh']} (margin {c['margin']:.2f})"
            for n, c in row["copies"].items()
        ]
        print(f"{folder}: {row['objects']} objects, least margin {row['least_margin']:.2f}, "
              f"median {row['median_margin']:.2f}, {len(row['copies'])} copies")  # fmt: skip
    for line in copies:
        print(line)
    if args.json:
        command = "python scripts/twin_check.py " + " ".join(sys.argv[1:] if argv is None else argv)
        args.json.write_text(json.dumps({"command": command, "folders": table}, indent=1) + "\n")
    return 1 if copies else 0


if __name__ == "__main__":
    sys.exit(main())
