"""Mesh repair for real-world files: a ladder of steps, each kept only if it makes things better.

Meshes from CAD exports, scans and simulators are rarely clean: duplicated vertices, faces stored
twice, inconsistent winding, small holes, several overlapping parts. :func:`repair_mesh` walks a
ladder of repairs chosen by ``repair``:

``"strict"``
    Only lossless clean-up: merge duplicate vertices, drop duplicate faces and faces that repeat
    a vertex index, make winding consistent and normals point outward.
``"auto"`` (the default)
    Then fill holes, weld vertices a little farther apart (cracks), and make the mesh manifold
    with manifold3d: coincident open edges are merged and overlapping closed parts are united
    by a boolean union.
``"hull"``
    Then, as a last resort, the convex hull of the vertices (an opt-in: it fills every concavity
    and changes the object).

Every step is re-checked: a step that would turn a closed mesh into an open one, or leave more
open edges than before, is undone. Zero-area ("sliver") faces are kept: in a closed mesh such a
face often closes a crack (a T-junction of a CAD or STL export), so removing it would open the
mesh; it carries no area, volume or surface samples. Each step taken is returned as a sentence
for :attr:`~suctionkit.mesh.ObjectModel.repairs` and logged.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from suctionkit.constants import TOL
from suctionkit.errors import MeshError

log = logging.getLogger(__name__)

REPAIR_MODES = ("strict", "auto", "hull")
"""Accepted values of ``repair``, from least to most invasive."""
DEFAULT_REPAIR = "auto"
WELD_TOLERANCE_M = 1e-5
"""``auto`` welds vertices this close (0.01 mm) when the exact merge leaves cracks open."""
UNION_SIMPLIFY_TOLERANCES_M = (1e-6, 1e-5)
"""Edge-collapse tolerances tried, in order, to clean a boolean union of parts that is not
closed as it comes."""


@dataclass(frozen=True)
class RepairResult:
    """What :func:`repair_mesh` made of a mesh.

    Attributes
    ----------
    mesh : trimesh.Trimesh
        The repaired mesh (a new object; the input is not modified).
    closed : bool
        Watertight, consistently wound, positive volume.
    repairs : tuple of str
        The steps that changed the mesh, in order.
    cause : str
        Why the mesh is not closed (``""`` when it is).
    """

    mesh: object
    closed: bool
    repairs: tuple[str, ...]
    cause: str


def check_repair_mode(repair: str) -> str:
    """``repair`` if it is one of :data:`REPAIR_MODES`, else :class:`MeshError` naming them."""
    if repair not in REPAIR_MODES:
        from suctionkit.errors import did_you_mean

        raise MeshError(
            f"repair={repair!r} is unknown{did_you_mean(repair, REPAIR_MODES)} "
            f"(accepted: {', '.join(REPAIR_MODES)})"
        )
    return repair


def count_open_edges(mesh) -> int:
    """Edges not shared by exactly two faces (boundary and non-manifold edges)."""
    edges = np.sort(np.asarray(mesh.edges), axis=1)
    if len(edges) == 0:
        return 0
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int(np.sum(counts != 2))


def is_closed(mesh) -> bool:
    """Watertight, consistently wound and enclosing a positive volume."""
    return bool(
        len(mesh.faces) > 0
        and mesh.is_watertight
        and mesh.is_winding_consistent
        and mesh.volume > 0
    )


def _state(mesh) -> tuple[bool, int]:
    return is_closed(mesh), count_open_edges(mesh)


def _better_or_equal(before: tuple[bool, int], after: tuple[bool, int]) -> bool:
    """A step is kept iff it does not open a closed mesh and adds no open edges."""
    if before[0] and not after[0]:
        return False
    if after[0] and not before[0]:
        return True
    return after[1] <= before[1]


def _orient(mesh) -> None:
    import trimesh

    trimesh.repair.fix_winding(mesh)
    trimesh.repair.fix_normals(mesh)


def _merged(mesh, tolerance_m: float):
    out = mesh.copy()
    out.merge_vertices(digits_vertex=int(round(-np.log10(tolerance_m))))
    return out


def _without_duplicate_and_collapsed_faces(mesh):
    """Drop faces stored twice and faces that repeat a vertex index (edges, not triangles)."""
    out = mesh.copy()
    faces = np.asarray(out.faces)
    collapsed = (
        (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 0] == faces[:, 2])
    )
    keep = ~collapsed
    keep[~collapsed] &= _first_occurrence(faces[~collapsed])
    out.update_faces(keep)
    out.remove_unreferenced_vertices()
    return out


def _first_occurrence(faces: np.ndarray) -> np.ndarray:
    """(F,) bool: a face whose vertex set was not seen in an earlier face."""
    _, first = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
    mask = np.zeros(len(faces), dtype=bool)
    mask[first] = True
    return mask


def _filled(mesh):
    import trimesh

    out = mesh.copy()
    trimesh.repair.fill_holes(out)
    return out


def _manifold_from(mesh):
    """A manifold3d ``Manifold`` of a mesh whose coincident open edges are merged, or None."""
    import manifold3d

    m = manifold3d.Mesh64(
        vert_properties=np.asarray(mesh.vertices, dtype=np.float64),
        tri_verts=np.asarray(mesh.faces, dtype=np.uint32),
    )
    m.merge()
    try:
        solid = manifold3d.Manifold(m)
    except Exception:  # manifold3d raises its own ManifoldError for a non-manifold mesh
        return None
    if solid.status() != manifold3d.Error.NoError or solid.is_empty():
        return None
    return solid


def _to_trimesh(solid):
    import trimesh

    out = solid.to_mesh64()
    return trimesh.Trimesh(
        np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts), process=False
    )


def _manifold_candidates(mesh):
    """Closed-solid candidates from manifold3d, most faithful first (generated lazily).

    The mesh as one solid with coincident open edges merged; then, when the mesh has several
    connected parts that are each closed (overlapping convex decompositions, multi-part files),
    their boolean union, also with edges shorter than :data:`UNION_SIMPLIFY_TOLERANCES_M`
    collapsed (a union of touching parts leaves slivers).
    """
    import manifold3d

    parts = mesh.split(only_watertight=False)
    if len(parts) > 1:
        solids = []
        for part in parts:
            part = part.copy()
            _orient(part)
            solid = _manifold_from(part) if is_closed(part) else None
            if solid is None:
                solids = None
                break
            solids.append(solid)
        if solids:
            union = manifold3d.Manifold.batch_boolean(solids, manifold3d.OpType.Add)
            yield "united its parts with a boolean union (manifold3d)", union
            for tolerance_m in UNION_SIMPLIFY_TOLERANCES_M:
                yield (
                    "united its parts with a boolean union (manifold3d) and collapsed "
                    f"edges shorter than {tolerance_m:g} m",
                    union.simplify(tolerance_m),
                )
    solid = _manifold_from(mesh)
    if solid is not None:
        yield "made it manifold (manifold3d merged coincident edges)", solid


def repair_mesh(mesh, repair: str = DEFAULT_REPAIR, label: str = "mesh") -> RepairResult:
    """Repair a mesh towards a closed, outward-oriented volume without ever making it worse.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Not modified.
    repair : {"strict", "auto", "hull"}
        How far up the ladder to go (see the module docstring).
    label : str
        Names the mesh in log messages.

    Returns
    -------
    RepairResult
    """
    import trimesh

    check_repair_mode(repair)
    repairs: list[str] = []
    tm = trimesh.Trimesh(
        np.asarray(mesh.vertices, dtype=np.float64),
        np.asarray(mesh.faces, dtype=np.int64),
        process=False,
    )
    state = _state(tm)

    def attempt(description: str, candidate) -> None:
        nonlocal tm, state
        if candidate is None:
            return
        if (
            len(candidate.faces) == len(tm.faces)
            and np.array_equal(candidate.faces, tm.faces)
            and np.array_equal(candidate.vertices, tm.vertices)
        ):
            return
        new_state = _state(candidate)
        if _better_or_equal(state, new_state):
            tm, state = candidate, new_state
            repairs.append(description)
            log.info("%s: %s", label, description)
        else:
            log.debug("%s: undone (it would leave the mesh more open): %s", label, description)

    def oriented(candidate):
        candidate = candidate.copy()
        _orient(candidate)
        return candidate

    n_vertices = len(tm.vertices)
    merged = _merged(tm, TOL.merge_vertices_m)
    attempt(
        f"merged {n_vertices - len(merged.vertices)} duplicate vertices",
        merged if len(merged.vertices) < n_vertices else None,
    )
    n_faces = len(tm.faces)
    cleaned = _without_duplicate_and_collapsed_faces(tm)
    attempt(
        f"removed {n_faces - len(cleaned.faces)} duplicate or collapsed faces",
        cleaned if len(cleaned.faces) < n_faces else None,
    )
    if len(tm.faces) == 0:
        raise MeshError(f"{label}: every face is degenerate (zero area)")
    attempt("made winding consistent and normals point outward", oriented(tm))
    if repair != "strict" and not state[0]:
        before = len(tm.faces)
        filled = oriented(_filled(tm))
        attempt(f"filled holes with {len(filled.faces) - before} faces", filled)
    if repair != "strict" and not state[0]:
        welded = _merged(tm, WELD_TOLERANCE_M)
        if len(welded.vertices) < len(tm.vertices):
            welded = oriented(_without_duplicate_and_collapsed_faces(welded))
            attempt(f"welded vertices closer than {WELD_TOLERANCE_M:g} m to close cracks", welded)
    if repair != "strict" and (not state[0] or len(tm.split(only_watertight=False)) > 1):
        for description, solid in _manifold_candidates(tm):
            candidate = oriented(_to_trimesh(solid))
            if is_closed(candidate):
                attempt(description, candidate)
                break
    if repair == "hull" and not state[0]:
        hull = tm.convex_hull
        if is_closed(hull):
            tm, state = hull, _state(hull)
            description = "replaced by its convex hull (repair='hull', the last resort)"
            repairs.append(description)
            log.warning("%s: %s", label, description)
    cause = "" if state[0] else _cause(tm)
    return RepairResult(tm, state[0], tuple(repairs), cause)


def _cause(mesh) -> str:
    """Why a mesh is not a closed volume, in words."""
    n_open = count_open_edges(mesh)
    if n_open:
        return f"{n_open} edges are not shared by exactly two faces (holes or non-manifold edges)"
    if not mesh.is_winding_consistent:
        return "its faces cannot be wound consistently (a non-orientable surface)"
    return f"it encloses no positive volume (volume {mesh.volume:.3g})"
