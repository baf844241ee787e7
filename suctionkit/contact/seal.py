"""Seal formation of the compliant suction cup (paper Sec. IV-A and Appendix II).

The cup is a conical spring system: a right pyramid whose base is a regular n-gon of
circumradius r (the contact ring) and whose apex sits at height h above it. A grasp
``(p, v)`` places the undeformed cup with its axis on the approach line; every base vertex and
``k`` points along every perimeter spring are projected along ``v`` onto the mesh with one
batched ray cast, the apex is placed by the (sign-corrected) rule of Appendix II, and the seal
is feasible iff

1. every rim ray hits the mesh (otherwise ``"no_contact"``: an edge, an overhang, an object
   smaller than the cup),
2. every interior ray hits it (otherwise ``"hole"``: a through hole inside the contact ring).
   The centre and a few rays at r/2 are cast for every grasp; a grasp that passes every other
   test also casts a hexagonal lattice of rays over the whole ring (:data:`MIN_HOLE_DIAMETER_M`),
   so that any through-hole of 2 mm or more inside the ring is found at every roll,
3. no hit lies inside the cone between the rim and the apex (otherwise ``"cone_collision"``;
   the rays start behind the cup, so this also covers collisions during the approach): an
   interior hit above the cone surface, a grasp point hidden behind another surface, or a
   rim sample more than ``TOL.cone_clearance_m`` above the chord between its vertices (the
   edge of a flat cone face),
4. every perimeter, flexion and cone spring changes length by at most ``cup.max_stretch``
   (otherwise ``"stretch"``).

Reasons are reported in that order of precedence, except that a grasp whose springs are
over-stretched is ``"stretch"`` rather than a rim-sample ``"cone_collision"`` (both happen when
the ring straddles a convex edge; the verdict is the same), and that a hole found only by the
lattice is reported for grasps that pass every other test (one that already fails keeps its
first reason; the verdict is the same).

All geometry is computed in the cup frame, where the planar offsets of every ray are fixed by
the cup and only the hit depths along ``v`` vary, so the whole batch is a few array operations
on ``(N, K)`` depth arrays after one ``cast_rays`` call.
"""

from __future__ import annotations

import enum
import logging
import weakref
from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np

from suctionkit.constants import TOL
from suctionkit.cup import SuctionCup
from suctionkit.errors import GraspError
from suctionkit.geometry import compute_frames

log = logging.getLogger(__name__)


class SealReason(enum.IntEnum):
    """Why a grasp does or does not seal (stored as ``int8`` codes in :class:`SealResult`)."""

    SEALED = 0
    """Every spring lies on the surface within the stretch limit."""
    INVALID = 1
    """Degenerate grasp: zero or non-finite approach or point, or point far from the surface."""
    NO_CONTACT = 2
    """A rim ray missed the mesh: part of the ring hangs over an edge or past a small object."""
    HOLE = 3
    """An interior ray (centre or r/2) missed: a through hole inside the contact ring."""
    CONE_COLLISION = 4
    """The mesh enters the cone between rim and apex (in contact or during the approach)."""
    STRETCH = 5
    """A spring changes length by more than ``SuctionCup.max_stretch``."""


MIN_HOLE_DIAMETER_M = 0.002
"""Through-holes of this diameter or more whose opening lies inside the contact ring (its
inscribed circle, radius ``r cos(pi / n)``) are always found: the hole lattice's covering radius
is 0.9 of the hole's radius, so some lattice ray passes through the hole at any roll."""

HOLE_COVERING_FRACTION = 0.9
"""Covering radius of the hole lattice as a fraction of ``MIN_HOLE_DIAMETER_M / 2`` (below 1, so
the nearest lattice point to a hole's centre is strictly inside the hole)."""

SEAL_CHUNK_ROWS = 65536
"""Grasp rows per ray cast (about 2.4 M rays, 58 MB of float32 rays with the default cup)."""

REASON_NAMES = tuple(reason.name.lower() for reason in SealReason)
"""``REASON_NAMES[code]`` is the name of a :class:`SealReason` code."""


