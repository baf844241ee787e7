"""Candidate grasps sampled on object meshes (paper Appendix V: uniform surface points with the
inward surface normal as the approach)."""

from __future__ import annotations

import logging

import numpy as np

from suctionkit.errors import GraspError
from suctionkit.grasp import SuctionGrasps

log = logging.getLogger(__name__)


def sample_surface_grasps(obj, n: int, rng: np.random.Generator) -> SuctionGrasps:
    """Area-uniform points on the mesh surface, approached head-on along the inward normal.

    Parameters
    ----------
    obj : ObjectModel
    n : int
        Number of grasps (>= 0).
    rng : numpy.random.Generator

    Returns
    -------
    SuctionGrasps
        ``n`` grasps in the ``"object"`` frame; ``approaches`` are the inward face normals.

    Examples
    --------
    >>> import numpy as np
    >>> from suctionkit.mesh import create_box
    >>> g = sample_surface_grasps(create_box(), 5, np.random.default_rng(0))
    >>> len(g), g.frame
    (5, 'object')
    """
    if int(n) != n or n < 0:
        raise GraspError(f"number of grasps n={n!r} must be a non-negative integer")
    n = int(n)
    tri = obj.vertices[obj.faces]  # (F, 3, 3)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    face = rng.choice(len(tri), size=n, p=area2 / area2.sum())
    # Uniform barycentric coordinates: fold the unit square onto the triangle.
    u, w = rng.random(n), rng.random(n)
    fold = u + w > 1.0
    u, w = np.where(fold, 1.0 - u, u), np.where(fold, 1.0 - w, w)
    t = tri[face]
    points = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + w[:, None] * (t[:, 2] - t[:, 0])
    approaches = -cross[face] / area2[face, None]
    return SuctionGrasps(points=points, approaches=approaches, frame="object")
