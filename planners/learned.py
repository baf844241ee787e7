"""Learned planners: a GQ-CNN (paper Sec. VI) with the cross-entropy method, and its dense,
fully convolutional form (Dex-Net 4.0 FC-GQ-CNN style).

``gqcnn`` / ``gqcnn_paper`` / ``gqcnn_adv`` / ``gqcnn_image`` / ``gqcnn_centroid``
    The cross-entropy method with the authors' replication settings: 250 seed grasps drawn
    uniformly over qualifying object pixels (approach = inward image normal, within
    ``max_approach_angle_deg`` of the optical axis), then 3 iterations of: keep the top 25 % by
    GQ-CNN quality, fit a Gaussian mixture (scikit-learn, components = 40 % of the elite set,
    covariance regulariser 0.01) to their pixels, standardised by the elite set's mean and
    standard deviation as the authors fit it, draw 50 pixels from it and map them back (those
    off the image or off the qualifying object pixels, the authors' segmask filter, are
    dropped; the approach is the image normal at the drawn pixel). The plan's candidates are
    the last iteration's grasps, and the best of them is chosen, as in the authors' policy.
    Our GMM is fitted on the grasp pixel ``(u, v)``; the approach and depth follow from the
    image there.
``gqcnn_heap`` / ``fc_gqcnn_heap``
    ``gqcnn`` and ``fc_gqcnn`` with the heap model ``gqcnn-heap`` (trained on the
    ``dexnet4-heap`` preset's bins).
``fc_gqcnn``
    One pass of the fully convolutional network per rotation bin scores every window of the
    object's crop at thumbnail resolution; each candidate (every ``grid_px``-th qualifying
    object pixel) takes the image features of the window nearest to its thumbnail in the bin
    nearest to its approach's image direction, and the pose stream uses its own depth and
    approach angle.

Qualities are the network's success probabilities. ``score`` runs the same computation on
given grasps (thumbnails from their projected pixels), so it reproduces the plan's qualities.
Running these planners needs the ``learn`` extra (torch); without it a clear ImportError names it.
"""

from __future__ import annotations

import logging
import os
import threading
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from planners.base import (
    Constraint,
    Observation,
    Planner,
    non_negative_int,
    positive_int,
    positive_real,
    real_in,
)
from suctionkit.grasp import SuctionGrasps

log = logging.getLogger(__name__)

PIXEL_DECIMALS = 4
"""Projected grasp pixels are rounded to 1e-4 px (and pose inputs to 1e-7) before they reach
the network, so that a grasp converted between frames (float rounding ~1e-12) scores exactly as
before the conversion."""
POSE_DECIMALS = 7
BATCH = 1024
"""Thumbnails per network call."""


ENSEMBLE_SEPARATOR = "+"
"""Joins checkpoints into an ensemble in a ``weights`` string (``weights=a+b+c``)."""


def _is_weights(v) -> bool:
    if v is None or isinstance(v, os.PathLike):
        return True
    if isinstance(v, str):
        return all(part.strip() for part in v.split(ENSEMBLE_SEPARATOR))
    if isinstance(v, (list, tuple)):
        return len(v) > 0 and all(
            isinstance(x, os.PathLike) or (isinstance(x, str) and x.strip()) for x in v
        )
    return False


def _weights_constraint() -> Constraint:
    return Constraint(
        _is_weights,
        "None (the shipped model), a checkpoint path (NAME.safetensors / NAME.json / NAME) or "
        f"a shipped model's name, or an ensemble of them: a list, or names joined by "
        f"{ENSEMBLE_SEPARATOR!r}",
    )


def split_weights(weights) -> list:
    """The checkpoints of a ``weights`` value: one for a path or name, several for a list or a
    string joined by :data:`ENSEMBLE_SEPARATOR` (``"gqcnn-dn3-centroid-lateral+runs/x/model"``).
    """
    if isinstance(weights, (list, tuple)):
        return list(weights)
    if isinstance(weights, str) and ENSEMBLE_SEPARATOR in weights:
        return [part.strip() for part in weights.split(ENSEMBLE_SEPARATOR)]
    return [weights]


_lock = threading.Lock()


@lru_cache(maxsize=8)
def _load_cached(path: str, mtime: float):
    from suctionkit.learn import fuse_for_inference, load_model

    model, card = load_model(path)
    return fuse_for_inference(model), card


def load_planner_model(weights):
    """``(fused eval-mode GQCNN, card)`` for a checkpoint path (cached per file version)."""
    from suctionkit.errors import require

    require("torch", "learn")
    from suctionkit.learn.checkpoint import checkpoint_paths

    w, _ = checkpoint_paths(weights)
    mtime = w.stat().st_mtime if w.exists() else -1.0
    with _lock:
        return _load_cached(str(Path(weights)), mtime)


