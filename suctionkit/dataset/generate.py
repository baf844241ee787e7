"""Dex-Net 3.0 dataset generation (paper Sec. V-C and supplement Sec. V).

For every (object, stable pose) task:

1. the object's grasps: ``grasps_per_object`` points drawn uniformly on the surface, approached
   along the inward normal (the same grasps for every pose of the object);
2. their labels in that pose: the nominal seal and the robust wrench resistance over J perturbed
   samples, with gravity along the pose (the paper's perturbation model, 1 kg target mass);
3. ``images_per_pose`` depth images: the object in that pose at a random planar pose on the
   table, seen by a camera from the paper's distribution, rendered by ray casting;
4. (``grasp_source="mesh"``, the paper's) the grasps seen in each image: the target projects
   inside the image on the object and is not occluded (the rendered depth at its pixel is its
   own), and the approach is within ``max_approach_angle_deg`` of the optical axis; each gets
   a 96 -> 32 px thumbnail rotated so that the approach points down the middle column, and its
   pose row.
   With ``grasp_source="image"``, steps 1-2 and 4 are replaced by each image's own grasps,
   drawn the way the image planners draw candidates, labelled on the true mesh in that image's
   pose (:func:`compute_image_grasps`).

Each task draws from its own seed sequence ``(seed, object name, pose)``, so the bytes of the
dataset do not depend on the number of workers, the order tasks finish in, or the backend.
A task writes one shard atomically, then the driver appends a line to ``manifest.jsonl``; a
killed run resumes from the manifest. When every task is done, the shards are packed in task
order into the authors' layout (:mod:`suctionkit.dataset.layout`) with image-wise and
object-wise splits, and a dataset card.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from suctionkit.config import ConfigMixin
from suctionkit.constants import DEFAULT_TARGET_MASS
from suctionkit.dataset.layout import (
    CONFIG_NAME,
    DEFAULT_DATAPOINTS_PER_FILE,
    HAND_POSE_COLUMNS,
    NPZ_KEY,
    TENSORS_DIR,
    DatasetError,
    describe_field,
    save_json,
    save_npz,
    save_split,
    tensor_path,
    write_bytes_atomic,
)
from suctionkit.errors import ConfigError, MeshError

log = logging.getLogger(__name__)

SHARDS_DIR = "shards"
MANIFEST_NAME = "manifest.jsonl"
FIELDS = (
    "depth_ims_tf_table",
    "hand_poses",
    "robust_suction_wrench_resistance",
    "seal",
    "obj_labels",
    "pose_labels",
    "image_labels",
    "grasp_labels",
    "centroid_distance_m",
    "visible_radius_m",
)
"""Fields of every datapoint, in the order they are written. Two optional GQ-CNN pose inputs are
ours, not the authors': ``centroid_distance_m``, the distance from the grasp point to the
centroid of the object's visible points in the same image (camera frame, from the image's
depth), and ``visible_radius_m``, the root-mean-square distance of those points to their
centroid (how large the object looks, a cue to its mass)."""
FIELD_DTYPES = {
    "depth_ims_tf_table": np.float32,
    "hand_poses": np.float32,
    "robust_suction_wrench_resistance": np.float32,
    "seal": np.uint8,
    "obj_labels": np.int32,
    "pose_labels": np.int32,
    "image_labels": np.int32,
    "grasp_labels": np.int32,
    "centroid_distance_m": np.float32,
    "visible_radius_m": np.float32,
    "footprint_rms_m": np.float32,
}
LABEL_THRESHOLD = 0.2
"""Default binary label stored in a dataset: seal and robust wrench resistance > 0.2.

The paper's text thresholds at 0.5; the authors' released GQCNN-3.0 training configuration uses
0.2, and it stays the stored default. The label is a training-time choice (``suctionkit train
--threshold``); the continuous value is always stored. With the paper's cup at J = 10, 0.2 sat in
the trough of the sealed grasps' bimodal RWR distribution. With the calibrated cup and J = 25
(the current defaults) the distribution on the ``dexnet3`` preset is still bimodal but with a
heavy upper mode, its trough lies between 0.1 and 0.4, and the shipped models retrained in
issue 16 use 0.3 (``docs/dataset.md``, "Labels and the threshold"; the card's histogram in
``docs/results/datasets.json``). Both were chosen on the preset's training and validation
objects, never on test objects.
"""
STREAM_GRASPS = 1
STREAM_LABELS = 2
STREAM_IMAGES = 3
STREAM_FOOTPRINT = 4
OPTIONAL_FIELDS = ("footprint_rms_m",)
"""Fields a config asks for (``DatasetConfig.footprint_input``), stored after :data:`FIELDS`:
``footprint_rms_m``, the GQ-CNN pose input of that name
(:func:`suctionkit.planarity.compute_footprint_input`)."""
NOISE_MODELS = ("none", "paper", "carmine", "gp")
"""``DatasetConfig.noise`` values: none, the paper's training noise, or a sensor preset."""
GRASP_SOURCES = ("mesh", "image")
SCENES = ("single", "heap")
GRASP_SOURCE_NOTES = {
    "mesh": "the paper's: surface points of the mesh, approached along the mesh normal",
    "image": "each image's own, drawn as the image planners draw candidates (noisy depth, "
    "image normals), labelled on the true mesh",
}


DEFAULT_NUM_ROBUST_SAMPLES = 25
"""J of the dataset's labels (see ``DatasetConfig.num_robust_samples``)."""


