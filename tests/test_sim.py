"""Tests of the pybullet world, the simulated suction tool and the judge (evaluation.sim).

Every scene is analytic: boxes, bars, spheres and an L-shaped part whose outcome is known on
paper from the cup's 7.5 mm radius, its 8.83 N holding force (0.9 kg payload) and its peel
capacity ``r * (F_hold - pull)``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pybullet")

from evaluation.sim import (  # noqa: E402
    JudgeConfig,
    SuctionToolConfig,
    TrialOutcome,
    WorldConfig,
    compute_cup_loads,
    compute_lip_seal,
    compute_trapezoid_profile,
    create_cup_pattern,
    load_convex_decomposition,
    run_trial,
    settle_object,
    simulate_trial,
)
from suctionkit.constants import GRAVITY_M_S2  # noqa: E402
from suctionkit.errors import ConfigError, GraspError  # noqa: E402
from suctionkit.geometry import compute_frames, make_transform  # noqa: E402
from suctionkit.grasp import SuctionGrasps  # noqa: E402
from suctionkit.mesh import create_box, create_object, create_sphere  # noqa: E402


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SUCTIONKIT_CACHE", str(tmp_path / "cache"))


def resting(obj) -> np.ndarray:
    """``T_world_object`` that rests an axis-aligned object on z = 0, centred at the origin."""
    return make_transform(translation=[0.0, 0.0, -obj.vertices[:, 2].min()])


def top_down(x, y, z) -> SuctionGrasps:
    return SuctionGrasps.from_arrays([[x, y, z]], [[0.0, 0.0, -1.0]], frame="world")


@pytest.fixture(scope="module")
def box200():
    """A 6 x 4 x 5 cm box of 200 g."""
    return create_box((0.06, 0.04, 0.05), mass_kg=0.2)


@pytest.fixture(scope="module")
def l_part():
    """An L: a 10 x 2 x 2 cm bar with a 2 x 2 x 10 cm post at one end (non-convex)."""
    import trimesh

    bar = trimesh.creation.box((0.10, 0.02, 0.02))
    post = trimesh.creation.box((0.02, 0.02, 0.10))
    post.apply_translation((0.04, 0.0, 0.04))
    union = trimesh.boolean.union([bar, post], engine="manifold")
    return create_object(union, name="L", mass_kg=0.3, compute_poses=False)


# --- the judge: outcomes known on paper -------------------------------------------------


def test_head_on_grasp_on_box_top_succeeds(box200):
    T = resting(box200)
    out = run_trial(box200, T, top_down(0.0, 0.0, 0.05))
    assert out.success and out.reason == "success" and out.phase == "done"
    assert out.seal_details["sealed"] and out.seal_details["tilt_deg"] < 0.1
    # The pull peaks at m (g + a_lift): 0.2 kg * (9.81 + 3) m/s^2 = 2.56 N.
    assert out.max_pull_force_n == pytest.approx(0.2 * (GRAVITY_M_S2 + 3.0), rel=0.05)
    # Sideways acceleration of 3 m/s^2 swings the box on the bellow: the quasi-static tilt is
    # m L a / (k + m g L) = 0.1 rad (L = 2.5 cm to the centre of mass, k = 0.1 N m/rad), so
    # the bellow's torque stays below the rigid weld's m a L = 0.015 N m plus an overshoot.
    assert 0.005 < out.max_peel_torque_nm < 0.02
    assert 3.0 < out.max_tilt_deg < 12.0
    assert out.sim_time_s > 1.0


def test_rigid_attachment_reads_the_lever_torque(box200):
    """The weld (``attachment="rigid"``) carries the sideways inertia m a = 0.6 N in shear and
    its moment about the contact, 0.6 N x 2.5 cm = 0.015 N m, in peel; it never tilts."""
    config = JudgeConfig(attachment="rigid")
    out = run_trial(box200, resting(box200), top_down(0.0, 0.0, 0.05), config=config)
    assert out.success
    assert out.max_shear_force_n == pytest.approx(0.6, rel=0.1)
    assert out.max_peel_torque_nm == pytest.approx(0.6 * 0.025, rel=0.1)
    assert out.max_tilt_deg == 0.0


def _static_hold_config(**kw) -> JudgeConfig:
    """Lift 2 cm so slowly (0.05 m/s^2) that inertia is negligible, then hold."""
    return JudgeConfig(
        lift_height_m=0.02,
        lift_speed_m_s=0.05,
        lift_accel_m_s2=0.05,
        transport_distance_m=0.0,
        hold_time_s=0.6,
        **kw,
    )


def _equilibrium_tilt(k, mg, d, h):
    """Tilt at which a bellow of stiffness k balances gravity on a mass hung d off its centre
    of mass (which sits h below the lip): k theta = m g (d cos theta - h sin theta)."""
    from scipy.optimize import brentq

    return brentq(lambda t: k * t - mg * (d * np.cos(t) - h * np.sin(t)), 0.0, 1.0)


def test_static_hold_on_the_bellow_hangs_at_the_analytic_tilt(box200):
    """Held 2 cm off its centre of mass (2.5 cm below the lip), the box turns on the bellow
    until the spring balances gravity, at 14.6 degrees. The lip, tilted with the box, carries
    m g cos theta as pull and m g sin theta in shear, and the peel torque is k theta."""
    tool = SuctionToolConfig()
    k, mg = tool.bellow_tilt_stiffness_nm_rad, 0.2 * GRAVITY_M_S2
    theta = _equilibrium_tilt(k, mg, 0.02, 0.025)
    assert np.degrees(theta) == pytest.approx(14.6, abs=0.1)
    out, trace = simulate_trial(
        box200,
        resting(box200),
        top_down(0.02, 0.0, 0.05),
        _static_hold_config(),
        record_trace=True,
    )
    assert out.success, out
    end = trace.judged.nonzero()[0][-20:]
    assert trace.tilt_deg[end].mean() == pytest.approx(np.degrees(theta), abs=0.3)
    assert trace.loads[end, 0].mean() == pytest.approx(mg * np.cos(theta), rel=0.03)
    assert trace.loads[end, 2].mean() == pytest.approx(mg * np.sin(theta), rel=0.05)
    assert trace.loads[end, 1].mean() == pytest.approx(k * theta, rel=0.05)


def test_the_bellow_stops_at_its_largest_tilt(box200):
    """A soft bellow (k = 0.02 N m/rad) would hang the same box at 29 degrees; the folds close
    at 20 degrees and the stop carries the rest of the moment there."""
    tool = SuctionToolConfig(bellow_tilt_stiffness_nm_rad=0.02)
    mg = 0.2 * GRAVITY_M_S2
    assert np.degrees(_equilibrium_tilt(0.02, mg, 0.02, 0.025)) > 29.0
    out, trace = simulate_trial(
        box200,
        resting(box200),
        top_down(0.02, 0.0, 0.05),
        _static_hold_config(tool=tool),
        record_trace=True,
    )
    end = trace.judged.nonzero()[0][-20:]
    tilt = trace.tilt_deg[end].mean()
    assert 20.0 < tilt < 21.0  # just past the stop: 5 N m/rad gives a little
    t = np.radians(tilt)
    peel = trace.loads[end, 1].mean()
    assert peel == pytest.approx(mg * (0.02 * np.cos(t) - 0.025 * np.sin(t)), rel=0.05)


def test_static_hold_on_a_weld_reads_weight_and_lever_torque(box200):
    """With the rigid attachment the constraint holds the weight m g and the torque m g d."""
    config = _static_hold_config(attachment="rigid")
    out = run_trial(box200, resting(box200), top_down(0.02, 0.0, 0.05), config=config)
    assert out.success
    mg = 0.2 * GRAVITY_M_S2
    assert out.max_pull_force_n == pytest.approx(mg, rel=0.03)
    assert out.max_peel_torque_nm == pytest.approx(mg * 0.02, rel=0.05)
    assert out.max_shear_force_n < 0.05 * mg


def test_grasp_at_box_edge_does_not_seal(box200):
    out = run_trial(box200, resting(box200), top_down(0.03, 0.0, 0.05))
    assert not out.success
    assert (out.reason, out.phase) == ("no_seal", "seal")
    assert out.seal_details["reason"] == "rim_miss"
    assert 0.4 < out.seal_details["rim_hit_fraction"] < 0.6  # half the rim hangs over the edge


def test_sphere_smaller_than_cup_does_not_seal():
    sphere = create_sphere(0.005, subdivisions=3, mass_kg=0.01)
    out = run_trial(sphere, resting(sphere), top_down(0.0, 0.0, 0.01))
    assert out.reason == "no_seal"
    assert out.seal_details["rim_hit_fraction"] == 0.0  # the 7.5 mm rim passes beside it


def test_heavy_bar_grasped_far_from_centre_of_mass_peels_off():
    """0.8 kg at 8 cm: m g d = 0.63 N m, far above r (F_hold - m g) = 0.0073 N m."""
    bar = create_box((0.20, 0.03, 0.03), mass_kg=0.8)
    out = run_trial(bar, resting(bar), top_down(0.08, 0.0, 0.03))
    assert out.seal_details["sealed"]
    assert out.reason in ("dropped_lifting", "dropped_transport")
    assert out.failure_mode == "peel"
    assert out.phase == "lift"  # it fails as soon as the cup carries the weight


def test_bar_grasped_at_centre_of_mass_holds():
    """0.4 kg at its centre: pull m (g + 3 m/s^2) = 5.1 N < 8.83 N, no lever arm."""
    bar = create_box((0.20, 0.03, 0.03), mass_kg=0.4)
    out = run_trial(bar, resting(bar), top_down(0.0, 0.0, 0.03))
    assert out.success, out
    # The same bar at 0.8 kg exceeds the hold once the lift accelerates it (10.2 N).
    heavy = bar.with_mass(0.8)
    out = run_trial(heavy, resting(heavy), top_down(0.0, 0.0, 0.03))
    assert (out.reason, out.failure_mode) == ("dropped_lifting", "pull")


def test_object_above_payload_is_pulled_off():
    """1.2 kg weighs 11.8 N, more than the 8.83 N the 0.9 kg-payload cup holds."""
    heavy = create_box((0.06, 0.04, 0.05), mass_kg=1.2)
    out = run_trial(heavy, resting(heavy), top_down(0.0, 0.0, 0.05))
    assert (out.reason, out.failure_mode) == ("dropped_lifting", "pull")


def test_side_grasp_is_held_by_friction():
    """A 1 cm plate of 100 g grasped on its broad face: the weight and the lift's inertia,
    m (g + a) = 1.28 N, load the cup in shear. Friction holds mu F_hold = 4.4 N at mu = 0.5
    but only 0.88 N at mu = 0.1."""
    plate = create_box((0.01, 0.06, 0.05), mass_kg=0.1)
    config = JudgeConfig(max_approach_angle_deg=90.0)
    grasp = SuctionGrasps.from_arrays([[-0.005, 0.0, 0.025]], [[1.0, 0.0, 0.0]], frame="world")
    out = run_trial(plate, resting(plate), grasp, config=config)
    assert out.success, out
    assert out.max_shear_force_n == pytest.approx(0.1 * (GRAVITY_M_S2 + 3.0), rel=0.1)
    weak = config.replace(tool=SuctionToolConfig(friction_coefficient=0.1))
    out = run_trial(plate, resting(plate), grasp, config=weak)
    assert (out.reason, out.failure_mode) == ("dropped_lifting", "shear")


def test_side_grasp_far_from_the_centre_of_mass_peels(box200):
    """The 200 g box held on a side face 3 cm from its centre of mass: the lift loads the cup
    with m (g + a) * 3 cm = 0.077 N m of peel, above r F_hold = 0.066 N m."""
    config = JudgeConfig(max_approach_angle_deg=90.0)
    grasp = SuctionGrasps.from_arrays([[-0.03, 0.0, 0.025]], [[1.0, 0.0, 0.0]], frame="world")
    out = run_trial(box200, resting(box200), grasp, config=config)
    assert (out.reason, out.failure_mode) == ("dropped_lifting", "peel")


def test_approach_80_degrees_from_vertical_is_unreachable(box200):
    a = np.radians(80.0)
    grasp = SuctionGrasps.from_arrays(
        [[0.0, 0.0, 0.05]], [[np.sin(a), 0.0, -np.cos(a)]], frame="world"
    )
    out = run_trial(box200, resting(box200), grasp)
    assert (out.reason, out.phase) == ("unreachable", "approach")
    assert out.seal_details["approach_angle_deg"] == pytest.approx(80.0)


def test_approach_from_below_the_table_fails(box200):
    out = run_trial(
        box200, resting(box200), SuctionGrasps.from_arrays([[0, 0, 0]], [[0, 0, 1]], frame="world")
    )
    assert out.reason in ("unreachable", "collision")
    # Even with every angle reachable, the tool would start inside the table.
    config = JudgeConfig(max_approach_angle_deg=180.0)
    out = run_trial(
        box200,
        resting(box200),
        SuctionGrasps.from_arrays([[0, 0, 0]], [[0, 0, 1]], frame="world"),
        config=config,
    )
    assert out.reason == "collision"


def test_side_grasp_next_to_the_table_collides(box200):
    """A horizontal tool centred 3 mm above the table reaches 7 mm below it."""
    config = JudgeConfig(max_approach_angle_deg=90.0)
    grasp = SuctionGrasps.from_arrays([[-0.03, 0.0, 0.003]], [[1.0, 0.0, 0.0]], frame="world")
    out = run_trial(box200, resting(box200), grasp, config=config)
    assert out.reason == "collision"
    # The 20 mm shaft behind the cup is the lowest part: 3 mm - 10 mm.
    assert out.seal_details["tool_min_z_m"] == pytest.approx(0.003 - 0.010, abs=1e-6)


def test_shaft_hitting_the_object_collides(l_part):
    """On the bar's top 9 mm from the post, the 7.5 mm cup fits but the 10 mm shaft does not."""
    T = resting(l_part)
    grasp = top_down(0.03 - 0.009, 0.0, 0.02)
    out = run_trial(l_part, T, grasp)
    assert out.reason == "collision" and out.seal_details["shaft_penetration_m"] > 1e-3
    # 2.5 cm from the post the whole tool clears it.
    assert run_trial(l_part, T, top_down(0.03 - 0.025, 0.0, 0.02)).reason != "collision"


