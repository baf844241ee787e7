"""URDF objects: the geometry of a single-body URDF read as one closed mesh.

Each ``<mesh filename=... scale=...>`` (or ``<box>``/``<sphere>``/``<cylinder>``) of the link's
visual geometry is read with its ``<origin>`` and scale applied; the parts are merged and go
through the loader's repair ladder (:mod:`suctionkit.repair`), which unites overlapping parts
(convex decompositions) with a boolean union. The collision geometry is used where the visual
one cannot be made closed. The object frame is the URDF link frame.
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from suctionkit.errors import MeshError, ObjectSetError
from suctionkit.repair import DEFAULT_REPAIR, REPAIR_MODES

log = logging.getLogger(__name__)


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


def read_urdf(urdf: Path, data: Path) -> dict:
    """The geometry and mass of a single-body URDF as plain, JSON-friendly data.

    Parameters
    ----------
    urdf : Path
        The URDF file.
    data : Path
        Root that mesh paths are stored relative to (``pybullet_data`` for pybullet's objects).

    Returns
    -------
    dict
        ``visual`` and ``collision`` (lists of geometry entries: ``type``, ``xyz``, ``rpy`` and
        ``file`` + ``scale``, ``size``, ``radius`` or ``length``), ``mass_kg``,
        ``urdf_inertial_xyz``, ``data_root`` and ``urdf`` (relative to ``data``).

    Raises
    ------
    ObjectSetError
        Unreadable XML, not one link with geometry, a missing mesh file, no positive mass.
    """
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
    return {
        "data_root": str(data),
        "urdf": urdf.relative_to(data).as_posix(),
        "visual": geometry["visual"],
        "collision": geometry["collision"],
        "mass_kg": mass,
        "urdf_inertial_xyz": inertial_xyz,
    }


def rpy_matrix(rpy) -> np.ndarray:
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


def create_geometry_mesh(entry: dict, data: Path):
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
    T[:3, :3] = rpy_matrix(entry["rpy"])
    T[:3, 3] = entry["xyz"]
    mesh.apply_transform(T)
    return mesh


def create_urdf_object(
    name: str,
    params: dict,
    mass_kg: float,
    source: str = "",
    repair: str = DEFAULT_REPAIR,
    compute_poses: bool = True,
):
    """The :class:`~suctionkit.mesh.ObjectModel` of a URDF read by :func:`read_urdf`.

    The visual geometry is tried first, then the collision geometry.

    Raises
    ------
    MeshError
        Neither geometry can be made a closed volume under ``repair``; names both causes.
    """
    import trimesh

    from suctionkit.mesh import create_object

    data = Path(params["data_root"])
    reasons = []
    # A closed collision geometry is a better object than a rebuilt surface or the convex hull
    # of an open visual one: remesh and hull are each tried only once neither geometry closes
    # under the rung below.
    first = min(REPAIR_MODES.index(repair), REPAIR_MODES.index("auto"))
    attempts = [
        (kind, mode)
        for mode in REPAIR_MODES[first : REPAIR_MODES.index(repair) + 1]
        for kind in ("visual", "collision")
    ]
    for kind, mode in attempts:
        entries = params.get(kind, [])
        if not entries:
            continue
        try:
            mesh = trimesh.util.concatenate([create_geometry_mesh(e, data) for e in entries])
            obj = create_object(
                mesh,
                name=name,
                mass_kg=mass_kg,
                source=source,
                repair=mode,
                compute_poses=compute_poses,
            )
        except (MeshError, ValueError, OSError) as exc:
            reasons.append(f"{kind}: {exc}")
            continue
        log.debug("%s: loaded from the URDF's %s geometry", name, kind)
        if kind == "collision":
            obj = _with_repairs(obj, ("used the collision geometry (the visual one is open)",))
        return obj
    raise MeshError(
        f"{source or name}: neither the visual nor the collision geometry is a closed volume "
        f"({'; '.join(reasons)})"
    )


def _with_repairs(obj, notes):
    import dataclasses

    return dataclasses.replace(obj, repairs=tuple(notes) + obj.repairs)
