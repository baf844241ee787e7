"""Your own objects: a folder of meshes (YCB, scans, CAD parts) as an object set.

Layout::

    DIR/
      basic/box.stl           class "basic"
      typical/mug.obj         class "typical"
      adversarial/gear.ply    class "adversarial"
      scans/shoe.glb          class "unclassified" (any other place, DIR itself included)
      manifest.json           optional

Meshes are OBJ, STL, PLY, GLB/glTF or OFF files at any depth. The class comes from the first
folder under ``DIR`` (``basic/``, ``typical/``, ``adversarial/``); anything else is
``"unclassified"``, reported as its own class. Object names are the file stems, made unique
(``mug``, ``mug_2``, ... in path order).

An optional ``manifest.json`` uses the schema of ``fixtures/objects/manifest.json``: entries
``{"file": "typical/mug.obj", "name": ..., "mass_kg": ... or "density_kg_m3": ..., "class":
..., "scale": ...}``, every key but ``file`` optional. Files it does not list get the defaults:
a density of :data:`~suctionkit.constants.DEFAULT_DENSITY_KG_M3` (water) and millimetre
detection (a mesh larger than :data:`~suctionkit.mesh.MAX_EXTENT_M` across is read as
millimetres and scaled by 0.001; recorded in the object's ``repairs``).

Every file is loaded when the folder is opened: a file that cannot be loaded is skipped with a
warning naming it and why, and listed in :attr:`~suctionkit.objects.spec.ObjectSet.skipped`;
a folder with no loadable mesh is an :class:`~suctionkit.errors.ObjectSetError` listing every
file's reason.
"""

from __future__ import annotations

import functools
import json
import logging
from pathlib import Path

import numpy as np

from suctionkit.constants import DEFAULT_DENSITY_KG_M3
from suctionkit.errors import MeshError, ObjectSetError
from suctionkit.mesh import MAX_EXTENT_M, MESH_SUFFIXES, MIN_EXTENT_M
from suctionkit.objects.classes import MANIFEST_NAME, OBJECT_CLASSES, UNCLASSIFIED
from suctionkit.objects.spec import ObjectSet, ObjectSpec, load_spec
from suctionkit.repair import DEFAULT_REPAIR, check_repair_mode

log = logging.getLogger(__name__)

MILLIMETRE_SCALE = 0.001
MANIFEST_KEYS = ("file", "name", "class", "mass_kg", "density_kg_m3", "scale")
"""Keys a folder manifest entry may use (a bundled manifest's ``generator``, ``params`` and
``computed`` are accepted and ignored)."""
IGNORED_MANIFEST_KEYS = ("generator", "params", "computed")


def is_object_folder(name: str | Path) -> bool:
    """Whether ``name`` names an existing folder (rather than a named object set)."""
    return Path(name).expanduser().is_dir()


def read_validation_manifest(path: str | Path) -> dict:
    """The manifest of a folder of generated validation objects, refusing the test set.

    Tuning scripts take their objects through this: a folder without a manifest, or with seed 0
    (``fixtures/objects``, the bundled test set), is an ObjectSetError naming the folder.
    """
    file = Path(path) / MANIFEST_NAME
    if not file.is_file():
        raise ObjectSetError(
            f"{path} has no {MANIFEST_NAME}: make validation objects with "
            "`suctionkit objects generate --seed S` (S != 0)"
        )
    manifest = json.loads(file.read_text())
    if manifest.get("seed", 0) == 0:
        raise ObjectSetError(f"{path} has seed 0: that is the bundled test set")
    return manifest


def refuse_held_out(path: str | Path, use: str) -> None:
    """Raise an ObjectSetError if ``path`` holds held-out validation objects
    (``suctionkit objects generate --families held-out``), which ``use`` must never see: a
    network trained on them would make them useless as novel shapes."""
    file = Path(path) / MANIFEST_NAME
    if not file.is_file():
        return
    try:
        families = json.loads(file.read_text()).get("families", "training")
    except (json.JSONDecodeError, AttributeError):
        return  # not a generated manifest; load_object_folder reports what is wrong with it
    from suctionkit.objects.catalog import HELD_OUT_FAMILY_SETS

    if families in HELD_OUT_FAMILY_SETS:
        raise ObjectSetError(
            f"{path} holds held-out validation objects ({MANIFEST_NAME} says families "
            f"{families!r}): {use} must not use them; generate training objects with "
            "`suctionkit objects generate --seed S --count N` (S != 0)"
        )


def load_object_folder(path: str | Path, repair: str = DEFAULT_REPAIR) -> ObjectSet:
    """A folder of meshes as an object set (see the module docstring for the layout).

    Parameters
    ----------
    path : str or Path
        The folder.
    repair : str
        Repair mode the meshes are loaded with (:data:`suctionkit.repair.REPAIR_MODES`).

    Returns
    -------
    ObjectSet
        Named after the folder path; ``skipped`` lists ``(file, reason)`` of every mesh file
        that could not be loaded.

    Raises
    ------
    ObjectSetError
        Not a folder, a malformed manifest, or no loadable mesh (every file's reason listed).
    """
    check_repair_mode(repair)
    root = Path(path).expanduser().resolve()
    if not root.is_dir():
        raise ObjectSetError(f"{path}: no such object folder")
    manifest = root / MANIFEST_NAME
    mtime = manifest.stat().st_mtime_ns if manifest.is_file() else 0
    return _load_folder(root, repair, mtime, _tree_signature(root))


