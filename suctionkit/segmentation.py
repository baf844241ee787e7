"""Segmenting a heap's depth image into objects.

:func:`segment_objects` labels the object pixels of a depth image (the given mask, else the
valid pixels more than ``distance_m`` above the table / bin floor, inside the bin when a bin mask
is given) and splits them into objects at depth edges: a pixel whose depth differs from a
4-neighbour's by more than ``edge_m`` (plus ``edge_slope`` times the depth, for steep surfaces
seen at a distance) is an edge; the connected components of the remaining pixels with at least
``min_pixels`` pixels are the objects, and every other object pixel (edges, specks) joins the
component nearest to it in the image. Objects that touch without a depth step or a crease
between them (two equal boxes side by side) stay one segment: no depth-only segmentation can
split them.

Examples
--------
>>> labels = segment_objects(depth, mask=depth.mask)  # doctest: +SKIP
>>> labels.max()  # number of objects  # doctest: +SKIP
2
"""

from __future__ import annotations

import logging

import numpy as np

from suctionkit.errors import DepthError

log = logging.getLogger(__name__)

EDGE_M = 0.004
"""Depth step between neighbouring pixels that separates two objects: above the evaluation
sensor's noise (2 mm correlated noise: neighbouring floor pixels of a bin 0.65 m away differ
by 0.5 mm at the median, 2.3 mm at the 99th percentile and at most 3.9 mm in 36,000 pairs)."""
EDGE_SLOPE = 0.003
"""Added to the depth step per metre of depth (2 mm at the bin camera's 0.65 m), so that a face
seen at up to 70 degrees (3.4 mm per 1.2 mm pixel) is not an edge; steeper faces are, and their
pixels rejoin their object afterwards."""
NORMAL_EDGE_DEG = 20.0
"""Angle between the smoothed normals of neighbouring pixels that separates two objects meeting
without a depth step (a side face seen obliquely runs on from the top of the object below).
Chosen on VALIDATION objects, never the bundled test set: 24 objects generated with seed 2
(``suctionkit objects generate --seed 2 --count 24 --classes basic,typical``), 8 bins of 6
settled with seed 5, the evaluation's sensor; an object counts as separated when no other
object's pixels mostly share its segment. Separated objects of 48: 43 with the first guess
(5 mm + 5 mm/m, 45 degrees, 40 px fragments); with the other defaults here 44 at 30 degrees,
45 at 25, 48 at 20 (54 segments: curved faces split a few objects in two, which costs a
centroid planner less than a segment across two objects)."""
NORMAL_SMOOTHING_PX = 1.5
"""Gaussian smoothing of the tangents before the normals are compared (against 2 mm noise)."""
MIN_SEGMENT_PX = 120
"""Components smaller than this are fragments of a neighbour, not objects: the default cup's
disc (15 mm across, 177 mm^2) covers about 115 pixels of 1.24 mm at the bin camera's 0.65 m,
and a patch smaller than the cup cannot hold a seal, while its centroid is close to every
candidate on it."""


def compute_normal_edges(depth, mask: np.ndarray, max_angle_deg: float = NORMAL_EDGE_DEG):
    """(H, W) bool: pixels whose (smoothed) normal turns by more than ``max_angle_deg`` to a
    4-neighbour's, inside ``mask``."""
    from suctionkit.image import compute_normals_from_depth

    n = compute_normals_from_depth(depth, NORMAL_SMOOTHING_PX, mask).astype(np.float64)
    edges = np.zeros(mask.shape, dtype=bool)
    cos_limit = np.cos(np.radians(max_angle_deg))
    with np.errstate(invalid="ignore"):
        dot_v = np.einsum("ijk,ijk->ij", n[:-1], n[1:]) < cos_limit
        dot_u = np.einsum("ijk,ijk->ij", n[:, :-1], n[:, 1:]) < cos_limit
    edges[:-1] |= dot_v
    edges[1:] |= dot_v
    edges[:, :-1] |= dot_u
    edges[:, 1:] |= dot_u
    return edges & mask


