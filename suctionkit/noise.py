"""The paper's depth sensor noise model (Appendix V, after Dex-Net 2.0).

``y = alpha * y_hat + eps`` with ``alpha ~ Gamma(shape=1000, scale=0.001)`` (one draw per image,
mean 1, std about 3 %) and ``eps`` a zero-mean spatially correlated Gaussian field with
``sigma = 0.005`` m.

The Gaussian process is approximated as the authors' code does: i.i.d. Gaussian samples on a
grid ``gp_rescale_factor`` times coarser than the image, upsampled bicubically (OpenCV). This is a
smooth field whose correlation falls to about zero at a lag of twice the grid spacing; the
authors' training configuration (GQCNN-3.0, on 32 x 32 thumbnails) uses a factor of 4. Bicubic
interpolation lowers the variance between grid nodes; with ``gp_preserve_std`` (default) each
pixel is rescaled by its exact interpolation-weight norm so every pixel has standard deviation
``gp_sigma_m``, as the paper's model states (the authors' code skips this, so its pixels range
between about 0.6 and 1 sigma). Missing pixels (0 or NaN) stay missing.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from suctionkit.config import ConfigMixin
from suctionkit.errors import ConfigError
from suctionkit.image import DepthImage, validate_depth

log = logging.getLogger(__name__)

RESIZE_CHANNELS = 128
"""Most channels OpenCV's Python ``resize`` accepts in one image."""


@dataclass(frozen=True)
class DepthNoise(ConfigMixin):
    """Parameters of the depth noise model; defaults are the paper's (Appendix V).

    Examples
    --------
    >>> DepthNoise().gamma_mean
    1.0
    >>> quiet = DepthNoise(gp_enabled=False)
    """

    gamma_shape: float = 1000.0
    """Shape k of the multiplicative Gamma noise alpha (paper)."""
    gamma_scale: float = 0.001
    """Scale theta of alpha; k * theta = 1 keeps depth unbiased (paper)."""
    gp_sigma_m: float = 0.005
    """Standard deviation of the additive correlated noise eps, metres (paper)."""
    gp_rescale_factor: float = 4.0
    """Spacing, in pixels of the image the noise is applied to, of the coarse grid of i.i.d.
    samples that is upsampled bicubically to approximate the Gaussian process (authors'
    GQCNN-3.0 training config: 4, applied to 32 x 32 thumbnails). On a full 640 x 480 image
    that is later cut into 96 px crops scaled to 32 px, a factor of 12 gives the same noise in
    thumbnail space."""
    gp_preserve_std: bool = True
    """Rescale the upsampled field so every pixel has std ``gp_sigma_m`` exactly."""
    gamma_enabled: bool = True
    gp_enabled: bool = True

    def __post_init__(self) -> None:
        checks = {
            "gamma_shape": self.gamma_shape > 0,
            "gamma_scale": self.gamma_scale > 0,
            "gp_sigma_m": self.gp_sigma_m >= 0,
            "gp_rescale_factor": self.gp_rescale_factor >= 1,
        }
        self.check_ranges(checks, "gamma parameters > 0, gp_sigma_m >= 0, gp_rescale_factor >= 1")
        if self.gp_sigma_m > 0.1:
            raise ConfigError(
                f"DepthNoise.gp_sigma_m={self.gp_sigma_m!r} m is implausibly large; it is in "
                "metres (the paper's value is 0.005)"
            )

    @property
    def gamma_mean(self) -> float:
        return self.gamma_shape * self.gamma_scale

    @property
    def gamma_std(self) -> float:
        return float(np.sqrt(self.gamma_shape) * self.gamma_scale)


def _coarse_shape(shape: tuple[int, int], factor: float) -> tuple[int, int]:
    return max(int(shape[0] / factor), 1), max(int(shape[1] / factor), 1)


@lru_cache(maxsize=32)
def _interp_std(shape: tuple[int, int], coarse: tuple[int, int]) -> np.ndarray:
    """(H, W) float32 std of a bicubically upsampled unit-variance white field, per pixel.

    The resize is separable and linear, ``U = U_y (x) U_x``, so the variance at (i, j) is
    ``sum_k U_y[i, k]^2 * sum_l U_x[j, l]^2``; each factor comes from resizing an identity.
    """
    import cv2

    H, W = shape
    h, w = coarse
    Ux = cv2.resize(np.eye(w, dtype=np.float64), (W, w), interpolation=cv2.INTER_CUBIC)  # (w, W)
    Uy = cv2.resize(np.eye(h, dtype=np.float64), (h, H), interpolation=cv2.INTER_CUBIC)  # (H, h)
    var = np.outer(np.sum(Uy**2, axis=1), np.sum(Ux**2, axis=0))
    std = np.sqrt(var).astype(np.float32)
    std.setflags(write=False)
    return std


