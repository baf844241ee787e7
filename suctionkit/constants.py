"""One source of truth for physical constants and numerical tolerances."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Numerical tolerances shared by the library."""

    unit_norm: float = 1e-6
    """Largest accepted deviation of an approach vector's norm from 1 before it is renormalised."""
    zero_norm: float = 1e-9
    """Vectors shorter than this are degenerate."""
    surface_distance_m: float = 2e-3
    """A grasp point farther than this from the surface (along its approach) is invalid."""
    merge_vertices_m: float = 1e-8
    """Vertices closer than this are merged when a mesh is loaded."""
    wrench_residual: float = 1e-3
    """Resisted iff the QP residual min ||G alpha + w||^2 <= this (authors' code)."""
    cone_clearance_m: float = 1e-3
    """A mesh point counts as inside the suction cup's cone only if it lies more than this on
    the gripper side of the cone surface interpolated from the rim (the compliant lip wraps the
    sub-millimetre sagitta of a convex surface between two rim vertices; larger intrusions are
    collisions)."""


TOL = Tolerances()

GRAVITY_M_S2 = 9.81
"""Standard gravity used for target wrenches and the simulator."""

DEFAULT_DENSITY_KG_M3 = 1000.0
"""Density assumed for meshes loaded without a mass or density (water; 3D prints are ~1100)."""

TARGET_MASS_KG = 1.0
"""The authors' target mass (their code: gravity on 1 kg for every object); the default of the
low-level wrench functions, which take a number."""

DEFAULT_TARGET_MASS = "object"
"""The target mass of the calibrated contact model, the planners and the datasets: each object's
own mass (``suctionkit.cup.CALIBRATION_RUN``; with the calibrated V = 6 N the weight of the
object itself decides how far from its centre of mass the cup may hold it)."""
