"""Generate the bundled object sets (Basic, Typical, Adversarial) as watertight OBJ meshes.

The paper (Sec. VII-A) evaluates on three classes of objects: *Basic* prismatic solids, *Typical*
objects with varied geometry and many accessible, approximately planar surfaces, and
*Adversarial* objects with complex geometry (curved or narrow surfaces) that are hard to seal.
Its objects were physical; this script builds stand-ins from primitives, booleans (manifold3d),
extrusions of 2D profiles and revolutions, sized for the paper's tool: a 15 mm suction cup with a
vacuum payload of about 0.9 kg (objects 3-25 cm across, 20-600 g).

Generator functions (``create_*``) take lengths in metres (parameter names end in ``_m``) and
return a ``trimesh.Trimesh``; :data:`GENERATORS` maps their names to them.

Every mesh is written in metres with its **object frame at the centre of mass** (the volume
centroid: densities are uniform). ``fixtures/objects/manifest.json`` records, for each object, its
class, file, density or mass, the generator function and the exact parameters used, so one
object can be rebuilt with ``create_mesh(generator, params)``. The seed only draws parameters
(the jitter of the Basic solids' dimensions and the seeds of random surfaces); every generator
function is deterministic in its parameters.

Run::

    python -m evaluation.generate_objects --out fixtures/objects --seed 0 \\
        --contact-sheet docs/objects.png

A mesh that is not a closed, outward-oriented volume, that is too large or too finely
tessellated, or whose mass or size is outside the graspable range is refused (nothing is written
for it and the script fails).
"""

from __future__ import annotations

import argparse
import io
import json
import logging
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from suctionkit.errors import MeshError

log = logging.getLogger(__name__)

GENERATOR_VERSION = "1.0"
"""Bumped whenever a generator function or the recipe list changes the written meshes."""

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "fixtures" / "objects"
OBJECT_CLASSES = ("basic", "typical", "adversarial")


@dataclass(frozen=True)
class Limits:
    """What the generator accepts before it writes a mesh (the paper's 15 mm cup, 0.9 kg)."""

    min_extent_m: float = 0.03
    """The largest side of an object's bounding box must be at least this."""
    max_extent_m: float = 0.25
    """... and at most this."""
    min_thickness_m: float = 0.004
    """The smallest side of the bounding box must be at least this (thin rods, plates)."""
    min_mass_kg: float = 0.02
    max_mass_kg: float = 0.6
    max_faces: int = 6000
    max_file_bytes: int = 300_000


LIMITS = Limits()

# Densities (kg/m^3) of the materials the objects stand in for.
WOOD = 600.0
PLASTIC = 1100.0
PRINTED = 1100.0  # 3D-printed plastic, as the paper's Adversarial objects
CARDBOARD_BOX = 300.0
ALUMINIUM = 2700.0
STEEL = 7800.0
CERAMIC = 2300.0
GLASS = 2500.0
WATER = 1000.0


# --------------------------------------------------------------------------------------------
# Mesh-building helpers
# --------------------------------------------------------------------------------------------


def _trimesh():
    import trimesh

    return trimesh


def _from_manifold(solid):
    """A ``manifold3d.Manifold`` as a ``trimesh.Trimesh``."""
    mesh = solid.to_mesh()
    return _trimesh().Trimesh(
        np.asarray(mesh.vert_properties)[:, :3].astype(np.float64),
        np.asarray(mesh.tri_verts).astype(np.int64),
        process=False,
    )


def _union(meshes):
    return _trimesh().boolean.union(list(meshes), engine="manifold")


def _difference(mesh, cutters):
    return _trimesh().boolean.difference([mesh, *cutters], engine="manifold")


def _intersection(meshes):
    return _trimesh().boolean.intersection(list(meshes), engine="manifold")


def _translated(mesh, offset):
    mesh = mesh.copy()
    mesh.apply_translation(np.asarray(offset, dtype=np.float64))
    return mesh


def _rotated(mesh, angle_rad: float, axis):
    trimesh = _trimesh()
    mesh = mesh.copy()
    mesh.apply_transform(trimesh.transformations.rotation_matrix(angle_rad, axis))
    return mesh


def _box(extents_m, center_m=(0.0, 0.0, 0.0)):
    return _translated(_trimesh().creation.box(extents=extents_m), center_m)


def _cylinder(radius_m, height_m, sections, center_m=(0.0, 0.0, 0.0), axis="z"):
    """A cylinder (a regular prism for few sections) along ``axis`` about ``center_m``."""
    mesh = _trimesh().creation.cylinder(radius=radius_m, height=height_m, sections=sections)
    if axis == "x":
        mesh = _rotated(mesh, np.pi / 2, [0, 1, 0])
    elif axis == "y":
        mesh = _rotated(mesh, np.pi / 2, [1, 0, 0])
    return _translated(mesh, center_m)


def _revolve(profile_rz, sections):
    """Revolve a closed ``(radius, z)`` profile from the axis back to the axis about z."""
    profile = np.asarray(profile_rz, dtype=np.float64)
    return _trimesh().creation.revolve(profile, sections=sections)


def _polygon(points_xy):
    """A counter-clockwise ``(N, 2)`` contour as a manifold3d ``CrossSection``."""
    import manifold3d

    pts = np.asarray(points_xy, dtype=np.float64)
    x, y = pts[:, 0], pts[:, 1]
    if np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y) < 0:
        pts = pts[::-1]
    return manifold3d.CrossSection([pts])


def _rect(size_xy, center_xy=(0.0, 0.0)):
    import manifold3d

    return manifold3d.CrossSection.square(tuple(size_xy), center=True).translate(tuple(center_xy))


def _circle(radius_m, segments, center_xy=(0.0, 0.0)):
    import manifold3d

    return manifold3d.CrossSection.circle(radius_m, int(segments)).translate(tuple(center_xy))