@dataclass(frozen=True)
class CupRays:
    """Planar offsets of every ray cast for one grasp, in the cup frame (fixed by the cup).

    Ray 0 is the centre, rays ``1 .. 1 + num_interior`` are at r/2 on the angles of the even
    vertices, and the rest are the rim: vertex i is rim sample ``i * (k + 1)`` and the ``k``
    samples after it lie on the chord from vertex i to vertex i + 1.

    Attributes
    ----------
    offsets : (K, 2) float64
        ``(x, y)`` offsets in metres in the plane orthogonal to the approach.
    interior_vertex : (I,) int64
        Index of the vertex whose angle each r/2 interior ray shares.
    rim_fraction : (k + 1,) float64
        Position ``j / (k + 1)`` of each rim sample along its chord.
    """

    offsets: np.ndarray
    interior_vertex: np.ndarray
    rim_fraction: np.ndarray
    homogeneous: np.ndarray
    """(K, 4) float32 rows ``(x, y, 1, 1)`` used to build rays with one matrix product."""
    hole_homogeneous: np.ndarray
    """(H, 4) float32 rows ``(x, y, 1, 1)`` of the hole lattice (:func:`create_hole_lattice`),
    cast only for grasps that pass every other test."""

    @property
    def num_rays(self) -> int:
        return len(self.offsets)

    @property
    def num_interior(self) -> int:
        return len(self.interior_vertex)


@lru_cache(maxsize=16)
def _cup_rays(radius_m: float, num_vertices: int, num_spring_samples: int) -> CupRays:
    n, k = num_vertices, num_spring_samples
    phi = 2.0 * np.pi * np.arange(n) / n
    vertices = radius_m * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    interior_vertex = np.arange(0, n, 2)
    interior = 0.5 * vertices[interior_vertex]
    fraction = np.arange(k + 1) / (k + 1)
    nxt = np.roll(vertices, -1, axis=0)
    rim = vertices[:, None] * (1.0 - fraction[:, None]) + nxt[:, None] * fraction[:, None]
    offsets = np.concatenate([np.zeros((1, 2)), interior, rim.reshape(-1, 2)])
    homogeneous = np.concatenate([offsets, np.ones((len(offsets), 2))], axis=1).astype(np.float32)
    lattice = create_hole_lattice(radius_m * np.cos(np.pi / n))
    hole_homogeneous = np.concatenate([lattice, np.ones((len(lattice), 2))], axis=1).astype(
        np.float32
    )
    for arr in (offsets, interior_vertex, fraction, homogeneous, hole_homogeneous):
        arr.setflags(write=False)
    return CupRays(offsets, interior_vertex, fraction, homogeneous, hole_homogeneous)


def create_hole_lattice(
    inner_radius_m: float, hole_diameter_m: float = MIN_HOLE_DIAMETER_M
) -> np.ndarray:
    """Planar offsets of a hexagonal lattice of rays that meets every hole of
    ``hole_diameter_m`` whose opening lies within ``inner_radius_m`` of the cup's axis.

    A hexagonal lattice of spacing ``s`` has covering radius ``s / sqrt(3)``: every point of the
    plane is that close to a lattice point. With a covering radius ``c`` below the hole's radius
    ``a``, the lattice point nearest a hole's centre lies inside the hole, whatever the roll of
    the lattice about the axis. Holes inside the circle of radius ``R`` have centres within
    ``R - a``, so the lattice points within ``R - a + c`` suffice.

    Returns
    -------
    (H, 2) float64
        Offsets in metres (about 60 for the default 15 mm cup).
    """
    a = 0.5 * hole_diameter_m
    c = HOLE_COVERING_FRACTION * a
    spacing = c * np.sqrt(3.0)
    reach = inner_radius_m - a + c
    if reach <= 0:
        return np.zeros((1, 2))
    k = int(np.ceil(reach / spacing)) + 2
    i, j = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="ij")
    x = spacing * (i + 0.5 * j)
    y = spacing * (np.sqrt(3.0) / 2.0) * j
    points = np.stack([x.ravel(), y.ravel()], axis=1)
    return points[np.hypot(points[:, 0], points[:, 1]) <= reach]


def compute_cup_rays(cup: SuctionCup) -> CupRays:
    """The fixed ray pattern of a cup (cached); ``.num_rays`` rays are cast per grasp."""
    return _cup_rays(float(cup.radius_m), int(cup.num_vertices), int(cup.num_spring_samples))