@dataclass(frozen=True)
class DatasetConfig(ConfigMixin):
    """Settings of a generation run (all of them go into ``config.json``; resume must match).

    Attributes
    ----------
    grasps_per_object : int
        Surface grasps per object (the paper: about 375k grasps over 1,500 objects, 250 each).
    stable_poses : int
        Most probable stable poses used per object.
    images_per_pose : int
        Rendered images per stable pose (K).
    num_robust_samples : int
        J perturbed samples per grasp for the robust wrench resistance. 25, not the authors'
        10: with the shipped contact model and the 0.3 threshold, two independent draws of the
        label disagree on 8.9 % of the grasps either labels positive at J = 10, 5.5 % at 25 and
        5.2 % at 50, for 0.15, 0.35 and 0.68 ms per grasp (``python
        scripts/label_repeatability.py --samples 10,25,50 --objects 12 --threshold 0.3``, 3,000
        grasps on seed-2 validation objects, ``docs/results/label_repeatability.json``; with the
        first calibration's model at 0.2 it was 17.5, 11.6 and 8.9 %); 25 keeps generation above
        2,000 datapoints/s (2,179 for ``dexnet3-image``, README).
    target_mass_kg : float or "object"
        Mass whose weight is the target wrench: ``"object"`` (default), each object's own mass,
        the calibrated contact model's target (``suctionkit.constants.DEFAULT_TARGET_MASS``);
        the authors' code uses 1 kg.
    max_approach_angle_deg : float
        Largest angle between approach and optical axis of a datapoint; the image planners sample
        candidates within the same limit.
    occlusion_tolerance_m : float
        A grasp is seen if the rendered depth at its pixel is within this of its own depth.
    margin_px : int
        Grasp pixels closer than this to the image border are skipped.
    crop_px, out_px : int
        Thumbnail crop and output size (GQCNN-3.0: 96 -> 32).
    camera : str
        Camera intrinsics preset (``"primesense"``: fx = fy = 525, 640 x 480).
    camera_radius_m, camera_polar_rad : (2,) float
        The paper's camera distribution (supplement Sec. V).
    planar_range_m : float
        Half-width of the square of planar object positions (the paper: 0.1 m).
    noise : str
        ``"none"`` (default: the authors add noise while training), ``"paper"``: the paper's
        Gamma and correlated Gaussian noise (Appendix V) applied to each rendered image, with the
        coarse noise grid spaced 12 px so that it matches the authors' thumbnail-space noise, or
        a sensor preset of :data:`suctionkit.sensor.DEPTH_NOISE_PRESETS` (``"carmine"``, the
        evaluation's sensor, or ``"gp"``).
    grasp_source : str
        Where a datapoint's grasp comes from. ``"mesh"`` (the paper's): the object's surface
        grasps with their mesh normals, shared by every image of the object. ``"image"``: each
        rendered (noisy) image's own grasps, drawn the way the image planners draw their
        candidates (:func:`suctionkit.candidates.sample_image_grasps`: uniform over object
        pixels, point deprojected from the noisy depth, approach along the image's estimated
        normal), then labelled on the true mesh in the image's true pose where the tool moving
        along the approach would touch it (:func:`project_along_approach`). Training then sees
        exactly the grasps the policy will score.
    grasps_per_image : int
        Grasps drawn per image when ``grasp_source="image"`` (fewer when fewer pixels qualify).
    label_threshold : float
        Default binary threshold stored for training (see :data:`LABEL_THRESHOLD`).
    datapoints_per_file : int
        Datapoints per packed tensor file.
    scene : str
        ``"single"`` (the paper's: one object on the table per task) or ``"heap"``: each task
        is a heap of objects settled in a bin (:mod:`suctionkit.dataset.heap`), seen by the
        bin's camera; grasps are drawn from each image over the whole heap as the image
        planners draw them and labelled on the object they touch (needs
        ``grasp_source="image"``).
    heaps : int
        Heaps (tasks) of a ``"heap"`` dataset.
    objects_per_heap : int
        Most objects in a heap (K); ``min_objects_per_heap`` the fewest (None: K). Each heap
        draws its count uniformly between them, so the data holds the partly cleared heaps a
        bin-picking run sees.
    min_objects_per_heap : int or None
    images_per_heap : int
        Rendered images per heap (a camera and sensor noise each).
    bin : dict, optional
        The bin (:class:`suctionkit.heap.BinConfig` as a dict); None: its defaults (the bin
        protocol's).
    contact_model : dict, optional
        A whole contact model (:class:`suctionkit.contact.model.ContactModel` as its dict; the
        CLI's ``--contact-model FILE``): its cup, perturbations, target mass (``"object"`` is
        each object's own) and J label the grasps. It cannot be combined with a non-default
        ``num_robust_samples`` or ``target_mass_kg``. None: the contact model's defaults.
    seal_contact_model : dict, optional
        A second contact model (the CLI's ``--seal-contact-model FILE``) whose cup must seal as
        well: the stored ``seal`` is then the labelling model's nominal seal *and* this model's
        cup's (:func:`compute_label_seal`). Only its cup is read. It draws nothing from the
        label stream, so every other field is the dataset it would be without it. None: the
        labelling model's seal alone.
    footprint_input : bool
        Also store ``footprint_rms_m``, the cup footprint's planarity (RMS from the approach
        plane, capped at 5 mm; :func:`suctionkit.planarity.compute_footprint_input`) of each
        grasp, read off the image the thumbnail is cut from. An image without noise (``noise``
        ``"none"``, the presets') is read with one draw of the evaluation sensor's noise
        (:data:`suctionkit.sensor.DEFAULT_DEPTH_NOISE_PRESET`) from a stream of its own, as the
        planners see it, so every other field is the dataset it would be without it. False:
        not stored (and not in the config record, as before it existed).
    seed : int
    """

    grasps_per_object: int = 250
    stable_poses: int = 5
    images_per_pose: int = 5
    num_robust_samples: int = DEFAULT_NUM_ROBUST_SAMPLES
    target_mass_kg: float | str = DEFAULT_TARGET_MASS
    max_approach_angle_deg: float = 30.0
    occlusion_tolerance_m: float = 0.003
    margin_px: int = 8
    crop_px: int = 96
    out_px: int = 32
    camera: str = "primesense"
    camera_radius_m: tuple = (0.5, 0.7)
    camera_polar_rad: tuple = (0.01 * np.pi, 0.1 * np.pi)
    planar_range_m: float = 0.1
    noise: str = "none"
    grasp_source: str = "mesh"
    grasps_per_image: int = 60
    label_threshold: float = LABEL_THRESHOLD
    datapoints_per_file: int = DEFAULT_DATAPOINTS_PER_FILE
    seed: int = 0
    contact_model: dict | None = None
    seal_contact_model: dict | None = None
    footprint_input: bool = False
    scene: str = "single"
    heaps: int = 100
    objects_per_heap: int = 6
    min_objects_per_heap: int | None = None
    images_per_heap: int = 10
    bin: dict | None = None

    def __post_init__(self) -> None:
        for name in (
            "grasps_per_object",
            "stable_poses",
            "images_per_pose",
            "num_robust_samples",
            "datapoints_per_file",
            "grasps_per_image",
            "heaps",
            "objects_per_heap",
            "images_per_heap",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ConfigError(f"DatasetConfig.{name}={value!r} must be a positive integer")
        if self.scene not in SCENES:
            raise ConfigError(
                f"DatasetConfig.scene={self.scene!r}: use 'single' (one object per image) or "
                "'heap' (objects settled in a bin)"
            )
        low = self.min_objects_per_heap
        if low is not None and (
            isinstance(low, bool) or int(low) != low or not 1 <= low <= self.objects_per_heap
        ):
            raise ConfigError(
                f"DatasetConfig.min_objects_per_heap={low!r} must be an integer in "
                f"[1, objects_per_heap={self.objects_per_heap}] or None"
            )
        if self.scene == "heap" and self.grasp_source != "image":
            raise ConfigError(
                f"DatasetConfig.scene='heap' draws each image's grasps over the heap; it needs "
                f"grasp_source='image', got {self.grasp_source!r}"
            )
        if self.bin is not None:
            from suctionkit.heap import BinConfig

            object.__setattr__(self, "bin", BinConfig.from_dict(self.bin).to_dict())
        if not 0.0 <= self.max_approach_angle_deg <= 90.0:
            raise ConfigError(
                f"DatasetConfig.max_approach_angle_deg={self.max_approach_angle_deg!r} "
                "must be in [0, 90]"
            )
        if not 0.0 <= self.label_threshold < 1.0:
            raise ConfigError(
                f"DatasetConfig.label_threshold={self.label_threshold!r} must be in [0, 1)"
            )
        mass = self.target_mass_kg
        if mass != "object" and (
            isinstance(mass, (bool, str)) or not 0 < float(mass) < float("inf")
        ):
            raise ConfigError(
                f"DatasetConfig.target_mass_kg={mass!r} must be a positive number of kilograms "
                "or 'object' (each object's own mass)"
            )
        if self.camera != "primesense":
            raise ConfigError(f"DatasetConfig.camera={self.camera!r}: known presets: primesense")
        if self.noise not in NOISE_MODELS:
            raise ConfigError(
                f"DatasetConfig.noise={self.noise!r}: use one of {', '.join(NOISE_MODELS)}"
            )
        if self.grasp_source not in GRASP_SOURCES:
            raise ConfigError(
                f"DatasetConfig.grasp_source={self.grasp_source!r}: use 'mesh' (the paper's "
                "surface grasps) or 'image' (each image's own grasps, as the planners draw them)"
            )
        if self.contact_model is not None:
            from suctionkit.contact.model import ContactModel

            model = ContactModel.from_dict(self.contact_model)  # raises on unknown keys
            clash = [
                name
                for name, default in (
                    ("num_robust_samples", DEFAULT_NUM_ROBUST_SAMPLES),
                    ("target_mass_kg", DEFAULT_TARGET_MASS),
                )
                if getattr(self, name) != default
            ]
            if clash:
                raise ConfigError(
                    f"DatasetConfig: contact_model sets {clash} already; give either the "
                    "contact model or these fields"
                )
            object.__setattr__(self, "contact_model", model.to_dict())
        if self.seal_contact_model is not None:
            from suctionkit.contact.model import ContactModel

            model = ContactModel.from_dict(self.seal_contact_model)  # raises on unknown keys
            object.__setattr__(self, "seal_contact_model", model.to_dict())
        object.__setattr__(self, "camera_radius_m", tuple(float(x) for x in self.camera_radius_m))
        object.__setattr__(self, "camera_polar_rad", tuple(float(x) for x in self.camera_polar_rad))

    def to_dict(self) -> dict:
        data = super().to_dict()
        data["camera_radius_m"] = list(self.camera_radius_m)
        data["camera_polar_rad"] = list(self.camera_polar_rad)
        if self.scene == "single":  # a single-object run's record (and resume) as before heaps
            for name in HEAP_FIELDS:
                data.pop(name)
        if self.seal_contact_model is None:  # the record (and resume) of a one-seal run as before
            data.pop("seal_contact_model")
        if not self.footprint_input:  # likewise for a run without the footprint field
            data.pop("footprint_input")
        return data


HEAP_FIELDS = (
    "scene",
    "heaps",
    "objects_per_heap",
    "min_objects_per_heap",
    "images_per_heap",
    "bin",
)
"""``DatasetConfig`` fields of heap scenes, left out of a single-object run's record."""


# --------------------------------------------------------------------------------------------
# Seeds and tasks
# --------------------------------------------------------------------------------------------


def compute_name_key(name: str) -> int:
    """A 63-bit integer from an object name, stable across processes and Python versions."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little") >> 1


def task_rng(seed: int, name: str, *stream: int) -> np.random.Generator:
    """The generator of one object's stream (grasps) or one task's (labels, images)."""
    sequence = np.random.SeedSequence([int(seed), compute_name_key(name), *stream])
    return np.random.default_rng(sequence)


@dataclass(frozen=True)
class Task:
    """One (object, stable pose) unit of work."""

    index: int
    object_index: int
    pose_index: int
    name: str

    @property
    def shard_name(self) -> str:
        return f"task_{self.index:06d}.npz"


def plan_tasks(names: Sequence[str], stable_poses: int) -> list[Task]:
    """Tasks in object-major order: object ``i`` pose ``p`` is task ``i * P + p``."""
    return [
        Task(i * stable_poses + p, i, p, name)
        for i, name in enumerate(names)
        for p in range(stable_poses)
    ]


# --------------------------------------------------------------------------------------------
# One task
# --------------------------------------------------------------------------------------------


def dataset_fields(config: DatasetConfig) -> tuple[str, ...]:
    """The fields a dataset of ``config`` stores: :data:`FIELDS`, then the optional ones it asks
    for (:data:`OPTIONAL_FIELDS`)."""
    return FIELDS + (("footprint_rms_m",) if config.footprint_input else ())


def compute_footprint_field(image, mask, grasps_camera, config: DatasetConfig, rng):
    """``footprint_rms_m`` (N,) of camera-frame grasps in one image (``None`` unless
    ``config.footprint_input``): the footprint planarity of the points of ``mask`` (H, W) bool,
    read off ``image`` as it is when it carries noise, else off a copy with one draw of the
    evaluation sensor's noise from ``rng`` (drawn only here)."""
    if not config.footprint_input:
        return None
    from suctionkit.planarity import compute_footprint_input

    depth = image.depth_m
    if config.noise == "none":
        from suctionkit.noise import apply_depth_noise
        from suctionkit.sensor import DEFAULT_DEPTH_NOISE_PRESET, create_depth_noise

        depth = apply_depth_noise(depth, rng, create_depth_noise(DEFAULT_DEPTH_NOISE_PRESET))
    keep = mask & np.isfinite(depth) & (depth > 0)
    rows, cols = np.nonzero(keep)
    pixels = np.stack([cols, rows], axis=1).astype(np.float64)
    cloud = image.intrinsics.deproject(pixels, depth[rows, cols])
    return compute_footprint_input(cloud, grasps_camera.points, grasps_camera.approaches)


def _empty_arrays(config: DatasetConfig) -> dict[str, np.ndarray]:
    out = {}
    for name in dataset_fields(config):
        shape = {
            "depth_ims_tf_table": (0, config.out_px, config.out_px, 1),
            "hand_poses": (0, 7),
        }.get(name, (0,))
        out[name] = np.zeros(shape, dtype=FIELD_DTYPES[name])
    return out


def compute_robust_arguments(obj, config: DatasetConfig) -> dict:
    """Keyword arguments of :func:`compute_robustness` for ``obj`` under ``config``: J and the
    target mass, and with a ``contact_model`` its cup and perturbations as well."""
    if config.contact_model is None:
        mass = config.target_mass_kg
        mass = float(obj.mass_kg) if mass == "object" else float(mass)
        return {"num_samples": config.num_robust_samples, "mass_kg": mass}
    from suctionkit.contact.model import ContactModel

    model = ContactModel.from_dict(config.contact_model)
    return {
        "cup": model.cup,
        "perturbations": model.perturbations,
        "num_samples": model.num_samples,
        "mass_kg": model.target_mass_kg(obj),
    }


def compute_label_seal(obj, grasps_object, result, config: DatasetConfig) -> np.ndarray:
    """The stored ``seal`` of grasps labelled by ``compute_robustness``: its nominal seal of
    valid grasps, and with ``config.seal_contact_model`` also that model's cup's seal of the
    same object-frame grasps (roll 0, deterministic: no draw from any stream).

    >>> from suctionkit.mesh import create_box
    >>> from suctionkit.grasp import SuctionGrasps
    >>> from suctionkit.contact.robust import compute_robustness
    >>> box = create_box((0.1, 0.1, 0.05))
    >>> g = SuctionGrasps.from_arrays([[0, 0, 0.025], [0.049, 0, 0.025]], [[0, 0, -1]] * 2)
    >>> r = compute_robustness(box, g, num_samples=4, mass_kg=0.1)
    >>> compute_label_seal(box, g, r, DatasetConfig()).tolist()
    [True, False]
    """
    sealed = result.nominal_sealed & result.valid
    if config.seal_contact_model is None:
        return sealed
    from suctionkit.contact.model import ContactModel
    from suctionkit.contact.seal import compute_seal

    cup = ContactModel.from_dict(config.seal_contact_model).cup
    return sealed & compute_seal(obj, grasps_object, cup).sealed


def compute_object_grasps(obj, config: DatasetConfig):
    """The object's surface grasps (the same for every pose), from its own seed stream."""
    from suctionkit.contact.sampling import sample_surface_grasps

    rng = task_rng(config.seed, obj.name, STREAM_GRASPS)
    return sample_surface_grasps(obj, config.grasps_per_object, rng)


def compute_pose_labels(obj, grasps, pose_index: int, config: DatasetConfig):
    """Seal and robust wrench resistance of the object's grasps in one stable pose."""
    from suctionkit.contact.robust import compute_robustness

    rng = task_rng(config.seed, obj.name, STREAM_LABELS, pose_index)
    result = compute_robustness(
        obj,
        grasps,
        rng=rng,
        T_world_object=obj.stable_poses[pose_index],
        **compute_robust_arguments(obj, config),
    )
    return result.quality.astype(np.float32), compute_label_seal(obj, grasps, result, config)


def compute_visible_grasps(grasps_object, T_camera_object, depth, intrinsics, config):
    """Which grasps one image sees, and their camera-frame batch with pixels.

    Returns
    -------
    keep : (M,) int64
        Indices of the seen grasps.
    grasps_camera : SuctionGrasps
        The seen grasps in the ``"camera"`` frame with ``pixels`` (u, v).
    """
    from suctionkit.geometry import transform_points, transform_vectors
    from suctionkit.grasp import SuctionGrasps

    p = transform_points(T_camera_object, grasps_object.points)
    v = transform_vectors(T_camera_object, grasps_object.approaches)
    in_front = p[:, 2] > 1e-3
    uv = intrinsics.project(np.where(in_front[:, None], p, [0.0, 0.0, 1.0]))
    H, W = depth.depth_m.shape
    m = config.margin_px
    cols, rows = np.rint(uv[:, 0]).astype(np.int64), np.rint(uv[:, 1]).astype(np.int64)
    inside = in_front & (cols >= m) & (cols < W - m) & (rows >= m) & (rows < H - m)
    rows_c, cols_c = np.clip(rows, 0, H - 1), np.clip(cols, 0, W - 1)
    seen_depth = depth.depth_m[rows_c, cols_c]
    on_object = depth.mask[rows_c, cols_c] if depth.mask is not None else np.ones(len(p), bool)
    unoccluded = np.abs(seen_depth - p[:, 2]) <= config.occlusion_tolerance_m
    cos_limit = np.cos(np.deg2rad(config.max_approach_angle_deg))
    facing = v[:, 2] >= cos_limit - 1e-12
    keep = np.flatnonzero(inside & on_object & unoccluded & facing)
    batch = SuctionGrasps(points=p[keep], approaches=v[keep], frame="camera", pixels=uv[keep])
    return keep, batch


def _noise_model(config: DatasetConfig):
    if config.noise == "none":
        return None
    if config.noise == "paper":
        from suctionkit.noise import DepthNoise

        return DepthNoise(gp_rescale_factor=12.0)
    from suctionkit.sensor import create_depth_noise

    return create_depth_noise(config.noise)


CONTACT_SEARCH_M = (0.05, 0.02)
"""How far before and beyond a grasp's point :func:`project_along_approach` looks for the
surface: the judge's standoff and contact search (``evaluation.sim.JudgeConfig``)."""


def project_along_approach(obj, grasps):
    """Object-frame grasps moved along their approach onto the mesh, as a tool executes them.

    A grasp drawn from a noisy image lies a few millimetres off the true surface (the sensor's
    error), more than the contact model's surface tolerance. The tool moves along the approach
    until it touches, so the label belongs to the first surface point on that line, searched
    from ``CONTACT_SEARCH_M[0]`` before the point to ``CONTACT_SEARCH_M[1]`` beyond it. A grasp
    whose line misses the object keeps its point (and is labelled invalid).
    """
    import open3d as o3d

    from suctionkit.grasp import SuctionGrasps

    before, beyond = CONTACT_SEARCH_M
    v = grasps.approaches / np.linalg.norm(grasps.approaches, axis=1, keepdims=True)
    origins = grasps.points - before * v
    rays = np.concatenate([origins, v], axis=1).astype(np.float32)
    t = obj.raycasting_scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)
    hit = np.isfinite(t) & (t <= before + beyond)
    points = np.where(hit[:, None], origins + t[:, None] * v, grasps.points)
    return SuctionGrasps(points, grasps.approaches, grasps.frame, pixels=grasps.pixels)


