"""The novel-object protocol (paper Sec. VII-B, Table III, Fig. 7).

Settle the object in a random resting pose, render a noisy depth image from a random camera,
``planner.plan`` one grasp, execute it in the judge. A unit is one (object, trial): one scene,
every missing planner. Known-model planners are also given the mesh and a pose with a
hand-alignment error (``evaluation.scenes.sample_alignment_error``).
"""

from __future__ import annotations

import logging
import time

from evaluation.config import EvaluationConfig
from evaluation.records import emit_setup_failure, format_error, judge_grasp
from evaluation.scenes import (
    STREAM_ALIGN,
    STREAM_CAMERA,
    STREAM_NOISE,
    STREAM_PLAN,
    STREAM_SETTLE,
    TrialScene,
    TrialUnit,
    compute_stable_hash,
    derive_rng,
    make_units,
    sample_alignment_error,
)

log = logging.getLogger(__name__)


def plan_units(config: EvaluationConfig, objects: dict, done: set) -> list[TrialUnit]:
    """One unit per (object, trial) with a missing planner (see ``protocols.plan_units``)."""
    return make_units("novel", config.planners, config.trials, 1, objects, done)


def run_unit(backend, config: EvaluationConfig, unit: TrialUnit, emit) -> None:
    """Run the novel-object trials of one (object, trial): one scene, every missing planner."""
    seed, name, trial = config.seed, unit.object_name, unit.index
    scene = TrialScene(unit, seed)
    try:
        obj = backend.load_object(unit.object_set, name)
        T_world_object = backend.settle(obj, derive_rng(seed, name, trial, STREAM_SETTLE))
        scene = TrialScene(unit, seed, obj, T_world_object)
        depth, T_world_camera = backend.render(
            obj,
            T_world_object,
            derive_rng(seed, name, trial, STREAM_CAMERA),
            derive_rng(seed, name, trial, STREAM_NOISE),
        )
        T_given = sample_alignment_error(
            obj, T_world_object, config.execution_noise, derive_rng(seed, name, trial, STREAM_ALIGN)
        )
        scene = TrialScene(unit, seed, obj, T_world_object, T_world_camera, T_given)
    except Exception as exc:
        emit_setup_failure(scene, exc, emit)
        return
    for planner_name, t in unit.todo:
        grasp, quality, elapsed, error, model_known = None, None, None, None, False
        try:
            planner = backend.create_planner(
                planner_name, config.planner_params.get(planner_name, {})
            )
            model_known = bool(getattr(planner, "requires_model", False))
            obs = backend.observation(depth, obj, T_given if model_known else T_world_object,
                                      planner)  # fmt: skip
            plan_rng = derive_rng(seed, name, t, STREAM_PLAN, compute_stable_hash(planner_name))
            start = time.perf_counter()
            plan = planner.plan(obs, plan_rng)
            elapsed = time.perf_counter() - start
            grasp = plan.grasp
            if grasp.frame != "world":
                grasp = obs.to_frame(grasp, "world")
            quality = plan.quality
        except Exception as exc:
            error = format_error(exc)
            log.warning("planner %s failed on %s trial %d: %s", planner_name, name, t, error)
        record = judge_grasp(
            backend, scene, planner_name, t, grasp, quality, elapsed, error, None, model_known
        )
        emit(record)
