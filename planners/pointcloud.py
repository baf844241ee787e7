"""The paper's point-cloud baselines (Sec. VII-D): Planarity, Centroid, Planarity-Centroid.

All three sample candidates from the depth image (object pixels, approach = inward normal,
within ``max_approach_angle_deg`` of the optical axis;
:func:`suctionkit.candidates.sample_image_grasps`) and score them on the segmented object's point
cloud in the camera frame.

Planarity
    For each candidate (point ``p``, approach ``v``) take the object points inside the cup's
    footprint: perpendicular distance to the approach axis at most the cup radius ``r`` and
    axial offset within ``window`` (default: the cup's cone height). The error is the RMS
    distance of those points from the *approach plane* (the plane orthogonal to ``v`` through
    their mean; ``plane="fit"`` uses the least-squares plane instead, ignoring how ``v`` is
    tilted against the surface). The paper uses the *sum* of squared errors; we divide by the
    number of points so that the score does not depend on the camera's distance and resolution.
    A disc that is not fully covered (any of ``num_sectors`` angular sectors of its outer band
    holds no object point: an overhang past an edge or the object's silhouette) is
    *unsupported* and gets error ``inf``. Quality ``1 / (1 + (rms / planarity_scale_m)^2)``,
    the inverse squared error with a scale: 1 for a perfect plane, 0.5 at
    ``planarity_scale_m`` (1 mm), 0 unsupported.
    With the approach plane, 1 mm RMS over a disc of r = 7.5 mm is a surface tilted by about
    15 degrees against ``v`` (``rms = r tan(theta) / 2``), the tilt the default cup's springs
    tolerate, or a cylinder of about 8 mm radius (``rms = r^2 / (4 sqrt(3) R)``).
Centroid
    Quality ``1 / (1 + d / centroid_scale_m)`` for the distance ``d`` from the candidate point to
    the centroid of the segmented object's points (0.5 at 2 cm).
Planarity-Centroid
    The centroid quality for candidates whose planarity RMS is at most
    ``planarity_threshold_m`` (2 mm, see below) and a supported disc; rough but supported
    patches get the centroid quality times ``nonplanar_factor`` (0.1) and unsupported ones
    (overhanging an edge) times ``nonplanar_factor ** 2``. A planar patch thus beats a rough
    one unless it is more than about ``9 * centroid_scale_m`` farther from the centroid, and a
    scene without planar patches still ranks by centroid distance, supported patches first.

Sensor noise
    The threshold must sit above the sensor's noise floor, or the patches that pass it are the
    ones where the noise happened to be small, anywhere on the object. The 2 mm default was
    chosen on VALIDATION objects, never on the bundled test set nor copies of it: 40 Basic and
    Typical objects of the training families (which share no family with the test set,
    ``suctionkit.objects.novel``), generated with seed 2 (``suctionkit objects generate --seed 2
    --count 40 --classes basic,typical --out val_seed2``), the novel protocol with the
    evaluation's Carmine-like sensor (2 mm correlated noise) and execution noise, judged by the
    compliant-bellow judge: ``python scripts/tune_planarity_centroid.py val_seed2 --trials 2
    --workers 2``. Success over 80 trials per threshold: 1 mm 56.2 %, 1.5 mm 53.8 %, 2-5 mm
    57.5 % (Basic rises from 62 % at 1 mm to 80 % at 2.5 mm while Typical falls from 50 % to
    35 %); the default is the smallest threshold of the best, 2 mm, which the earlier run on
    scaled copies of the test families (with the rigid-plate judge) had also chosen
    (``docs/validation/planarity_centroid_threshold.json``). 1 mm suits clean depth. Under the
    paper's simulated noise (an additive Gaussian process with
    sigma = 5 mm, correlated over ~4 px) a flat face measures 3-5 mm RMS from the approach
    plane and 2-3 mm from the fitted plane over the 7.5 mm disc: millimetre-scale planarity is
    below what such an image resolves, every supported patch counts as rough, and
    Planarity-Centroid ranks by centroid distance among supported patches. Raise
    ``planarity_threshold_m`` (e.g. 4e-3 with ``plane="fit"``) to match a noisier sensor.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from planners.base import (
    Observation,
    Planner,
    default_cup,
    instance_of,
    non_negative_int,
    one_of,
    optional,
    positive_int,
    positive_real,
    real_in,
)
from suctionkit.errors import DepthError
from suctionkit.grasp import SuctionGrasps
from suctionkit.planarity import (  # noqa: F401  (re-exported: the planners' public names)
    SUPPORT_INNER_FRACTION,
    PlanarityResult,
    compute_footprint_rms,
    compute_planarity,
)

log = logging.getLogger(__name__)


def compute_planarity_quality(rms_error_m: np.ndarray, scale_m: float) -> np.ndarray:
    """``1 / (1 + (rms / scale)^2)``; 0 where the error is infinite (unsupported)."""
    rms = np.asarray(rms_error_m, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        q = 1.0 / (1.0 + (rms / scale_m) ** 2)
    return np.where(np.isfinite(rms), q, 0.0)


def compute_centroid_quality(distance_m: np.ndarray, scale_m: float) -> np.ndarray:
    """``1 / (1 + d / scale)``: 1 at the centroid, 0.5 at ``scale``."""
    return 1.0 / (1.0 + np.asarray(distance_m, dtype=np.float64) / scale_m)


def compute_planarity_centroid_quality(
    rms_error_m, distance_m, threshold_m: float, centroid_scale_m: float, nonplanar_factor: float
) -> np.ndarray:
    """Centroid quality, times ``nonplanar_factor`` where ``threshold < rms < inf`` (a rough
    patch) and times ``nonplanar_factor ** 2`` where the footprint is unsupported (rms inf)."""
    rms = np.asarray(rms_error_m, dtype=np.float64)
    q = compute_centroid_quality(distance_m, centroid_scale_m)
    factor = np.where(
        rms <= threshold_m, 1.0, np.where(np.isfinite(rms), nonplanar_factor, nonplanar_factor**2)
    )
    return q * factor


@dataclass(frozen=True, eq=False)
class ObjectCloud:
    """The segmented object seen in a depth image (camera frame).

    Attributes
    ----------
    mask : (H, W) bool
        Object pixels with valid depth.
    points : (M, 3) float64
        Their camera-frame points.
    centroid : (3,) float64
        Mean of ``points`` (NaN when empty).
    tree : scipy.spatial.cKDTree or None
    labels : (M,) int32 or None
        Heaps only: the object (``1..n``, :func:`suctionkit.segmentation.segment_objects`) of
        each point.
    centroids : (n, 3) float64 or None
        Heaps only: the mean of each object's points (row ``k`` for label ``k + 1``).
    radius : float
        Root-mean-square distance of ``points`` to ``centroid`` (m; NaN when empty): how large
        the object looks, the ``visible_radius_m`` GQ-CNN pose input.
    radii : (n,) float64 or None
        Heaps only: the same for each object's points about its own centroid.
    """

    mask: np.ndarray
    points: np.ndarray
    centroid: np.ndarray
    tree: object | None
    labels: np.ndarray | None = None
    centroids: np.ndarray | None = None
    radius: float = float("nan")
    radii: np.ndarray | None = None

    @property
    def is_empty(self) -> bool:
        return len(self.points) == 0

    def _labels_at(self, points: np.ndarray) -> np.ndarray:
        _, nearest = self.tree.query(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        return self.labels[nearest] - 1

    def compute_centroids_at(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) centroid of the object each of ``points`` (N, 3), camera frame, lies on: the
        object of its nearest cloud point in a heap, else the one object's centroid."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if self.labels is None or self.is_empty:
            return np.broadcast_to(self.centroid, points.shape)
        return self.centroids[self._labels_at(points)]

    def compute_radii_at(self, points: np.ndarray) -> np.ndarray:
        """(N,) visible radius (:attr:`radius`) of the object each of ``points`` lies on, as
        :meth:`compute_centroids_at` picks it."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if self.labels is None or self.is_empty:
            return np.full(len(points), self.radius)
        return self.radii[self._labels_at(points)]