def compute_visible_stats(image) -> tuple[np.ndarray, float]:
    """(3,) camera-frame centroid of the object's visible points (its mask's pixels with valid
    depth, deprojected) and their RMS distance to it (m): the planners' ``compute_object_cloud``
    ``centroid`` and ``radius``."""
    from suctionkit.segmentation import compute_rms_radius

    mask = image.valid_mask if image.mask is None else image.mask & image.valid_mask
    rows, cols = np.nonzero(mask)
    pixels = np.stack([cols, rows], axis=1).astype(np.float64)
    points = image.intrinsics.deproject(pixels, image.depth_m[rows, cols])
    centroid = points.mean(axis=0)
    return centroid, compute_rms_radius(points, centroid)


def compute_image_grasps(obj, image, T_world_object, T_camera_object, config: DatasetConfig, rng):
    """``grasp_source="image"``: one image's grasps, drawn as the image planners draw them, and
    their labels on the true mesh in the image's true pose.

    Returns
    -------
    grasps_camera : SuctionGrasps
        Camera frame, with ``pixels``.
    rwr : (M,) float32
    sealed : (M,) bool
    """
    from suctionkit.candidates import sample_image_grasps
    from suctionkit.contact.robust import compute_robustness
    from suctionkit.errors import DepthError
    from suctionkit.geometry import invert_transform

    try:
        seen = sample_image_grasps(
            image,
            config.grasps_per_image,
            rng,
            max_approach_angle_deg=config.max_approach_angle_deg,
            margin_px=config.margin_px,
        )
    except DepthError:  # the object is out of view or hidden
        seen = None
    if seen is None or len(seen) == 0:
        return None, np.zeros(0, np.float32), np.zeros(0, bool)
    grasps_object = project_along_approach(
        obj, seen.transformed(invert_transform(T_camera_object), "object")
    )
    result = compute_robustness(
        obj,
        grasps_object,
        rng=rng,
        T_world_object=T_world_object,
        **compute_robust_arguments(obj, config),
    )
    sealed = compute_label_seal(obj, grasps_object, result, config)
    return seen, result.quality.astype(np.float32), sealed


