"""The judge: executes one suction grasp in pybullet and decides whether it lifts and transports.

A trial (paper Sec. VII-B: success = lifted and transported to the side of the workspace):

1. **plan**: an empty or degenerate grasp is ``no_grasp``.
2. **approach**: an approach more than ``max_approach_angle_deg`` from straight down is
   ``unreachable``; the cup and shaft, swept from a standoff along the approach to the contact,
   must clear the table and the object's exact mesh, else ``collision``.
3. **seal**: a dense rim and interior of rays decides the seal (:func:`compute_lip_seal`), else
   ``no_seal``.
4. **lift / transport / hold**: the object is attached with a fixed constraint at the contact,
   the tool lifts, moves sideways on a trapezoidal velocity profile and holds still. The
   constraint's reaction is read every step and compared with the cup's limits (pull-off,
   peel, shear, twist); the first violation is ``dropped_lifting`` (during lift) or
   ``dropped_transport`` (during transport or hold). An object that never leaves the table
   during the whole move is ``not_lifted`` (a failure, not a success that nothing tested).

The model and every parameter are documented in ``docs/judge.md``. The judge never uses the
planners' contact model.
"""

from __future__ import annotations

import enum
import logging
from dataclasses import dataclass, field, fields

import numpy as np

from evaluation.sim.collision import compute_cylinder_min_z, compute_cylinder_penetration
from evaluation.sim.tool import (
    SuctionToolConfig,
    compute_alignment,
    compute_bellow_torque,
    compute_lip_seal,
    compute_rotation_vector,
    create_cup_pattern,
)
from evaluation.sim.world import SimWorld, WorldConfig, pose_to_pq, pq_to_pose
from suctionkit.config import ConfigMixin
from suctionkit.constants import GRAVITY_M_S2
from suctionkit.errors import ConfigError, GraspError
from suctionkit.geometry import compute_frames, exp_so3, invert_transform, make_transform
from suctionkit.grasp import SuctionGrasps
from suctionkit.mesh import ObjectModel

log = logging.getLogger(__name__)


class TrialReason(str, enum.Enum):
    """Why a trial ended."""

    NO_GRASP = "no_grasp"
    UNREACHABLE = "unreachable"
    COLLISION = "collision"
    NO_SEAL = "no_seal"
    DROPPED_LIFTING = "dropped_lifting"
    DROPPED_TRANSPORT = "dropped_transport"
    NOT_LIFTED = "not_lifted"
    """The cup held, but the object never left the table (it is still resting on it at the end:
    the lift did not carry its weight); a failure."""
    SUCCESS = "success"


PHASES = ("plan", "approach", "seal", "lift", "transport", "hold", "done")
"""Trial phases in order; ``TrialOutcome.phase`` is where the trial ended."""


