"""Conformance checks any planner can run on itself (like scikit-learn's ``check_estimator``).

Examples
--------
>>> from planners.testing import check_planner
>>> check_planner(MyPlanner())          # doctest: +SKIP

``check_planner`` raises ``AssertionError`` naming the first check that fails. Plug-in authors
can call it in their own test suites; suctionkit runs it over every registered planner.
"""

from __future__ import annotations

import copy
import inspect
import logging

import numpy as np

from planners.base import GraspPlan, Observation, Planner
from suctionkit.errors import PlannerInputError
from suctionkit.grasp import SuctionGrasps

log = logging.getLogger(__name__)


def create_test_observation(
    obj=None,
    camera_height_m: float = 0.5,
    scale: float = 0.5,
    known_pose: bool = True,
    rng: np.random.Generator | None = None,
) -> Observation:
    """A small rendered micro-scene: an object in its most probable stable pose on the table,
    seen from straight above.

    Parameters
    ----------
    obj : ObjectModel, optional
        Defaults to a 6 x 4 x 3 cm box of 200 g.
    camera_height_m : float
        Camera height above the table centre (the camera looks straight down).
    scale : float
        Resolution relative to the Primesense preset (0.5: 320 x 240).
    known_pose : bool
        Include ``object_model`` and ``T_world_object`` (for known-model planners).
    rng : numpy.random.Generator, optional
        When given, the object gets a random planar pose (yaw and offset of up to 2 cm).

    Returns
    -------
    Observation
    """
    from suctionkit.camera import CameraIntrinsics, create_look_at
    from suctionkit.mesh import create_box
    from suctionkit.render import render_depth
    from suctionkit.scene import create_scene

    if obj is None:
        obj = create_box((0.06, 0.04, 0.03), mass_kg=0.2, name="test_box")
    T_world_object = np.array(obj.stable_poses[0], dtype=np.float64)
    if rng is not None:
        yaw = rng.uniform(0, 2 * np.pi)
        c, s = np.cos(yaw), np.sin(yaw)
        Rz = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
        Rz[:2, 3] = rng.uniform(-0.02, 0.02, size=2)
        T_world_object = Rz @ T_world_object
    intrinsics = CameraIntrinsics.primesense().resize(scale)
    T_world_camera = create_look_at([0.0, 0.0, camera_height_m], [0.0, 0.0, 0.0])
    depth = render_depth(create_scene(obj, T_world_object), intrinsics, T_world_camera)
    if known_pose:
        return Observation(depth, object_model=obj, T_world_object=T_world_object)
    return Observation(depth)


TEST_HEAP_BOXES = (
    # (extents (x, y, z), centre (x, y)) of the test heap's boxes, metres.
    ((0.06, 0.04, 0.03), (-0.07, 0.0)),
    ((0.05, 0.05, 0.05), (0.0, 0.02)),
    ((0.04, 0.06, 0.04), (0.07, -0.01)),
)
"""Three boxes of different heights in a row across the test bin, 1-3 cm apart."""


def create_test_heap(camera_height_m: float = 0.7, scale: float = 0.5):
    """The test heap: the boxes of :data:`TEST_HEAP_BOXES` standing on the floor of the default
    bin, seen from straight above. Returns ``(scene, depth, bin_config)``."""
    from suctionkit.camera import CameraIntrinsics, create_look_at
    from suctionkit.heap import BinConfig, create_heap_scene
    from suctionkit.mesh import create_box
    from suctionkit.render import render_depth

    bin_config = BinConfig()
    boxes, poses = [], []
    for k, (extents, (x, y)) in enumerate(TEST_HEAP_BOXES):
        boxes.append(create_box(extents, mass_kg=0.1, name=f"heap_box_{k}"))
        T = np.eye(4)
        T[:3, 3] = (x, y, extents[2] / 2)
        poses.append(T)
    scene = create_heap_scene(boxes, np.stack(poses), bin_config)
    intrinsics = CameraIntrinsics.primesense().resize(scale)
    T_world_camera = create_look_at([0.0, 0.0, camera_height_m], [0.0, 0.0, 0.0], up=(0, 1, 0))
    return scene, render_depth(scene, intrinsics, T_world_camera), bin_config


