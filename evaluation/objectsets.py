"""Object sets: the bundled Basic / Typical / Adversarial sets and the objects of pybullet.

The bundled sets (paper Sec. VII-A) are meshes under ``fixtures/objects`` listed in its
``manifest.json``, written by ``python -m evaluation.generate_objects``. Their object frame is
at the centre of mass and their mass comes from the manifest (a mass, or a density times the
mesh volume).

The ``"pybullet"`` set reads the objects that ship with pybullet (``pybullet_data``) at run time:
its 1,000 ``random_urdfs`` and a few named objects (duck, teddy, mug, lego brick, ...). Each URDF's
``<mesh filename=... scale=...>`` (or ``<box>``/``<sphere>``/``<cylinder>``) of its visual
geometry is read with the ``<origin>`` and scale applied, multi-part meshes (convex
decompositions) are merged into one closed volume by a boolean union, and the collision geometry
is used where the visual one cannot be made closed. The mass is the URDF's ``<mass>``; the
centre of mass is the mesh's volume centroid (uniform density; the URDF's inertial origin is
kept in ``spec.params["urdf_inertial_xyz"]``). The object frame is the URDF link frame.

Example
-------
>>> from evaluation.objectsets import load_object_set
>>> basic = load_object_set("basic")
>>> len(basic) >= 25
True
>>> obj = basic.load(basic.names[0])
"""

from __future__ import annotations

import difflib
import functools
import json
import logging
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from suctionkit.errors import ConfigError, MeshError
from suctionkit.mesh import ObjectModel

log = logging.getLogger(__name__)

DEFAULT_ROOT = Path(__file__).resolve().parents[1] / "fixtures" / "objects"
"""Folder holding the bundled meshes and ``manifest.json``."""
MANIFEST = "manifest.json"
BUNDLED_CLASSES = ("basic", "typical", "adversarial")
OBJECT_SET_NAMES = (*BUNDLED_CLASSES, "all", "pybullet")
NUM_RANDOM_URDFS = 1000

PYBULLET_NAMED = {
    "duck_vhacd": "duck_vhacd.urdf",
    "teddy_vhacd": "teddy_vhacd.urdf",
    "mug": "objects/mug.urdf",
    "lego": "lego/lego.urdf",
    "cube_small": "cube_small.urdf",
    "sphere_small": "sphere_small.urdf",
    "jenga": "jenga/jenga.urdf",
    "domino": "domino/domino.urdf",
    "block": "block.urdf",
}
"""Named single-body objects of ``pybullet_data`` (name -> URDF path inside the package)."""
RANDOM_URDF_PATTERN = re.compile(r"^random_(\d{3})$")
UNION_SIMPLIFY_TOLERANCES_M = (1e-6, 1e-5)
"""Edge-collapse tolerances tried, in order, to clean a boolean union of mesh parts."""


class ObjectSetError(ConfigError):
    """An unknown object set or object name, or an unreadable manifest or URDF."""


# --------------------------------------------------------------------------------------------
# Specs and sets
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjectSpec:
    """Where one object comes from and how heavy it is; loading is deferred and cached.

    Attributes
    ----------
    name : str
        Unique within its set.
    object_class : str
        ``"basic"``, ``"typical"``, ``"adversarial"`` or ``"pybullet"``.
    path : Path
        The mesh file (bundled sets) or the URDF (pybullet).
    mass_kg : float or None
    density_kg_m3 : float or None
        Exactly one is set.
    params : dict
        Bundled: the generator name and its exact parameters (``{"generator": ..., **params}``).
        pybullet: the parsed URDF geometry (``visual``, ``collision``: lists of meshes, with
        ``file`` relative to ``data_root``, or primitives, each with scale and origin) and
        ``urdf_inertial_xyz``. Not part of equality or hashing.
    """

    name: str
    object_class: str
    path: Path
    mass_kg: float | None = None
    density_kg_m3: float | None = None
    params: dict = field(default_factory=dict, compare=False, repr=False)

    def load(self) -> ObjectModel:
        """The object as an :class:`~suctionkit.mesh.ObjectModel` (cached per process)."""
        return load_object(self)


