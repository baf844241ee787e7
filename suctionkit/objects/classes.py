"""The paper's object classes and the names every object source shares (one definition each)."""

from __future__ import annotations

from pathlib import Path

OBJECT_CLASSES = ("basic", "typical", "adversarial")
"""The paper's classes (Sec. VII-A): Basic prismatic and cylindrical solids, Typical objects
with varied geometry and many near-planar patches, Adversarial objects with curved or narrow
surfaces and few sealable points."""
IMPOSSIBLE = "impossible"
"""Bundled objects on which the judge accepts no grasp under execution noise (the paper's Fig. 9
failure modes; ``evaluation.attainable``). A set of their own, reported on its own and left out
of the default evaluation and of ``"all"``."""
BUNDLED_CLASSES = (*OBJECT_CLASSES, IMPOSSIBLE)
"""Classes a bundled manifest may list."""
UNCLASSIFIED = "unclassified"
"""Class of an object in a folder that is not under ``basic/``, ``typical/`` or ``adversarial/``."""
PYBULLET_CLASS = "pybullet"
"""Class of the objects read from ``pybullet_data``."""
MANIFEST_NAME = "manifest.json"
"""File beside the meshes of an object set that lists classes, masses or densities, names."""
BUNDLED_ROOT = Path(__file__).resolve().parents[2] / "fixtures" / "objects"
"""The bundled object sets (the **test** set: nothing is tuned or trained on it)."""
