"""The judge's compliant single-bellow cup: small scenes whose outcome a 15 mm bellow decides.

Each scene is judged by the default ``JudgeConfig`` with the evaluation's default execution
noise (1 mm per axis on the contact point, 1 degree on the approach), 8 repeats: where a bellow
holds, at least 6 of 8 (75 %) succeed; where nothing holds, at most 1 of 8 (12.5 %).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pybullet")
trimesh = pytest.importorskip("trimesh")

from evaluation.config import ExecutionNoise  # noqa: E402
from evaluation.sim import (  # noqa: E402
    JudgeConfig,
    SuctionToolConfig,
    compute_lip_seal,
    create_cup_pattern,
    run_trial,
    simulate_trial,
)
from evaluation.sim.tool import (  # noqa: E402
    compute_bellow_torque,
    compute_rim_roughness,
    compute_rotation_vector,
)
from suctionkit.geometry import compute_frames, make_transform  # noqa: E402
from suctionkit.grasp import SuctionGrasps  # noqa: E402
from suctionkit.mesh import create_box, create_object  # noqa: E402

REPEATS = 8


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SUCTIONKIT_CACHE", str(tmp_path / "cache"))


def noisy_judge(**kw) -> JudgeConfig:
    noise = ExecutionNoise()
    return JudgeConfig(
        position_noise_m=noise.position_m, approach_noise_rad=noise.approach_rad, **kw
    )


def lying_cylinder(radius_m: float, length_m: float, mass_kg: float, name: str):
    """A cylinder lying on its side, axis along x."""
    mesh = trimesh.creation.cylinder(radius=radius_m, height=length_m, sections=128)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    return create_object(mesh, name=name, mass_kg=mass_kg, compute_poses=False)


def resting(obj) -> np.ndarray:
    return make_transform(translation=[0.0, 0.0, -obj.vertices[:, 2].min()])


def top_grasp(obj, x: float = 0.0, y: float = 0.0) -> SuctionGrasps:
    height = obj.vertices[:, 2].max() - obj.vertices[:, 2].min()
    return SuctionGrasps.from_arrays([[x, y, height]], [[0.0, 0.0, -1.0]], frame="world")


def success_count(obj, grasp, config=None) -> tuple[int, list]:
    config = config or noisy_judge()
    outcomes = [
        run_trial(obj, resting(obj), grasp, config, np.random.default_rng(seed))
        for seed in range(REPEATS)
    ]
    return sum(o.success for o in outcomes), outcomes


# --- the four rows -------------------------------------------------------------


def test_cylinder_of_12_mm_radius_seals_and_holds():
    """0.15 kg lying on its side, cup on top: the rim's sag (2.6 mm) is a smooth saddle that
    the bellow's stroke takes up; the rigid 1 mm lip of the old judge never sealed on it."""
    cylinder = lying_cylinder(0.012, 0.10, 0.15, "cylinder_r12")
    n, outcomes = success_count(cylinder, top_grasp(cylinder))
    assert n >= 6, [o.reason for o in outcomes]


def test_tool_handle_of_12_5_mm_radius_seals_and_holds():
    handle = lying_cylinder(0.0125, 0.12, 0.25, "handle_r12_5")
    n, outcomes = success_count(handle, top_grasp(handle))
    assert n >= 6, [o.reason for o in outcomes]


def test_box_held_6_mm_off_its_centre_of_mass_holds():
    """0.45 kg: the pull m (g + a) = 5.8 N leaves the lip N = p A - pull = 6.6 N, a tipping
    capacity r N = 0.05 N m; the bellow swings the box under the cup, so the moment it feels
    stays below that."""
    box = create_box((0.08, 0.06, 0.05), mass_kg=0.45)
    n, outcomes = success_count(box, top_grasp(box, x=0.006))
    assert n >= 6, [(o.reason, o.failure_mode) for o in outcomes]
    assert max(o.max_tilt_deg for o in outcomes) > 5.0  # it did swing


def test_box_held_60_mm_off_its_centre_of_mass_drops():
    """0.6 kg at 60 mm: m g d = 0.35 N m; the bellow reaches its stop at 20 degrees long
    before the mass is under the cup, and the lip (r N = 0.05 N m) peels."""
    box = create_box((0.16, 0.06, 0.05), mass_kg=0.6)
    n, outcomes = success_count(box, top_grasp(box, x=0.06))
    assert n <= 1
    assert all(o.failure_mode == "peel" for o in outcomes if o.seal_details.get("sealed"))


