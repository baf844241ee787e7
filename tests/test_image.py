"""Depth images, point clouds, depth file I/O, normals and table segmentation."""

from __future__ import annotations

import numpy as np
import pytest

from suctionkit.camera import CameraIntrinsics, create_look_at
from suctionkit.errors import DepthError
from suctionkit.image import (
    DepthImage,
    PointCloud,
    compute_normals_from_depth,
    compute_normals_open3d,
    load_depth,
    remove_table,
    save_depth,
    segment_object,
)

SMALL = CameraIntrinsics(fx=100.0, fy=100.0, cx=31.5, cy=23.5, width=64, height=48)


def plane_depth(cam, normal, point):
    """Analytic z-depth of the plane n . x = n . p at every pixel."""
    rays = cam.compute_pixel_rays().astype(np.float64)
    return (np.dot(normal, point) / (rays @ np.asarray(normal, float))).astype(np.float32)


def test_valid_mask_and_point_cloud():
    depth = np.full((48, 64), 0.5, np.float32)
    depth[0, 0] = 0.0
    depth[1, 1] = np.nan
    im = DepthImage(depth, SMALL)
    assert im.valid_mask.sum() == 48 * 64 - 2
    cloud = im.to_point_cloud()
    assert cloud.shape == (48, 64) and cloud.frame == "camera"
    assert np.all(np.isnan(cloud.points[[0, 65]]))
    np.testing.assert_allclose(
        cloud.points[64 * 23 + 31], [-0.5 / 100 * 0.5, -0.5 / 100 * 0.5, 0.5]
    )
    compact = im.to_point_cloud(organized=False)
    assert len(compact) == 48 * 64 - 2 and compact.shape is None


def test_world_point_cloud_uses_pose():
    T = create_look_at([0, 0, 0.5], [0, 0, 0])
    im = DepthImage(np.full((48, 64), 0.5, np.float32), SMALL, T)
    world = im.to_point_cloud("world")
    np.testing.assert_allclose(world.points[:, 2], 0.0, atol=1e-6)
    with pytest.raises(DepthError, match="T_world_camera"):
        DepthImage(im.depth_m, SMALL).to_point_cloud("world")


def test_from_point_cloud_roundtrip_and_zbuffer():
    depth = plane_depth(SMALL, [0.2, 0.1, -1.0], [0, 0, 0.6])
    im = DepthImage(depth, SMALL)
    again = DepthImage.from_point_cloud(im.to_point_cloud(), SMALL)
    np.testing.assert_allclose(again.depth_m, depth, rtol=1e-6)
    # Unorganised: two points on one pixel, the nearer wins.
    cloud = PointCloud(np.array([[0.0, 0.0, 0.7], [0.0, 0.0, 0.4]]), "camera")
    im2 = DepthImage.from_point_cloud(cloud, CameraIntrinsics(100, 100, 1, 1, 3, 3))
    assert im2.depth_m[1, 1] == pytest.approx(0.4) and im2.depth_m.sum() == pytest.approx(0.4)


def test_point_cloud_open3d_roundtrip():
    pts = np.array([[0, 0, 1.0], [np.nan, np.nan, np.nan], [0.1, 0.2, 0.3]])
    cloud = PointCloud(pts, "world")
    back = PointCloud.from_open3d(cloud.to_open3d(), "world")
    np.testing.assert_allclose(back.points, pts[[0, 2]])
    T = np.eye(4)
    T[:3, 3] = [1, 2, 3]
    np.testing.assert_allclose(back.transformed(T, "x").points, pts[[0, 2]] + [1, 2, 3])


@pytest.mark.parametrize(
    "depth, match",
    [
        (np.zeros((48, 64), np.float32), "no valid pixel"),
        (np.full((48, 64), np.nan, np.float32), "no valid pixel"),
        (np.full((48, 63), 0.5, np.float32), "shape"),
        (np.full((48, 64), 600.0, np.float32), "millimetres"),
        (np.full((48, 64), -0.5, np.float32), "negative"),
        (np.full((48, 64), np.inf, np.float32), "infinite"),
    ],
)
def test_bad_depth_is_named(depth, match):
    with pytest.raises(DepthError, match=match):
        DepthImage(depth, SMALL)


def test_with_depth_drops_normals_keeps_mask():
    im = DepthImage(np.full((48, 64), 0.5, np.float32), SMALL, mask=np.ones((48, 64), bool))
    im = im.with_normals(compute_normals_from_depth(im))
    noisy = im.with_depth(im.depth_m + 0.001)
    assert noisy.normals_camera is None and noisy.mask is not None
    assert im.with_mask(None).mask is None


def test_depth_file_roundtrips(tmp_path):
    depth = plane_depth(SMALL, [0.0, 0.3, -1.0], [0, 0, 0.6])
    depth[3, 4] = 0.0
    for name in ("d.npy", "d.tiff"):
        save_depth(tmp_path / name, depth)
        np.testing.assert_array_equal(load_depth(tmp_path / name, SMALL), depth)
    save_depth(tmp_path / "d.png", depth)
    png = load_depth(tmp_path / "d.png", SMALL)
    np.testing.assert_allclose(png, depth, atol=0.5e-3 + 1e-7)
    assert png[3, 4] == 0.0


