"""Pure functions that turn contact-model and planner results into things to draw.

Nothing here imports viser: every function maps arrays to arrays (line segments, arrows,
colours, images, text), so the drawing logic is tested without a browser and the
:class:`~suctionkit.inspector.app.Inspector` only forwards the results to the scene.

Colours are ``uint8`` RGB rows. Segments are ``(M, 2, 3)`` start/end points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suctionkit.errors import GraspError

QUALITY_LOW_RGB = np.array([215, 25, 28], dtype=np.float64)
"""Colour of quality 0 (red)."""
QUALITY_MID_RGB = np.array([250, 200, 40], dtype=np.float64)
"""Colour of quality 0.5 (amber), so that middling grasps read as neither good nor bad."""
QUALITY_HIGH_RGB = np.array([26, 170, 60], dtype=np.float64)
"""Colour of quality 1 (green)."""
UNKNOWN_RGB = np.array([150, 150, 150], dtype=np.uint8)
"""Colour of a NaN quality or stretch (not computed, e.g. a missed ray)."""
SPRING_OK_RGB = np.array([20, 190, 70], dtype=np.float64)
"""A spring stretched by nothing."""
SPRING_AT_LIMIT_RGB = np.array([170, 210, 20], dtype=np.float64)
"""A spring stretched right up to the limit (still within it)."""
SPRING_OVER_RGB = np.array([230, 20, 20], dtype=np.uint8)
"""A spring stretched beyond the limit."""

SPRING_KINDS = ("perimeter", "flexion", "cone")
"""Names of the spring families, indexed by :attr:`SpringSegments.kind`."""


@dataclass(frozen=True, eq=False)
class SpringSegments:
    """The springs of one or more seated cups as line segments.

    For each grasp there are ``M = n * (k + 1) + 2 n`` segments: the perimeter springs drawn
    along the rim (``n`` springs of ``k + 1`` pieces each, where ``k`` is the number of points
    sampled between vertices), then the ``n`` flexion springs (v_i to v_{i+2}), then the ``n``
    cone springs (v_i to the apex).

    Attributes
    ----------
    points : (N, M, 2, 3) float64
        Segment start and end points.
    stretch : (N, M) float64
        Signed relative length change of the spring each segment belongs to.
    kind : (M,) int64
        Index into :data:`SPRING_KINDS` per segment.
    spring : (M,) int64
        Index ``i`` of the spring within its family (the spring starting at vertex v_i).
    """

    points: np.ndarray
    stretch: np.ndarray
    kind: np.ndarray
    spring: np.ndarray

    def __len__(self) -> int:
        return len(self.points)


def compute_quality_colors(qualities) -> np.ndarray:
    """Colours for qualities: red at 0, amber at 0.5, green at 1.

    Parameters
    ----------
    qualities : (N,) float
        Values are clipped to [0, 1]; NaN gets :data:`UNKNOWN_RGB`.

    Returns
    -------
    colors : (N, 3) uint8

    Examples
    --------
    >>> compute_quality_colors([0.0, 1.0]).tolist()
    [[215, 25, 28], [26, 170, 60]]
    """
    q = np.atleast_1d(np.asarray(qualities, dtype=np.float64))
    known = np.isfinite(q)
    t = np.clip(np.where(known, q, 0.0), 0.0, 1.0)[:, None]
    low_half = QUALITY_LOW_RGB + (QUALITY_MID_RGB - QUALITY_LOW_RGB) * (2.0 * t)
    high_half = QUALITY_MID_RGB + (QUALITY_HIGH_RGB - QUALITY_MID_RGB) * (2.0 * t - 1.0)
    rgb = np.where(t < 0.5, low_half, high_half)
    colors = np.rint(rgb).astype(np.uint8)
    colors[~known] = UNKNOWN_RGB
    return colors


def compute_stretch_colors(stretch, limit: float) -> np.ndarray:
    """Colours for spring stretches: green within ``limit`` (yellowing towards it), red beyond.

    Parameters
    ----------
    stretch : (...,) float
        Signed relative length changes; only the magnitude counts.
    limit : float
        The largest allowed ``|stretch|`` (``SuctionCup.max_stretch``), > 0.

    Returns
    -------
    colors : (..., 3) uint8
        NaN stretches get :data:`UNKNOWN_RGB`.
    """
    if not (np.isfinite(limit) and limit > 0):
        raise GraspError(f"stretch limit={limit!r} must be a positive finite number")
    s = np.abs(np.asarray(stretch, dtype=np.float64))
    known = np.isfinite(s)
    frac = np.clip(np.where(known, s, 0.0) / limit, 0.0, 1.0)[..., None]
    rgb = SPRING_OK_RGB + (SPRING_AT_LIMIT_RGB - SPRING_OK_RGB) * frac
    colors = np.rint(rgb).astype(np.uint8)
    colors[known & (s > limit)] = SPRING_OVER_RGB
    colors[~known] = UNKNOWN_RGB
    return colors


def compute_grasp_arrows(points, approaches, length_m: float) -> np.ndarray:
    """Arrows that end at each contact point and point along its approach direction.

    Parameters
    ----------
    points : (N, 3) float
        Contact points.
    approaches : (N, 3) float
        Unit approach directions (from the gripper into the object).
    length_m : float
        Arrow length.

    Returns
    -------
    arrows : (N, 2, 3) float64
        ``arrows[:, 0] = p - length * v`` (tail, outside the object), ``arrows[:, 1] = p``.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    approaches = np.asarray(approaches, dtype=np.float64).reshape(-1, 3)
    if points.shape != approaches.shape:
        raise GraspError(
            f"points {points.shape} and approaches {approaches.shape} must have the same shape"
        )
    return np.stack([points - length_m * approaches, points], axis=1)


