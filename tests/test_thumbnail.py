"""Rotated depth thumbnails and pose features on analytic gradient images."""

from __future__ import annotations

import numpy as np
import pytest

from suctionkit.camera import CameraIntrinsics
from suctionkit.errors import GraspError
from suctionkit.grasp import SuctionGrasps
from suctionkit.image import DepthImage
from suctionkit.thumbnail import compute_image_axes, compute_pose_features, compute_thumbnails

N = 300
CAM = CameraIntrinsics(fx=300.0, fy=300.0, cx=(N - 1) / 2, cy=(N - 1) / 2, width=N, height=N)
C = (N - 1) / 2  # centre pixel coordinate (between pixels for even N)
U, V = np.meshgrid(np.arange(N, dtype=np.float64), np.arange(N, dtype=np.float64))
GRADIENT_U = DepthImage((0.5 + 0.001 * U).astype(np.float32), CAM)  # depth grows with column
GRADIENT_V = DepthImage((0.5 + 0.001 * V).astype(np.float32), CAM)  # depth grows with row


def grasp_at_centre(approach, pixel=(150.0, 150.0)):
    z = 0.5
    point = CAM.deproject([pixel], [z])
    return SuctionGrasps.from_arrays(point, [approach], frame="camera", pixels=[pixel])


def expected(centre, axis, image_grad, out=32, crop=96):
    """The thumbnail of a linear depth image, by the definition of the rotated grid."""
    s = crop / out
    m = (out - 1) / 2
    i, j = np.meshgrid(np.arange(out), np.arange(out), indexing="ij")
    a = np.asarray(axis, float)
    perp = np.array([a[1], -a[0]])
    u = centre[0] + s * (j - m) * perp[0] + s * (i - m) * a[0]
    v = centre[1] + s * (j - m) * perp[1] + s * (i - m) * a[1]
    return 0.5 + 0.001 * (u if image_grad == "u" else v)


@pytest.mark.parametrize(
    "approach, axis",
    [
        ([0.3, 0.0, 1.0], [1.0, 0.0]),  # tilted toward +x: projects along +u
        ([-0.3, 0.0, 1.0], [-1.0, 0.0]),
        ([0.0, 0.3, 1.0], [0.0, 1.0]),
        ([0.2, 0.2, 1.0], [np.sqrt(0.5), np.sqrt(0.5)]),
    ],
)
def test_thumbnail_rotates_with_approach(approach, axis):
    pixel = (150.0, 150.0)
    g = grasp_at_centre(approach, pixel)
    np.testing.assert_allclose(compute_image_axes(g, CAM.fx, CAM.fy), [axis], atol=0.02)
    true_axis = compute_image_axes(g, CAM.fx, CAM.fy)[0]
    for image, grad in ((GRADIENT_U, "u"), (GRADIENT_V, "v")):
        th = compute_thumbnails(image, g)
        assert th.shape == (1, 32, 32) and th.dtype == np.float32
        np.testing.assert_allclose(th[0], expected(pixel, true_axis, grad), atol=2e-5)


def test_approach_along_u_puts_gradient_down_the_middle_column():
    g = grasp_at_centre([0.3, 0.0, 1.0], pixel=(C, C))  # on the optical axis: no perspective
    th = compute_thumbnails(GRADIENT_U, g)[0]
    column = th[:, 15]
    assert np.all(np.diff(column) > 0)  # depth grows down the middle column
    np.testing.assert_allclose(np.diff(column), 0.003, rtol=1e-3)  # 3 image px per thumb px
    np.testing.assert_allclose(th[16, :], th[16, 0], atol=1e-6)  # constant across


def test_head_on_approach_keeps_image_orientation():
    g = grasp_at_centre([0.0, 0.0, 1.0], pixel=(C, C))  # along the viewing ray
    np.testing.assert_allclose(compute_image_axes(g, CAM.fx, CAM.fy), [[0.0, 1.0]])
    th = compute_thumbnails(GRADIENT_U, g)[0]
    np.testing.assert_allclose(th, expected((C, C), [0, 1], "u"), atol=2e-5)