def sample_gp_noise(
    shape: tuple[int, ...], rng: np.random.Generator, noise: DepthNoise = DepthNoise()
) -> np.ndarray:
    """Draws of the correlated additive noise field eps.

    Parameters
    ----------
    shape : (H, W) or (N, H, W)
        One field, or a batch of N independent fields.
    rng : numpy.random.Generator
    noise : DepthNoise

    Returns
    -------
    eps : (H, W) or (N, H, W) float32, metres
    """
    import cv2

    shape = tuple(int(s) for s in shape)
    if len(shape) not in (2, 3):
        raise ConfigError(f"sample_gp_noise shape={shape} must be (H, W) or (N, H, W)")
    H, W = shape[-2:]
    coarse = _coarse_shape((H, W), noise.gp_rescale_factor)
    field = rng.standard_normal(shape[:-2] + coarse, dtype=np.float32)
    if coarse == (H, W):
        return field * np.float32(noise.gp_sigma_m)
    if len(shape) == 2:
        up = cv2.resize(field, (W, H), interpolation=cv2.INTER_CUBIC)
    else:
        # A batch is resized as a multi-channel image, RESIZE_CHANNELS channels at a time.
        stack = np.moveaxis(field, 0, -1)
        up = np.empty(shape, dtype=np.float32)
        for start in range(0, shape[0], RESIZE_CHANNELS):
            part = np.ascontiguousarray(stack[..., start : start + RESIZE_CHANNELS])
            res = cv2.resize(part, (W, H), interpolation=cv2.INTER_CUBIC)
            up[start : start + part.shape[-1]] = np.moveaxis(res.reshape(H, W, -1), -1, 0)
    if noise.gp_preserve_std:
        up *= _gain((H, W), coarse, float(noise.gp_sigma_m))
    else:
        up *= np.float32(noise.gp_sigma_m)
    return up


@lru_cache(maxsize=32)
def _gain(shape: tuple[int, int], coarse: tuple[int, int], sigma: float) -> np.ndarray:
    """(H, W) float32 ``sigma / std`` of the upsampled unit field (one multiply per pixel)."""
    gain = (np.float32(sigma) / _interp_std(shape, coarse)).astype(np.float32)
    gain.setflags(write=False)
    return gain


def apply_depth_noise(depth, rng: np.random.Generator, noise: DepthNoise = DepthNoise()):
    """Noisy copy of a depth image: ``y = alpha * y_hat + eps`` on valid pixels.

    Parameters
    ----------
    depth : DepthImage, (H, W) array or (N, H, W) array
        Clean depth in metres; 0 or NaN pixels stay as they are. A batch (for example training
        thumbnails) gets an independent alpha and eps per image, in one vectorised call.
    rng : numpy.random.Generator
    noise : DepthNoise

    Returns
    -------
    DepthImage or float32 array
        Same type and shape as the input. A DepthImage keeps its camera and mask; rendered
        normals are dropped (they describe the clean surface). Pixels the noise would push to
        depth <= 0 become missing (0).
    """
    if not isinstance(noise, DepthNoise):
        raise ConfigError(f"noise must be a DepthNoise, got {type(noise)}")
    if isinstance(depth, DepthImage):
        noisy = _apply(depth.depth_m, rng, noise)
        return DepthImage._from_trusted(noisy, depth.intrinsics, depth.T_world_camera, depth.mask)
    arr = np.asarray(depth)
    if arr.ndim == 3 and arr.shape[2] == 1:  # (H, W, 1): one image with a channel axis
        arr = arr[..., 0]
    if arr.ndim == 3:
        if arr.shape[0] == 0:
            return arr.astype(np.float32)
        # Validate as one tall image: same checks (finite, >= 0, some valid, metres).
        flat = validate_depth(arr.reshape(-1, arr.shape[-1]), "apply_depth_noise depth batch")
        return _apply(flat.reshape(arr.shape), rng, noise)
    return _apply(validate_depth(arr, "apply_depth_noise depth"), rng, noise)


def _apply(y: np.ndarray, rng: np.random.Generator, noise: DepthNoise) -> np.ndarray:
    valid = np.isfinite(y) & (y > 0)
    out = y.copy()
    if noise.gamma_enabled:
        if y.ndim == 2:
            out *= np.float32(rng.gamma(noise.gamma_shape, noise.gamma_scale))
        else:
            alpha = rng.gamma(noise.gamma_shape, noise.gamma_scale, size=len(y))
            out *= alpha.astype(np.float32)[:, None, None]
    if noise.gp_enabled and noise.gp_sigma_m > 0:
        out += sample_gp_noise(y.shape, rng, noise)
    if not valid.all():
        out = np.where(valid, out, y)
    pushed = valid & ~(out > 0)
    if pushed.any():
        log.debug("apply_depth_noise: %d pixels pushed to depth <= 0 become missing", pushed.sum())
        out[pushed] = 0.0
    return out.astype(np.float32, copy=False)
