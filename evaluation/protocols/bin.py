"""The bin-picking protocol: clear heaps of settled objects, one pick after another.

Bin ``b`` holds ``objects_per_bin`` objects drawn from all the run's object sets together
(:func:`choose_bin_objects`), dropped into the bin and settled (``suctionkit.heap``). Each
planner clears its own copy of every bin: a unit is one (bin, planner). Each pick renders the
heap as it is now (camera and noise drawn per (bin, pick), so planners that leave a bin in the
same state see the same image), asks the planner for one grasp on the whole heap
(``Observation(heap=True)`` with the bin's mask; known-model planners get every model, each
in its pose with a hand-alignment error as in the novel protocol)
and executes it in the judge among the neighbours (``evaluation.sim.heap``), whose heap after
the pick is the next pick's. A bin ends when it is empty (``cleared``), after
``max_consecutive_failures`` failed picks in a row (``failures``) or at the pick budget
``ceil(picks_per_object * objects_per_bin)`` (``budget``).

Records (one per pick, key ``("bin", "heap", "bin-<b>", planner, pick)``) carry the usual fields
(``T_world_object`` is the picked object's pose before the pick) plus ``bin, pick,
objects_before, objects_remaining, picked_object, picked_object_set, picked_class,
removed_objects`` (every object that left the bin in this pick: the picked one on success, any
knocked out), ``consecutive_failures, bin_done, stop_reason, bin_objects`` (the bin's objects,
``[set, name, class]``) and ``heap_after`` (indices into ``bin_objects`` of the objects still in
the bin and their poses), from which a resumed run continues the bin exactly where it stopped.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from evaluation.config import EvaluationConfig
from evaluation.records import format_error, make_record
from evaluation.scenes import (
    STREAM_ALIGN,
    STREAM_CAMERA,
    STREAM_JUDGE,
    STREAM_NOISE,
    STREAM_PICK,
    STREAM_PLAN,
    STREAM_SETTLE,
    TrialScene,
    TrialUnit,
    compute_stable_hash,
    derive_rng,
    sample_alignment_error,
)

log = logging.getLogger(__name__)

BIN_OBJECT_SET = "heap"
"""``object_set`` of every bin record (the bin's own objects are in ``bin_objects``)."""
BIN_CLASS = "heap"


def bin_name(index: int) -> str:
    """The ``object`` field of bin ``index``'s records: ``"bin-000"``, ``"bin-001"``, ..."""
    return f"bin-{int(index):03d}"


@dataclass(frozen=True)
class BinUnit(TrialUnit):
    """One planner clearing one bin.

    Attributes
    ----------
    planner : str
    members : tuple of (set, name, class)
        The bin's objects.
    resume : dict or None
        The last record of an unfinished bin (the run continues from its ``heap_after``).
    """

    planner: str = ""
    members: tuple = ()
    resume: dict | None = None


def choose_bin_objects(config: EvaluationConfig, objects: dict, index: int) -> tuple:
    """The ``(set, name, class)`` of bin ``index``'s objects: ``objects_per_bin`` drawn from all
    sets together, without replacement while the pool is large enough."""
    pool = [(s, name, cls) for s, members in objects.items() for name, cls in members]
    if not pool:
        return ()
    rng = derive_rng(config.seed, bin_name(index), 0, STREAM_PICK)
    k = config.objects_per_bin
    picks = rng.choice(len(pool), size=k, replace=k > len(pool))
    return tuple(pool[int(i)] for i in picks)


def plan_units(config: EvaluationConfig, objects: dict, done: set, records=()) -> list[BinUnit]:
    """One unit per (bin, planner) whose bin is not finished in ``records``."""
    last: dict = {}
    for r in records or ():
        if r.get("protocol") == "bin":
            key = (r["object"], r["planner"])
            if key not in last or r["pick"] > last[key]["pick"]:
                last[key] = r
    units = []
    for b in range(config.bins):
        members = choose_bin_objects(config, objects, b)
        for planner in config.planners:
            previous = last.get((bin_name(b), planner))
            if previous is not None and previous.get("bin_done"):
                continue
            start = 0 if previous is None else previous["pick"] + 1
            todo = tuple((planner, t) for t in range(start, config.pick_budget))
            units.append(
                BinUnit(
                    "bin",
                    BIN_OBJECT_SET,
                    bin_name(b),
                    BIN_CLASS,
                    b,
                    todo,
                    planner,
                    members,
                    previous,
                )
            )
    return units


def compute_heap_before(backend, seed: int, name: str, objects, previous: dict | None = None):
    """The heap a pick of bin ``name`` starts from: ``(present, poses)``.

    Without ``previous``, the bin's first heap: all of ``objects`` settled into the bin with the
    bin's own seed (``backend.sample_heap``, stream ``STREAM_SETTLE``); with ``previous`` (the
    bin's record of the pick before), the heap that pick left, its ``heap_after``. The protocol
    starts and resumes bins with it, and the inspector rebuilds any pick of a run with it.

    Parameters
    ----------
    backend : SimulationBackend or compatible
    seed : int
        The run's seed.
    name : str
        The bin (:func:`bin_name`).
    objects : sequence of ObjectModel
        The bin's objects, in ``bin_objects`` order.
    previous : dict, optional
        A bin record with ``heap_after``.

    Returns
    -------
    present : list of int
        Indices into ``objects`` of the objects in the bin.
    poses : (len(present), 4, 4) float64
        Their poses.

    Raises
    ------
    ValueError
        ``previous`` has no ``heap_after`` (its pick failed to set up).
    """
    if previous is None:
        poses = backend.sample_heap(list(objects), derive_rng(seed, name, 0, STREAM_SETTLE))
        return list(range(len(objects))), np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    state = previous.get("heap_after")
    if state is None:
        raise ValueError(
            f"{name} pick {previous.get('pick')}: the record has no heap_after "
            f"(stop_reason {previous.get('stop_reason')!r}), so no heap follows it"
        )
    present = [int(k) for k in state["present"]]
    poses = np.asarray(state["poses"], dtype=np.float64).reshape(-1, 4, 4)
    return present, poses


def observe_heap(backend, config: EvaluationConfig, name: str, pick: int, objects, present,
                 poses, planner):  # fmt: skip
    """What the planner sees at pick ``pick`` of bin ``name``: ``(observation, T_world_camera)``.

    The heap of ``present`` (indices into the bin's ``objects``) at ``poses`` rendered with the
    camera and noise of (bin, pick); a known-model planner also gets every model in its pose
    with a hand-alignment error drawn per (bin, pick, object), as in the novel protocol.
    """
    seed = config.seed
    current = [objects[k] for k in present]
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    depth, T_world_camera = backend.render_heap(
        current, poses,
        derive_rng(seed, name, pick, STREAM_CAMERA),
        derive_rng(seed, name, pick, STREAM_NOISE),
    )  # fmt: skip
    given = poses
    if getattr(planner, "requires_model", False):  # each object aligned by hand
        given = np.stack([
            sample_alignment_error(
                o, T, config.execution_noise, derive_rng(seed, name, pick, STREAM_ALIGN, k)
            )
            for k, o, T in zip(present, current, poses)
        ])  # fmt: skip
    return backend.heap_observation(depth, current, given, planner), T_world_camera


def derive_plan_rng(seed: int, name: str, pick: int, planner: str) -> np.random.Generator:
    """The planner's randomness at pick ``pick`` of bin ``name``."""
    return derive_rng(seed, name, pick, STREAM_PLAN, compute_stable_hash(planner))


def run_unit(backend, config: EvaluationConfig, unit: BinUnit, emit) -> None:
    """Clear one bin with one planner, emitting a record per pick."""
    seed, name, planner_name = config.seed, unit.object_name, unit.planner
    members = unit.members
    scene = TrialScene(unit, seed)
    budget = config.pick_budget
    bin_objects = [list(m) for m in members]
    try:
        objects = [backend.load_object(s, n) for s, n, _ in members]
        present, poses = compute_heap_before(backend, seed, name, objects, unit.resume)
        if unit.resume is None:
            pick, consecutive = 0, 0
        else:
            pick, consecutive = unit.resume["pick"] + 1, unit.resume["consecutive_failures"]
        planner = backend.create_planner(planner_name, config.planner_params.get(planner_name, {}))
    except Exception as exc:
        log.warning("bin %s: setup failed: %s", name, format_error(exc))
        outcome = {"success": False, "reason": "setup_error", "phase": "setup"}
        start = 0 if unit.resume is None else unit.resume["pick"] + 1
        record = make_record(scene, planner_name, start, outcome, error=format_error(exc))
        emit({**record, **{
            "bin": unit.index, "pick": start, "objects_before": None, "objects_remaining": None,
            "picked_object": None, "picked_object_set": None, "picked_class": None,
            "removed_objects": [], "consecutive_failures": None, "bin_done": True,
            "stop_reason": "setup_error", "bin_objects": bin_objects, "heap_after": None,
        }})  # fmt: skip
        return
    model_known = bool(getattr(planner, "requires_model", False))
    while present and pick < budget and consecutive < config.max_consecutive_failures:
        current = [objects[k] for k in present]
        grasp, quality, elapsed, error, T_world_camera = None, None, None, None, None
        result, reason = None, None
        try:
            obs, T_world_camera = observe_heap(
                backend, config, name, pick, objects, present, poses, planner
            )
            plan_rng = derive_plan_rng(seed, name, pick, planner_name)
            start = time.perf_counter()
            plan = planner.plan(obs, plan_rng)
            elapsed = time.perf_counter() - start
            grasp = plan.grasp if plan.grasp.frame == "world" else obs.to_frame(plan.grasp, "world")
            quality = plan.quality
        except Exception as exc:
            error, reason = format_error(exc), "planner_error"
            log.warning("planner %s failed on %s pick %d: %s", planner_name, name, pick, error)
        if error is None and grasp is not None and len(grasp):
            try:
                result = backend.execute_heap(
                    current, poses, grasp[:1], derive_rng(seed, name, pick, STREAM_JUDGE)
                )
            except Exception as exc:
                error, reason = format_error(exc), "judge_error"
                log.warning("judge failed on %s pick %d: %s", name, pick, error)
        if result is not None:
            outcome = result["outcome"]
            touched = result["touched"]
            in_bin = np.asarray(result["in_bin"], dtype=bool)
            poses_after = np.asarray(result["poses_after"], dtype=np.float64)
        else:
            outcome = {"success": False, "reason": reason or "no_grasp",
                       "phase": "plan" if reason != "judge_error" else "judge"}  # fmt: skip
            touched, in_bin, poses_after = None, np.ones(len(present), dtype=bool), poses
        picked = None if touched is None else present[int(touched)]
        T_picked = None if touched is None else poses[int(touched)]
        success = bool(outcome.get("success", False))
        consecutive = 0 if success else consecutive + 1
        removed = [present[i] for i in range(len(present)) if not in_bin[i]]
        before = len(present)
        poses = poses_after[in_bin]
        present = [present[i] for i in range(len(present)) if in_bin[i]]
        stop = None
        if not present:
            stop = "cleared"
        elif consecutive >= config.max_consecutive_failures:
            stop = "failures"
        elif pick + 1 >= budget:
            stop = "budget"
        trial_scene = TrialScene(unit, seed, None, T_picked, T_world_camera, None)
        executed = grasp if reason != "planner_error" else None
        record = make_record(
            trial_scene, planner_name, pick, outcome, executed, quality, elapsed, error,
            model_known,
        )  # fmt: skip
        emit({**record, **{
            "bin": unit.index,
            "pick": pick,
            "objects_before": before,
            "objects_remaining": len(present),
            "picked_object": None if picked is None else members[picked][1],
            "picked_object_set": None if picked is None else members[picked][0],
            "picked_class": None if picked is None else members[picked][2],
            "removed_objects": [members[k][1] for k in removed],
            "consecutive_failures": consecutive,
            "bin_done": stop is not None,
            "stop_reason": stop,
            "bin_objects": bin_objects,
            "heap_after": {"present": present, "poses": poses.tolist()},
        }})  # fmt: skip
        pick += 1
