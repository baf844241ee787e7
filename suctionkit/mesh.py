"""Object models: validated triangle meshes with mass, centre of mass and stable poses."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from suctionkit.constants import DEFAULT_DENSITY_KG_M3
from suctionkit.errors import MeshError
from suctionkit.repair import DEFAULT_REPAIR, check_repair_mode, repair_mesh

log = logging.getLogger(__name__)

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
MAX_EXTENT_M = 2.0
"""A mesh larger than this along any axis is assumed to be in the wrong units."""
MIN_EXTENT_M = 1e-3
"""A mesh smaller than this along every axis is assumed to be in the wrong units."""
STABLE_POSE_HULL_FACES = 400
"""Stable poses depend only on the convex hull; it is decimated to about this many faces first."""
MIN_STABLE_POSE_PROBABILITY = 1e-3


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """A rigid object: a closed, outward-oriented triangle mesh with inertial properties.

    Attributes
    ----------
    vertices : (V, 3) float64
        Vertex positions in the object frame, metres.
    faces : (F, 3) int64
        Triangles, counter-clockwise seen from outside.
    mass_kg : float
    center_of_mass : (3,) float64
        In the object frame.
    name : str
    stable_poses : (K, 4, 4) float64
        ``T_world_object`` transforms that rest the object on the table plane z = 0, most
        probable first (quasi-static model of Goldberg et al., the paper's ref. [8]).
    stable_pose_probabilities : (K,) float64
        Probability of landing in each pose; sums to about 1.
    source : str
        File the mesh was read from, or ``""``.
    repairs : tuple of str
        Every repair step that changed the mesh when it was loaded, in order (see
        :mod:`suctionkit.repair`); empty for a mesh that was clean.
    """

    vertices: np.ndarray
    faces: np.ndarray
    mass_kg: float
    center_of_mass: np.ndarray
    name: str = "object"
    stable_poses: np.ndarray = field(default_factory=lambda: np.eye(4)[None])
    stable_pose_probabilities: np.ndarray = field(default_factory=lambda: np.ones(1))
    source: str = ""
    repairs: tuple[str, ...] = ()

    @cached_property
    def trimesh(self):
        """The mesh as a ``trimesh.Trimesh`` (built once, do not mutate)."""
        import trimesh

        return trimesh.Trimesh(self.vertices, self.faces, process=False)

    @cached_property
    def raycasting_scene(self):
        """An Open3D ``RaycastingScene`` holding this mesh in the object frame (built once)."""
        import open3d as o3d

        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(
            o3d.core.Tensor(self.vertices.astype(np.float32)),
            o3d.core.Tensor(self.faces.astype(np.uint32)),
        )
        return scene

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(F, 3) float64 outward unit normals."""
        return np.asarray(self.trimesh.face_normals, dtype=np.float64)

    @property
    def num_faces(self) -> int:
        return len(self.faces)

    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) float64 axis-aligned min and max corners."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    @property
    def extents(self) -> np.ndarray:
        return self.bounds[1] - self.bounds[0]

    @property
    def bounding_radius_m(self) -> float:
        """Radius of a sphere about the centre of mass that contains the mesh."""
        return float(np.linalg.norm(self.vertices - self.center_of_mass, axis=1).max())

    @property
    def centroid(self) -> np.ndarray:
        """Volume centroid (equal to the centre of mass for uniform density)."""
        return np.asarray(self.trimesh.center_mass, dtype=np.float64)

    def with_mass(self, mass_kg: float, center_of_mass=None) -> ObjectModel:
        """A copy with another mass (and optionally centre of mass)."""
        com = self.center_of_mass if center_of_mass is None else np.asarray(center_of_mass, float)
        return ObjectModel(
            self.vertices,
            self.faces,
            float(mass_kg),
            com,
            self.name,
            self.stable_poses,
            self.stable_pose_probabilities,
            self.source,
            self.repairs,
        )

    def to_open3d(self):
        """The mesh as a legacy ``open3d.geometry.TriangleMesh``."""
        import open3d as o3d

        mesh = o3d.geometry.TriangleMesh(
            o3d.utility.Vector3dVector(self.vertices), o3d.utility.Vector3iVector(self.faces)
        )
        mesh.compute_vertex_normals()
        return mesh