def test_through_hole_under_the_cup_breaks_the_seal():
    import trimesh

    plate = trimesh.creation.box((0.06, 0.06, 0.01))
    hole = trimesh.creation.cylinder(radius=0.002, height=0.05)
    holed = create_object(
        trimesh.boolean.difference([plate, hole], engine="manifold"), mass_kg=0.05
    )
    # The hole matters to the seal test (exact mesh), not to the dynamics: skip VHACD.
    config = JudgeConfig(world=WorldConfig(collision="convex_hull"))
    out = run_trial(holed, resting(holed), top_down(0.0, 0.0, 0.01), config)
    assert (out.reason, out.seal_details["reason"]) == ("no_seal", "hole")
    assert run_trial(holed, resting(holed), top_down(0.02, 0.0, 0.01), config).success


def test_object_that_never_leaves_the_table_is_a_failure(box200):
    """With no lift and no transport the object stays on the table: not_lifted, not success."""
    config = JudgeConfig(lift_height_m=0.0, transport_distance_m=0.0, hold_time_s=0.1)
    out = run_trial(box200, resting(box200), top_down(0.0, 0.0, 0.05), config=config)
    assert not out.success and out.reason == "not_lifted" and out.phase == "lift"
    assert out.seal_details["lift_off_step"] is None and out.seal_details["failure_step"] is None