@dataclass(frozen=True)
class ObjectSet:
    """A named, ordered collection of :class:`ObjectSpec`.

    Attributes
    ----------
    name : str
    specs : tuple of ObjectSpec
    """

    name: str
    specs: tuple[ObjectSpec, ...]

    def __post_init__(self):
        names = [s.name for s in self.specs]
        if len(set(names)) != len(names):
            dupes = sorted({n for n in names if names.count(n) > 1})
            raise ObjectSetError(f"object set {self.name!r}: duplicate object names {dupes}")

    def __len__(self) -> int:
        return len(self.specs)

    def __iter__(self) -> Iterator[ObjectSpec]:
        return iter(self.specs)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    @functools.cached_property
    def _index(self) -> dict[str, ObjectSpec]:
        return {s.name: s for s in self.specs}

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.specs)

    def spec(self, name: str) -> ObjectSpec:
        """The spec of one object; unknown names get a "did you mean" suggestion."""
        try:
            return self._index[name]
        except KeyError:
            raise ObjectSetError(
                f"object {name!r} is not in set {self.name!r}{_suggest(name, self.names)}"
            ) from None

    def load(self, name: str) -> ObjectModel:
        """Load one object by name (cached per process)."""
        return load_object(self.spec(name))

    def subset(self, names: Sequence[str]) -> ObjectSet:
        """The named objects, in the given order."""
        return ObjectSet(self.name, tuple(self.spec(n) for n in names))

    def by_class(self, object_class: str) -> ObjectSet:
        """The objects of one class (for the ``"all"`` set)."""
        return ObjectSet(
            object_class, tuple(s for s in self.specs if s.object_class == object_class)
        )

    def load_all(self, skip_invalid: bool = True) -> list[ObjectModel]:
        """Load every object; with ``skip_invalid`` a broken one is logged and skipped.

        Raises
        ------
        MeshError
            If ``skip_invalid`` is False and an object cannot be made a closed volume.
        """
        out = []
        for spec in self.specs:
            try:
                out.append(load_object(spec))
            except MeshError as exc:
                if not skip_invalid:
                    raise
                log.warning("skipping %s/%s: %s", self.name, spec.name, exc)
        return out


def _suggest(name: str, candidates: Sequence[str]) -> str:
    unique = list(dict.fromkeys(candidates))
    close = difflib.get_close_matches(str(name), unique, n=3, cutoff=0.4)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


# --------------------------------------------------------------------------------------------
# Bundled sets
# --------------------------------------------------------------------------------------------


def available_object_sets() -> list[str]:
    """Names understood by :func:`load_object_set`.

    ``"basic"``, ``"typical"``, ``"adversarial"`` (bundled), ``"all"`` (the three bundled sets
    together) and ``"pybullet"`` (objects shipped with pybullet, when it is installed).
    """
    names = list(BUNDLED_CLASSES) + ["all"]
    try:
        import pybullet_data  # noqa: F401

        names.append("pybullet")
    except ImportError:
        pass
    return names


def load_object_set(name: str, root: str | Path | None = None) -> ObjectSet:
    """An object set by name.

    Parameters
    ----------
    name : str
        One of :func:`available_object_sets`.
    root : str or Path, optional
        Folder with ``manifest.json`` for the bundled sets (default ``fixtures/objects``).
        Ignored for ``"pybullet"``.

    Raises
    ------
    ObjectSetError
        (a ``ValueError``) for an unknown name, with close matches, or a broken manifest.
    """
    if name == "pybullet":
        return load_pybullet_objects()
    if name not in OBJECT_SET_NAMES:
        raise ObjectSetError(
            f"object set {name!r} is unknown{_suggest(name, OBJECT_SET_NAMES)} "
            f"(known: {list(OBJECT_SET_NAMES)})"
        )
    root = (Path(root) if root is not None else DEFAULT_ROOT).resolve()
    manifest = root / MANIFEST
    if not manifest.is_file():
        raise ObjectSetError(
            f"{manifest}: no object manifest; generate it with "
            f"`python -m evaluation.generate_objects --out {root}`"
        )
    specs = _read_manifest(root, manifest.stat().st_mtime_ns)
    if name != "all":
        specs = tuple(s for s in specs if s.object_class == name)
    return ObjectSet(name, specs)