def compute_image_fields(
    image, seen, centroids, radii, config: DatasetConfig, footprint=None
) -> dict[str, np.ndarray]:
    """The image-side fields of one image's datapoints: thumbnails, pose rows, the distance to
    the visible centroid and the visible radius.

    Parameters
    ----------
    image : DepthImage
    seen : SuctionGrasps
        Camera frame, with ``pixels``.
    centroids : (3,) or (M, 3) float64
        The visible centroid (one object), or each grasp's object's (a heap).
    radii : float or (M,) float64
        The visible radius (one object), or each grasp's object's (a heap).
    config : DatasetConfig
    footprint : (M,) float64, optional
        ``footprint_rms_m`` (:func:`compute_footprint_field`), stored when given.
    """
    from suctionkit.thumbnail import compute_image_axes, compute_thumbnails

    intrinsics = image.intrinsics
    thumbs = compute_thumbnails(
        image, seen, crop_px=config.crop_px, out_px=config.out_px, intrinsics=intrinsics
    )
    axes = compute_image_axes(seen, intrinsics.fx, intrinsics.fy)
    approach_angle = np.arccos(np.clip(seen.approaches[:, 2], -1.0, 1.0))
    poses = np.stack(
        [
            seen.pixels[:, 1],
            seen.pixels[:, 0],
            seen.points[:, 2],
            np.arctan2(axes[:, 1], axes[:, 0]),
            approach_angle,
            axes[:, 0],
            axes[:, 1],
        ],
        axis=1,
    )
    fields = {
        "depth_ims_tf_table": thumbs[..., None],
        "hand_poses": poses.astype(np.float32),
        "centroid_distance_m": np.linalg.norm(seen.points - centroids, axis=1),
        "visible_radius_m": np.broadcast_to(np.asarray(radii, np.float64), (len(seen),)).copy(),
    }
    if footprint is not None:
        fields["footprint_rms_m"] = np.asarray(footprint, np.float64)
    return fields


