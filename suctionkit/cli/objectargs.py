"""Command-line options shared by the commands that load meshes: ``--objects`` and ``--repair``."""

from __future__ import annotations

import argparse
from pathlib import Path

from suctionkit.repair import DEFAULT_REPAIR, REPAIR_MODES

REPAIR_HELP = (
    "how far the mesh loader may repair a mesh: strict (lossless clean-up only), auto (also fill "
    "holes of any size, weld cracks, make manifold and unite parts; the default), remesh (also "
    "rebuild a closed surface from an open, panelled or self-intersecting model, at cells a "
    "quarter of the cup radius), hull (also fall back to the convex hull). No step ever opens a "
    "closed mesh; the steps taken are logged"
)


def add_repair_argument(parser: argparse.ArgumentParser, default=DEFAULT_REPAIR) -> None:
    parser.add_argument("--repair", choices=REPAIR_MODES, default=default, help=REPAIR_HELP)


def add_objects_argument(parser: argparse.ArgumentParser, repeatable: bool = True) -> None:
    parser.add_argument(
        "--objects",
        type=object_folder,
        action="append" if repeatable else "store",
        default=None,
        metavar="DIR",
        help="a folder of your own meshes (obj, stl, ply, glb/gltf, off); subfolders basic/, "
        "typical/, adversarial/ give the class, anything else is 'unclassified'; an optional "
        "manifest.json gives masses or densities and names"
        + (" (repeatable)" if repeatable else ""),
    )


def object_folder(text: str) -> str:
    """An argparse type: an existing folder, as an absolute path."""
    path = Path(text).expanduser()
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is not a folder")
    return str(path.resolve())


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value