def compute_depth_edges(
    depth_m: np.ndarray, edge_m: float = EDGE_M, edge_slope: float = EDGE_SLOPE
) -> np.ndarray:
    """(H, W) bool: pixels whose depth steps by more than ``edge_m + edge_slope * depth`` to a
    4-neighbour (missing neighbours do not count)."""
    d = np.asarray(depth_m, dtype=np.float64)
    d = np.where(np.isfinite(d) & (d > 0), d, np.nan)
    edges = np.zeros(d.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        for axis in (0, 1):
            step = np.abs(np.diff(d, axis=axis))
            limit = edge_m + edge_slope * np.fmin(
                np.take(d, range(d.shape[axis] - 1), axis=axis),
                np.take(d, range(1, d.shape[axis]), axis=axis),
            )
            big = step > limit
            if axis == 0:
                edges[:-1] |= big
                edges[1:] |= big
            else:
                edges[:, :-1] |= big
                edges[:, 1:] |= big
    return edges


def segment_objects(
    depth,
    mask: np.ndarray | None = None,
    bin_mask: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
    distance_m: float = 0.01,
    edge_m: float = EDGE_M,
    edge_slope: float = EDGE_SLOPE,
    min_pixels: int = MIN_SEGMENT_PX,
    normal_edge_deg: float | None = NORMAL_EDGE_DEG,
) -> np.ndarray:
    """(H, W) int32 labels: 0 for background, ``1..n`` for the objects, largest first.

    Parameters
    ----------
    depth : DepthImage
    mask : (H, W) bool, optional
        Object pixels (all objects together); default: the valid pixels above the table
        (:func:`suctionkit.image.segment_object` without its largest-component step).
    bin_mask : (H, W) bool, optional
        Pixels over the bin's floor; object pixels outside it are ignored.
    rng : numpy.random.Generator, optional
        For the RANSAC table fit when the camera pose is unknown and no mask is given.
    distance_m, edge_m, edge_slope, min_pixels
        Height above the table of object pixels; depth-edge thresholds; smallest object.
    normal_edge_deg : float or None
        Normal-edge threshold (None: depth edges only).
    """
    import cv2

    from suctionkit.image import segment_object

    if mask is None:
        try:
            mask = segment_object(
                depth, rng=rng or np.random.default_rng(0), distance_m=distance_m,
                largest_component=False,
            )  # fmt: skip
        except DepthError:
            mask = np.zeros(depth.shape, dtype=bool)
    mask = np.asarray(mask, dtype=bool) & depth.valid_mask
    if bin_mask is not None:
        mask &= np.asarray(bin_mask, dtype=bool)
    labels = np.zeros(mask.shape, dtype=np.int32)
    if not mask.any():
        return labels
    core = mask & ~compute_depth_edges(depth.depth_m, edge_m, edge_slope)
    if normal_edge_deg is not None:
        core &= ~compute_normal_edges(depth, mask, normal_edge_deg)
    count, comp, stats, _ = cv2.connectedComponentsWithStats(core.astype(np.uint8), connectivity=4)
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.flatnonzero(areas >= min_pixels) + 1
    if keep.size == 0:  # all fragments: one object
        labels[mask] = 1
        return labels
    keep = keep[np.argsort(-areas[keep - 1], kind="stable")]
    relabel = np.zeros(count, dtype=np.int32)
    relabel[keep] = np.arange(1, len(keep) + 1, dtype=np.int32)
    labels = relabel[comp]
    rest = mask & (labels == 0)
    if rest.any():
        # Every other object pixel joins the nearest kept component (distance in the image).
        seeds = (labels == 0).astype(np.uint8)
        _, nearest = cv2.distanceTransformWithLabels(
            seeds, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL
        )
        rows, cols = np.nonzero(labels > 0)
        by_index = np.zeros(int(nearest.max()) + 1, dtype=np.int32)
        by_index[nearest[rows, cols]] = labels[rows, cols]
        labels[rest] = by_index[nearest[rest]]
    labels[~mask] = 0
    return labels


def compute_rms_radius(points: np.ndarray, centroid: np.ndarray) -> float:
    """Root-mean-square distance (m) of points (M, 3) to their centroid (3,); NaN when empty."""
    if len(points) == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum((points - centroid) ** 2, axis=1))))


def compute_segment_stats(points: np.ndarray, labels: np.ndarray):
    """Per segment (labels ``1..n`` of (M,) ``points`` (M, 3)): centroids (n, 3) and RMS radii
    (n,) about them; an empty segment gets the zero centroid and radius 0."""
    n = int(labels.max())
    counts = np.maximum(np.bincount(labels, minlength=n + 1)[1:].astype(np.float64), 1.0)
    centroids = (
        np.stack([np.bincount(labels, points[:, k], minlength=n + 1)[1:] for k in range(3)], axis=1)
        / counts[:, None]
    )
    d2 = np.sum((points - centroids[labels - 1]) ** 2, axis=1)
    radii = np.sqrt(np.bincount(labels, d2, minlength=n + 1)[1:] / counts)
    return centroids, radii
