"""Image grasp candidates: approach = inward normal, angle limit, margins, masks."""

from __future__ import annotations

import numpy as np
import pytest

from suctionkit.camera import CameraIntrinsics, create_look_at
from suctionkit.candidates import sample_image_grasps
from suctionkit.errors import ConfigError, DepthError
from suctionkit.image import DepthImage
from suctionkit.mesh import create_sphere
from suctionkit.render import render_depth
from suctionkit.scene import create_scene

CAM = CameraIntrinsics(fx=200.0, fy=200.0, cx=49.5, cy=39.5, width=100, height=80)


def tilted_plane(tilt_deg):
    """A plane 0.5 m ahead whose normal is tilted by ``tilt_deg`` about the camera y axis."""
    t = np.deg2rad(tilt_deg)
    normal = np.array([np.sin(t), 0.0, -np.cos(t)])  # faces the camera
    rays = CAM.compute_pixel_rays().astype(np.float64)
    depth = (normal @ [0, 0, 0.5]) / (rays @ normal)
    return DepthImage(depth.astype(np.float32), CAM, mask=np.ones((80, 100), bool)), normal


def test_plane_within_limit_gives_inward_normals(rng):
    im, normal = tilted_plane(20.0)
    g = sample_image_grasps(im, 50, rng, max_approach_angle_deg=30.0)
    assert len(g) == 50 and g.frame == "camera" and g.pixels.shape == (50, 2)
    np.testing.assert_allclose(g.approaches, np.tile(-normal, (50, 1)), atol=1e-3)
    # Points are the deprojected grasp pixels at their depths.
    rows, cols = g.pixels[:, 1].astype(int), g.pixels[:, 0].astype(int)
    np.testing.assert_allclose(g.points, CAM.deproject(g.pixels, im.depth_m[rows, cols]))
    assert len(np.unique(g.pixels, axis=0)) == 50


def test_plane_beyond_limit_gives_empty_batch(rng):
    im, _ = tilted_plane(40.0)
    g = sample_image_grasps(im, 50, rng, max_approach_angle_deg=30.0)
    assert len(g) == 0 and g.frame == "camera"
    assert len(sample_image_grasps(im, 50, rng, max_approach_angle_deg=45.0)) == 50


def test_sphere_approaches_respect_limit(rng):
    sphere = create_sphere(0.04, subdivisions=4, mass_kg=0.1)
    T = np.eye(4)
    T[2, 3] = 0.04
    cam = CameraIntrinsics.primesense()
    im = render_depth(create_scene(sphere, T), cam, create_look_at([0, 0, 0.5], [0, 0, 0]))
    g = sample_image_grasps(im, 5000, rng, max_approach_angle_deg=25.0)
    angles = np.degrees(np.arccos(g.approaches[:, 2]))
    assert angles.max() <= 25.0 + 1e-6 and angles.max() > 20.0
    # The sphere's visible disc is ~ pi (525 * 0.04 / 0.46)^2 px; only the cap within 25 degrees
    # of the axis qualifies, about sin(25 deg)^2 of it (plus projection effects): < 30 %.
    assert len(g) < 0.3 * im.mask.sum()
    assert np.all(im.mask[g.pixels[:, 1].astype(int), g.pixels[:, 0].astype(int)])


def test_margin_and_all_when_fewer_qualify(rng):
    im, _ = tilted_plane(0.0)
    g = sample_image_grasps(im, 10**6, rng, margin_px=10)
    assert len(g) == (80 - 20) * (100 - 20)
    assert g.pixels[:, 0].min() == 10 and g.pixels[:, 0].max() == 89
    assert g.pixels[:, 1].min() == 10 and g.pixels[:, 1].max() == 69


def test_explicit_mask_and_normals_override(rng):
    im, _ = tilted_plane(0.0)
    mask = np.zeros((80, 100), bool)
    mask[40, 50] = True
    g = sample_image_grasps(im, 5, rng, mask=mask)
    np.testing.assert_array_equal(g.pixels, [[50, 40]])
    normals = np.zeros((80, 100, 3), np.float32)
    normals[..., 0] = -np.sin(0.2)
    normals[..., 2] = -np.cos(0.2)
    g = sample_image_grasps(im, 5, rng, mask=mask, normals=normals)
    np.testing.assert_allclose(g.approaches, [[np.sin(0.2), 0, np.cos(0.2)]], atol=1e-6)


def test_segmentation_used_when_no_mask(rng):
    depth = np.full((80, 100), 0.6, np.float32)
    depth[30:50, 40:60] = 0.55
    im = DepthImage(depth, CAM, create_look_at([0, 0, 0.6], [0, 0, 0]))
    g = sample_image_grasps(im, 1000, rng)
    assert len(g) > 0
    np.testing.assert_allclose(g.points[:, 2], 0.55, rtol=1e-6)


def test_bad_inputs(rng):
    im, _ = tilted_plane(0.0)
    with pytest.raises(DepthError, match="empty"):
        sample_image_grasps(im, 5, rng, mask=np.zeros((80, 100), bool))
    with pytest.raises(DepthError, match="shape"):
        sample_image_grasps(im, 5, rng, mask=np.ones((8, 10), bool))
    with pytest.raises(ConfigError, match="max_approach_angle_deg"):
        sample_image_grasps(im, 5, rng, max_approach_angle_deg=120)
    with pytest.raises(DepthError, match="DepthImage"):
        sample_image_grasps(im.depth_m, 5, rng)


def test_noisy_box_top_candidates_point_down(box, rng):
    """With the paper's depth noise, smoothed normals on a flat top still point straight in."""
    from suctionkit.noise import apply_depth_noise

    cam = CameraIntrinsics.primesense()
    clean = render_depth(
        create_scene(box, box.stable_poses[0]), cam, create_look_at([0, 0, 0.6], [0, 0, 0])
    )
    noisy = apply_depth_noise(clean, rng)
    assert noisy.normals_camera is None  # estimated, not the renderer's
    g = sample_image_grasps(noisy, 500, rng, max_approach_angle_deg=60.0)
    error_deg = np.degrees(np.arccos(np.clip(g.approaches[:, 2], -1, 1)))  # truth: (0, 0, 1)
    assert np.median(error_deg) < 15.0
    unsmoothed = sample_image_grasps(
        noisy, 500, rng, max_approach_angle_deg=90.0, normal_smoothing_px=0
    )
    assert np.median(np.degrees(np.arccos(unsmoothed.approaches[:, 2]))) > 30.0