@lru_cache(maxsize=1)
def _primesense():
    """One intrinsics object per process, so its pixel rays are computed once."""
    from suctionkit.camera import CameraIntrinsics

    return CameraIntrinsics.primesense()


def compute_task(obj, task: Task, config: DatasetConfig) -> tuple[dict[str, np.ndarray], dict]:
    """All datapoints of one (object, stable pose), and the task's statistics.

    Parameters
    ----------
    obj : ObjectModel
    task : Task
    config : DatasetConfig

    Returns
    -------
    arrays : dict of field -> (N, ...) array
        The fields of :data:`FIELDS`, with the dtypes of :data:`FIELD_DTYPES`.
    stats : dict
        Grasps, sealed grasps, images, datapoints, and the RWR of the object's grasps.
    """
    from suctionkit.camera import sample_camera_poses
    from suctionkit.geometry import invert_transform
    from suctionkit.render import render_depth
    from suctionkit.scene import create_scene, sample_object_pose

    if task.pose_index >= len(obj.stable_poses):
        return _empty_arrays(config), {"status": "no_pose", "stable_poses": len(obj.stable_poses)}
    intrinsics = _primesense()
    from_mesh = config.grasp_source == "mesh"
    if from_mesh:
        grasps = compute_object_grasps(obj, config)
        rwr, sealed = compute_pose_labels(obj, grasps, task.pose_index, config)
    else:
        label_rng = task_rng(config.seed, obj.name, STREAM_LABELS, task.pose_index)
        num_grasps, num_sealed, rwr_sealed = 0, 0, []
    rng = task_rng(config.seed, obj.name, STREAM_IMAGES, task.pose_index)
    noise = _noise_model(config)
    footprint_rng = task_rng(config.seed, obj.name, STREAM_FOOTPRINT, task.pose_index)
    fields = dataset_fields(config)
    parts: list[dict[str, np.ndarray]] = []
    for k in range(config.images_per_pose):
        T_world_object = sample_object_pose(obj, rng, config.planar_range_m, task.pose_index)
        T_world_camera = sample_camera_poses(
            1, rng, radius_m=config.camera_radius_m, polar_rad=config.camera_polar_rad
        )[0]
        scene = create_scene(obj, T_world_object)
        image = render_depth(scene, intrinsics, T_world_camera, compute_normals=False)
        if noise is not None:
            from suctionkit.noise import apply_depth_noise

            image = image.with_depth(apply_depth_noise(image.depth_m, rng, noise))
        T_camera_object = invert_transform(T_world_camera) @ T_world_object
        if from_mesh:
            keep, seen = compute_visible_grasps(grasps, T_camera_object, image, intrinsics, config)
            rwr_k, sealed_k = rwr[keep], sealed[keep]
        else:
            seen, rwr_k, sealed_k = compute_image_grasps(
                obj, image, T_world_object, T_camera_object, config, label_rng
            )
            keep = np.arange(len(rwr_k))
            num_grasps += len(keep)
            num_sealed += int(sealed_k.sum())
            rwr_sealed.append(rwr_k[sealed_k])
        if len(keep) == 0:
            continue
        n = len(keep)
        mask = image.valid_mask if image.mask is None else image.mask & image.valid_mask
        footprint = compute_footprint_field(image, mask, seen, config, footprint_rng)
        parts.append(
            {
                **compute_image_fields(
                    image, seen, *compute_visible_stats(image), config, footprint
                ),
                "robust_suction_wrench_resistance": rwr_k,
                "seal": sealed_k.astype(np.uint8),
                "obj_labels": np.full(n, task.object_index, np.int32),
                "pose_labels": np.full(n, task.index, np.int32),
                "image_labels": np.full(n, task.index * config.images_per_pose + k, np.int32),
                "grasp_labels": keep.astype(np.int32),
            }
        )
    if parts:
        arrays = {f: np.concatenate([p[f] for p in parts]).astype(FIELD_DTYPES[f]) for f in fields}
    else:
        arrays = _empty_arrays(config)
    if not from_mesh:
        rwr, sealed = np.concatenate(rwr_sealed or [np.zeros(0)]), None
    stats = {
        "status": "ok",
        "grasps": len(grasps) if from_mesh else num_grasps,
        "sealed": int(sealed.sum()) if from_mesh else num_sealed,
        "rwr_hist": np.histogram(rwr[sealed] if from_mesh else rwr, bins=10, range=(0.0, 1.0))[
            0
        ].tolist(),
        "datapoints": int(len(arrays["obj_labels"])),
        "stable_pose_probability": float(obj.stable_pose_probabilities[task.pose_index]),
    }
    return arrays, stats


# --------------------------------------------------------------------------------------------
# Workers
# --------------------------------------------------------------------------------------------


def task_specs(specs, task):
    """What :func:`run_task` takes for ``task``: its object's spec, or a heap's member specs."""
    members = getattr(task, "members", None)
    if members is not None:
        return tuple(specs[i] for i in members)
    return specs[task.object_index]


@lru_cache(maxsize=16)
def _load_cached(spec):
    return spec.load()


def run_task(spec, task: Task, config_dict: dict, out_dir: str) -> dict:
    """Compute one task and write its shard atomically; returns its manifest entry.

    Runs in a worker (process pool or Ray). A mesh that cannot be loaded gives a ``skipped``
    entry naming the reason, not an exception. A heap task (``scene="heap"``) takes the specs
    of its members (:func:`task_specs`).
    """
    config = DatasetConfig.from_dict(_config_from_json(config_dict))
    start, cpu_start = time.perf_counter(), time.process_time()
    if config.scene == "heap":
        from suctionkit.dataset.heap import run_heap_task

        entry, arrays = run_heap_task(spec, task, config, out_dir)
        if arrays is None:
            return entry
        stats = {}
    else:
        try:
            obj = _load_cached(spec)
        except MeshError as exc:
            return {**_entry(task), "status": "skipped", "reason": str(exc), "count": 0}
        arrays, stats = compute_task(obj, task, config)
        entry = _entry(task)
    shard = Path(out_dir) / SHARDS_DIR / task.shard_name
    save_npz(shard, arrays)
    return {
        **entry,
        **stats,
        "count": int(len(arrays["obj_labels"])),
        "shard": f"{SHARDS_DIR}/{task.shard_name}",
        "sha256": hashlib.sha256(shard.read_bytes()).hexdigest(),
        "seconds": round(time.perf_counter() - start, 4),
        "cpu_seconds": round(time.process_time() - cpu_start, 4),
        "worker_peak_mb": round(_peak_rss_mb(), 1),
    }


def _peak_rss_mb() -> float:
    try:
        import resource
    except ImportError:  # pragma: no cover - not on Windows
        return float("nan")
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _entry(task: Task) -> dict:
    return {"task": task.index, "object": task.name, "pose": task.pose_index}


def _config_from_json(data: dict) -> dict:
    data = dict(data)
    for key in ("camera_radius_m", "camera_polar_rad"):
        if key in data:
            data[key] = tuple(data[key])
    return data