@functools.lru_cache(maxsize=8)
def _read_manifest(root: Path, mtime_ns: int) -> tuple[ObjectSpec, ...]:
    """The manifest's specs (cached; ``mtime_ns`` makes a rewritten manifest read again)."""
    path = root / MANIFEST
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
            if cls not in BUNDLED_CLASSES:
                raise ObjectSetError(f"class {cls!r} is not one of {BUNDLED_CLASSES}")
            specs.append(
                ObjectSpec(
                    name=entry["name"],
                    object_class=cls,
                    path=root / entry["file"],
                    mass_kg=entry.get("mass_kg"),
                    density_kg_m3=entry.get("density_kg_m3"),
                    params={"generator": entry.get("generator"), **entry.get("params", {})},
                )
            )
        except (KeyError, TypeError, ObjectSetError) as exc:
            raise ObjectSetError(f"{path}: objects[{i}] is malformed ({exc})") from exc
    return tuple(specs)


# --------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------


def load_object(spec_or_name: ObjectSpec | str) -> ObjectModel:
    """Load an object from its spec or by name, cached per process.

    Parameters
    ----------
    spec_or_name : ObjectSpec or str
        A spec, or the name of a bundled object (``"mug"``, ``"torus"``), optionally as
        ``"set/name"`` (``"pybullet/duck_vhacd"``, ``"pybullet/random_042"``). Bare names are
        looked up in the bundled sets first, then among pybullet's objects.

    Returns
    -------
    ObjectModel
        Named after the spec, with the spec's mass (or density times volume). Shared between
        callers: do not mutate its arrays.

    Raises
    ------
    ObjectSetError
        Unknown name (with close matches).
    MeshError
        The mesh cannot be read or made a closed volume.
    """
    spec = spec_or_name if isinstance(spec_or_name, ObjectSpec) else _find_spec(spec_or_name)
    return _load_spec(spec)


def _find_spec(name: str) -> ObjectSpec:
    if "/" in name:
        set_name, obj_name = name.split("/", 1)
        return load_object_set(set_name).spec(obj_name)
    bundled = load_object_set("all")
    if name in bundled:
        return bundled.spec(name)
    if name in PYBULLET_NAMED or RANDOM_URDF_PATTERN.match(name):
        return load_pybullet_objects(names=[name]).spec(name)
    candidates = [*bundled.names, *PYBULLET_NAMED]
    raise ObjectSetError(
        f"object {name!r} is not a bundled or pybullet object{_suggest(name, candidates)} "
        "(pybullet's random objects are 'random_000' ... 'random_999')"
    )


@functools.lru_cache(maxsize=512)
def _load_spec(spec: ObjectSpec) -> ObjectModel:
    from suctionkit.mesh import create_object
    from suctionkit.mesh import load_object as load_mesh

    if spec.path.suffix.lower() == ".urdf":
        mesh, geometry = _urdf_mesh(spec)
        obj = create_object(
            mesh,
            name=spec.name,
            mass_kg=spec.mass_kg,
            density_kg_m3=spec.density_kg_m3,
            source=str(spec.path),
        )
        log.debug("%s: loaded from the URDF's %s geometry", spec.name, geometry)
        return obj
    return load_mesh(
        spec.path, mass_kg=spec.mass_kg, density_kg_m3=spec.density_kg_m3, name=spec.name
    )


