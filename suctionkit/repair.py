"""Mesh repair for real-world files: a ladder of steps, each kept only if it makes things better.

Meshes from CAD exports, scans and simulators are rarely clean: duplicated vertices, faces stored
twice, inconsistent winding, small holes, several overlapping parts. :func:`repair_mesh` walks a
ladder of repairs chosen by ``repair``:

``"strict"``
    Only lossless clean-up: merge duplicate vertices, drop duplicate faces and faces that repeat
    a vertex index, make winding consistent and normals point outward.
``"auto"`` (the default)
    Then fill small (3- and 4-edge) holes, weld vertices a little farther apart (cracks), fill
    holes of any size on curved patches (Open3D's ``fill_holes`` triangulates each boundary loop
    on its best-fit plane; kept only if it closes the mesh), and make the mesh manifold with
    manifold3d: coincident open edges are merged and overlapping closed parts are united by a
    boolean union.
``"remesh"``
    Then, for open, panelled or self-intersecting models that ``auto`` cannot close, rebuild a
    closed surface from the model (an opt-in: it smooths detail finer than a grid cell, a
    quarter of the default suction cup's radius). See :func:`compute_remeshed`.
``"hull"``
    Then, as a last resort, the convex hull of the vertices (an opt-in: it fills every concavity
    and changes the object).

Every step is re-checked: a step that would turn a closed mesh into an open one, leave more
open edges than before, close a part into a flat sheet of no volume, or drop a part of the model
(shrink its bounding box), is undone. Zero-area ("sliver") faces are kept: in a closed mesh such a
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

REPAIR_MODES = ("strict", "auto", "remesh", "hull")
"""Accepted values of ``repair``, from least to most invasive."""
DEFAULT_REPAIR = "auto"
WELD_TOLERANCE_M = 1e-5
"""``auto`` welds vertices this close (0.01 mm) when the exact merge leaves cracks open."""
UNION_SIMPLIFY_TOLERANCES_M = (1e-6, 1e-5)
"""Edge-collapse tolerances tried, in order, to clean a boolean union of parts that is not
closed as it comes."""
MIN_RELATIVE_VOLUME = 1e-9
"""A closed mesh encloses more than this times the cube of its longest side (a 10 cm sheet of
paper, 0.1 mm thick, encloses 1e-3 times; two copies of one sheet, about 1e-17 times)."""
MAX_BOUNDS_SHRINK = 1e-3
"""A repair step may move no side of the bounding box inward by more than this fraction of the
longest side (welding moves vertices by 10 um; dropping a part moves a side by much more)."""
REMESH_CELLS_PER_CUP_RADIUS = 4
"""``remesh`` samples the model on a grid of cells this many times finer than the default
suction cup's radius (7.5 mm / 4 = 1.9 mm): detail the cup cannot tell apart survives, and a
seal test on the rebuilt surface sees the same curvature at the cup's scale."""
REMESH_MAX_CELLS = 128
"""At most this many cells along the longest side: larger objects get coarser cells (the cell
size is recorded in ``repairs``), which bounds the time to about a second."""
REMESH_MIN_CELLS = 24
"""At least this many cells along the longest side: small objects get finer cells."""
REMESH_RAY_PAIRS = 5
"""Pairs of opposite rays cast from each grid point; the point is inside iff for most pairs
both rays cross the surface an odd number of times (an odd count, so a vote has no ties). A
closed surface is crossed an even number of times along a whole line, so both halves agree;
one open sheet is crossed once, so its pairs never agree and a lone sheet encloses nothing."""
REMESH_MIN_PART_CELLS = 27
"""Connected inside regions of fewer grid cells than this (a 3 x 3 x 3 block, 5.6 mm across at
the default cells) are dropped: specks where rays graze an edge, too small for the cup."""
REMESH_SIMPLIFY_CELLS = 0.05
"""The rebuilt surface is simplified by manifold3d with this tolerance, in cells (it keeps
the surface within 0.1 mm of the isosurface and cuts its face count several-fold)."""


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
    """Watertight, consistently wound and enclosing a positive volume.

    Positive means more than :data:`MIN_RELATIVE_VOLUME` times the cube of the longest side: a
    flat sheet closed by a copy of itself (what a hole filler makes of an open panel) encloses
    a rounding error, not a volume.
    """
    if len(mesh.faces) == 0 or not (mesh.is_watertight and mesh.is_winding_consistent):
        return False
    return bool(mesh.volume > MIN_RELATIVE_VOLUME * float(np.max(mesh.extents)) ** 3)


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
    repair : {"strict", "auto", "remesh", "hull"}
        How far up the ladder to go (see the module docstring).
    label : str
        Names the mesh in log messages.

    Returns
    -------
    RepairResult
    """
    import trimesh

    check_repair_mode(repair)
    level = REPAIR_MODES.index(repair)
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
        if _has_flat_closed_part(candidate) and not _has_flat_closed_part(tm):
            log.debug("%s: undone (it would close a part with no volume): %s", label, description)
        elif _shrinks(tm, candidate):
            log.debug("%s: undone (it would drop part of the model): %s", label, description)
        elif _better_or_equal(state, new_state):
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
    cleaned_mesh, cleaned_state, cleaned_repairs = tm, state, list(repairs)
    auto = level >= REPAIR_MODES.index("auto")
    if auto and not state[0]:
        before = len(tm.faces)
        filled = oriented(_filled(tm))
        attempt(f"filled holes with {len(filled.faces) - before} faces", filled)
    if auto and not state[0]:
        welded = _merged(tm, WELD_TOLERANCE_M)
        if len(welded.vertices) < len(tm.vertices):
            welded = oriented(_without_duplicate_and_collapsed_faces(welded))
            attempt(f"welded vertices closer than {WELD_TOLERANCE_M:g} m to close cracks", welded)
    if auto and not state[0]:
        loops = compute_boundary_loops(tm)
        filled = _filled_any_size(tm)
        if filled is not None:
            filled = oriented(filled)
            if is_closed(filled):
                sizes = sorted((len(loop) for loop in loops), reverse=True)
                attempt(
                    f"filled {len(loops)} {'hole' if len(loops) == 1 else 'holes'} of "
                    f"{', '.join(map(str, sizes))} edges on curved patches with "
                    f"{len(filled.faces) - len(tm.faces)} faces (Open3D fill_holes); "
                    f"volume {filled.volume:.3g} m^3",
                    filled,
                )
    if auto and (not state[0] or len(tm.split(only_watertight=False)) > 1):
        for description, solid in _manifold_candidates(tm):
            candidate = oriented(_to_trimesh(solid))
            if is_closed(candidate):
                attempt(description, candidate)
                break
    if level >= REPAIR_MODES.index("remesh") and not state[0]:
        # Rebuilt from the model as loaded, not from what auto made of it: a hole filler
        # closes each open panel into a flat two-sided sheet, which no inside test can see.
        remeshed = compute_remeshed(cleaned_mesh)
        if remeshed is not None and _better_or_equal(cleaned_state, _state(remeshed.mesh)):
            tm, state = remeshed.mesh, _state(remeshed.mesh)
            discarded = len(repairs) - len(cleaned_repairs)
            repairs = cleaned_repairs + [remeshed.description]
            log.info(
                "%s: %s%s",
                label,
                remeshed.description,
                f" (instead of {discarded} auto steps that left it open)" if discarded else "",
            )
    if repair == "hull" and not state[0]:
        hull = tm.convex_hull
        if is_closed(hull):
            tm, state = hull, _state(hull)
            description = "replaced by its convex hull (repair='hull', the last resort)"
            repairs.append(description)
            log.warning("%s: %s", label, description)
    cause = "" if state[0] else _cause(tm)
    return RepairResult(tm, state[0], tuple(repairs), cause)


def _shrinks(mesh, candidate) -> bool:
    """The candidate's bounding box lost more than :data:`MAX_BOUNDS_SHRINK` of the mesh's
    longest side on some side: a step dropped a part (manifold3d drops parts of no volume)."""
    lo, hi = np.asarray(mesh.bounds)
    c_lo, c_hi = np.asarray(candidate.bounds)
    shrink = max(float(np.max(c_lo - lo)), float(np.max(hi - c_hi)))
    return shrink > MAX_BOUNDS_SHRINK * float(np.max(hi - lo))


def _has_flat_closed_part(mesh) -> bool:
    """A part of the mesh is closed but encloses no volume (see :func:`is_closed`): a filler
    closed an open panel with a copy of itself, and the panel would vanish from the object."""
    for part in mesh.split(only_watertight=True):
        if abs(part.volume) <= MIN_RELATIVE_VOLUME * float(np.max(part.extents)) ** 3:
            return True
    return False


def compute_boundary_loops(mesh) -> list[np.ndarray]:
    """The mesh's boundary edges grouped into connected loops.

    Returns
    -------
    list of (K, 2) int64
        The boundary edges (vertex indices) of each loop; edges used by more than two faces
        are not boundary edges and are left out.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    edges = np.sort(np.asarray(mesh.edges), axis=1)
    if len(edges) == 0:
        return []
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    boundary = unique[counts == 1]
    if len(boundary) == 0:
        return []
    n = len(mesh.vertices)
    graph = coo_matrix((np.ones(len(boundary)), (boundary[:, 0], boundary[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    edge_labels = labels[boundary[:, 0]]
    return [boundary[edge_labels == k] for k in np.unique(edge_labels)]


def _filled_any_size(mesh):
    """Every boundary loop triangulated by Open3D's ``fill_holes`` (no size limit), or None."""
    import open3d as o3d
    import trimesh

    o3d_mesh = o3d.t.geometry.TriangleMesh(
        o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float64)),
        o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.int64)),
    )
    try:
        filled = o3d_mesh.fill_holes(hole_size=float("inf"))
    except RuntimeError:  # Open3D reports a loop it cannot triangulate as a RuntimeError
        return None
    vertices = filled.vertex.positions.numpy().astype(np.float64)
    faces = filled.triangle.indices.numpy().astype(np.int64)
    if len(faces) <= len(mesh.faces) or len(vertices) != len(mesh.vertices):
        return None
    return trimesh.Trimesh(vertices, faces, process=False)