def compute_object_cloud(obs: Observation, rng: np.random.Generator | None = None) -> ObjectCloud:
    """Segment the object (``obs.object_mask`` or :func:`suctionkit.image.segment_object`)
    and deproject its pixels. A scene with no object pixels gives an empty cloud.

    A heap (``obs.heap``) is segmented into objects
    (:func:`suctionkit.segmentation.segment_objects` on ``obs.object_mask`` inside
    ``obs.bin_mask``); the cloud then carries each point's object and each object's centroid."""
    from scipy.spatial import cKDTree

    from suctionkit.image import segment_object
    from suctionkit.segmentation import compute_rms_radius, compute_segment_stats

    depth = obs.depth
    mask = obs.object_mask
    if obs.heap:
        from suctionkit.segmentation import segment_objects

        segments = segment_objects(
            depth, mask, obs.bin_mask, rng=np.random.default_rng(0) if rng is None else rng
        )
        rows, cols = np.nonzero(segments)
        pixels = np.stack([cols, rows], axis=1).astype(np.float64)
        points = obs.intrinsics.deproject(pixels, depth.depth_m[rows, cols]).reshape(-1, 3)
        if len(points) == 0:
            return ObjectCloud(segments > 0, points, np.full(3, np.nan), None)
        labels = segments[rows, cols]
        centroids, radii = compute_segment_stats(points, labels)
        centroid = points.mean(axis=0)
        return ObjectCloud(
            segments > 0, points, centroid, cKDTree(points), labels, centroids,
            compute_rms_radius(points, centroid), radii,
        )  # fmt: skip
    if mask is None:
        try:
            mask = segment_object(depth, rng=np.random.default_rng(0) if rng is None else rng)
        except DepthError as exc:
            log.info("no object found in the depth image: %s", exc)
            mask = np.zeros(depth.depth_m.shape, dtype=bool)
    mask = mask & depth.valid_mask
    rows, cols = np.nonzero(mask)
    pixels = np.stack([cols, rows], axis=1).astype(np.float64)
    points = obs.intrinsics.deproject(pixels, depth.depth_m[rows, cols])
    if len(points) == 0:
        return ObjectCloud(mask, points.reshape(0, 3), np.full(3, np.nan), None)
    centroid = points.mean(axis=0)
    return ObjectCloud(
        mask, points, centroid, cKDTree(points), radius=compute_rms_radius(points, centroid)
    )


