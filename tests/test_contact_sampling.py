"""Surface grasp sampling: uniform by area, head-on (inward normal), reproducible."""

from __future__ import annotations

import numpy as np
import pytest

from suctionkit.contact import sample_surface_grasps
from suctionkit.errors import GraspError


def test_points_on_the_box_surface_with_inward_normals(box):
    g = sample_surface_grasps(box, 2000, np.random.default_rng(0))
    assert len(g) == 2000 and g.frame == "object" and np.all(g.valid)
    half = np.array([0.05, 0.05, 0.025])
    # Every point lies on a face: one coordinate is at +-half, the others within the box.
    on_face = np.isclose(np.abs(g.points), half, atol=1e-12)
    assert np.all(on_face.sum(axis=1) >= 1)
    assert np.all(np.abs(g.points) <= half + 1e-12)
    # The approach is minus the outward face normal: it points from the face into the box.
    axis = np.argmax(on_face, axis=1)
    rows = np.arange(len(g))
    np.testing.assert_allclose(g.approaches[rows, axis], -np.sign(g.points[rows, axis]))
    np.testing.assert_allclose(np.linalg.norm(g.approaches, axis=1), 1.0)


def test_area_uniform(box):
    # Top + bottom faces: 2 * 0.01 m^2 of 0.04 m^2 total, so half the samples (binomial sd
    # sqrt(0.25 / 20000) = 0.0035; 4 sd tolerance).
    g = sample_surface_grasps(box, 20000, np.random.default_rng(1))
    top_bottom = np.isclose(np.abs(g.points[:, 2]), 0.025, atol=1e-12)
    assert top_bottom.mean() == pytest.approx(0.5, abs=0.014)
    # Uniform within a face: the mean of x on the top face is ~0, its variance 0.1^2 / 12.
    x = g.points[top_bottom, 0]
    assert x.var() == pytest.approx(0.1**2 / 12, rel=0.05)


def test_reproducible_and_empty(box):
    a = sample_surface_grasps(box, 10, np.random.default_rng(5))
    b = sample_surface_grasps(box, 10, np.random.default_rng(5))
    np.testing.assert_array_equal(a.points, b.points)
    assert len(sample_surface_grasps(box, 0, np.random.default_rng(0))) == 0
    with pytest.raises(GraspError, match="n=-1"):
        sample_surface_grasps(box, -1, np.random.default_rng(0))