def _tree_signature(root: Path) -> tuple:
    return tuple(
        (str(p), p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.suffix.lower() in MESH_SUFFIXES
    )


@functools.lru_cache(maxsize=8)
def _load_folder(root: Path, repair: str, manifest_mtime: int, tree: tuple) -> ObjectSet:
    entries = _read_folder_manifest(root) if manifest_mtime else {}
    files = [Path(p) for p, _ in tree]
    if not files:
        raise ObjectSetError(
            f"{root}: no mesh files ({', '.join(s.lstrip('.') for s in MESH_SUFFIXES)}) in the "
            "folder or its subfolders"
        )
    unknown = sorted(set(entries) - {f.relative_to(root).as_posix() for f in files})
    if unknown:
        raise ObjectSetError(f"{root / MANIFEST_NAME}: lists files that do not exist: {unknown}")
    specs, skipped, taken = [], [], set()
    for file in files:
        rel = file.relative_to(root).as_posix()
        entry = entries.get(rel, {})
        name = _unique(entry.get("name") or file.stem, taken)
        try:
            spec = _folder_spec(root, file, rel, name, entry, repair)
            obj = load_spec(spec)
        except (MeshError, ValueError, OSError) as exc:
            reason = str(exc).removeprefix(f"{file}: ")
            log.log(_skip_level(), "skipping %s: %s", file, reason)
            skipped.append((str(file), reason))
            taken.discard(name)
            continue
        log.info(
            "%s: %s, %s, %.0f g%s",
            rel,
            name,
            spec.object_class,
            1000 * obj.mass_kg,
            f", repairs: {'; '.join(obj.repairs)}" if obj.repairs else "",
        )
        specs.append(spec)
    if not specs:
        reasons = "\n".join(f"  {f}: {r}" for f, r in skipped)
        raise ObjectSetError(f"{root}: no mesh in the folder could be loaded:\n{reasons}")
    return ObjectSet(str(root), tuple(specs), tuple(skipped))


def _skip_level() -> int:
    """WARNING in the main process; DEBUG in worker processes, which open the same folder again
    (every skipped file is still listed in ``ObjectSet.skipped``)."""
    import multiprocessing

    return logging.WARNING if multiprocessing.parent_process() is None else logging.DEBUG


def _unique(name: str, taken: set) -> str:
    out, k = name, 2
    while out in taken:
        out, k = f"{name}_{k}", k + 1
    taken.add(out)
    return out


def _folder_class(rel: str) -> str:
    parts = rel.split("/")
    return parts[0] if len(parts) > 1 and parts[0] in OBJECT_CLASSES else UNCLASSIFIED


def _folder_spec(root: Path, file: Path, rel: str, name: str, entry: dict, repair: str):
    mass, density = entry.get("mass_kg"), entry.get("density_kg_m3")
    if mass is None and density is None:
        density = DEFAULT_DENSITY_KG_M3
    params = {}
    scale = entry.get("scale")
    if scale is None:
        scale = _detect_scale(file)
        if scale != 1.0:
            params["units"] = (
                f"read as millimetres (more than {MAX_EXTENT_M:g} units across) and scaled by "
                f"{scale:g}"
            )
    return ObjectSpec(
        name=name,
        object_class=entry.get("class", _folder_class(rel)),
        path=file,
        mass_kg=mass,
        density_kg_m3=density,
        scale=float(scale),
        repair=repair,
        params=params,
    )


def _detect_scale(file: Path) -> float:
    """0.001 for a mesh that is too large in metres but fits once read as millimetres."""
    import trimesh

    try:
        mesh = trimesh.load(str(file), force="mesh", process=False)
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
    except Exception:  # the loader reports unreadable files with their reason
        return 1.0
    if len(vertices) == 0 or not np.all(np.isfinite(vertices)):
        return 1.0
    largest = float((vertices.max(axis=0) - vertices.min(axis=0)).max())
    if largest > MAX_EXTENT_M and MIN_EXTENT_M <= largest * MILLIMETRE_SCALE <= MAX_EXTENT_M:
        return MILLIMETRE_SCALE
    return 1.0


def _read_folder_manifest(root: Path) -> dict[str, dict]:
    """``{file relative to root: entry}`` of a folder's manifest, checked."""
    path = root / MANIFEST_NAME
    try:
        entries = json.loads(path.read_text())["objects"]
        if not isinstance(entries, list):
            raise TypeError("'objects' must be a list")
    except (json.JSONDecodeError, KeyError, TypeError, OSError) as exc:
        raise ObjectSetError(
            f"{path}: not an object manifest ({type(exc).__name__}: {exc}); expected "
            '{"objects": [{"file": ..., "name": ..., "mass_kg" or "density_kg_m3": ...}]}'
        ) from exc
    out = {}
    for i, entry in enumerate(entries):
        where = f"{path}: objects[{i}]"
        if not isinstance(entry, dict) or "file" not in entry:
            raise ObjectSetError(f"{where} needs a 'file' (relative to {root})")
        unknown = sorted(set(entry) - set(MANIFEST_KEYS) - set(IGNORED_MANIFEST_KEYS))
        if unknown:
            raise ObjectSetError(f"{where} has unknown keys {unknown}; accepted: {MANIFEST_KEYS}")
        if "mass_kg" in entry and "density_kg_m3" in entry:
            raise ObjectSetError(f"{where}: give mass_kg or density_kg_m3, not both")
        for key in ("mass_kg", "density_kg_m3", "scale"):
            value = entry.get(key)
            if value is not None and not (
                isinstance(value, (int, float)) and np.isfinite(value) and value > 0
            ):
                raise ObjectSetError(f"{where}: {key}={value!r} must be a positive number")
        cls = entry.get("class")
        if cls is not None and cls not in (*OBJECT_CLASSES, UNCLASSIFIED):
            raise ObjectSetError(
                f"{where}: class {cls!r} is not one of {(*OBJECT_CLASSES, UNCLASSIFIED)}"
            )
        out[Path(entry["file"]).as_posix()] = entry
    return out
