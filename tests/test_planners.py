"""Planner tests: analytic planarity/centroid micro-scenes, planner behaviour on rendered scenes,
and the conformance check over every registered planner."""

from __future__ import annotations

import numpy as np
import pytest

import planners
from planners.base import GraspPlan, Observation
from planners.pointcloud import (
    compute_centroid_quality,
    compute_planarity,
    compute_planarity_centroid_quality,
    compute_planarity_quality,
)
from suctionkit.errors import ConfigError, PlannerInputError
from suctionkit.grasp import SuctionGrasps

R = 0.0075  # the default cup's radius
H = 0.015  # and cone height (the default axial window)
SPACING = 0.0004


def grid(half_m=0.02, spacing=SPACING):
    """A square grid of (x, y) samples centred at the origin."""
    ticks = np.arange(-half_m, half_m + 1e-12, spacing)
    x, y = np.meshgrid(ticks, ticks)
    return x.ravel(), y.ravel()


def plane_cloud(tilt_rad=0.0):
    """The plane z = y tan(tilt) sampled on a grid uniform in (x, y)."""
    x, y = grid()
    return np.stack([x, y, y * np.tan(tilt_rad)], axis=1)


DOWN = np.array([[0.0, 0.0, -1.0]])
ORIGIN = np.zeros((1, 3))


# ----------------------------------------------------------------------------- planarity
def test_flat_plane_has_zero_error_and_full_support():
    res = compute_planarity(plane_cloud(), ORIGIN, DOWN, R, H)
    assert res.supported[0]
    assert res.rms_error_m[0] < 1e-12
    # Points inside the disc: area pi r^2 over the grid cell area, within 5 %.
    assert res.num_points[0] == pytest.approx(np.pi * R**2 / SPACING**2, rel=0.05)


@pytest.mark.parametrize("tilt_deg", [5.0, 10.0, 20.0])
def test_tilted_plane_error_is_r_tan_theta_over_2(tilt_deg):
    # Approach straight down onto z = y tan(theta). Points inside the disc have (x, y) uniform in
    # the disc (the grid is uniform in x, y); their axial offsets are y tan(theta) and the std of
    # y over a uniform disc of radius r is r / 2, so the approach-plane RMS is r tan(theta) / 2.
    theta = np.deg2rad(tilt_deg)
    res = compute_planarity(plane_cloud(theta), ORIGIN, DOWN, R, H)
    assert res.supported[0]
    assert res.rms_error_m[0] == pytest.approx(R * np.tan(theta) / 2, rel=0.03)
    # The least-squares plane ignores the tilt: the surface is a perfect plane.
    fit = compute_planarity(plane_cloud(theta), ORIGIN, DOWN, R, H, plane="fit")
    assert fit.rms_error_m[0] < 1e-9


def test_sphere_cap_error_matches_sagitta_formula():
    # On a sphere of radius Rs seen head-on, the offset from the tangent plane is
    # Rs - sqrt(Rs^2 - rho^2) ~ rho^2 / (2 Rs); rho^2 is uniform on [0, r^2] over a uniform disc,
    # so the offsets are ~uniform on [0, r^2 / (2 Rs)] with std r^2 / (2 Rs sqrt(12)).
    Rs = 0.05
    x, y = grid()
    cloud = np.stack([x, y, Rs - np.sqrt(Rs**2 - x**2 - y**2)], axis=1)
    res = compute_planarity(cloud, ORIGIN, DOWN, R, H)
    expected = R**2 / (2 * Rs * np.sqrt(12))
    assert res.supported[0]
    assert res.rms_error_m[0] == pytest.approx(expected, rel=0.05)


def test_edge_and_outside_are_unsupported():
    cloud = plane_cloud()
    half = cloud[cloud[:, 0] <= 0.0]  # half-plane x <= 0: an edge along x = 0
    # Grasps at the edge, overhanging it by r/2, 1 mm inside a full disc, and off the plane.
    pts = np.array([[0.0, 0, 0], [-R / 2, 0, 0], [-R - 1e-3, 0, 0], [0.1, 0, 0]])
    res = compute_planarity(half, pts, np.repeat(DOWN, 4, 0), R, H)
    assert res.supported.tolist() == [False, False, True, False]
    assert np.isinf(res.rms_error_m[[0, 1, 3]]).all()
    assert res.rms_error_m[2] < 1e-12
    assert res.num_points[3] == 0


def test_step_inside_the_footprint_is_not_planar():
    # A 2 mm step along x = 0: half the disc at z = 0, half at z = 2 mm -> offsets are 0 or 2 mm
    # with equal weight, RMS 1 mm about their mean.
    cloud = plane_cloud()
    cloud[cloud[:, 0] > 0, 2] += 0.002
    res = compute_planarity(cloud, ORIGIN, DOWN, R, H)
    assert res.supported[0]
    assert res.rms_error_m[0] == pytest.approx(0.001, rel=0.03)


def test_points_outside_the_axial_window_are_ignored():
    cloud = plane_cloud()
    far = cloud.copy()
    far[:, 2] -= 0.05  # a second layer 5 cm away along the approach axis
    res = compute_planarity(np.concatenate([cloud, far]), ORIGIN, DOWN, R, H)
    assert res.rms_error_m[0] < 1e-12