def compute_spring_segments(rim, perimeter, apex, perimeter_stretch, flexion_stretch, cone_stretch):
    """Line segments for every spring of seated cups, with the stretch each one carries.

    Parameters
    ----------
    rim : (N, n * (k + 1), 3) float
        Points along the contact ring: vertex v_i is ``rim[:, i * (k + 1)]`` and the ``k``
        points after it lie on the perimeter spring from v_i to v_{i+1}.
    perimeter : (N, n, 3) float
        The projected perimeter vertices v_i.
    apex : (N, 3) float
        The cup apex a.
    perimeter_stretch, flexion_stretch, cone_stretch : (N, n) float
        Signed relative length change of spring i of each family (perimeter v_i to v_{i+1},
        flexion v_i to v_{i+2}, cone v_i to a).

    Returns
    -------
    SpringSegments
    """
    rim = np.asarray(rim, dtype=np.float64)
    perimeter = np.asarray(perimeter, dtype=np.float64)
    apex = np.asarray(apex, dtype=np.float64)
    if perimeter.ndim != 3 or perimeter.shape[2] != 3:
        raise GraspError(f"perimeter must have shape (N, n, 3), got {perimeter.shape}")
    num, n = perimeter.shape[:2]
    if rim.ndim != 3 or rim.shape[0] != num or rim.shape[1] % n:
        raise GraspError(f"rim must have shape ({num}, n * (k + 1), 3) with n={n}, got {rim.shape}")
    if apex.shape != (num, 3):
        raise GraspError(f"apex must have shape ({num}, 3), got {apex.shape}")
    stretches = [np.asarray(s, dtype=np.float64) for s in (perimeter_stretch, flexion_stretch)]
    stretches.append(np.asarray(cone_stretch, dtype=np.float64))
    for name, s in zip(("perimeter", "flexion", "cone"), stretches):
        if s.shape != (num, n):
            raise GraspError(f"{name}_stretch must have shape ({num}, {n}), got {s.shape}")

    pieces = rim.shape[1] // n
    idx = np.arange(n)
    rim_next = np.roll(rim, -1, axis=1)
    rim_segments = np.stack([rim, rim_next], axis=2)
    flexion_segments = np.stack([perimeter, perimeter[:, (idx + 2) % n]], axis=2)
    cone_segments = np.stack([perimeter, np.broadcast_to(apex[:, None], perimeter.shape)], axis=2)

    rim_spring = np.repeat(idx, pieces)
    spring = np.concatenate([rim_spring, idx, idx])
    kind = np.repeat(np.arange(3), [n * pieces, n, n])
    stretch = np.concatenate([stretches[0][:, rim_spring], stretches[1], stretches[2]], axis=1)
    points = np.concatenate([rim_segments, flexion_segments, cone_segments], axis=1)
    return SpringSegments(points=points, stretch=stretch, kind=kind, spring=spring)


def compute_seal_springs(seal, index: int | None = None) -> SpringSegments:
    """:func:`compute_spring_segments` over a ``SealResult`` (all grasps or just ``index``)."""
    rows = slice(None) if index is None else slice(index, index + 1)
    return compute_spring_segments(
        seal.rim[rows],
        seal.perimeter[rows],
        seal.apex[rows],
        seal.perimeter_stretch[rows],
        seal.flexion_stretch[rows],
        seal.cone_stretch[rows],
    )


def compute_quality_order(qualities) -> np.ndarray:
    """Indices that sort grasps by quality, best first; NaN qualities go last, ties keep order.

    Parameters
    ----------
    qualities : (N,) float

    Returns
    -------
    order : (N,) int64
    """
    q = np.asarray(qualities, dtype=np.float64).reshape(-1)
    key = np.where(np.isfinite(q), -q, np.inf)
    return np.argsort(key, kind="stable")


