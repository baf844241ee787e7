"""Rigid-body helpers over batches: transforms, frames, and Lie-algebra perturbations.

``T_a_b`` is a ``(4, 4)`` (or ``(N, 4, 4)``) homogeneous transform taking points in frame b to
frame a. All batches are row-major: ``(N, 3)`` points, never ``(3, N)``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from suctionkit.constants import TOL


def normalize(vectors: np.ndarray, axis: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors and a validity mask.

    Parameters
    ----------
    vectors : (..., 3) float
        Vectors to normalise.

    Returns
    -------
    unit : (..., 3) float64
        Normalised vectors; rows that were zero or non-finite are set to zero.
    valid : (...,) bool
        False where the input was zero-length or non-finite.
    """
    vectors = np.asarray(vectors, dtype=np.float64)
    norms = np.linalg.norm(vectors, axis=axis, keepdims=True)
    valid = np.isfinite(norms) & (norms > TOL.zero_norm)
    safe = np.where(valid, norms, 1.0)
    unit = np.where(valid, vectors / safe, 0.0)
    return unit, np.squeeze(valid, axis=axis)


def compute_frames(approaches: np.ndarray, roll_rad: np.ndarray | float = 0.0) -> np.ndarray:
    """Right-handed orthonormal frames whose z axis is each approach direction.

    Parameters
    ----------
    approaches : (N, 3) float
        Unit approach directions (the frame's z axis).
    roll_rad : (N,) float or float
        Rotation of the x axis about z.

    Returns
    -------
    R : (N, 3, 3) float64
        Columns are the frame's x, y, z axes in the input frame.
    """
    z, _ = normalize(np.atleast_2d(approaches))
    # Pick the world axis least aligned with z as the seed for x.
    seed = np.zeros_like(z)
    seed[np.arange(len(z)), np.argmin(np.abs(z), axis=1)] = 1.0
    x, _ = normalize(seed - np.sum(seed * z, axis=1, keepdims=True) * z)
    y = np.cross(z, x)
    roll = np.broadcast_to(np.asarray(roll_rad, dtype=np.float64), (len(z),))
    c, s = np.cos(roll)[:, None], np.sin(roll)[:, None]
    x, y = c * x + s * y, -s * x + c * y
    return np.stack([x, y, z], axis=-1)


def exp_so3(rotvecs: np.ndarray) -> np.ndarray:
    """Rotation matrices from axis-angle (Lie algebra) vectors, ``(N, 3) -> (N, 3, 3)``."""
    return Rotation.from_rotvec(np.atleast_2d(rotvecs)).as_matrix()


def make_transform(rotation: np.ndarray | None = None, translation: np.ndarray | None = None):
    """Homogeneous transform(s) from a rotation ``(..., 3, 3)`` and translation ``(..., 3)``."""
    rotation = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    translation = (
        np.zeros(rotation.shape[:-2] + (3,)) if translation is None else np.asarray(translation)
    )
    batch = np.broadcast_shapes(rotation.shape[:-2], translation.shape[:-1])
    T = np.zeros(batch + (4, 4))
    T[..., :3, :3] = rotation
    T[..., :3, 3] = translation
    T[..., 3, 3] = 1.0
    return T


def invert_transform(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transform(s) ``(..., 4, 4)``."""
    T = np.asarray(T, dtype=np.float64)
    R = np.swapaxes(T[..., :3, :3], -1, -2)
    t = -np.einsum("...ij,...j->...i", R, T[..., :3, 3])
    return make_transform(R, t)


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply transform(s) ``(4, 4)`` or ``(N, 4, 4)`` to points ``(N, 3)``."""
    T = np.asarray(T, dtype=np.float64)
    points = np.asarray(points, dtype=np.float64)
    return np.einsum("...ij,...j->...i", T[..., :3, :3], points) + T[..., :3, 3]


def transform_vectors(T: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rotate direction vectors ``(N, 3)`` by transform(s) ``(4, 4)`` or ``(N, 4, 4)``."""
    T = np.asarray(T, dtype=np.float64)
    return np.einsum("...ij,...j->...i", T[..., :3, :3], np.asarray(vectors, dtype=np.float64))


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices ``(N, 3) -> (N, 3, 3)`` with ``skew(a) @ b == cross(a, b)``."""
    v = np.atleast_2d(v)
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S