# --------------------------------------------------------------------------------------------
# pybullet_data objects
# --------------------------------------------------------------------------------------------


def _pybullet_data_path() -> Path:
    from suctionkit.errors import require

    return Path(require("pybullet_data", "sim").getDataPath())


def load_pybullet_objects(
    names: Sequence[str] | None = None, include_random: bool = True, validate: bool = False
) -> ObjectSet:
    """The objects that ship with pybullet, read from the installed ``pybullet_data``.

    Parameters
    ----------
    names : sequence of str, optional
        Only these objects: keys of :data:`PYBULLET_NAMED` and/or ``"random_NNN"``. Default: all
        named objects, plus the random ones if ``include_random``.
    include_random : bool
        With ``names=None``, also include the 1,000 ``random_urdfs/NNN/NNN.urdf``.
    validate : bool
        Load every object now (slow for the random ones: seconds per hundred) and skip, with a
        warning, those that cannot be made a closed volume. Without it only URDFs that cannot
        be parsed are skipped; :meth:`ObjectSet.load_all` skips broken meshes later.

    Returns
    -------
    ObjectSet
        Named ``"pybullet"``; every spec has ``object_class="pybullet"``, ``path`` the URDF.

    Raises
    ------
    ObjectSetError
        An unknown name in ``names`` (with close matches).
    MissingExtraError
        pybullet is not installed.
    """
    data = _pybullet_data_path().resolve()
    if names is None:
        wanted = list(PYBULLET_NAMED)
        if include_random:
            wanted += [f"random_{i:03d}" for i in range(NUM_RANDOM_URDFS)]
    else:
        wanted = list(names)
    specs = []
    for name in wanted:
        _pybullet_urdf(name)  # unknown names raise even when others are skipped
        try:
            spec = _pybullet_spec(name, data)
        except (ObjectSetError, MeshError) as exc:
            if names is not None:
                raise
            log.warning("skipping pybullet object %s: %s", name, exc)
            continue
        if validate:
            try:
                _load_spec(spec)
            except MeshError as exc:
                log.warning("skipping pybullet object %s: %s", name, exc)
                continue
        specs.append(spec)
    return ObjectSet("pybullet", tuple(specs))


@functools.lru_cache(maxsize=2 * NUM_RANDOM_URDFS)
def _pybullet_spec(name: str, data: Path) -> ObjectSpec:
    return _parse_urdf_spec(name, data / _pybullet_urdf(name), data)


def _pybullet_urdf(name: str) -> str:
    if name in PYBULLET_NAMED:
        return PYBULLET_NAMED[name]
    match = RANDOM_URDF_PATTERN.match(name)
    if match and int(match.group(1)) < NUM_RANDOM_URDFS:
        return f"random_urdfs/{match.group(1)}/{match.group(1)}.urdf"
    raise ObjectSetError(
        f"pybullet object {name!r} is unknown{_suggest(name, list(PYBULLET_NAMED))} "
        f"(known: {sorted(PYBULLET_NAMED)} and 'random_000' ... 'random_{NUM_RANDOM_URDFS - 1}')"
    )


def _floats(text: str | None, n: int, default: float) -> list[float]:
    if text is None:
        return [default] * n
    values = [float(v) for v in text.split()]
    if len(values) == 1 and n > 1:
        values = values * n
    if len(values) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return values


