"""Ray-cast depth rendering and scenes: analytic box and sphere scenes."""

from __future__ import annotations

import numpy as np
import pytest

from suctionkit.camera import CameraIntrinsics, create_look_at, sample_camera_poses
from suctionkit.errors import CameraError, ConfigError
from suctionkit.geometry import invert_transform, transform_points, transform_vectors
from suctionkit.mesh import create_sphere
from suctionkit.render import render_depth
from suctionkit.scene import Scene, create_scene, sample_object_pose

CAM = CameraIntrinsics.primesense()
H_CAM = 0.6  # camera height above the table, metres
BOX_H = 0.05


@pytest.fixture(scope="module")
def box_image(box):
    scene = create_scene(box, box.stable_poses[0])
    return render_depth(scene, CAM, create_look_at([0, 0, H_CAM], [0, 0, 0]))


def test_box_top_and_table_depth(box, box_image):
    im = box_image
    assert box.stable_poses[0][2, 3] == pytest.approx(BOX_H / 2)  # box rests on the table
    assert im.depth_m.dtype == np.float32 and im.shape == (480, 640)
    # Pixels around the principal point see the top face at H - h.
    np.testing.assert_allclose(im.depth_m[239:241, 319:321], H_CAM - BOX_H, rtol=1e-6)
    np.testing.assert_allclose(im.depth_m[0, 0], H_CAM, rtol=1e-6)
    # The top face's edge x = 0.05 m projects to u = cx + fx * 0.05 / (H - h) = 367.23.
    u_edge = CAM.cx + CAM.fx * 0.05 / (H_CAM - BOX_H)
    last_in, first_out = int(np.floor(u_edge)), int(np.floor(u_edge)) + 1
    assert (last_in, first_out) == (367, 368)
    assert im.depth_m[240, last_in] == pytest.approx(H_CAM - BOX_H, rel=1e-6)
    assert im.depth_m[240, first_out] == pytest.approx(H_CAM, rel=1e-6)
    assert im.mask[240, last_in] and not im.mask[240, first_out]
    # The mask is the projected square: 2 * 48 px across (319.5 +- 47.7).
    assert im.mask.sum() == 96 * 96


def test_box_normals_face_camera(box_image):
    n = box_image.normals_camera
    assert n.shape == (480, 640, 3) and n.dtype == np.float32
    np.testing.assert_allclose(n[240, 320], [0, 0, -1], atol=1e-6)  # top face
    np.testing.assert_allclose(n[5, 5], [0, 0, -1], atol=1e-6)  # table


def test_box_point_cloud_heights(box_image):
    world = box_image.to_point_cloud("world").points.reshape(480, 640, 3)
    np.testing.assert_allclose(world[box_image.mask][:, 2], BOX_H, atol=1e-6)
    np.testing.assert_allclose(world[~box_image.mask][:, 2], 0.0, atol=1e-6)


def test_known_point_lands_on_its_pixel_from_sampled_cameras(box, rng):
    """From the paper's camera distribution the top-face centre appears where projection says."""
    scene = create_scene(box, box.stable_poses[0])
    top = np.array([[0.0, 0.0, BOX_H]])
    for T in sample_camera_poses(3, rng):
        im = render_depth(scene, CAM, T)
        p_cam = transform_points(invert_transform(T), top)
        u, v = np.rint(CAM.project(p_cam)[0]).astype(int)
        assert im.mask[v, u]
        # The top is planar, so the depth at the pixel centre differs only by sub-pixel offset.
        assert im.depth_m[v, u] == pytest.approx(p_cam[0, 2], abs=2e-3)


def test_sphere_normals_match_geometry():
    sphere = create_sphere(0.03, subdivisions=4, mass_kg=0.1)
    T = np.eye(4)
    T[2, 3] = 0.03
    im = render_depth(create_scene(sphere, T), CAM, create_look_at([0.05, 0, 0.5], [0, 0, 0]))
    pts = im.to_point_cloud("world").points.reshape(480, 640, 3)[im.mask]
    true_world = (pts - [0, 0, 0.03]) / 0.03
    true_cam = transform_vectors(invert_transform(im.T_world_camera), true_world)
    got = im.normals_camera[im.mask]
    cos = np.sum(got * true_cam, axis=1)
    assert np.median(cos) > 0.999 and cos.min() > 0.98  # faceted mesh
    assert np.all(np.sum(got * transform_points(invert_transform(im.T_world_camera), pts), 1) < 0)