def _run_local(specs, tasks, config_dict, out_dir, workers, on_result):
    if workers <= 1:
        for task in tasks:
            on_result(run_task(task_specs(specs, task), task, config_dict, out_dir))
        return
    import multiprocessing as mp

    ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
    args = [(task_specs(specs, t), t, config_dict, out_dir) for t in tasks]
    heap = config_dict.get("scene") == "heap"
    chunk = 1 if heap else max(1, int(config_dict.get("stable_poses", 1)))
    with ctx.Pool(workers, initializer=_init_worker) as pool:
        for entry in pool.imap_unordered(_run_task_star, args, chunksize=chunk):
            on_result(entry)


def _init_worker() -> None:
    """Pool initializer: one thread per worker, quiet Open3D, and exit with the parent (the
    forkserver, which exits with the generating process), so a killed run leaves no worker."""
    from suctionkit.workers import exit_with_parent

    exit_with_parent()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        import open3d as o3d

        o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    except Exception:  # pragma: no cover - open3d is a core dependency
        pass


def _run_task_star(args):
    return run_task(*args)


def _run_ray(specs, tasks, config_dict, out_dir, workers, address, on_result):
    from suctionkit.errors import require

    ray = require("ray", "ray")
    started = False
    if not ray.is_initialized():
        if address:
            kwargs = {"address": address}
        else:
            # A local runtime's workers see the driver's import path (specs defined in the
            # user's own modules then unpickle there); a cluster needs suctionkit installed.
            import sys

            path = os.pathsep.join(p for p in sys.path if p and os.path.isdir(p))
            kwargs = {
                "num_cpus": max(1, workers),
                "runtime_env": {"env_vars": {"PYTHONPATH": path, "OMP_NUM_THREADS": "1"}},
            }
        ray.init(include_dashboard=False, log_to_driver=False, logging_level="ERROR", **kwargs)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(run_task)
        refs = [remote.remote(task_specs(specs, t), t, config_dict, out_dir) for t in tasks]
        while refs:
            done, refs = ray.wait(refs, num_returns=1)
            for ref in done:
                on_result(ray.get(ref))
    finally:
        if started:
            ray.shutdown()


# --------------------------------------------------------------------------------------------
# The run: manifest, resume, packing
# --------------------------------------------------------------------------------------------


@dataclass
class GenerationSummary:
    """What a run did."""

    out_dir: Path
    num_datapoints: int
    positive_fraction: float
    seconds: float
    tasks_run: int
    tasks_skipped_resume: int
    skipped_objects: dict[str, str] = field(default_factory=dict)

    @property
    def datapoints_per_second(self) -> float:
        return self.num_datapoints / self.seconds if self.seconds > 0 else float("nan")


def read_manifest(path: Path) -> dict[int, dict]:
    """Finished tasks by index; a torn last line (a killed run) is ignored."""
    done: dict[int, dict] = {}
    if not path.exists():
        return done
    for line in path.read_text().splitlines():
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            continue
        done[int(entry["task"])] = entry
    return done


def _shard_ok(out_dir: Path, entry: dict) -> bool:
    if entry.get("status") != "ok":
        return entry.get("status") in ("no_pose", "skipped")
    shard = out_dir / entry.get("shard", "")
    if not shard.is_file():
        return False
    return hashlib.sha256(shard.read_bytes()).hexdigest() == entry.get("sha256")


def _fingerprint(config: DatasetConfig, specs) -> dict:
    return {
        "config": config.to_dict(),
        "objects": [{"name": s.name, "class": getattr(s, "object_class", "")} for s in specs],
    }


def _prepare(out_dir: Path, fingerprint: dict, resume: bool) -> None:
    config_path = out_dir / CONFIG_NAME
    if config_path.exists():
        try:
            existing = json.loads(config_path.read_text()).get("generation")
        except json.JSONDecodeError:
            existing = None
        if existing is None:
            raise DatasetError(
                f"{out_dir} holds a {CONFIG_NAME} that this generator did not write; "
                "choose an empty or new --out folder"
            )
        if not resume:
            raise DatasetError(
                f"{out_dir} already holds a dataset; pass --resume to continue it or choose "
                "another --out folder"
            )
        if existing != fingerprint:
            diff = sorted(
                k
                for k in set(existing["config"]) | set(fingerprint["config"])
                if existing["config"].get(k) != fingerprint["config"].get(k)
            )
            if existing["objects"] != fingerprint["objects"]:
                diff.append("objects")
            if existing.get("val_objects") != fingerprint.get("val_objects"):
                diff.append("val_objects")
            raise DatasetError(
                f"{out_dir} was made with another configuration (differs in {diff}); "
                "--resume only continues the same run. Choose another --out folder"
            )
    elif out_dir.exists() and any(out_dir.iterdir()):
        raise DatasetError(f"{out_dir} is not empty and is not a suctionkit dataset")
    (out_dir / SHARDS_DIR).mkdir(parents=True, exist_ok=True)
    for tmp in (out_dir / SHARDS_DIR).glob(".*.tmp"):
        tmp.unlink()
    if not config_path.exists():
        save_json(config_path, {"generation": fingerprint, "complete": False})


def generate_dataset(
    specs: Sequence,
    out_dir: str | Path,
    config: DatasetConfig = DatasetConfig(),
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    resume: bool = False,
    val_objects: Sequence[str] | None = None,
    progress: Callable[[int, int], None] | None = None,
    card_extra: dict | None = None,
    keep_shards: bool = False,
) -> GenerationSummary:
    """Generate a Dex-Net 3.0 dataset from object specs.

    Parameters
    ----------
    specs : sequence of object specs
        Each has ``name`` (unique), ``object_class`` and ``load() -> ObjectModel``; they must
        pickle (they travel to worker processes or Ray tasks).
    out_dir : path
        A new or empty folder, or (with ``resume``) a run of the same configuration.
    config : DatasetConfig
    workers : int
        Worker processes (local) or CPUs of a local Ray runtime.
    backend : ``"local"`` or ``"ray"``
    address : str, optional
        Ray cluster address; without it a local Ray runtime is started.
    resume : bool
        Skip tasks that the manifest lists with an intact shard.
    val_objects : sequence of str, optional
        Names of the objects that form the object-wise validation split; by default a seeded
        random 20 % of the objects.
    progress : callable(done, total), optional
    card_extra : dict, optional
        Entries for the dataset card (the command, the preset).
    keep_shards : bool
        Keep ``shards/`` after packing (they are removed by default; the manifest stays).

    Returns
    -------
    GenerationSummary
    """
    if backend not in ("local", "ray"):
        raise ConfigError(f"backend={backend!r} must be 'local' or 'ray'")
    if int(workers) != workers or workers < 1:
        raise ConfigError(f"workers={workers!r} must be a positive integer")
    specs = list(specs)
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise ConfigError(
            "object names must be unique; duplicates: "
            f"{sorted({n for n in names if names.count(n) > 1})}"
        )
    if not specs:
        raise DatasetError("no objects to generate a dataset from")
    out_dir = Path(out_dir)
    fingerprint = _fingerprint(config, specs)
    if config.scene == "heap":
        from suctionkit.dataset.heap import choose_val_objects, plan_heap_tasks

        # Heaps are drawn from one role's objects, so the validation objects fix the plan.
        val_objects = choose_val_objects(names, val_objects, config.seed)
        fingerprint["val_objects"] = sorted(val_objects)
        tasks = plan_heap_tasks(names, val_objects, config)
    else:
        tasks = plan_tasks(names, config.stable_poses)
    start = time.perf_counter()
    config_path = out_dir / CONFIG_NAME
    if resume and config_path.exists() and json.loads(config_path.read_text()).get("complete"):
        _prepare(out_dir, fingerprint, resume=True)
        data = json.loads(config_path.read_text())
        log.info("%s is already complete", out_dir)
        return GenerationSummary(
            out_dir, data["num_datapoints"], data["positive_fraction"], 0.0, 0, len(tasks),
            data.get("skipped_objects", {}),
        )  # fmt: skip
    _prepare(out_dir, fingerprint, resume)
    manifest_path = out_dir / MANIFEST_NAME
    done = {k: e for k, e in read_manifest(manifest_path).items() if _shard_ok(out_dir, e)}
    todo = [t for t in tasks if t.index not in done]
    total = len(tasks)
    if progress:
        progress(len(done), total)
    config_dict = config.to_dict()
    with open(manifest_path, "a") as manifest:

        def on_result(entry: dict) -> None:
            done[int(entry["task"])] = entry
            manifest.write(json.dumps(entry, sort_keys=True) + "\n")
            manifest.flush()
            os.fsync(manifest.fileno())
            if progress:
                progress(len(done), total)

        if backend == "local":
            _run_local(specs, todo, config_dict, str(out_dir), workers, on_result)
        else:
            _run_ray(specs, todo, config_dict, str(out_dir), workers, address, on_result)

    summary = pack_dataset(
        out_dir,
        specs,
        tasks,
        done,
        config,
        fingerprint,
        val_objects,
        card_extra,
        time.perf_counter() - start,
    )
    if not keep_shards:
        shutil.rmtree(out_dir / SHARDS_DIR, ignore_errors=True)
    summary.tasks_run = len(todo)
    summary.tasks_skipped_resume = total - len(todo)
    return summary


