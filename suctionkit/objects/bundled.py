"""The bundled object sets (paper Sec. VII-A): meshes under ``fixtures/objects`` and the
``manifest.json`` beside them, written by ``suctionkit objects generate``.

Their object frame is at the centre of mass and their mass comes from the manifest (a mass, or
a density times the mesh volume). They are the **test** set: nothing is tuned or trained on
them (generate other seeds for that).
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

from suctionkit.errors import ObjectSetError
from suctionkit.objects.classes import (
    BUNDLED_CLASSES,
    BUNDLED_ROOT,
    MANIFEST_NAME,
    OBJECT_CLASSES,
)
from suctionkit.objects.spec import ObjectSet, ObjectSpec
from suctionkit.repair import DEFAULT_REPAIR


def load_bundled_set(
    name: str = "all", root: str | Path | None = None, repair: str = DEFAULT_REPAIR
) -> ObjectSet:
    """One class of the bundled objects, or ``"all"`` of them.

    Parameters
    ----------
    name : str
        ``"basic"``, ``"typical"``, ``"adversarial"``, ``"impossible"`` or ``"all"`` (the
        first three).
    root : str or Path, optional
        Folder with ``manifest.json`` (default ``fixtures/objects``).
    repair : str
        Repair mode the meshes are loaded with.

    Raises
    ------
    ObjectSetError
        No manifest, or a malformed one.
    """
    root = (Path(root) if root is not None else BUNDLED_ROOT).resolve()
    manifest = root / MANIFEST_NAME
    if not manifest.is_file():
        raise ObjectSetError(
            f"{manifest}: no object manifest; generate it with "
            f"`suctionkit objects generate --out {root}`"
        )
    specs = read_manifest(root, manifest.stat().st_mtime_ns, repair)
    if name == "all":  # the paper's three classes, not the impossible set
        specs = tuple(s for s in specs if s.object_class in OBJECT_CLASSES)
    else:
        specs = tuple(s for s in specs if s.object_class == name)
    return ObjectSet(name, specs)


@functools.lru_cache(maxsize=16)
def read_manifest(
    root: Path, mtime_ns: int, repair: str = DEFAULT_REPAIR, classes=BUNDLED_CLASSES
) -> tuple[ObjectSpec, ...]:
    """The specs a ``manifest.json`` lists (cached; ``mtime_ns`` makes a rewritten one read
    again).

    Each entry of ``objects`` has ``name``, ``class`` (one of ``classes``), ``file`` (relative
    to ``root``), and ``mass_kg`` or ``density_kg_m3``; optionally ``scale``, ``generator``
    and ``params``.
    """
    path = root / MANIFEST_NAME
    try:
        manifest = json.loads(path.read_text())
        entries = manifest["objects"]
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ObjectSetError(
            f"{path}: not an object manifest ({type(exc).__name__}: {exc})"
        ) from exc
    specs = []
    for i, entry in enumerate(entries):
        try:
            cls = entry["class"]
            if cls not in classes:
                raise ObjectSetError(f"class {cls!r} is not one of {classes}")
            specs.append(
                ObjectSpec(
                    name=entry["name"],
                    object_class=cls,
                    path=root / entry["file"],
                    mass_kg=entry.get("mass_kg"),
                    density_kg_m3=entry.get("density_kg_m3"),
                    scale=float(entry.get("scale", 1.0)),
                    repair=repair,
                    params={"generator": entry.get("generator"), **entry.get("params", {})},
                )
            )
        except (KeyError, TypeError, ValueError, ObjectSetError) as exc:
            raise ObjectSetError(f"{path}: objects[{i}] is malformed ({exc})") from exc
    return tuple(specs)