def test_empty_or_degenerate_grasp_is_no_grasp(box200):
    T = resting(box200)
    assert run_trial(box200, T, SuctionGrasps.empty(frame="world")).reason == "no_grasp"
    nan = SuctionGrasps.from_arrays([[np.nan, 0, 0]], [[0, 0, -1]], frame="world")
    assert run_trial(box200, T, nan).reason == "no_grasp"


def test_bad_grasp_batches_raise(box200):
    two = SuctionGrasps.from_arrays([[0, 0, 0.05]] * 2, [[0, 0, -1]] * 2, frame="world")
    with pytest.raises(GraspError, match="one grasp"):
        run_trial(box200, resting(box200), two)
    cam = SuctionGrasps.from_arrays([[0, 0, 0.05]], [[0, 0, -1]], frame="camera")
    with pytest.raises(GraspError, match="camera"):
        run_trial(box200, resting(box200), cam)


def test_object_frame_grasp_is_transformed(box200):
    T = resting(box200) @ make_transform(translation=[0.05, 0.0, 0.0])
    grasp = SuctionGrasps.from_arrays([[0.0, 0.0, 0.025]], [[0.0, 0.0, -1.0]], frame="object")
    assert run_trial(box200, T, grasp).success


def test_execution_noise_needs_rng(box200):
    config = JudgeConfig(position_noise_m=0.001)
    with pytest.raises(ConfigError, match="rng"):
        run_trial(box200, resting(box200), top_down(0, 0, 0.05), config=config)
    a = run_trial(box200, resting(box200), top_down(0, 0, 0.05), config, np.random.default_rng(3))
    b = run_trial(box200, resting(box200), top_down(0, 0, 0.05), config, np.random.default_rng(3))
    assert a == b