def pack_dataset(
    out_dir, specs, tasks, done, config, fingerprint, val_objects, card_extra, seconds
) -> GenerationSummary:
    """Pack finished shards, in task order, into the tensor layout with splits and a card."""
    out_dir = Path(out_dir)
    (out_dir / TENSORS_DIR).mkdir(exist_ok=True)
    for old in (out_dir / TENSORS_DIR).glob("*.npz"):
        old.unlink()
    dpf = config.datapoints_per_file
    fields = dataset_fields(config)
    buffer: dict[str, list[np.ndarray]] = {f: [] for f in fields}
    held = 0
    file_sizes: list[int] = []
    image_labels, obj_labels = [], []
    rwr_all, seal_all = [], []

    def flush(final: bool) -> None:
        nonlocal held
        while held >= dpf or (final and held > 0):
            merged = {f: np.concatenate(buffer[f]) for f in fields}
            take = min(dpf, held)
            k = len(file_sizes)
            for f in fields:
                save_npz(tensor_path(out_dir, f, k), {NPZ_KEY: merged[f][:take]})
                buffer[f] = [merged[f][take:]] if held > take else []
            file_sizes.append(take)
            held -= take

    skipped: dict[str, str] = {}
    for task in tasks:
        entry = done[task.index]
        skipped.update(entry.get("skipped_members", {}))
        if entry.get("status") == "skipped":
            skipped[task.name] = entry.get("reason", "")
            continue
        if entry.get("status") != "ok" or entry["count"] == 0:
            continue
        with np.load(out_dir / entry["shard"], allow_pickle=False) as shard:
            arrays = {f: shard[f] for f in fields}
        for f in fields:
            buffer[f].append(arrays[f])
        held += len(arrays["obj_labels"])
        image_labels.append(arrays["image_labels"])
        obj_labels.append(arrays["obj_labels"])
        rwr_all.append(arrays["robust_suction_wrench_resistance"])
        seal_all.append(arrays["seal"])
        flush(final=False)
    flush(final=True)

    image_labels = _concatenate(image_labels, np.int32)
    obj_labels = _concatenate(obj_labels, np.int32)
    rwr = _concatenate(rwr_all, np.float32)
    seal = _concatenate(seal_all, np.uint8).astype(bool)
    n = len(rwr)
    splits = compute_splits(
        image_labels, obj_labels, [s.name for s in specs], val_objects, config.seed
    )
    for name, (train, val) in splits.items():
        save_split(out_dir, name, train, val)
    stats = compute_label_stats(rwr, seal, config.label_threshold)
    example = _empty_arrays(config)
    objects = _object_table(specs, tasks, done, obj_labels, val_objects, splits, skipped)
    data = {
        "generation": fingerprint,
        "complete": True,
        "fields": {f: describe_field(example[f]) for f in fields},
        "datapoints_per_file": dpf,
        "file_sizes": file_sizes,
        "num_datapoints": int(n),
        "label_threshold": config.label_threshold,
        "positive_fraction": stats["positive_fraction"],
        "label_stats": stats,
        "hand_pose_columns": list(HAND_POSE_COLUMNS),
        "skipped_objects": skipped,
        "seconds": round(seconds, 2),
        "software": describe_software(),
        **({"card": card_extra} if card_extra else {}),
    }
    if config.scene == "heap":
        data["heap_stats"] = compute_heap_stats([done[t.index] for t in tasks])
    save_json(out_dir / "objects.json", {"objects": objects})
    save_json(out_dir / CONFIG_NAME, data)
    write_card(out_dir, data, objects)
    return GenerationSummary(out_dir, n, stats["positive_fraction"], seconds, 0, 0, skipped)


def _concatenate(parts: list[np.ndarray], dtype) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0, dtype)


def describe_software() -> dict:
    """The suctionkit version and, in a git checkout, its commit (with a dirty flag)."""
    import subprocess

    import suctionkit

    info = {"suctionkit": suctionkit.__version__}
    root = Path(suctionkit.__file__).resolve().parents[1]
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "suctionkit"],
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        info |= {"git_commit": commit, "git_dirty": bool(dirty)}
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def compute_splits(image_labels, obj_labels, names, val_objects, seed, val_fraction=0.2):
    """Image-wise and object-wise 80/20 splits of the datapoint indices.

    Image-wise: a seeded random 20 % of the images (all their datapoints) is validation.
    Object-wise: the named validation objects, or a seeded random 20 % of the objects.
    """
    rng = np.random.default_rng([int(seed), 80_20])
    images = np.unique(image_labels)
    val_images = rng.choice(images, size=int(round(val_fraction * len(images))), replace=False)
    is_val = np.isin(image_labels, val_images)
    splits = {"image_wise": (np.flatnonzero(~is_val), np.flatnonzero(is_val))}
    if val_objects is not None:
        unknown = sorted(set(val_objects) - set(names))
        if unknown:
            raise ConfigError(f"val_objects not among the objects: {unknown[:5]}")
        val_ids = np.array([i for i, n in enumerate(names) if n in set(val_objects)], np.int32)
    else:
        present = np.unique(obj_labels)
        val_ids = rng.choice(present, size=int(round(val_fraction * len(present))), replace=False)
    is_val = np.isin(obj_labels, val_ids)
    splits["object_wise"] = (np.flatnonzero(~is_val), np.flatnonzero(is_val))
    return splits


def compute_label_stats(rwr: np.ndarray, seal: np.ndarray, threshold: float) -> dict:
    """Positive fraction at the chosen and other thresholds, and the RWR histogram."""
    n = max(len(rwr), 1)
    thresholds = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
    return {
        "positive_fraction": float(np.sum(seal & (rwr > threshold)) / n),
        "seal_fraction": float(seal.sum() / n),
        "positive_fraction_at": {
            f"{t:.1f}": float(np.sum(seal & (rwr > t)) / n) for t in thresholds
        },
        "rwr_histogram_sealed": {
            "edges": np.linspace(0, 1, 11).round(2).tolist(),
            "counts": np.histogram(rwr[seal], bins=10, range=(0.0, 1.0))[0].tolist(),
        },
    }


