"""GQ-CNN inputs: rotated depth thumbnails centred on grasp pixels, and the pose features.

A thumbnail is a ``crop_px`` square of the depth image centred on the grasp pixel, rotated so
that the image projection of the approach direction points down the middle column (toward
increasing rows), and resampled to ``out_px`` (GQCNN-3.0: a 96 px crop scaled by 1/3 to 32 px).
All thumbnails of a batch come from one vectorised sampling-grid remap.
"""

from __future__ import annotations

import logging

import numpy as np

from suctionkit.errors import DepthError, GraspError
from suctionkit.grasp import SuctionGrasps
from suctionkit.image import DepthImage, validate_depth

log = logging.getLogger(__name__)

CROP_PX = 96
OUT_PX = 32
CHUNK = 2048
"""Grasps per remap call (large enough to amortise the call, small enough to stay in cache)."""
MAX_REMAP_ROWS = 32000
"""OpenCV's remap takes maps with fewer than 32767 rows and columns; batches are remapped in
chunks."""


def compute_image_axes(grasps: SuctionGrasps, fx: float = 1.0, fy: float = 1.0) -> np.ndarray:
    """Unit image-plane direction ``(du, dv)`` of each approach at its contact point.

    This is the derivative of the projection of ``p + t v`` at ``t = 0`` (perspective
    included). Approaches along the viewing ray (no image direction) get ``(0, 1)``.

    Returns
    -------
    axes : (N, 2) float64
    """
    p, v = grasps.points, grasps.approaches
    z = np.where(np.abs(p[:, 2]) > 1e-12, p[:, 2], 1e-12)
    du = fx * (v[:, 0] * z - p[:, 0] * v[:, 2]) / z**2
    dv = fy * (v[:, 1] * z - p[:, 1] * v[:, 2]) / z**2
    axes = np.stack([du, dv], axis=1)
    norm = np.linalg.norm(axes, axis=1, keepdims=True)
    degenerate = ~(np.isfinite(norm[:, 0]) & (norm[:, 0] > 1e-9))
    safe = np.where(degenerate[:, None], 1.0, norm)
    return np.where(degenerate[:, None], np.array([0.0, 1.0]), axes / safe)