def test_outcome_is_json_serialisable(box200):
    out = run_trial(box200, resting(box200), top_down(0.0, 0.0, 0.05))
    text = json.dumps(out.to_dict())
    back = TrialOutcome.from_dict(json.loads(text))
    assert back.reason == out.reason and back.max_pull_force_n == out.max_pull_force_n


# --- the seal test and the load limits on analytic inputs -------------------------------


def _plane_depths(tool, tilt_deg, z_offset=None):
    """Ray depths onto a plane through the origin tilted about the cup's y axis."""
    rim_xy, inner_xy = create_cup_pattern(tool)
    slope = np.tan(np.radians(tilt_deg))
    rim = 0.05 + slope * rim_xy[:, 0]
    inner = 0.05 + slope * inner_xy[:, 0]
    if z_offset is not None:
        inner = inner + z_offset(inner_xy)
    return rim_xy, inner_xy, rim, inner


def _seal(tool, rim_xy, inner_xy, rim, inner):
    frame = compute_frames(np.array([[0.0, 0.0, -1.0]]))
    origin = np.array([[0.0, 0.0, 0.1]])
    v = np.array([[0.0, 0.0, -1.0]])
    return compute_lip_seal(origin, v, rim[None], inner[None], rim_xy, inner_xy, frame, tool)


