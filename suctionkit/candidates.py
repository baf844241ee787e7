"""Suction grasp candidates sampled from a depth image (paper Sec. VI: the CEM policy's seeds).

Each candidate is an object pixel deprojected to a 3-D contact point, with the approach along the
inward surface normal. Approaches tilted more than a limit from the optical axis are rejected.
"""

from __future__ import annotations

import logging

import numpy as np

from suctionkit.errors import ConfigError, DepthError
from suctionkit.grasp import SuctionGrasps
from suctionkit.image import DepthImage, compute_normals_from_depth, segment_object

log = logging.getLogger(__name__)

MAX_APPROACH_ANGLE_DEG = 30.0
"""Largest angle between a candidate's approach and the optical axis. The authors' suction
sampler has such a limit (``max_suction_dir_optical_axis_angle``); its configured value could not
be checked here, so 30 degrees is our choice: steeper surfaces are seen too obliquely for their
normals (and the thumbnail) to be reliable."""
MARGIN_PX = 8
"""Candidates this close to the image border are skipped (their thumbnails run off the image)."""


def compute_candidate_mask(
    depth: DepthImage,
    normals: np.ndarray,
    mask: np.ndarray,
    max_approach_angle_deg: float = MAX_APPROACH_ANGLE_DEG,
    margin_px: int = MARGIN_PX,
) -> np.ndarray:
    """(H, W) bool: pixels where a candidate may be sampled.

    Object pixel, valid depth, finite normal facing the camera with approach ``-normal`` within
    ``max_approach_angle_deg`` of the optical axis, and at least ``margin_px`` from the border.
    """
    H, W = depth.shape
    cos_limit = np.cos(np.deg2rad(max_approach_angle_deg))
    with np.errstate(invalid="ignore"):
        # approach = -normal; its angle to the optical axis z is arccos(-n_z).
        ok = mask & depth.valid_mask & (-normals[..., 2] >= cos_limit)
    if margin_px > 0:
        border = np.zeros((H, W), dtype=bool)
        border[margin_px : H - margin_px, margin_px : W - margin_px] = True
        ok &= border
    return ok


def sample_image_grasps(
    depth: DepthImage,
    n: int,
    rng: np.random.Generator,
    mask: np.ndarray | None = None,
    max_approach_angle_deg: float = MAX_APPROACH_ANGLE_DEG,
    margin_px: int = MARGIN_PX,
    normals: np.ndarray | None = None,
    normal_smoothing_px: float = 1.0,
) -> SuctionGrasps:
    """Sample up to ``n`` suction grasps uniformly over qualifying object pixels.

    Parameters
    ----------
    depth : DepthImage
    n : int
        Number of candidates; fewer come back when fewer pixels qualify (no pixel is drawn
        twice), none when nothing qualifies.
    rng : numpy.random.Generator
    mask : (H, W) bool, optional
        Object pixels. Defaults to ``depth.mask``, else :func:`segment_object`.
    max_approach_angle_deg : float
        Largest angle between approach and optical axis, in [0, 90].
    margin_px : int
        Border of the image to skip.
    normals : (H, W, 3) float, optional
        Camera-frame normals pointing toward the camera. Defaults to ``depth.normals_camera``,
        else :func:`compute_normals_from_depth` with ``normal_smoothing_px``.
    normal_smoothing_px : float
        Gaussian smoothing of the depth before estimating normals (only when they are estimated).

    Returns
    -------
    SuctionGrasps
        In the ``"camera"`` frame, with ``pixels`` ``(u, v)`` = (column, row) set; approaches
        are ``-normal`` (into the object).
    """
    if not isinstance(depth, DepthImage):
        raise DepthError(f"sample_image_grasps needs a DepthImage, got {type(depth)}")
    if int(n) != n or n < 0:
        raise ConfigError(f"sample_image_grasps n={n!r} must be a non-negative integer")
    if not (0.0 <= max_approach_angle_deg <= 90.0):
        raise ConfigError(
            f"max_approach_angle_deg={max_approach_angle_deg!r} must lie in [0, 90] degrees"
        )
    if int(margin_px) != margin_px or margin_px < 0:
        raise ConfigError(f"margin_px={margin_px!r} must be a non-negative integer")
    if mask is None:
        mask = depth.mask if depth.mask is not None else segment_object(depth, rng=rng)
    mask = np.asarray(mask)
    if mask.shape != depth.shape:
        raise DepthError(f"mask has shape {mask.shape}, the depth image {depth.shape}")
    mask = mask.astype(bool, copy=False)
    if not mask.any():
        raise DepthError("sample_image_grasps: the object mask is empty")
    if normals is None:
        normals = depth.normals_camera
    if normals is None:
        normals = compute_normals_from_depth(depth, smoothing_px=normal_smoothing_px)
    normals = np.asarray(normals)
    if normals.shape != depth.shape + (3,):
        raise DepthError(f"normals have shape {normals.shape}, expected {depth.shape + (3,)}")
    ok = compute_candidate_mask(depth, normals, mask, max_approach_angle_deg, int(margin_px))
    flat = np.flatnonzero(ok)
    if len(flat) == 0 or n == 0:
        if len(flat) == 0:
            log.debug("sample_image_grasps: no pixel qualifies")
        return SuctionGrasps(np.zeros((0, 3)), np.zeros((0, 3)), "camera", pixels=np.zeros((0, 2)))
    if len(flat) > n:
        flat = rng.choice(flat, size=int(n), replace=False)
    else:
        flat = rng.permutation(flat)
    rows, cols = np.divmod(flat, depth.width)
    pixels = np.stack([cols, rows], axis=1).astype(np.float64)
    z = depth.depth_m[rows, cols].astype(np.float64)
    points = depth.intrinsics.deproject(pixels, z)
    approaches = -normals[rows, cols].astype(np.float64)
    approaches /= np.linalg.norm(approaches, axis=1, keepdims=True)
    return SuctionGrasps(points, approaches, frame="camera", pixels=pixels)