def compute_heap_stats(entries) -> dict:
    """A heap run's totals: heaps, objects, grasps and why grasps were labelled 0."""
    ok = [e for e in entries if e.get("status") == "ok"]
    keys = ("grasps", "touched", "straddle", "collision", "sealed", "objects", "objects_in_bin")
    totals = {k: int(sum(e.get(k, 0) for e in ok)) for k in keys}
    grasps = max(totals["grasps"], 1)
    return {
        "heaps": len(ok),
        "heaps_by_role": {r: sum(e.get("role") == r for e in ok) for r in ("train", "val")},
        **totals,
        "touched_fraction": totals["touched"] / grasps,
        "straddle_fraction": totals["straddle"] / grasps,
        "collision_fraction": totals["collision"] / grasps,
    }


def _object_table(specs, tasks, done, obj_labels, val_objects, splits, skipped=None) -> list[dict]:
    counts = (
        np.bincount(obj_labels, minlength=len(specs))
        if len(obj_labels)
        else np.zeros(len(specs), np.int64)
    )
    val_names = set(val_objects or [])
    if val_objects is None:
        val_ids = set(np.unique(obj_labels[splits["object_wise"][1]]).tolist())
        val_names = {specs[i].name for i in val_ids}
    heap = bool(tasks) and hasattr(tasks[0], "members")
    by_object: dict[int, list[dict]] = {}
    for t in tasks:
        for i in t.members if heap else (t.object_index,):
            by_object.setdefault(i, []).append(done[t.index])
    table = []
    for i, spec in enumerate(specs):
        entries = by_object.get(i, [])
        if heap:
            reason = (skipped or {}).get(spec.name)
        else:
            failed = [e for e in entries if e.get("status") == "skipped"]
            reason = failed[0].get("reason", "") if failed else None
        table.append(
            {
                "label": i,
                "name": spec.name,
                "class": getattr(spec, "object_class", ""),
                "source": str(getattr(spec, "path", "")),
                "datapoints": int(counts[i]),
                ("heaps" if heap else "poses"): sum(e.get("status") == "ok" for e in entries),
                "split": "val" if spec.name in val_names else "train",
                **({"skipped": reason} if reason is not None else {}),
            }
        )
    return table


def _heap_card_rows(cfg: dict, stats: dict | None) -> list[str]:
    if cfg.get("scene", "single") != "heap" or stats is None:
        return []
    low = cfg["min_objects_per_heap"] or cfg["objects_per_heap"]
    g = max(stats["grasps"], 1)
    return [
        f"| scene | heaps of {low}-{cfg['objects_per_heap']} objects settled in a bin: "
        f"{stats['heaps']} heaps ({stats['heaps_by_role']['train']} of training objects, "
        f"{stats['heaps_by_role']['val']} of validation objects), {cfg['images_per_heap']} "
        "images each |",
        f"| grasps labelled 0 by the heap | lip on a neighbour or wall "
        f"{stats['straddle'] / g:.3f}, cup or shaft collides {stats['collision'] / g:.3f}, "
        f"approach meets no object {1 - stats['touched'] / g:.3f} |",
    ]


def write_card(out_dir: Path, data: dict, objects: list[dict]) -> None:
    """The dataset card ``README.md``: objects, counts, positive rate, configuration, command."""
    cfg = data["generation"]["config"]
    stats = data["label_stats"]
    card = data.get("card", {})
    classes: dict[str, int] = {}
    for o in objects:
        if "skipped" not in o:
            classes[o["class"] or "unclassified"] = classes.get(o["class"] or "unclassified", 0) + 1
    lines = [
        f"# Dex-Net 3.0 suction dataset: {card.get('preset') or out_dir.name}",
        "",
        "Written by suctionkit (`suctionkit dataset generate`) in the tensor layout of the Dex-Net",
        "authors (`tensors/<field>_<NNNNN>.npz`, key `arr_0`).",
        "",
        "## Made by",
        "",
        f"```\n{card.get('command', '(the Python API)')}\n```",
        "",
        "## Counts",
        "",
        "| | |",
        "|---|---|",
        f"| datapoints | {data['num_datapoints']:,} |",
        f"| objects used | {sum('skipped' not in o for o in objects)} "
        f"({', '.join(f'{k} {v}' for k, v in sorted(classes.items()))}) |",
        f"| objects skipped | {len(data['skipped_objects'])} |",
        f"| grasps | {GRASP_SOURCE_NOTES[cfg.get('grasp_source', 'mesh')]} |",
        *_heap_card_rows(cfg, data.get("heap_stats")),
        f"| files | {len(data['file_sizes'])} of up to {data['datapoints_per_file']} datapoints |",
        f"| seal fraction | {stats['seal_fraction']:.3f} |",
        f"| positive fraction (seal and RWR > {data['label_threshold']}) | "
        f"{stats['positive_fraction']:.3f} (paper: 0.118) |",
        f"| generation time | {data['seconds']:.0f} s |",
        f"| software | {', '.join(f'{k} {v}' for k, v in data.get('software', {}).items())} |",
        "",
        "Positive fraction at other thresholds (the binary label is a training-time choice):",
        "",
        "| threshold | " + " | ".join(stats["positive_fraction_at"]) + " |",
        "|---|" + "---|" * len(stats["positive_fraction_at"]),
        "| positive | "
        + " | ".join(f"{v:.3f}" for v in stats["positive_fraction_at"].values())
        + " |",
        "",
        "RWR histogram of sealed datapoints (bins of 0.1 from 0 to 1): "
        + ", ".join(str(c) for c in stats["rwr_histogram_sealed"]["counts"]),
        "",
        "## Fields",
        "",
    ]
    for name, spec in data["fields"].items():
        shape = [spec.get(k) for k in ("height", "width", "channels") if k in spec]
        lines.append(f"- `{name}`: {spec['dtype']}, per datapoint {tuple(shape) or 'scalar'}")
    lines += [
        "",
        "`hand_poses` columns: "
        + ", ".join(f"{i} `{c}`" for i, c in enumerate(data["hand_pose_columns"]))
        + ". gqcnn's suction pose input is columns 2 and 4.",
        "",
        "Splits: `splits/image_wise` (a random 20 % of the images is validation) and",
        "`splits/object_wise` (validation objects: "
        + (card.get("val_objects_rule") or "a random 20 % of the objects")
        + ").",
        "",
        "## Configuration",
        "",
        "```json",
        json.dumps(cfg, indent=2, sort_keys=True),
        "```",
        "",
        "## Objects",
        "",
        "| label | name | class | split | datapoints | source |",
        "|---|---|---|---|---|---|",
    ]
    for o in objects[:2000]:
        if "skipped" in o:
            continue
        lines.append(
            f"| {o['label']} | {o['name']} | {o['class']} | {o['split']} | "
            f"{o['datapoints']} | {o['source']} |"
        )
    files = card.get("skipped_files", [])
    if data["skipped_objects"] or files:
        lines += ["", "## Skipped objects", ""]
        lines += [f"- `{k}`: {v}" for k, v in sorted(data["skipped_objects"].items())]
        lines += [f"- `{f}`: {reason}" for f, reason in files]
    write_bytes_atomic(out_dir / "README.md", ("\n".join(lines) + "\n").encode())