@pytest.mark.parametrize(
    ("tilt_deg", "sealed", "reason"),
    [(0.0, True, "sealed"), (10.0, True, "sealed"), (14.0, True, "sealed"), (16.0, False, "tilt")],
)
def test_seal_on_tilted_plane_follows_the_angle_limit(tilt_deg, sealed, reason):
    tool = SuctionToolConfig()  # 15 degrees of angle compensation
    check = _seal(tool, *_plane_depths(tool, tilt_deg))
    assert bool(check.sealed[0]) is sealed and check.reason[0] == reason
    assert check.tilt_deg[0] == pytest.approx(tilt_deg, abs=1e-6)
    assert check.depth_range_m[0] == pytest.approx(0.015 * np.tan(np.radians(tilt_deg)), abs=1e-9)
    # The bellow tilts onto the plane: none of the depth spread is left to its stroke.
    assert check.residual_range_m[0] == pytest.approx(0.0, abs=1e-9)


def test_seal_rejects_a_saddle_beyond_the_bellow_travel():
    """A saddle (a cos 2 theta on the rim) is smooth, so the lip follows it, but its spread
    2 a must fit the bellow's stroke: 2 mm of 4 mm seals, 5 mm does not."""
    tool = SuctionToolConfig()
    rim_xy, inner_xy = create_cup_pattern(tool)
    r = tool.cup_radius_m

    def saddle(a):
        def z(xy):
            return a * (xy[:, 0] ** 2 - xy[:, 1] ** 2) / r**2

        return _seal(tool, rim_xy, inner_xy, 0.05 + z(rim_xy), 0.05 + z(inner_xy))

    gentle, steep = saddle(0.001), saddle(0.0025)
    assert gentle.reason[0] == "sealed"
    assert gentle.residual_range_m[0] == pytest.approx(0.002, rel=1e-6)
    assert gentle.lip_residual_m[0] < 1e-9
    assert steep.reason[0] == "bellow_travel"


