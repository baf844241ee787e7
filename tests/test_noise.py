"""The depth noise model has the distribution it claims (paper Appendix V)."""

from __future__ import annotations

import numpy as np
import pytest

from suctionkit.camera import CameraIntrinsics
from suctionkit.errors import ConfigError, DepthError
from suctionkit.image import DepthImage
from suctionkit.noise import DepthNoise, apply_depth_noise, sample_gp_noise

GAMMA_ONLY = DepthNoise(gp_enabled=False)
GP_ONLY = DepthNoise(gamma_enabled=False)


def test_gamma_multiplier_mean_and_variance(rng):
    n = 4000
    depth = np.full((n, 4, 4), 1.0, np.float32)  # a batch: one alpha per image
    noisy = apply_depth_noise(depth, rng, GAMMA_ONLY)
    assert noisy.shape == (n, 4, 4)
    np.testing.assert_array_equal(noisy, np.broadcast_to(noisy[:, :1, :1], noisy.shape))
    alphas = noisy[:, 0, 0]
    # Gamma(k=1000, theta=0.001): mean k theta = 1, variance k theta^2 = 1e-3.
    assert abs(alphas.mean() - 1.0) < 4 * np.sqrt(1e-3 / n)
    assert alphas.var() == pytest.approx(1e-3, rel=0.1)
    # One multiplier per image: every pixel scales alike.
    one = apply_depth_noise(depth[0] * 0.5, rng, GAMMA_ONLY)
    np.testing.assert_allclose(one, one[0, 0])


def test_single_image_gamma_is_one_draw(rng):
    ones = np.ones((4, 4), np.float32)
    alphas = [apply_depth_noise(ones, rng, GAMMA_ONLY)[0, 0] for _ in range(400)]
    assert np.var(alphas) == pytest.approx(1e-3, rel=0.25)


def test_gp_noise_pixel_std_is_sigma(rng):
    eps = sample_gp_noise((1500, 48, 64), rng)  # a batch of independent fields
    assert eps.dtype == np.float32
    assert abs(eps.mean()) < 2e-4
    std_map = eps.std(axis=0)
    # Every pixel, on or between the coarse grid nodes, has std sigma (5 mm).
    np.testing.assert_allclose(std_map, 0.005, rtol=0.12)
    assert std_map.mean() == pytest.approx(0.005, rel=0.02)


def test_gp_noise_without_std_preservation_is_weaker_between_nodes(rng):
    raw = DepthNoise(gp_preserve_std=False)
    eps = np.stack([sample_gp_noise((48, 64), rng, raw) for _ in range(1000)])
    assert eps.std() < 0.005 * 0.95


def test_gp_noise_spatial_correlation(rng):
    f = 4
    eps = sample_gp_noise((600, 64, 64), rng, DepthNoise(gp_rescale_factor=f))
    eps = eps[:, 8:-8, 8:-8]  # away from the border

    def corr(lag):
        a, b = eps[:, :, :-lag].ravel(), eps[:, :, lag:].ravel()
        return np.corrcoef(a, b)[0, 1]

    c1, c2, c4, c8, c16 = (corr(k) for k in (1, 2, 4, 8, 16))
    assert c1 > 0.85 and c1 > c2 > c4 > c8
    # Bicubic weights reach two coarse cells either side: pixels 4 cells (16 px) apart share no
    # coarse sample, so they are independent.
    assert abs(c16) < 0.03
    # Rows are correlated the same way (isotropic grid).
    r1 = np.corrcoef(eps[:, :-1, :].ravel(), eps[:, 1:, :].ravel())[0, 1]
    assert r1 == pytest.approx(c1, abs=0.03)


def test_full_model_is_unbiased_and_keeps_missing(rng):
    depth = np.full((48, 64), 0.6, np.float32)
    depth[0, :5] = 0.0
    depth[1, :5] = np.nan
    noisy = np.stack([apply_depth_noise(depth, rng) for _ in range(300)])
    assert np.all(noisy[:, 0, :5] == 0.0) and np.all(np.isnan(noisy[:, 1, :5]))
    body = noisy[:, 2:, :]
    assert body.mean() == pytest.approx(0.6, abs=2e-3)
    # Var = 0.6^2 * 1e-3 (gamma) + 0.005^2 (GP).
    assert body.var() == pytest.approx(0.36e-3 + 25e-6, rel=0.2)


def test_depth_image_in_depth_image_out(rng):
    cam = CameraIntrinsics(100.0, 100.0, 31.5, 23.5, 64, 48)
    mask = np.zeros((48, 64), bool)
    mask[10:20, 10:20] = True
    im = DepthImage(
        np.full((48, 64), 0.6, np.float32), cam, np.eye(4), mask, np.zeros((48, 64, 3), np.float32)
    )
    out = apply_depth_noise(im, np.random.default_rng(1))
    assert isinstance(out, DepthImage) and out.mask is mask and out.normals_camera is None
    again = apply_depth_noise(im, np.random.default_rng(1))
    np.testing.assert_array_equal(out.depth_m, again.depth_m)
    assert not np.array_equal(out.depth_m, im.depth_m)


def test_disabled_noise_is_identity(rng):
    depth = np.full((8, 8), 0.7, np.float32)
    off = DepthNoise(gamma_enabled=False, gp_enabled=False)
    np.testing.assert_array_equal(apply_depth_noise(depth, rng, off), depth)


def test_bad_inputs_are_named(rng):
    with pytest.raises(ConfigError, match="gp_sigma_m"):
        DepthNoise(gp_sigma_m=5.0)
    with pytest.raises(ConfigError, match="gamma_shape"):
        DepthNoise(gamma_shape=0)
    with pytest.raises(ConfigError, match="no field"):
        DepthNoise().replace(sigma=1)
    with pytest.raises(DepthError, match="no valid pixel"):
        apply_depth_noise(np.zeros((4, 4), np.float32), rng)
    with pytest.raises(DepthError, match="millimetres"):
        apply_depth_noise(np.full((4, 4), 600.0, np.float32), rng)


def test_batch_fields_are_independent_and_match_single_draws(rng):
    eps = sample_gp_noise((400, 32, 32), rng)
    # Image k and image k + 1 are uncorrelated at the same pixel.
    assert abs(np.corrcoef(eps[:-1].ravel(), eps[1:].ravel())[0, 1]) < 0.02
    single = np.stack([sample_gp_noise((32, 32), rng) for _ in range(400)])
    assert single.std() == pytest.approx(eps.std(), rel=0.05)
    lag = [np.corrcoef(e[:, :, :-2].ravel(), e[:, :, 2:].ravel())[0, 1] for e in (eps, single)]
    assert lag[0] == pytest.approx(lag[1], abs=0.03)
