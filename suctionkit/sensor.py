"""What the sensor sees: an object on the table, rendered from a camera, with depth noise.

One function, :func:`sample_depth_image`, so that every part of suctionkit that shows a planner
an image (the evaluation's trials, the inspector, scripts) shows it the same image for the same
random streams: the camera pose from the paper's distribution, a ray-cast render of the scene
(object and table) and the sensor's noise. The noisy image keeps the renderer's object mask
(the paper segments the isolated object by workspace bounds) but not its true-surface normals,
which a real sensor does not measure.

Examples
--------
>>> import numpy as np
>>> from suctionkit.camera import CameraIntrinsics
>>> from suctionkit.mesh import create_box
>>> from suctionkit.noise import DepthNoise
>>> box = create_box((0.1, 0.1, 0.05))
>>> T = np.eye(4); T[2, 3] = 0.025
>>> depth, T_world_camera = sample_depth_image(
...     box, T, CameraIntrinsics.primesense(), DepthNoise(gamma_enabled=False),
...     np.random.default_rng(0), np.random.default_rng(1))
>>> depth.depth_m.shape
(480, 640)
"""

from __future__ import annotations

import numpy as np

from suctionkit.camera import CameraIntrinsics, sample_camera_poses
from suctionkit.errors import ConfigError
from suctionkit.noise import DepthNoise, apply_depth_noise

CARMINE_DEPTH_NOISE = {"gamma_enabled": False, "gp_sigma_m": 0.002}
"""A Primesense Carmine 1.09 at 0.5-0.7 m: the paper's correlated Gaussian noise structure with a
per-pixel standard deviation of 2 mm (structured-light sensors of this class measure about 1-3 mm
of depth noise at this range), and no multiplicative Gamma term (one draw of it shifts an object
0.6 m away by about 2 cm; ``evaluation.config.EvaluationConfig.depth_noise`` says more)."""
DEPTH_NOISE_PRESETS = {
    "carmine": CARMINE_DEPTH_NOISE,
    "gp": {"gamma_enabled": False},
    "paper": {},
    "none": {"gamma_enabled": False, "gp_enabled": False},
}
"""Named sensor models: ``carmine`` (default; 2 mm correlated noise), ``gp`` (the paper's 5 mm
correlated noise without its Gamma term), ``paper`` (the full training model of Appendix V:
Gamma(1000, 0.001) times the depth plus 5 mm correlated noise), ``none``."""

DEFAULT_DEPTH_NOISE_PRESET = "carmine"
"""The sensor that the evaluation and the inspector use unless told otherwise."""


def create_depth_noise(preset: str) -> DepthNoise:
    """The noise model of a named sensor preset (:data:`DEPTH_NOISE_PRESETS`).

    >>> create_depth_noise("carmine").gp_sigma_m
    0.002
    """
    if preset not in DEPTH_NOISE_PRESETS:
        raise ConfigError(
            f"depth noise preset {preset!r} is unknown; choose from {sorted(DEPTH_NOISE_PRESETS)}"
        )
    return DepthNoise(**DEPTH_NOISE_PRESETS[preset])


def sample_depth_image(
    obj,
    T_world_object: np.ndarray,
    intrinsics: CameraIntrinsics,
    noise: DepthNoise,
    camera_rng: np.random.Generator,
    noise_rng: np.random.Generator,
    T_world_camera: np.ndarray | None = None,
):
    """Render ``obj`` resting at ``T_world_object`` on the table and add the sensor's noise.

    Parameters
    ----------
    obj : ObjectModel
    T_world_object : (4, 4) float64
    intrinsics : CameraIntrinsics
        The camera (there is no default camera; the paper's is ``CameraIntrinsics.primesense()``).
    noise : DepthNoise
        The sensor's noise model (``DepthNoise(gamma_enabled=False, gp_enabled=False)`` for
        clean depth).
    camera_rng : numpy.random.Generator
        Draws the camera pose (``sample_camera_poses``); unused when ``T_world_camera`` is given.
    noise_rng : numpy.random.Generator
        Draws the depth noise.
    T_world_camera : (4, 4) float64, optional
        A fixed camera pose instead of a drawn one.

    Returns
    -------
    depth : DepthImage
        Noisy depth with intrinsics, camera pose and the object mask; no normals.
    T_world_camera : (4, 4) float64
    """
    from suctionkit.scene import create_scene

    scene = create_scene(obj, np.asarray(T_world_object, dtype=np.float64))
    return sample_scene_depth_image(scene, intrinsics, noise, camera_rng, noise_rng, T_world_camera)


def sample_scene_depth_image(
    scene,
    intrinsics: CameraIntrinsics,
    noise: DepthNoise,
    camera_rng: np.random.Generator,
    noise_rng: np.random.Generator,
    T_world_camera: np.ndarray | None = None,
    camera_radius_m: tuple[float, float] = (0.5, 0.7),
):
    """Render a whole :class:`~suctionkit.scene.Scene` (one object, or a heap in a bin with its
    walls) and add the sensor's noise; :func:`sample_depth_image` for a scene.

    Parameters
    ----------
    scene : Scene
    intrinsics, noise, camera_rng, noise_rng, T_world_camera
        As for :func:`sample_depth_image`.
    camera_radius_m : (2,) float
        Range of the drawn camera's distance to the world origin (the paper's 0.5-0.7 m by
        default; a bin's camera stands farther back to see the whole bin).

    Returns
    -------
    depth : DepthImage
        Noisy depth with intrinsics, camera pose and the object mask (objects only, never
        fixtures); no normals.
    T_world_camera : (4, 4) float64
    """
    from suctionkit.render import render_depth

    if not isinstance(intrinsics, CameraIntrinsics):
        raise ConfigError(
            f"sample_depth_image: intrinsics must be a CameraIntrinsics, got "
            f"{type(intrinsics).__name__}"
        )
    if not isinstance(noise, DepthNoise):
        raise ConfigError(
            f"sample_depth_image: noise must be a DepthNoise, got {type(noise).__name__}"
        )
    if T_world_camera is None:
        T_world_camera = sample_camera_poses(1, camera_rng, radius_m=tuple(camera_radius_m))[0]
    T_world_camera = np.asarray(T_world_camera, dtype=np.float64)
    clean = render_depth(scene, intrinsics, T_world_camera, compute_normals=False)
    return apply_depth_noise(clean, noise_rng, noise), T_world_camera