CROP_PAD_PX = 8
"""Pixels kept around the object's bounding box when sampling candidates on a crop."""


def crop_to_mask(depth, mask: np.ndarray, pad_px: int = CROP_PAD_PX):
    """The depth image cropped to the mask's bounding box plus ``pad_px``.

    Returns
    -------
    crop : DepthImage
        Same camera pose, intrinsics with the principal point shifted, mask cropped.
    offset : (2,) float64
        ``(u0, v0)`` to add to crop pixels to get full-image pixels.
    """
    from suctionkit.camera import CameraIntrinsics
    from suctionkit.image import DepthImage

    rows, cols = np.nonzero(mask)
    h, w = mask.shape
    r0, r1 = max(rows.min() - pad_px, 0), min(rows.max() + pad_px + 1, h)
    c0, c1 = max(cols.min() - pad_px, 0), min(cols.max() + pad_px + 1, w)
    intr = depth.intrinsics
    cropped = CameraIntrinsics(
        intr.fx, intr.fy, intr.cx - c0, intr.cy - r0, int(c1 - c0), int(r1 - r0)
    )
    normals = depth.normals_camera
    crop = DepthImage(
        depth.depth_m[r0:r1, c0:c1],
        cropped,
        depth.T_world_camera,
        mask[r0:r1, c0:c1],
        None if normals is None else normals[r0:r1, c0:c1],
    )
    return crop, np.array([c0, r0], dtype=np.float64)


