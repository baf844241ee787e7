"""Online augmentation of GQ-CNN training batches: the paper's depth noise and the thumbnail
symmetries, on whole torch batches.

Symmetries
    A thumbnail's rows run along the approach's image projection. Flipping it upside down (rows)
    or rotating it by 180 degrees reverses that direction, so the signed approach angle (pose
    column 1) of *that row* is negated; a left-right flip leaves it unchanged. Each row draws its
    own transform (the authors' code drew one per batch and negated the whole batch's angle
    column).
Noise (paper Appendix V, :class:`suctionkit.noise.DepthNoise`)
    ``y = alpha y_hat + eps``: one ``alpha ~ Gamma(1000, 0.001)`` per thumbnail and a correlated
    Gaussian field ``eps`` (sigma 5 mm, i.i.d. samples on a grid ``gp_rescale_factor`` = 4 times
    coarser than the 32 px thumbnail, upsampled bicubically), the authors' GQCNN-3.0 training
    settings (like the authors' code, the upsampled field is not rescaled to a constant
    per-pixel std; ``gp_preserve_std`` is ignored). Missing pixels (0) stay missing. Unlike the
    authors' code, the gripper depth (pose column 0) gets the same ``alpha`` and the field's
    value at the grasp pixel: at test time it is read from the same noisy image.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from suctionkit.errors import ConfigError
from suctionkit.noise import DepthNoise

TRAINING_NOISE = ("auto", "none", "paper", "carmine", "gp")
"""``TrainConfig.noise`` values. ``"auto"``: the evaluation sensor's model
(:data:`suctionkit.sensor.DEFAULT_DEPTH_NOISE_PRESET`) on a dataset whose images carry no noise,
and none on a dataset that already has noise (its ``config.json`` ``noise``), so that every
path sees exactly one noise model. ``"paper"``: the authors' GQCNN-3.0 thumbnail noise (Gamma and
5 mm correlated noise on a 4 px grid). ``"carmine"``, ``"gp"``: that sensor preset
(:data:`suctionkit.sensor.DEPTH_NOISE_PRESETS`) carried into thumbnail pixels
(:func:`create_thumbnail_noise`)."""


def create_thumbnail_noise(name: str, crop_px: int, out_px: int) -> DepthNoise | None:
    """The noise model ``name`` as :func:`add_depth_noise` applies it to thumbnails.

    A sensor preset is defined on the full image; a thumbnail is a ``crop_px`` crop scaled to
    ``out_px``, so the coarse grid of its correlated field, ``gp_rescale_factor`` image pixels,
    becomes ``gp_rescale_factor * out_px / crop_px`` thumbnail pixels (4 -> 1.33 for 96 -> 32).
    The per-pixel sigma and the Gamma term are the preset's. This is the sensor's model up to
    the thumbnail's own resampling of the noisy image (which smooths the field a little more).

    Parameters
    ----------
    name : str
        ``"none"``, ``"paper"`` or a sensor preset (not ``"auto"``: resolve it first with
        :func:`suctionkit.learn.training.resolve_training_noise`).
    crop_px, out_px : int
        The dataset's thumbnail crop and output size.

    Returns
    -------
    DepthNoise or None
        None for ``"none"``.
    """
    from suctionkit.sensor import DEPTH_NOISE_PRESETS, create_depth_noise

    if name == "none":
        return None
    if name == "paper":
        return DepthNoise()  # the authors' thumbnail-space settings
    if name not in DEPTH_NOISE_PRESETS:
        raise ConfigError(
            f"training noise {name!r} is unknown; use one of {', '.join(TRAINING_NOISE)}"
        )
    sensor = create_depth_noise(name)
    factor = max(1.0, sensor.gp_rescale_factor * out_px / crop_px)
    return DepthNoise(**{**sensor.to_dict(), "gp_rescale_factor": factor})


def symmetrize(
    images: torch.Tensor, poses: torch.Tensor, generator: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Random per-row flips of thumbnails with the pose input transformed to match.

    Parameters
    ----------
    images : (N, 1, H, W) float32
    poses : (N, K) float32
        Gripper depth, signed approach angle, then any further pose inputs (kept as they are).
    generator : torch.Generator

    Returns
    -------
    images, poses
        New tensors: each row flipped upside down with probability 1/2 (angle negated) and
        left-right with probability 1/2 (both together: the 180 degree rotation).
    """
    n = images.shape[0]
    flips = torch.rand((n, 2), generator=generator) < 0.5
    up_down, left_right = flips[:, 0], flips[:, 1]
    out = torch.where(up_down.view(-1, 1, 1, 1), images.flip(2), images)
    out = torch.where(left_right.view(-1, 1, 1, 1), out.flip(3), out)
    sign = torch.where(up_down, -1.0, 1.0).to(poses.dtype)
    poses = poses.clone()
    poses[:, 1] = poses[:, 1] * sign  # further inputs (a distance) are unchanged by flips
    return out, poses


def add_depth_noise(
    images: torch.Tensor,
    poses: torch.Tensor,
    generator: torch.Generator,
    noise: DepthNoise | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The paper's depth noise on a batch of thumbnails (see the module docstring).

    Parameters
    ----------
    images : (N, 1, H, W) float32
        Depth in metres, 0 where missing.
    poses : (N, K) float32
        Gripper depth first (noised with the image); the other columns are kept.
    generator : torch.Generator
    noise : DepthNoise, optional
        Defaults to the paper's.

    Returns
    -------
    images, poses
        New tensors.
    """
    noise = DepthNoise() if noise is None else noise
    n, _, h, w = images.shape
    valid = images > 0
    out, depth = images, poses[:, 0]
    if noise.gamma_enabled:
        # torch's Gamma has no generator argument: draw standard normals and use Marsaglia-Tsang,
        # exact for shape >= 1 up to its rare rejections (probability < 1e-3 at shape 1000,
        # where the first proposal is kept anyway; the bias is far below the noise itself).
        k = noise.gamma_shape
        d = k - 1.0 / 3.0
        c = 1.0 / (9.0 * d) ** 0.5
        z = torch.randn(n, generator=generator)
        alpha = (d * (1 + c * z).clamp_min(1e-3) ** 3 * noise.gamma_scale).to(images.dtype)
        out = out * alpha.view(-1, 1, 1, 1)
        depth = depth * alpha
    if noise.gp_enabled and noise.gp_sigma_m > 0:
        gh = max(1, round(h / noise.gp_rescale_factor))
        gw = max(1, round(w / noise.gp_rescale_factor))
        coarse = torch.randn((n, 1, gh, gw), generator=generator) * noise.gp_sigma_m
        field = F.interpolate(coarse, size=(h, w), mode="bicubic", align_corners=False)
        out = out + field.to(images.dtype)
        ch, cw = h // 2, w // 2
        depth = depth + field[:, 0, ch - 1 : ch + 1, cw - 1 : cw + 1].mean(dim=(1, 2))
    out = torch.where(valid, out, torch.zeros((), dtype=images.dtype))
    poses = poses.clone()
    poses[:, 0] = depth
    return out, poses