def test_batched_planarity_equals_one_at_a_time(rng):
    Rs = 0.03
    n = 40
    dirs = rng.normal(size=(2000 * 20, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    cloud = Rs * dirs
    idx = rng.choice(len(cloud), n, replace=False)
    points, approaches = cloud[idx], -dirs[idx]
    batch = compute_planarity(cloud, points, approaches, R, H)
    for k in range(n):
        one = compute_planarity(cloud, points[k : k + 1], approaches[k : k + 1], R, H)
        assert one.num_points[0] == batch.num_points[k]
        assert one.supported[0] == batch.supported[k]
        assert one.rms_error_m[0] == pytest.approx(batch.rms_error_m[k], abs=1e-15)


def test_empty_inputs():
    res = compute_planarity(np.zeros((0, 3)), ORIGIN, DOWN, R, H)
    assert not res.supported[0] and np.isinf(res.rms_error_m[0])
    res = compute_planarity(plane_cloud(), np.zeros((0, 3)), np.zeros((0, 3)), R, H)
    assert res.rms_error_m.shape == (0,)


def test_quality_mappings():
    assert compute_planarity_quality(np.array([0.0, 1e-3, np.inf]), 1e-3).tolist() == [
        1.0,
        0.5,
        0.0,
    ]
    assert compute_centroid_quality(np.array([0.0, 0.02]), 0.02).tolist() == [1.0, 0.5]
    q = compute_planarity_centroid_quality(
        np.array([0.0, 2e-3, np.inf, 5e-4]), np.array([0.04, 0.0, 0.0, 0.02]), 1e-3, 0.02, 0.1
    )
    # planar at 4 cm: 1/3; non-planar at the centroid: 0.1; unsupported: 0.1; planar at 2 cm: 0.5
    assert q == pytest.approx([1 / 3, 0.1, 0.1, 0.5])


# ----------------------------------------------------------------------------- interface
def test_unknown_hyperparameter_and_bad_value_are_named():
    with pytest.raises(ConfigError, match="num_candidate.*did you mean 'num_candidates'"):
        planners.create("planarity", num_candidate=10)
    with pytest.raises(ConfigError, match=r"num_candidates=0 is invalid; expected a positive"):
        planners.create("centroid", num_candidates=0)
    with pytest.raises(ConfigError, match=r"plane='best'.*one of \('approach', 'fit'\)"):
        planners.create("planarity", plane="best")
    p = planners.create("planarity")
    p.set_params(max_approach_angle_deg=120.0)  # stored as given, validated on use
    with pytest.raises(ConfigError, match=r"max_approach_angle_deg=120.0"):
        p._check_params()
    with pytest.raises(ConfigError, match="no hyperparameter"):
        p.set_params(bogus=1)


def test_get_params_round_trip_and_repr():
    p = planners.create("planarity_centroid", num_candidates=50, plane="fit")
    params = p.get_params()
    assert params["num_candidates"] == 50 and params["plane"] == "fit"
    assert repr(p) == "PlanarityCentroidPlanner(num_candidates=50, plane='fit')"
    assert p.name == "planarity_centroid"


def test_observation_validates_its_inputs(tmp_path):
    from suctionkit.camera import CameraIntrinsics
    from suctionkit.image import DepthImage

    cam = CameraIntrinsics(100.0, 100.0, 3.5, 2.5, 8, 6)
    depth = DepthImage(np.full((6, 8), 0.5, np.float32), cam)
    with pytest.raises(PlannerInputError, match=r"mask has shape \(5, 8\)"):
        Observation(depth, mask=np.zeros((5, 8), bool))
    with pytest.raises(PlannerInputError, match="T_world_object"):
        Observation(depth, T_world_object=np.eye(3))
    with pytest.raises(PlannerInputError, match="DepthImage"):
        Observation(np.zeros((6, 8)))
    obs = Observation(depth, mask=np.ones((6, 8), int))
    assert obs.mask.dtype == bool and obs.output_frame == "camera"
    with pytest.raises(PlannerInputError, match="camera pose"):
        obs.transform("world", "camera")


def test_known_model_planner_without_model_raises_naming_planner_and_missing():
    from suctionkit.camera import CameraIntrinsics
    from suctionkit.image import DepthImage

    cam = CameraIntrinsics(100.0, 100.0, 3.5, 2.5, 8, 6)
    obs = Observation(DepthImage(np.full((6, 8), 0.5, np.float32), cam, np.eye(4)))
    for name, description in planners.available().items():
        p = planners.create(name)
        if not p.requires_model:
            continue
        assert description.startswith("known model")
        with pytest.raises(PlannerInputError, match=rf"'{name}'.*object_model, T_world_object"):
            p.plan(obs, rng=0)
        with pytest.raises(PlannerInputError):
            p.score(obs, SuctionGrasps.from_arrays([[0, 0, 0.5]], [[0, 0, 1]], frame="camera"))


def test_grasp_plan_top_and_empty():
    g = SuctionGrasps.from_arrays(np.zeros((3, 3)), [[0, 0, -1]] * 3, frame="world")
    g = g.with_qualities([0.2, 0.9, 0.5])
    plan = GraspPlan(g[1], 0.9, g, "x", 1)
    assert plan.top(2).qualities.tolist() == [0.9, 0.5]
    assert plan.frame == "world" and not plan.is_empty
    e = GraspPlan.empty("camera")
    assert e.is_empty and e.quality is None and len(e.top(3)) == 0