class PointCloudPlanner(Planner):
    """Shared machinery of the point-cloud baselines (not registered itself)."""

    _parameter_constraints = {
        "num_candidates": positive_int(),
        "max_approach_angle_deg": real_in(0.0, 90.0),
        "margin_px": non_negative_int(),
        "cup": instance_of("suctionkit.cup:SuctionCup"),
        "window_m": optional(positive_real()),
        "num_sectors": positive_int(),
        "min_points": positive_int(),
        "plane": one_of("approach", "fit"),
        "planarity_scale_m": positive_real(),
        "centroid_scale_m": positive_real(),
        "planarity_threshold_m": positive_real(),
        "nonplanar_factor": real_in(0.0, 1.0),
    }

    def _cup(self):
        return default_cup(self.cup)

    def _prepare(self, obs: Observation) -> ObjectCloud:
        return compute_object_cloud(obs)

    def _sample_candidates(self, obs, context: ObjectCloud, rng) -> SuctionGrasps:
        if context.is_empty:
            return SuctionGrasps.empty("camera")
        from suctionkit.candidates import sample_image_grasps

        depth, mask = obs.depth, context.mask.copy()
        h, w = mask.shape
        m = int(self.margin_px)
        if m > 0:
            interior = np.zeros_like(mask)
            interior[m : h - m, m : w - m] = True
            mask &= interior
        if not mask.any():
            return SuctionGrasps.empty("camera")
        # Sample on a crop around the object: normals are estimated only where they are needed
        # (the full-image estimate dominated the planning time). Same camera, shifted principal
        # point, so camera-frame points are unchanged; pixels are shifted back afterwards.
        crop, offset = crop_to_mask(depth, mask, CROP_PAD_PX)
        grasps = sample_image_grasps(
            crop,
            self.num_candidates,
            rng,
            mask=crop.mask,
            max_approach_angle_deg=self.max_approach_angle_deg,
            margin_px=0,
        )
        if grasps.pixels is not None:
            grasps = SuctionGrasps(
                grasps.points,
                grasps.approaches,
                grasps.frame,
                grasps.qualities,
                grasps.pixels + offset,
            )
        return grasps

    def _planarity(self, context: ObjectCloud, grasps_camera: SuctionGrasps) -> PlanarityResult:
        cup = self._cup()
        return compute_planarity(
            context.points,
            grasps_camera.points,
            grasps_camera.approaches,
            radius_m=cup.radius_m,
            window_m=cup.height_m if self.window_m is None else self.window_m,
            num_sectors=self.num_sectors,
            min_points=self.min_points,
            plane=self.plane,
            tree=context.tree,
        )

    def _centroid_distance(self, context: ObjectCloud, grasps_camera: SuctionGrasps):
        centroids = context.compute_centroids_at(grasps_camera.points)
        return np.linalg.norm(grasps_camera.points - centroids, axis=1)

    def _score(self, obs, context: ObjectCloud, grasps):
        if context.is_empty:
            return np.zeros(len(grasps)), {}
        return self._score_camera(context, obs.to_frame(grasps, "camera"))

    def _score_camera(self, context: ObjectCloud, grasps: SuctionGrasps):
        raise NotImplementedError