def test_render_without_normals_and_missing_scene(box):
    scene = create_scene(box, box.stable_poses[0])
    im = render_depth(scene, CAM, create_look_at([0, 0, H_CAM], [0, 0, 0]), compute_normals=False)
    assert im.normals_camera is None
    no_table = Scene((box,), box.stable_poses[:1], table_size_m=None)
    im = render_depth(no_table, CAM, create_look_at([0, 0, H_CAM], [0, 0, 0]))
    assert im.depth_m[0, 0] == 0 and im.valid_mask.sum() == im.mask.sum() == 96 * 96
    with pytest.raises(CameraError, match="no ray"):
        render_depth(scene, CAM, create_look_at([0, 0, H_CAM], [0, 0, 2.0]))


def test_table_fills_view_of_every_sampled_camera(box, rng):
    scene = create_scene(box, sample_object_pose(box, rng))
    T = create_look_at([0.216, 0.0, 0.666], [0, 0, 0])  # r = 0.7 m at polar 0.1 pi, worst case
    assert render_depth(scene, CAM, T).valid_mask.all()


def test_sample_object_pose_distribution(box, rng):
    poses = np.stack([sample_object_pose(box, rng) for _ in range(300)])
    com = transform_points(poses, np.broadcast_to(box.center_of_mass, (300, 3)))
    assert np.all(np.abs(com[:, :2]) <= 0.1 + 1e-12)
    assert np.abs(com[:, :2]).max() > 0.09  # spans the square
    lowest = np.array([transform_points(T, box.vertices)[:, 2].min() for T in poses[:20]])
    np.testing.assert_allclose(lowest, 0.0, atol=1e-9)  # resting on the table
    yaw = np.arctan2(poses[:, 1, 0], poses[:, 0, 0])
    assert np.ptp(yaw) > 5.5  # U[0, 2 pi)


def test_scene_validates():
    with pytest.raises(ConfigError, match="poses"):
        Scene((), np.eye(4)[None])


def brute_force_render(scene, T):
    """Every pixel ray cast against the objects and an explicit two-triangle table."""
    import open3d as o3d

    rs = o3d.t.geometry.RaycastingScene()
    for i, obj in enumerate(scene.objects):
        rs.add_triangles(
            o3d.core.Tensor(scene.vertices_world(i).astype(np.float32)),
            o3d.core.Tensor(obj.faces.astype(np.uint32)),
        )
    hx, hy = scene.table_size_m[0] / 2, scene.table_size_m[1] / 2
    quad = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]], np.float32)
    rs.add_triangles(
        o3d.core.Tensor(quad), o3d.core.Tensor(np.array([[0, 1, 2], [0, 2, 3]], np.uint32))
    )
    dirs = CAM.compute_pixel_rays().reshape(-1, 3).astype(np.float64) @ T[:3, :3].T
    rays = np.hstack([np.broadcast_to(T[:3, 3], dirs.shape), dirs]).astype(np.float32)
    hits = rs.cast_rays(o3d.core.Tensor(rays))
    t = hits["t_hit"].numpy().reshape(480, 640)
    ids = hits["geometry_ids"].numpy().reshape(480, 640)
    return np.where(np.isfinite(t), t, 0.0), np.isfinite(t) & (ids < len(scene.objects))


@pytest.mark.parametrize("seed", [0, 1])
def test_window_and_analytic_table_match_brute_force(seed):
    rng = np.random.default_rng(seed)
    obj = create_sphere(0.03, subdivisions=3, mass_kg=0.1)
    objs = [obj, obj]
    poses = [sample_object_pose(o, rng) for o in objs]
    scene = Scene(tuple(objs), np.stack(poses), table_size_m=(0.6, 0.5))  # edge in view
    for T in sample_camera_poses(2, rng):
        im = render_depth(scene, CAM, T)
        depth, mask = brute_force_render(scene, T)
        np.testing.assert_array_equal(im.mask, mask)
        np.testing.assert_allclose(im.depth_m, depth, atol=1e-5)
        assert (im.depth_m == 0).any()  # the small table's edge is in view
        assert np.all(np.isnan(im.normals_camera[im.depth_m == 0]))
