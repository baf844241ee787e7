"""``suctionkit objects``: generate object sets, list them, show one object.

Examples
--------
::

    suctionkit objects generate                          # rebuild fixtures/objects (seed 0)
    suctionkit objects generate --seed 7 --count 200 --out data/objects/train
    suctionkit objects generate --seed 8 --count 50 --classes typical,adversarial --out val
    suctionkit objects generate --seed 26 --count 75 --families held-out --out data/heldout_s26
    suctionkit objects list adversarial
    suctionkit objects list path/to/my_meshes --repair hull
    suctionkit objects show mug
    suctionkit objects show path/to/my_meshes shoe

The bundled ``fixtures/objects`` (seed 0) are the **test** set: generate objects with other
seeds for training and validation. ``--families held-out`` draws validation objects from
families that no dataset uses (``suctionkit.objects.heldout``): a score on them is a score on
shapes that are new to every network, as the test set's are.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _names(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from suctionkit.cli.objectargs import add_repair_argument, positive_int
    from suctionkit.objects.catalog import FAMILY_SETS
    from suctionkit.objects.classes import OBJECT_CLASSES

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.description = __doc__
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    gen = sub.add_parser(
        "generate",
        help="write an object set: the bundled one (seed 0), or --count new objects",
        description="Without --count: the bundled objects (seed 0 rebuilds fixtures/objects "
        "byte for byte). With --count: new objects of the training families "
        "(suctionkit.objects.novel), none of which is in the bundled test set, for training "
        "and validation.",
    )
    gen.add_argument("--seed", type=int, default=0, help="seed of the parameter draws (0)")
    gen.add_argument("--count", type=positive_int, default=None, metavar="N",
                     help="generate N new objects of the training families")  # fmt: skip
    gen.add_argument("--classes", type=_names, default=OBJECT_CLASSES, metavar="A,B",
                     help=f"with --count: classes to draw from, in turn "
                     f"(default {','.join(OBJECT_CLASSES)})")  # fmt: skip
    gen.add_argument("--families", choices=FAMILY_SETS,
                     default="training",
                     help="with --count: the training families (default), the household ones "
                     "(open containers, rounded solids: suctionkit.objects.household), or the "
                     "held-out ones, validation objects of shapes no network trains on "
                     "(suctionkit.objects.heldout; held-out-curved: smooth lobed Adversarial "
                     "solids, suctionkit.objects.heldout_curved; held-out-smooth: light smooth "
                     "convex Adversarial pebbles, suctionkit.objects.heldout_smooth)")  # fmt: skip
    gen.add_argument("--out", type=Path, default=None, metavar="DIR",
                     help="output folder (default fixtures/objects without --count; "
                     "required with it)")  # fmt: skip
    gen.add_argument("--only", type=_names, default=None, metavar="A,B",
                     help="generate only these objects")  # fmt: skip
    gen.add_argument("--contact-sheet", type=Path, default=None, metavar="PNG",
                     help="also draw every object into this PNG")  # fmt: skip
    for name, help_text in (
        ("list", "list the objects of a set or folder with class, size, mass and repairs"),
        ("show", "show one object: source, class, size, mass, volume, poses, repairs"),
    ):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument(
            "source",
            nargs="?" if name == "list" else None,
            default="all",
            metavar="SET_OR_DIR" if name == "list" else "SET_OR_DIR_OR_NAME",
            help="basic, typical, adversarial, all (default), pybullet, or a folder of meshes"
            + ("; or just an object name" if name == "show" else ""),
        )
        if name == "show":
            p.add_argument("name", nargs="?", default=None, help="object name in SET_OR_DIR")
        add_repair_argument(p)


def run(args: argparse.Namespace) -> int:
    from suctionkit.errors import SuctionKitError

    try:
        return {"generate": _generate, "list": _list, "show": _show}[args.action](args)
    except SuctionKitError as exc:
        print(f"suctionkit objects {args.action}: error: {exc}", file=sys.stderr)
        return 2


def _generate(args) -> int:
    from suctionkit.objects.classes import BUNDLED_ROOT, OBJECT_CLASSES
    from suctionkit.objects.writing import generate_objects

    if args.count is not None and args.out is None:
        print(
            "suctionkit objects generate: error: --count needs --out DIR (the bundled "
            "fixtures/objects are only rebuilt without --count)",
            file=sys.stderr,
        )
        return 2
    if args.count is None and args.families != "training":
        print(
            "suctionkit objects generate: error: --families needs --count N (the bundled "
            "objects are the test set's own families)",
            file=sys.stderr,
        )
        return 2
    out = args.out if args.out is not None else BUNDLED_ROOT
    manifest, objects = generate_objects(
        out, seed=args.seed, names=args.only, count=args.count, classes=args.classes,
        families=args.families,
    )  # fmt: skip
    counts = {c: sum(e["class"] == c for e in manifest["objects"]) for c in OBJECT_CLASSES}
    print(f"wrote {len(objects)} objects to {out} ({counts})")
    if args.contact_sheet is not None:
        from suctionkit.objects.contact_sheet import save_contact_sheet

        classes = {e["name"]: e["class"] for e in manifest["objects"]}
        title = (
            None if args.count is None
            else f"suctionkit {args.families} objects, seed {args.seed}"
        )  # fmt: skip
        save_contact_sheet(objects, classes, args.contact_sheet, title=title)
        print(f"wrote contact sheet {args.contact_sheet}")
    return 0


def _row(spec, obj) -> list[str]:
    ext = "x".join(str(int(round(1000 * e))) for e in obj.extents)
    return [
        spec.name,
        spec.object_class,
        ext,
        f"{1000 * obj.mass_kg:.0f}",
        str(obj.num_faces),
        "; ".join(obj.repairs) or "-",
    ]


def _list(args) -> int:
    from suctionkit.errors import MeshError
    from suctionkit.objects import load_object_set

    oset = load_object_set(args.source, repair=args.repair)
    rows, refused = [], []
    for spec in oset:
        try:
            rows.append(_row(spec, spec.load()))
        except MeshError as exc:
            refused.append((spec.name, str(exc)))
    header = ["name", "class", "size mm", "mass g", "faces", "repairs"]
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header) - 1)]
    for row in [header, *rows]:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)) + "  " + row[-1])
    counts = {c: sum(r[1] == c for r in rows) for c in oset.classes}
    print(f"\n{len(rows)} objects ({', '.join(f'{c}: {n}' for c, n in counts.items())})")
    for name, reason in refused:
        print(f"refused {name}: {reason}")
    for file, reason in oset.skipped:
        print(f"skipped {file}: {reason}")
    return 0


def _show(args) -> int:
    import numpy as np

    from suctionkit.objects import load_object_set
    from suctionkit.objects.sources import find_spec

    if args.name is None:
        spec = find_spec(args.source, repair=args.repair)
    else:
        spec = load_object_set(args.source, repair=args.repair).spec(args.name)
    obj = spec.load()
    mesh = obj.trimesh
    lines = [
        ("name", spec.name),
        ("class", spec.object_class),
        ("source", str(spec.path)),
        ("size", " x ".join(f"{1000 * e:.1f}" for e in obj.extents) + " mm"),
        ("mass", f"{1000 * obj.mass_kg:.1f} g"),
        ("volume", f"{1e6 * mesh.volume:.2f} cm^3"),
        ("centre of mass", np.array2string(1000 * obj.center_of_mass, precision=2) + " mm"),
        ("faces", f"{obj.num_faces} (closed: {mesh.is_watertight and mesh.volume > 0})"),
        (
            "stable poses",
            f"{len(obj.stable_poses)} (most probable {obj.stable_pose_probabilities[0]:.2f})",
        ),
        ("repair mode", spec.repair),
    ]
    width = max(len(k) for k, _ in lines)
    for key, value in lines:
        print(f"{key.ljust(width)}  {value}")
    print(f"{'repairs'.ljust(width)}  {'none' if not obj.repairs else ''}")
    for step in obj.repairs:
        print(f"{''.ljust(width)}  - {step}")
    return 0
