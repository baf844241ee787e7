"""Depth images and point clouds: containers, file I/O, normals and table segmentation.

Depth is float32 z-depth in metres (not range along the ray); ``0`` or ``NaN`` marks a missing
pixel. Camera frame is OpenCV's (x right, y down, z forward) and pixels are ``(u, v)`` =
(column, row). ``T_world_camera`` maps camera-frame points into the world frame (world z-up,
table plane at z = 0).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from suctionkit.camera import CameraIntrinsics
from suctionkit.errors import DepthError
from suctionkit.geometry import invert_transform, normalize, transform_points, transform_vectors

log = logging.getLogger(__name__)

MAX_DEPTH_M = 20.0
"""Largest plausible depth in metres; a depth image whose valid pixels mostly exceed this is
taken to be in millimetres (a common mistake with 16-bit sensor images)."""
MIN_DEPTH_MM = 20.0
"""Smallest plausible depth in millimetres; a "millimetre" image below this is in metres."""
DEPTH_SUFFIXES = (".npy", ".png", ".tif", ".tiff", ".exr")


def _check_units_m(depth: np.ndarray, name: str) -> None:
    """Raise if a metre depth image looks like millimetres (its median valid depth > 20 m)."""
    # The median of a strided subsample is enough to tell metres from millimetres.
    step = max(1, int(np.sqrt(depth.size / 20000)))
    sub = depth[::step, ::step] if depth.ndim == 2 else depth
    valid = sub[np.isfinite(sub) & (sub > 0)]
    if valid.size == 0:
        valid = depth[np.isfinite(depth) & (depth > 0)]
    if valid.size and float(np.median(valid)) > MAX_DEPTH_M:
        raise DepthError(
            f"{name}: median depth {float(np.median(valid)):.1f} looks like millimetres, but "
            f"metres are expected (at most {MAX_DEPTH_M:g} m); divide by 1000 or load with "
            "units='mm'"
        )


def validate_depth(depth, name: str = "depth", shape: tuple[int, int] | None = None):
    """Check a depth array and return it as float32 metres.

    Parameters
    ----------
    depth : (H, W) array-like
        Depth in metres, ``0`` or ``NaN`` for missing pixels. A trailing channel axis of size 1
        is dropped.
    name : str
        How the input is called in error messages.
    shape : (H, W), optional
        Required shape (from the intrinsics).

    Returns
    -------
    depth_m : (H, W) float32

    Raises
    ------
    DepthError
        Not 2-D, wrong shape, non-numeric, infinite or negative values, no valid pixel at all,
        or values that look like millimetres.
    """
    arr = np.asarray(depth)
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[..., 0]
    if arr.ndim != 2:
        raise DepthError(f"{name} must be a 2-D (H, W) image, got shape {arr.shape}")
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise DepthError(f"{name} must hold numbers, got dtype {arr.dtype}")
    if shape is not None and arr.shape != tuple(shape):
        raise DepthError(f"{name} has shape {arr.shape} but the intrinsics say {tuple(shape)}")
    arr = arr.astype(np.float32, copy=False)
    if np.any(np.isinf(arr)):
        raise DepthError(f"{name} holds {int(np.isinf(arr).sum())} infinite values; use NaN or 0")
    if np.any(arr < 0):
        raise DepthError(
            f"{name} holds {int((arr < 0).sum())} negative depths (min {float(np.nanmin(arr))});"
            " depth must be >= 0, with 0 or NaN for missing"
        )
    if not np.any(arr > 0):
        raise DepthError(f"{name} has no valid pixel (all zero or NaN)")
    _check_units_m(arr, name)
    return arr


# ------------------------------------------------------------------------- point clouds
@dataclass(frozen=True, eq=False)
class PointCloud:
    """Points in a named frame, optionally organised as an image.

    Attributes
    ----------
    points : (N, 3) float64
        Points; rows are NaN where an organised cloud has no data.
    frame : str
        Frame the points are expressed in (``"camera"``, ``"world"``, ...).
    normals : (N, 3) float64 or None
        Unit normals, NaN where unknown.
    shape : (H, W) or None
        Image shape of an organised cloud (``N == H * W``, row-major), None otherwise.
    """

    points: np.ndarray
    frame: str = "camera"
    normals: np.ndarray | None = None
    shape: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        points = np.asarray(self.points, dtype=np.float64)
        if points.size == 0:
            points = points.reshape(0, 3)
        if points.ndim != 2 or points.shape[1] != 3:
            raise DepthError(f"PointCloud.points must have shape (N, 3), got {points.shape}")
        object.__setattr__(self, "points", points)
        if self.normals is not None:
            normals = np.asarray(self.normals, dtype=np.float64)
            if normals.shape != points.shape:
                raise DepthError(
                    f"PointCloud.normals has shape {normals.shape}, points {points.shape}"
                )
            object.__setattr__(self, "normals", normals)
        if self.shape is not None:
            shape = tuple(int(s) for s in self.shape)
            if len(shape) != 2 or shape[0] * shape[1] != len(points):
                raise DepthError(
                    f"PointCloud.shape={self.shape} does not match {len(points)} points"
                )
            object.__setattr__(self, "shape", shape)

    def __len__(self) -> int:
        return len(self.points)

    @property
    def valid(self) -> np.ndarray:
        """(N,) bool: rows with finite coordinates."""
        return np.all(np.isfinite(self.points), axis=1)

    @property
    def is_organized(self) -> bool:
        return self.shape is not None

    def select(self, keep) -> PointCloud:
        """An unorganised cloud of the rows where ``keep`` (an (N,) bool or index array)."""
        return PointCloud(
            self.points[keep],
            self.frame,
            None if self.normals is None else self.normals[keep],
            None,
        )

    def compact(self) -> PointCloud:
        """An unorganised cloud of the finite points only."""
        return self.select(self.valid)

    def transformed(self, T_new_old: np.ndarray, frame: str) -> PointCloud:
        """The cloud expressed in another frame, given ``T_new_old`` (4, 4)."""
        return PointCloud(
            transform_points(T_new_old, self.points),
            frame,
            None if self.normals is None else transform_vectors(T_new_old, self.normals),
            self.shape,
        )

    def to_open3d(self):
        """``open3d.geometry.PointCloud`` of the finite points (organisation is dropped)."""
        import open3d as o3d

        keep = self.valid
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(self.points[keep]))
        if self.normals is not None:
            normals = np.nan_to_num(self.normals[keep])
            pcd.normals = o3d.utility.Vector3dVector(normals)
        return pcd

    @classmethod
    def from_open3d(cls, pcd, frame: str = "camera") -> PointCloud:
        """From an ``open3d.geometry.PointCloud`` (normals kept when present)."""
        points = np.asarray(pcd.points, dtype=np.float64)
        normals = np.asarray(pcd.normals, dtype=np.float64) if pcd.has_normals() else None
        return cls(points, frame, normals, None)


# ------------------------------------------------------------------------- depth images
@dataclass(frozen=True, eq=False)
class DepthImage:
    """A depth image with its camera.

    Attributes
    ----------
    depth_m : (H, W) float32
        z-depth in metres; 0 or NaN where missing.
    intrinsics : CameraIntrinsics
        Required; its ``(height, width)`` must match the image.
    T_world_camera : (4, 4) float64 or None
        Camera pose in the world (table at z = 0), when known.
    mask : (H, W) bool or None
        Object pixels (segmentation), when known.
    normals_camera : (H, W, 3) float32 or None
        Camera-frame unit surface normals pointing toward the camera, NaN where unknown
        (a renderer fills these from the true mesh; see :func:`compute_normals_from_depth`).

    Examples
    --------
    >>> import numpy as np
    >>> from suctionkit.camera import CameraIntrinsics
    >>> cam = CameraIntrinsics(100.0, 100.0, 1.5, 1.5, 4, 4)
    >>> im = DepthImage(np.full((4, 4), 0.5, np.float32), cam)
    >>> im.to_point_cloud().points.shape
    (16, 3)
    """

    depth_m: np.ndarray
    intrinsics: CameraIntrinsics
    T_world_camera: np.ndarray | None = None
    mask: np.ndarray | None = None
    normals_camera: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise DepthError(
                f"DepthImage.intrinsics must be a CameraIntrinsics, got {type(self.intrinsics)}"
            )
        shape = self.intrinsics.shape
        object.__setattr__(
            self, "depth_m", validate_depth(self.depth_m, "DepthImage.depth_m", shape)
        )
        if self.T_world_camera is not None:
            T = np.asarray(self.T_world_camera, dtype=np.float64)
            if T.shape != (4, 4) or not np.all(np.isfinite(T)):
                raise DepthError(
                    f"DepthImage.T_world_camera must be a finite (4, 4) transform, got {T.shape}"
                )
            object.__setattr__(self, "T_world_camera", T)
        if self.mask is not None:
            mask = np.asarray(self.mask)
            if mask.shape != shape:
                raise DepthError(f"DepthImage.mask has shape {mask.shape}, image {shape}")
            object.__setattr__(self, "mask", mask.astype(bool, copy=False))
        if self.normals_camera is not None:
            normals = np.asarray(self.normals_camera, dtype=np.float32)
            if normals.shape != shape + (3,):
                raise DepthError(
                    f"DepthImage.normals_camera has shape {normals.shape}, expected {shape + (3,)}"
                )
            object.__setattr__(self, "normals_camera", normals)

    @classmethod
    def _from_trusted(
        cls, depth_m, intrinsics, T_world_camera=None, mask=None, normals_camera=None
    ) -> DepthImage:
        """Build without validation from arrays the library just produced in the right form
        (float32 depth of the intrinsics' shape, float64 pose, bool mask, float32 normals)."""
        im = object.__new__(cls)
        for name, value in (
            ("depth_m", depth_m),
            ("intrinsics", intrinsics),
            ("T_world_camera", T_world_camera),
            ("mask", mask),
            ("normals_camera", normals_camera),
        ):
            object.__setattr__(im, name, value)
        return im

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth_m.shape

    @property
    def height(self) -> int:
        return self.depth_m.shape[0]

    @property
    def width(self) -> int:
        return self.depth_m.shape[1]

    @property
    def valid_mask(self) -> np.ndarray:
        """(H, W) bool: finite depth > 0."""
        return np.isfinite(self.depth_m) & (self.depth_m > 0)

    @property
    def T_camera_world(self) -> np.ndarray:
        if self.T_world_camera is None:
            raise DepthError("DepthImage.T_world_camera is None; the camera pose is unknown")
        return invert_transform(self.T_world_camera)

    def with_depth(self, depth_m, keep_normals: bool = False) -> DepthImage:
        """A copy with new depth values (same camera and mask).

        Normals are dropped unless ``keep_normals``: they described the old depth (rendered
        ground-truth normals must not leak into a noisy observation).
        """
        return DepthImage(
            depth_m,
            self.intrinsics,
            self.T_world_camera,
            self.mask,
            self.normals_camera if keep_normals else None,
        )

    def with_mask(self, mask) -> DepthImage:
        """A copy with another object mask (``None`` removes it)."""
        return DepthImage(
            self.depth_m, self.intrinsics, self.T_world_camera, mask, self.normals_camera
        )

    def with_normals(self, normals_camera) -> DepthImage:
        """A copy with other camera-frame normals (``None`` removes them)."""
        return DepthImage(
            self.depth_m, self.intrinsics, self.T_world_camera, self.mask, normals_camera
        )

    def crop(self, v0: int, v1: int, u0: int, u1: int) -> DepthImage:
        """The sub-image of rows ``v0:v1`` and columns ``u0:u1`` (views, not copies), with
        cropped intrinsics and the same camera pose. It may hold no valid pixel."""
        H, W = self.shape
        v0, v1, u0, u1 = max(0, int(v0)), min(H, int(v1)), max(0, int(u0)), min(W, int(u1))
        if v0 >= v1 or u0 >= u1:
            raise DepthError(f"crop rows {v0}:{v1}, columns {u0}:{u1} is empty in a {H}x{W} image")
        return DepthImage._from_trusted(
            self.depth_m[v0:v1, u0:u1],
            self.intrinsics.crop(u0, v0, u1 - u0, v1 - v0),
            self.T_world_camera,
            None if self.mask is None else self.mask[v0:v1, u0:u1],
            None if self.normals_camera is None else self.normals_camera[v0:v1, u0:u1],
        )

    def to_points_camera(self) -> np.ndarray:
        """(H, W, 3) float32 camera-frame points, NaN where depth is missing."""
        depth = np.where(self.valid_mask, self.depth_m, np.float32(np.nan))
        return depth[..., None] * self.intrinsics.compute_pixel_rays()

    def to_point_cloud(self, frame: str = "camera", organized: bool = True) -> PointCloud:
        """The depth image as a point cloud.

        Parameters
        ----------
        frame : {"camera", "world"}
            ``"world"`` needs ``T_world_camera``.
        organized : bool
            Keep one row per pixel (NaN where missing, ``shape=(H, W)``); otherwise only the
            valid pixels, row-major.

        Returns
        -------
        PointCloud
            With normals when ``normals_camera`` is set.
        """
        if frame not in ("camera", "world"):
            raise DepthError(f"to_point_cloud frame={frame!r}; use 'camera' or 'world'")
        points = self.to_points_camera().reshape(-1, 3).astype(np.float64)
        normals = None
        if self.normals_camera is not None:
            normals = self.normals_camera.reshape(-1, 3).astype(np.float64)
        cloud = PointCloud(points, "camera", normals, self.shape)
        if frame == "world":
            if self.T_world_camera is None:
                raise DepthError("to_point_cloud(frame='world') needs DepthImage.T_world_camera")
            cloud = cloud.transformed(self.T_world_camera, "world")
        return cloud if organized else cloud.select(self.valid_mask.reshape(-1))

    @classmethod
    def from_point_cloud(
        cls,
        cloud: PointCloud,
        intrinsics: CameraIntrinsics,
        T_world_camera: np.ndarray | None = None,
    ) -> DepthImage:
        """Render a point cloud into a depth image (nearest point per pixel).

        An organised camera-frame cloud of the intrinsics' shape is reshaped directly; any
        other cloud is projected (a ``"world"`` cloud needs ``T_world_camera``) and each pixel
        keeps its nearest point. Pixels without points are 0.
        """
        if cloud.frame == "world":
            if T_world_camera is None:
                raise DepthError("from_point_cloud: a 'world' cloud needs T_world_camera")
            cloud = cloud.transformed(invert_transform(T_world_camera), "camera")
        elif cloud.frame != "camera":
            raise DepthError(
                f"from_point_cloud: cloud.frame={cloud.frame!r}; use a 'camera' or 'world' cloud"
            )
        H, W = intrinsics.shape
        if cloud.shape == (H, W):
            depth = cloud.points[:, 2].reshape(H, W)
            depth = np.where(np.isfinite(depth) & (depth > 0), depth, 0.0)
            return cls(depth.astype(np.float32), intrinsics, T_world_camera)
        pts = cloud.points[cloud.valid & (cloud.points[:, 2] > 0)]
        pix = np.rint(intrinsics.project(pts)).astype(np.int64)
        inside = (pix[:, 0] >= 0) & (pix[:, 0] < W) & (pix[:, 1] >= 0) & (pix[:, 1] < H)
        pix, z = pix[inside], pts[inside, 2]
        flat = pix[:, 1] * W + pix[:, 0]
        order = np.argsort(z, kind="stable")
        first = np.unique(flat[order], return_index=True)[1]
        depth = np.zeros(H * W, dtype=np.float32)
        depth[flat[order][first]] = z[order][first]
        return cls(depth.reshape(H, W), intrinsics, T_world_camera)


# ------------------------------------------------------------------------- file I/O
def _read_float_image(path: Path) -> np.ndarray:
    suffix = path.suffix.lower()
    if suffix in (".tif", ".tiff"):
        try:
            import tifffile

            return np.asarray(tifffile.imread(str(path)))
        except ImportError:
            pass
    if suffix == ".exr":
        import os

        os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
    import cv2

    arr = cv2.imread(str(path), cv2.IMREAD_UNCHANGED | cv2.IMREAD_ANYDEPTH)
    if arr is None:
        hint = ""
        if suffix == ".exr":
            hint = " (OpenCV reads EXR only when built with it and OPENCV_IO_ENABLE_OPENEXR=1)"
        raise DepthError(f"{path}: could not be read as a depth image{hint}")
    return arr


def load_depth(
    path: str | Path,
    intrinsics: CameraIntrinsics | None = None,
    units: str = "auto",
) -> np.ndarray:
    """Read a depth image file as float32 metres.

    Parameters
    ----------
    path : str or Path
        ``.npy`` (any numeric array), 16-bit ``.png`` (millimetres, the usual sensor format),
        float ``.tif``/``.tiff`` (via tifffile or OpenCV) or ``.exr`` (where OpenCV's EXR
        support is enabled).
    intrinsics : CameraIntrinsics, optional
        When given, the image must have its shape.
    units : {"auto", "m", "mm"}
        ``"auto"``: integer images are millimetres, float images metres.

    Returns
    -------
    depth_m : (H, W) float32
        0 or NaN where missing.

    Raises
    ------
    DepthError
        Unreadable or unsupported file, wrong shape, no valid pixel, or units that contradict
        the values (a "metre" image with a median depth above 20 m, a "millimetre" image below
        20 mm).
    """
    path = Path(path)
    if units not in ("auto", "m", "mm"):
        raise DepthError(f"load_depth units={units!r}; use 'auto', 'm' or 'mm'")
    suffix = path.suffix.lower()
    if suffix not in DEPTH_SUFFIXES:
        raise DepthError(
            f"{path}: unsupported depth format {suffix!r}; use one of {DEPTH_SUFFIXES}"
        )
    if not path.is_file():
        raise DepthError(f"{path}: no such depth file")
    if suffix == ".npy":
        try:
            arr = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise DepthError(f"{path}: not a readable .npy array ({exc})") from exc
    else:
        arr = _read_float_image(path)
        if suffix == ".png" and arr.dtype == np.uint8:
            raise DepthError(
                f"{path}: an 8-bit PNG is not a depth image; expected 16-bit millimetres"
            )
    arr = np.asarray(arr)
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[..., 0]
    if arr.ndim != 2:
        raise DepthError(f"{path}: depth must be a single-channel image, got shape {arr.shape}")
    is_int = np.issubdtype(arr.dtype, np.integer)
    resolved = units if units != "auto" else ("mm" if is_int else "m")
    depth = arr.astype(np.float32)
    if resolved == "mm":
        valid = depth[np.isfinite(depth) & (depth > 0)]
        if valid.size and float(np.median(valid)) < MIN_DEPTH_MM:
            raise DepthError(
                f"{path}: median depth {float(np.median(valid)):.3g} looks like metres, but "
                "millimetres are expected; load with units='m'"
            )
        depth = depth / np.float32(1000.0)
    shape = None if intrinsics is None else intrinsics.shape
    return validate_depth(depth, str(path), shape)


def save_depth(path: str | Path, depth_m) -> None:
    """Write float32 metres to ``.npy``, ``.tif``/``.tiff`` (float32 metres) or ``.png``
    (16-bit millimetres, missing = 0; depths beyond 65.535 m are rejected)."""
    path = Path(path)
    depth = validate_depth(depth_m, "save_depth depth_m")
    suffix = path.suffix.lower()
    if suffix == ".npy":
        np.save(path, depth)
    elif suffix == ".png":
        import cv2

        mm = np.rint(np.nan_to_num(depth, nan=0.0) * 1000.0)
        if mm.max() > np.iinfo(np.uint16).max:
            raise DepthError(
                f"{path}: depth up to {float(mm.max()) / 1000:.1f} m overflows 16-bit mm"
            )
        if not cv2.imwrite(str(path), mm.astype(np.uint16)):
            raise DepthError(f"{path}: OpenCV could not write the PNG")
    elif suffix in (".tif", ".tiff"):
        try:
            import tifffile

            tifffile.imwrite(str(path), depth)
        except ImportError:
            import cv2

            if not cv2.imwrite(str(path), depth):
                raise DepthError(f"{path}: OpenCV could not write the TIFF") from None
    else:
        raise DepthError(f"{path}: cannot write {suffix!r}; use .npy, .png (mm) or .tif")


# ------------------------------------------------------------------------- normals
def compute_normals_from_depth(
    depth: DepthImage, smoothing_px: float = 0.0, smoothing_mask: np.ndarray | None = None
) -> np.ndarray:
    """Camera-frame unit normals from image-space cross products of neighbouring points.

    At each pixel the horizontal and vertical tangents are one-sided differences to the
    neighbour whose depth is closer (so normals at an object's silhouette are taken on the
    object, not across the jump to the table). With smoothing, the tangents (not the depth)
    are averaged with Gaussian weights over valid pixels of the smoothing region, which leaves
    a plane's normal exact right up to the region's border. The normal is the cross product of
    the tangents, oriented toward the camera.

    Parameters
    ----------
    depth : DepthImage
    smoothing_px : float
        Standard deviation of the Gaussian tangent averaging, in pixels; useful on noisy images.
        0 disables it.
    smoothing_mask : (H, W) bool, optional
        Average only over this region (e.g. the object mask), so that the table is not blended
        into the object; pixels outside it keep their unsmoothed normal.

    Returns
    -------
    normals : (H, W, 3) float32
        Unit normals with ``n . p < 0`` (facing the camera); NaN where the depth or both
        neighbours along an axis are missing.
    """
    if not isinstance(depth, DepthImage):
        raise DepthError(f"compute_normals_from_depth needs a DepthImage, got {type(depth)}")
    P = depth.to_points_camera()
    pad = np.pad(P, ((1, 1), (1, 1), (0, 0)), constant_values=np.nan)

    def tangent(prev, nxt):
        d_prev, d_next = P - prev, nxt - P
        jump_prev = np.abs(d_prev[..., 2])
        jump_next = np.abs(d_next[..., 2])
        jump_prev[np.isnan(jump_prev)] = np.inf
        jump_next[np.isnan(jump_next)] = np.inf
        return np.where((jump_next <= jump_prev)[..., None], d_next, d_prev)

    du = tangent(pad[1:-1, :-2], pad[1:-1, 2:])
    dv = tangent(pad[:-2, 1:-1], pad[2:, 1:-1])
    if smoothing_px > 0:
        import cv2

        region = np.isfinite(du[..., 0]) & np.isfinite(dv[..., 0])
        if smoothing_mask is not None:
            region &= np.asarray(smoothing_mask, dtype=bool)
        w = region.astype(np.float32)
        blur = {"ksize": (0, 0), "sigmaX": smoothing_px, "borderType": cv2.BORDER_CONSTANT}
        ws = np.maximum(cv2.GaussianBlur(w, **blur), 1e-12)[..., None]
        smoothed = []
        for t in (du, dv):
            ts = cv2.GaussianBlur(np.where(region[..., None], t, 0.0).astype(np.float32), **blur)
            smoothed.append(np.where(region[..., None], ts / ws, t))
        du, dv = smoothed
    n = np.cross(du, dv)
    flip = np.sum(n * P, axis=-1) > 0
    n[flip] *= -1.0
    unit, ok = normalize(n.reshape(-1, 3))
    unit = unit.reshape(n.shape).astype(np.float32)
    unit[~ok.reshape(n.shape[:2])] = np.nan
    return unit


def compute_normals_open3d(
    cloud: PointCloud, radius_m: float = 0.01, max_nn: int = 30
) -> np.ndarray:
    """Normals by Open3D's local PCA (hybrid radius / k-NN search), oriented toward the origin
    of the cloud's frame (the camera for a camera-frame cloud). For comparison with
    :func:`compute_normals_from_depth`; slower.

    Returns
    -------
    normals : (N, 3) float64
        NaN rows where the point is missing.
    """
    import open3d as o3d

    keep = cloud.valid
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud.points[keep]))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius_m, max_nn=max_nn))
    pcd.orient_normals_towards_camera_location(np.zeros(3))
    normals = np.full(cloud.points.shape, np.nan)
    normals[keep] = np.asarray(pcd.normals)
    return normals


