"""Typical objects (paper Sec. VII-A): varied geometry with many near-planar patches.

Generator functions take lengths in metres and return a ``trimesh.Trimesh``; :func:`add_recipes`
lists the bundled Typical objects."""

from __future__ import annotations

import numpy as np

from suctionkit.errors import MeshError
from suctionkit.objects.basic import create_chamfered_box, create_rounded_box
from suctionkit.objects.primitives import (
    box,
    circle,
    cylinder,
    difference,
    extrude,
    intersection,
    rect,
    revolve,
    rotated,
    translated,
    trimesh_module,
    union,
)
from suctionkit.objects.recipes import (
    ALUMINIUM,
    CERAMIC,
    GLASS,
    PLASTIC,
    STEEL,
    WATER,
    WOOD,
    mm,
)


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
    return revolve(profile, sections)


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
    trimesh = trimesh_module()
    body = cylinder(outer_radius_m, height_m, sections, center_m=(0, 0, height_m / 2))
    cavity_h = height_m - base_m + 0.01
    cavity = cylinder(
        outer_radius_m - wall_m, cavity_h, sections, center_m=(0, 0, base_m + cavity_h / 2)
    )
    torus = trimesh.creation.torus(
        handle_radius_m, handle_thickness_m / 2, major_sections=sections, minor_sections=12
    )
    torus = rotated(torus, np.pi / 2, [1, 0, 0])  # ring in the xz plane
    torus = translated(torus, (outer_radius_m, 0, height_m / 2))
    keep = box(
        (2 * handle_radius_m, 4 * handle_radius_m, 4 * handle_radius_m),
        center_m=(outer_radius_m - 0.5 * wall_m + handle_radius_m, 0, height_m / 2),
    )
    handle = intersection([torus, keep])
    return union([difference(body, [cavity]), handle])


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
        section = rect((flange_m, t), (flange_m / 2, t / 2)) + rect((t, web_m), (t / 2, web_m / 2))
        hole_x = np.linspace(t, flange_m, holes_per_flange + 2)[1:-1]
    elif profile == "U":
        section = (
            rect((flange_m, t), (flange_m / 2, t / 2))
            + rect((t, web_m), (t / 2, web_m / 2))
            + rect((t, web_m), (flange_m - t / 2, web_m / 2))
        )
        hole_x = np.linspace(t, flange_m - t, holes_per_flange + 2)[1:-1]
    elif profile == "T":
        section = rect((flange_m, t), (flange_m / 2, t / 2)) + rect(
            (t, web_m), (flange_m / 2, web_m / 2)
        )
        half = np.linspace(0, flange_m / 2 - t / 2, holes_per_flange // 2 + 2)[1:-1]
        hole_x = np.concatenate([half, flange_m - half])
    else:
        raise MeshError(f"bracket profile={profile!r} is not one of 'L', 'U', 'T'")
    plate = extrude(section, width_m, plane="xz")
    holes = [
        cylinder(hole_radius_m, 4 * t, sections, center_m=(float(x), 0.0, t / 2)) for x in hole_x
    ]
    return difference(plate, holes) if holes else plate


def create_hammer(handle_length_m, handle_radius_m, head_extents_m, handle_sections, chamfer_m):
    """A hammer: a cylindrical handle along x with a chamfered box head across its end."""
    handle = cylinder(
        handle_radius_m, handle_length_m, handle_sections, (handle_length_m / 2, 0, 0), axis="x"
    )
    head = translated(
        create_chamfered_box(head_extents_m, chamfer_m),
        (handle_length_m - head_extents_m[0] / 2, 0, 0),
    )
    return union([handle, head])


def create_wrench(
    length_m, handle_width_m, thickness_m, head_radius_m, ring_hole_radius_m, jaw_width_m
):
    """A flat open-ring spanner: a bar with a ring end (hexagonal hole) and an open-jaw end."""
    handle = rect((length_m, handle_width_m))
    ring = circle(head_radius_m, 32, (length_m / 2, 0))
    jaw = circle(head_radius_m * 1.1, 32, (-length_m / 2, 0))
    hex_hole = circle(ring_hole_radius_m, 6, (length_m / 2, 0))
    slot = rect((2.2 * head_radius_m, jaw_width_m), (-length_m / 2 - 0.6 * head_radius_m, 0))
    section = handle + ring + jaw - hex_hole - slot
    return extrude(section, thickness_m)


def create_screwdriver(
    handle_radius_m, handle_length_m, shaft_radius_m, shaft_length_m, tip_thickness_m
):
    """A screwdriver along x: an octagonal handle, a round shaft and a flattened tip."""
    handle = cylinder(handle_radius_m, handle_length_m, 8, (handle_length_m / 2, 0, 0), "x")
    shaft = cylinder(
        shaft_radius_m,
        shaft_length_m,
        16,
        (handle_length_m + shaft_length_m / 2 - 0.005, 0, 0),
        "x",
    )
    tip_len = 0.012
    flats = box(
        (tip_len + 0.002, 4 * shaft_radius_m, tip_thickness_m),
        (handle_length_m + shaft_length_m - 0.005 - tip_len / 2, 0, 0),
    )
    keep_shaft = box(
        (shaft_length_m - tip_len, 4 * shaft_radius_m, 4 * shaft_radius_m),
        (handle_length_m + (shaft_length_m - tip_len) / 2 - 0.005, 0, 0),
    )
    tip = intersection([shaft, union([flats, keep_shaft])])
    return union([handle, tip])


def create_stacked_blocks(blocks):
    """Toy blocks stacked: ``blocks`` is a list of ``[extents_m(3), center_m(3)]``."""
    return union([box(ext, ctr) for ext, ctr in blocks])


def create_toy_car(body_extents_m, cabin_extents_m, wheel_radius_m, wheel_width_m, sections):
    """A toy car: a body box, a cabin box on top and four cylindrical wheels."""
    lx, ly, lz = body_extents_m
    cx, cy, cz = cabin_extents_m
    body = box(body_extents_m, (0, 0, wheel_radius_m + lz / 2 - 0.004))
    cabin = box(cabin_extents_m, (-0.1 * lx, 0, wheel_radius_m + lz - 0.004 + cz / 2))
    wheels = [
        cylinder(
            wheel_radius_m,
            wheel_width_m,
            sections,
            (sx * 0.32 * lx, sy * ly / 2, wheel_radius_m),
            "y",
        )
        for sx in (-1, 1)
        for sy in (-1, 1)
    ]
    return union([body, cabin, *wheels])


def create_stapler(length_m, width_m, base_height_m, arm_height_m, gap_m, hinge_length_m):
    """A stapler: a base plate, an arm above it with a gap, joined by a hinge block at the back."""
    base = box((length_m, width_m, base_height_m), (0, 0, base_height_m / 2))
    arm_len = 0.92 * length_m
    arm_z = base_height_m + gap_m + arm_height_m / 2
    arm = create_rounded_box((arm_len, 0.8 * width_m, arm_height_m), 0.3 * width_m)
    arm = translated(arm, (-length_m / 2 + arm_len / 2, 0, arm_z - arm_height_m / 2))
    hinge = box(
        (hinge_length_m, 0.8 * width_m, gap_m + 0.004),
        (-length_m / 2 + hinge_length_m / 2, 0, base_height_m + gap_m / 2),
    )
    return union([base, arm, hinge])


def create_book(extents_m, cover_m, inset_m):
    """A hardback: two cover boards and a spine around a slightly inset page block."""
    lx, ly, lz = extents_m
    covers = [box((lx, ly, cover_m), (0, 0, sz * (lz - cover_m) / 2)) for sz in (-1, 1)]
    spine = box((cover_m, ly, lz), (-(lx - cover_m) / 2, 0, 0))
    pages = box((lx - inset_m, ly - 2 * inset_m, lz - 2 * cover_m + 0.001), (-inset_m / 2, 0, 0))
    return union([*covers, spine, pages])


def create_tape_roll(outer_radius_m, inner_radius_m, width_m, sections):
    """A roll of tape: an annular cylinder."""
    profile = [
        (inner_radius_m, 0),
        (outer_radius_m, 0),
        (outer_radius_m, width_m),
        (inner_radius_m, width_m),
        (inner_radius_m, 0),
    ]
    return revolve(profile, sections)


def create_remote(extents_m, corner_radius_m, button_radius_m, button_height_m, grid):
    """A remote control: a rounded box with a grid of cylindrical buttons on top."""
    lx, ly, lz = extents_m
    body = create_rounded_box(extents_m, corner_radius_m, 24)
    nx, ny = grid
    xs = np.linspace(-0.3 * lx, 0.35 * lx, nx)
    ys = np.linspace(-0.25 * ly, 0.25 * ly, ny) if ny > 1 else np.zeros(1)
    buttons = [
        cylinder(button_radius_m, 2 * button_height_m, 12, (float(x), float(y), lz))
        for x in xs
        for y in ys
    ]
    return union([body, *buttons])


def create_revolved(profile_rz, sections):
    """A solid of revolution (can, jar, spray can, flashlight) from a ``(radius, z)`` profile."""
    return revolve(profile_rz, sections)


def create_tray(extents_m, wall_m, floor_m):
    """An open tray: a box with a rectangular pocket."""
    lx, ly, lz = extents_m
    outer = box(extents_m, (0, 0, lz / 2))
    pocket_h = lz - floor_m + 0.01
    pocket = box((lx - 2 * wall_m, ly - 2 * wall_m, pocket_h), (0, 0, floor_m + pocket_h / 2))
    return difference(outer, [pocket])


def create_tissue_box(extents_m, slot_extents_m, corner_radius_m):
    """A tissue box: a box with a shallow rounded slot in its top."""
    lx, ly, lz = extents_m
    outer = box(extents_m, (0, 0, lz / 2))
    sx, sy, sz = slot_extents_m
    slot = create_rounded_box((sx, sy, sz + 0.01), corner_radius_m, 16)
    slot = translated(slot, (0, 0, lz - sz))
    return difference(outer, [slot])


def create_charger(body_extents_m, prong_extents_m, prong_spacing_m, corner_radius_m):
    """A wall charger: a rounded box with two flat prongs on one end."""
    lx, ly, lz = body_extents_m
    body = create_rounded_box(body_extents_m, corner_radius_m, 16)
    px, py, pz = prong_extents_m
    prongs = [
        box(prong_extents_m, (lx / 2 + px / 2 - 0.002, s * prong_spacing_m / 2, lz / 2))
        for s in (-1, 1)
    ]
    return union([body, *prongs])


GENERATORS = (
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
)
"""This class's generator functions (the manifest's ``generator`` names)."""


def add_recipes(add, jitter, rng: np.random.Generator) -> None:
    """Append the bundled Typical objects, in order.

    ``add(name, cls, generator, density=None, mass=None, **params)`` records one recipe,
    ``jitter(dims)`` scales lengths by a random factor drawn from ``rng``; the draws must stay
    in this order for seed 0 to reproduce the bundled files.
    """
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
        profile_rz=mm(
            [(0, 0), (0.028, 0), (0.033, 0.01), (0.033, 0.112), (0.029, 0.12), (0.0, 0.12)]
        ),
        sections=48,
    )
    add(
        "jar",
        t,
        "create_revolved",
        WATER,
        profile_rz=mm(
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
        profile_rz=mm(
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
        profile_rz=mm(
            [(0, 0), (0.014, 0), (0.014, 0.12), (0.022, 0.14), (0.022, 0.17), (0.0, 0.17)]
        ),
        sections=40,
    )
    add(
        "drinking_glass",
        t,
        "create_revolved",
        GLASS,
        profile_rz=mm(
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
