"""The cup footprint's planarity on a point cloud, shared by the point-cloud planners
(:mod:`planners.pointcloud`, whose docstring explains the measure) and the GQ-CNN's
``footprint_rms_m`` pose input (:func:`compute_footprint_input`), which the dataset generator
stores and the learned planners compute at plan time."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suctionkit.errors import ConfigError
from suctionkit.geometry import compute_frames

SUPPORT_INNER_FRACTION = 0.75
"""Sectors are checked for points in the outer band of the disc, radius in [0.75 r, r]. A disc
that overhangs an edge by more than about 0.4 r leaves a sector of this band empty; at the
paper's camera distance (0.5-0.7 m, f = 525 px) each band sector of the 7.5 mm cup still covers
about 5 pixels."""


@dataclass(frozen=True, eq=False)
class PlanarityResult:
    """Planarity of the cup's footprint for a batch of grasps.

    Attributes
    ----------
    rms_error_m : (N,) float64
        RMS distance of the footprint's points from the plane; ``inf`` where unsupported.
    num_points : (N,) int64
        Points inside the footprint.
    supported : (N,) bool
        Every angular sector of the footprint's outer band holds a point and there are at least
        ``min_points`` points.
    """

    rms_error_m: np.ndarray
    num_points: np.ndarray
    supported: np.ndarray


def compute_planarity(
    cloud: np.ndarray,
    points: np.ndarray,
    approaches: np.ndarray,
    radius_m: float,
    window_m: float,
    num_sectors: int = 8,
    min_points: int = 6,
    plane: str = "approach",
    tree=None,
) -> PlanarityResult:
    """Planarity of a point cloud inside the cup's footprint around each grasp.

    One KD-tree query covers all grasps: neighbour pairs come back as flat index arrays and
    every per-grasp statistic is a ``np.bincount`` over them.

    Parameters
    ----------
    cloud : (M, 3) float64
        Object points (same frame as the grasps), no NaNs.
    points : (N, 3) float64
        Grasp points.
    approaches : (N, 3) float64
        Unit approach directions.
    radius_m : float
        Footprint radius (the cup's).
    window_m : float
        Points farther than this along the approach axis from ``p`` are outside the footprint.
    num_sectors : int
        Angular sectors checked for support.
    min_points : int
        Fewer points than this is unsupported.
    plane : {"approach", "fit"}
        Plane orthogonal to the approach through the footprint's mean, or the least-squares
        plane.
    tree : scipy.spatial.cKDTree, optional
        Prebuilt tree over ``cloud``.

    Returns
    -------
    PlanarityResult
    """
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    approaches = np.asarray(approaches, dtype=np.float64).reshape(-1, 3)
    cloud = np.asarray(cloud, dtype=np.float64).reshape(-1, 3)
    n = len(points)
    if n == 0 or len(cloud) == 0:
        return PlanarityResult(np.full(n, np.inf), np.zeros(n, np.int64), np.zeros(n, bool))
    tree = cKDTree(cloud) if tree is None else tree
    pairs = cKDTree(points).sparse_distance_matrix(
        tree, max_distance=float(np.hypot(radius_m, window_m)), output_type="ndarray"
    )
    i = pairs["i"].astype(np.int64)
    d = cloud[pairs["j"]] - points[i]
    v = approaches[i]
    axial = np.einsum("ij,ij->i", d, v)
    perp = d - axial[:, None] * v
    rho = np.linalg.norm(perp, axis=1)
    inside = (rho <= radius_m) & (np.abs(axial) <= window_m)
    i, d, axial, perp, rho = i[inside], d[inside], axial[inside], perp[inside], rho[inside]

    rms, count = compute_footprint_rms(i, d, axial, n, plane)
    frames = compute_frames(approaches)
    x = np.einsum("ij,ij->i", perp, frames[i, :, 0])
    y = np.einsum("ij,ij->i", perp, frames[i, :, 1])
    sector = (np.floor(np.mod(np.arctan2(y, x), 2 * np.pi) / (2 * np.pi / num_sectors))).astype(
        np.int64
    )
    sector = np.clip(sector, 0, num_sectors - 1)
    ring = rho >= SUPPORT_INNER_FRACTION * radius_m
    occupied = np.zeros((n, num_sectors), dtype=bool)
    occupied[i[ring], sector[ring]] = True
    supported = occupied.all(axis=1) & (count >= min_points)
    return PlanarityResult(np.where(supported, rms, np.inf), count, supported)


def compute_footprint_rms(
    index: np.ndarray, offsets: np.ndarray, axial: np.ndarray, n: int, plane: str = "approach"
) -> tuple[np.ndarray, np.ndarray]:
    """RMS plane error of ragged point groups given as flat arrays.

    Parameters
    ----------
    index : (P,) int64
        Group (grasp) of each point, in ``[0, n)``.
    offsets : (P, 3) float64
        Point minus its grasp point.
    axial : (P,) float64
        ``offsets . v`` for the grasp's approach ``v``.
    n : int
        Number of groups.
    plane : {"approach", "fit"}
        Plane orthogonal to the approach through the group's mean, or the least-squares plane
        (smallest eigenvalue of the group's covariance, all groups in one batched ``eigvalsh``).

    Returns
    -------
    rms : (n,) float64
        0 for empty groups.
    count : (n,) int64
    """
    count = np.bincount(index, minlength=n).astype(np.int64)
    safe = np.maximum(count, 1)
    if plane == "approach":
        mean = np.bincount(index, axial, minlength=n) / safe
        mse = np.bincount(index, axial**2, minlength=n) / safe - mean**2
    elif plane == "fit":
        mu = np.stack([np.bincount(index, offsets[:, k], minlength=n) for k in range(3)], 1)
        mu /= safe[:, None]
        outer = offsets[:, :, None] * offsets[:, None, :]
        second = (
            np.stack(
                [
                    np.bincount(index, outer[:, a, b], minlength=n)
                    for a in range(3)
                    for b in range(3)
                ],
                1,
            ).reshape(n, 3, 3)
            / safe[:, None, None]
        )
        mse = np.linalg.eigvalsh(second - mu[:, :, None] * mu[:, None, :])[:, 0]
    else:
        raise ConfigError(f"plane={plane!r} is invalid; use 'approach' or 'fit'")
    return np.sqrt(np.maximum(mse, 0.0)), count


FOOTPRINT_RMS_CAP_M = 5e-3
"""The ``footprint_rms_m`` pose input's largest value (m): an unsupported footprint (a sector of
the lip's band with no point, :func:`compute_planarity`) and any rougher one read as this. 5 mm
is 2.5 times planarity-centroid's planar threshold, rough enough that no cup of ours seals it,
and keeps the input finite for the network's normalisation (rule 23,
``docs/results/validation_round14_rule23.md``, set before any run)."""


def compute_footprint_input(
    cloud: np.ndarray, points: np.ndarray, approaches: np.ndarray, cup=None, tree=None
) -> np.ndarray:
    """The ``footprint_rms_m`` GQ-CNN pose input (N,) float64: the RMS distance of the cloud's
    points inside ``cup``'s footprint around each grasp from the approach plane, as
    planarity-centroid measures it (:func:`compute_planarity` with the cup's radius and
    cone-height window, 8 sectors, 6 points), capped at :data:`FOOTPRINT_RMS_CAP_M`, which an
    unsupported footprint takes too.

    Parameters
    ----------
    cloud : (M, 3) float64
        The object's visible points, same frame as the grasps (camera frame).
    points, approaches : (N, 3) float64
        Grasp points and unit approach directions.
    cup : SuctionCup, optional
        ``SuctionCup()`` (planarity-centroid's footprint) when None.
    tree : scipy.spatial.cKDTree, optional
        Prebuilt tree over ``cloud``.
    """
    from suctionkit.cup import SuctionCup

    cup = SuctionCup() if cup is None else cup
    result = compute_planarity(
        cloud, points, approaches, radius_m=cup.radius_m, window_m=cup.height_m, tree=tree
    )
    rms = np.where(result.supported, result.rms_error_m, FOOTPRINT_RMS_CAP_M)
    return np.minimum(rms, FOOTPRINT_RMS_CAP_M)