@dataclass(frozen=True)
class RemeshResult:
    """A closed surface rebuilt by :func:`compute_remeshed`.

    Attributes
    ----------
    mesh : trimesh.Trimesh
        Closed and oriented outward.
    pitch_m : float
        Grid cell size.
    shape : tuple of int
        Grid points along x, y, z.
    description : str
        The step as recorded in ``repairs``: method, cells, the new volume and its change.
    """

    mesh: object
    pitch_m: float
    shape: tuple[int, int, int]
    description: str


def compute_remesh_pitch(extents_m, cup_radius_m: float | None = None) -> float:
    """Grid cell size for :func:`compute_remeshed`: set from the cup size, within the limits.

    ``cup_radius_m / REMESH_CELLS_PER_CUP_RADIUS`` (default cup: 1.875 mm), made coarser if the
    longest side would need more than :data:`REMESH_MAX_CELLS` cells and finer if it would get
    fewer than :data:`REMESH_MIN_CELLS`.
    """
    if cup_radius_m is None:
        from suctionkit.cup import SuctionCup

        cup_radius_m = SuctionCup().radius_m
    longest = float(np.max(extents_m))
    pitch = cup_radius_m / REMESH_CELLS_PER_CUP_RADIUS
    pitch = max(pitch, longest / REMESH_MAX_CELLS)
    return min(pitch, longest / REMESH_MIN_CELLS)


