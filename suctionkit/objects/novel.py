"""Object families for training and validation: procedural shapes the test set does not hold.

The bundled objects of ``fixtures/objects`` (seed 0) are the **test** set. Training and
validation objects (``suctionkit objects generate --seed S --count N``) come from the families
here, none of which is a family of the test set, so no training object is a scaled, reseeded or
re-parameterised copy of a test object (DESIGN.md, "Novel means novel"; the paper trained on
1,500 models and tested on objects it never saw). Each family has a generator function (its
name is the manifest's ``generator``) and a draw function that turns a random stream into that
generator's exact parameters and a density.

Basic (prismatic and cylindrical, of cross-sections no bundled Basic object has)
    ``ellipse_prism`` elliptic cylinders (never circular), ``polygon_prism`` prisms over random
    convex polygons (never regular), ``stadium_prism`` obround slabs and bars, ``frustum``
    truncated cones and pyramids.
Typical (varied geometry, many near-planar patches)
    ``lathe`` revolutions of random smooth profiles, ``extrusion`` random star-shaped polygons
    extruded (some with a bore), ``primitive_union`` chains of touching boxes, cylinders and
    spheres, ``handle_tool`` a handle with a disc, ball, blade or block head.
Adversarial (curved or narrow surfaces, few sealable points)
    ``superquadric`` superellipsoids with random exponents away from the ellipsoid's 1,
    ``displaced_blob`` spheres displaced by random plane waves of random frequency,
    ``perforated_cylinder`` cylinders drilled through on a random pitch, ``curved_tube`` narrow
    tubes along random arcs and S-curves, ``twisted_prism`` star sections extruded with a
    twist.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from suctionkit.errors import MeshError
from suctionkit.objects.primitives import (
    box,
    circle,
    cylinder,
    difference,
    extrude,
    from_manifold,
    polygon,
    revolve,
    rotated,
    translated,
    trimesh_module,
    union,
)
from suctionkit.objects.recipes import (
    ALUMINIUM,
    CARDBOARD_BOX,
    PLASTIC,
    PRINTED,
    WOOD,
    mm,
)

# ------------------------------------------------------------------------------ generators


def _unit_directions(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) on the unit sphere and faces (F, 3) of an icosphere."""
    sphere = trimesh_module().creation.icosphere(subdivisions=int(subdivisions), radius=1.0)
    d = np.asarray(sphere.vertices, dtype=np.float64)
    return d / np.linalg.norm(d, axis=1, keepdims=True), np.asarray(sphere.faces)


def create_ellipse_prism(semi_axes_m, height_m, sections):
    """An elliptic cylinder: an ellipse of ``semi_axes_m`` (2,) extruded by ``height_m``."""
    t = np.linspace(0.0, 2 * np.pi, int(sections), endpoint=False)
    a, b = semi_axes_m
    return extrude(polygon(np.column_stack([a * np.cos(t), b * np.sin(t)])), height_m)


def create_polygon_prism(points_xy_m, height_m):
    """A right prism over the convex hull of ``points_xy_m`` (N, 2)."""
    import manifold3d

    points = np.asarray(points_xy_m, dtype=np.float64)
    return extrude(manifold3d.CrossSection.hull_points(points), height_m)