class PlanarityPlanner(PointCloudPlanner):
    """Point cloud: inverse squared error from the approach plane within the cup's disc.

    Parameters
    ----------
    num_candidates : int
        Grasps sampled from the object pixels.
    max_approach_angle_deg : float
        Largest angle between a candidate's approach and the optical axis.
    margin_px : int
        Candidates' pixels keep this far from the image border.
    cup : SuctionCup, optional
        Footprint radius (and default ``window_m``); ``SuctionCup()`` when None.
    window_m : float, optional
        Axial half-width of the footprint; None uses the cup's cone height.
    num_sectors, min_points : int
        Support test (see module docstring).
    plane : {"approach", "fit"}
        Plane the errors are measured from.
    planarity_scale_m : float
        RMS error at which the quality is 0.5.
    """

    def __init__(
        self,
        *,
        num_candidates: int = 200,
        max_approach_angle_deg: float = 30.0,
        margin_px: int = 0,
        cup=None,
        window_m: float | None = None,
        num_sectors: int = 8,
        min_points: int = 6,
        plane: str = "approach",
        planarity_scale_m: float = 1e-3,
    ):
        self.num_candidates = num_candidates
        self.max_approach_angle_deg = max_approach_angle_deg
        self.margin_px = margin_px
        self.cup = cup
        self.window_m = window_m
        self.num_sectors = num_sectors
        self.min_points = min_points
        self.plane = plane
        self.planarity_scale_m = planarity_scale_m

    def _score_camera(self, context, grasps):
        pl = self._planarity(context, grasps)
        q = compute_planarity_quality(pl.rms_error_m, self.planarity_scale_m)
        return q, {"planarity_rms_m": pl.rms_error_m, "num_points": pl.num_points}


class CentroidPlanner(PointCloudPlanner):
    """Point cloud: inverse distance to the segmented object's centroid.

    Parameters
    ----------
    num_candidates, max_approach_angle_deg, margin_px
        As for :class:`PlanarityPlanner`.
    centroid_scale_m : float
        Distance at which the quality is 0.5.
    """

    def __init__(
        self,
        *,
        num_candidates: int = 200,
        max_approach_angle_deg: float = 30.0,
        margin_px: int = 0,
        centroid_scale_m: float = 0.02,
    ):
        self.num_candidates = num_candidates
        self.max_approach_angle_deg = max_approach_angle_deg
        self.margin_px = margin_px
        self.centroid_scale_m = centroid_scale_m

    def _score_camera(self, context, grasps):
        dist = self._centroid_distance(context, grasps)
        return compute_centroid_quality(dist, self.centroid_scale_m), {"centroid_distance_m": dist}


class PlanarityCentroidPlanner(PointCloudPlanner):
    """Point cloud: inverse centroid distance among planar patches.

    Parameters
    ----------
    num_candidates, max_approach_angle_deg, margin_px, cup, window_m, num_sectors, min_points, plane
        As for :class:`PlanarityPlanner`.
    planarity_threshold_m : float
        Largest planarity RMS of a planar patch.
    centroid_scale_m : float
        Distance at which the centroid quality is 0.5.
    nonplanar_factor : float
        Multiplies the centroid quality of rough patches (its square: unsupported ones).
    """

    def __init__(
        self,
        *,
        num_candidates: int = 200,
        max_approach_angle_deg: float = 30.0,
        margin_px: int = 0,
        cup=None,
        window_m: float | None = None,
        num_sectors: int = 8,
        min_points: int = 6,
        plane: str = "approach",
        planarity_threshold_m: float = 2.0e-3,
        centroid_scale_m: float = 0.02,
        nonplanar_factor: float = 0.1,
    ):
        self.num_candidates = num_candidates
        self.max_approach_angle_deg = max_approach_angle_deg
        self.margin_px = margin_px
        self.cup = cup
        self.window_m = window_m
        self.num_sectors = num_sectors
        self.min_points = min_points
        self.plane = plane
        self.planarity_threshold_m = planarity_threshold_m
        self.centroid_scale_m = centroid_scale_m
        self.nonplanar_factor = nonplanar_factor

    def _score_camera(self, context, grasps):
        pl = self._planarity(context, grasps)
        dist = self._centroid_distance(context, grasps)
        q = compute_planarity_centroid_quality(
            pl.rms_error_m,
            dist,
            self.planarity_threshold_m,
            self.centroid_scale_m,
            self.nonplanar_factor,
        )
        return q, {
            "planarity_rms_m": pl.rms_error_m,
            "centroid_distance_m": dist,
            "num_points": pl.num_points,
        }