@dataclass(frozen=True)
class JudgeConfig(ConfigMixin):
    """Parameters of a simulated trial (see ``docs/judge.md`` for the source of each)."""

    tool: SuctionToolConfig = field(default_factory=SuctionToolConfig)
    """The suction tool."""
    world: WorldConfig = field(default_factory=WorldConfig)
    """Physics of the workspace."""
    max_approach_angle_deg: float = 60.0
    """Reachability: largest angle between the approach and straight down."""
    standoff_m: float = 0.05
    """The tool starts this far before the planned point along the approach."""
    contact_search_m: float = 0.02
    """Rays search this far beyond the planned point for the surface (the planned point may
    be off the surface by perception error)."""
    pre_settle_s: float = 0.05
    """The object is simulated this long on the table before the grasp, so that its table
    contacts carry its weight when the cup attaches (a pose from :func:`settle_object` does not
    move; a pose slightly off the table drops onto it)."""
    collision_tolerance_m: float = 5e-4
    """Penetrations of the swept tool below this are contact noise, not collisions."""
    lift_height_m: float = 0.10
    lift_speed_m_s: float = 0.3
    lift_accel_m_s2: float = 3.0
    transport_distance_m: float = 0.30
    transport_direction: tuple[float, float, float] = (0.0, 1.0, 0.0)
    """World direction of the sideways move (normalised; its z component is ignored)."""
    transport_speed_m_s: float = 1.0
    transport_accel_m_s2: float = 3.0
    hold_time_s: float = 0.25
    """Time held still at the end (a release at the destination would follow)."""
    force_filter_s: float = 0.02
    """Width of the moving average applied to the constraint reaction before it is compared
    with the cup's limits (the bellow does not respond to single-step solver spikes)."""
    constraint_max_force_n: float = 1000.0
    """Force limit of the attachment constraint (far above any cup limit)."""
    attachment: str = "bellows"
    """How the sealed object hangs from the tool: ``"bellows"``, a ball joint at the lip
    centre with the bellow's restoring torque and hard stop (the paper's compliant single-bellow
    cup), or ``"rigid"``, a weld (a stiff flat cup; the judge before the bellow existed)."""
    position_noise_m: float = 0.0
    """Standard deviation of execution error of the contact point per axis (needs ``rng``)."""
    approach_noise_rad: float = 0.0
    """Standard deviation of execution error of the approach direction (needs ``rng``)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "transport_direction", tuple(self.transport_direction))
        d = np.asarray(self.transport_direction, dtype=float)
        checks = {
            "max_approach_angle_deg": 0 <= self.max_approach_angle_deg <= 180,
            "standoff_m": self.standoff_m > 0,
            "contact_search_m": self.contact_search_m > 0,
            "pre_settle_s": self.pre_settle_s >= 0,
            "collision_tolerance_m": self.collision_tolerance_m >= 0,
            "lift_height_m": self.lift_height_m >= 0,
            "lift_speed_m_s": self.lift_speed_m_s > 0,
            "lift_accel_m_s2": self.lift_accel_m_s2 > 0,
            "transport_distance_m": self.transport_distance_m >= 0,
            "transport_direction": d.shape == (3,) and np.hypot(d[0], d[1]) > 1e-9,
            "transport_speed_m_s": self.transport_speed_m_s > 0,
            "transport_accel_m_s2": self.transport_accel_m_s2 > 0,
            "hold_time_s": self.hold_time_s >= 0,
            "force_filter_s": self.force_filter_s >= 0,
            "constraint_max_force_n": self.constraint_max_force_n > 0,
            "attachment": self.attachment in ("bellows", "rigid"),
            "position_noise_m": self.position_noise_m >= 0,
            "approach_noise_rad": self.approach_noise_rad >= 0,
        }
        self.check_ranges(
            checks,
            "angles in [0, 180] degrees, distances and noise >= 0, speeds and "
            "accelerations > 0, transport_direction a 3-vector with a horizontal "
            "component, attachment 'bellows' or 'rigid'",
        )


@dataclass(frozen=True)
class TrialOutcome:
    """The result of one simulated trial.

    Attributes
    ----------
    success : bool
    reason : str
        A :class:`TrialReason` value.
    phase : str
        The phase the trial ended in (one of :data:`PHASES`).
    max_pull_force_n : float
        Largest filtered pull-off force along the cup axis during lift, transport and hold.
    max_peel_torque_nm : float
        Largest filtered torque about axes in the cup's plane.
    max_shear_force_n : float
        Largest filtered force in the cup's plane.
    seal_details : dict
        The seal test's measurements (see :meth:`SealCheck.details`), plus collision details.
    sim_time_s : float
        Simulated time of lift, transport and hold until the end of the trial.
    max_twist_torque_nm : float
        Largest filtered torque about the cup axis.
    failure_mode : str
        ``"pull"``, ``"peel"``, ``"shear"`` or ``"twist"`` for a drop, else ``""``.
    holding_force_n : float
        The cup's pull-off capacity used for the limits.
    max_tilt_deg : float
        Largest tilt of the bellow while the object hung from it (0 for a rigid attachment).
    """

    success: bool
    reason: str
    phase: str
    max_pull_force_n: float = 0.0
    max_peel_torque_nm: float = 0.0
    max_shear_force_n: float = 0.0
    seal_details: dict = field(default_factory=dict)
    sim_time_s: float = 0.0
    max_twist_torque_nm: float = 0.0
    failure_mode: str = ""
    holding_force_n: float = 0.0
    max_tilt_deg: float = 0.0

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["reason"] = TrialReason(self.reason).value
        return d

    @classmethod
    def from_dict(cls, d: dict) -> TrialOutcome:
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ConfigError(f"TrialOutcome has no field(s) {sorted(unknown)}")
        return cls(**d)


def compute_trapezoid_profile(
    distance_m: float, speed_m_s: float, accel_m_s2: float, dt_s: float
) -> np.ndarray:
    """Positions along a rest-to-rest move with bounded speed and acceleration.

    Returns
    -------
    s : (K,) float64
        Distance travelled at the end of each of K steps of ``dt_s``; ``s[-1] == distance_m``.
        Triangular when the distance is too short to reach ``speed_m_s``.
    """
    if distance_m <= 0:
        return np.zeros(0)
    v = min(speed_m_s, np.sqrt(distance_m * accel_m_s2))
    t_acc = v / accel_m_s2
    d_acc = 0.5 * accel_m_s2 * t_acc**2
    t_total = 2 * t_acc + (distance_m - 2 * d_acc) / v
    t = np.arange(1, int(np.ceil(t_total / dt_s)) + 1) * dt_s
    t = np.minimum(t, t_total)
    s_acc = 0.5 * accel_m_s2 * t**2
    s_cruise = d_acc + v * (t - t_acc)
    s_dec = distance_m - 0.5 * accel_m_s2 * (t_total - t) ** 2
    return np.where(t < t_acc, s_acc, np.where(t < t_total - t_acc, s_cruise, s_dec))


def compute_tool_path(start: np.ndarray, config: JudgeConfig) -> tuple[np.ndarray, np.ndarray]:
    """The tool's contact-point positions for every step of lift, transport and hold.

    Returns
    -------
    positions : (K, 3) float64
    phase_index : (K,) int64
        Index into :data:`PHASES` (3 lift, 4 transport, 5 hold) per step.
    """
    dt = config.world.time_step_s
    d = np.array(config.transport_direction, dtype=float)
    d[2] = 0.0
    d /= np.linalg.norm(d)
    lift = compute_trapezoid_profile(
        config.lift_height_m, config.lift_speed_m_s, config.lift_accel_m_s2, dt
    )
    move = compute_trapezoid_profile(
        config.transport_distance_m, config.transport_speed_m_s, config.transport_accel_m_s2, dt
    )
    n_hold = int(round(config.hold_time_s / dt))
    top = start + np.array([0.0, 0.0, config.lift_height_m])
    positions = np.concatenate(
        [
            start + lift[:, None] * np.array([0.0, 0.0, 1.0]),
            top + move[:, None] * d,
            np.repeat((top + config.transport_distance_m * d)[None], n_hold, axis=0),
        ]
    ).reshape(-1, 3)
    phase_index = np.repeat([3, 4, 5], [len(lift), len(move), n_hold])
    return positions, phase_index


def compute_cup_loads(
    reactions: np.ndarray, tool: SuctionToolConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Loads on the cup and how much of each limit they use.

    Parameters
    ----------
    reactions : (K, 6) float64
        Force ``(f_x, f_y, f_z)`` and torque the cup applies to the object, in the cup frame
        (z along the approach, into the object), at the contact point.
    tool : SuctionToolConfig

    Returns
    -------
    loads : (K, 4) float64
        Pull-off force, peel torque, shear force and twist torque.
    utilisation : (K, 4) float64
        Each load over its limit (above 1: the cup lets go). The limits are the holding force
        ``min(p A, payload g)`` for the pull; ``peel_factor * r * N`` for peel; ``mu * N`` for
        shear; ``mu * r * N`` for twist, with ``N = p A + f_z`` the lip's normal force (the
        vacuum's force on the lip less the pull, plus any push). A load on a zero limit has
        infinite utilisation.
    """
    f, tau = reactions[:, :3], reactions[:, 3:]
    hold = tool.holding_force_n
    pull = np.maximum(-f[:, 2], 0.0)
    normal = np.maximum(tool.suction_force_n + f[:, 2], 0.0)
    shear = np.hypot(f[:, 0], f[:, 1])
    peel = np.hypot(tau[:, 0], tau[:, 1])
    twist = np.abs(tau[:, 2])
    r, mu = tool.cup_radius_m, tool.friction_coefficient
    loads = np.stack([pull, peel, shear, twist], axis=1)
    limits = np.stack(
        [np.full_like(pull, hold), tool.peel_factor * r * normal, mu * normal, mu * r * normal],
        axis=1,
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        utilisation = np.where(limits > 0, loads / np.where(limits > 0, limits, 1.0), np.inf)
    return loads, np.where(loads > 0, utilisation, 0.0)


FAILURE_MODES = ("pull", "peel", "shear", "twist")


def _name_failure(loads: np.ndarray, utilisation: np.ndarray, tool: SuctionToolConfig) -> str:
    """Name the cause of a drop from one step's (4,) loads and utilisations.

    A pull beyond the hold is named ``"pull"`` unless the peel torque's equivalent edge force
    ``tau / (peel_factor * r)`` is larger than the pull (the cup tips off before it is pulled
    straight off). Otherwise the most overloaded limit names the failure.
    """
    if utilisation[0] > 1.0:
        peel_force = loads[1] / (tool.peel_factor * tool.cup_radius_m)
        return "peel" if peel_force > loads[0] else "pull"
    return FAILURE_MODES[int(np.argmax(utilisation))]


def _outcome(reason: TrialReason, phase: str, **kw) -> TrialOutcome:
    return TrialOutcome(
        success=reason is TrialReason.SUCCESS, reason=reason.value, phase=phase, **kw
    )


def _perturb_grasp(p, v, config: JudgeConfig, rng):
    if config.position_noise_m == 0 and config.approach_noise_rad == 0:
        return p, v
    if rng is None:
        raise ConfigError(
            "run_trial: rng=None but JudgeConfig has execution noise "
            f"(position_noise_m={config.position_noise_m}, "
            f"approach_noise_rad={config.approach_noise_rad}); pass a numpy Generator"
        )
    p = p + rng.normal(0.0, config.position_noise_m, size=3)
    v = exp_so3(rng.normal(0.0, config.approach_noise_rad, size=3))[0] @ v
    return p, v / np.linalg.norm(v)


@dataclass(frozen=True, eq=False)
class TrialTrace:
    """Per-step record of the lift, transport and hold of one trial (for plots and replay).

    Attributes
    ----------
    time_s : (K,) float64
        Simulated time since the cup attached, at the end of each step.
    phase : (K,) int64
        Index into :data:`PHASES` per step.
    tool_positions : (K, 3) float64
        Commanded position of the contact point (the tool's lip centre).
    object_poses : (K, 4, 4) float64
        ``T_world_object`` after each step.
    tilt_deg : (K,) float64
        The bellow's tilt at the start of each step (0 for a rigid attachment).
    loads : (K, 4) float64
        Filtered pull, peel, shear and twist loads (zero where not judged).
    utilisation : (K, 4) float64
        Loads over their limits (zero where not judged).
    judged : (K,) bool
        Steps at which the loads were judged: from lift-off plus one filter window on.
    """

    time_s: np.ndarray
    phase: np.ndarray
    tool_positions: np.ndarray
    object_poses: np.ndarray
    tilt_deg: np.ndarray
    loads: np.ndarray
    utilisation: np.ndarray
    judged: np.ndarray


def run_trial(
    obj: ObjectModel,
    T_world_object: np.ndarray,
    grasp_world: SuctionGrasps,
    config: JudgeConfig | None = None,
    rng: np.random.Generator | None = None,
) -> TrialOutcome:
    """Execute one suction grasp on an object resting on the table and judge it.

    See :func:`simulate_trial` for the parameters; this returns only the outcome.
    """
    return simulate_trial(obj, T_world_object, grasp_world, config, rng)[0]


def simulate_trial(
    obj: ObjectModel,
    T_world_object: np.ndarray,
    grasp_world: SuctionGrasps,
    config: JudgeConfig | None = None,
    rng: np.random.Generator | None = None,
    record_trace: bool = False,
) -> tuple[TrialOutcome, TrialTrace | None]:
    """Execute one suction grasp on an object resting on the table and judge it.

    Parameters
    ----------
    obj : ObjectModel
    T_world_object : (4, 4) float64
        The object's pose (normally from :func:`settle_object`).
    grasp_world : SuctionGrasps
        A batch of at most one grasp, in the ``"world"`` frame (``"object"`` is accepted and
        transformed with ``T_world_object``). An empty batch or a degenerate row is
        ``no_grasp``.
    config : JudgeConfig, optional
    rng : numpy.random.Generator, optional
        Needed only when the config has execution noise.
    record_trace : bool
        Also return the per-step :class:`TrialTrace` of a trial that reached the lift.

    Returns
    -------
    outcome : TrialOutcome
    trace : TrialTrace or None
        ``None`` unless ``record_trace`` and the cup sealed.

    Raises
    ------
    GraspError
        More than one grasp, or a frame other than ``"world"`` or ``"object"``.
    """
    config = config or JudgeConfig()
    tool = config.tool
    T_world_object = np.asarray(T_world_object, dtype=np.float64)
    if grasp_world.frame == "object":
        grasp_world = grasp_world.transformed(T_world_object, frame="world")
    elif grasp_world.frame != "world":
        raise GraspError(
            f"run_trial: grasp_world.frame={grasp_world.frame!r}; use 'world' (or 'object')"
        )
    if len(grasp_world) > 1:
        raise GraspError(f"run_trial judges one grasp; got a batch of {len(grasp_world)}")
    hold = tool.holding_force_n
    if len(grasp_world) == 0 or not grasp_world.valid[0]:
        return _outcome(TrialReason.NO_GRASP, "plan", holding_force_n=hold), None
    p, v = _perturb_grasp(grasp_world.points[0], grasp_world.approaches[0], config, rng)

    angle = float(np.degrees(np.arccos(np.clip(-v[2], -1.0, 1.0))))
    approach_details = {
        "approach_angle_deg": angle,
        "executed_point": p.tolist(),
        "executed_approach": v.tolist(),
    }
    if angle > config.max_approach_angle_deg:
        outcome = _outcome(
            TrialReason.UNREACHABLE, "approach", seal_details=approach_details, holding_force_n=hold
        )
        return outcome, None

    with SimWorld(obj, config.world) as world:
        world.set_object_pose(T_world_object)
        world.step(int(round(config.pre_settle_s / config.world.time_step_s)))
        # --- dense rays from the standoff along the approach onto the exact mesh ---------
        frame = compute_frames(v[None])[0]
        rim_xy, inner_xy = create_cup_pattern(tool)
        origin = p - config.standoff_m * v
        length = config.standoff_m + config.contact_search_m
        xy = np.concatenate([rim_xy, inner_xy])
        starts = origin + xy @ frame[:, :2].T
        fraction, _ = world.cast_rays(starts, starts + length * v)
        depths = fraction * length
        seal = compute_lip_seal(
            origin[None],
            v[None],
            depths[None, : len(rim_xy)],
            depths[None, len(rim_xy) :],
            rim_xy,
            inner_xy,
            frame[None],
            tool,
        )
        details = {**approach_details, **seal.details(0)}

        # --- the swept tool must clear the table and the object --------------------------
        # The cup stops where its lip first touches; with nothing under it, at the planned
        # point (a real arm goes there and finds no surface).
        hit_depths = depths[np.isfinite(depths)]
        first = float(hit_depths.min()) if hit_depths.size else config.standoff_m
        last = seal.last_contact_depth_m[0]
        lip_depth = float(last) if seal.sealed[0] else first
        lip = origin + lip_depth * v
        shaft_front = lip - tool.cup_length_m * v
        shaft_back_start = origin - (tool.cup_length_m + tool.shaft_length_m) * v
        table_z = min(
            compute_cylinder_min_z(origin, lip, tool.cup_body_radius_m),
            compute_cylinder_min_z(shaft_back_start, shaft_front, tool.shaft_radius_m),
        )
        shaft_pen = compute_cylinder_penetration(
            world.client, world.probe_id, shaft_back_start, shaft_front, tool.shaft_radius_m
        )
        cup_stop = origin + max(first - config.collision_tolerance_m * 2, 0.0) * v
        cup_pen = (
            compute_cylinder_penetration(
                world.client, world.probe_id, origin, cup_stop, tool.cup_body_radius_m
            )
            if first > config.collision_tolerance_m * 2
            else 0.0
        )
        details.update(
            tool_min_z_m=table_z, shaft_penetration_m=shaft_pen, cup_penetration_m=cup_pen
        )
        tol = config.collision_tolerance_m
        if table_z < -tol or shaft_pen > tol or cup_pen > tol:
            outcome = _outcome(
                TrialReason.COLLISION, "approach", seal_details=details, holding_force_n=hold
            )
            return outcome, None
        if not seal.sealed[0]:
            outcome = _outcome(
                TrialReason.NO_SEAL, "seal", seal_details=details, holding_force_n=hold
            )
            return outcome, None
        return _execute_lift(
            world,
            seal.contact_points[0],
            seal.plane_normals[0],
            frame,
            config,
            details,
            record_trace,
        )


_JUDGE_BLOCK = 16
"""Steps simulated between vectorised checks of the cup's limits."""


def _execute_lift(
    world: SimWorld,
    contact: np.ndarray,
    plane_normal: np.ndarray,
    frame: np.ndarray,
    config: JudgeConfig,
    details: dict,
    record_trace: bool,
) -> tuple[TrialOutcome, TrialTrace | None]:
    """Attach at ``contact`` with the cup frame ``frame``, then lift, transport and hold.

    ``attachment="bellows"``: the object hangs from the tool through a ball joint at the lip
    centre, and the bellow's restoring torque (:func:`compute_bellow_torque`) is applied every
    step; the lip starts tilted onto the rim plane (normal ``plane_normal``, pointing back at
    the tool). ``attachment="rigid"``: a weld at the contact in the cup frame.
    """
    import pybullet

    c = world.client
    tool = config.tool
    bellows = config.attachment == "bellows"
    axis = frame[:, 2]
    R_align = compute_alignment(axis, -plane_normal) if bellows else np.eye(3)
    lip0 = R_align @ frame
    T_world_cup = make_transform(frame, contact)
    pos, quat = c.getBasePositionAndOrientation(world.object_id)
    T_world_inertial0 = pq_to_pose(pos, quat)
    T_inertial_cup = invert_transform(T_world_inertial0) @ T_world_cup
    parent_pos, parent_quat = pose_to_pq(T_inertial_cup)
    child_pos, child_quat = pose_to_pq(T_world_cup)
    cid = c.createConstraint(
        world.object_id,
        -1,
        -1,
        -1,
        pybullet.JOINT_POINT2POINT if bellows else pybullet.JOINT_FIXED,
        [0.0, 0.0, 0.0],
        parentFramePosition=parent_pos,
        childFramePosition=child_pos,
        parentFrameOrientation=parent_quat,
        childFrameOrientation=child_quat,
    )
    c.changeConstraint(cid, maxForce=config.constraint_max_force_n)
    R_inertial0 = T_world_inertial0[:3, :3]
    # Constant in the object's principal frame: the lip's frame, the lever from the centre of
    # mass to the lip, and the inertia about the lip (so each step only rotates them).
    lip_in_inertial = R_inertial0.T @ lip0
    bellow_in_inertial = R_inertial0.T @ R_align  # tool frame -> bellow rotation, at attach
    lever_in_inertial = T_inertial_cup[:3, 3]
    mass = world.mass.mass_kg
    lever_sq = float(lever_in_inertial @ lever_in_inertial)
    inertia_in_inertial = np.diag(world.mass.principal_inertia) + mass * (
        lever_sq * np.eye(3) - np.outer(lever_in_inertial, lever_in_inertial)
    )
    inertia_inverse_in_inertial = np.linalg.inv(inertia_in_inertial)
    dt = config.world.time_step_s
    path, phase_index = compute_tool_path(contact, config)
    n = len(path)
    window = max(1, int(round(config.force_filter_s / dt)))
    raw = np.zeros((n, 6))
    trace_loads = np.zeros((n, 4))
    trace_util = np.zeros((n, 4))
    poses = np.zeros((n if record_trace else 0, 4, 4))
    maxima = np.zeros(4)
    end_phase, reason, mode, steps = "done", TrialReason.SUCCESS, "", n
    first_free = judged_from = None
    next_judged = 0
    tilts = np.zeros(n)
    # Gravity and the commanded acceleration of the lip centre (second differences of the
    # path), which act on the hanging mass during each step.
    padded = np.concatenate([[contact, contact], path])
    tool_accel = (padded[2:] - 2.0 * padded[1:-1] + padded[:-2]) / dt**2
    weight_less_inertia = mass * (np.array([0.0, 0.0, -GRAVITY_M_S2]) - tool_accel)
    pivots = path.tolist()
    max_force = config.constraint_max_force_n
    # The client's methods, bound once (each lookup on a BulletClient builds a partial).
    get_pose, get_velocity = c.getBasePositionAndOrientation, c.getBaseVelocity
    to_matrix, apply_torque = c.getMatrixFromQuaternion, c.applyExternalTorque
    change, step_simulation = c.changeConstraint, c.stepSimulation
    constraint_state, supported = c.getConstraintState, world.is_supported
    body = world.object_id
    for k in range(n):
        if bellows:
            _, quat = get_pose(body)
            R = np.reshape(to_matrix(quat), (3, 3))
            rotation = compute_rotation_vector(R @ bellow_in_inertial)
            lever = R @ lever_in_inertial  # centre of mass to the lip
            inertia_inverse = R @ inertia_inverse_in_inertial @ R.T
            omega = np.asarray(get_velocity(body)[1])
            f = weight_less_inertia[k]  # torque about the lip: (com - lip) x f
            expected = np.array(
                [
                    f[1] * lever[2] - f[2] * lever[1],
                    f[2] * lever[0] - f[0] * lever[2],
                    f[0] * lever[1] - f[1] * lever[0],
                ]
            )
            torque, tilt = compute_bellow_torque(
                rotation, omega, axis, inertia_inverse, dt, tool, expected
            )
            apply_torque(body, -1, torque.tolist(), pybullet.WORLD_FRAME)
            change(cid, jointChildPivot=pivots[k], maxForce=max_force)
            step_simulation()
            # A point-to-point constraint reports the force on the tool; the object feels its
            # negative. It carries no moment: the bellow's torque is the moment at the lip.
            lip = R @ lip_in_inertial
            state = np.asarray(constraint_state(cid), dtype=np.float64)
            raw[k, :3] = lip.T @ -state
            raw[k, 3:] = lip.T @ torque
            tilts[k] = tilt
        else:
            change(
                cid,
                jointChildPivot=pivots[k],
                jointChildFrameOrientation=child_quat,
                maxForce=max_force,
            )
            step_simulation()
            # pybullet reports the force on the object along world axes and the torque about
            # the contact along the parent (cup) frame's axes; bring the force into the cup
            # frame.
            state = np.asarray(constraint_state(cid), dtype=np.float64)
            raw[k, :3] = frame.T @ state[:3]
            raw[k, 3:] = state[3:]
        if record_trace:
            poses[k] = world.get_object_pose()
        if first_free is None:
            # While the table still supports the object, cup and table share its load in a
            # statically indeterminate way; the compliant bellow carries it only once the
            # object hangs free, so loads are judged from lift-off on, over full filter
            # windows (no single-step release transients).
            # (Manifold points persist a few mm past separation; only pushing ones count.)
            if supported():
                continue
            first_free = k
            judged_from = next_judged = k + window - 1
        # Judge in blocks of steps (vectorised); a drop found in a block ends the trial at
        # its first overloaded step, and the few steps simulated past it are discarded.
        if k < next_judged or ((k - judged_from + 1) % _JUDGE_BLOCK and k != n - 1):
            continue
        totals = np.concatenate([np.zeros((1, 6)), np.cumsum(raw[: k + 1], axis=0)])
        rows = np.arange(next_judged, k + 1)
        filtered = (totals[rows + 1] - totals[rows + 1 - window]) / window
        loads, utilisation = compute_cup_loads(filtered, tool)
        over = np.nonzero((utilisation > 1.0).any(axis=1))[0]
        last = over[0] if over.size else len(rows) - 1
        trace_loads[rows[: last + 1]] = loads[: last + 1]
        trace_util[rows[: last + 1]] = utilisation[: last + 1]
        maxima = np.maximum(maxima, loads[: last + 1].max(axis=0))
        next_judged = k + 1
        if over.size:
            step = int(rows[last])
            phase = PHASES[phase_index[step]]
            end_phase = phase
            reason = (
                TrialReason.DROPPED_LIFTING if phase == "lift" else TrialReason.DROPPED_TRANSPORT
            )
            mode = _name_failure(loads[last], utilisation[last], tool)
            steps = step + 1
            break
    c.removeConstraint(cid)
    if first_free is None:
        log.warning("%s never left the table during the trial", world.obj.name)
        end_phase, reason = "lift", TrialReason.NOT_LIFTED
    details = {
        **details,
        "failure_step": steps if mode else None,
        "lift_off_step": first_free,
    }
    trace = None
    if record_trace:
        judged = np.zeros(steps, dtype=bool)
        if first_free is not None:
            judged[first_free + window - 1 :] = True
        trace = TrialTrace(
            time_s=np.arange(1, steps + 1) * dt,
            phase=phase_index[:steps],
            tool_positions=path[:steps],
            object_poses=poses[:steps],
            tilt_deg=np.degrees(tilts[:steps]),
            loads=trace_loads[:steps],
            utilisation=trace_util[:steps],
            judged=judged,
        )
    outcome = _outcome(
        reason,
        end_phase,
        max_pull_force_n=float(maxima[0]),
        max_peel_torque_nm=float(maxima[1]),
        max_shear_force_n=float(maxima[2]),
        max_twist_torque_nm=float(maxima[3]),
        seal_details=details,
        sim_time_s=steps * dt,
        failure_mode=mode,
        holding_force_n=tool.holding_force_n,
        max_tilt_deg=float(np.degrees(tilts[:steps].max(initial=0.0))),
    )
    return outcome, trace