def test_load_depth_unit_mistakes(tmp_path):
    np.save(tmp_path / "mm.npy", np.full((4, 4), 612.0, np.float32))
    with pytest.raises(DepthError, match="millimetres"):
        load_depth(tmp_path / "mm.npy")
    np.testing.assert_allclose(load_depth(tmp_path / "mm.npy", units="mm"), 0.612)
    np.save(tmp_path / "mm16.npy", np.full((4, 4), 612, np.uint16))
    np.testing.assert_allclose(load_depth(tmp_path / "mm16.npy"), 0.612)
    np.save(tmp_path / "m.npy", np.full((4, 4), 0.6, np.float32))
    with pytest.raises(DepthError, match="looks like metres"):
        load_depth(tmp_path / "m.npy", units="mm")
    with pytest.raises(DepthError, match="shape"):
        load_depth(tmp_path / "m.npy", SMALL)
    with pytest.raises(DepthError, match="unsupported"):
        load_depth(tmp_path / "m.jpg")


def test_normals_of_tilted_plane_face_camera():
    n_true = np.array([0.3, -0.2, -1.0])
    n_true /= np.linalg.norm(n_true)
    im = DepthImage(plane_depth(SMALL, n_true, [0, 0, 0.6]), SMALL)
    normals = compute_normals_from_depth(im)
    assert normals.shape == (48, 64, 3) and normals.dtype == np.float32
    np.testing.assert_allclose(normals.reshape(-1, 3), np.tile(n_true, (48 * 64, 1)), atol=1e-4)
    o3d_normals = compute_normals_open3d(im.to_point_cloud(), radius_m=0.02)
    np.testing.assert_allclose(o3d_normals, np.tile(n_true, (48 * 64, 1)), atol=1e-3)


def test_normals_at_step_stay_on_each_side():
    depth = np.full((48, 64), 0.6, np.float32)
    depth[:, 32:] = 0.5  # a raised block: step between columns 31 and 32
    normals = compute_normals_from_depth(DepthImage(depth, SMALL))
    np.testing.assert_allclose(normals[:, 30:34].reshape(-1, 3), [[0, 0, -1]] * 48 * 4, atol=1e-5)


def block_scene():
    """Camera 0.6 m above the table looking down at a 4 cm tall block in the middle."""
    T = create_look_at([0, 0, 0.6], [0, 0, 0])
    depth = np.full((48, 64), 0.6, np.float32)
    depth[18:30, 26:38] = 0.56
    return DepthImage(depth, SMALL, T)


@pytest.mark.parametrize("method", ["bounds", "ransac"])
def test_segment_object_finds_block(method, rng):
    im = block_scene()
    mask = segment_object(im, method=method, rng=rng)
    expected = np.zeros((48, 64), bool)
    expected[18:30, 26:38] = True
    np.testing.assert_array_equal(mask, expected)


def test_remove_table_keeps_block_points(rng):
    im = block_scene()
    cloud = remove_table(im.to_point_cloud("world"), method="bounds")
    assert cloud.shape == (48, 64) and cloud.valid.sum() == 12 * 12
    flat = remove_table(im.to_point_cloud("camera", organized=False), "ransac", rng=rng)
    assert len(flat) == 12 * 12
    np.testing.assert_allclose(flat.points[:, 2], 0.56, rtol=1e-6)


def test_segment_object_empty_raises():
    im = DepthImage(
        np.full((48, 64), 0.6, np.float32), SMALL, create_look_at([0, 0, 0.6], [0, 0, 0])
    )
    with pytest.raises(DepthError, match="above the table"):
        segment_object(im)


def test_smoothed_normals_of_plane_exact_up_to_mask_border():
    n_true = np.array([0.2, 0.3, -1.0])
    n_true /= np.linalg.norm(n_true)
    depth = plane_depth(SMALL, n_true, [0, 0, 0.6])
    depth[:, :20] = 0.7  # a different surface left of the mask
    mask = np.zeros((48, 64), bool)
    mask[10:40, 20:50] = True
    normals = compute_normals_from_depth(
        DepthImage(depth, SMALL), smoothing_px=3.0, smoothing_mask=mask
    )
    np.testing.assert_allclose(normals[mask], np.tile(n_true, (mask.sum(), 1)), atol=2e-4)


def test_smoothing_reduces_normal_noise(rng):
    from suctionkit.noise import apply_depth_noise

    im = DepthImage(np.full((48, 64), 0.6, np.float32), SMALL)
    noisy = apply_depth_noise(im, rng)

    def median_error(smoothing):
        n = compute_normals_from_depth(noisy, smoothing_px=smoothing)[8:-8, 8:-8]
        return np.median(np.degrees(np.arccos(np.clip(-n[..., 2], -1, 1))))

    assert median_error(4.0) < 0.5 * median_error(0.0)


def test_crop_keeps_geometry():
    depth = plane_depth(SMALL, [0.1, 0.2, -1.0], [0, 0, 0.6])
    im = DepthImage(depth, SMALL, mask=np.ones((48, 64), bool))
    sub = im.crop(10, 30, 5, 45)
    assert sub.shape == (20, 40) and sub.intrinsics.width == 40 and sub.mask.shape == (20, 40)
    full = im.to_point_cloud().points.reshape(48, 64, 3)[10:30, 5:45]
    np.testing.assert_allclose(sub.to_point_cloud().points.reshape(20, 40, 3), full, rtol=1e-6)
    with pytest.raises(DepthError, match="empty"):
        im.crop(30, 10, 0, 5)


def test_depth_png_errors(tmp_path):
    import cv2

    cv2.imwrite(str(tmp_path / "rgb.png"), np.full((4, 4), 7, np.uint8))
    with pytest.raises(DepthError, match="8-bit"):
        load_depth(tmp_path / "rgb.png")
    far = np.ones((4, 4), np.float32)
    far[0, 0] = 70.0  # beyond 65.535 m
    with pytest.raises(DepthError, match="16-bit"):
        save_depth(tmp_path / "far.png", far)
    with pytest.raises(DepthError, match="no such"):
        load_depth(tmp_path / "missing.npy")