@pytest.mark.parametrize(("slope_deg", "reason"), [(10.0, "sealed"), (20.0, "lip_shape")])
def test_seal_on_a_roof_ridge_depends_on_lip_conformance(slope_deg, reason):
    """A roof ridge (a crease through the cup): every rim point is on the surface and the
    best-fit plane faces the cup, but the crease is not a smooth bend. At 10 degrees per side
    the lip follows the 0.28 mm it leaves beyond the bellow's smooth bend; at 20 degrees,
    0.58 mm, it does not."""
    tool = SuctionToolConfig()
    rim_xy, inner_xy = create_cup_pattern(tool)
    slope = np.tan(np.radians(slope_deg))
    rim = 0.05 + slope * np.abs(rim_xy[:, 0])
    inner = 0.05 + slope * np.abs(inner_xy[:, 0])
    check = _seal(tool, rim_xy, inner_xy, rim, inner)
    assert check.reason[0] == reason
    expected = slope * tool.cup_radius_m * 2 / np.pi
    assert check.plane_deviation_m[0] == pytest.approx(expected, rel=0.02)


def test_seal_rejects_a_bump_inside_the_cup():
    tool = SuctionToolConfig()
    rim_xy, inner_xy, rim, inner = _plane_depths(
        tool, 0.0, z_offset=lambda xy: np.where(np.hypot(*xy.T) < 0.003, -0.006, 0.0)
    )
    assert _seal(tool, rim_xy, inner_xy, rim, inner).reason[0] == "protrusion"


def test_cup_load_limits():
    """The pull is limited by the payload (8.83 N); peel, shear and twist by the lip's normal
    force N = p A - pull, with p A = 12.37 N the vacuum's force on the lip."""
    tool = SuctionToolConfig()
    hold = tool.holding_force_n
    assert hold == pytest.approx(0.9 * GRAVITY_M_S2)
    pa = tool.suction_force_n
    assert pa == pytest.approx(70_000 * np.pi * 0.0075**2)
    r = tool.cup_radius_m
    reactions = np.array(
        [
            [0, 0, -0.99 * hold, 0, 0, 0],  # pull just below the hold
            [0, 0, -1.01 * hold, 0, 0, 0],  # just above
            [0, 0, -2.0, 0.99 * r * (pa - 2.0), 0, 0],  # peel at the reduced capacity
            [0, 0, -2.0, 1.01 * r * (pa - 2.0), 0, 0],
            [0.51 * pa, 0, 0, 0, 0, 0],  # shear above mu p A
            [0, 0, 0, 0, 0, 0.51 * r * pa],  # twist above mu r p A
            [0.49 * pa, 0, 0, 0, 0, 0],  # shear below it
        ]
    )
    _, utilisation = compute_cup_loads(reactions, tool)
    assert (utilisation > 1).tolist() == [
        [False, False, False, False],
        [True, False, False, False],
        [False, False, False, False],
        [False, True, False, False],
        [False, False, True, False],
        [False, False, False, True],
        [False, False, False, False],
    ]
    assert utilisation[0, 0] == pytest.approx(0.99) and utilisation[3, 1] == pytest.approx(1.01)


def test_trapezoid_profile_respects_limits():
    dt = 1.0 / 240.0
    s = compute_trapezoid_profile(0.3, 1.0, 3.0, dt)
    assert s[-1] == pytest.approx(0.3) and np.all(np.diff(s) >= -1e-12)
    v = np.diff(np.concatenate([[0.0], s])) / dt
    assert v.max() <= 1.0 + 1e-9
    assert np.abs(np.diff(v)).max() / dt <= 3.0 * 1.01
    # Too short to reach cruise speed: a triangle of duration 2 sqrt(d / a).
    assert len(compute_trapezoid_profile(0.03, 1.0, 3.0, dt)) * dt == pytest.approx(
        2 * np.sqrt(0.01), abs=dt
    )


def test_configs_reject_unknown_and_bad_values():
    with pytest.raises(ConfigError, match="cup_radius_m"):
        SuctionToolConfig(cup_radius_m=-1.0)
    with pytest.raises(ConfigError, match="no field"):
        JudgeConfig().replace(speed=1.0)
    with pytest.raises(ConfigError, match="collision"):
        WorldConfig(collision="exact")


# --- the world: settling and the VHACD cache ---------------------------------------------


