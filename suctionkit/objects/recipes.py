"""What an object recipe is: a generator name, its exact parameters, and a density or mass,
plus the materials and the graspable limits every generated object is checked against."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ObjectRecipe:
    """One object to generate: its generator, exact parameters, and density or mass."""

    name: str
    object_class: str
    generator: str
    params: dict = field(compare=False)
    density_kg_m3: float | None = None
    mass_kg: float | None = None


@dataclass(frozen=True)
class Limits:
    """What the generator accepts before it writes a mesh (the paper's 15 mm cup, 0.9 kg)."""

    min_extent_m: float = 0.03
    """The largest side of an object's bounding box must be at least this."""
    max_extent_m: float = 0.25
    """... and at most this."""
    min_thickness_m: float = 0.004
    """The smallest side of the bounding box must be at least this (thin rods, plates)."""
    min_mass_kg: float = 0.02
    max_mass_kg: float = 0.6
    max_faces: int = 6000
    max_file_bytes: int = 300_000


LIMITS = Limits()

# Densities (kg/m^3) of the materials the objects stand in for.
WOOD = 600.0
PLASTIC = 1100.0
PRINTED = 1100.0  # 3D-printed plastic, as the paper's Adversarial objects
CARDBOARD_BOX = 300.0
ALUMINIUM = 2700.0
STEEL = 7800.0
CERAMIC = 2300.0
GLASS = 2500.0
WATER = 1000.0


def mm(value):
    """Round lengths (scalars or nested lists) to 0.1 mm so the manifest stays readable."""
    return np.round(np.asarray(value, dtype=np.float64), 4).tolist()
