"""Suction grasps as batches: a contact point and an approach direction per row."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suctionkit.errors import GraspError
from suctionkit.geometry import normalize, transform_points, transform_vectors


@dataclass(frozen=True, eq=False)
class SuctionGrasps:
    """A batch of suction grasps in a named frame.

    The approach ``v`` is a unit vector pointing from the gripper into the object (the inward
    surface normal for a head-on grasp). A single grasp is a batch of one; "no grasp" is an
    empty batch.

    Attributes
    ----------
    points : (N, 3) float64
        Contact (target) points.
    approaches : (N, 3) float64
        Unit approach directions. Zero or non-finite rows are kept and marked by ``valid``.
    frame : str
        Name of the frame the arrays are expressed in (``"object"``, ``"world"``, ``"camera"``).
    qualities : (N,) float64 or None
        Optional qualities in [0, 1].
    pixels : (N, 2) float64 or None
        Optional image coordinates ``(u, v)`` (column, row) the grasps were sampled from.

    Examples
    --------
    >>> g = SuctionGrasps.from_arrays([[0, 0, 0.05]], [[0, 0, -1]], frame="world")
    >>> len(g), bool(g.valid[0])
    (1, True)
    """

    points: np.ndarray
    approaches: np.ndarray
    frame: str = "object"
    qualities: np.ndarray | None = None
    pixels: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("points", "approaches"):
            arr = getattr(self, name)
            if arr.ndim != 2 or arr.shape[1] != 3:
                raise GraspError(f"SuctionGrasps.{name} must have shape (N, 3), got {arr.shape}")
        if self.points.shape != self.approaches.shape:
            raise GraspError(
                f"SuctionGrasps points {self.points.shape} and approaches "
                f"{self.approaches.shape} differ in length"
            )
        n = len(self.points)
        if self.qualities is not None and self.qualities.shape != (n,):
            raise GraspError(
                f"SuctionGrasps.qualities must have shape ({n},), got {self.qualities.shape}"
            )
        if self.pixels is not None and self.pixels.shape != (n, 2):
            raise GraspError(
                f"SuctionGrasps.pixels must have shape ({n}, 2), got {self.pixels.shape}"
            )

    @classmethod
    def from_arrays(cls, points, approaches, frame: str = "object", qualities=None, pixels=None):
        """Build from array-likes, normalising approaches (degenerate rows become zero)."""
        points = np.atleast_2d(np.asarray(points, dtype=np.float64))
        approaches = np.atleast_2d(np.asarray(approaches, dtype=np.float64))
        if points.size == 0:
            points = points.reshape(0, 3)
        if approaches.size == 0:
            approaches = approaches.reshape(0, 3)
        if approaches.ndim == 2 and approaches.shape[1] == 3:
            unit, valid = normalize(approaches)
            approaches = np.where(valid[:, None], unit, approaches)
        return cls(
            points=points,
            approaches=approaches,
            frame=frame,
            qualities=None if qualities is None else np.asarray(qualities, dtype=np.float64),
            pixels=None if pixels is None else np.asarray(pixels, dtype=np.float64),
        )

    @classmethod
    def empty(cls, frame: str = "object") -> SuctionGrasps:
        return cls(np.zeros((0, 3)), np.zeros((0, 3)), frame=frame)

    def __len__(self) -> int:
        return len(self.points)

    @property
    def valid(self) -> np.ndarray:
        """(N,) bool: finite points and finite unit approaches."""
        norms = np.linalg.norm(self.approaches, axis=1)
        return (
            np.all(np.isfinite(self.points), axis=1)
            & np.isfinite(norms)
            & (np.abs(norms - 1.0) < 1e-6)
        )

    def __getitem__(self, index) -> SuctionGrasps:
        """Select rows by an integer, slice, index array or boolean mask."""
        if isinstance(index, (int, np.integer)):
            index = [index]
        return SuctionGrasps(
            points=self.points[index],
            approaches=self.approaches[index],
            frame=self.frame,
            qualities=None if self.qualities is None else self.qualities[index],
            pixels=None if self.pixels is None else self.pixels[index],
        )

    def with_qualities(self, qualities) -> SuctionGrasps:
        q = np.asarray(qualities, dtype=np.float64)
        return SuctionGrasps(self.points, self.approaches, self.frame, q, self.pixels)

    def transformed(self, T_new_old: np.ndarray, frame: str) -> SuctionGrasps:
        """The same grasps expressed in another frame, given ``T_new_old`` (4, 4)."""
        return SuctionGrasps(
            points=transform_points(T_new_old, self.points),
            approaches=transform_vectors(T_new_old, self.approaches),
            frame=frame,
            qualities=self.qualities,
            pixels=self.pixels,
        )

    @staticmethod
    def concatenate(batches: list[SuctionGrasps]) -> SuctionGrasps:
        if not batches:
            return SuctionGrasps.empty()
        frames = {b.frame for b in batches}
        if len(frames) != 1:
            raise GraspError(f"cannot concatenate grasps in different frames {sorted(frames)}")

        def cat(name):
            vals = [getattr(b, name) for b in batches]
            return None if any(v is None for v in vals) else np.concatenate(vals)

        return SuctionGrasps(
            np.concatenate([b.points for b in batches]),
            np.concatenate([b.approaches for b in batches]),
            frames.pop(),
            cat("qualities"),
            cat("pixels"),
        )

    def to_dict(self) -> dict:
        """JSON-ready dict (lists of floats)."""
        d = {
            "frame": self.frame,
            "points": self.points.tolist(),
            "approaches": self.approaches.tolist(),
        }
        if self.qualities is not None:
            d["qualities"] = self.qualities.tolist()
        if self.pixels is not None:
            d["pixels"] = self.pixels.tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> SuctionGrasps:
        return cls.from_arrays(
            np.asarray(d["points"], dtype=np.float64).reshape(-1, 3),
            np.asarray(d["approaches"], dtype=np.float64).reshape(-1, 3),
            frame=d.get("frame", "object"),
            qualities=d.get("qualities"),
            pixels=None if d.get("pixels") is None else np.asarray(d["pixels"]).reshape(-1, 2),
        )