@dataclass(frozen=True, eq=False)
class SealResult:
    """Seal formation for a batch of N grasps; every array is ``(N, ...)``.

    Attributes
    ----------
    valid : (N,) bool
        False for degenerate grasps (zero or non-finite approach or point, or a point farther
        than the surface tolerance from the surface along its approach).
    sealed : (N,) bool
    max_stretch : (N,) float64
        Largest ``|L / L0 - 1|`` over all 3n springs (a fraction; the paper's SS metric).
        ``+inf`` where a rim ray missed or the grasp is invalid.
    reason : (N,) int8
        :class:`SealReason` codes; see :attr:`reason_names`.
    contact_points : (N, 3) float64
        The grasp point re-projected onto the surface along ``v`` (the centre ray's hit; where
        the centre ray missed, the point on the approach line at the rim's mean depth).
    frames : (N, 3, 3) float64
        Contact frames, columns ``x, y, z = v`` (including the roll).
    perimeter : (N, n, 3) float64
        Projected base vertices ``x_i`` (NaN where a ray missed).
    rim : (N, n * (k + 1), 3) float64
        Projected rim samples; vertex i is ``rim[:, i * (k + 1)]``.
    apex : (N, 3) float64
        The apex ``a = p' - t v`` (NaN where a rim ray missed).
    perimeter_stretch, flexion_stretch, cone_stretch : (N, n) float64
        Signed relative length change ``L / L0 - 1`` of the perimeter spring ``v_i -> v_{i+1}``
        (measured along the surface, through the rim samples), the flexion spring
        ``v_i -> v_{i+2}`` and the cone spring ``v_i -> a``. NaN where undefined.

    Invalid rows have NaN geometry and stretches, ``max_stretch = inf`` and ``sealed = False``.
    """

    valid: np.ndarray
    sealed: np.ndarray
    max_stretch: np.ndarray
    reason: np.ndarray
    contact_points: np.ndarray
    frames: np.ndarray
    perimeter: np.ndarray
    rim: np.ndarray
    apex: np.ndarray
    perimeter_stretch: np.ndarray
    flexion_stretch: np.ndarray
    cone_stretch: np.ndarray

    def __len__(self) -> int:
        return len(self.valid)

    @property
    def reason_names(self) -> list[str]:
        """Name of each row's reason: ``"sealed"``, ``"invalid"``, ``"no_contact"``,
        ``"hole"``, ``"cone_collision"`` or ``"stretch"``."""
        return [REASON_NAMES[code] for code in self.reason]


@dataclass(frozen=True, eq=False)
class SealCore:
    """What the batched seal computation yields, without the drawing geometry.

    Used by :func:`compute_seal` and by the robust metric, which only needs the verdict and
    the contact frames of many perturbed samples.

    Attributes
    ----------
    valid, sealed : (M,) bool
    reason : (M,) int8
    max_stretch : (M,) float64
    contact_points : (M, 3) float64
    base_points : (M, 3) float64
        The grasp points the rays were cast around (NaN where invalid).
    frames : (M, 3, 3) float64
    depth : (M, K) float64
        Hit depth of every ray along ``v`` relative to the grasp point's base plane
        (``+inf`` on a miss), ordered as :class:`CupRays`.
    apex_depth : (M,) float64
        Depth of the apex along ``v`` relative to the grasp point.
    stretch : (M, 3, n) float64
        Signed perimeter, flexion and cone stretches.
    """

    valid: np.ndarray
    sealed: np.ndarray
    reason: np.ndarray
    max_stretch: np.ndarray
    contact_points: np.ndarray
    base_points: np.ndarray
    frames: np.ndarray
    depth: np.ndarray
    apex_depth: np.ndarray
    stretch: np.ndarray