def compute_stable_poses(mesh, max_hull_faces: int = STABLE_POSE_HULL_FACES):
    """Stable resting poses of a mesh on the plane z = 0 and their probabilities.

    Uses trimesh's quasi-static estimate on the convex hull, decimated to at most
    ``max_hull_faces`` faces so that finely tessellated curved objects stay fast.

    Returns
    -------
    transforms : (K, 4, 4) float64
        ``T_world_object`` for each pose, most probable first.
    probabilities : (K,) float64
    """
    import trimesh

    hull = mesh.convex_hull
    if len(hull.faces) > max_hull_faces:
        import open3d as o3d

        o3d_hull = o3d.geometry.TriangleMesh(
            o3d.utility.Vector3dVector(hull.vertices), o3d.utility.Vector3iVector(hull.faces)
        ).simplify_quadric_decimation(max_hull_faces)
        hull = trimesh.Trimesh(
            np.asarray(o3d_hull.vertices), np.asarray(o3d_hull.triangles)
        ).convex_hull
    transforms, probs = trimesh.poses.compute_stable_poses(
        hull, center_mass=mesh.center_mass if mesh.is_volume else hull.center_mass
    )
    keep = probs >= MIN_STABLE_POSE_PROBABILITY
    if not np.any(keep):
        keep = probs == probs.max()
    transforms, probs = np.asarray(transforms)[keep], np.asarray(probs)[keep]
    # Rest exactly on z = 0 with the original (not decimated) mesh.
    for T in transforms:
        z = (np.asarray(mesh.vertices) @ T[:3, :3].T + T[:3, 3])[:, 2]
        T[2, 3] -= z.min()
    order = np.argsort(-probs, kind="stable")
    return transforms[order], probs[order] / probs.sum()


