"""Pinhole cameras: intrinsics, projection, and the paper's camera pose distribution.

Camera frame is OpenCV's (x right, y down, z forward). Pixels are ``(u, v)`` = (column, row),
with the centre of the top-left pixel at ``(0, 0)``. ``T_world_camera`` maps camera-frame points
into the world frame (world z-up, table at z = 0). There is no default camera: the Primesense
preset (paper Sec. V) is the explicit :meth:`CameraIntrinsics.primesense`.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from suctionkit.errors import CameraError
from suctionkit.geometry import make_transform, normalize

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics without distortion.

    Attributes
    ----------
    fx, fy : float
        Focal lengths in pixels.
    cx, cy : float
        Principal point in pixels (column, row).
    width, height : int
        Image size in pixels.

    Examples
    --------
    >>> cam = CameraIntrinsics.primesense()
    >>> cam.width, cam.height, cam.fx
    (640, 480, 525.0)
    >>> cam.project(cam.deproject([[319.5, 239.5]], [0.6])).round(6).tolist()
    [[319.5, 239.5]]
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise CameraError(f"CameraIntrinsics.{name}={value!r} must be a number") from None
            if not np.isfinite(value):
                raise CameraError(f"CameraIntrinsics.{name}={value!r} must be finite")
            object.__setattr__(self, name, value)
        for name in ("fx", "fy"):
            if getattr(self, name) <= 0:
                raise CameraError(
                    f"CameraIntrinsics.{name}={getattr(self, name)!r} must be > 0 (pixels)"
                )
        for name in ("width", "height"):
            value = getattr(self, name)
            if int(value) != value or int(value) <= 0:
                raise CameraError(
                    f"CameraIntrinsics.{name}={value!r} must be a positive integer (pixels)"
                )
            object.__setattr__(self, name, int(value))

    # ---------------------------------------------------------------- presets and conversions
    @classmethod
    def primesense(cls) -> CameraIntrinsics:
        """Primesense Carmine-like intrinsics used by Dex-Net: 525 px focal, 640 x 480."""
        return cls(fx=525.0, fy=525.0, cx=319.5, cy=239.5, width=640, height=480)

    @property
    def K(self) -> np.ndarray:
        """(3, 3) float64 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape ``(height, width)``."""
        return (self.height, self.width)

    @classmethod
    def from_K(cls, K, width: int, height: int) -> CameraIntrinsics:
        """From a (3, 3) camera matrix; a non-zero skew is rejected."""
        K = np.asarray(K, dtype=np.float64)
        if K.size != 9:
            raise CameraError(f"camera matrix K must have 9 entries, got shape {K.shape}")
        K = K.reshape(3, 3)
        if abs(K[0, 1]) > 1e-9:
            raise CameraError(f"camera matrix skew K[0,1]={K[0, 1]!r} is not supported (use 0)")
        return cls(K[0, 0], K[1, 1], K[0, 2], K[1, 2], width, height)

    def to_dict(self) -> dict:
        return {
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "width": self.width,
            "height": self.height,
        }

    @classmethod
    def from_dict(cls, data: dict) -> CameraIntrinsics:
        """From a dict with exactly the keys of :meth:`to_dict`; unknown keys are an error."""
        keys = {"fx", "fy", "cx", "cy", "width", "height"}
        unknown, missing = set(data) - keys, keys - set(data)
        if unknown or missing:
            raise CameraError(
                f"intrinsics dict has unknown keys {sorted(unknown)} and misses {sorted(missing)};"
                f" expected exactly {sorted(keys)}"
            )
        return cls(**data)

    def save_json(self, path: str | Path) -> None:
        """Write ``{"fx", "fy", "cx", "cy", "width", "height"}`` as JSON."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load_json(cls, path: str | Path) -> CameraIntrinsics:
        """Read intrinsics written by :meth:`save_json`, or a ROS CameraInfo-style JSON."""
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise CameraError(f"{path}: not a readable intrinsics JSON ({exc})") from exc
        if not isinstance(data, dict):
            raise CameraError(f"{path}: intrinsics JSON must hold an object, got {type(data)}")
        if "fx" in data:
            return cls.from_dict(data)
        return cls.from_camera_info(data)

    def to_camera_info(self) -> dict:
        """A ROS ``sensor_msgs/CameraInfo``-style dict (``width, height, distortion_model, D, K,
        R, P``; lower-case ``d, k, r, p`` are accepted on reading, as in ROS 2)."""
        P = np.zeros((3, 4))
        P[:, :3] = self.K
        return {
            "width": self.width,
            "height": self.height,
            "distortion_model": "plumb_bob",
            "D": [0.0] * 5,
            "K": self.K.ravel().tolist(),
            "R": np.eye(3).ravel().tolist(),
            "P": P.ravel().tolist(),
        }

    @classmethod
    def from_camera_info(cls, info: dict) -> CameraIntrinsics:
        """From a ROS CameraInfo-style dict (``K`` or ``k``; ``P`` used when ``K`` is absent).

        Non-zero distortion coefficients are rejected: suctionkit works on rectified images.
        """
        get = {k.upper() if len(k) == 1 else k: v for k, v in info.items()}
        for key in ("width", "height"):
            if key not in get:
                raise CameraError(f"CameraInfo dict has no {key!r} (keys: {sorted(info)})")
        D = np.asarray(get.get("D") or [], dtype=np.float64)
        if D.size and np.any(np.abs(D) > 1e-12):
            raise CameraError(
                f"CameraInfo distortion D={D.tolist()} is non-zero; rectify the image first "
                "(only undistorted pinhole cameras are supported)"
            )
        if get.get("K") is not None and np.any(np.asarray(get["K"], dtype=float)):
            K = np.asarray(get["K"], dtype=np.float64)
        elif get.get("P") is not None:
            P = np.asarray(get["P"], dtype=np.float64)
            if P.size != 12:
                raise CameraError(f"CameraInfo P must have 12 entries, got {P.size}")
            K = P.reshape(3, 4)[:, :3]
        else:
            raise CameraError(f"CameraInfo dict has neither K/k nor P/p (keys: {sorted(info)})")
        return cls.from_K(K, int(get["width"]), int(get["height"]))

    def to_open3d(self):
        """``open3d.camera.PinholeCameraIntrinsic``."""
        import open3d as o3d

        return o3d.camera.PinholeCameraIntrinsic(
            self.width, self.height, self.fx, self.fy, self.cx, self.cy
        )

    @classmethod
    def from_open3d(cls, intrinsic) -> CameraIntrinsics:
        """From an ``open3d.camera.PinholeCameraIntrinsic``."""
        K = np.asarray(intrinsic.intrinsic_matrix, dtype=np.float64)
        return cls.from_K(K, int(intrinsic.width), int(intrinsic.height))

    def resize(self, scale: float) -> CameraIntrinsics:
        """Intrinsics of the image resized by ``scale`` (pixel-centre convention kept).

        A pixel centre ``u`` maps to ``(u + 0.5) * scale - 0.5``, which is what
        ``cv2.resize`` does.
        """
        if not (np.isfinite(scale) and scale > 0):
            raise CameraError(f"resize scale={scale!r} must be a positive finite number")
        width, height = round(self.width * scale), round(self.height * scale)
        if width < 1 or height < 1:
            raise CameraError(f"resize scale={scale!r} leaves an empty {width} x {height} image")
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(
            fx=self.fx * sx,
            fy=self.fy * sy,
            cx=(self.cx + 0.5) * sx - 0.5,
            cy=(self.cy + 0.5) * sy - 0.5,
            width=width,
            height=height,
        )

    def crop(self, u0: int, v0: int, width: int, height: int) -> CameraIntrinsics:
        """Intrinsics of the sub-image whose top-left pixel is ``(u0, v0)`` in this image."""
        return CameraIntrinsics(
            self.fx, self.fy, self.cx - u0, self.cy - v0, int(width), int(height)
        )

    # ---------------------------------------------------------------- projection
    def project(self, points) -> np.ndarray:
        """Pixel coordinates of camera-frame points.

        Parameters
        ----------
        points : (N, 3) float
            Points in the camera frame.

        Returns
        -------
        pixels : (N, 2) float64
            ``(u, v)`` = (column, row); NaN where ``z <= 0`` (behind the camera).
        """
        points = _as_points(points, "points")
        z = points[:, 2]
        ok = z > 0
        safe = np.where(ok, z, 1.0)
        u = self.fx * points[:, 0] / safe + self.cx
        v = self.fy * points[:, 1] / safe + self.cy
        pixels = np.stack([u, v], axis=1)
        pixels[~ok] = np.nan
        return pixels

    def deproject(self, pixels, depth) -> np.ndarray:
        """Camera-frame points at ``pixels`` with z-depth ``depth``.

        Parameters
        ----------
        pixels : (N, 2) float
            ``(u, v)`` = (column, row).
        depth : (N,) float
            z-depth in metres (not range along the ray). Missing depth (0 or NaN) gives NaN rows.

        Returns
        -------
        points : (N, 3) float64
        """
        pixels = np.atleast_2d(np.asarray(pixels, dtype=np.float64))
        if pixels.size == 0:
            pixels = pixels.reshape(0, 2)
        if pixels.ndim != 2 or pixels.shape[1] != 2:
            raise CameraError(f"pixels must have shape (N, 2), got {pixels.shape}")
        depth = np.asarray(depth, dtype=np.float64).reshape(-1)
        if depth.shape != (len(pixels),):
            raise CameraError(
                f"depth must have shape ({len(pixels)},) to match pixels, got {depth.shape}"
            )
        z = np.where(depth > 0, depth, np.nan)
        x = (pixels[:, 0] - self.cx) / self.fx * z
        y = (pixels[:, 1] - self.cy) / self.fy * z
        return np.stack([x, y, z], axis=1)

    @cached_property
    def _rays(self) -> np.ndarray:
        rays = np.empty((self.height, self.width, 3), dtype=np.float32)
        rays[..., 0] = ((np.arange(self.width, dtype=np.float64) - self.cx) / self.fx)[None, :]
        rays[..., 1] = ((np.arange(self.height, dtype=np.float64) - self.cy) / self.fy)[:, None]
        rays[..., 2] = 1.0
        rays.setflags(write=False)
        return rays

    def compute_pixel_rays(self) -> np.ndarray:
        """Camera-frame ray directions through every pixel centre, scaled to unit z.

        Computed once per intrinsics and cached (read-only); ``depth[..., None] * rays`` is the
        organised point cloud.

        Returns
        -------
        rays : (H, W, 3) float32
        """
        return self._rays

    def contains(self, pixels, margin_px: float = 0.0) -> np.ndarray:
        """(N,) bool: pixel centres at least ``margin_px`` inside the image."""
        pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        u, v = pixels[:, 0], pixels[:, 1]
        with np.errstate(invalid="ignore"):
            return (
                (u >= margin_px - 0.5)
                & (u < self.width - 0.5 - margin_px)
                & (v >= margin_px - 0.5)
                & (v < self.height - 0.5 - margin_px)
            )