def compute_nearest_to_ray(points, ray_origin, ray_direction) -> int:
    """Index of the point closest to a ray (for picking a grasp by clicking), or -1 if none.

    Parameters
    ----------
    points : (N, 3) float
    ray_origin : (3,) float
    ray_direction : (3,) float
        Need not be unit length.

    Returns
    -------
    int
        Index of the point with the smallest distance to the ray (points behind the origin
        are measured to the origin), -1 for an empty or all-NaN batch.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(ray_direction, dtype=np.float64)
    norm = np.linalg.norm(d)
    if len(points) == 0 or not (np.isfinite(norm) and norm > 0):
        return -1
    d = d / norm
    rel = points - np.asarray(ray_origin, dtype=np.float64)
    along = np.clip(rel @ d, 0.0, None)
    dist = np.linalg.norm(rel - along[:, None] * d, axis=1)
    if not np.any(np.isfinite(dist)):
        return -1
    return int(np.nanargmin(dist))


def colorize_depth(depth_m, cmap: str = "viridis", missing_rgb=(0, 0, 0)) -> np.ndarray:
    """A colour-mapped depth image: near is dark, far is bright, missing pixels black.

    Parameters
    ----------
    depth_m : (H, W) float
        Depth in metres; 0, negative or NaN means missing.
    cmap : str
        A matplotlib colormap name.
    missing_rgb : (3,) int
        Colour of missing pixels.

    Returns
    -------
    image : (H, W, 3) uint8
    """
    from matplotlib import colormaps

    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.ndim != 2:
        raise GraspError(f"depth_m must have shape (H, W), got {depth.shape}")
    valid = np.isfinite(depth) & (depth > 0)
    image = np.empty(depth.shape + (3,), dtype=np.uint8)
    image[:] = np.asarray(missing_rgb, dtype=np.uint8)
    if np.any(valid):
        lo, hi = np.percentile(depth[valid], [1.0, 99.0])
        span = hi - lo if hi > lo else 1.0
        t = np.clip((depth[valid] - lo) / span, 0.0, 1.0)
        image[valid] = np.rint(colormaps[cmap](t)[:, :3] * 255).astype(np.uint8)
    return image


BACKGROUND_RGB = np.array([150, 160, 175], dtype=np.uint8)
"""Colour of label 0 (no segment: floor, walls) in :func:`compute_segment_colors`."""


def compute_segment_colors(labels, cmap: str = "tab10") -> np.ndarray:
    """A colour per segment label: 0 (background) grey, label ``k >= 1`` the ``(k - 1)``-th
    colour of a qualitative matplotlib colormap (repeating past its last colour).

    Parameters
    ----------
    labels : (...) int
        Segment labels (:func:`suctionkit.segmentation.segment_objects`).
    cmap : str
        A qualitative (``ListedColormap``) colormap name.

    Returns
    -------
    colors : (..., 3) uint8
    """
    from matplotlib import colormaps

    labels = np.asarray(labels)
    if not np.issubdtype(labels.dtype, np.integer) or (labels.size and labels.min() < 0):
        raise GraspError(f"segment labels must be integers >= 0, got dtype {labels.dtype}")
    palette = np.rint(np.asarray(colormaps[cmap].colors)[:, :3] * 255).astype(np.uint8)
    colors = palette[(np.maximum(labels, 1) - 1) % len(palette)]
    colors[labels == 0] = BACKGROUND_RGB
    return colors


def format_percent(value: float) -> str:
    """``0.042 -> "4.2 %"``; NaN reads as "n/a", infinity as "inf" (a ray missed)."""
    if np.isnan(value):
        return "n/a"
    return "inf" if np.isinf(value) else f"{100.0 * value:.1f} %"


def format_seal_report(seal, index: int, limit: float) -> str:
    """Markdown saying whether grasp ``index`` of a ``SealResult`` seals, and why (not).

    Parameters
    ----------
    seal : SealResult
        Needs ``valid``, ``sealed``, ``max_stretch``, ``reason_names`` (one name per row) and
        the three ``*_stretch`` arrays.
    index : int
        Which grasp of the batch.
    limit : float
        The cup's ``max_stretch``.

    Returns
    -------
    str
    """
    reason = str(seal.reason_names[index])
    if not bool(seal.valid[index]):
        verdict = "**No seal**: invalid grasp"
    elif bool(seal.sealed[index]):
        verdict = "**Seals**"
    else:
        verdict = "**No seal**"
    lines = [f"{verdict} (reason: `{reason}`)", ""]
    worst = float(seal.max_stretch[index])
    mark = "over" if np.isfinite(worst) and worst > limit else "within"
    lines.append(f"max stretch {format_percent(worst)} vs limit {format_percent(limit)} ({mark})")
    lines.append("")
    lines.append("| springs | max abs stretch | over limit |")
    lines.append("| --- | --- | --- |")
    for name in SPRING_KINDS:
        s = np.abs(np.asarray(getattr(seal, f"{name}_stretch")[index], dtype=np.float64))
        finite = s[np.isfinite(s)]
        peak = float(finite.max()) if finite.size else float("nan")
        over = int(np.sum(finite > limit))
        lines.append(f"| {name} | {format_percent(peak)} | {over} of {len(s)} |")
    return "\n".join(lines)
