"""Adversarial objects (paper Sec. VII-A): curved or narrow surfaces, few sealable points.

Generator functions take lengths in metres and return a ``trimesh.Trimesh``; :func:`add_recipes`
lists the bundled Adversarial objects."""

from __future__ import annotations

import numpy as np

from suctionkit.objects.classes import IMPOSSIBLE
from suctionkit.objects.primitives import (
    box,
    cylinder,
    difference,
    extrude,
    heightfield_solid,
    intersection,
    polygon,
    rect,
    revolve,
    rotated,
    translated,
    trimesh_module,
    union,
)
from suctionkit.objects.recipes import (
    ALUMINIUM,
    PRINTED,
    STEEL,
)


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
    section = polygon(np.concatenate([bottom, top[::-1]]))
    return extrude(section, ly, plane="xz")


def create_corrugated_block(extents_m, pitch_m, amplitude_m, samples_per_pitch):
    """A corrugated slab: both faces are sinusoids of ``pitch_m`` (crests along y)."""
    lx, ly, lz = extents_m
    n = int(round(lx / pitch_m * samples_per_pitch))
    xs = np.linspace(-lx / 2, lx / 2, n + 1)
    wave = amplitude_m * (1 - np.cos(2 * np.pi * (xs + lx / 2) / pitch_m))
    top = np.column_stack([xs, lz - wave])
    bottom = np.column_stack([xs, 2 * amplitude_m - wave])
    section = polygon(np.concatenate([bottom, top[::-1]]))
    return extrude(section, ly, plane="xz")