def _as_points(points, name: str) -> np.ndarray:
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    if points.size == 0:
        points = points.reshape(0, 3)
    if points.ndim != 2 or points.shape[1] != 3:
        raise CameraError(f"{name} must have shape (N, 3), got {points.shape}")
    return points


# -------------------------------------------------------------------- poses
def create_look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """``T_world_camera`` of an OpenCV camera at ``eye`` whose optical axis passes ``target``.

    The camera's y axis (image down) is chosen opposite to ``up`` projected onto the image
    plane, so world "up" appears at the top of the image. When looking along ``up`` (straight
    down at a table), world +y is used as the image-up direction instead.

    Parameters
    ----------
    eye, target : (3,) float
        Camera centre and a point on its optical axis, world frame.
    up : (3,) float
        World direction that should point up in the image.

    Returns
    -------
    T_world_camera : (4, 4) float64
    """
    eye = np.asarray(eye, dtype=np.float64).reshape(3)
    target = np.asarray(target, dtype=np.float64).reshape(3)
    up = np.asarray(up, dtype=np.float64).reshape(3)
    z, ok = normalize(target - eye)
    if not ok:
        raise CameraError(f"create_look_at: eye {eye.tolist()} equals target {target.tolist()}")
    up_u, ok = normalize(up)
    if not ok:
        raise CameraError(f"create_look_at: up={up.tolist()} must be a non-zero vector")
    down = -up_u
    y = down - np.dot(down, z) * z
    if np.linalg.norm(y) < 1e-6:
        # Looking along +-up: put world +y at the top of the image (camera y = -world y).
        alt = np.array([0.0, -1.0, 0.0]) if abs(up_u[1]) < 0.9 else np.array([-1.0, 0.0, 0.0])
        y = alt - np.dot(alt, z) * z
    y, _ = normalize(y)
    x = np.cross(y, z)
    return make_transform(np.stack([x, y, z], axis=1), eye)


