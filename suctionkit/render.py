"""Depth rendering by ray casting a scene (Open3D ``RaycastingScene``, Embree).

One ray per pixel centre, in the OpenCV camera frame. The ray directions have unit z, so the
ray parameter of the first hit is the z-depth directly. The paper rendered with OSMesa; a ray
cast gives the same z-buffer without an OpenGL context.
"""

from __future__ import annotations

import logging

import numpy as np

from suctionkit.camera import CameraIntrinsics
from suctionkit.errors import CameraError
from suctionkit.image import DepthImage
from suctionkit.scene import Scene

log = logging.getLogger(__name__)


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
        Objects and table; its ray-casting structure is built on first use and cached.
    intrinsics : CameraIntrinsics
    T_world_camera : (4, 4) float
        Camera pose (OpenCV camera frame).
    compute_normals : bool
        Fill ``normals_camera`` from the hit triangles' normals (oriented toward the camera).

    Returns
    -------
    DepthImage
        ``depth_m`` 0 where a ray hits nothing; ``mask`` true on object pixels; the pose and
        intrinsics attached.
    """
    import open3d as o3d

    T = np.asarray(T_world_camera, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise CameraError(f"T_world_camera must be a finite (4, 4) transform, got {T.shape}")
    R = T[:3, :3].astype(np.float32)
    H, W = intrinsics.shape
    dirs_camera = intrinsics.compute_pixel_rays().reshape(-1, 3)
    rays = np.empty((H * W, 6), dtype=np.float32)
    rays[:, :3] = T[:3, 3].astype(np.float32)
    # World ray directions R d, written column by column (cheaper than a strided matmul).
    for i in range(3):
        np.multiply(dirs_camera[:, 0], R[i, 0], out=rays[:, 3 + i])
        rays[:, 3 + i] += dirs_camera[:, 1] * R[i, 1]
        rays[:, 3 + i] += dirs_camera[:, 2] * R[i, 2]
    hits = scene.raycasting_scene.cast_rays(o3d.core.Tensor.from_numpy(rays))
    t_hit = hits["t_hit"].numpy()
    hit = np.isfinite(t_hit)
    depth = np.where(hit, t_hit, np.float32(0.0)).reshape(H, W)
    geometry = hits["geometry_ids"].numpy().reshape(H, W)
    mask = hit.reshape(H, W) & (geometry < len(scene.objects))
    normals_camera = None
    if compute_normals:
        n_world = hits["primitive_normals"].numpy()
        # Camera-frame normals R^T n, column by column; then flip those facing away.
        n_cam = np.empty((H * W, 3), dtype=np.float32)
        for j in range(3):
            np.multiply(n_world[:, 0], R[0, j], out=n_cam[:, j])
            n_cam[:, j] += n_world[:, 1] * R[1, j]
            n_cam[:, j] += n_world[:, 2] * R[2, j]
        facing = n_cam[:, 0] * dirs_camera[:, 0]
        facing += n_cam[:, 1] * dirs_camera[:, 1]
        facing += n_cam[:, 2]  # the pixel rays have unit z
        sign = np.where(facing > 0, np.float32(-1.0), np.float32(1.0))
        sign[~hit] = np.nan
        n_cam *= sign[:, None]
        normals_camera = n_cam.reshape(H, W, 3)
    if not hit.any():
        raise CameraError(
            "render_depth: no ray hits the scene; check T_world_camera (it must look at the "
            f"table) and the scene, got camera at {T[:3, 3].tolist()}"
        )
    return DepthImage._from_trusted(depth, intrinsics, T, mask, normals_camera)
