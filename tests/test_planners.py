"""Planner tests: analytic planarity/centroid micro-scenes, planner behaviour on rendered scenes,
and the conformance check over every registered planner."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

import planners
from planners.base import GraspPlan, Observation
from planners.pointcloud import (
    compute_centroid_quality,
    compute_planarity,
    compute_planarity_centroid_quality,
    compute_planarity_quality,
)
from suctionkit.contact import Perturbations
from suctionkit.cup import SuctionCup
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
    dirs = rng.normal(size=(8000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    cloud = Rs * dirs
    idx = rng.choice(len(cloud), n, replace=False)
    points, approaches = cloud[idx], -dirs[idx]
    tree = cKDTree(cloud)
    batch = compute_planarity(cloud, points, approaches, R, H)
    assert batch.supported.mean() > 0.5
    for k in range(n):
        one = compute_planarity(cloud, points[k : k + 1], approaches[k : k + 1], R, H, tree=tree)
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
    # planar at 4 cm: 1/3; rough at the centroid: 0.1; unsupported: 0.01; planar at 2 cm: 0.5
    assert q == pytest.approx([1 / 3, 0.1, 0.01, 0.5])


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
    d = plan.to_dict()
    assert d["quality"] == 0.9 and d["index"] == 1 and d["grasp"]["qualities"] == [0.9]
    assert len(d["candidates"]["points"]) == 3 and d["frame"] == "world"


# ----------------------------------------------------------------------------- rendered scenes
@pytest.fixture(scope="module")
def box_obs():
    """A 6 x 4 x 3 cm box lying flat, seen from 0.5 m straight above at 640 x 480."""
    from planners.testing import create_test_observation

    return create_test_observation(scale=1.0)


@pytest.fixture(scope="module")
def sphere_obs():
    """A 5 mm radius sphere (smaller than the 7.5 mm cup) on the table, seen from 0.3 m."""
    from planners.testing import create_test_observation
    from suctionkit.mesh import create_sphere

    return create_test_observation(create_sphere(0.005, 3, 0.01), camera_height_m=0.3, scale=1.0)


def _edge_distance(points_world, half_extents=(0.03, 0.02)):
    """Distance from points on the box top (box centred on the z axis) to its nearest edge."""
    return np.min(np.asarray(half_extents) - np.abs(points_world[:, :2]), axis=1)


def test_planarity_on_box_top_is_one_inside_and_zero_over_the_edge(box_obs):
    plan = planners.create("planarity", num_candidates=400).plan(box_obs, rng=1)
    c = plan.candidates
    assert c.frame == "world"
    top = np.abs(c.points[:, 2] - 0.03) < 1e-3
    assert top.mean() > 0.95  # only the top face is within 30 degrees of the optical axis
    edge = _edge_distance(c.points[top])
    q = c.qualities[top]
    inside = edge > R + 0.002
    over = edge < 0.25 * R
    assert inside.sum() > 20 and over.sum() > 5
    assert np.all(q[inside] > 0.99)  # a flat face: error ~ 0
    assert np.all(q[over] == 0.0)  # the disc overhangs the edge by > 0.4 r: unsupported
    assert plan.quality > 0.99 and _edge_distance(plan.grasp.points)[0] > 0.4 * R


def test_planarity_centroid_picks_the_top_centre(box_obs):
    plan = planners.create("planarity_centroid").plan(box_obs, rng=2)
    assert plan.grasp.points[0, 2] == pytest.approx(0.03, abs=1e-3)
    assert np.linalg.norm(plan.grasp.points[0, :2]) < 0.005
    assert plan.grasp.approaches[0] @ [0, 0, -1] > np.cos(np.deg2rad(2))
    # Planar candidates rank above every unsupported (edge) candidate.
    rms = plan.details["planarity_rms_m"]
    planar = rms <= 1e-3
    assert planar.any() and (~planar).any()
    assert plan.candidates.qualities[planar].min() > plan.candidates.qualities[~planar].max()


def test_centroid_picks_the_candidate_nearest_the_visible_centroid(box_obs):
    from planners.pointcloud import compute_object_cloud

    plan = planners.create("centroid", num_candidates=50).plan(box_obs, rng=3)
    cloud = compute_object_cloud(box_obs)
    # The visible points are the top face: their centroid is its centre.
    assert cloud.centroid == pytest.approx(
        box_obs.to_frame(
            SuctionGrasps.from_arrays([[0, 0, 0.03]], [[0, 0, -1]], frame="world"), "camera"
        ).points[0],
        abs=5e-4,
    )
    cam = box_obs.to_frame(plan.candidates, "camera")
    dist = np.linalg.norm(cam.points - cloud.centroid, axis=1)
    assert plan.index == int(np.argmin(dist))
    assert plan.quality == pytest.approx(1 / (1 + dist.min() / 0.02))


def test_point_cloud_planners_without_camera_pose_plan_in_the_camera_frame(box_obs):
    from suctionkit.image import DepthImage

    d = box_obs.depth
    obs = Observation(DepthImage(d.depth_m, d.intrinsics, None, d.mask, d.normals_camera))
    plan = planners.create("planarity_centroid").plan(obs, rng=2)
    assert plan.frame == "camera" and plan.grasp.frame == "camera"
    world = planners.create("planarity_centroid").plan(box_obs, rng=2)
    # Same pixels sampled, same choice, expressed in the two frames.
    assert plan.index == world.index
    assert box_obs.to_frame(plan.grasp.with_qualities([0.0]), "world").points == pytest.approx(
        world.grasp.points, abs=1e-9
    )


def test_empty_mask_gives_an_empty_plan(box_obs):
    obs = Observation(box_obs.depth, mask=np.zeros(box_obs.depth.depth_m.shape, bool))
    for name in ("planarity", "centroid", "planarity_centroid"):
        plan = planners.create(name).plan(obs, rng=0)
        assert plan.is_empty and plan.quality is None and len(plan.candidates) == 0


def test_reachability_filter(box_obs):
    from planners.known import compute_reachable

    g = SuctionGrasps.from_arrays(
        [
            [0.0, 0.0, 0.03],  # top centre, seen
            [0.0, 0.0, 0.0],  # bottom face, on the table
            [0.0, 0.0, 0.01],  # inside the box: hidden under the top face
            [0.0, 0.0, 0.03],  # top centre but approached sideways
            [0.5, 0.0, 0.03],  # outside the camera's view
        ],
        [[0, 0, -1], [0, 0, -1], [0, 0, -1], [1, 0, 0], [0, 0, -1]],
        frame="world",
    )
    keep, pixels = compute_reachable(box_obs, g, 30.0)
    assert keep.tolist() == [True, False, False, False, False]
    assert pixels[0] == pytest.approx([319.5, 239.5], abs=1e-6)  # straight below the camera
    keep, _ = compute_reachable(box_obs, g, 30.0, check_visibility=False)
    assert keep.tolist() == [True, False, True, False, True]


def test_pc3d_picks_the_top_centre_and_rejects_edges(box_obs):
    plan = planners.create("pc3d", num_candidates=500).plan(box_obs, rng=4)
    c = plan.candidates
    assert np.allclose(c.points[:, 2], 0.03, atol=1e-9)  # only the top face is reachable
    # Ray-cast footprint: centre + 3 rings of 8 rays; on a flat face the error is 0.
    edge = _edge_distance(c.points)
    rms = plan.details["planarity_rms_m"]
    assert np.all(rms[edge > R + 1e-4] < 1e-7)
    assert np.all(np.isinf(rms[edge < R - 1e-4]))
    assert np.linalg.norm(plan.grasp.points[0, :2]) < 0.006
    # Centroid distance is to the centre of mass, 1.5 cm below the top face.
    assert plan.details["centroid_distance_m"].min() >= 0.015 - 1e-9


def test_mesh_planarity_on_a_tilted_approach_matches_the_ring_formula(box):
    from planners.known import compute_mesh_planarity

    # Approach tilted by theta on the flat top (z = 0.025) of the 10 x 10 x 5 cm box: ray k hits
    # at axial offset ~ x_k tan(theta) where x_k = rho_k cos(phi_k) in the disc. Over the centre
    # and 3 rings (r/3, 2r/3, r) of 8 rays: sum x^2 = 4 r^2 (1 + 4 + 9) / 9 and mean x = 0,
    # so RMS = r tan(theta) sqrt(56 / 225) (to first order in the tilt; exact along v it is
    # x sin(theta)/cos(theta) measured along the tilted axis, the same expression).
    theta = np.deg2rad(8.0)
    v = np.array([[np.sin(theta), 0.0, -np.cos(theta)]])
    p = np.array([[0.0, 0.0, 0.025]])
    rms = compute_mesh_planarity(box, p, v, R, H)[0]
    assert rms == pytest.approx(R * np.tan(theta) * np.sqrt(56 / 225), rel=1e-3)
    head_on = compute_mesh_planarity(box, p, np.array([[0.0, 0, -1]]), R, H)[0]
    assert head_on < 1e-7
    edge = compute_mesh_planarity(box, np.array([[0.05, 0, 0.025]]), np.array([[0.0, 0, -1]]), R, H)
    assert np.isinf(edge[0])


def test_spring_stretch_on_box_top_and_no_seal_on_a_small_sphere(box_obs, sphere_obs):
    plan = planners.create("spring_stretch").plan(box_obs, rng=5)
    edge = _edge_distance(plan.candidates.points)
    q = plan.candidates.qualities
    # Head-on on a flat face: no spring stretches (quality 1) when the rim is on the face.
    assert np.allclose(q[edge > R + 1e-3], 1.0, atol=1e-4)  # float32 ray casts
    assert np.all(q[edge < R - 1e-3] == 0.0)  # the rim overhangs the edge: no seal
    sphere = planners.create("spring_stretch").plan(sphere_obs, rng=5)
    assert len(sphere.candidates) > 0
    assert np.all(sphere.candidates.qualities == 0.0)


def test_pc3d_on_a_small_sphere_finds_nothing_planar(sphere_obs):
    plan = planners.create("pc3d").plan(sphere_obs, rng=6)
    assert len(plan.candidates) > 0
    assert np.all(np.isinf(plan.details["planarity_rms_m"]))  # rays miss: sphere < cup
    assert plan.quality <= 0.1


def test_wrench_resistance_top_centre_holds_edges_do_not_and_ties_prefer_low_stretch(
    box_obs, sphere_obs
):
    from suctionkit.contact import compute_seal

    p = planners.create("wrench_resistance", num_candidates=400)
    plan = p.plan(box_obs, rng=7)
    q = plan.candidates.qualities
    assert set(np.unique(q)) <= {0.0, 1.0}
    edge = _edge_distance(plan.candidates.points)
    assert np.all(q[edge < R - 1e-3] == 0.0)  # no seal over the edge
    # Straight above the centre of mass (2 mm off axis at most): the weight is a pull along
    # the approach, no torque: resisted.
    centre = SuctionGrasps.from_arrays([[0.002, 0.0, 0.03]], [[0, 0, -1]], frame="world")
    assert p.score(box_obs, centre)[0] == 1.0
    # The tie-break among resisting candidates is the smallest spring stretch.
    best = q == 1.0
    assert best.any()
    stretch = plan.details["max_stretch"]
    assert stretch[plan.index] == stretch[best].min()
    grasps_object = box_obs.to_frame(plan.candidates, "object")
    assert np.allclose(compute_seal(box_obs.object_model, grasps_object).max_stretch, stretch)
    assert np.all(
        planners.create("wrench_resistance").plan(sphere_obs, rng=7).candidates.qualities == 0
    )


def test_robust_wrench_resistance_prefers_the_box_centre(box_obs, sphere_obs):
    # The paper's cup: the edge and centre numbers below are derived from its constants.
    p = planners.create(
        "robust_wrench_resistance",
        num_candidates=300,
        cup=SuctionCup.paper(),
        perturbations=Perturbations.paper(),
        mass_kg=1.0,
        num_samples=10,
    )
    plan = p.plan(box_obs, rng=8)
    q = plan.candidates.qualities
    # Values are fractions of the 10 perturbed samples.
    assert np.allclose(q * 10, np.round(q * 10))
    edge = _edge_distance(plan.candidates.points)
    assert np.all(q[edge < R - 2e-3] <= 0.2)  # over the edge: (almost) never seals
    # Head-on above the centre of mass most perturbed samples seal and hold.
    centre = SuctionGrasps.from_arrays([[0.0, 0.0, 0.03]], [[0, 0, -1]], frame="world")
    assert p.score(box_obs, centre)[0] >= 0.6
    assert plan.quality >= 0.6
    assert np.linalg.norm(plan.grasp.points[0, :2]) < 0.015
    sphere = planners.create("robust_wrench_resistance").plan(sphere_obs, rng=8)
    assert np.all(sphere.candidates.qualities == 0.0)


# ----------------------------------------------------------------------------- conformance
@pytest.fixture(scope="module")
def conformance_obs():
    from planners.testing import create_test_observation

    return create_test_observation(rng=np.random.default_rng(11))


@pytest.mark.parametrize("name", sorted(planners.available()))
def test_every_registered_planner_passes_check_planner(name, conformance_obs):
    from planners.testing import check_planner

    plan = check_planner(planners.create(name), conformance_obs)
    assert plan.planner == name


@pytest.mark.parametrize(
    "name", [n for n in sorted(planners.available()) if not planners.create(n).requires_model]
)
def test_point_cloud_planners_conform_without_camera_pose_or_mask(name, conformance_obs):
    from planners.testing import check_planner
    from suctionkit.image import DepthImage

    d = conformance_obs.depth
    # No pose, no mask: segmentation by RANSAC on the table plane, camera-frame plans.
    obs = Observation(DepthImage(d.depth_m, d.intrinsics, None, None, d.normals_camera))
    plan = check_planner(planners.create(name), obs)
    assert plan.frame == "camera"


class _GlobalRandomPlanner(planners.Planner):
    """Ignores its rng (uses NumPy's global state): not reproducible."""

    def __init__(self, *, num_candidates: int = 5):
        self.num_candidates = num_candidates

    def _sample_candidates(self, obs, context, rng):
        pts = np.random.uniform(-0.01, 0.01, size=(self.num_candidates, 3)) + [0, 0, 0.03]  # noqa: NPY002
        return SuctionGrasps.from_arrays(pts, [[0, 0, -1]] * self.num_candidates, frame="world")

    def _score(self, obs, context, grasps):
        return np.full(len(grasps), 0.5), {}


class _MutatingPlanner(_GlobalRandomPlanner):
    """Deterministic, but writes into the observation's depth image."""

    def _sample_candidates(self, obs, context, rng):
        obs.depth.depth_m[0, 0] += 0.01
        pts = rng.uniform(-0.01, 0.01, size=(self.num_candidates, 3)) + [0, 0, 0.03]
        return SuctionGrasps.from_arrays(pts, [[0, 0, -1]] * self.num_candidates, frame="world")


class _NoEmptyScenePlanner(_GlobalRandomPlanner):
    """Reproducible and consistent, but plans grasps in thin air on an empty table."""

    def _sample_candidates(self, obs, context, rng):
        pts = rng.uniform(-0.01, 0.01, size=(self.num_candidates, 3)) + [0, 0, 0.03]
        return SuctionGrasps.from_arrays(pts, [[0, 0, -1]] * self.num_candidates, frame="world")


class _InconsistentScorePlanner(_NoEmptyScenePlanner):
    """Overrides score() with another formula than plan() uses."""

    def score(self, obs, grasps):
        return np.full(len(grasps), 0.25)


class _ChangesParamsPlanner(_NoEmptyScenePlanner):
    def __init__(self, *, num_candidates: int = 5):
        self.num_candidates = max(num_candidates, 6)


@pytest.mark.parametrize(
    "cls, message",
    [
        (_GlobalRandomPlanner, "same seed differ"),
        (_MutatingPlanner, "mutated the observation's depth_m"),
        (_InconsistentScorePlanner, "score\\(\\) on the plan's candidates differs"),
        (_NoEmptyScenePlanner, "empty scene gave a plan"),
        (_ChangesParamsPlanner, "must store its hyperparameters unchanged"),
    ],
)
def test_check_planner_catches_broken_planners(cls, message):
    from planners.testing import check_planner, create_test_observation

    with pytest.raises(AssertionError, match=message):
        check_planner(cls(), create_test_observation(known_pose=False))


def test_wrench_planners_can_hold_the_objects_own_mass(box_obs):
    # The box top is at z = 0.03 in the world. A grasp 2 cm from the centre of mass: the weight
    # m g of the target mass makes a torque m g 0.02 about a tangent axis, and the elastic limit
    # is pi r kappa s / sqrt(2) = 0.083 N m (+ the 1e-3 residual tolerance, ~0.115 N m).
    # Gravity on 1 kg (the authors' target): 0.196 N m, over the limit -> not resisted.
    # Gravity on 0.1 kg: 0.0196 N m, under it -> resisted.
    off = SuctionGrasps.from_arrays([[0.02, 0.0, 0.03]], [[0, 0, -1]], frame="world")
    light = Observation(
        box_obs.depth,
        object_model=box_obs.object_model.with_mass(0.1),
        T_world_object=box_obs.T_world_object,
    )
    paper = SuctionCup.paper()  # the limit above is the paper's kappa

    def wr(**kw):
        return planners.create("wrench_resistance", cup=paper, **kw).score(light, off)[0]

    def rwr(**kw):
        pert = Perturbations.paper()  # gravity alone, as the torques above
        return planners.create(
            "robust_wrench_resistance", cup=paper, perturbations=pert, **kw
        ).score(light, off)[0]

    assert wr(mass_kg=1.0) == 0.0  # the authors' 1 kg
    assert wr() == 1.0  # the default: the object's own mass (the calibrated target)
    assert wr(mass_kg="object") == 1.0
    assert wr(mass_kg=0.1) == 1.0
    rwr_1kg, rwr_own = rwr(mass_kg=1.0), rwr()
    assert rwr_1kg <= 0.1 and rwr_own >= 0.5  # 1 kg: (almost) never held
    with pytest.raises(ValueError, match="object"):
        planners.create("wrench_resistance", mass_kg="heavy")


def test_rank_orders_like_plan_with_its_tie_break(box_obs):
    # Wrench resistance gives 0/1 qualities, so many candidates tie at 1; plan() breaks the tie
    # by the smallest spring stretch, and rank() must put that same grasp first.
    p = planners.create("wrench_resistance", num_candidates=300)
    plan = p.plan(box_obs, rng=3)
    order, q = p.rank(box_obs, plan.candidates)
    np.testing.assert_array_equal(q, plan.candidates.qualities)
    assert order[0] == plan.index
    assert np.all(np.diff(q[order]) <= 0)  # qualities never increase along the order
    ties = q[order] == 1.0
    stretch = plan.details["max_stretch"][order][ties]
    assert np.all(np.diff(stretch) >= 0)  # among the resisting ones: least stretched first
    # A planner without a tie-break ranks by quality alone, first of equals first.
    c = planners.create("centroid")
    order_c, q_c = c.rank(box_obs, plan.candidates)
    np.testing.assert_array_equal(order_c, np.argsort(-q_c, kind="stable"))