def create_test_heap_observation(known_models: bool = False, **kwargs) -> Observation:
    """An :class:`Observation` of :func:`create_test_heap` with the bin's mask (and, with
    ``known_models``, every box's model and pose)."""
    from suctionkit.heap import compute_bin_mask

    scene, depth, bin_config = create_test_heap(**kwargs)
    bin_mask = compute_bin_mask(depth, bin_config)
    if known_models:
        return Observation(
            depth, bin_mask=bin_mask, object_models=scene.objects, T_world_objects=scene.poses
        )
    return Observation(depth, bin_mask=bin_mask)


def create_empty_observation(obs: Observation) -> Observation:
    """The same camera looking at the bare table: no object pixels anywhere.

    With a known camera pose the depth is the table plane z = 0; without, a fronto-parallel
    plane at the median observed depth. A known object model is kept but moved 10 m away along
    the world x axis, out of the camera's view.
    """
    from suctionkit.image import DepthImage

    intr = obs.intrinsics
    rays = np.asarray(intr.compute_pixel_rays(), dtype=np.float64)  # (H, W, 3), z = 1
    if obs.T_world_camera is not None:
        T = obs.T_world_camera
        dirs_z = rays @ T[:3, :3][2]  # world z of each ray direction
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -T[2, 3] / dirs_z
        depth = np.where(np.isfinite(t) & (t > 0), t, 0.0).astype(np.float32)
    else:
        d = obs.depth.depth_m
        level = float(np.median(d[np.isfinite(d) & (d > 0)]))
        depth = np.full(rays.shape[:2], level, dtype=np.float32)
    T_world_object = None
    if obs.T_world_object is not None:
        T_world_object = obs.T_world_object.copy()
        T_world_object[0, 3] += 10.0
    return Observation(
        DepthImage(depth, intr, obs.T_world_camera, np.zeros(depth.shape, dtype=bool)),
        object_model=obs.object_model,
        T_world_object=T_world_object,
        heap=obs.heap,
        bin_mask=obs.bin_mask,
    )


def _snapshot(obs: Observation) -> dict:
    snap = {
        "depth_m": np.array(obs.depth.depth_m, copy=True),
        "mask": None if obs.mask is None else np.array(obs.mask, copy=True),
        "depth.mask": None if obs.depth.mask is None else np.array(obs.depth.mask, copy=True),
        "T_world_camera": None if obs.T_world_camera is None else obs.T_world_camera.copy(),
        "T_world_object": None if obs.T_world_object is None else obs.T_world_object.copy(),
    }
    if obs.object_model is not None:
        snap["vertices"] = obs.object_model.vertices.copy()
        snap["faces"] = obs.object_model.faces.copy()
        snap["center_of_mass"] = np.array(obs.object_model.center_of_mass, copy=True)
    return snap


def _check_unchanged(before: dict, obs: Observation, where: str) -> None:
    after = _snapshot(obs)
    for key, value in before.items():
        other = after[key]
        same = (value is None and other is None) or (
            value is not None
            and other is not None
            and value.shape == other.shape
            and np.array_equal(value, other, equal_nan=value.dtype.kind == "f")
        )
        assert same, f"{where} mutated the observation's {key}"


def _check_plan(plan, obs: Observation, label: str) -> None:
    assert isinstance(plan, GraspPlan), (
        f"{label}.plan returned {type(plan).__name__}, not GraspPlan"
    )
    assert isinstance(plan.grasp, SuctionGrasps) and isinstance(plan.candidates, SuctionGrasps)
    frame = obs.output_frame
    assert plan.candidates.frame == frame, (
        f"{label}: candidates are in frame {plan.candidates.frame!r}, expected {frame!r}"
    )
    assert plan.grasp.frame == frame, f"{label}: grasp in frame {plan.grasp.frame!r}, not {frame!r}"
    assert len(plan.grasp) in (0, 1), f"{label}: plan has {len(plan.grasp)} grasps (0 or 1)"
    q = plan.candidates.qualities
    assert q is not None, f"{label}: candidates carry no qualities"
    assert q.shape == (len(plan.candidates),)
    assert np.all(np.isfinite(q)) and np.all((q >= 0) & (q <= 1)), (
        f"{label}: candidate qualities outside [0, 1] or not finite: {q[:10]}"
    )
    assert np.all(plan.candidates.valid), f"{label}: invalid candidate grasps in the plan"
    if len(plan.grasp) == 0:
        assert plan.quality is None, f"{label}: empty plan with quality {plan.quality!r}"
        assert len(plan.candidates) == 0, f"{label}: candidates but no chosen grasp"
    else:
        assert isinstance(plan.quality, float) and 0.0 <= plan.quality <= 1.0, (
            f"{label}: plan quality {plan.quality!r} is not a float in [0, 1]"
        )
        assert plan.quality == float(q.max()), (
            f"{label}: chosen quality {plan.quality} is not the best candidate's {q.max()}"
        )
        i = plan.index
        assert i is not None and np.allclose(plan.grasp.points, plan.candidates.points[i]), (
            f"{label}: the chosen grasp is not candidates[plan.index]"
        )
        assert plan.grasp.qualities is not None and plan.grasp.qualities[0] == plan.quality


