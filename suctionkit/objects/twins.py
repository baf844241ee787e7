"""Is a mesh a scaled copy of a test mesh? Scale-invariant shape descriptors and the copy test
behind DESIGN.md's "Novel means novel".

Two closed meshes count as scaled copies when their normalised principal moments and surface
area agree within :data:`COPY_GEOMETRY_TOL` and their D2 shape distributions within
:data:`COPY_D2_TOL`. ``suctionkit objects generate --count`` drops every generated object
it flags (since round 17), ``tests/test_training_objects.py`` applies it to every family set,
and ``scripts/twin_check.py`` to any folder of objects.
"""

from __future__ import annotations

import json
from functools import lru_cache

import numpy as np

COPY_GEOMETRY_TOL = 0.02
"""Largest relative difference of the normalised principal moments and surface area for which
two meshes count as scaled copies (a scaled copy differs by 0; a reseeded one by ~0.01)."""
COPY_D2_TOL = 0.03
"""... together with at most this L1 difference of their D2 shape distributions (a scaled copy
differs by 0, a reseeded one by ~0.01; the nearest novel objects measured 0.03-0.10)."""


def shape_descriptor(mesh) -> tuple[np.ndarray, np.ndarray]:
    """Scale-invariant descriptors of a closed mesh.

    Returns
    -------
    geometry : (4,) float64
        Sorted principal moments of inertia of the uniform solid over ``V^(5/3)`` (V its
        volume) and the surface area over ``V^(2/3)``.
    d2 : (24,) float64
        Histogram of the pairwise distances of 800 surface samples over their mean (the D2
        shape distribution), on [0, 3], summing to about 1.
    """
    import trimesh
    from scipy.spatial.distance import pdist

    volume = mesh.volume
    moments = np.linalg.eigvalsh(mesh.moment_inertia / mesh.density)
    geometry = np.r_[np.sort(moments) / volume ** (5 / 3), mesh.area / volume ** (2 / 3)]
    points, _ = trimesh.sample.sample_surface(mesh, 800, seed=0)
    d = pdist(points)
    d2 = np.histogram(d / d.mean(), bins=24, range=(0.0, 3.0))[0] / len(d)
    return geometry, d2


def copy_margin(descriptor, reference) -> float:
    """How far ``descriptor`` is from being a scaled copy of ``reference``: the larger of the
    two descriptor differences over their tolerances. Below 1 is a copy."""
    (geometry, d2), (g, h) = descriptor, reference
    return max(
        float(np.max(np.abs(geometry - g) / g)) / COPY_GEOMETRY_TOL,
        float(np.abs(d2 - h).sum()) / COPY_D2_TOL,
    )


def copy_of(descriptor, references) -> list[str]:
    """Names of the references (``{name: descriptor}``) that ``descriptor`` is a scaled copy of."""
    return [name for name, ref in references.items() if copy_margin(descriptor, ref) < 1]


@lru_cache(maxsize=1)
def bundled_descriptors() -> dict:
    """``{name: descriptor}`` of the bundled test meshes (``fixtures/objects``), computed once
    per process (about 1.5 s)."""
    import trimesh

    from suctionkit.objects.classes import BUNDLED_ROOT

    entries = json.loads((BUNDLED_ROOT / "manifest.json").read_text())["objects"]
    return {
        e["name"]: shape_descriptor(trimesh.load(BUNDLED_ROOT / e["file"], process=False))
        for e in entries
    }