def create_look_at_batch(eyes, targets, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Vectorised :func:`create_look_at`: ``(N, 3)`` eyes and targets -> ``(N, 4, 4)``."""
    eyes = np.asarray(eyes, dtype=np.float64).reshape(-1, 3)
    targets = np.broadcast_to(np.asarray(targets, dtype=np.float64), eyes.shape)
    z, ok = normalize(targets - eyes)
    if not np.all(ok):
        raise CameraError(f"create_look_at_batch: {int(np.sum(~ok))} eyes equal their targets")
    up_u, _ = normalize(np.asarray(up, dtype=np.float64).reshape(3))
    down = -up_u
    y = down[None] - (z @ down)[:, None] * z
    bad = np.linalg.norm(y, axis=1) < 1e-6
    alt = np.array([0.0, -1.0, 0.0]) if abs(up_u[1]) < 0.9 else np.array([-1.0, 0.0, 0.0])
    y_alt = alt[None] - (z @ alt)[:, None] * z
    y = np.where(bad[:, None], y_alt, y)
    y, _ = normalize(y)
    x = np.cross(y, z)
    return make_transform(np.stack([x, y, z], axis=-1), eyes)


def sample_camera_poses(
    n: int,
    rng: np.random.Generator,
    radius_m: tuple[float, float] = (0.5, 0.7),
    polar_rad: tuple[float, float] = (0.01 * np.pi, 0.1 * np.pi),
    azimuth_rad: tuple[float, float] = (0.0, 2.0 * np.pi),
    target=(0.0, 0.0, 0.0),
) -> np.ndarray:
    """Camera poses from the paper's distribution (Appendix V, Dex-Net 2.0 state model).

    ``r, theta, phi ~ U([0.5, 0.7] x [0, 2 pi) x [0.01 pi, 0.1 pi])`` in spherical coordinates
    about ``target`` (polar angle from world +z), with the optical axis through ``target``.

    Parameters
    ----------
    n : int
        Number of poses.
    rng : numpy.random.Generator
    radius_m, polar_rad, azimuth_rad : (2,) float
        Uniform bounds of the distance to the target, polar angle and azimuth.
    target : (3,) float
        World point the optical axis passes through (the table centre).

    Returns
    -------
    T_world_camera : (n, 4, 4) float64
    """
    if int(n) != n or n < 0:
        raise CameraError(f"sample_camera_poses: n={n!r} must be a non-negative integer")
    for name, (lo, hi) in (("radius_m", radius_m), ("polar_rad", polar_rad)):
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo <= hi):
            raise CameraError(f"sample_camera_poses: {name}={(lo, hi)!r} must be 0 <= low <= high")
    if radius_m[0] <= 0:
        raise CameraError(f"sample_camera_poses: radius_m={radius_m!r} must be > 0")
    n = int(n)
    r = rng.uniform(radius_m[0], radius_m[1], n)
    theta = rng.uniform(azimuth_rad[0], azimuth_rad[1], n)
    phi = rng.uniform(polar_rad[0], polar_rad[1], n)
    target = np.asarray(target, dtype=np.float64).reshape(3)
    eyes = target + np.stack(
        [r * np.sin(phi) * np.cos(theta), r * np.sin(phi) * np.sin(theta), r * np.cos(phi)],
        axis=1,
    )
    if n == 0:
        return np.zeros((0, 4, 4))
    return create_look_at_batch(eyes, target)
