"""Simulated evaluation: a pybullet world, a simulated suction tool, and the judge.

The judge is deliberately independent of the planners' contact model (``suctionkit.contact``):
see ``docs/judge.md``.
"""

from evaluation.sim.collision import VhacdParams, compute_cache_dir, load_convex_decomposition
from evaluation.sim.judge import (
    PHASES,
    JudgeConfig,
    TrialOutcome,
    TrialReason,
    TrialTrace,
    compute_cup_loads,
    compute_trapezoid_profile,
    run_trial,
    simulate_trial,
)
from evaluation.sim.tool import SealCheck, SuctionToolConfig, compute_lip_seal, create_cup_pattern
from evaluation.sim.world import (
    SimWorld,
    WorldConfig,
    compute_mass_properties,
    settle_object,
)

__all__ = [
    "PHASES",
    "JudgeConfig",
    "SealCheck",
    "SimWorld",
    "SuctionToolConfig",
    "TrialOutcome",
    "TrialReason",
    "TrialTrace",
    "VhacdParams",
    "WorldConfig",
    "compute_cache_dir",
    "compute_cup_loads",
    "compute_mass_properties",
    "compute_lip_seal",
    "compute_trapezoid_profile",
    "create_cup_pattern",
    "load_convex_decomposition",
    "run_trial",
    "settle_object",
    "simulate_trial",
]