def _ray_directions(n: int) -> np.ndarray:
    """(n, 3) float32: unit vectors spread over the upper half sphere (a Fibonacci spiral),
    none along an axis (axis-aligned rays would graze the faces of axis-aligned CAD models)."""
    i = np.arange(n) + 0.5
    polar = np.arccos(1.0 - i / n)
    azimuth = np.pi * (1.0 + np.sqrt(5.0)) * i + 0.1
    return np.stack(
        [np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], axis=1
    ).astype(np.float32)


def _parity_vote(vertices, faces, points) -> np.ndarray:
    """(P,) bool: for most pairs of opposite rays from a point, both rays cross the triangles
    an odd number of times."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(vertices, dtype=np.float32)),
        o3d.core.Tensor(np.asarray(faces, dtype=np.uint32)),
    )
    votes = np.zeros(len(points), dtype=np.int32)
    for direction in _ray_directions(REMESH_RAY_PAIRS):
        odd = np.ones(len(points), dtype=bool)
        for sign in (1.0, -1.0):
            rays = np.hstack([points, np.broadcast_to(sign * direction, points.shape)])
            odd &= scene.count_intersections(o3d.core.Tensor(rays)).numpy() % 2 == 1
        votes += odd
    return 2 * votes > REMESH_RAY_PAIRS


def compute_occupancy(mesh, points) -> np.ndarray:
    """(P,) bool: which points lie inside the model, for open and overlapping models too.

    The closed parts each decide for the points in their bounding box (so parts that overlap
    count as one solid, not as a crossing count of two); the open parts (panels, shells with
    holes) decide together, by a majority of :data:`REMESH_RAY_PAIRS` pairs of opposite rays
    that both cross them an odd number of times, so a gap between panels lets few rays out.

    Parameters
    ----------
    mesh : trimesh.Trimesh
    points : (P, 3) float32

    Returns
    -------
    (P,) bool
    """
    inside = np.zeros(len(points), dtype=bool)
    open_parts = []
    for part in mesh.split(only_watertight=False):
        if not part.is_watertight:
            open_parts.append(part)
            continue
        lo, hi = part.bounds
        box = np.all((points >= lo) & (points <= hi), axis=1)
        if np.any(box):
            inside[box] |= _parity_vote(part.vertices, part.faces, points[box])
    if open_parts:
        import trimesh

        together = trimesh.util.concatenate(open_parts)
        inside |= _parity_vote(together.vertices, together.faces, points)
    return inside


def compute_remeshed(mesh, cup_radius_m: float | None = None) -> RemeshResult | None:
    """A closed surface rebuilt from an open, panelled or self-intersecting model, or None.

    The model is sampled on a grid of cells of :func:`compute_remesh_pitch` (set from the cup
    size) reaching two cells past its bounds; each grid point is inside or outside by
    :func:`compute_occupancy`, cavities that the inside encloses are filled (a suction gripper
    sees the outside; overlaps of open parts leave such voids), inside regions smaller than
    :data:`REMESH_MIN_PART_CELLS` cells are dropped, and the isosurface of the
    signed distance to the model (Open3D's ray casting scene and ``create_isosurfaces``) is the
    new surface, which manifold3d makes manifold and simplifies by
    :data:`REMESH_SIMPLIFY_CELLS` cells.

    Parameters
    ----------
    mesh : trimesh.Trimesh
    cup_radius_m : float, optional
        Radius of the cup the cells are set from (default: :class:`~suctionkit.cup.SuctionCup`).

    Returns
    -------
    RemeshResult or None
        None if nothing inside was found or the rebuilt surface is not closed.
    """
    import open3d as o3d
    import trimesh
    from scipy import ndimage

    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    pitch = compute_remesh_pitch(hi - lo, cup_radius_m)
    pad = 2
    shape = np.ceil((hi - lo) / pitch).astype(int) + 1 + 2 * pad
    # Centred on the model and shifted off the cells by a fraction of a cell, so that no face of
    # an axis-aligned model lies exactly on grid points (a zero of the distance on the grid
    # makes the isosurface non-manifold there).
    origin = (lo + hi) / 2 - (shape - 1) * pitch / 2 + pitch * np.array([0.123, 0.234, 0.345])
    axes = [origin[i] + pitch * np.arange(shape[i]) for i in range(3)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    points = points.astype(np.float32)
    inside = ndimage.binary_fill_holes(compute_occupancy(mesh, points).reshape(shape))
    labels, n_regions = ndimage.label(inside)
    if n_regions == 0:
        return None
    sizes = np.bincount(labels.ravel(), minlength=n_regions + 1)
    sizes[0] = 0
    inside = (sizes >= REMESH_MIN_PART_CELLS)[labels]
    if not inside.any():
        return None
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(vertices.astype(np.float32)),
        o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)),
    )
    distance = scene.compute_distance(o3d.core.Tensor(points)).numpy().reshape(shape)
    signed = np.where(inside, -distance, distance).astype(np.float32)
    signed[signed == 0] = np.float32(1e-9)  # a grid point on the surface counts as outside
    surface = o3d.t.geometry.TriangleMesh.create_isosurfaces(o3d.core.Tensor(signed), [0.0])
    # create_isosurfaces reads the volume as [z, y, x] and returns (x, y, z) in cells.
    iso_vertices = surface.vertex.positions.numpy()[:, ::-1].astype(np.float64) * pitch + origin
    iso = trimesh.Trimesh(iso_vertices, surface.triangle.indices.numpy(), process=False)
    solid = _manifold_from(iso)
    if solid is None:
        return None
    rebuilt = _to_trimesh(solid.simplify(REMESH_SIMPLIFY_CELLS * pitch))
    _orient(rebuilt)
    if not is_closed(rebuilt):
        return None
    volume = float(rebuilt.volume)
    reference = abs(float(trimesh.Trimesh(vertices, mesh.faces, process=False).volume))
    change = f", {100.0 * (volume / reference - 1.0):+.1f} %" if reference > 0 else ""
    description = (
        f"rebuilt a closed surface from the model (repair='remesh': inside/outside by ray "
        f"parity on a {shape[0]}x{shape[1]}x{shape[2]} grid of {pitch * 1e3:.3g} mm cells, "
        f"isosurface of the signed distance, {len(rebuilt.faces)} faces); volume "
        f"{volume:.3g} m^3 against the input surface's signed volume {reference:.3g} m^3"
        f"{change}"
    )
    return RemeshResult(rebuilt, pitch, tuple(int(n) for n in shape), description)


def _cause(mesh) -> str:
    """Why a mesh is not a closed volume, in words."""
    n_open = count_open_edges(mesh)
    if n_open:
        return f"{n_open} edges are not shared by exactly two faces (holes or non-manifold edges)"
    if not mesh.is_winding_consistent:
        return "its faces cannot be wound consistently (a non-orientable surface)"
    return f"it encloses no positive volume (volume {mesh.volume:.3g})"
