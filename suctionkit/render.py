"""Depth rendering by ray casting a scene (Open3D ``RaycastingScene``, Embree).

One ray per pixel centre, in the OpenCV camera frame. The ray directions have unit z, so the
ray parameter of a hit is the z-depth directly. The table plane z = 0 is intersected
analytically for every pixel; Embree casts only the rays inside the image rectangle that bounds
the projected objects' bounding boxes, which is a small part of a typical image. The paper
rendered with OSMesa; a ray cast gives the same z-buffer without an OpenGL context.
"""

from __future__ import annotations

import logging

import numpy as np

from suctionkit.camera import CameraIntrinsics
from suctionkit.errors import CameraError
from suctionkit.geometry import invert_transform, transform_points
from suctionkit.image import DepthImage
from suctionkit.scene import Scene

log = logging.getLogger(__name__)


def _object_window(scene: Scene, intrinsics: CameraIntrinsics, T_camera_world: np.ndarray):
    """Pixel window ``(v0, v1, u0, u1)`` (half-open) bounding the projected objects, or the whole
    image when a bounding box reaches behind the camera; None when no object can be seen."""
    H, W = intrinsics.shape
    if len(scene) == 0 and len(scene.fixtures) == 0:
        return None
    b = np.concatenate([scene.bounds_world, scene.fixtures])  # (K + B, 2, 3)
    idx = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    corners = np.stack([b[:, idx[:, 0], 0], b[:, idx[:, 1], 1], b[:, idx[:, 2], 2]], -1)
    corners_cam = transform_points(T_camera_world, corners.reshape(-1, 3))
    if np.any(corners_cam[:, 2] <= 1e-6):
        return 0, H, 0, W
    px = intrinsics.project(corners_cam)
    u0 = max(int(np.floor(px[:, 0].min())) - 1, 0)
    u1 = min(int(np.ceil(px[:, 0].max())) + 2, W)
    v0 = max(int(np.floor(px[:, 1].min())) - 1, 0)
    v1 = min(int(np.ceil(px[:, 1].max())) + 2, H)
    if u0 >= u1 or v0 >= v1:
        return None
    return v0, v1, u0, u1


def _table_depth(scene: Scene, intrinsics: CameraIntrinsics, T: np.ndarray):
    """(H, W) float32 z-depth of the table plane z = 0 (inf where not hit) and whether the
    whole image sees the table."""
    H, W = intrinsics.shape
    if scene.table_size_m is None:
        return None, False
    R, c = T[:3, :3], T[:3, 3]
    xs = ((np.arange(W) - intrinsics.cx) / intrinsics.fx).astype(np.float32)
    ys = ((np.arange(H) - intrinsics.cy) / intrinsics.fy).astype(np.float32)
    # World z-component of each pixel ray (x, y, 1): linear in x and y.
    dz = (np.float32(R[2, 0]) * xs)[None, :] + (np.float32(R[2, 1]) * ys + np.float32(R[2, 2]))[
        :, None
    ]
    with np.errstate(divide="ignore"):
        t = np.float32(-c[2]) / dz
    hx, hy = scene.table_size_m[0] / 2, scene.table_size_m[1] / 2

    def inside(x, y):
        d = R @ np.array([x, y, 1.0])
        if d[2] == 0 or -c[2] / d[2] <= 0:
            return False
        hit = c + (-c[2] / d[2]) * d
        return abs(hit[0]) <= hx and abs(hit[1]) <= hy

    # Hits of the image rectangle's rays on the plane form a convex quadrilateral when all four
    # corners hit in front of the camera: if the corners lie on the table, so does every pixel.
    full = all(inside(x, y) for x in (xs[0], xs[-1]) for y in (ys[0], ys[-1]))
    if not full:
        t[~(t > 0)] = np.inf
        X = c[0] + t * ((R[0, 0] * xs)[None, :] + (R[0, 1] * ys + R[0, 2])[:, None])
        Y = c[1] + t * ((R[1, 0] * xs)[None, :] + (R[1, 1] * ys + R[1, 2])[:, None])
        with np.errstate(invalid="ignore"):
            t[~((np.abs(X) <= hx) & (np.abs(Y) <= hy))] = np.inf
    return t, full