# ------------------------------------------------------------------------- segmentation
def fit_plane_ransac(
    points: np.ndarray,
    rng: np.random.Generator,
    distance_m: float = 0.005,
    num_hypotheses: int = 256,
    max_eval_points: int = 4096,
) -> tuple[np.ndarray, float]:
    """The dominant plane of a point set by vectorised RANSAC plus a least-squares refit.

    Parameters
    ----------
    points : (N, 3) float
        Finite points, N >= 3.
    rng : numpy.random.Generator
    distance_m : float
        Inlier distance.
    num_hypotheses : int
        Plane hypotheses, scored together on a random subset of ``max_eval_points``.

    Returns
    -------
    normal : (3,) float64
        Unit plane normal (sign arbitrary).
    offset : float
        Plane ``normal . x + offset = 0``.
    """
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 3:
        raise DepthError(f"fit_plane_ransac needs at least 3 points, got {len(points)}")
    idx = rng.integers(0, len(points), size=(num_hypotheses, 3))
    a, b, c = points[idx[:, 0]], points[idx[:, 1]], points[idx[:, 2]]
    normals, ok = normalize(np.cross(b - a, c - a))
    offsets = -np.sum(normals * a, axis=1)
    sub = points[rng.choice(len(points), size=min(max_eval_points, len(points)), replace=False)]
    dist = np.abs(sub @ normals.T + offsets[None, :])
    score = np.where(ok, np.sum(dist < distance_m, axis=0), -1)
    best = int(np.argmax(score))
    inliers = np.abs(points @ normals[best] + offsets[best]) < distance_m
    if inliers.sum() >= 3:
        inl = points[inliers]
        centroid = inl.mean(axis=0)
        normal = np.linalg.svd(inl - centroid, full_matrices=False)[2][-1]
        return normal, float(-normal @ centroid)
    return normals[best], float(offsets[best])