def _parse_geometry(element: ET.Element, urdf: Path, data: Path) -> list[dict]:
    """The ``<visual>`` or ``<collision>`` geometry entries as plain dicts (JSON-friendly)."""
    origin = element.find("origin")
    xyz = _floats(origin.get("xyz") if origin is not None else None, 3, 0.0)
    rpy = _floats(origin.get("rpy") if origin is not None else None, 3, 0.0)
    geometry = element.find("geometry")
    if geometry is None or len(geometry) == 0:
        return []
    shape = geometry[0]
    entry = {"type": shape.tag, "xyz": xyz, "rpy": rpy}
    if shape.tag == "mesh":
        filename = shape.get("filename", "")
        mesh_path = (urdf.parent / filename).resolve()
        if not mesh_path.is_file():
            raise ObjectSetError(f"{urdf}: mesh file {filename!r} does not exist")
        entry["file"] = mesh_path.relative_to(data).as_posix()
        entry["scale"] = _floats(shape.get("scale"), 3, 1.0)
    elif shape.tag == "box":
        entry["size"] = _floats(shape.get("size"), 3, 0.0)
    elif shape.tag == "sphere":
        entry["radius"] = float(shape.get("radius"))
    elif shape.tag == "cylinder":
        entry["radius"] = float(shape.get("radius"))
        entry["length"] = float(shape.get("length"))
    else:
        return []  # e.g. pybullet's <cdf>: not a shape we can mesh
    return [entry]


def _parse_urdf_spec(name: str, urdf: Path, data: Path) -> ObjectSpec:
    try:
        root = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ObjectSetError(f"{urdf}: cannot be read as a URDF ({exc})") from exc
    links = [link for link in root.iter("link") if link.find("visual") is not None]
    if len(links) != 1:
        raise ObjectSetError(f"{urdf}: has {len(links)} links with geometry; only single bodies")
    link = links[0]
    try:
        geometry = {
            kind: [g for el in link.findall(kind) for g in _parse_geometry(el, urdf, data)]
            for kind in ("visual", "collision")
        }
        mass_el = link.find("inertial/mass")
        mass = float(mass_el.get("value")) if mass_el is not None else None
        inertial_origin = link.find("inertial/origin")
        inertial_xyz = _floats(
            inertial_origin.get("xyz") if inertial_origin is not None else None, 3, 0.0
        )
    except (TypeError, ValueError) as exc:
        raise ObjectSetError(f"{urdf}: malformed geometry or inertial ({exc})") from exc
    if mass is None or not np.isfinite(mass) or mass <= 0:
        raise ObjectSetError(f"{urdf}: <mass value> is {mass!r}; a positive mass is needed")
    if not geometry["visual"] and not geometry["collision"]:
        raise ObjectSetError(f"{urdf}: no mesh, box, sphere or cylinder geometry")
    return ObjectSpec(
        name=name,
        object_class="pybullet",
        path=urdf,
        mass_kg=mass,
        params={
            "data_root": str(data),
            "urdf": urdf.relative_to(data).as_posix(),
            "visual": geometry["visual"],
            "collision": geometry["collision"],
            "urdf_inertial_xyz": inertial_xyz,
        },
    )