def render_depth(
    scene: Scene,
    intrinsics: CameraIntrinsics,
    T_world_camera: np.ndarray,
    compute_normals: bool = True,
) -> DepthImage:
    """Render the z-depth, object mask and surface normals seen by a camera.

    Parameters
    ----------
    scene : Scene
        Objects and table; the objects' ray-casting structure is built on first use and cached.
    intrinsics : CameraIntrinsics
    T_world_camera : (4, 4) float
        Camera pose (OpenCV camera frame).
    compute_normals : bool
        Fill ``normals_camera`` from the hit triangles' normals (and the table's), oriented
        toward the camera.

    Returns
    -------
    DepthImage
        ``depth_m`` 0 where a ray hits nothing; ``mask`` true on object pixels; the pose and
        intrinsics attached.

    Raises
    ------
    CameraError
        Malformed pose, or no ray hits anything.
    """
    import open3d as o3d

    T = np.asarray(T_world_camera, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise CameraError(f"T_world_camera must be a finite (4, 4) transform, got {T.shape}")
    H, W = intrinsics.shape
    R = T[:3, :3]
    table_t, table_full = _table_depth(scene, intrinsics, T)
    depth = np.full((H, W), np.inf, dtype=np.float32) if table_t is None else table_t
    mask = np.zeros((H, W), dtype=bool)
    normals = None
    if compute_normals:
        normals = np.empty((H, W, 3), dtype=np.float32)
        if table_t is None:
            normals.fill(np.nan)
        else:
            n_table = R[2, :] if T[2, 3] > 0 else -R[2, :]  # R^T (0, 0, +-1), facing the camera
            row = np.empty((W, 3), dtype=np.float32)
            row[...] = n_table  # broadcasting a whole row at a time is ~20x faster than (3,)
            normals[...] = row[None]
            if not table_full:
                normals[~np.isfinite(table_t)] = np.nan

    window = _object_window(scene, intrinsics, invert_transform(T))
    if window is not None:
        v0, v1, u0, u1 = window
        dirs = np.ascontiguousarray(intrinsics.compute_pixel_rays()[v0:v1, u0:u1]).reshape(-1, 3)
        Rf = R.astype(np.float32)
        rays = np.empty((len(dirs), 6), dtype=np.float32)
        rays[:, :3] = T[:3, 3].astype(np.float32)
        for i in range(3):  # world directions R d, column by column
            np.multiply(dirs[:, 0], Rf[i, 0], out=rays[:, 3 + i])
            rays[:, 3 + i] += dirs[:, 1] * Rf[i, 1]
            rays[:, 3 + i] += dirs[:, 2] * Rf[i, 2]
        hits = scene.raycasting_scene.cast_rays(o3d.core.Tensor.from_numpy(rays))
        t_hit = hits["t_hit"].numpy().reshape(v1 - v0, u1 - u0)
        sub = depth[v0:v1, u0:u1]
        nearer = t_hit < sub  # the object in front of the table (inf where missed)
        sub[nearer] = t_hit[nearer]
        if len(scene.fixtures):  # fixtures (ids K on) are seen, but are not objects
            ids = hits["geometry_ids"].numpy().reshape(v1 - v0, u1 - u0)
            mask[v0:v1, u0:u1] = nearer & (ids < len(scene))
        else:
            mask[v0:v1, u0:u1] = nearer
        if compute_normals and nearer.any():
            n_world = hits["primitive_normals"].numpy()[nearer.reshape(-1)]
            d_hit = dirs[nearer.reshape(-1)]
            n_cam = n_world @ Rf  # rows R^T n (a few thousand rows: plain matmul is fine)
            flip = np.einsum("ij,ij->i", n_cam, d_hit) > 0
            n_cam[flip] *= -1.0
            normals[v0:v1, u0:u1][nearer] = n_cam
    if not table_full:
        hit = np.isfinite(depth)
        if not hit.any():
            raise CameraError(
                "render_depth: no ray hits the scene; check T_world_camera (it must look at the "
                f"table or the objects), got camera at {T[:3, 3].tolist()}"
            )
        depth[~hit] = 0.0
    return DepthImage._from_trusted(depth, intrinsics, T, mask, normals)
