"""Suction grasp planners: the :class:`Planner` interface, the registry, and the paper's
analytic baselines (point-cloud Planarity / Centroid / Planarity-Centroid and the known-model
PC3D / SS / WR / RWR metrics).

Examples
--------
>>> import planners
>>> sorted(planners.available())[:2]
['centroid', 'pc3d']
>>> planner = planners.create("planarity_centroid", num_candidates=100)
>>> plan = planner.plan(planners.Observation(depth), rng=0)   # doctest: +SKIP
"""

from __future__ import annotations

from planners.base import GraspPlan, Observation, Planner
from planners.registry import (
    ENTRY_POINT_GROUP,
    PlannerSpec,
    available,
    create,
    get_spec,
    register,
    unregister,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "GraspPlan",
    "Observation",
    "Planner",
    "PlannerSpec",
    "available",
    "create",
    "get_spec",
    "register",
    "unregister",
]