@contextmanager
def torch_threads(n: int | None):
    """Run torch with ``n`` intra-op threads (None: leave the setting), restoring it after."""
    from suctionkit.errors import require

    torch = require("torch", "learn")

    if n is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(before)


@dataclass
class LearnedContext:
    """Per-observation state shared by sampling and scoring.

    Attributes
    ----------
    mask : (H, W) bool
        Object pixels with valid depth.
    window : (v0, v1, u0, u1)
        Image window around the object where normals were estimated.
    normals : (h, w, 3) float32
        Camera-frame normals in the window (facing the camera).
    ok : (h, w) bool
        Pixels where a candidate may be drawn.
    centroid : (3,) float64
        Camera-frame centroid of the object's visible points (NaN when there are none).
    """

    mask: np.ndarray
    window: tuple[int, int, int, int] | None
    normals: np.ndarray | None
    ok: np.ndarray | None
    dense: object | None = None
    centroid: np.ndarray | None = None
    cloud: object | None = None
    """The :class:`~planners.pointcloud.ObjectCloud` (a heap's objects and their centroids)."""

    def compute_centroids_at(self, points_camera: np.ndarray):
        """The centroid of the object under each point: (N, 3) in a heap, else ``centroid``."""
        if self.cloud is None or getattr(self.cloud, "labels", None) is None:
            return self.centroid
        return self.cloud.compute_centroids_at(points_camera)

    def compute_radii_at(self, points_camera: np.ndarray):
        """The visible radius (m) of the object under each point (N,), or None without a
        cloud."""
        if self.cloud is None:
            return None
        return self.cloud.compute_radii_at(points_camera)

    def compute_objects_at(self, points_camera: np.ndarray) -> dict:
        """The object statistics pose inputs may read, under each point:
        ``{"centroid": ..., "radius": ..., "cloud": ...}`` (see :func:`pose_inputs_of`)."""
        return {
            "centroid": self.compute_centroids_at(points_camera),
            "radius": self.compute_radii_at(points_camera),
            "cloud": self.cloud,
        }

    @property
    def is_empty(self) -> bool:
        return self.ok is None or not self.ok.any()


def compute_candidate_field(obs: Observation, max_approach_angle_deg: float, margin_px: int):
    """Object mask, normals and qualifying pixels in a window around the object."""
    from planners.pointcloud import compute_object_cloud
    from suctionkit.candidates import compute_candidate_window

    cloud = compute_object_cloud(obs)
    mask = cloud.mask
    if not mask.any():
        return LearnedContext(mask, None, None, None, centroid=cloud.centroid, cloud=cloud)
    window, normals, ok = compute_candidate_window(
        obs.depth, mask, max_approach_angle_deg, margin_px
    )
    return LearnedContext(mask, window, normals, ok, centroid=cloud.centroid, cloud=cloud)


def grasps_at_pixels(obs: Observation, ctx: LearnedContext, rows, cols) -> SuctionGrasps:
    """Camera-frame grasps at window pixels ``(rows, cols)``: deprojected depth, approach =
    -normal."""
    v0, _, u0, _ = ctx.window
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    pixels = np.stack([cols + u0, rows + v0], axis=1).astype(np.float64)
    z = obs.depth.depth_m[rows + v0, cols + u0].astype(np.float64)
    points = obs.intrinsics.deproject(pixels, z)
    approaches = -ctx.normals[rows, cols].astype(np.float64)
    approaches /= np.linalg.norm(approaches, axis=1, keepdims=True)
    return SuctionGrasps(points, approaches, frame="camera", pixels=pixels)


def pose_inputs_of(
    grasps: SuctionGrasps, pose_inputs=None, centroid=None, radius=None, cloud=None
) -> np.ndarray:
    """The pose stream's inputs (N, K) float32 of camera-frame grasps (rounded, see
    :data:`POSE_DECIMALS`): gripper depth and approach angle, then, when the architecture asks
    for them, ``centroid_distance_m`` to the visible centroid ``centroid`` ((3,) or (N, 3)),
    ``visible_radius_m``, the object's visible radius ``radius`` (scalar or (N,)), and
    ``footprint_rms_m``, the cup footprint's planarity on ``cloud``
    (:class:`planners.pointcloud.ObjectCloud`, camera frame;
    :func:`suctionkit.planarity.compute_footprint_input`)."""
    from suctionkit.thumbnail import compute_pose_features

    columns = [compute_pose_features(grasps).astype(np.float64)]
    n = len(grasps.points)
    for name in tuple(pose_inputs or ())[2:]:
        if name == "centroid_distance_m":
            if centroid is None:
                raise ValueError(f"the {name} pose input needs the object's centroid")
            columns.append(np.linalg.norm(grasps.points - centroid, axis=1)[:, None])
        elif name == "visible_radius_m":
            if radius is None:
                raise ValueError(f"the {name} pose input needs the object's visible radius")
            columns.append(np.broadcast_to(np.asarray(radius, np.float64), (n,))[:, None])
        elif name == "footprint_rms_m":
            if cloud is None:
                raise ValueError(f"the {name} pose input needs the object's point cloud")
            from suctionkit.planarity import compute_footprint_input

            rms = compute_footprint_input(
                cloud.points, grasps.points, grasps.approaches, tree=cloud.tree
            )
            columns.append(rms[:, None])
        else:
            raise ValueError(f"unknown GQ-CNN pose input {name!r}")
    return np.round(np.concatenate(columns, axis=1), POSE_DECIMALS).astype(np.float32)


