"""Household families: an everyday kind of object the training families lacked.

Published household object sets (YCB's bowl, mug, pitcher, cups; lidless boxes and tubs) are
full of **open containers**, whose depth image shows a cavity inside a thin rim. No family of
:mod:`suctionkit.objects.novel` makes one: every training object is a solid. This family adds
them. ``suctionkit objects generate --families household`` draws it; the
``dexnet3-image-household`` preset adds it to the ``dexnet3-image`` objects. It sits in a
family set of its own, with its own random stream, so the draws of the training families
(version 2.0, on which the shipped networks were trained) stay as they were.

It is not a test family, nor a copy of one (``tests/test_training_objects.py`` checks its
objects against every test mesh): the test set's mugs, glasses and trays are fixed profiles
(with a handle, or flat-walled), these random profiles shelled to a random wall.

A second family, smooth rounded solids (fruit, pebbles: a sphere deformed by low-frequency
waves and stretched), was written and dropped before any use: 1 of 20 draws fell within the
copy tolerance of the test set's ``ellipsoid_egg`` (moments 1.3 %, D2 0.029), so it was an
ellipsoid family in all but name.

Typical
    ``open_container`` a random smooth revolved profile or a random star-shaped polygon,
    shelled to a wall of 2-5 mm with a closed bottom and an open top (bowls, cups, jars,
    lidless boxes).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from suctionkit.objects.novel import _star_polygon, _typical_density
from suctionkit.objects.primitives import difference, extrude, polygon, revolve
from suctionkit.objects.recipes import mm

HOUSEHOLD_FAMILIES_VERSION = "1.0"
"""Version of the household families, recorded in their manifests."""

# ------------------------------------------------------------------------------ generators


def _lathe_radii(knot_radii_m, samples):
    """Cosine-eased radii through ``knot_radii_m`` at ``samples`` equally spaced heights
    (0 to 1), as :func:`suctionkit.objects.novel.create_lathe` draws its profile."""
    knots = np.asarray(knot_radii_m, dtype=np.float64)
    s = np.linspace(0.0, len(knots) - 1, int(samples))
    i = np.minimum(np.floor(s).astype(int), len(knots) - 2)
    ease = 0.5 - 0.5 * np.cos(np.pi * (s - i))
    return knots[i] + (knots[i + 1] - knots[i]) * ease, s / (len(knots) - 1)


def create_open_container(
    shape, knot_radii_m, points_xy_m, height_m, wall_m, bottom_m, sections, samples
):
    """An open-topped container of ``height_m``: a revolved profile through ``knot_radii_m``
    (``shape="revolved"``) or the polygon ``points_xy_m`` extruded (``shape="prism"``), with
    the inside, offset inwards by ``wall_m``, removed above a bottom of ``bottom_m``."""
    h, t = float(height_m), float(wall_m)
    if shape == "revolved":
        r, z = _lathe_radii(knot_radii_m, samples)
        z = z * h
        outer = revolve(
            np.concatenate([[(0.0, 0.0)], np.column_stack([r, z]), [(0.0, h)]]), int(sections)
        )
        inner_r = np.maximum(r - t, 0.2 * r)
        keep = z >= bottom_m
        zi = np.concatenate([[bottom_m], z[keep], [h + 0.01]])
        ri = np.concatenate([[np.interp(bottom_m, z, inner_r)], inner_r[keep], [inner_r[-1]]])
        cavity = revolve(
            np.concatenate([[(0.0, bottom_m)], np.column_stack([ri, zi]), [(0.0, h + 0.01)]]),
            int(sections),
        )
    elif shape == "prism":
        section = polygon(points_xy_m)
        outer = extrude(section, h)
        cavity = extrude(section.offset(-t, join_type=_round_join()), h + 0.01)
        cavity.apply_translation((0.0, 0.0, float(bottom_m)))
    else:
        from suctionkit.errors import MeshError

        raise MeshError(f"shape={shape!r} is not one of 'revolved', 'prism'")
    return difference(outer, [cavity])


def _round_join():
    import manifold3d

    return manifold3d.JoinType.Round


GENERATORS = (create_open_container,)
"""The household families' generator functions (the manifest's ``generator`` names)."""

# ------------------------------------------------------------------------------ draws


def draw_open_container(rng):
    shape = str(rng.choice(["revolved", "prism"]))
    height = rng.uniform(0.03, 0.13)
    wall = rng.uniform(0.002, 0.005)
    knots, points = [], []
    if shape == "revolved":
        k = int(rng.integers(2, 5))
        base = rng.uniform(0.025, 0.055)
        knots = mm(base * rng.uniform(0.6, 1.0, k))
    else:
        n = int(rng.integers(4, 10))
        points = _star_polygon(rng, n, rng.uniform(0.03, 0.07), 0.7, rng.uniform(0.6, 1.0))
    params = dict(
        shape=shape, knot_radii_m=knots, points_xy_m=points, height_m=mm(height),
        wall_m=mm(wall), bottom_m=mm(rng.uniform(0.003, 0.01)), sections=40, samples=16,
    )  # fmt: skip
    density = _typical_density(rng) if rng.random() < 0.7 else 2300.0  # ceramic, glass
    return params, density


FAMILIES: dict[str, tuple[tuple[str, str, Callable], ...]] = {
    "basic": (),
    "typical": (("open_container", "create_open_container", draw_open_container),),
    "adversarial": (),
}
"""Per class, the household families, as :data:`suctionkit.objects.novel.FAMILIES` (Typical
only)."""
