"""Held-out families: validation objects of shapes no network has trained on.

The training families (:mod:`suctionkit.objects.novel`) are disjoint from the test set, but the
usual validation sets (``suctionkit objects generate --seed S``) are drawn from those same
families, so a validation score measures how well a model interpolates within the training
shapes, not how it meets new ones, which is what the test set asks. Since round 10 the two
disagree: on validation the GQ-CNN beats planarity-centroid by 10-30 AP points on Adversarial
objects, on the test objects it trails it (``docs/results/validation_round10.json``).

The families here are drawn only by ``suctionkit objects generate --families held-out``. No
dataset preset draws them and ``suctionkit dataset generate`` refuses a folder of them, so a
score on them is a score on shapes that are novel to every shipped network, as the test set's
are. None is a test family either (``tests/test_training_objects.py`` checks both sets against
the test meshes). Each family has a generator function and a draw function, as in
:mod:`suctionkit.objects.novel`.

Basic (planar faces only)
    ``oblique_prism`` prisms over random convex polygons with sheared (slanted) side walls,
    ``truncated_box`` boxes with one to three corners or edges cut off by random planes.
Typical (many planar patches of varied size)
    ``convex_hull`` hulls of random points in an ellipsoid (rock- or gem-like polyhedra),
    ``notched_block`` blocks with one to three rotated box-shaped notches, slots or steps cut
    into them.
Adversarial (curved or faceted surfaces, few sealable points)
    ``saddle_slab`` slabs whose top is a hyperbolic paraboloid (a saddle) of random curvature
    and orientation, ``spiky_polyhedron`` star-shaped polyhedra: a coarse icosphere whose
    vertices are pushed in and out at random, with sharp edges and concave creases.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from suctionkit.objects.novel import _basic_density, _star_polygon, _typical_density
from suctionkit.objects.primitives import (
    box,
    difference,
    extrude,
    from_manifold,
    heightfield_solid,
    rotated,
    translated,
    trimesh_module,
)
from suctionkit.objects.recipes import PRINTED, mm

HELD_OUT_FAMILIES_VERSION = "1.0"
"""Version of the held-out families, recorded in their manifests; bumped whenever they change
the written meshes."""

# ------------------------------------------------------------------------------ generators


def create_oblique_prism(points_xy_m, height_m, shear_xy):
    """A prism over the convex hull of ``points_xy_m`` (N, 2) whose top is shifted by
    ``shear_xy * height_m``: every side wall is a parallelogram, slanted by ``atan(|shear|)``."""
    import manifold3d

    points = np.asarray(points_xy_m, dtype=np.float64)
    mesh = extrude(manifold3d.CrossSection.hull_points(points), height_m)
    vertices = mesh.vertices.copy()
    vertices[:, :2] += vertices[:, 2:3] * np.asarray(shear_xy, dtype=np.float64)
    return trimesh_module().Trimesh(vertices, mesh.faces, process=False)


def create_truncated_box(extents_m, cuts):
    """A box of ``extents_m`` (3,) centred on the origin, cut by planes: each cut is
    ``{"normal": (3,), "offset_m": d}`` and removes the part where ``normal . x > d``."""
    import manifold3d

    solid = manifold3d.Manifold.cube(tuple(float(e) for e in extents_m), center=True)
    for cut in cuts:
        n = np.asarray(cut["normal"], dtype=np.float64)
        n = n / np.linalg.norm(n)
        # trim_by_plane keeps the side where normal . x >= offset.
        solid = solid.trim_by_plane(tuple(-n), -float(cut["offset_m"]))
    return from_manifold(solid)


def create_convex_hull(points_m):
    """The convex hull of ``points_m`` (N, 3)."""
    return trimesh_module().convex.convex_hull(np.asarray(points_m, dtype=np.float64))


def create_notched_block(extents_m, notches):
    """A box of ``extents_m`` (3,) minus box-shaped notches: each is ``{"size_m": (3,),
    "center_m": (3,), "angle_rad": a}``, a box turned by ``a`` about z, then moved."""
    body = box(extents_m)
    cutters = [
        translated(rotated(box(n["size_m"]), float(n["angle_rad"]), [0, 0, 1]), n["center_m"])
        for n in notches
    ]
    return difference(body, cutters)


def create_saddle_slab(length_m, width_m, thickness_m, curvature_per_m, angle_rad, grid):
    """A slab of ``length_m`` x ``width_m`` whose top is ``thickness_m + k (u^2 - v^2) / 2``,
    ``(u, v)`` the plane coordinates turned by ``angle_rad``, ``k = curvature_per_m``; the
    bottom is flat (``grid`` samples along the longer side)."""
    n = int(grid)
    x = np.linspace(-length_m / 2, length_m / 2, n)
    y = np.linspace(-width_m / 2, width_m / 2, max(3, int(round(n * width_m / length_m))))
    gx, gy = np.meshgrid(x, y, indexing="ij")
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    u, v = c * gx + s * gy, -s * gx + c * gy
    z = curvature_per_m * (u**2 - v**2) / 2
    return heightfield_solid(x, y, thickness_m + z - z.min())


def create_spiky_polyhedron(radius_m, radial_factors, subdivisions):
    """An icosphere of ``subdivisions`` whose vertex ``i`` sits at ``radius_m *
    radial_factors[i]`` from the centre (star-shaped, so it never intersects itself)."""
    sphere = trimesh_module().creation.icosphere(subdivisions=int(subdivisions), radius=1.0)
    d = np.asarray(sphere.vertices, dtype=np.float64)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = radius_m * np.asarray(radial_factors, dtype=np.float64)
    return trimesh_module().Trimesh(d * r[:, None], np.asarray(sphere.faces), process=False)


GENERATORS = (
    create_oblique_prism,
    create_truncated_box,
    create_convex_hull,
    create_notched_block,
    create_saddle_slab,
    create_spiky_polyhedron,
)
"""The held-out families' generator functions (the manifest's ``generator`` names)."""

# ------------------------------------------------------------------------------ draws


def draw_oblique_prism(rng):
    n = int(rng.integers(4, 8))
    points = _star_polygon(rng, n, rng.uniform(0.025, 0.06), 0.6, rng.uniform(0.55, 1.0))
    tilt = np.deg2rad(rng.uniform(12.0, 35.0))
    heading = rng.uniform(0, 2 * np.pi)
    shear = np.tan(tilt) * np.array([np.cos(heading), np.sin(heading)])
    params = dict(
        points_xy_m=points, height_m=mm(rng.uniform(0.02, 0.1)),
        shear_xy=np.round(shear, 4).tolist(),
    )  # fmt: skip
    return params, _basic_density(rng)


def draw_truncated_box(rng):
    extents = rng.uniform(0.025, 0.12, 3)
    cuts = []
    for _ in range(int(rng.integers(1, 4))):
        # A corner (three signs) or an edge (two signs) direction, weighted at random.
        signs = rng.choice([-1.0, 1.0], 3) * (rng.random(3) < (0.8, 0.8, 0.8))
        if np.count_nonzero(signs) < 2:
            signs[np.flatnonzero(signs == 0)[:2]] = rng.choice([-1.0, 1.0], 2)
        normal = signs * rng.uniform(0.5, 1.0, 3)
        normal /= np.linalg.norm(normal)
        reach = np.abs(normal) @ (extents / 2)  # support of the box along the normal
        offset = mm(rng.uniform(0.35, 0.75) * reach)
        cuts.append({"normal": np.round(normal, 4).tolist(), "offset_m": offset})
    return dict(extents_m=mm(extents), cuts=cuts), _basic_density(rng)


def draw_convex_hull(rng):
    radii = rng.uniform(0.02, 0.055) * np.r_[1.0, rng.uniform(0.45, 1.0, 2)]
    k = int(rng.integers(10, 25))
    d = rng.normal(size=(k, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    points = d * radii * rng.uniform(0.75, 1.0, (k, 1))
    return dict(points_m=mm(points)), _typical_density(rng)


def draw_notched_block(rng):
    extents = rng.uniform(0.03, 0.11, 3)
    extents[2] = rng.uniform(0.02, 0.07)
    notches = []
    for _ in range(int(rng.integers(1, 4))):
        size = extents * rng.uniform(0.25, 0.6, 3)
        size[2] = extents[2] * rng.uniform(0.3, 0.7)
        # On the top face, pushed towards a random side so that most notches break an edge.
        centre = extents / 2 * np.r_[rng.uniform(-1.0, 1.0, 2), 1.0]
        notches.append(
            {"size_m": mm(size), "center_m": mm(centre),
             "angle_rad": round(float(rng.uniform(0, np.pi)), 4)}
        )  # fmt: skip
    return dict(extents_m=mm(extents), notches=notches), _typical_density(rng)


def draw_saddle_slab(rng):
    length = rng.uniform(0.035, 0.075)
    width = length * rng.uniform(0.6, 1.0)
    # A height change of 8-25 mm across the slab, k (L/2)^2 / 2 = dz: radii of curvature of
    # 7-44 mm, so the 15 mm cup's rim leaves the surface by 0.6-4 mm.
    dz = rng.uniform(0.008, 0.025)
    params = dict(
        length_m=mm(length), width_m=mm(width), thickness_m=mm(rng.uniform(0.006, 0.015)),
        curvature_per_m=round(float(8 * dz / length**2), 3),
        angle_rad=round(float(rng.uniform(0, np.pi)), 4), grid=33,
    )  # fmt: skip
    return params, PRINTED * float(rng.uniform(0.85, 1.15))


def draw_spiky_polyhedron(rng):
    amplitude = rng.uniform(0.15, 0.4)
    factors = 1 + amplitude * rng.uniform(-1.0, 1.0, 42)  # the 42 vertices of subdivision 1
    params = dict(
        radius_m=mm(rng.uniform(0.018, 0.04)),
        radial_factors=np.round(factors, 4).tolist(),
        subdivisions=1,
    )
    return params, PRINTED * float(rng.uniform(0.85, 1.15))


FAMILIES: dict[str, tuple[tuple[str, str, Callable], ...]] = {
    "basic": (
        ("oblique_prism", "create_oblique_prism", draw_oblique_prism),
        ("truncated_box", "create_truncated_box", draw_truncated_box),
    ),
    "typical": (
        ("convex_hull", "create_convex_hull", draw_convex_hull),
        ("notched_block", "create_notched_block", draw_notched_block),
    ),
    "adversarial": (
        ("saddle_slab", "create_saddle_slab", draw_saddle_slab),
        ("spiky_polyhedron", "create_spiky_polyhedron", draw_spiky_polyhedron),
    ),
}
"""Per class, the held-out families as ``(family name, generator name, draw function)``, as
:data:`suctionkit.objects.novel.FAMILIES`; for validation only, never for training."""
