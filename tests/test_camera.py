"""Camera intrinsics, projection and the paper's camera pose distribution."""

from __future__ import annotations

import json

import numpy as np
import pytest

from suctionkit.camera import CameraIntrinsics, create_look_at, sample_camera_poses
from suctionkit.errors import CameraError
from suctionkit.geometry import invert_transform, transform_points


@pytest.fixture
def cam():
    return CameraIntrinsics.primesense()


def test_primesense_preset(cam):
    assert (cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height) == (
        525.0,
        525.0,
        319.5,
        239.5,
        640,
        480,
    )
    np.testing.assert_array_equal(cam.K, [[525, 0, 319.5], [0, 525, 239.5], [0, 0, 1]])


def test_project_known_point(cam):
    # x = 0.1 m right, z = 0.525 m: 100 px right of the principal point.
    px = cam.project([[0.1, -0.05, 0.525], [0.0, 0.0, -1.0]])
    np.testing.assert_allclose(px[0], [419.5, 189.5])
    assert np.all(np.isnan(px[1]))


def test_deproject_then_project_is_identity(cam, rng):
    pixels = rng.uniform([0, 0], [640, 480], size=(200, 2))
    depth = rng.uniform(0.3, 2.0, size=200)
    points = cam.deproject(pixels, depth)
    np.testing.assert_allclose(points[:, 2], depth)
    np.testing.assert_allclose(cam.project(points), pixels, atol=1e-9)


def test_deproject_missing_depth_is_nan(cam):
    points = cam.deproject([[1, 2], [3, 4]], [0.0, np.nan])
    assert np.all(np.isnan(points))


def test_pixel_rays_match_deproject(cam):
    rays = cam.compute_pixel_rays()
    assert rays.shape == (480, 640, 3) and rays.dtype == np.float32
    np.testing.assert_allclose(rays[10, 20], cam.deproject([[20, 10]], [1.0])[0], rtol=1e-6)


def test_json_roundtrip(cam, tmp_path):
    path = tmp_path / "cam.json"
    cam.save_json(path)
    assert CameraIntrinsics.load_json(path) == cam
    assert json.loads(path.read_text())["fx"] == 525.0


def test_camera_info_roundtrip(cam, tmp_path):
    info = cam.to_camera_info()
    assert info["K"][0] == 525.0 and len(info["P"]) == 12 and info["width"] == 640
    assert CameraIntrinsics.from_camera_info(info) == cam
    # ROS 2 spells the matrices in lower case.
    ros2 = {"width": 640, "height": 480, "k": info["K"], "d": [], "distortion_model": "plumb_bob"}
    assert CameraIntrinsics.from_camera_info(ros2) == cam
    (tmp_path / "info.json").write_text(json.dumps(info))
    assert CameraIntrinsics.load_json(tmp_path / "info.json") == cam


def test_camera_info_rejects_distortion(cam):
    info = cam.to_camera_info()
    info["D"] = [0.1, 0, 0, 0, 0]
    with pytest.raises(CameraError, match="distortion"):
        CameraIntrinsics.from_camera_info(info)


def test_open3d_roundtrip(cam):
    o3d_cam = cam.to_open3d()
    assert o3d_cam.width == 640
    assert CameraIntrinsics.from_open3d(o3d_cam) == cam


def test_resize_keeps_pixel_centres(cam):
    half = cam.resize(0.5)
    assert (half.width, half.height) == (320, 240)
    np.testing.assert_allclose([half.fx, half.cx, half.cy], [262.5, 159.5, 119.5])
    p = [[0.05, 0.02, 0.6]]
    np.testing.assert_allclose(half.project(p), (cam.project(p) + 0.5) * 0.5 - 0.5)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"fx": -1.0}, "fx"),
        ({"width": 0}, "width"),
        ({"cy": np.nan}, "cy"),
        ({"height": 2.5}, "height"),
    ],
)
def test_bad_intrinsics_named(kwargs, name):
    params = dict(fx=500.0, fy=500.0, cx=1.0, cy=1.0, width=4, height=4) | kwargs
    with pytest.raises(CameraError, match=name):
        CameraIntrinsics(**params)


def test_look_at_straight_down():
    T = create_look_at([0.1, 0.2, 0.6], [0.1, 0.2, 0.0])
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-12)  # optical axis down
    np.testing.assert_allclose(np.linalg.det(T[:3, :3]), 1.0)
    # The target is on the optical axis, 0.6 m ahead.
    np.testing.assert_allclose(
        transform_points(invert_transform(T), [[0.1, 0.2, 0.0]]), [[0, 0, 0.6]], atol=1e-12
    )


def test_look_at_keeps_world_up_at_image_top():
    T = create_look_at([0.0, -1.0, 0.5], [0.0, 0.0, 0.0])
    cam_y_world = T[:3, 1]  # image down
    assert cam_y_world[2] < 0


def test_sample_camera_poses_distribution(rng):
    T = sample_camera_poses(2000, rng)
    assert T.shape == (2000, 4, 4)
    eyes = T[:, :3, 3]
    r = np.linalg.norm(eyes, axis=1)
    polar = np.arccos(eyes[:, 2] / r)
    assert r.min() >= 0.5 and r.max() <= 0.7
    assert polar.min() >= 0.01 * np.pi - 1e-9 and polar.max() <= 0.1 * np.pi + 1e-9
    assert abs(r.mean() - 0.6) < 0.01
    # Each optical axis passes through the table centre.
    cam_target = transform_points(invert_transform(T), np.zeros(3))
    np.testing.assert_allclose(cam_target[:, :2], 0.0, atol=1e-9)
    np.testing.assert_allclose(cam_target[:, 2], r)
    np.testing.assert_allclose(np.linalg.det(T[:, :3, :3]), 1.0)


def test_sample_camera_poses_reproducible():
    a = sample_camera_poses(5, np.random.default_rng(3))
    b = sample_camera_poses(5, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    with pytest.raises(CameraError, match="n="):
        sample_camera_poses(-1, np.random.default_rng(0))