def test_batch_equals_singles_and_no_downsampling_path(rng):
    pixels = rng.uniform(60, 240, size=(50, 2))
    approaches = rng.normal(size=(50, 3)) * [0.3, 0.3, 0.0] + [0, 0, 1]
    pts = CAM.deproject(pixels, np.full(50, 0.5))
    g = SuctionGrasps.from_arrays(pts, approaches, frame="camera", pixels=pixels)
    batch = compute_thumbnails(GRADIENT_U, g)
    buffer = np.full((50, 32, 32), np.nan, np.float32)
    assert compute_thumbnails(GRADIENT_U, g, out=buffer) is buffer
    np.testing.assert_array_equal(buffer, batch)
    singles = np.concatenate([compute_thumbnails(GRADIENT_U, g[i]) for i in range(0, 50, 7)])
    np.testing.assert_array_equal(batch[::7], singles)
    axes = compute_image_axes(g, CAM.fx, CAM.fy)
    full = compute_thumbnails(GRADIENT_U, g, crop_px=32, out_px=32)
    for k in (0, 13, 49):
        np.testing.assert_allclose(
            full[k], expected(pixels[k], axes[k], "u", out=32, crop=32), atol=2e-5
        )


@pytest.mark.parametrize("missing", [False, True])
def test_large_thumbnails_beyond_opencvs_map_width(missing):
    """A thumbnail of 200 x 200 samples (over OpenCV's 32767 map columns when laid out one
    thumbnail per row; the dense GQ-CNN asks for such crops) matches its definition."""
    depth = GRADIENT_U.depth_m.copy()
    if missing:
        depth[:5, :5] = np.nan  # the weighted path
    im = DepthImage(depth, CAM)
    g = SuctionGrasps.concatenate(
        [grasp_at_centre([0.3, 0.0, 1.0]), grasp_at_centre([0.0, 0.3, 1.0])]
    )
    th = compute_thumbnails(im, g, crop_px=200, out_px=200)
    axes = compute_image_axes(g, CAM.fx, CAM.fy)
    for k in range(2):
        np.testing.assert_allclose(
            th[k, 20:-20, 20:-20],
            expected((150.0, 150.0), axes[k], "u", out=200, crop=200)[20:-20, 20:-20],
            atol=2e-5,
        )


def test_missing_depth_and_outside_image(rng):
    depth = GRADIENT_U.depth_m.copy()
    depth[:, :150] = np.nan  # left half missing
    im = DepthImage(depth, CAM)
    g = grasp_at_centre([0.0, 0.3, 1.0], pixel=(150.0, 150.0))  # axis (0, 1): columns along +u
    axis = compute_image_axes(g, CAM.fx, CAM.fy)[0]
    th = compute_thumbnails(im, g, missing_value=-1.0)[0]
    assert np.all(th[:, :14] == -1.0)  # left of the centre: missing
    np.testing.assert_allclose(th[:, 18:], expected((150, 150), axis, "u")[:, 18:], atol=2e-5)
    # Approach = viewing ray + 0.3 y: the image axis is exactly (0, 1) anywhere in the image.
    ray = CAM.deproject([[2.0, 2.0]], [1.0])[0]
    corner = grasp_at_centre(ray + [0.0, 0.3, 0.0], pixel=(2.0, 2.0))
    np.testing.assert_allclose(compute_image_axes(corner, CAM.fx, CAM.fy), [[0.0, 1.0]], atol=1e-9)
    th = compute_thumbnails(GRADIENT_U, corner, missing_value=-1.0)[0]
    assert np.all(th[:15, :15] == -1.0) and np.all(th[17:, 17:] > 0)


def test_pose_features():
    g = SuctionGrasps.from_arrays(
        [[0.0, 0.0, 0.6], [0.1, 0.0, 0.55]], [[0, 0, 1], [np.sin(0.3), 0, np.cos(0.3)]], "camera"
    )
    f = compute_pose_features(g)
    assert f.dtype == np.float32 and f.shape == (2, 2)
    np.testing.assert_allclose(f, [[0.6, 0.0], [0.55, 0.3]], atol=1e-6)
    with pytest.raises(GraspError, match="camera"):
        compute_pose_features(g.transformed(np.eye(4), "world"))


def test_thumbnail_input_errors():
    g = SuctionGrasps.from_arrays([[0, 0, 0.5]], [[0, 0, 1]], "camera")
    with pytest.raises(GraspError, match="pixels"):
        compute_thumbnails(GRADIENT_U, g)
    assert compute_thumbnails(GRADIENT_U, SuctionGrasps.empty("camera")).shape == (0, 32, 32)