def create_knurled_cylinder(radius_m, height_m, num_teeth, tooth_depth_m, end_cone_m):
    """A knurled cylinder: a star-shaped section with ``num_teeth`` teeth, with conical ends.

    The ends are cut to cones of length ``end_cone_m`` so that they offer no flat disc either.
    """
    angles = np.arange(2 * num_teeth) * np.pi / num_teeth
    radii = np.where(np.arange(2 * num_teeth) % 2 == 0, radius_m, radius_m - tooth_depth_m)
    section = polygon(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]))
    knurled = extrude(section, height_m)
    r_out = radius_m + 0.001
    tip = 0.3 * radius_m
    envelope = revolve(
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
    return intersection([knurled, envelope])


def create_ellipsoid(radii_m, subdivisions):
    """An ellipsoid (a sphere for equal radii): a scaled icosphere."""
    mesh = trimesh_module().creation.icosphere(subdivisions=int(subdivisions), radius=1.0)
    mesh.apply_scale(np.asarray(radii_m, dtype=np.float64))
    return mesh


def create_dimpled_sphere(radius_m, num_dimples, dimple_radius_m, dimple_depth_m, subdivisions):
    """A golf-ball-like sphere: ``num_dimples`` spherical dimples on a Fibonacci lattice."""
    trimesh = trimesh_module()
    ball = trimesh.creation.icosphere(subdivisions=int(subdivisions), radius=radius_m)
    k = np.arange(num_dimples) + 0.5
    z = 1 - 2 * k / num_dimples
    phi = np.pi * (1 + np.sqrt(5)) * k
    rho = np.sqrt(1 - z**2)
    directions = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
    centres = directions * (radius_m + dimple_radius_m - dimple_depth_m)
    cutters = [
        translated(trimesh.creation.icosphere(subdivisions=1, radius=dimple_radius_m), c)
        for c in centres
    ]
    return difference(ball, cutters)


def create_torus(major_radius_m, minor_radius_m, major_sections, minor_sections):
    """A torus lying in the xy plane."""
    return trimesh_module().creation.torus(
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
    return heightfield_solid(x, y, z_top, z_bottom)


def create_wavy_block(extents_m, wavelength_m, amplitude_m, grid):
    """A slab whose top and bottom are egg-crate surfaces ``A sin(2 pi x / L) sin(2 pi y / L)``."""
    lx, ly, lz = extents_m
    x = np.linspace(-lx / 2, lx / 2, grid[0])
    y = np.linspace(-ly / 2, ly / 2, grid[1])
    gx, gy = np.meshgrid(x, y, indexing="ij")
    k = 2 * np.pi / wavelength_m
    wave = amplitude_m * np.sin(k * gx) * np.sin(k * gy)
    return heightfield_solid(x, y, lz - amplitude_m + wave, amplitude_m + wave)


def _array_on_plate(plate_extents_m, pitch_m, make_item):
    """A plate centred on z = 0 with a grid of ``make_item()`` on its top and (mirrored) bottom."""
    lx, ly, lz = plate_extents_m
    plate = box(plate_extents_m)
    nx, ny = int(lx // pitch_m), int(ly // pitch_m)
    xs = (np.arange(nx) - (nx - 1) / 2) * pitch_m
    ys = (np.arange(ny) - (ny - 1) / 2) * pitch_m
    items = []
    for side in (1, -1):
        item = make_item() if side == 1 else rotated(make_item(), np.pi, [1, 0, 0])
        items += [translated(item, (float(x), float(y), side * lz / 2)) for x in xs for y in ys]
    return union([plate, *items])


def create_pyramid_cluster(plate_extents_m, pitch_m, pyramid_height_m):
    """A plate covered on both faces by square pyramids whose bases touch."""
    trimesh = trimesh_module()
    half_diag = pitch_m / np.sqrt(2)

    def pyramid():
        cone = trimesh.creation.cone(radius=half_diag, height=pyramid_height_m, sections=4)
        cone = rotated(cone, np.pi / 4, [0, 0, 1])
        return translated(cone, (0, 0, -0.0005))

    return _array_on_plate(plate_extents_m, pitch_m, pyramid)


def create_cone_plate(plate_extents_m, pitch_m, cone_radius_m, cone_height_m, sections):
    """A plate covered on both faces by a grid of cones."""
    trimesh = trimesh_module()

    def cone():
        mesh = trimesh.creation.cone(radius=cone_radius_m, height=cone_height_m, sections=sections)
        return translated(mesh, (0, 0, -0.0005))

    return _array_on_plate(plate_extents_m, pitch_m, cone)


def create_heat_sink(base_extents_m, num_fins, fin_thickness_m, fin_height_m):
    """A double-sided heat sink: a base plate with narrow parallel fins along y on both faces."""
    lx, ly, lz = base_extents_m
    section = rect((lx, lz))
    xs = np.linspace(-lx / 2 + fin_thickness_m / 2, lx / 2 - fin_thickness_m / 2, num_fins)
    offset = lz / 2 + fin_height_m / 2 - 0.0005
    for x in xs:
        for side in (1, -1):
            section = section + rect(
                (fin_thickness_m, fin_height_m + 0.001), (float(x), side * offset)
            )
    return extrude(section, ly, plane="xz")


def create_perforated_block(extents_m, hole_radius_m, pitch_m, axes, sections):
    """A block drilled through by a grid of holes (smaller than the cup) along each of ``axes``."""
    extents = np.asarray(extents_m, dtype=np.float64)
    block = box(extents)
    cutters = []
    for axis in axes:
        k = "xyz".index(axis)
        u, w = [i for i in range(3) if i != k]
        nu, nw = int(extents[u] // pitch_m), int(extents[w] // pitch_m)
        for a in (np.arange(nu) - (nu - 1) / 2) * pitch_m:
            for b in (np.arange(nw) - (nw - 1) / 2) * pitch_m:
                centre = np.zeros(3)
                centre[u], centre[w] = a, b
                cutters.append(cylinder(hole_radius_m, extents[k] + 0.01, sections, centre, axis))
    return difference(block, cutters)


def create_rod(radius_m, length_m, sections):
    """A thin rod along x (narrower than the cup)."""
    return cylinder(radius_m, length_m, sections, axis="x")


GENERATORS = (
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
"""This class's generator functions (the manifest's ``generator`` names)."""


def add_recipes(add, jitter, rng: np.random.Generator) -> None:
    """Append the bundled Adversarial objects, in order, and the ``impossible`` ones: objects of
    the same families on which the judge accepts no grasp in 80 % of repeats under execution
    noise (``evaluation.attainable``; the paper's Fig. 9 failure modes).

    ``add(name, cls, generator, density=None, mass=None, **params)`` records one recipe,
    ``jitter(dims)`` scales lengths by a random factor drawn from ``rng``; the draws must stay
    in this order for seed 0 to reproduce the bundled files.
    """
    a = "adversarial"
    x = IMPOSSIBLE  # no grasp the judge accepts in 80 % of noisy repeats (evaluation.attainable)
    add(
        "ridged_block",
        x,
        "create_ridged_block",
        PRINTED,
        extents_m=[0.08, 0.06, 0.025],
        ridge_pitch_m=0.006,
        ridge_height_m=0.004,
    )
    add(
        "corrugated_block",
        x,
        "create_corrugated_block",
        PRINTED,
        extents_m=[0.09, 0.06, 0.016],
        pitch_m=0.01,
        amplitude_m=0.003,
        samples_per_pitch=10,
    )
    add(
        "knurled_cylinder",
        x,  # impossible under the compliant judge (issue 15)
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
        x,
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
        a,  # attainable under the compliant judge (issue 15)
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
        x,
        "create_wavy_block",
        PRINTED,
        extents_m=[0.08, 0.08, 0.025],
        wavelength_m=0.016,
        amplitude_m=0.004,
        grid=[33, 33],
    )
    add(
        "pyramid_cluster",
        x,
        "create_pyramid_cluster",
        PRINTED,
        plate_extents_m=[0.084, 0.084, 0.006],
        pitch_m=0.012,
        pyramid_height_m=0.008,
    )
    add(
        "cone_plate",
        x,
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
        x,  # impossible under the compliant judge (issue 15)
        "create_heat_sink",
        ALUMINIUM,
        base_extents_m=[0.06, 0.06, 0.005],
        num_fins=11,
        fin_thickness_m=0.0015,
        fin_height_m=0.015,
    )
    add(
        "perforated_block",
        x,  # impossible under the compliant judge (issue 15)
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
        x,
        "create_perforated_block",
        PRINTED,
        extents_m=[0.05, 0.05, 0.05],
        hole_radius_m=0.004,
        pitch_m=0.014,
        axes="xyz",
        sections=8,
    )
    add("thin_rod", x, "create_rod", STEEL, radius_m=0.003, length_m=0.15, sections=16)
    # Added with the impossible set (issue 10): members of the same families with few, but
    # some, grasps the judge accepts under execution noise (``evaluation.attainable``).
    add(
        "corrugated_wide",
        a,
        "create_corrugated_block",
        PRINTED,
        extents_m=[0.09, 0.06, 0.016],
        pitch_m=0.045,
        amplitude_m=0.002,
        samples_per_pitch=24,
    )
    add(
        "wavy_gentle",
        a,
        "create_wavy_block",
        PRINTED,
        extents_m=[0.1, 0.1, 0.025],
        wavelength_m=0.05,
        amplitude_m=0.003,
        grid=[37, 37],
    )
    add(
        "cone_plate_sparse",
        a,
        "create_cone_plate",
        PRINTED,
        plate_extents_m=[0.077, 0.077, 0.006],
        pitch_m=0.028,
        cone_radius_m=0.0055,
        cone_height_m=0.009,
        sections=12,
    )
    add(
        "dimpled_sphere_sparse",
        a,
        "create_dimpled_sphere",
        PRINTED,
        radius_m=0.03,
        num_dimples=12,
        dimple_radius_m=0.006,
        dimple_depth_m=0.002,
        subdivisions=3,
    )
    add("ellipsoid_long", a, "create_ellipsoid", PRINTED, radii_m=[0.045, 0.018, 0.018],
        subdivisions=3)  # fmt: skip
    add("ellipsoid_egg", a, "create_ellipsoid", PRINTED, radii_m=[0.03, 0.025, 0.022],
        subdivisions=3)  # fmt: skip
    add("ellipsoid_flat", a, "create_ellipsoid", PRINTED, radii_m=[0.04, 0.03, 0.014],
        subdivisions=3)  # fmt: skip
    add(
        "dimpled_sphere_large",
        a,
        "create_dimpled_sphere",
        PRINTED,
        radius_m=0.036,
        num_dimples=20,
        dimple_radius_m=0.007,
        dimple_depth_m=0.002,
        subdivisions=3,
    )
    add(
        "perforated_sparse",
        a,
        "create_perforated_block",
        PRINTED,
        extents_m=[0.1, 0.1, 0.02],
        hole_radius_m=0.003,
        pitch_m=0.025,
        axes="z",
        sections=12,
    )
    add(
        "bumpy_sparse",
        a,
        "create_bumpy_block",
        PRINTED,
        extents_m=[0.08, 0.08, 0.03],
        num_bumps=40,
        bump_height_m=0.005,
        bump_width_m=0.0035,
        grid=[36, 36],
        seed=int(rng.integers(2**31)),
    )