def test_settle_object_is_reproducible_and_at_rest(box200):
    config = WorldConfig()
    T1 = settle_object(box200, np.random.default_rng(7), config)
    T2 = settle_object(box200, np.random.default_rng(7), config)
    np.testing.assert_allclose(T1, T2, atol=1e-12)
    z = (box200.vertices @ T1[:3, :3].T + T1[:3, 3])[:, 2]
    assert abs(z.min()) < 5e-4
    # At rest a box lies on a face: one of its axes is vertical and four corners touch.
    assert np.isclose(np.abs(T1[2, :3]).max(), 1.0, atol=1e-3)
    assert np.sum(z < 5e-4) == 4
    com = T1[:3, :3] @ box200.center_of_mass + T1[:3, 3]
    assert np.all(np.abs(com[:2]) <= 0.1)
    T3 = settle_object(box200, np.random.default_rng(8), config)
    assert not np.allclose(T1, T3)


def test_settled_pose_can_be_grasped(box200):
    T = settle_object(box200, np.random.default_rng(1))
    top = (box200.vertices @ T[:3, :3].T + T[:3, 3])[:, 2].max()
    com = T[:3, :3] @ box200.center_of_mass + T[:3, 3]
    assert run_trial(box200, T, top_down(com[0], com[1], top)).success


def test_vhacd_cache_is_reused(l_part, tmp_path, monkeypatch):
    import pybullet

    cache = tmp_path / "vhacd_cache"
    path = load_convex_decomposition(l_part.vertices, l_part.faces, cache_dir=cache)
    assert path is not None and path.is_file() and path.parent == cache / "vhacd"
    assert path.read_text().count("\no ") + path.read_text().startswith("o ") >= 2
    mtime = path.stat().st_mtime_ns

    def fail(*args, **kwargs):
        raise AssertionError("VHACD rebuilt although the decomposition is cached")

    monkeypatch.setattr(pybullet, "vhacd", fail)
    again = load_convex_decomposition(l_part.vertices, l_part.faces, cache_dir=cache)
    assert again == path and path.stat().st_mtime_ns == mtime
    assert not list(cache.glob("vhacd/*.tmp"))


def test_failed_vhacd_falls_back_to_the_hull(l_part, monkeypatch, caplog):
    import pybullet

    def broken(*args, **kwargs):
        raise pybullet.error("simulated VHACD failure")

    monkeypatch.setattr(pybullet, "vhacd", broken)
    with caplog.at_level("WARNING"):
        T = settle_object(l_part, np.random.default_rng(0))
    assert "convex hull" in caplog.text
    assert np.all(np.isfinite(T))


@pytest.mark.parametrize(
    ("collision", "z_lo", "z_hi"), [("vhacd", 0.009, 0.015), ("convex_hull", 0.055, 0.065)]
)
def test_dynamic_geometry_keeps_concavities(l_part, collision, z_lo, z_hi):
    """A ray down into the L's inner corner (x = 0) meets the bar's top at z = 0.01 on the
    decomposition, but the hull's slanted face at z = 0.06."""
    from evaluation.sim.world import DYNAMIC_GROUP, SimWorld

    with SimWorld(l_part, WorldConfig(collision=collision)) as world:
        world.set_object_pose(np.eye(4))
        hit = world.client.rayTestBatch(
            [[0.0, 0.0, 0.5]], [[0.0, 0.0, -0.5]], collisionFilterMask=DYNAMIC_GROUP
        )[0]
    assert hit[0] == world.object_id
    assert z_lo < hit[3][2] < z_hi


def test_trace_follows_the_tool_path(box200):
    from evaluation.sim import PHASES, simulate_trial

    out, trace = simulate_trial(
        box200, resting(box200), top_down(0.0, 0.0, 0.05), record_trace=True
    )
    assert out.success and trace is not None
    k = len(trace.time_s)
    assert trace.loads.shape == (k, 4) and trace.object_poses.shape == (k, 4, 4)
    assert k * (1.0 / 240.0) == pytest.approx(out.sim_time_s)
    assert [PHASES[i] for i in np.unique(trace.phase)] == ["lift", "transport", "hold"]
    # The object rides rigidly with the tool: its centre ends 10 cm up and 30 cm along +y.
    start, end = trace.object_poses[0][:3, 3], trace.object_poses[-1][:3, 3]
    np.testing.assert_allclose(end - start, [0.0, 0.30, 0.10], atol=2e-3)
    contact = np.array(out.seal_details["contact_point"])
    np.testing.assert_allclose(trace.tool_positions[-1] - contact, [0, 0.3, 0.1], atol=1e-9)
    assert trace.judged[-1] and not trace.judged[0]
    assert trace.loads[trace.judged, 0].max() == pytest.approx(out.max_pull_force_n)
    # Unsealed grasps reach no lift and record no trace.
    assert (
        simulate_trial(box200, resting(box200), top_down(0.03, 0, 0.05), record_trace=True)[1]
        is None
    )