def network_inputs(
    obs: Observation,
    grasps: SuctionGrasps,
    crop_px: int,
    out_px: int,
    pose_inputs=None,
    centroid=None,
    radius=None,
    cloud=None,
):
    """Thumbnails (N, out, out) and pose inputs (N, K) of camera-frame grasps, from their
    projected pixels (rounded, see :data:`PIXEL_DECIMALS`); see :func:`pose_inputs_of`."""
    from suctionkit.thumbnail import compute_thumbnails

    pixels = np.round(obs.intrinsics.project(grasps.points), PIXEL_DECIMALS)
    at = SuctionGrasps(grasps.points, grasps.approaches, "camera", pixels=pixels)
    thumbs = compute_thumbnails(obs.depth, at, crop_px=crop_px, out_px=out_px)
    return thumbs, pose_inputs_of(at, pose_inputs, centroid, radius, cloud)


def standardize_features(features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean (D,) and standard deviation (D,) of (N, D) features, as the CEM standardises them.

    A feature that does not vary (a single elite, or elites on one row) gets a standard
    deviation of 1, so that standardising leaves it centred and finite.
    """
    mean = features.mean(axis=0)
    std = features.std(axis=0)
    return mean, np.where(std > 0, std, 1.0)


def predict_qualities(model, thumbs: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Success probabilities (N,) float64, in batches of :data:`BATCH`."""
    import torch

    out = np.zeros(len(thumbs))
    with torch.inference_mode():
        for s in range(0, len(thumbs), BATCH):
            x = torch.from_numpy(np.ascontiguousarray(thumbs[s : s + BATCH])).unsqueeze(1)
            p = torch.from_numpy(np.ascontiguousarray(poses[s : s + BATCH]))
            out[s : s + BATCH] = model.predict(x, p).double().numpy()
    return out


class LearnedPlanner(Planner):
    """Shared machinery of the GQ-CNN planners (not registered itself)."""

    default_weights = "gqcnn-dn3"
    _parameter_constraints = {
        "weights": _weights_constraint(),
        "max_approach_angle_deg": real_in(0.0, 90.0),
        "margin_px": non_negative_int(),
        "num_threads": Constraint(
            lambda v: v is None or (isinstance(v, int) and not isinstance(v, bool) and v > 0),
            "None (torch's setting) or a positive integer",
        ),
    }

    def plan(self, obs, rng=None):
        with torch_threads(self.num_threads):
            return super().plan(obs, rng)

    def rank(self, obs, grasps):
        with torch_threads(self.num_threads):
            return super().rank(obs, grasps)

    def weights_paths(self) -> list[Path]:
        """The checkpoints this planner uses, one per ensemble member: the shipped default when
        ``weights`` is None, a shipped model where an entry is one's name (``weights=gqcnn-dn3``),
        else the path given."""
        from suctionkit.learn import SHIPPED_MODELS, shipped_model_path

        if self.weights is None:
            return [shipped_model_path(str(w)) for w in split_weights(self.default_weights)]
        paths = []
        for w in split_weights(self.weights):
            if str(w) in SHIPPED_MODELS and not Path(w).exists():
                paths.append(shipped_model_path(str(w)))
            else:
                paths.append(Path(w))
        return paths

    def weights_path(self) -> Path:
        """The checkpoint this planner uses (the first member of an ensemble)."""
        return self.weights_paths()[0]

    def models(self) -> list:
        """``[(fused network, model card), ...]``, one per ensemble member, each loaded once per
        checkpoint file."""
        return [load_planner_model(p) for p in self.weights_paths()]

    def model(self):
        """``(fused network, model card)`` of the first checkpoint, loaded once per file."""
        return self.models()[0]

    def qualities(self, obs: Observation, context: LearnedContext, grasps) -> np.ndarray:
        """Predicted success (N,) of camera-frame ``grasps``: the network's, or the mean of an
        ensemble's members (each with its own inputs and normalisation; members that read the
        same inputs share one set of thumbnails)."""
        inputs = {}
        total = np.zeros(len(grasps))
        members = self.models()
        for model, _ in members:
            spec = model.spec
            key = (spec.crop_px, spec.input_px, tuple(spec.pose_inputs))
            if key not in inputs:
                inputs[key] = network_inputs(
                    obs, grasps, spec.crop_px, spec.input_px, spec.pose_inputs,
                    **context.compute_objects_at(grasps.points),
                )  # fmt: skip
            total += predict_qualities(model, *inputs[key])
        return total / len(members)

    def _prepare(self, obs: Observation) -> LearnedContext:
        self.models()  # fail early (missing torch or weights), before any image work
        return compute_candidate_field(obs, self.max_approach_angle_deg, self.margin_px)

    def _score(self, obs, context: LearnedContext, grasps):
        return self.qualities(obs, context, obs.to_frame(grasps, "camera")), {}

    def thumbnails(self, obs: Observation, grasps: SuctionGrasps) -> np.ndarray:
        """The thumbnails (N, 32, 32) float32 the network sees for ``grasps`` (for display)."""
        model, _ = self.model()
        camera = obs.to_frame(grasps, "camera")
        return network_inputs(obs, camera, model.spec.crop_px, model.spec.input_px)[0]


class GQCNNPlanner(LearnedPlanner):
    """Learned: the paper's GQ-CNN policy, the cross-entropy method (paper VI), on the
    project's best shipped network.

    ``weights=None`` is the mean of two shipped networks, ``gqcnn-dn3-cr48-sealcal`` and
    ``gqcnn-dn3-cr48-sealcal-seed1`` (the same training command with seeds 0 and 1, weight
    averaging ``--ema-decay 0.9998``), and the final candidates are scored over their pixel and
    its 8 neighbours 2 px away (``neighbour_px``). Their labels are the shipped default contact
    model's (each object's own mass) where the cup that best agrees with the judge's seal test
    also seals (``--seal-contact-model docs/results/seal_cup_round13.json``, fitted by
    ``scripts/calibrate_seal.py`` on executed grasps of validation objects). The pair was chosen
    in round 13 by rule 22 (``docs/results/validation_round13_rule22.md``, written before its
    seal fit's output, dataset, networks and runs; ``docs/results/validation_round13.json``):
    on six fresh held-out validation sets at test-like masses, mean Basic + Typical success
    68.89 against 65.89 % for the pair below (at least 1 point needed, AP within 2 on every
    class), and 81.50 against 80.50 % on four of them at their generated masses, never on the
    test set. The pair it replaced, ``gqcnn-dn3-cr48`` and ``gqcnn-dn3-cr48-seed1``, had been
    chosen in round 7 by rule 9 of ``docs/results/validation_round7.json``, written
    before its runs (mean Basic + Typical success over six validation sets, two of them fresh,
    81.56 against 79.56 % for ``gqcnn-dn3-cr48`` alone, at least 1 point needed, AP within 2 on
    every class), never on the test set; round 9's rule 11 (``docs/results/validation_round9.json``,
    eight validation sets) kept it against a third member and ``neighbour_px`` 3 (-0.75 and
    -0.67 points). Every network of both pairs has architecture ``gqcnn-cpu-of-cr48``
    (the paper's image and pose streams, the image a 32 px thumbnail of a 48 px crop instead of
    the paper's 96 px, so the cup's disc is twice as many pixels wide, plus two pose inputs: the
    grasp's distance to the centroid of the object's visible points and those points' RMS
    radius, how large the object looks, which the smaller window no longer shows), trained on
    the ``dexnet3-image`` preset (image-drawn grasps) cut at 48 px (``--crop-px 48``), with the
    robustness target (``suctionkit train --target robustness``); the older pair's labels are
    the second calibration's contact model's (a fixed 1 kg). ``gqcnn-dn3-cr48`` alone had replaced
    ``gqcnn-dn3-centroid-lateral`` (the same on 96 px crops with the centroid input only) in
    round 6 by a rule set before its training: higher mean Basic and Typical success over four
    validation sets of the training families (seeds 2-5, 6 trials each; 79.9 against 79.6 %,
    Adversarial 55.3 against 50.7 %) with AP within 2 points on every class, never chosen on the
    test set: ``docs/results/validation_fine_crop.json``.
    Lateral had been chosen over the paper's network (``gqcnn_paper``), the binary-target
    centroid network (``gqcnn_centroid``) and the same network on other calibrations' labels:
    ``docs/results/validation_gqcnn_choice.json``.

    Parameters
    ----------
    weights : path, optional
        Checkpoint (``NAME.safetensors`` with ``NAME.json``) or a shipped model's name, or an
        ensemble of them (a list, or names joined by ``+``: the mean of their predictions);
        None: the mean of the shipped ``gqcnn-dn3-cr48-sealcal`` and
        ``gqcnn-dn3-cr48-sealcal-seed1``.
    num_seed_samples : int
        Seed grasps (authors: 250).
    num_gmm_samples : int
        Grasps drawn from the mixture per iteration (authors: 50).
    num_iters : int
        Cross-entropy iterations (authors: 3).
    gmm_refit_p : float
        Fraction of the samples kept as the elite set (authors: 0.25).
    gmm_component_frac : float
        Mixture components as a fraction of the elite set (authors: 0.4).
    gmm_reg_covar : float
        Covariance regulariser added to each component's diagonal (authors: 0.01). The mixture
        is fitted to the elite pixels standardised per coordinate (minus their mean, over their
        standard deviation), as in the authors' policy, so this is in units of the elite set's
        variance, not px^2: 0.01 keeps a component at least a tenth of the elite spread wide,
        where a pixel-space fit collapses the last draws onto 3-5 pixels.
    max_approach_angle_deg : float
        Largest angle between approach and optical axis (the dataset's limit).
    margin_px : int
        Candidates keep this far from the image border.
    num_threads : int or None
        Torch threads while planning (restored after). One thread is as fast for these small
        batches and does not stall when every core already runs a planner (the evaluation's
        worker pool); None leaves torch's setting.
    neighbour_px : int or None
        0 (the paper's policy): a grasp's quality is the network's at its pixel. N > 0: the mean
        of the network's quality at the grasp's pixel and at its 8 neighbours N px away (a
        neighbour off the candidate field counts 0), an estimate of the quality under a
        pixel-sized execution error that prefers the inside of a good region to a lone peak.
        None: the planner's default, 2 for ``gqcnn`` (about 2.3 mm at 0.6 m; chosen with the
        two-seed ensemble by rule 9 of ``docs/results/validation_round7.json``, on validation
        objects only) and 0 for the other GQ-CNN planners, which keep the paper's policy.
    """

    default_neighbour_px = 2

    _parameter_constraints = {
        "neighbour_px": Constraint(
            lambda v: v is None or (isinstance(v, int) and not isinstance(v, bool) and v >= 0),
            "None (the planner's default) or a non-negative integer",
        ),
        "num_seed_samples": positive_int(),
        "num_gmm_samples": positive_int(),
        "num_iters": non_negative_int(),
        "gmm_refit_p": real_in(1e-6, 1.0),
        "gmm_component_frac": real_in(1e-6, 1.0),
        "gmm_reg_covar": positive_real(),
    }

    def __init__(
        self,
        *,
        weights=None,
        num_seed_samples: int = 250,
        num_gmm_samples: int = 50,
        num_iters: int = 3,
        gmm_refit_p: float = 0.25,
        gmm_component_frac: float = 0.4,
        gmm_reg_covar: float = 0.01,
        max_approach_angle_deg: float = 30.0,
        margin_px: int = 8,
        num_threads: int | None = 1,
        neighbour_px: int | None = None,
    ):
        self.weights = weights
        self.num_seed_samples = num_seed_samples
        self.num_gmm_samples = num_gmm_samples
        self.num_iters = num_iters
        self.gmm_refit_p = gmm_refit_p
        self.gmm_component_frac = gmm_component_frac
        self.gmm_reg_covar = gmm_reg_covar
        self.max_approach_angle_deg = max_approach_angle_deg
        self.margin_px = margin_px
        self.num_threads = num_threads
        self.neighbour_px = neighbour_px

    default_weights = "gqcnn-dn3-cr48-sealcal+gqcnn-dn3-cr48-sealcal-seed1"

    def _score(self, obs, context: LearnedContext, grasps):
        camera = obs.to_frame(grasps, "camera")
        q = self.qualities(obs, context, camera)
        if not self.effective_neighbour_px() or context.is_empty or len(camera) == 0:
            return q, {}
        return self.neighbour_mean(obs, context, camera, q), {}

    def effective_neighbour_px(self) -> int:
        """``neighbour_px``, or the planner's default where it is None."""
        return self.default_neighbour_px if self.neighbour_px is None else int(self.neighbour_px)

    def neighbour_mean(self, obs, context: LearnedContext, camera: SuctionGrasps, q):
        """Mean quality (N,) over each camera-frame grasp's pixel (quality ``q``) and its 8
        neighbours ``neighbour_px`` away; neighbours off the candidate field count 0."""
        v0, _, u0, _ = context.window
        h, w = context.ok.shape
        uv = obs.intrinsics.project(camera.points)
        cols0 = np.rint(uv[:, 0]).astype(np.int64) - u0
        rows0 = np.rint(uv[:, 1]).astype(np.int64) - v0
        s = self.effective_neighbour_px()
        offsets = np.array([(dr, dc) for dr in (-s, 0, s) for dc in (-s, 0, s) if dr or dc])
        rows = (rows0[:, None] + offsets[:, 0]).ravel()
        cols = (cols0[:, None] + offsets[:, 1]).ravel()
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        on_field = np.zeros(len(rows), dtype=bool)
        on_field[inside] = context.ok[rows[inside], cols[inside]]
        neighbour_q = np.zeros(len(rows))
        if on_field.any():
            neighbours = grasps_at_pixels(obs, context, rows[on_field], cols[on_field])
            neighbour_q[on_field] = self.qualities(obs, context, neighbours)
        total = q + neighbour_q.reshape(len(camera), len(offsets)).sum(axis=1)
        return total / (len(offsets) + 1)

    def _sample_candidates(self, obs, context: LearnedContext, rng) -> SuctionGrasps:
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.mixture import GaussianMixture
        from threadpoolctl import threadpool_limits

        if context.is_empty:
            return SuctionGrasps.empty("camera")
        ok_rows, ok_cols = np.nonzero(context.ok)
        n = min(self.num_seed_samples, len(ok_rows))
        pick = rng.choice(len(ok_rows), size=n, replace=False)
        rows, cols = ok_rows[pick], ok_cols[pick]
        grasps = grasps_at_pixels(obs, context, rows, cols)
        # Each grasp's feature is its drawn (u, v) in the window, kept below the pixel (as the
        # authors keep a grasp's centre); the grasp itself sits on the nearest pixel. Refitting
        # on rounded pixels would stack exact duplicates and shrink the components each turn.
        positions = np.stack([cols, rows], axis=1).astype(np.float64)
        h, w = context.ok.shape
        for _ in range(int(self.num_iters)):
            q = self.qualities(obs, context, grasps)
            num_elite = max(1, int(np.ceil(self.gmm_refit_p * len(q))))
            elite = np.argsort(-q, kind="stable")[:num_elite]
            features = positions[elite]
            distinct = len(np.unique(features, axis=0))
            k = max(1, min(int(np.ceil(self.gmm_component_frac * num_elite)), distinct))
            # The authors standardise the elite features before the fit, so the regulariser is
            # in units of the elite spread; they sample there and map the draws back.
            mean, std = standardize_features(features)
            gmm = GaussianMixture(
                n_components=k,
                reg_covar=self.gmm_reg_covar,
                random_state=int(rng.integers(2**31 - 1)),
            )
            # One BLAS thread: the fit is hundreds of 2 x 2 solves, which threads only slow.
            with threadpool_limits(1), warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                gmm.fit((features - mean) / std)
                drawn, _ = gmm.sample(int(self.num_gmm_samples))
            drawn = drawn * std + mean
            c = np.rint(drawn[:, 0]).astype(np.int64)
            r = np.rint(drawn[:, 1]).astype(np.int64)
            inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
            r, c, drawn = r[inside], c[inside], drawn[inside]
            keep = context.ok[r, c]
            if not keep.any():
                log.debug("%s: no drawn pixel qualifies; keeping the elite set", self._label())
                grasps = grasps[elite]
                break
            rows, cols, positions = r[keep], c[keep], drawn[keep]
            grasps = grasps_at_pixels(obs, context, rows, cols)
        return grasps


class GQCNNPaperPlanner(GQCNNPlanner):
    """Learned: the paper's GQ-CNN as the paper trained it, with the cross-entropy method.

    The same policy and parameters as ``gqcnn`` (:class:`GQCNNPlanner`); ``weights=None`` is the
    shipped ``gqcnn-dn3`` model: the paper's inputs (thumbnail, gripper depth, approach angle),
    architecture ``gqcnn-cpu-of``, trained on the ``dexnet3`` preset's mesh grasps with the
    binary label (the paper's Table III row).
    """

    default_weights = "gqcnn-dn3"
    default_neighbour_px = 0


class GQCNNImagePlanner(GQCNNPlanner):
    """Learned: GQ-CNN trained on the grasps a policy sees, with the cross-entropy method.

    The same policy and parameters as ``gqcnn`` (:class:`GQCNNPlanner`); ``weights=None`` is the
    shipped ``gqcnn-dn3-image`` model, trained on the ``dexnet3-image`` preset: the ``dexnet3``
    objects, but each datapoint's grasp is drawn from its noisy image the way this policy draws
    candidates (image normal, deprojected noisy depth) and labelled where the tool would touch
    the true mesh. The paper's mesh-normal grasps are exact where test-time candidates are not.
    """

    default_weights = "gqcnn-dn3-image"
    default_neighbour_px = 0


class GQCNNCentroidPlanner(GQCNNPlanner):
    """Learned: GQ-CNN on image-drawn grasps with the distance to the object's centroid as a
    third pose input, with the cross-entropy method.

    The same policy and parameters as ``gqcnn`` (:class:`GQCNNPlanner`); ``weights=None`` is the
    shipped ``gqcnn-dn3-centroid`` model: architecture ``gqcnn-cpu-of-c`` trained on the
    ``dexnet3-image`` preset with the binary label (``gqcnn``'s network with the paper's loss:
    the ablation of the robustness target). A 96 px crop shows a patch of the object, not
    where its mass is; the distance from the grasp to the centroid of the object's visible
    points (the cue that planarity-centroid ranks by) tells the network.
    """

    default_weights = "gqcnn-dn3-centroid"
    default_neighbour_px = 0


class GQCNNHeapPlanner(GQCNNPlanner):
    """Learned: GQ-CNN trained on heaps in a bin, with the cross-entropy method.

    The same policy and parameters as ``gqcnn`` (:class:`GQCNNPlanner`); ``weights=None`` is the
    shipped ``gqcnn-heap`` model: the ``gqcnn-dn3`` network fine-tuned on the ``dexnet4-heap``
    preset, whose grasps are drawn from images of settled heaps as this policy draws them and
    labelled on the object they touch, 0 where the cup would land on or hit a neighbour or the
    bin (:mod:`suctionkit.dataset.heap`).
    """

    default_weights = "gqcnn-heap"
    default_neighbour_px = 0


class GQCNNAdvPlanner(GQCNNPlanner):
    """Learned: GQ-CNN trained on adversarial objects only, with the cross-entropy method.

    The same policy and parameters as ``gqcnn`` (:class:`GQCNNPlanner`); ``weights=None`` is the
    shipped ``gqcnn-adv`` model (the paper's ablation).
    """

    default_weights = "gqcnn-adv"
    default_neighbour_px = 0


@dataclass
class DenseMaps:
    """The fully convolutional network's image features for each rotation bin."""

    features: object  # torch (K, C, h, w)
    axes: np.ndarray  # (K, 2) unit image direction of each bin
    centre: np.ndarray  # (2,) full-image pixel the rotated images are centred on
    side: int  # side of the rotated images at thumbnail resolution
    step: float  # image pixels per thumbnail pixel
    cell: float  # thumbnail pixels between output cells


class FCGQCNNPlanner(LearnedPlanner):
    """Learned: fully convolutional GQ-CNN scoring every window of the object in one pass.

    Parameters
    ----------
    weights : path, optional
        Checkpoint of a valid-padded architecture (such as the default ``gqcnn-cpu-of``,
        :data:`suctionkit.learn.networks.DEFAULT_ARCHITECTURE`); None: the shipped
        ``gqcnn-dn3``.
    num_angles : int
        Rotation bins of the approach's image direction (one dense pass each).
    upsample : {1, 2, 4}
        Shift-and-stitch factor: windows every ``stride / upsample`` thumbnail pixels (the
        default network's stride is 4 thumbnail pixels, 12 image pixels); costs
        ``upsample ** 2`` passes per bin.
    grid_px : int
        Candidates are the qualifying object pixels on a grid of this spacing (image pixels).
    max_approach_angle_deg, margin_px, num_threads
        As for ``gqcnn``.
    """

    _parameter_constraints = {
        "num_angles": positive_int(),
        "grid_px": positive_int(),
        "upsample": Constraint(lambda v: v in (1, 2, 4), "1, 2 or 4"),
    }

    def __init__(
        self,
        *,
        weights=None,
        num_angles: int = 8,
        upsample: int = 2,
        grid_px: int = 3,
        max_approach_angle_deg: float = 30.0,
        margin_px: int = 8,
        num_threads: int | None = 1,
    ):
        self.weights = weights
        self.num_angles = num_angles
        self.upsample = upsample
        self.grid_px = grid_px
        self.max_approach_angle_deg = max_approach_angle_deg
        self.margin_px = margin_px
        self.num_threads = num_threads

    def fc_model(self):
        """The fully convolutional form of the checkpoint's network (cached)."""
        paths = self.weights_paths()
        if len(paths) > 1:
            raise ValueError(
                f"{self._label()}: weights={self.weights!r} names {len(paths)} checkpoints; the "
                "fully convolutional policy runs one network (ensembles are for the "
                "cross-entropy planners such as gqcnn)"
            )
        return _fully_convolutional(paths[0])

    def _prepare(self, obs: Observation) -> LearnedContext:
        ctx = super()._prepare(obs)
        if not ctx.is_empty:
            ctx.dense = self._dense_maps(obs, ctx)
        return ctx

    def _dense_maps(self, obs: Observation, ctx: LearnedContext) -> DenseMaps:
        import torch

        from suctionkit.thumbnail import compute_thumbnails

        fc = self.fc_model()
        spec = fc.spec
        step = spec.crop_px / spec.input_px
        v0, v1, u0, u1 = ctx.window
        rows, cols = np.nonzero(ctx.ok)
        centre = np.array([(cols.min() + cols.max()) / 2 + u0, (rows.min() + rows.max()) / 2 + v0])
        half_diag = 0.5 * np.hypot(cols.max() - cols.min(), rows.max() - rows.min())
        # Room for every candidate's rotated crop, in thumbnail pixels, rounded so the windows
        # tile the image exactly.
        side = int(np.ceil(2 * (half_diag + spec.crop_px / np.sqrt(2)) / step)) + 1
        side = spec.input_px + int(np.ceil((side - spec.input_px) / spec.stride)) * spec.stride
        angles = 2 * np.pi * np.arange(self.num_angles) / self.num_angles
        axes = np.stack([np.sin(angles), np.cos(angles)], axis=1)  # bin 0 points down the image
        intr = obs.intrinsics
        # A grasp at the centre with a sideways approach has image direction axes[k] exactly.
        z = 1.0
        point = intr.deproject(centre[None], np.array([z]))[0]
        approaches = np.stack([axes[:, 0] / intr.fx, axes[:, 1] / intr.fy, np.zeros(len(axes))], 1)
        approaches /= np.linalg.norm(approaches, axis=1, keepdims=True)
        probes = SuctionGrasps(
            np.repeat(point[None], len(axes), 0),
            approaches,
            "camera",
            pixels=np.repeat(centre[None], len(axes), 0),
        )
        images = compute_thumbnails(obs.depth, probes, crop_px=int(round(side * step)), out_px=side)
        # Shift and stitch: f x f shifted copies give windows every stride / f pixels.
        f = int(self.upsample)
        sub = spec.stride // f
        size = side - (f - 1) * sub
        x = torch.from_numpy(images).unsqueeze(1)
        shifted = [
            x[:, :, a * sub : a * sub + size, b * sub : b * sub + size]
            for a in range(f)
            for b in range(f)
        ]
        with torch.inference_mode():
            feats = fc.dense_features(torch.cat(shifted))
        kk, c, h, w = feats.shape
        feats = feats.reshape(f, f, len(axes), c, h, w).permute(2, 3, 4, 0, 5, 1)
        feats = feats.reshape(len(axes), c, h * f, w * f)
        return DenseMaps(feats, axes, centre, side, step, float(sub))

    def _sample_candidates(self, obs, context: LearnedContext, rng) -> SuctionGrasps:
        if context.is_empty:
            return SuctionGrasps.empty("camera")
        v0, _, u0, _ = context.window
        rows, cols = np.nonzero(context.ok)
        g = int(self.grid_px)
        on_grid = ((rows + v0) % g == 0) & ((cols + u0) % g == 0)
        if not on_grid.any():
            on_grid[:] = True
        order = rng.permutation(np.flatnonzero(on_grid))
        return grasps_at_pixels(obs, context, rows[order], cols[order])

    def _score(self, obs, context: LearnedContext, grasps):
        import torch

        from suctionkit.thumbnail import compute_image_axes

        if context.is_empty or context.dense is None:
            return super()._score(obs, context, grasps)
        d: DenseMaps = context.dense
        fc = self.fc_model()
        camera = obs.to_frame(grasps, "camera")
        pixels = np.round(obs.intrinsics.project(camera.points), PIXEL_DECIMALS)
        at = SuctionGrasps(camera.points, camera.approaches, "camera", pixels=pixels)
        axes = compute_image_axes(at, obs.intrinsics.fx, obs.intrinsics.fy)
        k = np.argmax(axes @ d.axes.T, axis=1)
        a = d.axes[k]
        a_perp = np.stack([a[:, 1], -a[:, 0]], axis=1)
        offset = pixels - d.centre
        m = (d.side - 1) / 2.0
        i = m + np.einsum("ij,ij->i", offset, a) / d.step
        j = m + np.einsum("ij,ij->i", offset, a_perp) / d.step
        half = (fc.spec.input_px - 1) / 2.0
        _, _, h, w = d.features.shape
        oi = np.clip(np.rint((i - half) / d.cell), 0, h - 1).astype(np.int64)
        oj = np.clip(np.rint((j - half) / d.cell), 0, w - 1).astype(np.int64)
        poses = pose_inputs_of(at, fc.spec.pose_inputs, **context.compute_objects_at(camera.points))
        with torch.inference_mode():
            f = d.features[torch.from_numpy(k), :, torch.from_numpy(oi), torch.from_numpy(oj)]
            q = fc.head(f, torch.from_numpy(poses)).double().numpy()
        return q, {"rotation_bin": k.astype(np.float64)}


@lru_cache(maxsize=4)
def _fc_cached(path: str, mtime: float):
    from suctionkit.learn import fully_convolutional, load_model

    model, _ = load_model(path)
    return fully_convolutional(model)


def _fully_convolutional(weights):
    from suctionkit.errors import require

    require("torch", "learn")
    from suctionkit.learn.checkpoint import checkpoint_paths

    w, _ = checkpoint_paths(weights)
    mtime = w.stat().st_mtime if w.exists() else -1.0
    with _lock:
        return _fc_cached(str(Path(weights)), mtime)


class FCGQCNNHeapPlanner(FCGQCNNPlanner):
    """Learned: fully convolutional GQ-CNN with the heap model.

    The same policy and parameters as ``fc_gqcnn`` (:class:`FCGQCNNPlanner`); ``weights=None``
    is the shipped ``gqcnn-heap`` model (:class:`GQCNNHeapPlanner`), the same architecture as
    ``gqcnn-dn3``.
    """

    default_weights = "gqcnn-heap"