def create_stadium_prism(length_m, width_m, height_m, sections):
    """An obround (stadium) section of ``length_m`` x ``width_m`` extruded by ``height_m``."""
    r = width_m / 2
    half = length_m / 2 - r
    a = np.linspace(-np.pi / 2, np.pi / 2, int(sections) // 2 + 1)
    right = np.column_stack([half + r * np.cos(a), r * np.sin(a)])
    left = np.column_stack([-half - r * np.cos(a), -r * np.sin(a)])
    return extrude(polygon(np.concatenate([right, left])), height_m)


def create_frustum(bottom_radius_m, top_radius_m, height_m, sections):
    """A truncated cone (a truncated pyramid for few ``sections``)."""
    r0, r1, h = bottom_radius_m, top_radius_m, height_m
    return revolve([(0, 0), (r0, 0), (r1, h), (0, h)], int(sections))


def create_lathe(knot_radii_m, height_m, sections, samples):
    """A solid of revolution whose radius runs smoothly through ``knot_radii_m`` from z = 0 to
    ``height_m`` (cosine-eased between equally spaced knots), closed by flat ends."""
    knots = np.asarray(knot_radii_m, dtype=np.float64)
    s = np.linspace(0.0, len(knots) - 1, int(samples))
    i = np.minimum(np.floor(s).astype(int), len(knots) - 2)
    ease = 0.5 - 0.5 * np.cos(np.pi * (s - i))
    r = knots[i] + (knots[i + 1] - knots[i]) * ease
    z = s / (len(knots) - 1) * height_m
    profile = np.concatenate([[(0.0, 0.0)], np.column_stack([r, z]), [(0.0, height_m)]])
    return revolve(profile, int(sections))


def create_extrusion(points_xy_m, height_m, bore_radius_m, bore_sections):
    """A polygon ``points_xy_m`` (N, 2) extruded by ``height_m``, with a central bore of
    ``bore_radius_m`` through it (none for 0)."""
    section = polygon(points_xy_m)
    if bore_radius_m > 0:
        section = section - circle(bore_radius_m, int(bore_sections))
    return extrude(section, height_m)


def _primitive(part):
    kind, size, centre = part["kind"], part["size_m"], part["center_m"]
    if kind == "box":
        return box(size, centre)
    if kind == "cylinder":
        return cylinder(size[0], size[1], 32, centre, axis=part["axis"])
    if kind == "sphere":
        sphere = trimesh_module().creation.icosphere(subdivisions=2, radius=size[0])
        return translated(sphere, centre)
    raise MeshError(f"primitive kind={kind!r} is not one of 'box', 'cylinder', 'sphere'")


def create_primitive_union(parts):
    """The union of primitives; ``parts`` is a list of ``{"kind": "box" | "cylinder" |
    "sphere", "size_m": extents (3) | (radius, length) | (radius,), "center_m": (3),
    "axis": "x" | "y" | "z"}``."""
    return union([_primitive(p) for p in parts])


def create_handle_tool(handle_length_m, handle_radius_m, handle_sections, head, head_size_m):
    """A handle along x with a head across its far end: ``head`` is ``"disc"`` (radius,
    thickness), ``"ball"`` (radius,), ``"blade"`` (length, width, thickness) or ``"block"``
    (extents (3))."""
    L = handle_length_m
    handle = cylinder(handle_radius_m, L, int(handle_sections), (L / 2, 0, 0), axis="x")
    s = head_size_m
    if head == "disc":
        part = cylinder(s[0], s[1], 40, (L + s[0] - 2 * handle_radius_m, 0, 0), axis="z")
    elif head == "ball":
        ball = trimesh_module().creation.icosphere(subdivisions=3, radius=s[0])
        part = translated(ball, (L + 0.7 * s[0], 0, 0))
    elif head == "blade":
        part = box(s, (L + s[0] / 2 - 0.005, 0, 0))
    elif head == "block":
        part = box(s, (L - s[0] / 2, 0, 0))
    else:
        raise MeshError(f"head={head!r} is not one of 'disc', 'ball', 'blade', 'block'")
    return union([handle, part])


def create_superquadric(radii_m, exponents, subdivisions):
    """A superellipsoid ``((|x/a|^(2/e2) + |y/b|^(2/e2))^(e2/e1) + |z/c|^(2/e1)) = 1``:
    each icosphere direction scaled out to the surface (the function is homogeneous)."""
    d, faces = _unit_directions(subdivisions)
    a, b, c = radii_m
    e1, e2 = exponents
    f = (np.abs(d[:, 0] / a) ** (2 / e2) + np.abs(d[:, 1] / b) ** (2 / e2)) ** (e2 / e1)
    f = f + np.abs(d[:, 2] / c) ** (2 / e1)
    t = f ** (-e1 / 2)
    return trimesh_module().Trimesh(d * t[:, None], faces, process=False)


def create_displaced_blob(radius_m, directions, frequencies, amplitudes, phases, subdivisions):
    """A sphere whose radius is ``radius_m * (1 + sum_k A_k sin(f_k d . u_k + phi_k))`` in
    direction ``d``: plane waves of directions ``u_k`` (K, 3), frequencies ``f_k`` (rad per
    unit radius), relative amplitudes ``A_k`` (summing below 1) and phases ``phi_k``."""
    d, faces = _unit_directions(subdivisions)
    u = np.asarray(directions, dtype=np.float64)
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    waves = np.sin(d @ u.T * np.asarray(frequencies) + np.asarray(phases))
    r = radius_m * (1 + waves @ np.asarray(amplitudes, dtype=np.float64))
    return trimesh_module().Trimesh(d * r[:, None], faces, process=False)


def create_perforated_cylinder(radius_m, length_m, hole_radius_m, pitch_m, rows, sections):
    """A cylinder along x drilled through by ``rows`` rings of holes across it: ring ``j`` sits
    at x = (j - (rows - 1) / 2) pitch, its holes at angles of 180 / rows degree steps."""
    body = cylinder(radius_m, length_m, int(sections), axis="x")
    cutters = []
    for j in range(int(rows)):
        x = (j - (rows - 1) / 2) * pitch_m
        angle = np.pi * j / rows
        hole = rotated(cylinder(hole_radius_m, 2.2 * radius_m, 12, axis="z"), angle, [1, 0, 0])
        cutters.append(translated(hole, (x, 0, 0)))
    return difference(body, cutters)


def create_curved_tube(radius_m, centerline_m, ring_sections):
    """A closed tube of ``radius_m`` along the polyline ``centerline_m`` (M, 3), flat-capped.

    Rings are placed in planes orthogonal to the local tangent with a rotation-minimising
    frame; the centreline must bend slowly compared with the radius.
    """
    trimesh = trimesh_module()
    c = np.asarray(centerline_m, dtype=np.float64)
    tangents = np.gradient(c, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normal = np.cross(tangents[0], [0.0, 0.0, 1.0])
    if np.linalg.norm(normal) < 1e-6:
        normal = np.cross(tangents[0], [1.0, 0.0, 0.0])
    normal /= np.linalg.norm(normal)
    n = int(ring_sections)
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    rings = []
    for t in tangents:
        normal = normal - (normal @ t) * t
        normal /= np.linalg.norm(normal)
        binormal = np.cross(t, normal)
        rings.append(radius_m * (np.cos(a)[:, None] * normal + np.sin(a)[:, None] * binormal))
    rings = np.asarray(rings) + c[:, None, :]
    m = len(c)
    vertices = np.concatenate([rings.reshape(-1, 3), c[[0, -1]]])
    idx = np.arange(m * n).reshape(m, n)
    a0, a1 = idx[:-1], np.roll(idx[:-1], -1, axis=1)
    b0, b1 = idx[1:], np.roll(idx[1:], -1, axis=1)
    side = np.concatenate(
        [np.stack([a0, a1, b1], -1).reshape(-1, 3), np.stack([a0, b1, b0], -1).reshape(-1, 3)]
    )
    start, end = m * n, m * n + 1
    cap0 = np.stack([np.full(n, start), idx[0, 1:].tolist() + [idx[0, 0]], idx[0]], -1)
    cap1 = np.stack([np.full(n, end), idx[-1], np.roll(idx[-1], -1)], -1)
    mesh = trimesh.Trimesh(vertices, np.concatenate([side, cap0, cap1]), process=True)
    trimesh.repair.fix_normals(mesh)
    return mesh


def create_twisted_prism(points_xy_m, height_m, twist_deg, divisions):
    """A star-shaped polygon ``points_xy_m`` (N, 2) extruded by ``height_m`` while it turns by
    ``twist_deg`` (``divisions`` intermediate sections)."""
    solid = polygon(points_xy_m).extrude(height_m, int(divisions), float(twist_deg))
    return from_manifold(solid)


GENERATORS = (
    create_ellipse_prism,
    create_polygon_prism,
    create_stadium_prism,
    create_frustum,
    create_lathe,
    create_extrusion,
    create_primitive_union,
    create_handle_tool,
    create_superquadric,
    create_displaced_blob,
    create_perforated_cylinder,
    create_curved_tube,
    create_twisted_prism,
)
"""The training families' generator functions (the manifest's ``generator`` names)."""

# ------------------------------------------------------------------------------ draws


def _star_polygon(rng, n, radius_m, inner, aspect=1.0):
    """A simple star-shaped polygon of ``n`` vertices, counter-clockwise: random angular gaps
    (each 1/3 to 5/3 of the mean, one full turn in all), random radii, x stretched by
    ``aspect``."""
    gaps = rng.uniform(1 / 3, 5 / 3, n)
    angles = rng.uniform(0, 2 * np.pi) + np.cumsum(gaps * (2 * np.pi / gaps.sum()))
    radii = radius_m * rng.uniform(inner, 1.0, n)
    return mm(np.column_stack([radii * np.cos(angles) * aspect, radii * np.sin(angles)]))


def _basic_density(rng):
    return float(rng.choice([WOOD, PLASTIC, CARDBOARD_BOX, 450.0, 900.0]))


def draw_ellipse_prism(rng):
    a = rng.uniform(0.02, 0.065)
    b = a * rng.uniform(0.35, 0.75)
    h = rng.uniform(0.012, 0.16)
    params = dict(semi_axes_m=mm([a, b]), height_m=mm(h), sections=48)
    return params, _basic_density(rng)


def draw_polygon_prism(rng):
    n = int(rng.integers(3, 10))
    points = _star_polygon(rng, n, rng.uniform(0.025, 0.07), 0.55, rng.uniform(0.5, 1.0))
    params = dict(points_xy_m=points, height_m=mm(rng.uniform(0.012, 0.14)))
    return params, _basic_density(rng)


def draw_stadium_prism(rng):
    width = rng.uniform(0.02, 0.07)
    length = width * rng.uniform(1.4, 4.5)
    params = dict(
        length_m=mm(length), width_m=mm(width), height_m=mm(rng.uniform(0.01, 0.12)),
        sections=32,
    )  # fmt: skip
    return params, _basic_density(rng)


def draw_frustum(rng):
    r0 = rng.uniform(0.02, 0.06)
    params = dict(
        bottom_radius_m=mm(r0),
        top_radius_m=mm(r0 * rng.uniform(0.45, 0.85)),
        height_m=mm(rng.uniform(0.02, 0.14)),
        sections=int(rng.choice([4, 5, 7, 48])),
    )
    return params, _basic_density(rng)


def _typical_density(rng):
    return float(rng.choice([PLASTIC, WOOD, 700.0, 1400.0, ALUMINIUM / 3]))


def draw_lathe(rng):
    k = int(rng.integers(3, 7))
    base = rng.uniform(0.015, 0.045)
    knots = base * rng.uniform(0.35, 1.0, k)
    knots[0] = max(knots[0], 0.6 * base)  # a foot to stand on
    params = dict(
        knot_radii_m=mm(knots), height_m=mm(rng.uniform(0.05, 0.2)), sections=40, samples=24
    )
    return params, _typical_density(rng)


def draw_extrusion(rng):
    n = int(rng.integers(5, 13))
    radius = rng.uniform(0.03, 0.08)
    inner = rng.uniform(0.45, 0.85)
    points = _star_polygon(rng, n, radius, inner, rng.uniform(0.6, 1.0))
    inscribed = np.min(np.linalg.norm(points, axis=1)) * np.cos(np.pi / 3)
    bore = mm(rng.uniform(0.3, 0.6) * inscribed) if rng.random() < 0.4 else 0.0
    params = dict(
        points_xy_m=points, height_m=mm(rng.uniform(0.008, 0.06)), bore_radius_m=bore,
        bore_sections=24,
    )  # fmt: skip
    return params, _typical_density(rng)


def draw_primitive_union(rng):
    parts = []
    centre, prev_half = np.zeros(3), np.zeros(3)
    for j in range(int(rng.integers(2, 5))):
        kind = str(rng.choice(["box", "cylinder", "sphere"], p=[0.45, 0.4, 0.15]))
        if kind == "box":
            size = rng.uniform(0.015, 0.08, 3)
            half = size / 2
        elif kind == "cylinder":
            size = np.array([rng.uniform(0.008, 0.03), rng.uniform(0.02, 0.1)])
            half = np.full(3, size[0])
        else:
            size = np.array([rng.uniform(0.01, 0.03)])
            half = np.full(3, size[0])
        axis = str(rng.choice(["x", "y", "z"]))
        if kind == "cylinder":
            half["xyz".index(axis)] = size[1] / 2
        if j > 0:
            # Touch the previous part: step along a random axis by most of both half-sizes.
            k = int(rng.integers(3))
            step = np.zeros(3)
            step[k] = rng.choice([-1, 1]) * 0.7 * (prev_half[k] + half[k])
            centre = centre + step + rng.uniform(-0.3, 0.3, 3) * prev_half * (np.arange(3) != k)
        parts.append({"kind": kind, "size_m": mm(size), "center_m": mm(centre), "axis": axis})
        prev_half = half
    return dict(parts=parts), _typical_density(rng)


def draw_handle_tool(rng):
    radius = rng.uniform(0.006, 0.016)
    head = str(rng.choice(["disc", "ball", "blade", "block"]))
    if head == "disc":
        size = [rng.uniform(2.0, 4.0) * radius, rng.uniform(0.006, 0.02)]
    elif head == "ball":
        size = [rng.uniform(1.5, 2.8) * radius]
    elif head == "blade":
        size = [rng.uniform(0.03, 0.08), rng.uniform(2.5, 5.0) * radius, rng.uniform(0.003, 0.008)]
    else:
        size = [rng.uniform(0.015, 0.04), rng.uniform(0.02, 0.05), rng.uniform(0.02, 0.05)]
    params = dict(
        handle_length_m=mm(rng.uniform(0.08, 0.17)), handle_radius_m=mm(radius),
        handle_sections=int(rng.choice([6, 8, 20])), head=head, head_size_m=mm(size),
    )  # fmt: skip
    return params, _typical_density(rng)


def _exponent(rng, low=1.25, high=1.9):
    return round(float(rng.uniform(low, high)), 3)


def draw_superquadric(rng):
    radii = rng.uniform(0.024, 0.05) * np.r_[1.0, rng.uniform(0.5, 1.0, 2)]
    e1 = _exponent(rng) if rng.random() < 0.7 else round(float(rng.uniform(0.45, 0.75)), 3)
    params = dict(radii_m=mm(radii), exponents=[e1, _exponent(rng)], subdivisions=4)
    return params, PRINTED * float(rng.uniform(0.85, 1.15))


def draw_displaced_blob(rng):
    k = int(rng.integers(2, 5))
    directions = rng.normal(size=(k, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    amplitudes = rng.dirichlet(np.ones(k)) * rng.uniform(0.06, 0.18)
    params = dict(
        radius_m=mm(rng.uniform(0.018, 0.04)),
        directions=np.round(directions, 4).tolist(),
        frequencies=np.round(rng.uniform(4.0, 14.0, k), 3).tolist(),
        amplitudes=np.round(amplitudes, 4).tolist(),
        phases=np.round(rng.uniform(0, 2 * np.pi, k), 4).tolist(),
        subdivisions=4,
    )
    return params, PRINTED * float(rng.uniform(0.85, 1.15))


def draw_perforated_cylinder(rng):
    radius = rng.uniform(0.012, 0.03)
    hole = rng.uniform(0.002, min(0.0045, 0.35 * radius))
    pitch = rng.uniform(2.6 * hole, 2.6 * hole + 0.012)
    rows = int(rng.integers(3, 9))
    params = dict(
        radius_m=mm(radius), length_m=mm(rows * pitch + rng.uniform(0.01, 0.03)),
        hole_radius_m=mm(hole), pitch_m=mm(pitch), rows=rows, sections=40,
    )  # fmt: skip
    return params, PRINTED * float(rng.uniform(0.85, 1.15))


def draw_curved_tube(rng):
    radius = rng.uniform(0.004, 0.009)
    length = rng.uniform(0.08, 0.2)
    s = np.linspace(0.0, 1.0, 33)
    bends = rng.uniform(-1, 1, 2) * rng.uniform(0.5, 2.2)  # curvature (1/length) of two halves
    angle = np.cumsum(np.where(s < 0.5, bends[0], bends[1])) * (s[1] - s[0]) * np.pi
    step = length * (s[1] - s[0])
    xy = np.cumsum(np.column_stack([np.cos(angle), np.sin(angle)]) * step, axis=0)
    z = rng.uniform(-0.15, 0.15) * length * np.sin(np.pi * s)  # a gentle lift out of plane
    params = dict(radius_m=mm(radius), centerline_m=mm(np.column_stack([xy, z])), ring_sections=16)
    return params, float(rng.choice([PRINTED, ALUMINIUM]))


def draw_twisted_prism(rng):
    n = int(rng.integers(3, 8))
    radius = rng.uniform(0.015, 0.035)
    a = np.arange(2 * n) * np.pi / n
    r = np.where(np.arange(2 * n) % 2 == 0, radius, radius * rng.uniform(0.45, 0.8))
    params = dict(
        points_xy_m=mm(np.column_stack([r * np.cos(a), r * np.sin(a)])),
        height_m=mm(rng.uniform(0.04, 0.14)),
        twist_deg=round(float(rng.uniform(60.0, 240.0)), 2),
        divisions=24,
    )
    return params, PRINTED * float(rng.uniform(0.85, 1.15))


FAMILIES: dict[str, tuple[tuple[str, str, Callable], ...]] = {
    "basic": (
        ("ellipse_prism", "create_ellipse_prism", draw_ellipse_prism),
        ("polygon_prism", "create_polygon_prism", draw_polygon_prism),
        ("stadium_prism", "create_stadium_prism", draw_stadium_prism),
        ("frustum", "create_frustum", draw_frustum),
    ),
    "typical": (
        ("lathe", "create_lathe", draw_lathe),
        ("extrusion", "create_extrusion", draw_extrusion),
        ("primitive_union", "create_primitive_union", draw_primitive_union),
        ("handle_tool", "create_handle_tool", draw_handle_tool),
    ),
    "adversarial": (
        ("superquadric", "create_superquadric", draw_superquadric),
        ("displaced_blob", "create_displaced_blob", draw_displaced_blob),
        ("perforated_cylinder", "create_perforated_cylinder", draw_perforated_cylinder),
        ("curved_tube", "create_curved_tube", draw_curved_tube),
        ("twisted_prism", "create_twisted_prism", draw_twisted_prism),
    ),
}
"""Per class, the training families as ``(family name, generator name, draw function)``; a
draw function takes a ``numpy.random.Generator`` and returns ``(params, density_kg_m3)``."""
