"""The curved held-out family: a smooth union of spheres, meshed closed and on its surface."""

from __future__ import annotations

import numpy as np

from suctionkit.objects.heldout_curved import (
    blended_spheres_field,
    create_blended_spheres,
    draw_blended_spheres,
)


def test_field_is_the_union_away_from_the_neck_and_fuller_inside_it():
    """Far from the other sphere the field is one sphere's signed distance; at the midpoint
    between two overlapping spheres, where both fields are equal, the smooth
    maximum adds k/4 (the blend fills the neck)."""
    centers, radii, k = [(0.0, 0, 0), (0.03, 0, 0)], [0.02, 0.02], 0.008
    far = blended_spheres_field([(-0.02, 0, 0), (-0.01, 0, 0)], centers, radii, k)
    np.testing.assert_allclose(far, [0.0, 0.01], atol=1e-12)
    mid = blended_spheres_field([(0.015, 0.0, 0.0)], centers, radii, k)
    np.testing.assert_allclose(mid, 0.005 + k / 4, atol=1e-12)


def test_mesh_is_closed_on_the_surface_and_within_the_face_limit():
    rng = np.random.default_rng(3)
    params, density = draw_blended_spheres(rng)
    mesh = create_blended_spheres(**params)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert len(mesh.faces) <= 4000 and 900 < density < 1300
    field = blended_spheres_field(mesh.vertices, params["centers_m"], params["radii_m"],
                                  params["blend_m"])  # fmt: skip
    assert np.abs(field).max() < 2e-4  # vertices within 0.2 mm of the surface
    # A single sphere of the largest radius would hold less: the lobes are there.
    assert mesh.volume > 4 / 3 * np.pi * max(params["radii_m"]) ** 3