def compute_table_mask(
    cloud: PointCloud,
    method: str = "bounds",
    rng: np.random.Generator | None = None,
    distance_m: float = 0.01,
) -> np.ndarray:
    """(N,) bool: points on or below the table.

    Parameters
    ----------
    cloud : PointCloud
        ``method="bounds"`` needs a ``"world"`` cloud (table at z = 0): table points are those
        with ``z < distance_m``. ``method="ransac"`` works in any frame: the dominant plane is
        the table and table points lie within ``distance_m`` of it or on its far side from the
        frame origin (the camera, for a camera-frame cloud).
    method : {"bounds", "ransac"}
    rng : numpy.random.Generator
        Required for ``"ransac"``.
    distance_m : float
        Height above the table below which a point counts as table. With the paper's 5 mm
        depth noise, 1 cm keeps most table pixels out of the object.
    """
    valid = cloud.valid
    table = np.zeros(len(cloud), dtype=bool)
    if method == "bounds":
        if cloud.frame != "world":
            raise DepthError(
                f"compute_table_mask(method='bounds') needs a 'world' cloud, got {cloud.frame!r}"
            )
        with np.errstate(invalid="ignore"):
            table = valid & (cloud.points[:, 2] < distance_m)
        return table
    if method == "ransac":
        if rng is None:
            raise DepthError("compute_table_mask(method='ransac') needs rng")
        pts = cloud.points[valid]
        if len(pts) < 3:
            raise DepthError(f"compute_table_mask: only {len(pts)} valid points")
        normal, offset = fit_plane_ransac(pts, rng, distance_m=distance_m / 2)
        if offset < 0:  # make the frame origin lie on the positive side
            normal, offset = -normal, -offset
        signed = pts @ normal + offset
        table[valid] = signed < distance_m
        return table
    raise DepthError(f"compute_table_mask method={method!r}; use 'bounds' or 'ransac'")