def compute_seal(
    obj,
    grasps,
    cup: SuctionCup | None = None,
    rng: np.random.Generator | None = None,
    *,
    surface_tolerance_m: float | None = None,
) -> SealResult:
    """Whether each grasp forms a seal, with the deformed cup geometry.

    Parameters
    ----------
    obj : ObjectModel
        The object; its ``raycasting_scene`` is used for all projections.
    grasps : SuctionGrasps
        N grasps in the object frame (``grasps.frame`` should be ``"object"``).
    cup : SuctionCup, optional
        Defaults to ``SuctionCup()``.
    rng : numpy.random.Generator, optional
        Draws a uniform random roll of the cup about each approach. ``None`` uses roll 0
        (deterministic).
    surface_tolerance_m : float, optional
        A grasp whose point is farther than this from the surface along its approach is
        invalid. Defaults to ``TOL.surface_distance_m`` (2 mm: twice the 1 mm standard
        deviation of the grasp-point perturbation, so planner candidates with some noise
        pass, while a point centimetres off the surface does not). ``inf`` disables the check
        (the cup then seals wherever the approach line first meets the surface). A point whose
        approach line misses the mesh altogether stays valid and is reported as ``"hole"``
        (the rim lands around it, e.g. a drilled hole) or ``"no_contact"``. A point on the
        surface that the approach reaches only through another part of the object is valid
        and reported as ``"cone_collision"``.

    Returns
    -------
    SealResult

    Examples
    --------
    >>> from suctionkit.mesh import create_box
    >>> from suctionkit.grasp import SuctionGrasps
    >>> box = create_box((0.1, 0.1, 0.05))
    >>> g = SuctionGrasps.from_arrays([[0, 0, 0.025]], [[0, 0, -1]])
    >>> compute_seal(box, g).reason_names
    ['sealed']
    """
    cup = SuctionCup() if cup is None else cup
    if grasps.frame != "object":
        log.warning(
            "compute_seal got grasps in frame %r; they are used as object-frame", grasps.frame
        )
    tol = TOL.surface_distance_m if surface_tolerance_m is None else float(surface_tolerance_m)
    if not tol >= 0:
        raise GraspError(f"surface_tolerance_m={surface_tolerance_m!r} must be >= 0 (or inf)")
    n_grasps = len(grasps)
    roll = 0.0 if rng is None else rng.uniform(0.0, 2.0 * np.pi, n_grasps)
    core = compute_seal_core(
        obj, grasps.points, grasps.approaches, cup, roll, surface_tolerance_m=tol
    )
    return _to_seal_result(core, cup)


