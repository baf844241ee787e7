"""A second held-out family set: smooth, doubly curved Adversarial objects, for validation only.

The held-out families of :mod:`suctionkit.objects.heldout` are faceted or saddle-shaped. On them
planarity-centroid ranks its Adversarial grasps badly (AP 44 on one set of round 14), while on the
test set's Adversarial objects, most of which are smooth and convex (spheres, ellipsoids, dimpled
and bumpy solids), it ranks them well (AP 92) and the GQ-CNN does not (75). No held-out family
shows that pattern, so no validation rule can see it. The family here is smooth and curved
everywhere, with convex lobes of several radii joined by concave necks, and is neither a test
family nor a training family (``tests/test_training_objects.py`` checks it against the test
meshes). It is drawn only by ``suctionkit objects generate --families held-out-curved``; no dataset
preset draws it and ``suctionkit dataset generate`` refuses a folder of it.

Adversarial
    ``blended_spheres`` two to four spheres of different radii whose centres lie along a random
    walk, merged by a smooth union (a polynomial smooth maximum of their signed distances) into
    one lobed solid: every point is curved, convex on the lobes and saddle-shaped in the necks.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from suctionkit.objects.primitives import from_manifold, trimesh_module
from suctionkit.objects.recipes import PRINTED, mm

HELD_OUT_CURVED_FAMILIES_VERSION = "1.0"
"""Version of these families, recorded in their manifests; bumped whenever they change the
written meshes."""


def blended_spheres_field(points, centers_m, radii_m, blend_m) -> np.ndarray:
    """(N,) signed distance-like field of the smooth union, positive inside.

    Each sphere's field is ``r_i - |p - c_i|``; fields are merged pairwise by the polynomial
    smooth maximum ``max(a, b) + k h^2 / 4`` with ``h = max(k - |a - b|, 0) / k``, which equals
    the plain maximum (the boolean union) wherever the two differ by more than ``k``.
    """
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))
    c = np.asarray(centers_m, dtype=np.float64)
    r = np.asarray(radii_m, dtype=np.float64)
    fields = r[None, :] - np.linalg.norm(p[:, None, :] - c[None, :, :], axis=2)
    k = float(blend_m)
    out = fields[:, 0]
    for i in range(1, fields.shape[1]):
        b = fields[:, i]
        h = np.maximum(k - np.abs(out - b), 0.0) / k
        out = np.maximum(out, b) + k * h * h / 4.0
    return out


def create_blended_spheres(centers_m, radii_m, blend_m, edge_m=0.0025, max_faces=4000):
    """The smooth union of spheres (``centers_m`` (K, 3), ``radii_m`` (K,)) with blend radius
    ``blend_m``: the zero level set of :func:`blended_spheres_field` on a grid of ``edge_m``,
    closed and manifold, decimated to at most ``max_faces`` (:func:`decimated_level_set`)."""
    c = np.asarray(centers_m, dtype=np.float64)
    r = np.asarray(radii_m, dtype=np.float64)
    pad = float(blend_m) + 2 * float(edge_m)
    lo, hi = (c - r[:, None]).min(axis=0) - pad, (c + r[:, None]).max(axis=0) + pad

    def sdf(x, y, z):  # blended_spheres_field for one point, 2x faster without arrays
        d = r - np.sqrt(((c - (x, y, z)) ** 2).sum(axis=1))
        out = d[0]
        for b in d[1:]:
            h = max(blend_m - abs(out - b), 0.0) / blend_m
            out = max(out, b) + blend_m * h * h / 4.0
        return float(out)

    return decimated_level_set(sdf, lo, hi, edge_m, max_faces)


def decimated_level_set(sdf, lo, hi, edge_m, max_faces):
    """The zero level set of ``sdf(x, y, z)`` (positive inside) in the box ``lo``-``hi`` on a
    grid of ``edge_m`` (manifold3d's marching tetrahedra, closed and manifold by construction),
    decimated to at most ``max_faces`` by Open3D's quadric decimation (kept only if it stays
    watertight)."""
    import manifold3d
    import open3d as o3d

    out = from_manifold(manifold3d.Manifold.level_set(sdf, [*lo, *hi], float(edge_m)))
    tm = trimesh_module()
    if len(out.faces) > max_faces:
        o3d_mesh = o3d.geometry.TriangleMesh(
            o3d.utility.Vector3dVector(out.vertices), o3d.utility.Vector3iVector(out.faces)
        ).simplify_quadric_decimation(int(max_faces))
        reduced = tm.Trimesh(
            np.asarray(o3d_mesh.vertices), np.asarray(o3d_mesh.triangles), process=False
        )
        if reduced.is_watertight and reduced.is_winding_consistent and reduced.volume > 0:
            out = reduced
    return out


GENERATORS = (create_blended_spheres,)
"""The generator functions of these families (the manifest's ``generator`` names)."""


def draw_blended_spheres(rng):
    count = int(rng.integers(2, 5))
    radii = rng.uniform(0.012, 0.032, count)
    centers = [np.zeros(3)]
    for i in range(1, count):
        # Each new sphere's centre is a step from a random earlier one, long enough that it
        # shows as a lobe (60-95 % of the two radii), never a sphere swallowed by another.
        j = int(rng.integers(0, i))
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        centers.append(centers[j] + d * rng.uniform(0.6, 0.95) * (radii[i] + radii[j]))
    centers = np.asarray(centers)
    params = dict(
        centers_m=mm(centers - centers.mean(axis=0)),
        radii_m=mm(radii),
        blend_m=mm(rng.uniform(0.003, 0.012)),
    )
    return params, PRINTED * float(rng.uniform(0.85, 1.15))


FAMILIES: dict[str, tuple[tuple[str, str, Callable], ...]] = {
    "basic": (),
    "typical": (),
    "adversarial": (("blended_spheres", "create_blended_spheres", draw_blended_spheres),),
}
"""Per class, these families as ``(family name, generator name, draw function)``, as
:data:`suctionkit.objects.heldout.FAMILIES`; for validation only, never for training."""