def _same_value(a, b) -> bool:
    if a is b:
        return True
    try:
        return bool(np.all(a == b)) and type(a) is type(b)
    except Exception:
        return False


def _same_plan(a: GraspPlan, b: GraspPlan) -> bool:
    return (
        len(a.candidates) == len(b.candidates)
        and np.array_equal(a.candidates.points, b.candidates.points)
        and np.array_equal(a.candidates.approaches, b.candidates.approaches)
        and np.array_equal(a.candidates.qualities, b.candidates.qualities)
        and a.quality == b.quality
    )


def check_heap(planner: Planner, obs: Observation | None = None, seed: int = 0) -> GraspPlan:
    """The heap case of :func:`check_planner`: on a bin of three boxes (an observation with a
    bin mask, :func:`create_test_heap_observation`) the plan is well-formed, reproducible under
    a seed and its grasp lies on the top of one of the boxes, approaching from above; the
    observation is not mutated; the bare bin gives an empty plan.

    Returns
    -------
    GraspPlan
        The plan on the heap.
    """
    label = getattr(planner, "name", "") or type(planner).__name__
    default = obs is None
    if default:
        obs = create_test_heap_observation(known_models=type(planner).requires_model)
    before = _snapshot(obs)
    plan = planner.plan(obs, rng=np.random.default_rng(seed))
    _check_plan(plan, obs, f"{label} (heap)")
    _check_unchanged(before, obs, f"{label}.plan (heap)")
    assert len(plan.grasp) == 1, f"{label}: no grasp planned on the test heap"
    again = planner.plan(obs, rng=np.random.default_rng(seed))
    assert _same_plan(plan, again), f"{label}: two plans of the test heap with the same seed differ"
    scored = planner.score(obs, plan.candidates)
    assert np.allclose(scored, plan.candidates.qualities, atol=1e-9), (
        f"{label}: score() on the heap plan's candidates differs from their qualities"
    )
    if default:  # the grasp lies on a box's top face and approaches from above
        grasp = obs.to_frame(plan.grasp, "world")
        p = grasp.points[0]
        on_top = [
            abs(p[0] - x) <= e[0] / 2 + 2e-3 and abs(p[1] - y) <= e[1] / 2 + 2e-3
            and abs(p[2] - e[2]) <= 6e-3
            for e, (x, y) in TEST_HEAP_BOXES
        ]  # fmt: skip
        assert any(on_top), (
            f"{label}: the heap grasp at {p.round(4).tolist()} is on no box's top face"
        )
        assert grasp.approaches[0][2] < -0.5, f"{label}: the heap grasp does not come from above"
    empty_obs = create_empty_observation(obs)
    if obs.object_models is not None:
        empty_obs = Observation(empty_obs.depth, bin_mask=obs.bin_mask, object_models=(),
                                T_world_objects=np.zeros((0, 4, 4)))  # fmt: skip
    empty_plan = planner.plan(empty_obs, rng=np.random.default_rng(seed))
    _check_plan(empty_plan, empty_obs, f"{label} (empty bin)")
    assert empty_plan.is_empty, f"{label}: the empty bin gave a plan with a grasp"
    return plan