def _extrude(section, height_m, plane="xy"):
    """Extrude a 2D profile by ``height_m``.

    ``plane="xy"``: profile in (x, y), extruded along +z from z = 0. ``plane="xz"``: profile in
    (x, z), extruded along y, centred on y = 0.
    """
    mesh = _from_manifold(section.extrude(height_m))
    if plane == "xz":
        # (x, y, z) -> (x, -z + h/2, y): the profile's second coordinate becomes z.
        vertices = mesh.vertices[:, [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
        vertices[:, 1] += height_m / 2
        mesh = _trimesh().Trimesh(vertices, mesh.faces, process=False)
    return mesh


def _heightfield_solid(x_m, y_m, z_top_m, z_bottom_m=None):
    """A closed solid between two height fields sampled on the same grid.

    Parameters
    ----------
    x_m : (NX,) float64
    y_m : (NY,) float64
        Increasing grid coordinates.
    z_top_m : (NX, NY) float64
        Heights of the top surface.
    z_bottom_m : (NX, NY) float64, optional
        Heights of the bottom surface, below the top everywhere; flat z = 0 by default.
    """
    trimesh = _trimesh()
    nx, ny = len(x_m), len(y_m)
    z_top = np.asarray(z_top_m, dtype=np.float64)
    z_bottom = np.zeros_like(z_top) if z_bottom_m is None else np.asarray(z_bottom_m, float)
    gx, gy = np.meshgrid(x_m, y_m, indexing="ij")
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    vertices = np.concatenate(
        [np.column_stack([xy, z_top.ravel()]), np.column_stack([xy, z_bottom.ravel()])]
    )
    n = nx * ny
    idx = np.arange(n).reshape(nx, ny)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    top = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    bottom = top[:, ::-1] + n
    # Boundary ring of the grid, counter-clockwise seen from +z, and its next vertex.
    ring = np.concatenate([idx[:-1, 0], idx[-1, :-1], idx[:0:-1, -1], idx[0, :0:-1]])
    ring1 = np.roll(ring, -1)
    walls = np.concatenate(
        [np.column_stack([ring, ring + n, ring1 + n]), np.column_stack([ring, ring1 + n, ring1])]
    )
    mesh = trimesh.Trimesh(vertices, np.concatenate([top, bottom, walls]), process=False)
    trimesh.repair.fix_normals(mesh)
    return mesh


# --------------------------------------------------------------------------------------------
# Basic: prismatic and cylindrical solids
# --------------------------------------------------------------------------------------------


def create_box_solid(extents_m):
    """A rectangular box with the given ``(3,)`` extents."""
    return _box(extents_m)


def create_chamfered_box(extents_m, chamfer_m):
    """A box whose twelve edges are bevelled at 45 degrees by ``chamfer_m``."""
    half = np.asarray(extents_m, dtype=np.float64) / 2
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
    corners = signs * half  # (8, 3)
    # Each corner is cut back along each axis in turn: 24 points whose hull is the chamfered box.
    inset = np.eye(3)[:, None, :] * signs[None] * chamfer_m  # (3, 8, 3)
    points = (corners[None] - inset).reshape(-1, 3)
    return _trimesh().convex.convex_hull(points)


def create_prism(num_sides, circumradius_m, height_m):
    """A right prism over a regular polygon (a cylinder for many sides)."""
    return _cylinder(circumradius_m, height_m, int(num_sides))


def create_chamfered_cylinder(radius_m, height_m, chamfer_m, sections):
    """A cylinder with both rims bevelled by ``chamfer_m``."""
    r, h, c = radius_m, height_m, chamfer_m
    profile = [(0, 0), (r - c, 0), (r, c), (r, h - c), (r - c, h), (0, h)]
    return _revolve(profile, sections)


def create_rounded_box(extents_m, corner_radius_m, corner_segments=32):
    """A box whose four vertical edges are rounded (a phone, a soap bar, a biscuit tin)."""
    import manifold3d

    lx, ly, lz = extents_m
    core = _rect((lx - 2 * corner_radius_m, ly - 2 * corner_radius_m))
    section = core.offset(corner_radius_m, manifold3d.JoinType.Round, 2.0, int(corner_segments))
    return _extrude(section, lz)


# --------------------------------------------------------------------------------------------
# Typical: varied geometry with many near-planar patches
# --------------------------------------------------------------------------------------------


def create_bottle(
    body_radius_m,
    body_height_m,
    shoulder_height_m,
    neck_radius_m,
    neck_height_m,
    cap_radius_m,
    cap_height_m,
    sections,
):
    """A revolved bottle: chamfered base, cylindrical body, curved shoulder, neck and cap."""
    rb, rn, rc = body_radius_m, neck_radius_m, cap_radius_m
    zb = body_height_m
    zs = zb + shoulder_height_m
    zn = zs + neck_height_m
    zc = zn + cap_height_m
    base_chamfer = 0.15 * rb
    t = np.linspace(0.0, 1.0, 7)[1:-1]
    shoulder = np.column_stack(
        [rn + (rb - rn) * 0.5 * (1 + np.cos(np.pi * t)), zb + shoulder_height_m * t]
    )
    profile = np.concatenate(
        [
            [(0, 0), (rb - base_chamfer, 0), (rb, base_chamfer), (rb, zb)],
            shoulder,
            [(rn, zs), (rn, zn), (rc, zn), (rc, zc), (0, zc)],
        ]
    )
    return _revolve(profile, sections)


def create_mug(
    outer_radius_m,
    height_m,
    wall_m,
    base_m,
    handle_radius_m,
    handle_thickness_m,
    sections,
):
    """A mug: a cylinder minus an inner cylinder, plus a torus-segment handle on +x."""
    trimesh = _trimesh()
    body = _cylinder(outer_radius_m, height_m, sections, center_m=(0, 0, height_m / 2))
    cavity_h = height_m - base_m + 0.01
    cavity = _cylinder(
        outer_radius_m - wall_m, cavity_h, sections, center_m=(0, 0, base_m + cavity_h / 2)
    )
    torus = trimesh.creation.torus(
        handle_radius_m, handle_thickness_m / 2, major_sections=sections, minor_sections=12
    )
    torus = _rotated(torus, np.pi / 2, [1, 0, 0])  # ring in the xz plane
    torus = _translated(torus, (outer_radius_m, 0, height_m / 2))
    keep = _box(
        (2 * handle_radius_m, 4 * handle_radius_m, 4 * handle_radius_m),
        center_m=(outer_radius_m - 0.5 * wall_m + handle_radius_m, 0, height_m / 2),
    )
    handle = _intersection([torus, keep])
    return _union([_difference(body, [cavity]), handle])


def create_bracket(
    profile, flange_m, web_m, width_m, thickness_m, hole_radius_m, holes_per_flange, sections
):
    """An L, U or T bracket: a bent-plate profile extruded along y, with holes in the flanges.

    ``profile="L"``: a horizontal flange of length ``flange_m`` and a vertical web of height
    ``web_m``. ``"U"``: a base of ``flange_m`` with two webs. ``"T"``: a base of ``flange_m``
    with a central web.
    """
    t = thickness_m
    if profile == "L":
        section = _rect((flange_m, t), (flange_m / 2, t / 2)) + _rect(
            (t, web_m), (t / 2, web_m / 2)
        )
        hole_x = np.linspace(t, flange_m, holes_per_flange + 2)[1:-1]
    elif profile == "U":
        section = (
            _rect((flange_m, t), (flange_m / 2, t / 2))
            + _rect((t, web_m), (t / 2, web_m / 2))
            + _rect((t, web_m), (flange_m - t / 2, web_m / 2))
        )
        hole_x = np.linspace(t, flange_m - t, holes_per_flange + 2)[1:-1]
    elif profile == "T":
        section = _rect((flange_m, t), (flange_m / 2, t / 2)) + _rect(
            (t, web_m), (flange_m / 2, web_m / 2)
        )
        half = np.linspace(0, flange_m / 2 - t / 2, holes_per_flange // 2 + 2)[1:-1]
        hole_x = np.concatenate([half, flange_m - half])
    else:
        raise MeshError(f"bracket profile={profile!r} is not one of 'L', 'U', 'T'")
    plate = _extrude(section, width_m, plane="xz")
    holes = [
        _cylinder(hole_radius_m, 4 * t, sections, center_m=(float(x), 0.0, t / 2)) for x in hole_x
    ]
    return _difference(plate, holes) if holes else plate


def create_hammer(handle_length_m, handle_radius_m, head_extents_m, handle_sections, chamfer_m):
    """A hammer: a cylindrical handle along x with a chamfered box head across its end."""
    handle = _cylinder(
        handle_radius_m, handle_length_m, handle_sections, (handle_length_m / 2, 0, 0), axis="x"
    )
    head = _translated(
        create_chamfered_box(head_extents_m, chamfer_m),
        (handle_length_m - head_extents_m[0] / 2, 0, 0),
    )
    return _union([handle, head])


def create_wrench(
    length_m, handle_width_m, thickness_m, head_radius_m, ring_hole_radius_m, jaw_width_m
):
    """A flat open-ring spanner: a bar with a ring end (hexagonal hole) and an open-jaw end."""
    handle = _rect((length_m, handle_width_m))
    ring = _circle(head_radius_m, 32, (length_m / 2, 0))
    jaw = _circle(head_radius_m * 1.1, 32, (-length_m / 2, 0))
    hex_hole = _circle(ring_hole_radius_m, 6, (length_m / 2, 0))
    slot = _rect((2.2 * head_radius_m, jaw_width_m), (-length_m / 2 - 0.6 * head_radius_m, 0))
    section = handle + ring + jaw - hex_hole - slot
    return _extrude(section, thickness_m)


def create_screwdriver(
    handle_radius_m, handle_length_m, shaft_radius_m, shaft_length_m, tip_thickness_m
):
    """A screwdriver along x: an octagonal handle, a round shaft and a flattened tip."""
    handle = _cylinder(handle_radius_m, handle_length_m, 8, (handle_length_m / 2, 0, 0), "x")
    shaft = _cylinder(
        shaft_radius_m,
        shaft_length_m,
        16,
        (handle_length_m + shaft_length_m / 2 - 0.005, 0, 0),
        "x",
    )
    tip_len = 0.012
    flats = _box(
        (tip_len + 0.002, 4 * shaft_radius_m, tip_thickness_m),
        (handle_length_m + shaft_length_m - 0.005 - tip_len / 2, 0, 0),
    )
    keep_shaft = _box(
        (shaft_length_m - tip_len, 4 * shaft_radius_m, 4 * shaft_radius_m),
        (handle_length_m + (shaft_length_m - tip_len) / 2 - 0.005, 0, 0),
    )
    tip = _intersection([shaft, _union([flats, keep_shaft])])
    return _union([handle, tip])


def create_stacked_blocks(blocks):
    """Toy blocks stacked: ``blocks`` is a list of ``[extents_m(3), center_m(3)]``."""
    return _union([_box(ext, ctr) for ext, ctr in blocks])


def create_toy_car(body_extents_m, cabin_extents_m, wheel_radius_m, wheel_width_m, sections):
    """A toy car: a body box, a cabin box on top and four cylindrical wheels."""
    lx, ly, lz = body_extents_m
    cx, cy, cz = cabin_extents_m
    body = _box(body_extents_m, (0, 0, wheel_radius_m + lz / 2 - 0.004))
    cabin = _box(cabin_extents_m, (-0.1 * lx, 0, wheel_radius_m + lz - 0.004 + cz / 2))
    wheels = [
        _cylinder(
            wheel_radius_m,
            wheel_width_m,
            sections,
            (sx * 0.32 * lx, sy * ly / 2, wheel_radius_m),
            "y",
        )
        for sx in (-1, 1)
        for sy in (-1, 1)
    ]
    return _union([body, cabin, *wheels])


def create_stapler(length_m, width_m, base_height_m, arm_height_m, gap_m, hinge_length_m):
    """A stapler: a base plate, an arm above it with a gap, joined by a hinge block at the back."""
    base = _box((length_m, width_m, base_height_m), (0, 0, base_height_m / 2))
    arm_len = 0.92 * length_m
    arm_z = base_height_m + gap_m + arm_height_m / 2
    arm = create_rounded_box((arm_len, 0.8 * width_m, arm_height_m), 0.3 * width_m)
    arm = _translated(arm, (-length_m / 2 + arm_len / 2, 0, arm_z - arm_height_m / 2))
    hinge = _box(
        (hinge_length_m, 0.8 * width_m, gap_m + 0.004),
        (-length_m / 2 + hinge_length_m / 2, 0, base_height_m + gap_m / 2),
    )
    return _union([base, arm, hinge])


def create_book(extents_m, cover_m, inset_m):
    """A hardback: two cover boards and a spine around a slightly inset page block."""
    lx, ly, lz = extents_m
    covers = [_box((lx, ly, cover_m), (0, 0, sz * (lz - cover_m) / 2)) for sz in (-1, 1)]
    spine = _box((cover_m, ly, lz), (-(lx - cover_m) / 2, 0, 0))
    pages = _box((lx - inset_m, ly - 2 * inset_m, lz - 2 * cover_m + 0.001), (-inset_m / 2, 0, 0))
    return _union([*covers, spine, pages])


def create_tape_roll(outer_radius_m, inner_radius_m, width_m, sections):
    """A roll of tape: an annular cylinder."""
    profile = [
        (inner_radius_m, 0),
        (outer_radius_m, 0),
        (outer_radius_m, width_m),
        (inner_radius_m, width_m),
        (inner_radius_m, 0),
    ]
    return _revolve(profile, sections)


def create_remote(extents_m, corner_radius_m, button_radius_m, button_height_m, grid):
    """A remote control: a rounded box with a grid of cylindrical buttons on top."""
    lx, ly, lz = extents_m
    body = create_rounded_box(extents_m, corner_radius_m, 24)
    nx, ny = grid
    xs = np.linspace(-0.3 * lx, 0.35 * lx, nx)
    ys = np.linspace(-0.25 * ly, 0.25 * ly, ny) if ny > 1 else np.zeros(1)
    buttons = [
        _cylinder(button_radius_m, 2 * button_height_m, 12, (float(x), float(y), lz))
        for x in xs
        for y in ys
    ]
    return _union([body, *buttons])


def create_revolved(profile_rz, sections):
    """A solid of revolution (can, jar, spray can, flashlight) from a ``(radius, z)`` profile."""
    return _revolve(profile_rz, sections)


def create_tray(extents_m, wall_m, floor_m):
    """An open tray: a box with a rectangular pocket."""
    lx, ly, lz = extents_m
    outer = _box(extents_m, (0, 0, lz / 2))
    pocket_h = lz - floor_m + 0.01
    pocket = _box((lx - 2 * wall_m, ly - 2 * wall_m, pocket_h), (0, 0, floor_m + pocket_h / 2))
    return _difference(outer, [pocket])


def create_tissue_box(extents_m, slot_extents_m, corner_radius_m):
    """A tissue box: a box with a shallow rounded slot in its top."""
    lx, ly, lz = extents_m
    outer = _box(extents_m, (0, 0, lz / 2))
    sx, sy, sz = slot_extents_m
    slot = create_rounded_box((sx, sy, sz + 0.01), corner_radius_m, 16)
    slot = _translated(slot, (0, 0, lz - sz))
    return _difference(outer, [slot])


def create_charger(body_extents_m, prong_extents_m, prong_spacing_m, corner_radius_m):
    """A wall charger: a rounded box with two flat prongs on one end."""
    lx, ly, lz = body_extents_m
    body = create_rounded_box(body_extents_m, corner_radius_m, 16)
    px, py, pz = prong_extents_m
    prongs = [
        _box(prong_extents_m, (lx / 2 + px / 2 - 0.002, s * prong_spacing_m / 2, lz / 2))
        for s in (-1, 1)
    ]
    return _union([body, *prongs])


# --------------------------------------------------------------------------------------------
# Adversarial: few sealable points
# --------------------------------------------------------------------------------------------


def create_ridged_block(extents_m, ridge_pitch_m, ridge_height_m):
    """A block ridged on top and bottom with triangular ridges along y.

    The pitch is below the cup's diameter, so no cup placement on either face finds a flat
    ring; both faces are ridged so that no resting pose exposes a flat face.
    """
    lx, ly, lz = extents_m
    n = int(round(lx / ridge_pitch_m))
    xs = np.linspace(-lx / 2, lx / 2, 2 * n + 1)
    crest = np.arange(2 * n + 1) % 2 == 1
    top = np.column_stack([xs, np.where(crest, lz, lz - ridge_height_m)])
    bottom = np.column_stack([xs, np.where(crest, 0.0, ridge_height_m)])
    section = _polygon(np.concatenate([bottom, top[::-1]]))
    return _extrude(section, ly, plane="xz")


def create_corrugated_block(extents_m, pitch_m, amplitude_m, samples_per_pitch):
    """A corrugated slab: both faces are sinusoids of ``pitch_m`` (crests along y)."""
    lx, ly, lz = extents_m
    n = int(round(lx / pitch_m * samples_per_pitch))
    xs = np.linspace(-lx / 2, lx / 2, n + 1)
    wave = amplitude_m * (1 - np.cos(2 * np.pi * (xs + lx / 2) / pitch_m))
    top = np.column_stack([xs, lz - wave])
    bottom = np.column_stack([xs, 2 * amplitude_m - wave])
    section = _polygon(np.concatenate([bottom, top[::-1]]))
    return _extrude(section, ly, plane="xz")


def create_knurled_cylinder(radius_m, height_m, num_teeth, tooth_depth_m, end_cone_m):
    """A knurled cylinder: a star-shaped section with ``num_teeth`` teeth, with conical ends.

    The ends are cut to cones of length ``end_cone_m`` so that they offer no flat disc either.
    """
    angles = np.arange(2 * num_teeth) * np.pi / num_teeth
    radii = np.where(np.arange(2 * num_teeth) % 2 == 0, radius_m, radius_m - tooth_depth_m)
    section = _polygon(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]))
    knurled = _extrude(section, height_m)
    r_out = radius_m + 0.001
    tip = 0.3 * radius_m
    envelope = _revolve(
        [
            (0, 0),
            (tip, 0),
            (r_out, end_cone_m),
            (r_out, height_m - end_cone_m),
            (tip, height_m),
            (0, height_m),
        ],
        64,  # not a multiple of the teeth: aligned facets leave slivers below 1e-8 m
    )
    return _intersection([knurled, envelope])


def create_ellipsoid(radii_m, subdivisions):
    """An ellipsoid (a sphere for equal radii): a scaled icosphere."""
    mesh = _trimesh().creation.icosphere(subdivisions=int(subdivisions), radius=1.0)
    mesh.apply_scale(np.asarray(radii_m, dtype=np.float64))
    return mesh


def create_dimpled_sphere(radius_m, num_dimples, dimple_radius_m, dimple_depth_m, subdivisions):
    """A golf-ball-like sphere: ``num_dimples`` spherical dimples on a Fibonacci lattice."""
    trimesh = _trimesh()
    ball = trimesh.creation.icosphere(subdivisions=int(subdivisions), radius=radius_m)
    k = np.arange(num_dimples) + 0.5
    z = 1 - 2 * k / num_dimples
    phi = np.pi * (1 + np.sqrt(5)) * k
    rho = np.sqrt(1 - z**2)
    directions = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
    centres = directions * (radius_m + dimple_radius_m - dimple_depth_m)
    cutters = [
        _translated(trimesh.creation.icosphere(subdivisions=1, radius=dimple_radius_m), c)
        for c in centres
    ]
    return _difference(ball, cutters)


def create_torus(major_radius_m, minor_radius_m, major_sections, minor_sections):
    """A torus lying in the xy plane."""
    return _trimesh().creation.torus(
        major_radius_m,
        minor_radius_m,
        major_sections=int(major_sections),
        minor_sections=int(minor_sections),
    )


def create_bumpy_block(extents_m, num_bumps, bump_height_m, bump_width_m, grid, seed):
    """A slab whose top and bottom are random fields of Gaussian bumps (drawn from ``seed``)."""
    lx, ly, lz = extents_m
    rng = np.random.default_rng(seed)
    x = np.linspace(-lx / 2, lx / 2, grid[0])
    y = np.linspace(-ly / 2, ly / 2, grid[1])
    gx, gy = np.meshgrid(x, y, indexing="ij")

    def field():
        centres = rng.uniform([-lx / 2, -ly / 2], [lx / 2, ly / 2], size=(num_bumps, 2))
        heights = bump_height_m * rng.uniform(0.5, 1.0, size=num_bumps)
        d2 = (gx[..., None] - centres[:, 0]) ** 2 + (gy[..., None] - centres[:, 1]) ** 2
        return np.minimum((heights * np.exp(-d2 / (2 * bump_width_m**2))).sum(-1), bump_height_m)

    z_top = lz - bump_height_m + field()
    z_bottom = bump_height_m - field()
    return _heightfield_solid(x, y, z_top, z_bottom)


def create_wavy_block(extents_m, wavelength_m, amplitude_m, grid):
    """A slab whose top and bottom are egg-crate surfaces ``A sin(2 pi x / L) sin(2 pi y / L)``."""
    lx, ly, lz = extents_m
    x = np.linspace(-lx / 2, lx / 2, grid[0])
    y = np.linspace(-ly / 2, ly / 2, grid[1])
    gx, gy = np.meshgrid(x, y, indexing="ij")
    k = 2 * np.pi / wavelength_m
    wave = amplitude_m * np.sin(k * gx) * np.sin(k * gy)
    return _heightfield_solid(x, y, lz - amplitude_m + wave, amplitude_m + wave)


def _array_on_plate(plate_extents_m, pitch_m, make_item):
    """A plate centred on z = 0 with a grid of ``make_item()`` on its top and (mirrored) bottom."""
    lx, ly, lz = plate_extents_m
    plate = _box(plate_extents_m)
    nx, ny = int(lx // pitch_m), int(ly // pitch_m)
    xs = (np.arange(nx) - (nx - 1) / 2) * pitch_m
    ys = (np.arange(ny) - (ny - 1) / 2) * pitch_m
    items = []
    for side in (1, -1):
        item = make_item() if side == 1 else _rotated(make_item(), np.pi, [1, 0, 0])
        items += [_translated(item, (float(x), float(y), side * lz / 2)) for x in xs for y in ys]
    return _union([plate, *items])


def create_pyramid_cluster(plate_extents_m, pitch_m, pyramid_height_m):
    """A plate covered on both faces by square pyramids whose bases touch."""
    trimesh = _trimesh()
    half_diag = pitch_m / np.sqrt(2)

    def pyramid():
        cone = trimesh.creation.cone(radius=half_diag, height=pyramid_height_m, sections=4)
        cone = _rotated(cone, np.pi / 4, [0, 0, 1])
        return _translated(cone, (0, 0, -0.0005))

    return _array_on_plate(plate_extents_m, pitch_m, pyramid)


def create_cone_plate(plate_extents_m, pitch_m, cone_radius_m, cone_height_m, sections):
    """A plate covered on both faces by a grid of cones."""
    trimesh = _trimesh()

    def cone():
        mesh = trimesh.creation.cone(radius=cone_radius_m, height=cone_height_m, sections=sections)
        return _translated(mesh, (0, 0, -0.0005))

    return _array_on_plate(plate_extents_m, pitch_m, cone)


def create_heat_sink(base_extents_m, num_fins, fin_thickness_m, fin_height_m):
    """A double-sided heat sink: a base plate with narrow parallel fins along y on both faces."""
    lx, ly, lz = base_extents_m
    section = _rect((lx, lz))
    xs = np.linspace(-lx / 2 + fin_thickness_m / 2, lx / 2 - fin_thickness_m / 2, num_fins)
    offset = lz / 2 + fin_height_m / 2 - 0.0005
    for x in xs:
        for side in (1, -1):
            section = section + _rect(
                (fin_thickness_m, fin_height_m + 0.001), (float(x), side * offset)
            )
    return _extrude(section, ly, plane="xz")


def create_perforated_block(extents_m, hole_radius_m, pitch_m, axes, sections):
    """A block drilled through by a grid of holes (smaller than the cup) along each of ``axes``."""
    extents = np.asarray(extents_m, dtype=np.float64)
    block = _box(extents)
    cutters = []
    for axis in axes:
        k = "xyz".index(axis)
        u, w = [i for i in range(3) if i != k]
        nu, nw = int(extents[u] // pitch_m), int(extents[w] // pitch_m)
        for a in (np.arange(nu) - (nu - 1) / 2) * pitch_m:
            for b in (np.arange(nw) - (nw - 1) / 2) * pitch_m:
                centre = np.zeros(3)
                centre[u], centre[w] = a, b
                cutters.append(_cylinder(hole_radius_m, extents[k] + 0.01, sections, centre, axis))
    return _difference(block, cutters)


def create_rod(radius_m, length_m, sections):
    """A thin rod along x (narrower than the cup)."""
    return _cylinder(radius_m, length_m, sections, axis="x")


GENERATORS: dict[str, Callable] = {
    f.__name__: f
    for f in (
        create_box_solid,
        create_chamfered_box,
        create_prism,
        create_chamfered_cylinder,
        create_rounded_box,
        create_bottle,
        create_mug,
        create_bracket,
        create_hammer,
        create_wrench,
        create_screwdriver,
        create_stacked_blocks,
        create_toy_car,
        create_stapler,
        create_book,
        create_tape_roll,
        create_remote,
        create_revolved,
        create_tray,
        create_tissue_box,
        create_charger,
        create_ridged_block,
        create_corrugated_block,
        create_knurled_cylinder,
        create_ellipsoid,
        create_dimpled_sphere,
        create_torus,
        create_bumpy_block,
        create_wavy_block,
        create_pyramid_cluster,
        create_cone_plate,
        create_heat_sink,
        create_perforated_block,
        create_rod,
    )
}
"""Generator functions by name, as recorded in the manifest's ``generator`` field."""


# --------------------------------------------------------------------------------------------
# Recipes
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjectRecipe:
    """One object to generate: its generator, exact parameters, and density or mass."""

    name: str
    object_class: str
    generator: str
    params: dict = field(compare=False)
    density_kg_m3: float | None = None
    mass_kg: float | None = None


def _mm(value):
    """Round lengths (scalars or nested lists) to 0.1 mm so the manifest stays readable."""
    return np.round(np.asarray(value, dtype=np.float64), 4).tolist()


def build_recipes(rng: np.random.Generator) -> list[ObjectRecipe]:
    """The bundled objects, with parameters drawn from ``rng`` where they vary.

    Basic solids' dimensions are jittered by +-8 % about their nominal sizes; random surfaces get
    an integer seed. Everything else is fixed.

    Parameters
    ----------
    rng : numpy.random.Generator

    Returns
    -------
    list of ObjectRecipe
    """

    def jitter(dims):
        return _mm(np.asarray(dims) * rng.uniform(0.92, 1.08, size=np.shape(dims)))

    recipes: list[ObjectRecipe] = []

    def add(name, cls, generator, density=None, mass=None, **params):
        recipes.append(ObjectRecipe(name, cls, generator, params, density, mass))

    # Basic ---------------------------------------------------------------------------------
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

    # Typical -------------------------------------------------------------------------------
    t = "typical"
    add(
        "bottle_water",
        t,
        "create_bottle",
        WATER,
        body_radius_m=0.032,
        body_height_m=0.14,
        shoulder_height_m=0.035,
        neck_radius_m=0.012,
        neck_height_m=0.012,
        cap_radius_m=0.0145,
        cap_height_m=0.012,
        sections=40,
    )
    add(
        "bottle_small",
        t,
        "create_bottle",
        WATER,
        body_radius_m=0.026,
        body_height_m=0.10,
        shoulder_height_m=0.025,
        neck_radius_m=0.010,
        neck_height_m=0.010,
        cap_radius_m=0.013,
        cap_height_m=0.015,
        sections=40,
    )
    add(
        "mug",
        t,
        "create_mug",
        CERAMIC,
        outer_radius_m=0.04,
        height_m=0.095,
        wall_m=0.005,
        base_m=0.007,
        handle_radius_m=0.028,
        handle_thickness_m=0.01,
        sections=48,
    )
    add(
        "mug_wide",
        t,
        "create_mug",
        CERAMIC,
        outer_radius_m=0.045,
        height_m=0.075,
        wall_m=0.004,
        base_m=0.006,
        handle_radius_m=0.024,
        handle_thickness_m=0.009,
        sections=48,
    )
    add(
        "bracket_l",
        t,
        "create_bracket",
        ALUMINIUM,
        profile="L",
        flange_m=0.07,
        web_m=0.05,
        width_m=0.04,
        thickness_m=0.004,
        hole_radius_m=0.003,
        holes_per_flange=2,
        sections=16,
    )
    add(
        "bracket_u",
        t,
        "create_bracket",
        ALUMINIUM,
        profile="U",
        flange_m=0.08,
        web_m=0.04,
        width_m=0.035,
        thickness_m=0.004,
        hole_radius_m=0.0035,
        holes_per_flange=2,
        sections=16,
    )
    add(
        "bracket_t",
        t,
        "create_bracket",
        ALUMINIUM,
        profile="T",
        flange_m=0.10,
        web_m=0.05,
        width_m=0.03,
        thickness_m=0.005,
        hole_radius_m=0.003,
        holes_per_flange=2,
        sections=16,
    )
    add(
        "hammer",
        t,
        "create_hammer",
        mass=0.45,
        handle_length_m=0.22,
        handle_radius_m=0.013,
        head_extents_m=[0.03, 0.025, 0.10],
        handle_sections=24,
        chamfer_m=0.003,
    )
    add(
        "wrench",
        t,
        "create_wrench",
        STEEL,
        length_m=0.15,
        handle_width_m=0.018,
        thickness_m=0.005,
        head_radius_m=0.016,
        ring_hole_radius_m=0.008,
        jaw_width_m=0.014,
    )
    add(
        "screwdriver",
        t,
        "create_screwdriver",
        mass=0.12,
        handle_radius_m=0.016,
        handle_length_m=0.10,
        shaft_radius_m=0.003,
        shaft_length_m=0.10,
        tip_thickness_m=0.0015,
    )
    add(
        "toy_blocks",
        t,
        "create_stacked_blocks",
        WOOD,
        blocks=[
            [[0.08, 0.04, 0.03], [0.0, 0.0, 0.015]],
            [[0.04, 0.04, 0.04], [-0.015, 0.0, 0.0495]],
            [[0.03, 0.03, 0.03], [0.025, 0.005, 0.0445]],
        ],
    )
    add(
        "toy_tower",
        t,
        "create_stacked_blocks",
        WOOD,
        blocks=[
            [[0.06, 0.06, 0.025], [0.0, 0.0, 0.0125]],
            [[0.045, 0.045, 0.025], [0.005, -0.004, 0.0374]],
            [[0.03, 0.03, 0.03], [-0.003, 0.004, 0.0648]],
        ],
    )
    add(
        "toy_car",
        t,
        "create_toy_car",
        500.0,
        body_extents_m=[0.12, 0.05, 0.025],
        cabin_extents_m=[0.06, 0.045, 0.025],
        wheel_radius_m=0.014,
        wheel_width_m=0.01,
        sections=24,
    )
    add(
        "stapler",
        t,
        "create_stapler",
        mass=0.3,
        length_m=0.16,
        width_m=0.04,
        base_height_m=0.01,
        arm_height_m=0.022,
        gap_m=0.018,
        hinge_length_m=0.03,
    )
    add(
        "phone",
        t,
        "create_rounded_box",
        2000.0,
        extents_m=[0.15, 0.072, 0.008],
        corner_radius_m=0.009,
        corner_segments=32,
    )
    add(
        "soap_bar",
        t,
        "create_rounded_box",
        PLASTIC,
        extents_m=[0.09, 0.06, 0.025],
        corner_radius_m=0.02,
        corner_segments=40,
    )
    add(
        "book",
        t,
        "create_book",
        700.0,
        extents_m=[0.20, 0.13, 0.025],
        cover_m=0.003,
        inset_m=0.003,
    )
    add(
        "tape_roll",
        t,
        "create_tape_roll",
        PLASTIC,
        outer_radius_m=0.05,
        inner_radius_m=0.038,
        width_m=0.05,
        sections=64,
    )
    add(
        "remote",
        t,
        "create_remote",
        700.0,
        extents_m=[0.18, 0.05, 0.02],
        corner_radius_m=0.012,
        button_radius_m=0.004,
        button_height_m=0.002,
        grid=[5, 3],
    )
    add(
        "can",
        t,
        "create_revolved",
        WATER,
        profile_rz=_mm(
            [(0, 0), (0.028, 0), (0.033, 0.01), (0.033, 0.112), (0.029, 0.12), (0.0, 0.12)]
        ),
        sections=48,
    )
    add(
        "jar",
        t,
        "create_revolved",
        WATER,
        profile_rz=_mm(
            [
                (0, 0),
                (0.033, 0),
                (0.035, 0.003),
                (0.035, 0.085),
                (0.03, 0.09),
                (0.03, 0.094),
                (0.037, 0.094),
                (0.037, 0.11),
                (0.0, 0.11),
            ]
        ),
        sections=48,
    )
    add(
        "spray_can",
        t,
        "create_revolved",
        800.0,
        profile_rz=_mm(
            [
                (0, 0),
                (0.03, 0),
                (0.03, 0.15),
                (0.026, 0.165),
                (0.016, 0.175),
                (0.016, 0.19),
                (0.006, 0.19),
                (0.006, 0.198),
                (0.0, 0.198),
            ]
        ),
        sections=40,
    )
    add(
        "flashlight",
        t,
        "create_revolved",
        900.0,
        profile_rz=_mm(
            [(0, 0), (0.014, 0), (0.014, 0.12), (0.022, 0.14), (0.022, 0.17), (0.0, 0.17)]
        ),
        sections=40,
    )
    add(
        "drinking_glass",
        t,
        "create_revolved",
        GLASS,
        profile_rz=_mm(
            [(0, 0), (0.03, 0), (0.035, 0.11), (0.032, 0.11), (0.0275, 0.008), (0.0, 0.008)]
        ),
        sections=48,
    )
    add(
        "tray",
        t,
        "create_tray",
        PLASTIC,
        extents_m=[0.20, 0.14, 0.03],
        wall_m=0.005,
        floor_m=0.004,
    )
    add(
        "tissue_box",
        t,
        "create_tissue_box",
        100.0,
        extents_m=[0.22, 0.12, 0.09],
        slot_extents_m=[0.12, 0.03, 0.01],
        corner_radius_m=0.012,
    )
    add(
        "charger",
        t,
        "create_charger",
        1500.0,
        body_extents_m=[0.06, 0.045, 0.03],
        prong_extents_m=[0.018, 0.0015, 0.0065],
        prong_spacing_m=0.0125,
        corner_radius_m=0.006,
    )

    # Adversarial ---------------------------------------------------------------------------
    a = "adversarial"
    add(
        "ridged_block",
        a,
        "create_ridged_block",
        PRINTED,
        extents_m=[0.08, 0.06, 0.025],
        ridge_pitch_m=0.006,
        ridge_height_m=0.004,
    )
    add(
        "corrugated_block",
        a,
        "create_corrugated_block",
        PRINTED,
        extents_m=[0.09, 0.06, 0.016],
        pitch_m=0.01,
        amplitude_m=0.003,
        samples_per_pitch=10,
    )
    add(
        "knurled_cylinder",
        a,
        "create_knurled_cylinder",
        PRINTED,
        radius_m=0.02,
        height_m=0.08,
        num_teeth=40,
        tooth_depth_m=0.0015,
        end_cone_m=0.012,
    )
    add("sphere_22mm", a, "create_ellipsoid", PRINTED, radii_m=[0.022] * 3, subdivisions=3)
    add("sphere_17mm", a, "create_ellipsoid", PRINTED, radii_m=[0.017] * 3, subdivisions=3)
    add("ellipsoid", a, "create_ellipsoid", PRINTED, radii_m=[0.03, 0.02, 0.015], subdivisions=3)
    add(
        "dimpled_sphere",
        a,
        "create_dimpled_sphere",
        PRINTED,
        radius_m=0.024,
        num_dimples=60,
        dimple_radius_m=0.006,
        dimple_depth_m=0.0025,
        subdivisions=3,
    )
    add(
        "torus",
        a,
        "create_torus",
        PRINTED,
        major_radius_m=0.035,
        minor_radius_m=0.01,
        major_sections=48,
        minor_sections=16,
    )
    add(
        "bumpy_block",
        a,
        "create_bumpy_block",
        PRINTED,
        extents_m=[0.08, 0.08, 0.03],
        num_bumps=90,
        bump_height_m=0.005,
        bump_width_m=0.0035,
        grid=[36, 36],
        seed=int(rng.integers(2**31)),
    )
    add(
        "wavy_block",
        a,
        "create_wavy_block",
        PRINTED,
        extents_m=[0.08, 0.08, 0.025],
        wavelength_m=0.016,
        amplitude_m=0.004,
        grid=[33, 33],
    )
    add(
        "pyramid_cluster",
        a,
        "create_pyramid_cluster",
        PRINTED,
        plate_extents_m=[0.084, 0.084, 0.006],
        pitch_m=0.012,
        pyramid_height_m=0.008,
    )
    add(
        "cone_plate",
        a,
        "create_cone_plate",
        PRINTED,
        plate_extents_m=[0.077, 0.077, 0.006],
        pitch_m=0.011,
        cone_radius_m=0.0055,
        cone_height_m=0.009,
        sections=12,
    )
    add(
        "heat_sink",
        a,
        "create_heat_sink",
        ALUMINIUM,
        base_extents_m=[0.06, 0.06, 0.005],
        num_fins=11,
        fin_thickness_m=0.0015,
        fin_height_m=0.015,
    )
    add(
        "perforated_block",
        a,
        "create_perforated_block",
        PRINTED,
        extents_m=[0.08, 0.08, 0.02],
        hole_radius_m=0.003,
        pitch_m=0.01,
        axes="z",
        sections=12,
    )
    add(
        "lattice_cube",
        a,
        "create_perforated_block",
        PRINTED,
        extents_m=[0.05, 0.05, 0.05],
        hole_radius_m=0.004,
        pitch_m=0.014,
        axes="xyz",
        sections=8,
    )
    add("thin_rod", a, "create_rod", STEEL, radius_m=0.003, length_m=0.15, sections=16)
    return recipes


# --------------------------------------------------------------------------------------------
# Building, checking, writing
# --------------------------------------------------------------------------------------------


def create_mesh(generator: str, params: dict):
    """Build one object's mesh from its manifest entry, with its centre of mass at the origin.

    Parameters
    ----------
    generator : str
        A key of :data:`GENERATORS`.
    params : dict
        Keyword arguments of that generator, exactly as recorded in the manifest.

    Returns
    -------
    trimesh.Trimesh
        Closed, outward-oriented, in metres, translated so that its volume centroid is at the
        origin.
    """
    trimesh = _trimesh()
    if generator not in GENERATORS:
        raise MeshError(f"generator={generator!r} is unknown; known: {sorted(GENERATORS)}")
    mesh = GENERATORS[generator](**params)
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)
    trimesh.repair.fix_normals(mesh)
    if mesh.is_volume:
        mesh.apply_translation(-mesh.center_mass)
    return mesh


def check_object(mesh, recipe: ObjectRecipe, limits: Limits = LIMITS):
    """Validate a generated mesh as suctionkit will load it; raise :class:`MeshError` if not.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        From :func:`create_mesh`.
    recipe : ObjectRecipe
        Supplies the name (for messages), the class, and the mass or density.
    limits : Limits
        Closed volume, face count, largest and smallest extent, mass, and the centre of mass
        at the origin are checked.

    Returns
    -------
    ObjectModel
        The mesh as :func:`suctionkit.mesh.create_object` builds it, with the recipe's mass.
    """
    from suctionkit.mesh import create_object

    label = f"{recipe.object_class}/{recipe.name}"
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
        raise MeshError(
            f"{label}: generated mesh is not a closed outward volume (watertight="
            f"{mesh.is_watertight}, winding consistent={mesh.is_winding_consistent}, "
            f"volume={mesh.volume:.3g})"
        )
    if len(mesh.faces) > limits.max_faces:
        raise MeshError(f"{label}: {len(mesh.faces)} faces; at most {limits.max_faces} accepted")
    obj = create_object(
        mesh,
        name=recipe.name,
        mass_kg=recipe.mass_kg,
        density_kg_m3=recipe.density_kg_m3,
        compute_poses=True,
    )
    extents = np.sort(obj.extents)
    if not limits.min_extent_m <= extents[-1] <= limits.max_extent_m:
        raise MeshError(
            f"{label}: largest extent {extents[-1]:.4f} m is outside "
            f"[{limits.min_extent_m}, {limits.max_extent_m}] m"
        )
    if extents[0] < limits.min_thickness_m:
        raise MeshError(
            f"{label}: smallest extent {extents[0]:.4f} m is below {limits.min_thickness_m} m"
        )
    if not limits.min_mass_kg <= obj.mass_kg <= limits.max_mass_kg:
        raise MeshError(
            f"{label}: mass {obj.mass_kg:.3f} kg is outside "
            f"[{limits.min_mass_kg}, {limits.max_mass_kg}] kg"
        )
    if np.linalg.norm(obj.center_of_mass) > 1e-6:
        raise MeshError(f"{label}: centre of mass {obj.center_of_mass} is not at the origin")
    return obj


def to_obj_text(mesh, header: Sequence[str] = ()) -> str:
    """A minimal, deterministic Wavefront OBJ (vertices in metres, 1-based faces)."""
    buf = io.StringIO()
    for line in header:
        buf.write(f"# {line}\n")
    np.savetxt(buf, np.asarray(mesh.vertices), fmt="v %.8f %.8f %.8f")
    np.savetxt(buf, np.asarray(mesh.faces) + 1, fmt="f %d %d %d")
    return buf.getvalue().replace("v -0.00000000", "v 0.00000000")


def to_manifest_text(manifest: dict) -> str:
    """The manifest as indented JSON with lists of numbers kept on one line."""
    text = json.dumps(manifest, indent=1)
    flat = re.compile(r"\[\s+([-+0-9.eE,\s]+?)\s+\]")
    return (
        flat.sub(lambda m: "[" + ", ".join(v.strip() for v in m.group(1).split(",")) + "]", text)
        + "\n"
    )


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def generate_objects(
    out: str | Path = DEFAULT_OUT,
    seed: int = 0,
    names: Sequence[str] | None = None,
    limits: Limits = LIMITS,
):
    """Build, check and write every bundled object and the manifest.

    Parameters
    ----------
    out : str or Path
        Output folder; meshes go to ``out/<class>/<name>.obj`` and the manifest to
        ``out/manifest.json``.
    seed : int
        Seeds the parameter draws (see :func:`build_recipes`).
    names : sequence of str, optional
        Only these objects (the manifest then lists only them).
    limits : Limits

    Returns
    -------
    manifest : dict
    objects : dict of str to ObjectModel
        The written objects as loaded back from disk, by name.

    Raises
    ------
    MeshError
        If any object fails its checks; nothing of that object is written.
    """
    from suctionkit.mesh import load_object

    out = Path(out)
    recipes = build_recipes(np.random.default_rng(seed))
    if names is not None:
        unknown = sorted(set(names) - {r.name for r in recipes})
        if unknown:
            raise MeshError(f"names={unknown} are not bundled objects")
        recipes = [r for r in recipes if r.name in set(names)]
    entries, objects = [], {}
    for recipe in recipes:
        mesh = create_mesh(recipe.generator, recipe.params)
        check_object(mesh, recipe, limits)
        rel = Path(recipe.object_class) / f"{recipe.name}.obj"
        text = to_obj_text(
            mesh,
            header=[
                f"suctionkit bundled object {recipe.name} ({recipe.object_class})",
                f"generator {recipe.generator} version {GENERATOR_VERSION}; units m; "
                "origin at the centre of mass",
            ],
        )
        if len(text.encode()) > limits.max_file_bytes:
            raise MeshError(
                f"{rel}: {len(text.encode())} bytes; at most {limits.max_file_bytes} accepted"
            )
        (out / recipe.object_class).mkdir(parents=True, exist_ok=True)
        _write_atomic(out / rel, text)
        loaded = load_object(
            out / rel,
            mass_kg=recipe.mass_kg,
            density_kg_m3=recipe.density_kg_m3,
            name=recipe.name,
        )
        if abs(loaded.trimesh.volume - mesh.volume) > 1e-6 * mesh.volume + 1e-12:
            (out / rel).unlink()
            raise MeshError(f"{rel}: volume changed when read back; the file was removed")
        objects[recipe.name] = loaded
        entry = {
            "name": recipe.name,
            "class": recipe.object_class,
            "file": rel.as_posix(),
        }
        if recipe.mass_kg is not None:
            entry["mass_kg"] = recipe.mass_kg
        else:
            entry["density_kg_m3"] = recipe.density_kg_m3
        entry.update(
            generator=recipe.generator,
            params=recipe.params,
            computed={
                "mass_kg": round(loaded.mass_kg, 5),
                "volume_m3": float(f"{loaded.trimesh.volume:.6g}"),
                "extents_m": np.round(loaded.extents, 5).tolist(),
                "num_faces": int(loaded.num_faces),
            },
        )
        entries.append(entry)
        log.info(
            "%s/%s: %d faces, %.0f g, extents %s mm",
            recipe.object_class,
            recipe.name,
            loaded.num_faces,
            1000 * loaded.mass_kg,
            np.round(1000 * loaded.extents).astype(int).tolist(),
        )
    manifest = {
        "description": "suctionkit bundled object sets (paper Sec. VII-A classes)",
        "generator": "evaluation.generate_objects",
        "generator_version": GENERATOR_VERSION,
        "seed": int(seed),
        "units": "m",
        "frame": "origin at the centre of mass (uniform density volume centroid)",
        "objects": entries,
    }
    _write_atomic(out / "manifest.json", to_manifest_text(manifest))
    return manifest, objects


# --------------------------------------------------------------------------------------------
# Contact sheet
# --------------------------------------------------------------------------------------------

CLASS_COLOURS = {
    "basic": (0.35, 0.55, 0.85),
    "typical": (0.35, 0.7, 0.4),
    "adversarial": (0.85, 0.45, 0.3),
}


def save_contact_sheet(objects, classes, path: str | Path, columns: int = 8) -> None:
    """Draw every object in its most probable resting pose as a shaded thumbnail grid.

    Parameters
    ----------
    objects : dict of str to ObjectModel
    classes : dict of str to str
        Class of each object (sets the colour).
    path : str or Path
        PNG to write.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    names = list(objects)
    rows = int(np.ceil(len(names) / columns))
    fig = plt.figure(figsize=(2.2 * columns, 2.4 * rows), dpi=90)
    light = np.array([0.4, -0.5, 0.77])
    light /= np.linalg.norm(light)
    elev, azim = np.radians(30.0), np.radians(-60.0)
    eye = np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])
    for i, name in enumerate(names):
        obj = objects[name]
        T = obj.stable_poses[0]
        v = obj.vertices @ T[:3, :3].T + T[:3, 3]
        tris = v[obj.faces]
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-18)
        front = normals @ eye > 0  # back faces only confuse matplotlib's depth sort
        tris, normals = tris[front], normals[front]
        shade = 0.35 + 0.65 * np.clip(normals @ light, 0.0, 1.0)
        colour = np.asarray(CLASS_COLOURS.get(classes[name], (0.6, 0.6, 0.6)))
        ax = fig.add_subplot(rows, columns, i + 1, projection="3d")
        ax.add_collection3d(
            Poly3DCollection(
                tris,
                facecolors=shade[:, None] * colour,
                edgecolors=shade[:, None] * colour,  # hides the seams between faces
                linewidths=0.3,
            )
        )
        centre = (v.min(axis=0) + v.max(axis=0)) / 2
        half = (v.max(axis=0) - v.min(axis=0)).max() / 2
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=np.degrees(elev), azim=np.degrees(azim))
        ax.set_axis_off()
        ext = np.round(1000 * obj.extents).astype(int)
        ax.set_title(
            f"{name}\n{ext[0]}x{ext[1]}x{ext[2]} mm, {1000 * obj.mass_kg:.0f} g",
            fontsize=8,
            color=colour * 0.7,
        )
    fig.suptitle(
        "suctionkit bundled objects: basic (blue), typical (green), adversarial (orange)",
        fontsize=12,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m evaluation.generate_objects", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    parser.add_argument("--seed", type=int, default=0, help="seed of the parameter draws")
    parser.add_argument("--contact-sheet", type=Path, default=None, help="PNG of all objects")
    parser.add_argument("--only", nargs="*", default=None, help="generate only these objects")
    parser.add_argument("-v", "--verbose", action="store_true")
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(message)s"
    )
    manifest, objects = generate_objects(args.out, seed=args.seed, names=args.only)
    counts = {c: sum(e["class"] == c for e in manifest["objects"]) for c in OBJECT_CLASSES}
    print(f"wrote {len(objects)} objects to {args.out} ({counts})")
    if args.contact_sheet is not None:
        classes = {e["name"]: e["class"] for e in manifest["objects"]}
        save_contact_sheet(objects, classes, args.contact_sheet)
        print(f"wrote contact sheet {args.contact_sheet}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