# --- what no bellow holds --------------------------------------------------------------


def test_rod_narrower_than_the_cup_never_seals():
    rod = lying_cylinder(0.0025, 0.10, 0.02, "rod_5mm")
    n, outcomes = success_count(rod, top_grasp(rod))
    assert n == 0
    assert {o.reason for o in outcomes} == {"no_seal"}


def test_a_3_mm_hole_under_the_cup_leaks():
    block = trimesh.creation.box((0.06, 0.06, 0.03))
    hole = trimesh.creation.cylinder(radius=0.0015, height=0.05, sections=32)
    holed = trimesh.boolean.difference([block, hole], engine="manifold")
    obj = create_object(holed, name="holed_block", mass_kg=0.1, compute_poses=False)
    # No execution noise: the hole stays under the cup's centre ray.
    out = run_trial(obj, resting(obj), top_grasp(obj))
    assert (out.reason, out.seal_details["reason"]) == ("no_seal", "hole")
    n, _ = success_count(obj, top_grasp(obj))
    assert n <= 1


# --- the bellow in motion --------------------------------------------------------------


def test_tall_object_swings_in_transport():
    """A 12 cm tall 0.2 kg post held at its top swings on the bellow when the tool accelerates
    sideways (3 m/s^2): quasi-statically by m L a / (k + m g L) = 9.5 degrees, and the step
    from +3 to -3 m/s^2 half-way swings it further, to about 15 degrees. It is held. A 20 cm,
    0.3 kg post swings into the 20 degree stop (the transport lasts about half its swing
    period, which doubles the swing) and the impact peels the lip."""
    post = create_box((0.04, 0.04, 0.12), mass_kg=0.2)
    out, trace = simulate_trial(post, resting(post), top_grasp(post), record_trace=True)
    assert out.success, out
    transport = trace.phase == 4
    assert 10.0 < trace.tilt_deg[transport].max() < 20.0
    assert trace.tilt_deg[trace.phase == 3].max() < 3.0  # lifting straight up barely tilts it
    tall = create_box((0.04, 0.04, 0.20), mass_kg=0.3)
    out = run_trial(tall, resting(tall), top_grasp(tall))
    assert (out.reason, out.failure_mode) == ("dropped_transport", "peel")
    assert out.max_tilt_deg > 20.0


# --- conformance: what the bellow takes up and what the lip must follow ----------------


def _seal_on(tool, height):
    """Seal a downward cup on the surface z = 0.05 + height(xy) below it."""
    rim_xy, inner_xy = create_cup_pattern(tool)
    frames = compute_frames(np.array([[0.0, 0.0, -1.0]]))
    v = np.array([[0.0, 0.0, -1.0]])
    origin = np.array([[0.0, 0.0, 0.1]])
    # Depth from the origin along -z down to z = 0.05 - height: a raised surface is nearer.
    rim, inner = 0.05 - height(rim_xy), 0.05 - height(inner_xy)
    return compute_lip_seal(origin, v, rim[None], inner[None], rim_xy, inner_xy, frames, tool)


def test_smooth_saddle_of_2_mm_conforms():
    tool = SuctionToolConfig()
    r = tool.cup_radius_m
    check = _seal_on(tool, lambda xy: 0.001 * (xy[:, 0] ** 2 - xy[:, 1] ** 2) / r**2)
    assert check.reason[0] == "sealed"
    assert check.residual_range_m[0] == pytest.approx(0.002, rel=1e-6)


def test_step_of_1_mm_does_not_conform():
    tool = SuctionToolConfig()
    for offset in (0.0, 0.003):  # through the centre and off it
        check = _seal_on(tool, lambda xy, o=offset: np.where(xy[:, 1] > o, 0.001, 0.0))
        assert check.reason[0] == "lip_shape", offset
        assert check.lip_residual_m[0] > 0.4e-3


def test_ridge_of_1_mm_does_not_conform():
    """A 2 mm wide, 1 mm high bar across the cup."""
    tool = SuctionToolConfig()
    check = _seal_on(tool, lambda xy: np.where(np.abs(xy[:, 0]) < 0.001, 0.001, 0.0))
    assert check.reason[0] == "lip_shape"