def compute_seal_core(
    obj,
    points: np.ndarray,
    approaches: np.ndarray,
    cup: SuctionCup,
    roll_rad: np.ndarray | float = 0.0,
    surface_tolerance_m: float | np.ndarray = TOL.surface_distance_m,
) -> SealCore:
    """Batched seal computation over raw arrays (one ``cast_rays`` call for the whole batch).

    Parameters
    ----------
    obj : ObjectModel
    points : (M, 3) float
        Grasp points in the object frame.
    approaches : (M, 3) float
        Unit approach directions; rows whose norm is not 1 (within ``TOL.unit_norm``) or that
        are non-finite are invalid.
    cup : SuctionCup
    roll_rad : (M,) float or float
        Roll of the cup about each approach.
    surface_tolerance_m : float or (M,) float
        See :func:`compute_seal`; per row where an array (``inf`` for perturbed samples).

    Returns
    -------
    SealCore

    Notes
    -----
    Batches longer than :data:`SEAL_CHUNK_ROWS` are processed in blocks of that many rows
    (one ray cast each) to bound memory; the results do not depend on the block size.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    approaches = np.asarray(approaches, dtype=np.float64).reshape(-1, 3)
    m = len(points)
    roll = np.broadcast_to(np.asarray(roll_rad, dtype=np.float64), (m,))
    tol = np.broadcast_to(np.asarray(surface_tolerance_m, dtype=np.float64), (m,))
    if m <= SEAL_CHUNK_ROWS:
        return _seal_core_block(obj, points, approaches, cup, roll, tol)
    blocks = [
        _seal_core_block(obj, points[s], approaches[s], cup, roll[s], tol[s])
        for s in (slice(i, i + SEAL_CHUNK_ROWS) for i in range(0, m, SEAL_CHUNK_ROWS))
    ]
    return SealCore(
        **{f.name: np.concatenate([getattr(b, f.name) for b in blocks]) for f in fields(SealCore)}
    )


def _seal_core_block(obj, points, approaches, cup, roll_rad, tol) -> SealCore:
    import open3d as o3d

    m = len(points)
    n, k = cup.num_vertices, cup.num_spring_samples
    rays = compute_cup_rays(cup)
    n_int = rays.num_interior
    n_rays = rays.num_rays

    norms = np.linalg.norm(approaches, axis=1)
    ok = (
        np.all(np.isfinite(points), axis=1)
        & np.isfinite(norms)
        & (np.abs(norms - 1.0) <= TOL.unit_norm)
    )
    # Degenerate rows are computed with a harmless stand-in and masked at the end.
    p = np.where(ok[:, None], points, 0.0)
    v = np.where(ok[:, None], approaches / np.where(ok, norms, 1.0)[:, None], [0.0, 0.0, 1.0])
    frames = compute_frames(v, roll_rad)

    ray_array, standoff = compute_cup_ray_array(obj, p, v, frames, cup)
    if m:
        rays_o3d = o3d.core.Tensor.from_numpy(ray_array.reshape(-1, 6))
        hits = obj.raycasting_scene.cast_rays(rays_o3d)
        t_hit = hits["t_hit"].numpy().reshape(m, n_rays).astype(np.float64)
    else:
        t_hit = np.zeros((0, n_rays))
    depth = t_hit - standoff[:, None]  # +inf on a miss

    centre = depth[:, 0]
    interior = depth[:, 1 : 1 + n_int]
    rim = depth[:, 1 + n_int :].reshape(m, n, k + 1)
    vert = rim[:, :, 0]
    centre_hit = np.isfinite(centre)
    rim_hit = np.all(np.isfinite(rim), axis=(1, 2))
    interior_hit = centre_hit & np.all(np.isfinite(interior), axis=1)

    # Validity: the centre ray must meet the surface within tolerance of p. A hit well before
    # p is either p lying inside the object (invalid) or p on the surface behind an occluder
    # (a collision during the approach); a distance query on those few rows tells them apart.
    valid = ok & ~(centre_hit & (centre > tol))
    early = valid & centre_hit & (centre < -tol)
    occluded = np.zeros(m, dtype=bool)
    if np.any(early):
        idx = np.flatnonzero(early)
        query = o3d.core.Tensor(p[idx].astype(np.float32))
        dist = obj.raycasting_scene.compute_distance(query).numpy()
        on_surface = dist <= np.maximum(tol[idx], TOL.zero_norm)
        occluded[idx[on_surface]] = True
        valid[idx[~on_surface]] = False

    # Contact point depth: the centre hit, or the rim's mean depth over a hole.
    with np.errstate(invalid="ignore"):
        mean_vert = np.mean(vert, axis=1)
    contact_depth = np.where(centre_hit, centre, mean_vert)
    # Apex (Appendix II, signs corrected): a = p' - t v, t = max(h - mean_i (x_i - p').v, 0).
    with np.errstate(invalid="ignore"):
        t_apex = np.maximum(cup.height_m - (mean_vert - contact_depth), 0.0)
    apex_depth = contact_depth - t_apex

    # Spring lengths from the fixed planar offsets and the hit depths.
    r = cup.radius_m
    chord = cup.perimeter_rest_length_m
    flex0 = cup.flexion_rest_length_m
    cone0 = cup.cone_rest_length_m
    seg = chord / (k + 1)
    with np.errstate(invalid="ignore"):
        # Perimeter spring i: polyline through its k + 1 rim pieces (planar length seg each).
        rim_flat = rim.reshape(m, n * (k + 1))
        piece = np.empty_like(rim_flat)
        np.subtract(rim_flat[:, 1:], rim_flat[:, :-1], out=piece[:, :-1])
        np.subtract(rim_flat[:, :1], rim_flat[:, -1:], out=piece[:, -1:])
        np.multiply(piece, piece, out=piece)
        piece += seg * seg
        np.sqrt(piece, out=piece)
        per_len = piece.reshape(m, n, k + 1).sum(axis=2)
        d_flex = np.roll(vert, -2, axis=1) - vert
        flex_len = np.sqrt(flex0 * flex0 + d_flex * d_flex)
        d_cone = vert - apex_depth[:, None]
        cone_len = np.sqrt(r * r + d_cone * d_cone)
        stretch = np.stack([per_len / chord, flex_len / flex0, cone_len / cone0], axis=1) - 1.0
        max_stretch = np.max(np.abs(stretch), axis=(1, 2))
    max_stretch = np.where(rim_hit & valid, max_stretch, np.inf)
    stretch = np.where((rim_hit & valid)[:, None, None], stretch, np.nan)

    # Cone collision: a hit on the gripper side of the cone surface interpolated from the rim.
    clearance = TOL.cone_clearance_m
    with np.errstate(invalid="ignore"):
        cone_at_interior = 0.5 * (apex_depth[:, None] + vert[:, rays.interior_vertex])
        hit_interior = np.any(interior < cone_at_interior - clearance, axis=1)
        # Rim samples between vertices against the cone face's edge (the chord) above them.
        frac = rays.rim_fraction[None, None, 1:]
        rise = (np.roll(vert, -1, axis=1) - vert)[:, :, None] * frac
        above = rim[:, :, 1:] - vert[:, :, None] - rise
        hit_rim = np.any(above < -clearance, axis=(1, 2))
    # A rim sample above its chord also makes the perimeter spring longer: where that already
    # breaks the stretch limit, "stretch" is the better name (a cup straddling a convex edge);
    # a protrusion the springs alone would accept is reported as a collision.
    reason = np.full(m, SealReason.SEALED, dtype=np.int8)
    reason[hit_rim] = SealReason.CONE_COLLISION
    reason[max_stretch > cup.max_stretch] = SealReason.STRETCH
    reason[occluded | hit_interior] = SealReason.CONE_COLLISION
    reason[~interior_hit] = SealReason.HOLE
    reason[~rim_hit] = SealReason.NO_CONTACT
    reason[~valid] = SealReason.INVALID
    candidates = np.flatnonzero(reason == SealReason.SEALED)
    if len(candidates) and not is_hole_free(obj):
        # Start the lattice rays at the apex: only surface between the apex and beyond counts.
        start = -apex_depth[candidates]
        reason[candidates[_find_holes(obj, p[candidates], v[candidates], frames[candidates],
                                      start, rays)]] = SealReason.HOLE  # fmt: skip
    sealed = reason == SealReason.SEALED

    contact_points = p + np.where(np.isfinite(contact_depth), contact_depth, 0.0)[:, None] * v
    contact_points = np.where(valid[:, None], contact_points, np.nan)
    frames = np.where(valid[:, None, None], frames, np.nan)
    depth = np.where(valid[:, None], depth, np.inf)
    apex_depth = np.where(valid & rim_hit, apex_depth, np.nan)
    return SealCore(
        valid=valid,
        sealed=sealed,
        reason=reason,
        max_stretch=max_stretch,
        contact_points=contact_points,
        base_points=np.where(valid[:, None], p, np.nan),
        frames=frames,
        depth=depth,
        apex_depth=apex_depth,
        stretch=stretch,
    )


_HOLE_FREE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def is_hole_free(obj) -> bool:
    """True if no ray can pass through ``obj`` inside a sealed ring: the mesh is convex (every
    face lies on its convex hull, within 1 um). The projection of a convex body along any
    direction is convex, so when every rim ray hits it, every ray inside the ring does too and
    the hole lattice need not be cast. Computed once per object (cached weakly)."""
    cached = _HOLE_FREE.get(obj)
    if cached is None:
        cached = _compute_is_convex(obj)
        _HOLE_FREE[obj] = cached
    return cached


def _compute_is_convex(obj) -> bool:
    import open3d as o3d
    import trimesh

    vertices = np.asarray(obj.vertices, dtype=np.float64)
    faces = np.asarray(obj.faces, dtype=np.int64)
    try:
        hull = trimesh.Trimesh(vertices, faces, process=False).convex_hull
    except Exception:  # qhull fails on degenerate (flat) input: treat as possibly holed
        return False
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(hull.vertices, np.float32)),
        o3d.core.Tensor(np.asarray(hull.faces, np.uint32)),
    )
    centroids = vertices[faces].mean(axis=1).astype(np.float32)
    distance = scene.compute_distance(o3d.core.Tensor(centroids)).numpy()
    return bool(np.all(distance <= TOL_CONVEX_M))


TOL_CONVEX_M = 1e-6
"""A face whose centroid is farther than this from the convex hull makes the mesh non-convex
(float32 distance queries resolve about 1e-7 m at the size of a tabletop object)."""


def _find_holes(obj, points, approaches, frames, standoff, rays: CupRays) -> np.ndarray:
    """(M,) bool: some ray of the hole lattice, started ``standoff`` before the grasp point's
    base plane, passes the object without a hit (a through-hole inside the ring). One any-hit
    query (``test_occlusions``) for the whole batch."""
    import open3d as o3d

    ray_array = _build_rays(rays.hole_homogeneous, points, approaches, frames, standoff)
    tensor = o3d.core.Tensor.from_numpy(ray_array.reshape(-1, 6))
    hit = obj.raycasting_scene.test_occlusions(tensor).numpy().reshape(len(points), -1)
    return ~hit.all(axis=1)


def _build_rays(homogeneous, points, approaches, frames, standoff) -> np.ndarray:
    """(M, K, 6) float32 rays of a planar pattern pushed back by ``standoff`` along ``-v``."""
    base = points - standoff[:, None] * approaches
    # Ray k = (base + off_kx x + off_ky y, v): one (K, 4) @ (M, 4, 6) product in float32 with
    # rows (off_kx, off_ky, 1, 1) and blocks [[x, 0], [y, 0], [base, 0], [0, v]].
    blocks = np.zeros((len(points), 4, 6), dtype=np.float32)
    blocks[:, 0, :3] = frames[:, :, 0]
    blocks[:, 1, :3] = frames[:, :, 1]
    blocks[:, 2, :3] = base
    blocks[:, 3, 3:] = approaches
    return np.matmul(homogeneous, blocks)


def compute_cup_ray_array(obj, points, approaches, frames, cup: SuctionCup):
    """The rays cast for a batch of grasps, ready for ``RaycastingScene.cast_rays``.

    Each grasp's ray pattern (:class:`CupRays`) is pushed back along ``-v`` to a standoff
    behind the whole object (its bounding sphere plus the cup height), so that the first hit
    of each ray is the first surface the approaching cup meets.

    Parameters
    ----------
    obj : ObjectModel
    points : (M, 3) float64
    approaches : (M, 3) float64
        Unit approaches.
    frames : (M, 3, 3) float64
        Cup frames (columns x, y, z = v).
    cup : SuctionCup

    Returns
    -------
    rays : (M, K, 6) float32
        Origins and unit directions.
    standoff : (M,) float64
        Distance from each ray origin to the grasp point's base plane along ``v``.
    """
    rays = compute_cup_rays(cup)
    p, v = points, approaches
    com = np.asarray(obj.center_of_mass, dtype=np.float64)
    radius = obj.bounding_radius_m
    standoff = np.maximum(np.einsum("ij,ij->i", p - com, v) + radius + cup.height_m, cup.height_m)
    return _build_rays(rays.homogeneous, p, v, frames, standoff), standoff


def _to_seal_result(core: SealCore, cup: SuctionCup) -> SealResult:
    """Add the drawing geometry (projected rim, vertices, apex) in the object frame."""
    rays = compute_cup_rays(cup)
    k = cup.num_spring_samples
    frames, p = core.frames, core.base_points
    v = frames[:, :, 2]
    rim_depth = core.depth[:, 1 + rays.num_interior :]
    rim_depth = np.where(np.isfinite(rim_depth), rim_depth, np.nan)
    off = rays.offsets[1 + rays.num_interior :]
    rim = (
        p[:, None, :]
        + off[None, :, 0:1] * frames[:, None, :, 0]
        + off[None, :, 1:2] * frames[:, None, :, 1]
        + rim_depth[:, :, None] * v[:, None, :]
    )
    return SealResult(
        valid=core.valid,
        sealed=core.sealed,
        max_stretch=core.max_stretch,
        reason=core.reason,
        contact_points=core.contact_points,
        frames=frames,
        perimeter=rim[:, :: k + 1],
        rim=rim,
        apex=p + core.apex_depth[:, None] * v,
        perimeter_stretch=core.stretch[:, 0],
        flexion_stretch=core.stretch[:, 1],
        cone_stretch=core.stretch[:, 2],
    )
