"""What the sensor sees: one function for the evaluation and the inspector."""

from __future__ import annotations

import numpy as np
import pytest

from suctionkit.camera import CameraIntrinsics
from suctionkit.errors import ConfigError
from suctionkit.geometry import make_transform
from suctionkit.render import render_depth
from suctionkit.scene import create_scene
from suctionkit.sensor import create_depth_noise, sample_depth_image

T_BOX = make_transform(translation=[0.0, 0.0, 0.025])  # the 5 cm tall box fixture on the table


def test_clean_preset_is_the_render_and_the_camera_comes_from_its_stream(box):
    intrinsics = CameraIntrinsics.primesense()
    depth, T_cam = sample_depth_image(
        box, T_BOX, intrinsics, create_depth_noise("none"),
        np.random.default_rng(1), np.random.default_rng(2),
    )  # fmt: skip
    clean = render_depth(create_scene(box, T_BOX), intrinsics, T_cam, compute_normals=False)
    np.testing.assert_array_equal(depth.depth_m, clean.depth_m)
    np.testing.assert_array_equal(depth.mask, clean.mask)
    _, T_cam2 = sample_depth_image(
        box, T_BOX, intrinsics, create_depth_noise("carmine"),
        np.random.default_rng(1), np.random.default_rng(9),
    )  # fmt: skip
    np.testing.assert_array_equal(T_cam, T_cam2)


def test_noise_is_the_presets_and_reproducible(box):
    intrinsics = CameraIntrinsics.primesense()
    noise = create_depth_noise("carmine")
    a, T = sample_depth_image(
        box, T_BOX, intrinsics, noise, np.random.default_rng(1), np.random.default_rng(2)
    )
    b, _ = sample_depth_image(
        box, T_BOX, intrinsics, noise, np.random.default_rng(7), np.random.default_rng(2),
        T_world_camera=T,
    )  # fmt: skip
    np.testing.assert_array_equal(a.depth_m, b.depth_m)  # a fixed camera ignores camera_rng
    clean = render_depth(create_scene(box, T_BOX), intrinsics, T, compute_normals=False)
    on = clean.mask & (a.depth_m > 0)
    err = a.depth_m[on] - clean.depth_m[on]
    assert 0.6 * noise.gp_sigma_m < err.std() < 1.5 * noise.gp_sigma_m
    assert a.normals_camera is None


def test_bad_inputs_name_what_is_wrong(box):
    rng = np.random.default_rng(0)
    with pytest.raises(ConfigError, match="intrinsics must be a CameraIntrinsics"):
        sample_depth_image(box, T_BOX, None, create_depth_noise("none"), rng, rng)
    with pytest.raises(ConfigError, match="noise must be a DepthNoise"):
        sample_depth_image(box, T_BOX, CameraIntrinsics.primesense(), {}, rng, rng)
    with pytest.raises(ConfigError, match="preset 'loud' is unknown"):
        create_depth_noise("loud")


def test_the_inspector_and_the_evaluation_see_the_same_image(box):
    from evaluation.backend import SimulationBackend
    from suctionkit.inspector.app import create_inspector_scene

    backend_depth, _ = SimulationBackend().render(
        box, T_BOX, np.random.default_rng(3), np.random.default_rng(4)
    )
    scene = create_inspector_scene(
        box, np.random.default_rng(3), np.random.default_rng(4), T_world_object=T_BOX
    )
    np.testing.assert_array_equal(scene.depth.depth_m, backend_depth.depth_m)