def check_planner(planner: Planner, obs: Observation | None = None, seed: int = 0) -> GraspPlan:
    """Run the planner conformance checks.

    Checks: hyperparameters round-trip through ``get_params``; ``plan`` returns a well-formed
    :class:`GraspPlan` (frames, 0 or 1 grasps, finite qualities in [0, 1], the chosen grasp is
    the best candidate); the same seed gives the same plan; ``score`` on the plan's candidates
    reproduces their qualities, in the world and in the camera frame, handles an empty batch and
    marks a degenerate grasp 0 without disturbing the others; the inputs are not mutated; an
    empty scene (the bare table) gives an empty plan; a known-model planner without a model
    raises :class:`~suctionkit.errors.PlannerInputError`; the heap case passes
    (:func:`check_heap`: a bin of three boxes; known-model planners get every box's model).

    Parameters
    ----------
    planner : Planner
    obs : Observation, optional
        Scene to check on; default :func:`create_test_observation` (a rendered box, camera
        pose and object pose known).
    seed : int

    Returns
    -------
    GraspPlan
        The plan on ``obs``.

    Raises
    ------
    AssertionError
        Naming the failed check.
    """
    label = getattr(planner, "name", "") or type(planner).__name__
    assert isinstance(planner, Planner), f"{label} is not a planners.Planner"
    assert isinstance(type(planner).requires_model, bool), f"{label}.requires_model is not bool"

    params = planner.get_params()
    clone = type(planner)(**copy.deepcopy(params))
    assert repr(clone) == repr(planner), (
        f"{label}: __init__ must store its hyperparameters unchanged ({clone!r} != {planner!r})"
    )
    defaults = {
        p.name: p.default
        for p in inspect.signature(type(planner).__init__).parameters.values()
        if p.name in params
    }
    missing = sorted(k for k, v in defaults.items() if v is inspect.Parameter.empty)
    assert not missing, f"{label}: hyperparameters {missing} need defaults"
    fresh = type(planner)().get_params()
    changed = sorted(k for k, v in defaults.items() if not _same_value(fresh[k], v))
    assert not changed, (
        f"{label}: __init__ must store its hyperparameters unchanged; {changed} differ from "
        "their defaults"
    )

    if obs is None:
        obs = create_test_observation(known_pose=True)
    before = _snapshot(obs)

    plan = planner.plan(obs, rng=np.random.default_rng(seed))
    _check_plan(plan, obs, label)
    _check_unchanged(before, obs, f"{label}.plan")
    assert len(plan.grasp) == 1, f"{label}: no grasp planned on the test scene"

    again = planner.plan(obs, rng=np.random.default_rng(seed))
    assert _same_plan(plan, again), f"{label}: two plans with the same seed differ"

    scored = planner.score(obs, plan.candidates)
    assert isinstance(scored, np.ndarray) and scored.shape == (len(plan.candidates),)
    assert np.allclose(scored, plan.candidates.qualities, atol=1e-9), (
        f"{label}: score() on the plan's candidates differs from their qualities "
        f"(max |diff| {np.abs(scored - plan.candidates.qualities).max():.3g})"
    )
    _check_unchanged(before, obs, f"{label}.score")
    if obs.T_world_camera is not None:
        camera = obs.to_frame(plan.candidates, "camera")
        assert np.allclose(planner.score(obs, camera), scored, atol=1e-6), (
            f"{label}: score() depends on the frame the grasps are given in"
        )

    empty = planner.score(obs, plan.candidates[np.zeros(0, dtype=int)])
    assert isinstance(empty, np.ndarray) and empty.shape == (0,), (
        f"{label}: score() of an empty batch has shape {getattr(empty, 'shape', None)}"
    )

    k = min(len(plan.candidates), 4)
    sub = plan.candidates[np.arange(k)]
    approaches = sub.approaches.copy()
    approaches[0] = 0.0
    degenerate = SuctionGrasps(sub.points, approaches, sub.frame)
    dq = planner.score(obs, degenerate)
    assert dq.shape == (k,) and dq[0] == 0.0 and np.all(np.isfinite(dq)), (
        f"{label}: a degenerate grasp (zero approach) must score 0, got {dq}"
    )

    empty_obs = create_empty_observation(obs)
    empty_plan = planner.plan(empty_obs, rng=np.random.default_rng(seed))
    _check_plan(empty_plan, empty_obs, f"{label} (empty scene)")
    assert empty_plan.is_empty and empty_plan.quality is None, (
        f"{label}: the empty scene gave a plan with {len(empty_plan.grasp)} grasp(s)"
    )

    if type(planner).requires_model:
        bare = Observation(obs.depth, mask=obs.mask)
        try:
            planner.plan(bare, rng=np.random.default_rng(seed))
        except PlannerInputError:
            pass
        else:
            raise AssertionError(
                f"{label} requires a model but planned without one (expected PlannerInputError)"
            )
    check_heap(planner, seed=seed)
    log.debug("check_planner(%s) passed", label)
    return plan
