"""Heap datasets: grasps drawn from images of settled heaps, labelled on the object they touch.

With ``DatasetConfig(scene="heap")`` a task is one heap instead of one (object, stable pose):

1. the heap's objects: between ``min_objects_per_heap`` and ``objects_per_heap`` drawn without
   replacement from the training objects, or (validation heaps, their share of the heaps,
   spread among the others) from the validation objects only, so that the object-wise split
   holds no training object even as a neighbour;
2. dropped into the bin and settled in pybullet (:func:`suctionkit.heap.settle_heap`);
3. ``images_per_heap`` images: a camera drawn over the bin (``BinConfig.camera_radius_m``, the
   paper's polar angles), rendered with the walls, and the dataset's sensor noise;
4. each image's grasps drawn as the image planners draw them on a heap: uniform over the
   object pixels inside the bin (:func:`suctionkit.heap.compute_bin_mask`), the approach along
   the normal estimated from the noisy depth (:func:`suctionkit.candidates.sample_image_grasps`);
5. each grasp labelled by :func:`compute_heap_labels` on the object its approach line meets
   first (the scene's ray casting ids): moved onto that object's true mesh, its seal and robust
   wrench resistance in that object's pose with its mass (the dataset's contact model), and 0
   when the cup's lip would land partly on another object or a wall, or the cup or shaft
   swept along the approach would hit a neighbour, the target itself, a wall or the floor
   (:func:`compute_tool_collisions`, the judge's tool dimensions).

``obj_labels`` is the touched object's index (the camera ray's object for a grasp whose line
meets no object), ``pose_labels`` the heap, ``centroid_distance_m`` the distance to the
centroid of the grasp's segment (:func:`suctionkit.segmentation.segment_objects`, as the
planners segment a heap) and ``visible_radius_m`` that segment's RMS radius.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from suctionkit.config import ConfigMixin
from suctionkit.errors import ConfigError

log = logging.getLogger(__name__)

STREAM_HEAP_OBJECTS = 11
STREAM_SETTLE = 12
STREAM_HEAP_IMAGES = 13
STREAM_HEAP_LABELS = 14
STREAM_HEAP_FOOTPRINT = 15
VAL_FRACTION = 0.2
"""Share of the objects held out for validation when no validation objects are named."""


@dataclass(frozen=True)
class ToolClearance(ConfigMixin):
    """The tool's swept volume for the collision label: the judge's cup and shaft
    (``evaluation.sim.tool.SuctionToolConfig`` defaults) and its approach
    (``evaluation.sim.judge.JudgeConfig``)."""

    cup_body_radius_m: float = 0.009
    """Outer radius of the cup and bellow."""
    cup_length_m: float = 0.02
    shaft_radius_m: float = 0.01
    shaft_length_m: float = 0.10
    standoff_m: float = 0.05
    """The approach starts this far before the grasp point."""
    contact_search_m: float = 0.02
    """... and looks this far beyond it for the surface."""
    collision_tolerance_m: float = 5e-4
    """Penetration below this is contact, not collision."""

    def __post_init__(self) -> None:
        self.check_ranges(
            {
                "cup_body_radius_m": self.cup_body_radius_m > 0,
                "cup_length_m": self.cup_length_m > 0,
                "shaft_radius_m": self.shaft_radius_m > 0,
                "shaft_length_m": self.shaft_length_m >= 0,
                "standoff_m": self.standoff_m > 0,
                "contact_search_m": self.contact_search_m > 0,
                "collision_tolerance_m": self.collision_tolerance_m >= 0,
            },
            "radii, cup length, standoff and search > 0; shaft length and tolerance >= 0",
        )


TOOL = ToolClearance()


@dataclass(frozen=True)
class HeapTask:
    """One heap: its index and the indices (into the run's objects) of its members."""

    index: int
    members: tuple[int, ...]
    role: str

    @property
    def name(self) -> str:
        return f"heap_{self.index:06d}"

    @property
    def shard_name(self) -> str:
        return f"task_{self.index:06d}.npz"

    @property
    def object_indices(self) -> tuple[int, ...]:
        return self.members


def choose_val_objects(names, val_names, seed: int) -> list[str]:
    """The validation objects: ``val_names`` when given, else a seeded 20 % of ``names``."""
    if val_names is not None:
        unknown = sorted(set(val_names) - set(names))
        if unknown:
            raise ConfigError(f"val_objects not among the objects: {unknown[:5]}")
        return list(val_names)
    rng = np.random.default_rng([int(seed), 80_20, STREAM_HEAP_OBJECTS])
    count = int(round(VAL_FRACTION * len(names)))
    picked = rng.choice(len(names), size=count, replace=False) if count else []
    return [names[i] for i in sorted(int(i) for i in picked)]


def plan_heap_tasks(names, val_names, config) -> list[HeapTask]:
    """The heaps of a run: heap ``h`` draws from the validation objects when it is one of the
    validation objects' share of the heaps (spread evenly: ``floor((h + 1) r) > floor(h r)``
    for ``r`` the validation objects' fraction), else from the training objects.

    Each heap's role, size and members depend only on its index and its own seed sequence
    ``(seed, heap name)``, not on the number of heaps, the workers or which heaps are done.
    """
    from suctionkit.dataset.generate import task_rng

    val = set(val_names)
    pools = {
        "train": [i for i, n in enumerate(names) if n not in val],
        "val": [i for i, n in enumerate(names) if n in val],
    }
    if not names:
        raise ConfigError("a heap dataset needs objects")
    r = len(pools["val"]) / len(names)
    high = config.objects_per_heap
    low = config.min_objects_per_heap or high
    tasks = []
    for h in range(config.heaps):
        role = "val" if np.floor((h + 1) * r) > np.floor(h * r) else "train"
        pool = pools[role]
        rng = task_rng(config.seed, HeapTask(h, (), role).name, STREAM_HEAP_OBJECTS)
        k = min(int(rng.integers(low, high + 1)), len(pool))
        members = rng.choice(len(pool), size=k, replace=False)
        tasks.append(HeapTask(h, tuple(pool[int(m)] for m in members), role))
    return tasks


# --------------------------------------------------------------------------------------------
# Labels
# --------------------------------------------------------------------------------------------


def create_disc_pattern(radius_m: float, rings=(0.5, 1.0), points=(8, 16)) -> np.ndarray:
    """(M, 2) float64 offsets: the centre and rings at ``rings`` times ``radius_m``."""
    offsets = [np.zeros((1, 2))]
    for fraction, n in zip(rings, points):
        a = 2 * np.pi * np.arange(n) / n
        offsets.append(fraction * radius_m * np.stack([np.cos(a), np.sin(a)], axis=1))
    return np.concatenate(offsets)


def cast_pattern(scene, origins, approaches, frames, pattern, length_m):
    """First hits of rays from ``origins`` (N, 3) + ``pattern`` (M, 2) in each frame's x-y
    plane, along ``approaches`` (N, 3) unit.

    Returns
    -------
    t : (N, M) float64
        Distance to the first hit, ``inf`` beyond ``length_m`` (scalar or (N,)) or on a miss.
    ids : (N, M) int64
        Scene geometry id of the hit (objects ``0..K-1``, then fixtures), -1 on a miss.
    """
    import open3d as o3d

    n, m = len(origins), len(pattern)
    starts = origins[:, None, :] + np.einsum("mj,nij->nmi", pattern, frames[:, :, :2])
    dirs = np.broadcast_to(approaches[:, None, :], (n, m, 3))
    rays = np.concatenate([starts, dirs], axis=2).reshape(-1, 6).astype(np.float32)
    hits = scene.raycasting_scene.cast_rays(o3d.core.Tensor(rays))
    t = hits["t_hit"].numpy().astype(np.float64).reshape(n, m)
    ids = hits["geometry_ids"].numpy().astype(np.int64).reshape(n, m)
    within = np.isfinite(t) & (t <= np.reshape(length_m, (-1, 1)))
    return np.where(within, t, np.inf), np.where(within, ids, -1)


def compute_tool_collisions(scene, origins, approaches, frames, lip_depth_m, tool=TOOL):
    """(N,) bool: the cup or shaft, swept along the approach, would hit anything.

    The cup body (``cup_body_radius_m``, ``cup_length_m`` long) moves from the standoff at
    ``origins`` to where its lip first touches (``lip_depth_m`` along the approach); anything
    in that swept cylinder closer than the tolerance before the lip's first contact is a
    collision, as is anything in the shaft's cylinder (behind the cup, from the standoff
    back) and the floor z = 0 under either. Objects (the target included) and fixtures count,
    as in the judge (``evaluation.sim.heap``); rays over each cylinder's cross-section stand in
    for its swept volume.

    Parameters
    ----------
    scene : Scene
    origins : (N, 3) float64
        World points ``standoff_m`` before each grasp point.
    approaches : (N, 3) float64
        Unit approaches, world frame.
    frames : (N, 3, 3) float64
        Frames whose z axis is the approach (:func:`suctionkit.geometry.compute_frames`).
    lip_depth_m : (N,) float64
        Distance from the origin to the lip's first contact.
    tool : ToolClearance
    """
    tol = tool.collision_tolerance_m
    cup_back = origins - tool.cup_length_m * approaches
    cup_reach = tool.cup_length_m + lip_depth_m - 2 * tol
    t, _ = cast_pattern(
        scene, cup_back, approaches, frames, create_disc_pattern(tool.cup_body_radius_m),
        np.maximum(cup_reach, 0.0),
    )  # fmt: skip
    cup_hit = (cup_reach > 0) & np.isfinite(t).any(axis=1)
    shaft_back = origins - (tool.cup_length_m + tool.shaft_length_m) * approaches
    shaft_len = tool.shaft_length_m + lip_depth_m  # to the shaft's front behind the cup
    t, _ = cast_pattern(
        scene, shaft_back, approaches, frames, create_disc_pattern(tool.shaft_radius_m),
        np.maximum(shaft_len - tol, 0.0),
    )  # fmt: skip
    shaft_hit = np.isfinite(t).any(axis=1)
    lip = origins + lip_depth_m[:, None] * approaches
    side = np.sqrt(np.clip(1.0 - approaches[:, 2] ** 2, 0.0, None))
    low_cup = np.minimum(cup_back[:, 2], lip[:, 2]) - tool.cup_body_radius_m * side
    shaft_front = lip - tool.cup_length_m * approaches
    low_shaft = np.minimum(shaft_back[:, 2], shaft_front[:, 2]) - tool.shaft_radius_m * side
    floor = np.minimum(low_cup, low_shaft) < -tol
    return cup_hit | shaft_hit | floor


@dataclass(frozen=True, eq=False)
class HeapLabels:
    """Labels of N grasps on a heap.

    Attributes
    ----------
    object_index : (N,) int64
        The object each grasp belongs to: the touched one, else the one its camera ray sees.
    touched : (N,) int64
        The object the approach line meets first (-1: a wall or nothing).
    rwr : (N,) float32
        Robust wrench resistance on the touched object (0 where any check fails).
    sealed : (N,) bool
        The nominal grasp seals on the touched object and passes every check.
    straddle : (N,) bool
        Part of the lip lands on another object or a wall first.
    collision : (N,) bool
        The cup or shaft would hit something (:func:`compute_tool_collisions`).
    """

    object_index: np.ndarray
    touched: np.ndarray
    rwr: np.ndarray
    sealed: np.ndarray
    straddle: np.ndarray
    collision: np.ndarray


def compute_heap_labels(scene, grasps_world, config, rng, camera_origin=None, tool=TOOL):
    """Label world-frame grasps on the heap ``scene`` (see the module docstring, step 5).

    Parameters
    ----------
    scene : Scene
        The heap (its objects, poses and the bin's walls as fixtures).
    grasps_world : SuctionGrasps
        N grasps, world frame.
    config : DatasetConfig
        Its contact model (cup, J, target mass) labels the grasps.
    rng : numpy.random.Generator
        The robust metric's perturbations (objects in index order).
    camera_origin : (3,) float, optional
        Names the object of a grasp whose approach line meets none (the camera ray's).
    tool : ToolClearance

    Returns
    -------
    HeapLabels
    """
    from suctionkit.contact.robust import compute_robustness
    from suctionkit.cup import SuctionCup
    from suctionkit.dataset.generate import compute_label_seal, compute_robust_arguments
    from suctionkit.geometry import (
        compute_frames,
        invert_transform,
        transform_points,
        transform_vectors,
    )
    from suctionkit.grasp import SuctionGrasps

    if grasps_world.frame != "world":
        raise ConfigError(
            f"compute_heap_labels needs world-frame grasps, got {grasps_world.frame!r}"
        )
    n, num_objects = len(grasps_world), len(scene)
    p = np.asarray(grasps_world.points, dtype=np.float64)
    v = np.asarray(grasps_world.approaches, dtype=np.float64)
    v = v / np.linalg.norm(v, axis=1, keepdims=True)
    frames = compute_frames(v)
    origins = p - tool.standoff_m * v
    reach = tool.standoff_m + tool.contact_search_m
    cup = SuctionCup()
    if config.contact_model is not None:
        from suctionkit.contact.model import ContactModel

        cup = ContactModel.from_dict(config.contact_model).cup
    lip_pattern = create_disc_pattern(cup.radius_m)  # centre first
    t, ids = cast_pattern(scene, origins, v, frames, lip_pattern, reach)
    t_centre, id_centre = t[:, 0], ids[:, 0]
    touched = np.where((id_centre >= 0) & (id_centre < num_objects), id_centre, -1)
    hit = np.isfinite(t)
    straddle = (touched >= 0) & np.any(hit & (ids != touched[:, None]), axis=1)
    # The lip's first contact with an object (walls are in the swept-volume check, as in the
    # judge, whose lip rays see objects only).
    on_object = hit & (ids < num_objects)
    first = np.where(on_object, t, np.inf).min(axis=1)
    lip_depth = np.where(np.isfinite(first), first, tool.standoff_m)
    collision = compute_tool_collisions(scene, origins, v, frames, lip_depth, tool)

    object_index = touched.copy()
    lost = np.flatnonzero(touched < 0)
    if len(lost):
        if camera_origin is not None:
            import open3d as o3d

            c = np.asarray(camera_origin, dtype=np.float64)
            d = p[lost] - c
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            rays = np.concatenate([np.broadcast_to(c, d.shape), d], axis=1).astype(np.float32)
            seen = scene.raycasting_scene.cast_rays(o3d.core.Tensor(rays))["geometry_ids"]
            seen = seen.numpy().astype(np.int64)
            object_index[lost] = np.where(seen < num_objects, seen, -1)
        still = object_index < 0
        if still.any():  # the object whose centre is nearest
            centres = scene.poses[:, :3, 3]
            d = np.linalg.norm(p[still, None, :] - centres[None], axis=2)
            object_index[still] = np.argmin(d, axis=1)

    rwr = np.zeros(n, dtype=np.float32)
    sealed = np.zeros(n, dtype=bool)
    contact = origins + np.where(np.isfinite(t_centre), t_centre, tool.standoff_m)[:, None] * v
    for k in range(num_objects):
        on = np.flatnonzero(touched == k)
        if len(on) == 0:
            continue
        obj, T_world_object = scene.objects[k], scene.poses[k]
        T_object_world = invert_transform(T_world_object)
        grasps = SuctionGrasps(
            transform_points(T_object_world, contact[on]),
            transform_vectors(T_object_world, v[on]),
            "object",
        )
        result = compute_robustness(
            obj, grasps, rng=rng, T_world_object=T_world_object,
            **compute_robust_arguments(obj, config),
        )  # fmt: skip
        rwr[on] = result.quality
        sealed[on] = compute_label_seal(obj, grasps, result, config)
    ok = (touched >= 0) & ~straddle & ~collision
    return HeapLabels(
        object_index, touched, np.where(ok, rwr, 0.0).astype(np.float32), sealed & ok,
        straddle, collision,
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# One heap
# --------------------------------------------------------------------------------------------


def bin_config_of(config):
    """The :class:`~suctionkit.heap.BinConfig` of a dataset configuration."""
    from suctionkit.heap import BinConfig

    return BinConfig() if config.bin is None else BinConfig.from_dict(config.bin)


def compute_segment_stats_at(image, mask, bin_mask, pixels):
    """Camera-frame centroid (M, 3) and visible radius (M,) of each grasp pixel's segment,
    segmented as the planners segment a heap (:func:`suctionkit.segmentation.segment_objects`;
    :func:`suctionkit.segmentation.compute_segment_stats`). A pixel on no segment gets the
    whole heap's."""
    from suctionkit.segmentation import compute_rms_radius, compute_segment_stats, segment_objects

    labels = segment_objects(image, mask, bin_mask)
    rows, cols = np.nonzero(labels)
    points = image.intrinsics.deproject(
        np.stack([cols, rows], axis=1).astype(np.float64), image.depth_m[rows, cols]
    )
    centroids, radii = compute_segment_stats(points, labels[rows, cols])
    u = np.clip(np.rint(pixels[:, 0]).astype(np.int64), 0, labels.shape[1] - 1)
    r = np.clip(np.rint(pixels[:, 1]).astype(np.int64), 0, labels.shape[0] - 1)
    at = labels[r, u]
    whole = points.mean(axis=0)
    on = at > 0
    return (
        np.where(on[:, None], centroids[np.maximum(at, 1) - 1], whole),
        np.where(on, radii[np.maximum(at, 1) - 1], compute_rms_radius(points, whole)),
    )


def compute_heap_task(objects, members, task: HeapTask, config):
    """All datapoints of one heap, and its statistics.

    Parameters
    ----------
    objects : sequence of ObjectModel
        The heap's objects (those that loaded).
    members : sequence of int
        Their indices among the run's objects (the ``obj_labels``).
    task : HeapTask
    config : DatasetConfig

    Returns
    -------
    arrays : dict of field -> (N, ...) array
    stats : dict
    """
    from suctionkit.camera import sample_camera_poses
    from suctionkit.candidates import sample_image_grasps
    from suctionkit.dataset.generate import (
        FIELD_DTYPES,
        _empty_arrays,
        _noise_model,
        _primesense,
        compute_footprint_field,
        compute_image_fields,
        dataset_fields,
        task_rng,
    )
    from suctionkit.errors import DepthError
    from suctionkit.heap import (
        compute_bin_mask,
        compute_poses_in_bin,
        create_heap_scene,
        settle_heap,
    )
    from suctionkit.noise import apply_depth_noise
    from suctionkit.render import render_depth

    bin_config = bin_config_of(config)
    objects = tuple(objects)
    members = np.asarray(members, dtype=np.int32)
    poses = settle_heap(objects, task_rng(config.seed, task.name, STREAM_SETTLE), bin_config)
    scene = create_heap_scene(objects, poses, bin_config)
    rng = task_rng(config.seed, task.name, STREAM_HEAP_IMAGES)
    label_rng = task_rng(config.seed, task.name, STREAM_HEAP_LABELS)
    footprint_rng = task_rng(config.seed, task.name, STREAM_HEAP_FOOTPRINT)
    fields = dataset_fields(config)
    intrinsics = _primesense()
    noise = _noise_model(config)
    parts = []
    counts = {"grasps": 0, "touched": 0, "straddle": 0, "collision": 0, "sealed": 0}
    for k in range(config.images_per_heap):
        T_world_camera = sample_camera_poses(
            1, rng, radius_m=bin_config.camera_radius_m, polar_rad=config.camera_polar_rad
        )[0]
        image = render_depth(scene, intrinsics, T_world_camera, compute_normals=False)
        if noise is not None:
            image = image.with_depth(apply_depth_noise(image.depth_m, rng, noise))
        bin_mask = compute_bin_mask(image, bin_config)
        mask = image.mask & image.valid_mask & bin_mask
        if not mask.any():
            continue
        try:
            seen = sample_image_grasps(
                image, config.grasps_per_image, label_rng, mask=mask,
                max_approach_angle_deg=config.max_approach_angle_deg, margin_px=config.margin_px,
            )  # fmt: skip
        except DepthError:
            continue
        if len(seen) == 0:
            continue
        labels = compute_heap_labels(
            scene, seen.transformed(T_world_camera, "world"), config, label_rng,
            camera_origin=T_world_camera[:3, 3],
        )  # fmt: skip
        centroids, radii = compute_segment_stats_at(image, image.mask, bin_mask, seen.pixels)
        footprint = compute_footprint_field(image, mask, seen, config, footprint_rng)
        n = len(seen)
        counts["grasps"] += n
        counts["touched"] += int(np.sum(labels.touched >= 0))
        counts["straddle"] += int(labels.straddle.sum())
        counts["collision"] += int(labels.collision.sum())
        counts["sealed"] += int(labels.sealed.sum())
        parts.append(
            {
                **compute_image_fields(image, seen, centroids, radii, config, footprint),
                "robust_suction_wrench_resistance": labels.rwr,
                "seal": labels.sealed.astype(np.uint8),
                "obj_labels": members[labels.object_index],
                "pose_labels": np.full(n, task.index, np.int32),
                "image_labels": np.full(n, task.index * config.images_per_heap + k, np.int32),
                "grasp_labels": np.arange(n, dtype=np.int32),
            }
        )
    if parts:
        arrays = {f: np.concatenate([p[f] for p in parts]).astype(FIELD_DTYPES[f]) for f in fields}
    else:
        arrays = _empty_arrays(config)
    rwr = arrays["robust_suction_wrench_resistance"]
    stats = {
        "status": "ok",
        "role": task.role,
        "objects": len(objects),
        "objects_in_bin": int(compute_poses_in_bin(objects, poses, bin_config).sum()),
        **counts,
        "rwr_hist": np.histogram(rwr[arrays["seal"] > 0], bins=10, range=(0.0, 1.0))[0].tolist(),
        "datapoints": int(len(rwr)),
    }
    return arrays, stats


def run_heap_task(specs, task: HeapTask, config, out_dir) -> dict:
    """Load a heap's objects (skipping any that fail, named in the entry), compute the heap and
    returns ``(entry, arrays)``: its manifest entry so far and its datapoints (None when no
    object loads); :func:`suctionkit.dataset.generate.run_task` writes the shard."""
    from suctionkit.dataset.generate import _load_cached
    from suctionkit.errors import MeshError

    objects, members, skipped = [], [], {}
    for index, spec in zip(task.members, specs):
        try:
            objects.append(_load_cached(spec))
            members.append(index)
        except MeshError as exc:
            skipped[spec.name] = str(exc)
    entry = {"task": task.index, "heap": task.name, "members": [s.name for s in specs]}
    if skipped:
        entry["skipped_members"] = skipped
    if not objects:
        return {
            **entry,
            "status": "skipped",
            "reason": "no object of the heap loads",
            "count": 0,
        }, None
    arrays, stats = compute_heap_task(objects, members, task, config)
    return {**entry, **stats}, arrays