def compute_sampling_grid(
    pixels: np.ndarray,
    axes: np.ndarray,
    crop_px: int = CROP_PX,
    out_px: int = OUT_PX,
    image_scale: tuple[float, float] = (1.0, 1.0),
    out: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Source-image coordinates of every thumbnail pixel.

    Thumbnail pixel ``(row i, col j)`` samples the image at
    ``c + s (j - m) a_perp + s (i - m) a`` with ``c`` the grasp pixel, ``a`` the unit image
    axis, ``a_perp = (a_v, -a_u)`` (so the map is a rotation, not a reflection),
    ``s = crop_px / out_px`` and ``m = (out_px - 1) / 2``.

    Parameters
    ----------
    pixels : (N, 2) float
        Grasp pixels ``(u, v)``.
    axes : (N, 2) float
        Unit image directions of the approaches (:func:`compute_image_axes`).
    crop_px, out_px : int
    image_scale : (sx, sy)
        Coordinates are returned in an image resized by these factors
        (``u' = (u + 0.5) sx - 0.5``), so that a downsampled image can be sampled directly.
    out : pair of (N, out_px, out_px) float32 arrays, optional
        Buffers to write the maps into.

    Returns
    -------
    map_u, map_v : (N, out_px, out_px) float32
        Column and row coordinates in the (resized) source image.
    """
    sx, sy = (np.float32(f) for f in image_scale)
    step = np.float32(crop_px / out_px)
    offsets = (np.arange(out_px, dtype=np.float32) - np.float32((out_px - 1) / 2.0)) * step
    au = axes[:, 0].astype(np.float32)[:, None, None]
    av = axes[:, 1].astype(np.float32)[:, None, None]
    cu = ((pixels[:, 0] + 0.5) * sx - 0.5).astype(np.float32)[:, None, None]
    cv = ((pixels[:, 1] + 0.5) * sy - 0.5).astype(np.float32)[:, None, None]
    col = offsets[None, None, :]
    row = offsets[None, :, None]
    # One full-size pass per map: (N, 1, out) + (N, out, 1).
    if out is None:
        n = len(pixels)
        out = (np.empty((n, out_px, out_px), np.float32), np.empty((n, out_px, out_px), np.float32))
    np.add(cu + col * (av * sx), row * (au * sx), out=out[0])
    np.add(cv - col * (au * sy), row * (av * sy), out=out[1])
    return out


def compute_thumbnails(
    depth,
    grasps: SuctionGrasps,
    crop_px: int = CROP_PX,
    out_px: int = OUT_PX,
    intrinsics=None,
    missing_value: float = 0.0,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Rotated depth thumbnails of a batch of grasps, by batched sampling-grid remaps.

    The image is first area-averaged by ``crop_px / out_px`` (missing pixels excluded) so the
    thumbnail is not aliased, then sampled bilinearly on each grasp's rotated grid. Grasps are
    processed in chunks of :data:`CHUNK` (one ``cv2.remap`` each) to stay in cache.

    Parameters
    ----------
    depth : DepthImage or (H, W) array
        Depth in metres.
    grasps : SuctionGrasps
        In the ``"camera"`` frame with ``pixels`` set (as :func:`sample_image_grasps` returns).
    crop_px, out_px : int
        Side of the crop in image pixels and of the output thumbnail.
    intrinsics : CameraIntrinsics, optional
        Focal lengths for the approach's image direction (defaults to the DepthImage's; with a
        bare array ``fx = fy`` is assumed, which only matters for non-square pixels).
    missing_value : float
        Value written where no valid depth lies under a thumbnail pixel (outside the image or
        on missing depth).
    out : (N, out_px, out_px) float32 C-contiguous array, optional
        Buffer to write into (a training loop can reuse one; a fresh large array costs its
        page faults on every call).

    Returns
    -------
    thumbnails : (N, out_px, out_px) float32
        Row index runs along the approach's image projection; the grasp pixel is at the centre.
    """
    import cv2

    if isinstance(depth, DepthImage):
        image = depth.depth_m
        intrinsics = intrinsics or depth.intrinsics
    else:
        image = validate_depth(depth, "compute_thumbnails depth")
    if grasps.frame != "camera":
        raise GraspError(f"compute_thumbnails needs camera-frame grasps, got {grasps.frame!r}")
    for name, value in (("crop_px", crop_px), ("out_px", out_px)):
        if int(value) != value or value < 1:
            raise DepthError(f"{name}={value!r} must be a positive integer")
    n = len(grasps)
    if out is None:
        out = np.empty((n, out_px, out_px), dtype=np.float32)
    elif (
        out.shape != (n, out_px, out_px) or out.dtype != np.float32 or not out.flags["C_CONTIGUOUS"]
    ):
        raise DepthError(
            f"out must be a C-contiguous float32 array of shape {(n, out_px, out_px)}, got "
            f"{out.dtype} {out.shape}"
        )
    if n == 0:
        return out
    if grasps.pixels is None:
        raise GraspError("compute_thumbnails needs grasps.pixels (the grasp pixels (u, v))")
    fx, fy = (intrinsics.fx, intrinsics.fy) if intrinsics is not None else (1.0, 1.0)
    axes = compute_image_axes(grasps, fx, fy)

    # Anti-alias: area-average the image once by the thumbnail's scale, missing pixels excluded.
    H, W = image.shape
    valid = np.isfinite(image) & (image > 0)
    clean = np.where(valid, image, np.float32(0.0)).astype(np.float32)
    weight = None if valid.all() else valid.astype(np.float32)
    scale = crop_px / out_px
    image_scale = (1.0, 1.0)
    if scale > 1:
        size = (max(1, round(W / scale)), max(1, round(H / scale)))
        clean = cv2.resize(clean, size, interpolation=cv2.INTER_AREA)
        if weight is not None:
            weight = cv2.resize(weight, size, interpolation=cv2.INTER_AREA)
        image_scale = (size[0] / W, size[1] / H)
    h, w = clean.shape
    missing = np.float32(missing_value)
    flat = out.reshape(n, out_px * out_px)
    corners = [0, out_px - 1, out_px * (out_px - 1), out_px * out_px - 1]
    # OpenCV's remap takes maps under 32767 columns and rows: a batch is one row per thumbnail
    # when a thumbnail has fewer samples than that, else one row per thumbnail row.
    wide = out_px * out_px < MAX_REMAP_ROWS
    if not wide and out_px >= MAX_REMAP_ROWS:
        raise DepthError(f"out_px={out_px} is too large (OpenCV remaps under {MAX_REMAP_ROWS})")
    chunk = max(1, min(CHUNK, MAX_REMAP_ROWS if wide else MAX_REMAP_ROWS // out_px, n))
    buffers = np.empty((2, chunk, out_px, out_px), dtype=np.float32)
    for start in range(0, n, chunk):
        rows = slice(start, min(n, start + chunk))
        m = rows.stop - rows.start
        mu, mv = compute_sampling_grid(
            grasps.pixels[rows],
            axes[rows],
            crop_px,
            out_px,
            image_scale,
            (buffers[0, :m], buffers[1, :m]),
        )
        shape = (m, out_px * out_px) if wide else (m * out_px, out_px)
        mu_r, mv_r = mu.reshape(shape), mv.reshape(shape)
        if weight is None:
            cv2.remap(
                clean,
                mu_r,
                mv_r,
                cv2.INTER_LINEAR,
                dst=flat[rows].reshape(shape),
                borderMode=cv2.BORDER_REPLICATE,
            )
        else:
            num = cv2.remap(clean, mu_r, mv_r, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
            den = cv2.remap(weight, mu_r, mv_r, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
            ok = den > 1e-3
            flat[rows] = np.where(ok, num / np.where(ok, den, 1.0), missing).reshape(m, -1)
        mu = mu.reshape(m, -1)
        mv = mv.reshape(m, -1)
        # Samples outside the image are missing. The grid is an affine image of a square, so a
        # thumbnail whose four corners are inside lies inside; test samples only for the rest.
        cu, cv_ = mu[:, corners], mv[:, corners]
        inside = (cu >= -0.5) & (cu <= w - 0.5) & (cv_ >= -0.5) & (cv_ <= h - 0.5)
        partial = np.flatnonzero(~np.all(inside, axis=1))
        if len(partial):
            pu, pv = mu[partial], mv[partial]
            outside = (pu < -0.5) | (pu > w - 0.5) | (pv < -0.5) | (pv > h - 0.5)
            idx = start + partial
            flat[idx] = np.where(outside, missing, flat[idx])
    return out


def compute_pose_features(grasps: SuctionGrasps) -> np.ndarray:
    """The GQ-CNN pose input of camera-frame grasps.

    Returns
    -------
    features : (N, 2) float32
        Gripper depth (the contact point's z in metres) and the angle between the approach and
        the optical axis (radians, in [0, pi]).
    """
    if grasps.frame != "camera":
        raise GraspError(
            f"compute_pose_features needs camera-frame grasps, got frame {grasps.frame!r}"
        )
    cos = np.clip(grasps.approaches[:, 2], -1.0, 1.0)
    return np.stack([grasps.points[:, 2], np.arccos(cos)], axis=1).astype(np.float32)
