"""The compliant suction contact model (paper Sec. IV, Appendices II, III and V).

- :func:`compute_seal`: the quasi-static spring seal model,
- :func:`compute_wrench_resistance`: the suction ring (or soft finger) wrench resistance,
- :func:`compute_robustness`: robust wrench resistance under perturbations,
- :func:`sample_surface_grasps`: head-on candidates uniform on the surface.
"""

from suctionkit.contact.robust import (
    Perturbations,
    RobustResult,
    compute_robust_wrench_resistance,
    compute_robustness,
)
from suctionkit.contact.sampling import sample_surface_grasps
from suctionkit.contact.seal import SealReason, SealResult, compute_cup_rays, compute_seal
from suctionkit.contact.wrench import (
    WrenchResult,
    compute_grasp_maps,
    compute_gravity_wrench,
    compute_wrench_resistance,
)

__all__ = [
    "Perturbations",
    "RobustResult",
    "SealReason",
    "SealResult",
    "WrenchResult",
    "compute_cup_rays",
    "compute_grasp_maps",
    "compute_gravity_wrench",
    "compute_robust_wrench_resistance",
    "compute_robustness",
    "compute_seal",
    "compute_wrench_resistance",
    "sample_surface_grasps",
]