def test_mass_properties_of_a_box_are_analytic():
    from evaluation.sim import compute_mass_properties

    box = create_box((0.06, 0.04, 0.02), mass_kg=0.3)
    props = compute_mass_properties(box)
    a, b, c = 0.06, 0.04, 0.02
    expected = 0.3 / 12 * np.array([b**2 + c**2, a**2 + c**2, a**2 + b**2])
    np.testing.assert_allclose(np.sort(props.principal_inertia), np.sort(expected), rtol=1e-9)
    np.testing.assert_allclose(props.T_object_inertial[:3, 3], 0.0, atol=1e-12)
    # Moving the centre of mass by d adds m d^2 about the perpendicular axes.
    shifted = compute_mass_properties(box.with_mass(0.3, center_of_mass=[0.01, 0.0, 0.0]))
    np.testing.assert_allclose(shifted.T_object_inertial[:3, 3], [0.01, 0.0, 0.0], atol=1e-12)
    assert np.sort(shifted.principal_inertia)[-1] == pytest.approx(expected[2] + 0.3 * 0.01**2)


def test_two_worlds_in_one_process_are_independent(box200):
    from evaluation.sim import SimWorld

    with SimWorld(box200) as a, SimWorld(box200) as b:
        assert a.client._client != b.client._client
        a.set_object_pose(make_transform(translation=[0.0, 0.0, 0.2]))
        b.set_object_pose(resting(box200))
        a.step(24)
        b.step(24)
        # a's box falls (0.1 s: 4.9 cm); b's stays on the table.
        assert a.get_object_pose()[2, 3] == pytest.approx(
            0.2 - 0.5 * GRAVITY_M_S2 * 0.1**2, abs=3e-3
        )
        assert b.get_object_pose()[2, 3] == pytest.approx(0.025, abs=1e-3)


def test_judge_is_independent_of_the_planners_contact_model():
    """The judge must not reuse what it judges: no import of suctionkit.contact or planners."""
    import ast
    from pathlib import Path

    import evaluation.sim

    for path in Path(evaluation.sim.__file__).parent.glob("*.py"):
        tree = ast.parse(path.read_text())
        names = [
            n.module if isinstance(n, ast.ImportFrom) else alias.name
            for n in ast.walk(tree)
            if isinstance(n, (ast.Import, ast.ImportFrom))
            for alias in n.names
        ]
        bad = [m for m in names if m and m.startswith(("suctionkit.contact", "planners"))]
        assert not bad, f"{path.name} imports {bad}"


@pytest.mark.slow
def test_every_bundled_object_settles_and_is_judged():
    """Each bundled object comes to rest on the table and a top-centre grasp gets a verdict.

    Slow on a fresh cache: the adversarial meshes' decompositions take about 2.5 minutes once.
    """
    from evaluation.sim import SimWorld, TrialReason
    from suctionkit.objects import load_named_object, load_object_set

    reasons = {r.value for r in TrialReason}
    for set_name in ("basic", "typical", "adversarial"):
        for spec in load_object_set(set_name).specs:
            obj = load_named_object(spec.name)
            T = settle_object(obj, np.random.default_rng(0))
            z = (obj.vertices @ T[:3, :3].T + T[:3, 3])[:, 2]
            assert -1e-3 < z.min() < 2.5e-3, spec.name
            com = T[:3, :3] @ obj.center_of_mass + T[:3, 3]
            with SimWorld(obj) as world:
                world.set_object_pose(T)
                f, _ = world.cast_rays(com[None] + [0, 0, 1.0], com[None] - [0, 0, 1.0])
            top = 1.0 + com[2] - 2.0 * f[0] if np.isfinite(f[0]) else com[2]
            out = run_trial(obj, T, top_down(com[0], com[1], top))
            assert out.reason in reasons and out.reason != "no_grasp", spec.name
            json.dumps(out.to_dict())