def test_rim_roughness_removes_exactly_the_smooth_terms():
    tool = SuctionToolConfig()
    rim_xy, _ = create_cup_pattern(tool)
    theta = np.arctan2(rim_xy[:, 1], rim_xy[:, 0])
    smooth = 0.3 + 0.2 * np.cos(2 * theta) - 0.1 * np.sin(3 * theta)
    rough = 0.05 * np.cos(7 * theta)
    out = compute_rim_roughness((smooth + rough)[None], rim_xy, order=3)
    np.testing.assert_allclose(out[0], rough, atol=1e-12)


def _cylinder_seals(radius_m: float) -> bool:
    tool = SuctionToolConfig()

    def height(xy):
        x = np.clip(xy[:, 0], -radius_m, radius_m)
        return np.sqrt(radius_m**2 - x**2) - radius_m  # axis along y, top at 0

    return bool(_seal_on(tool, height).sealed[0])


def test_minimum_cylinder_radius_that_seals_is_9_1_mm():
    """The documented limit (docs/judge.md): a head-on cup seals on a cylinder iff its sag
    R - sqrt(R^2 - r^2) fits the 4 mm stroke, R >= 9.03 mm; the shape stays smooth enough for
    the lip (0.17 mm beyond the smooth bend at 9 mm) well below that."""
    assert _cylinder_seals(0.0091) and _cylinder_seals(0.012) and _cylinder_seals(0.05)
    assert not _cylinder_seals(0.0089) and not _cylinder_seals(0.008)


# --- the bellow torque ------------------------------------------------------------------


def test_bellow_torque_is_spring_damper_and_stop():
    tool = SuctionToolConfig()
    axis = np.array([0.0, 0.0, -1.0])
    big = 1e-6 * np.eye(3)  # the inverse inertia of a mass so heavy that the step changes nothing
    k, c = tool.bellow_tilt_stiffness_nm_rad, tool.bellow_damping_nms_rad
    tau, tilt = compute_bellow_torque(
        np.array([0.1, 0.0, 0.0]), np.array([0.0, 2.0, 0.0]), axis, big, 1e-9, tool
    )
    np.testing.assert_allclose(tau, [-k * 0.1, -c * 2.0, 0.0], rtol=1e-6, atol=1e-12)
    assert tilt == pytest.approx(0.1)
    twist, tilt = compute_bellow_torque(
        np.array([0.0, 0.0, 0.2]), np.zeros(3), axis, big, 1e-3, tool
    )
    assert twist[2] == pytest.approx(-tool.bellow_twist_stiffness_nm_rad * 0.2) and tilt == 0.0
    past = np.radians(tool.bellow_max_tilt_deg) + 0.01
    tau, _ = compute_bellow_torque(np.array([0.0, past, 0.0]), np.zeros(3), axis, big, 1e-3, tool)
    expected = k * past + tool.bellow_stop_stiffness_nm_rad * 0.01
    assert tau[1] == pytest.approx(-expected, rel=1e-6)


def test_bellow_torque_is_stable_for_a_tiny_inertia():
    """A 10 g part 5 mm below the lip (I ~ 3e-7 kg m^2) at the stop, integrated at 240 Hz:
    explicit integration of 5 N m/rad would diverge (omega dt = 17); the implicit step
    decays."""
    tool = SuctionToolConfig()
    inertia = 3e-7 * np.eye(3)
    inverse = np.linalg.inv(inertia)
    axis = np.array([0.0, 0.0, -1.0])
    dt = 1.0 / 240.0
    angle, omega = np.radians(25.0), 0.0
    for _ in range(200):
        tau, _ = compute_bellow_torque(
            np.array([angle, 0.0, 0.0]), np.array([omega, 0.0, 0.0]), axis, inverse, dt, tool
        )
        omega += dt * tau[0] / inertia[0, 0]
        angle += dt * omega
        assert abs(angle) < np.radians(26.0)
    assert abs(angle) < np.radians(tool.bellow_max_tilt_deg) + 0.02


def test_rotation_vector_matches_scipy():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(0)
    for angle in (0.0, 1e-9, 1e-4, 0.3, 1.5, 3.0):
        axis = rng.normal(size=3)
        rotvec = angle * axis / np.linalg.norm(axis)
        matrix = Rotation.from_rotvec(rotvec).as_matrix()
        np.testing.assert_allclose(compute_rotation_vector(matrix), rotvec, atol=1e-9)
