"""Basic objects (paper Sec. VII-A): prismatic and cylindrical solids.

Generator functions take lengths in metres and return a ``trimesh.Trimesh``; :func:`add_recipes`
lists the bundled Basic objects."""

from __future__ import annotations

import numpy as np

from suctionkit.objects.primitives import (
    box,
    cylinder,
    extrude,
    rect,
    revolve,
    trimesh_module,
)
from suctionkit.objects.recipes import (
    CARDBOARD_BOX,
    PLASTIC,
    WATER,
    WOOD,
)


def create_box_solid(extents_m):
    """A rectangular box with the given ``(3,)`` extents."""
    return box(extents_m)


def create_chamfered_box(extents_m, chamfer_m):
    """A box whose twelve edges are bevelled at 45 degrees by ``chamfer_m``."""
    half = np.asarray(extents_m, dtype=np.float64) / 2
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
    corners = signs * half  # (8, 3)
    # Each corner is cut back along each axis in turn: 24 points whose hull is the chamfered box.
    inset = np.eye(3)[:, None, :] * signs[None] * chamfer_m  # (3, 8, 3)
    points = (corners[None] - inset).reshape(-1, 3)
    return trimesh_module().convex.convex_hull(points)


def create_prism(num_sides, circumradius_m, height_m):
    """A right prism over a regular polygon (a cylinder for many sides)."""
    return cylinder(circumradius_m, height_m, int(num_sides))


def create_chamfered_cylinder(radius_m, height_m, chamfer_m, sections):
    """A cylinder with both rims bevelled by ``chamfer_m``."""
    r, h, c = radius_m, height_m, chamfer_m
    profile = [(0, 0), (r - c, 0), (r, c), (r, h - c), (r - c, h), (0, h)]
    return revolve(profile, sections)


def create_rounded_box(extents_m, corner_radius_m, corner_segments=32):
    """A box whose four vertical edges are rounded (a phone, a soap bar, a biscuit tin)."""
    import manifold3d

    lx, ly, lz = extents_m
    core = rect((lx - 2 * corner_radius_m, ly - 2 * corner_radius_m))
    section = core.offset(corner_radius_m, manifold3d.JoinType.Round, 2.0, int(corner_segments))
    return extrude(section, lz)


GENERATORS = (
    create_box_solid,
    create_chamfered_box,
    create_prism,
    create_chamfered_cylinder,
    create_rounded_box,
)
"""This class's generator functions (the manifest's ``generator`` names)."""


def add_recipes(add, jitter, rng: np.random.Generator) -> None:
    """Append the bundled Basic objects, in order.

    ``add(name, cls, generator, density=None, mass=None, **params)`` records one recipe,
    ``jitter(dims)`` scales lengths by a random factor drawn from ``rng``; the draws must stay
    in this order for seed 0 to reproduce the bundled files.
    """
    b = "basic"
    boxes = [
        ("box_cube", (0.06, 0.06, 0.06), WOOD),
        ("box_small", (0.05, 0.04, 0.03), PLASTIC),
        ("box_medium", (0.10, 0.07, 0.04), CARDBOARD_BOX),
        ("box_flat", (0.15, 0.10, 0.03), CARDBOARD_BOX),
        ("box_long", (0.20, 0.06, 0.05), 250.0),
        ("box_large", (0.20, 0.14, 0.08), 200.0),
        ("box_upright", (0.08, 0.08, 0.12), CARDBOARD_BOX),
        ("plate_thin", (0.16, 0.12, 0.008), WOOD),
        ("plate_square", (0.12, 0.12, 0.012), PLASTIC),
        ("plate_narrow", (0.20, 0.10, 0.006), 1190.0),
        ("bar_tall", (0.04, 0.04, 0.20), WOOD),
        ("bar_square", (0.03, 0.03, 0.15), WOOD),
        ("bar_flat", (0.20, 0.03, 0.015), WOOD),
    ]
    for name, dims, density in boxes:
        add(name, b, "create_box_solid", density, extents_m=jitter(dims))
    for name, dims, chamfer, density in [
        ("chamfered_box", (0.10, 0.08, 0.05), 0.008, WOOD),
        ("chamfered_cube", (0.06, 0.06, 0.06), 0.01, PLASTIC),
        ("chamfered_plate", (0.14, 0.10, 0.02), 0.005, WOOD),
    ]:
        add(name, b, "create_chamfered_box", density, extents_m=jitter(dims), chamfer_m=chamfer)
    for name, sides, radius, height, density in [
        ("cylinder", 48, 0.032, 0.10, WATER),
        ("cylinder_puck", 48, 0.04, 0.025, 1200.0),
        ("cylinder_tall", 40, 0.02, 0.18, WOOD),
        ("cylinder_disc", 64, 0.06, 0.015, WOOD),
        ("cylinder_rod", 32, 0.015, 0.14, PLASTIC),
        ("prism_hex", 6, 0.03, 0.10, WOOD),
        ("prism_hex_flat", 6, 0.04, 0.02, PLASTIC),
        ("prism_tri", 3, 0.035, 0.12, WOOD),
        ("prism_tri_long", 3, 0.025, 0.20, WOOD),
        ("prism_oct", 8, 0.03, 0.08, PLASTIC),
        ("prism_pent", 5, 0.035, 0.05, WOOD),
    ]:
        r, h = jitter([radius, height])
        add(name, b, "create_prism", density, num_sides=sides, circumradius_m=r, height_m=h)
    r, h = jitter([0.035, 0.06])
    add(
        "cylinder_chamfered",
        b,
        "create_chamfered_cylinder",
        PLASTIC,
        radius_m=r,
        height_m=h,
        chamfer_m=0.005,
        sections=48,
    )
    add(
        "box_rounded",
        b,
        "create_rounded_box",
        CARDBOARD_BOX,
        extents_m=jitter([0.12, 0.08, 0.04]),
        corner_radius_m=0.015,
        corner_segments=32,
    )
