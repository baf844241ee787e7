"""The smooth held-out family: log-sum-exp pebbles, convex, closed and on their surface."""

from __future__ import annotations

import numpy as np
import pytest

from suctionkit.errors import MeshError
from suctionkit.objects import heldout_smooth
from suctionkit.objects.heldout_smooth import (
    create_smooth_pebble,
    draw_smooth_pebble,
    pebble_field,
)


def test_field_is_the_plane_distance_softened_by_k_log_of_the_planes_that_tie():
    """One plane: the field is its signed distance, in half-extent units. Two opposite planes
    at the origin, where both terms are equal: the distance less k log 2."""
    h, k = (0.02, 0.03, 0.04), 0.3
    one = pebble_field([(0.01, 0.0, 0.0), (0.0, 0.0, 0.0)], [(1.0, 0, 0)], [1.0], h, k)
    np.testing.assert_allclose(one, [0.5, 1.0], atol=1e-12)
    two = pebble_field([(0.0, 0.0, 0.0)], [(1.0, 0, 0), (-1.0, 0, 0)], [1.0, 1.0], h, k)
    np.testing.assert_allclose(two, [1.0 - k * np.log(2)], atol=1e-12)


@pytest.mark.parametrize("seed", [3, 4])
def test_pebble_is_closed_convex_on_its_surface_and_light(seed):
    params, density = draw_smooth_pebble(np.random.default_rng(seed))
    mesh = create_smooth_pebble(**params)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert len(mesh.faces) <= 4000 and 900 < density < 1300
    field = pebble_field(mesh.vertices, params["normals"], params["offsets"],
                         params["half_extents_m"], params["softness"])  # fmt: skip
    assert np.abs(field).max() * min(params["half_extents_m"]) < 2e-4  # within 0.2 mm
    # Convex: the mesh fills its hull (a concave dent would leave hull volume unfilled).
    assert mesh.volume / mesh.convex_hull.volume > 0.995
    # Not a sphere: its extents differ by more than a sphere's mesh would.
    assert mesh.extents.max() / mesh.extents.min() > 1.05
    assert 0.01 < mesh.volume * density < 0.4


def test_draw_gives_up_with_a_mesh_error_on_planes_that_bound_nothing(monkeypatch):
    """Normals that never bound a pebble (all in one half-space) end in a MeshError naming the
    family, not an endless loop."""

    class OneSided:
        def __init__(self):
            self.rng = np.random.default_rng(0)

        def integers(self, lo, hi):
            return 8

        def normal(self, size):
            return np.abs(self.rng.normal(size=size))  # every normal in the +x+y+z octant

        def uniform(self, *args):
            return self.rng.uniform(*args)

    monkeypatch.setattr(heldout_smooth, "DRAW_ATTEMPTS", 5)
    with pytest.raises(MeshError, match="smooth_pebble"):
        draw_smooth_pebble(OneSided())