def remove_table(
    cloud: PointCloud,
    method: str = "bounds",
    rng: np.random.Generator | None = None,
    distance_m: float = 0.01,
) -> PointCloud:
    """The cloud without its table points (see :func:`compute_table_mask`).

    An organised cloud stays organised, with table points set to NaN.
    """
    table = compute_table_mask(cloud, method, rng, distance_m)
    if cloud.is_organized:
        points = cloud.points.copy()
        points[table] = np.nan
        normals = None
        if cloud.normals is not None:
            normals = cloud.normals.copy()
            normals[table] = np.nan
        return PointCloud(points, cloud.frame, normals, cloud.shape)
    return cloud.select(~table & cloud.valid)


def segment_object(
    depth: DepthImage,
    method: str | None = None,
    rng: np.random.Generator | None = None,
    distance_m: float = 0.01,
    open_px: int = 1,
    largest_component: bool = True,
) -> np.ndarray:
    """(H, W) bool object mask: valid pixels above the table.

    Parameters
    ----------
    depth : DepthImage
    method : {"bounds", "ransac"} or None
        None picks ``"bounds"`` when ``T_world_camera`` is known, else ``"ransac"``.
    rng : numpy.random.Generator
        Needed for ``"ransac"``.
    distance_m : float
        Minimum height above the table.
    open_px : int
        Radius of a morphological opening that removes noise speckle (0 disables it).
    largest_component : bool
        Keep only the largest connected component (a single object on a table).

    Raises
    ------
    DepthError
        Nothing rises above the table (the mask would be empty).
    """
    import cv2

    if method is None:
        method = "bounds" if depth.T_world_camera is not None else "ransac"
    frame = "world" if method == "bounds" else "camera"
    cloud = depth.to_point_cloud(frame=frame)
    table = compute_table_mask(cloud, method, rng, distance_m).reshape(depth.shape)
    mask = depth.valid_mask & ~table
    if open_px > 0:
        kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (2 * open_px + 1, 2 * open_px + 1))
        mask = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, kernel).astype(bool)
    if largest_component and mask.any():
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), 4)
        if count > 2:
            biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
            mask = labels == biggest
    if not mask.any():
        raise DepthError(
            f"segment_object: no pixel lies more than {distance_m} m above the table "
            f"(method={method!r}); is there an object in view?"
        )
    return mask
