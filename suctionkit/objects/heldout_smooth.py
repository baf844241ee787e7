"""A third held-out family set: light, smooth, convex Adversarial pebbles, for validation only.

Round 15's curved family (:mod:`suctionkit.objects.heldout_curved`) was built because no
held-out family showed the test set's Adversarial pattern. On the test set, planarity-centroid
ranks its Adversarial grasps well (AP 92) and the GQ-CNN does not (75). Most of those test
objects are smooth and convex. The curved family did not show the pattern either: its objects
are lobed, and planarity-centroid fails there by hitting the other lobes, whatever the mass
(round 16, ``docs/results/validation_round16_curved_light.md``). The family here removes the
lobes. Each object is one smooth convex body with no flat face, whose curvature varies over the
surface, so a cup seals where the body is flat enough and nowhere else. Round 16's note asked
for such a family. Its objects are as light as the test set's Adversarial ones.

Each pebble is the sublevel set of a log-sum-exp of random planes: a random convex polytope
rounded everywhere by a softness ``k``. None is an ellipsoid or a sphere, and none is a test
family or a training family. A pebble can still match a test ellipsoid by the copy test (1 of
99 in round 17's measurement), and ``objects generate`` drops such a draw
(:mod:`suctionkit.objects.twins`; ``tests/test_training_objects.py`` checks seeds 1 and 2).
Both planners succeed on about 98 % of pebbles (``docs/results/validation_round17_smooth.md``),
so the family does not show the test set's Adversarial pattern. It is drawn only by
``suctionkit objects generate --families held-out-smooth``. No dataset preset draws it, and
``suctionkit dataset generate`` refuses a folder of it.

Adversarial
    ``smooth_pebble``: 7-11 random planes, a random anisotropic scale (half-extents of 12-29 mm)
    and a softness of 0.25-0.55 of that scale.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from suctionkit.errors import MeshError
from suctionkit.objects.heldout_curved import decimated_level_set
from suctionkit.objects.recipes import PRINTED, mm

HELD_OUT_SMOOTH_FAMILIES_VERSION = "1.0"
"""Version of these families, recorded in their manifests; bumped whenever they change the
written meshes."""


def pebble_field(points, normals, offsets, half_extents_m, softness) -> np.ndarray:
    """(N,) field of the pebble, positive inside: ``-k log sum_i exp((n_i . q - d_i) / k)``
    with ``q = p / half_extents_m``. This is the log-sum-exp smoothing of the polytope
    ``n_i . q <= d_i``, convex in ``p`` (log-sum-exp of affine functions is convex), at most
    ``k log(len(normals))`` inside the polytope's faces, in units of the half-extents."""
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))
    q = p / np.asarray(half_extents_m, dtype=np.float64)
    z = (q @ np.asarray(normals, dtype=np.float64).T - np.asarray(offsets)) / float(softness)
    top = z.max(axis=1)
    return -float(softness) * (top + np.log(np.exp(z - top[:, None]).sum(axis=1)))


def create_smooth_pebble(normals, offsets, half_extents_m, softness, edge_m=0.002,
                         max_faces=4000):  # fmt: skip
    """The pebble of :func:`pebble_field`: its zero level set on a grid of ``edge_m``, closed
    and manifold, decimated to at most ``max_faces`` (:func:`decimated_level_set`)."""
    n = np.asarray(normals, dtype=np.float64)
    d = np.asarray(offsets, dtype=np.float64)
    h = np.asarray(half_extents_m, dtype=np.float64)
    k = float(softness)
    # The body lies inside the polytope, and every direction has a normal at least
    # BOUND_MARGIN along it (the draw checks it), so the polytope, in units of the
    # half-extents, lies within max(d) / BOUND_MARGIN of the origin. A coarse vectorised pass
    # over that box finds the body's own box, so the level set samples little empty space.
    loose = float(d.max()) / BOUND_MARGIN * h
    axes = [np.linspace(-b, b, 49) for b in loose]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = grid[pebble_field(grid, n, d, h, k) > 0]
    cell = 2 * loose / 48
    lo, hi = inside.min(axis=0) - cell - 2 * edge_m, inside.max(axis=0) + cell + 2 * edge_m

    def sdf(x, y, z):
        t = (n @ (x / h[0], y / h[1], z / h[2]) - d) / k
        top = t.max()
        return float(-k * (top + np.log(np.exp(t - top).sum())))

    return decimated_level_set(sdf, lo, hi, edge_m, max_faces)


GENERATORS = (create_smooth_pebble,)
"""The generator functions of these families (the manifest's ``generator`` names)."""


BOUND_MARGIN = 0.3
"""Every unit direction has a drawn plane normal at least this far along it: the planes bound
the pebble on all sides, within (largest offset) / BOUND_MARGIN half-extents of the origin."""


DRAW_ATTEMPTS = 200
"""Random plane sets tried per pebble before the draw gives up."""


def _bounded(normals, margin=BOUND_MARGIN) -> bool:
    """Whether the planes bound a polytope within 1 / margin of the origin in every direction
    (every unit direction has some normal at least ``margin`` along it), tested on a dense
    Fibonacci sphere of directions."""
    m = 400
    i = np.arange(m) + 0.5
    polar = np.arccos(1 - 2 * i / m)
    azimuth = np.pi * (1 + 5**0.5) * i
    u = np.stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth),
                  np.cos(polar)], axis=1)  # fmt: skip
    return bool((u @ np.asarray(normals).T).max(axis=1).min() >= margin)


def draw_smooth_pebble(rng):
    count = int(rng.integers(7, 12))
    for _ in range(DRAW_ATTEMPTS):  # 17-60 % of draws of 7-11 normals are bounded
        normals = rng.normal(size=(count, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        if _bounded(normals):
            break
    else:
        raise MeshError(f"smooth_pebble: no bounded set of {count} planes in {DRAW_ATTEMPTS} draws")
    softness = float(rng.uniform(0.25, 0.55))
    # The smoothing pulls the surface in by up to k log(count) at the polytope's corners and
    # less on its faces; half of that is added back, so the pebble spans about its half-extents.
    offsets = rng.uniform(0.8, 1.0, count) + 0.5 * softness * np.log(count)
    params = dict(
        normals=normals.round(6).tolist(),
        offsets=offsets.round(6).tolist(),
        half_extents_m=mm(np.sort(rng.uniform(0.012, 0.029, 3))[::-1]),
        softness=round(softness, 6),
    )
    return params, PRINTED * float(rng.uniform(0.85, 1.15))


FAMILIES: dict[str, tuple[tuple[str, str, Callable], ...]] = {
    "basic": (),
    "typical": (),
    "adversarial": (("smooth_pebble", "create_smooth_pebble", draw_smooth_pebble),),
}
"""Per class, these families as ``(family name, generator name, draw function)``, as
:data:`suctionkit.objects.heldout.FAMILIES`; for validation only, never for training."""