def _rpy_matrix(rpy) -> np.ndarray:
    """URDF roll-pitch-yaw (fixed axes x, y, z) as a rotation matrix ``Rz @ Ry @ Rx``."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _geometry_mesh(entry: dict, data: Path):
    """One URDF geometry entry as a trimesh in the link frame (scale, then origin)."""
    import trimesh

    kind = entry["type"]
    if kind == "mesh":
        loaded = trimesh.load(str(data / entry["file"]), force="mesh", process=False)
        if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
            raise MeshError(f"{entry['file']}: holds no triangles")
        vertices = np.asarray(loaded.vertices, dtype=np.float64) * np.asarray(entry["scale"])
        mesh = trimesh.Trimesh(vertices, loaded.faces, process=False)
        if np.linalg.det(np.diag(entry["scale"])) < 0:
            mesh.invert()
    elif kind == "box":
        mesh = trimesh.creation.box(extents=entry["size"])
    elif kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=entry["radius"])
    elif kind == "cylinder":
        mesh = trimesh.creation.cylinder(entry["radius"], entry["length"], sections=48)
    else:  # pragma: no cover - _parse_geometry only emits the kinds above
        raise MeshError(f"URDF geometry type {kind!r} is not supported")
    T = np.eye(4)
    T[:3, :3] = _rpy_matrix(entry["rpy"])
    T[:3, 3] = entry["xyz"]
    mesh.apply_transform(T)
    return mesh


def _closed_parts(mesh):
    """The connected components of ``mesh`` if each is a closed volume, else ``None``."""
    import trimesh

    parts = mesh.split(only_watertight=False)
    for part in parts:
        trimesh.repair.fix_normals(part)
    return parts if parts and all(p.is_volume for p in parts) else None


def _closed_union(meshes):
    """Merge parts into one closed volume: a boolean union of the closed connected components.

    Components are taken as the file connects them (convex decompositions whose hulls touch
    must not be welded together) and, failing that, after merging duplicate vertices (files
    that store each face with its own vertices). Returns ``None`` if neither gives closed parts
    or no union of them loads as a closed volume.
    """
    import trimesh

    from suctionkit.constants import TOL

    merged = trimesh.util.concatenate(meshes)
    parts = _closed_parts(merged)
    if parts is None:
        merged.merge_vertices(digits_vertex=int(-np.log10(TOL.merge_vertices_m)))
        merged.update_faces(merged.nondegenerate_faces(height=1e-12))
        merged.update_faces(merged.unique_faces())
        merged.remove_unreferenced_vertices()
        parts = _closed_parts(merged)
    if parts is None:
        return None
    if len(parts) == 1:
        return parts[0]
    for mesh in _union_candidates(parts):
        if _loads_as_closed(mesh):
            return mesh
    return None


def _union_candidates(parts):
    """Boolean unions of closed parts, most exact first (generated lazily).

    A union of many touching convex hulls leaves slivers that the loader's vertex merge (at
    ``TOL.merge_vertices_m``) can tear. Which union survives differs from mesh to mesh, so a
    double-precision union, trimesh's (single-precision) one, and double-precision unions with
    edges shorter than :data:`UNION_SIMPLIFY_TOLERANCES_M` collapsed are tried in turn.
    """
    import manifold3d
    import trimesh

    def to_trimesh(solid):
        out = solid.to_mesh64()
        return trimesh.Trimesh(
            np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts), process=False
        )

    union = manifold3d.Manifold.batch_boolean(
        [
            manifold3d.Manifold(
                manifold3d.Mesh64(
                    vert_properties=np.asarray(p.vertices, dtype=np.float64),
                    tri_verts=np.asarray(p.faces, dtype=np.uint32),
                )
            )
            for p in parts
        ],
        manifold3d.OpType.Add,
    )
    yield to_trimesh(union)
    yield trimesh.boolean.union(parts, engine="manifold")
    for tolerance_m in UNION_SIMPLIFY_TOLERANCES_M:
        yield to_trimesh(union.simplify(tolerance_m))


def _loads_as_closed(mesh) -> bool:
    """Whether :func:`suctionkit.mesh.create_object` accepts the mesh as a closed volume."""
    from suctionkit.mesh import create_object

    try:
        create_object(mesh, mass_kg=1.0, compute_poses=False)
    except MeshError:
        return False
    return True


def _urdf_mesh(spec: ObjectSpec):
    """The closed mesh of a pybullet spec: its visual geometry, else its collision geometry."""
    data = Path(spec.params["data_root"])
    reasons = []
    for kind in ("visual", "collision"):
        entries = spec.params.get(kind, [])
        if not entries:
            continue
        try:
            mesh = _closed_union([_geometry_mesh(e, data) for e in entries])
        except (MeshError, ValueError, OSError) as exc:
            reasons.append(f"{kind}: {exc}")
            continue
        if mesh is not None and mesh.is_volume:
            return mesh, kind
        reasons.append(f"{kind}: not a closed volume")
    raise MeshError(
        f"{spec.path}: neither the visual nor the collision geometry is a closed volume "
        f"({'; '.join(reasons)})"
    )