def create_object(
    mesh,
    name: str = "object",
    mass_kg: float | None = None,
    density_kg_m3: float | None = None,
    source: str = "",
    require_closed: bool = True,
    compute_poses: bool = True,
    repair: str = DEFAULT_REPAIR,
) -> ObjectModel:
    """Validate and repair a ``trimesh.Trimesh`` and wrap it as an :class:`ObjectModel`.

    The repair ladder of :func:`suctionkit.repair.repair_mesh` never turns a closed mesh into
    an open one; the steps it takes are recorded in :attr:`ObjectModel.repairs`. Raises
    :class:`MeshError` for what cannot be repaired. See :func:`load_object` for the parameters.
    """
    label = source or name
    check_repair_mode(repair)
    if mass_kg is not None and density_kg_m3 is not None:
        raise MeshError(f"{label}: give mass_kg or density_kg_m3, not both")
    for pname, value in (("mass_kg", mass_kg), ("density_kg_m3", density_kg_m3)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise MeshError(f"{label}: {pname}={value!r} must be a positive finite number")
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if len(vertices) == 0 or len(faces) == 0:
        raise MeshError(f"{label}: mesh is empty ({len(vertices)} vertices, {len(faces)} faces)")
    if not np.all(np.isfinite(vertices)):
        bad = int(np.sum(~np.all(np.isfinite(vertices), axis=1)))
        raise MeshError(f"{label}: {bad} vertices are NaN or infinite")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(f"{label}: faces index vertices outside 0..{len(vertices) - 1}")
    extents = vertices.max(axis=0) - vertices.min(axis=0)
    if extents.max() > MAX_EXTENT_M:
        raise MeshError(
            f"{label}: mesh is {extents.max():.4g} units across; meshes must be in metres "
            f"(at most {MAX_EXTENT_M} m). If it is in millimetres, scale it by 0.001 "
            "(load_object(..., scale=0.001))"
        )
    if extents.max() < MIN_EXTENT_M:
        raise MeshError(
            f"{label}: mesh is only {extents.max():.3g} m across; meshes must be in metres "
            f"(at least {MIN_EXTENT_M} m)"
        )

    result = repair_mesh(mesh, repair=repair, label=label)
    tm, closed = result.mesh, result.closed
    if float(np.sum(tm.area_faces)) <= 0:
        raise MeshError(f"{label}: every face is degenerate (zero area)")
    if require_closed and not closed:
        raise MeshError(
            f"{label}: mesh is not a closed volume after repair={repair!r}: {result.cause}"
            f"{_repairs_tried(result.repairs)}; mass, centre of mass and seal checks need a "
            f"closed surface ({_next_option(repair)})"
        )
    if closed:
        volume = float(tm.volume)
        com = np.asarray(tm.center_mass, dtype=np.float64)
    else:
        volume = 0.0
        com = np.asarray(tm.centroid, dtype=np.float64)
    if mass_kg is None:
        if not closed:
            raise MeshError(f"{label}: an open surface has no volume; pass mass_kg")
        mass_kg = volume * (density_kg_m3 if density_kg_m3 is not None else DEFAULT_DENSITY_KG_M3)
    if compute_poses and closed:
        poses, probs = compute_stable_poses(tm)
    else:
        z0 = tm.vertices[:, 2].min()
        poses, probs = np.eye(4)[None].copy(), np.ones(1)
        poses[0, 2, 3] = -z0
    return ObjectModel(
        vertices=np.asarray(tm.vertices, dtype=np.float64),
        faces=np.asarray(tm.faces, dtype=np.int64),
        mass_kg=float(mass_kg),
        center_of_mass=com,
        name=name,
        stable_poses=poses,
        stable_pose_probabilities=probs,
        source=source,
        repairs=result.repairs,
    )


def _repairs_tried(repairs) -> str:
    return f" (after: {'; '.join(repairs)})" if repairs else ""


def _next_option(repair: str) -> str:
    if repair == "strict":
        return "repair='auto' (--repair auto) fills holes and unites parts"
    if repair == "auto":
        return (
            "repair='remesh' (--repair remesh) rebuilds a closed surface from an open, panelled "
            "or self-intersecting model; repair='hull' (--repair hull) accepts its convex hull; "
            "require_closed=False with mass_kg accepts an open surface"
        )
    if repair == "remesh":
        return (
            "repair='hull' (--repair hull) accepts its convex hull; require_closed=False with "
            "mass_kg accepts an open surface"
        )
    return "require_closed=False with mass_kg accepts an open surface"


def load_object(
    path: str | Path,
    mass_kg: float | None = None,
    density_kg_m3: float | None = None,
    scale: float = 1.0,
    name: str | None = None,
    require_closed: bool = True,
    compute_poses: bool = True,
    repair: str = DEFAULT_REPAIR,
) -> ObjectModel:
    """Read a mesh file (OBJ, STL, PLY, GLB/GLTF, OFF) into a validated :class:`ObjectModel`.

    Parameters
    ----------
    path : str or Path
        Mesh file. Multi-part files (several OBJ groups, a GLB scene) are merged into one mesh.
    mass_kg, density_kg_m3 : float, optional
        At most one. Without either, the density of water is assumed.
    scale : float
        Multiplies vertex coordinates (use 0.001 for a file in millimetres).
    name : str, optional
        Defaults to the file's stem.
    require_closed : bool
        Raise :class:`MeshError` if the mesh is not a closed volume after repair.
    compute_poses : bool
        Compute stable poses (fast: they use a decimated convex hull).
    repair : {"strict", "auto", "remesh", "hull"}
        How far the repair ladder of :mod:`suctionkit.repair` may go: ``"strict"`` only
        lossless clean-up, ``"auto"`` (default) also fills holes of any size and makes the mesh
        manifold (uniting overlapping parts), ``"remesh"`` also rebuilds a closed surface from
        an open, panelled or self-intersecting model, ``"hull"`` also falls back to the convex
        hull. No step ever turns a closed mesh into an open one; the steps taken, with the
        volume where a step changes it, are in ``repairs``.

    Raises
    ------
    MeshError
        Unreadable file, unknown format, empty, non-finite, wrong units, all faces degenerate,
        or not a closed volume.
    """
    import trimesh

    path = Path(path)
    check_repair_mode(repair)
    if not path.is_file():
        raise MeshError(f"{path}: no such mesh file")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise MeshError(
            f"{path}: unsupported mesh format {path.suffix!r}; use one of {MESH_SUFFIXES}"
        )
    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for corrupt files
        raise MeshError(
            f"{path}: could not be read as a mesh ({type(exc).__name__}: {exc})"
        ) from exc
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(f"{path}: holds no triangles")
    if not (np.isfinite(scale) and scale > 0):
        raise MeshError(f"{path}: scale={scale!r} must be a positive finite number")
    if scale != 1.0:
        loaded = trimesh.Trimesh(np.asarray(loaded.vertices) * scale, loaded.faces, process=False)
    return create_object(
        loaded,
        name=name or path.stem,
        mass_kg=mass_kg,
        density_kg_m3=density_kg_m3,
        source=str(path),
        require_closed=require_closed,
        compute_poses=compute_poses,
        repair=repair,
    )


def create_box(extents_m=(0.1, 0.1, 0.05), mass_kg: float | None = 1.0, name: str = "box"):
    """A box centred at the origin, for tests and examples."""
    import trimesh

    return create_object(trimesh.creation.box(extents=extents_m), name=name, mass_kg=mass_kg)


def create_cylinder(radius_m=0.03, height_m=0.1, sections: int = 64, mass_kg=1.0, name="cylinder"):
    """A cylinder along z centred at the origin."""
    import trimesh

    mesh = trimesh.creation.cylinder(radius=radius_m, height=height_m, sections=sections)
    return create_object(mesh, name=name, mass_kg=mass_kg)


def create_sphere(radius_m=0.005, subdivisions: int = 3, mass_kg=0.05, name="sphere"):
    """An icosphere centred at the origin."""
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius_m)
    return create_object(mesh, name=name, mass_kg=mass_kg)
