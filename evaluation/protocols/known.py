"""The paper's two known-model protocols (Sec. VII-C, Appendix I-B and I-D).

Both present an object in a KNOWN stable pose (one of its ``num_stable_poses`` most probable
ones, at a random planar position and rotation on the table) and use grasps precomputed on the
mesh: ``num_mesh_grasps`` samples of ``suctionkit.contact.sample_surface_grasps`` drawn once per
object (the same set for every pose and both protocols). A grasp is *reachable* in a pose when
its world approach is within ``reachable_angle_deg`` of straight down and its contact point lies
above the table.

``known-best`` (Table II, Fig. 6)
    Each model planner scores every reachable grasp (``Planner.score`` with the model, its pose and
    a rendered image); the best one is executed in the judge ``trials`` times per pose, each time
    with the object in that stable pose at a new random planar position and rotation (the grasp
    moves with it). Its predicted quality is the top score; ``planning_time_s`` is the time to
    score the set. ``T_world_camera`` of these records is the camera of the ranking image.
``known-random`` (Table IV, Fig. 8)
    ``trials`` grasps per pose are drawn uniformly from the reachable set (without replacement
    while the set is large enough); each is executed ONCE and every planner's score of that grasp
    is its prediction, so all metrics are judged on the same outcomes. ``planning_time_s`` is the
    scoring time per grasp.

Trial ``j`` of stable pose ``k`` has the trial index ``k * trials + j``. An object with fewer than
``num_stable_poses`` stable poses repeats them (pose ``k`` is ``stable_poses[k % K]``); a pose with
no reachable grasp records ``no_grasp`` trials.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from evaluation.config import EvaluationConfig
from evaluation.records import emit_setup_failure, format_error, judge_grasp
from evaluation.scenes import (
    STREAM_ALIGN,
    STREAM_CAMERA,
    STREAM_MESH_GRASPS,
    STREAM_NOISE,
    STREAM_PICK,
    STREAM_POSE,
    TrialScene,
    TrialUnit,
    derive_rng,
    make_units,
    sample_alignment_error,
)
from suctionkit.constants import TOL
from suctionkit.geometry import make_transform
from suctionkit.grasp import SuctionGrasps

log = logging.getLogger(__name__)

PLANAR_RANGE_M = 0.1
"""Planar position of the object on the table: U([-0.1, 0.1]^2) (paper Appendix V)."""


def sample_stable_pose(obj, index: int, rng: np.random.Generator) -> np.ndarray:
    """``T_world_object`` (4, 4) resting ``obj`` in stable pose ``index % K``, turned about the
    vertical by ``U[0, 2 pi)`` with its centre of mass over a point of ``U([-0.1, 0.1]^2)``."""
    poses = np.asarray(obj.stable_poses, dtype=np.float64)
    T_stable = poses[int(index) % len(poses)]
    x, y = rng.uniform(-PLANAR_RANGE_M, PLANAR_RANGE_M, 2)
    theta = rng.uniform(0.0, 2.0 * np.pi)
    c, s = np.cos(theta), np.sin(theta)
    T = make_transform(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])) @ T_stable
    com = np.asarray(getattr(obj, "center_of_mass", np.zeros(3)), dtype=np.float64)
    T[:2, 3] += np.array([x, y]) - (T[:3, :3] @ com + T[:3, 3])[:2]
    return T


def compute_reachable(grasps_world: SuctionGrasps, max_angle_deg: float) -> np.ndarray:
    """(N,) bool: valid grasps approaching within ``max_angle_deg`` of straight down (-z) whose
    contact point is above the table (z > ``TOL.surface_distance_m``)."""
    down = -grasps_world.approaches[:, 2]
    return (
        grasps_world.valid
        & (down >= np.cos(np.deg2rad(max_angle_deg)) - 1e-12)
        & (grasps_world.points[:, 2] > TOL.surface_distance_m)
    )


def plan_units(
    protocol: str, config: EvaluationConfig, objects: dict, done: set
) -> list[TrialUnit]:
    """One unit per (object, stable pose) with a missing model planner: the pose's ``trials``
    consecutive trial indices."""
    return make_units(
        protocol, config.model_planners, config.num_stable_poses, config.trials, objects, done
    )


def _mesh_grasps(backend, obj, config: EvaluationConfig, unit: TrialUnit) -> SuctionGrasps:
    """The object's precomputed grasps (object frame): the same draw for every pose and both
    known-model protocols, since its stream depends on the object only."""
    rng = derive_rng(config.seed, unit.object_name, 0, STREAM_MESH_GRASPS)
    return backend.sample_mesh_grasps(obj, config.num_mesh_grasps, rng)


def run_unit(backend, config: EvaluationConfig, unit: TrialUnit, emit) -> None:
    """Run the missing trials of one (object, stable pose) of a known-model protocol.

    The planners are given the pose of a hand alignment (the true pose plus
    ``sample_alignment_error``); the reachable set, the ranking and the executed grasps follow
    that given pose, while the judge acts on the true one.
    """
    seed, name, pose = config.seed, unit.object_name, unit.index
    noise = config.execution_noise
    scene = TrialScene(unit, seed)
    try:
        obj = backend.load_object(unit.object_set, name)
        grasps_object = _mesh_grasps(backend, obj, config, unit)
        T_world_object = sample_stable_pose(obj, pose, derive_rng(seed, name, pose, STREAM_POSE))
        T_given = sample_alignment_error(
            obj, T_world_object, noise, derive_rng(seed, name, pose, STREAM_POSE, STREAM_ALIGN)
        )
        scene = TrialScene(unit, seed, obj, T_world_object, None, T_given)
        depth, T_world_camera = backend.render(
            obj,
            T_world_object,
            derive_rng(seed, name, pose, STREAM_POSE, STREAM_CAMERA),
            derive_rng(seed, name, pose, STREAM_POSE, STREAM_NOISE),
        )
        scene = TrialScene(unit, seed, obj, T_world_object, T_world_camera, T_given)
        world = grasps_object.transformed(T_given, "world")
        reachable = np.flatnonzero(compute_reachable(world, config.reachable_angle_deg))
        candidates = world[reachable]
    except Exception as exc:
        emit_setup_failure(scene, exc, emit)
        return
    if len(candidates) == 0:
        log.warning("%s pose %d: no reachable grasp among %d", name, pose, len(grasps_object))

    picks = None
    if unit.protocol == "known-random" and len(candidates):
        rng = derive_rng(seed, name, pose, STREAM_PICK)
        picks = rng.choice(len(candidates), config.trials, replace=config.trials > len(candidates))
    outcomes: dict = {}  # identical (trial, grasp) executions are judged once
    for planner_name in dict.fromkeys(p for p, _ in unit.todo):
        trials = [t for p, t in unit.todo if p == planner_name]
        error, elapsed, model_known = None, None, False
        qualities = np.zeros(0)
        try:
            planner = backend.create_planner(
                planner_name, config.planner_params.get(planner_name, {})
            )
            model_known = bool(getattr(planner, "requires_model", False))
            obs = backend.observation(depth, obj, T_given, planner)
            scored = candidates if picks is None else candidates[picks]
            start = time.perf_counter()
            if picks is None and len(scored) and hasattr(planner, "rank"):
                order, qualities = planner.rank(obs, scored)  # known-best: plan()'s ordering
            else:
                qualities = planner.score(obs, scored) if len(scored) else np.zeros(0)
                order = np.argsort(-qualities, kind="stable")
            elapsed = time.perf_counter() - start
            if picks is not None and len(picks):
                elapsed /= len(picks)
        except Exception as exc:
            error = format_error(exc)
            log.warning("planner %s failed on %s pose %d: %s", planner_name, name, pose, error)
        for t in trials:
            grasp, quality, trial_scene = None, None, scene
            if error is None and len(candidates):
                if picks is None:  # known-best: the top-ranked grasp (ties as plan() breaks them)
                    best = int(order[0])
                    quality = qualities[best]
                    trial_scene = _replace_on_table(scene, t, noise)
                    grasp = grasps_object[reachable[best : best + 1]].transformed(
                        trial_scene.T_world_object_given, "world"
                    )
                else:
                    j = t - pose * config.trials
                    grasp, quality = candidates[int(picks[j])], qualities[j]
            record = judge_grasp(
                backend, trial_scene, planner_name, t, grasp, quality, elapsed, error, outcomes,
                model_known,
            )  # fmt: skip
            emit(record)


def _replace_on_table(scene: TrialScene, trial: int, noise) -> TrialScene:
    """Known-best trial ``trial``: the same stable pose at the trial's own planar position and
    rotation, aligned by hand again (a new alignment error); the chosen grasp is executed where
    the new given pose puts it.

    Model-based rankings do not change under a planar move (gravity stays along the object's
    same axis), but the judge's lift and sideways transport load the grasp differently and the
    alignment and execution errors are drawn anew, so the repeats of a pose are real repeats.
    """
    unit = scene.unit
    rng = derive_rng(scene.seed, unit.object_name, trial, STREAM_POSE, STREAM_PICK)
    T_new = sample_stable_pose(scene.obj, unit.index, rng)
    align_rng = derive_rng(scene.seed, unit.object_name, trial, STREAM_POSE, STREAM_ALIGN)
    T_given = sample_alignment_error(scene.obj, T_new, noise, align_rng)
    return TrialScene(unit, scene.seed, scene.obj, T_new, scene.T_world_camera, T_given)
