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
NORMAL_SMOOTHING_PX = 5.0
"""Smoothing of estimated normals: about the cup's radius in pixels at the paper's camera
distance (7.5 mm at 0.6 m is 6.6 px at 525 px focal length). Under the paper's noise model the
median normal error on a flat face falls from ~56 degrees unsmoothed to ~12 degrees."""
MARGIN_PX = 8
"""Candidates this close to the image border are skipped (their thumbnails run off the image)."""


def compute_candidate_mask(
    depth: DepthImage,
    normals: np.ndarray,
    mask: np.ndarray,
    max_approach_angle_deg: float = MAX_APPROACH_ANGLE_DEG,
    margin_px: int = MARGIN_PX,
    offset_px: tuple[int, int] = (0, 0),
    full_shape: tuple[int, int] | None = None,
) -> np.ndarray:
    """(h, w) bool: pixels where a candidate may be sampled.

    Object pixel, valid depth, finite normal facing the camera with approach ``-normal`` within
    ``max_approach_angle_deg`` of the optical axis, and at least ``margin_px`` from the border
    of the full image. ``depth``, ``normals`` and ``mask`` may be a window of a larger image of
    ``full_shape`` whose top-left pixel is ``offset_px = (u0, v0)``.
    """
    h, w = depth.shape
    H, W = full_shape if full_shape is not None else (h, w)
    u0, v0 = offset_px
    cos_limit = np.cos(np.deg2rad(max_approach_angle_deg))
    with np.errstate(invalid="ignore"):
        # approach = -normal; its angle to the optical axis z is arccos(-n_z).
        ok = mask & depth.valid_mask & (-normals[..., 2] >= cos_limit)
    if margin_px > 0:
        rows = np.arange(v0, v0 + h)
        cols = np.arange(u0, u0 + w)
        ok &= ((rows >= margin_px) & (rows < H - margin_px))[:, None]
        ok &= ((cols >= margin_px) & (cols < W - margin_px))[None, :]
    return ok


def compute_candidate_window(
    depth: DepthImage,
    mask: np.ndarray,
    max_approach_angle_deg: float = MAX_APPROACH_ANGLE_DEG,
    margin_px: int = MARGIN_PX,
    normals: np.ndarray | None = None,
    normal_smoothing_px: float = NORMAL_SMOOTHING_PX,
):
    """The window around a non-empty object mask where candidates are drawn.

    Returns
    -------
    bounds : (v0, v1, u0, u1)
        The mask's bounding box, padded for the normal estimate's stencil.
    normals : (h, w, 3) float
        The window's camera-frame normals: ``normals`` cropped, or estimated from the depth
        smoothed within the mask.
    ok : (h, w) bool
        Pixels where a candidate may be drawn (:func:`compute_candidate_mask`).
    """
    H, W = depth.shape
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    pad = int(np.ceil(3 * normal_smoothing_px)) + 2
    v0, v1 = max(rows[0] - pad, 0), min(rows[-1] + 1 + pad, H)
    u0, u1 = max(cols[0] - pad, 0), min(cols[-1] + 1 + pad, W)
    window = depth.crop(v0, v1, u0, u1)
    if normals is None:
        normals_w = compute_normals_from_depth(
            window, smoothing_px=normal_smoothing_px, smoothing_mask=mask[v0:v1, u0:u1]
        )
    else:
        normals_w = normals[v0:v1, u0:u1]
    ok = compute_candidate_mask(
        window,
        normals_w,
        mask[v0:v1, u0:u1],
        max_approach_angle_deg,
        int(margin_px),
        offset_px=(u0, v0),
        full_shape=(H, W),
    )
    return (v0, v1, u0, u1), normals_w, ok


def sample_image_grasps(
    depth: DepthImage,
    n: int,
    rng: np.random.Generator,
    mask: np.ndarray | None = None,
    max_approach_angle_deg: float = MAX_APPROACH_ANGLE_DEG,
    margin_px: int = MARGIN_PX,
    normals: np.ndarray | None = None,
    normal_smoothing_px: float = NORMAL_SMOOTHING_PX,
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
        Standard deviation of the Gaussian smoothing of the object's depth (within the mask)
        before normals are estimated; only used when normals are estimated.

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
    if normals is not None:
        normals = np.asarray(normals)
        if normals.shape != depth.shape + (3,):
            raise DepthError(f"normals have shape {normals.shape}, expected {depth.shape + (3,)}")
    if normals is None and not depth.valid_mask[mask].any():
        return _empty()
    (v0, _, u0, u1), normals_w, ok = compute_candidate_window(
        depth, mask, max_approach_angle_deg, margin_px, normals, normal_smoothing_px
    )
    flat = np.flatnonzero(ok)
    if len(flat) == 0 or n == 0:
        if len(flat) == 0:
            log.debug("sample_image_grasps: no pixel qualifies")
        return _empty()
    if len(flat) > n:
        flat = rng.choice(flat, size=int(n), replace=False)
    else:
        flat = rng.permutation(flat)
    r, c = np.divmod(flat, u1 - u0)
    pixels = np.stack([c + u0, r + v0], axis=1).astype(np.float64)
    z = depth.depth_m[r + v0, c + u0].astype(np.float64)
    points = depth.intrinsics.deproject(pixels, z)
    approaches = -normals_w[r, c].astype(np.float64)
    approaches /= np.linalg.norm(approaches, axis=1, keepdims=True)
    return SuctionGrasps(points, approaches, frame="camera", pixels=pixels)


def _empty() -> SuctionGrasps:
    return SuctionGrasps(np.zeros((0, 3)), np.zeros((0, 3)), "camera", pixels=np.zeros((0, 2)))
