"""The judge among neighbours: one suction pick from a heap in a bin.

The single-object judge (:mod:`evaluation.sim.judge`) with every object of the heap in the world
(each a dynamic VHACD body with its exact-mesh probe, as :class:`~evaluation.sim.world.SimWorld`
builds one) and the bin's walls as static boxes:

1. **plan / approach**: as for one object; the swept cup and shaft must clear the table, the
   walls and *every* object (a shaft that hits a neighbour is a ``collision``).
2. **seal**: the rays of the lip pattern hit the nearest probe of any object; the object of the
   nearest hit is the one the cup touches, and rays that land on another object count as
   missing (a lip that straddles two objects does not seal).
3. **lift / transport / hold**: the touched object hangs from the compliant bellow as in the
   single-object judge, lifted high enough that its lowest point clears the walls by
   :data:`WALL_CLEARANCE_M`; the neighbours are dynamic bodies throughout, so whatever the picked
   object drags or knocks over moves. It counts as free of the heap once nothing beneath it
   (table or neighbour) pushes on it.
4. **after**: the world is simulated until everything is still again (at most
   :data:`AFTER_SETTLE_S`) and every object's pose is read back. The picked object leaves the
   bin on success; an object whose centre of mass ends outside the bin's walls (dropped in
   transport, knocked over a wall) has left it too.

A collision or a failed seal ends the pick before anything moves: the heap stays as it was.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from evaluation.sim.collision import compute_cylinder_min_z, compute_cylinder_penetration
from evaluation.sim.judge import (
    JudgeConfig,
    TrialOutcome,
    TrialReason,
    _execute_lift,
    _outcome,
    _perturb_grasp,
)
from evaluation.sim.tool import compute_lip_seal, create_cup_pattern
from evaluation.sim.world import (
    DYNAMIC_GROUP,
    PROBE_GROUP,
    ClientOwner,
    WorldConfig,
    add_object_bodies,
    pose_to_pq,
    pq_to_pose,
)
from suctionkit.errors import GraspError
from suctionkit.geometry import compute_frames, invert_transform, transform_points
from suctionkit.grasp import SuctionGrasps
from suctionkit.heap import BinConfig, compute_bin_walls, compute_poses_in_bin

log = logging.getLogger(__name__)

WALL_CLEARANCE_M = 0.03
"""The lift raises the picked object's lowest point at least this far above the walls."""
AFTER_SETTLE_S = 1.5
"""Time cap on letting the heap come to rest after a pick."""
SUPPORT_NORMAL_Z = 0.2
"""A contact supports the picked object when its normal on the object points up at least this
much (a neighbour beneath it, not one rubbing its side)."""


class HeapWorld(ClientOwner):
    """The table, the bin's walls and every object of a heap, in a private pybullet client.

    Exposes the attributes of :class:`~evaluation.sim.world.SimWorld` for one *target* object
    (``object_id``, ``probe_id``, ``mass``, ``obj``; :meth:`set_target` chooses it), so that the
    single-object lift (``evaluation.sim.judge._execute_lift``) runs on it unchanged.
    """

    def __init__(self, objects, poses, bin_config: BinConfig, config: WorldConfig | None = None):
        self.objects = tuple(objects)
        self.config = config or WorldConfig()
        self.bin = bin_config
        pybullet = self._connect()
        c, cfg = self.client, self.config
        self.plane_id = c.createMultiBody(0, c.createCollisionShape(pybullet.GEOM_PLANE))
        self.wall_ids = []
        for lo, hi in compute_bin_walls(bin_config):
            shape = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=((hi - lo) / 2).tolist())
            self.wall_ids.append(c.createMultiBody(0, shape, basePosition=((lo + hi) / 2).tolist()))
        for body in (self.plane_id, *self.wall_ids):
            c.changeDynamics(body, -1, lateralFriction=1.0, restitution=1.0)
            c.setCollisionFilterGroupMask(body, -1, DYNAMIC_GROUP, DYNAMIC_GROUP)
        self.body_ids, self.probe_ids, self.masses = [], [], []
        self.removed: set[int] = set()
        for obj in self.objects:
            body, probe, mass = add_object_bodies(c, obj, cfg)
            c.setCollisionFilterGroupMask(body, -1, DYNAMIC_GROUP, DYNAMIC_GROUP)
            c.setCollisionFilterGroupMask(probe, -1, PROBE_GROUP, DYNAMIC_GROUP)
            self.body_ids.append(body)
            self.probe_ids.append(probe)
            self.masses.append(mass)
        for probe in self.probe_ids:
            for body in self.body_ids:
                c.setCollisionFilterPair(probe, body, -1, -1, 0)
        for k, T in enumerate(np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)):
            self.set_pose(k, T)
        self.set_target(0)

    # -- the target (what the single-object lift sees) -----------------------------------
    def set_target(self, k: int) -> None:
        self.target = int(k)
        self.obj = self.objects[k] if self.objects else None
        self.object_id = self.body_ids[k] if self.objects else -1
        self.probe_id = self.probe_ids[k] if self.objects else -1
        self.mass = self.masses[k] if self.objects else None

    def get_object_pose(self) -> np.ndarray:
        return self.get_pose(self.target)

    def is_supported(self) -> bool:
        """Whether anything beneath the target (table, walls, a neighbour) pushes it up."""
        for pt in self.client.getContactPoints(bodyA=self.object_id):
            if pt[2] in self.probe_ids:
                continue
            if pt[9] > 0.0 and pt[7][2] >= SUPPORT_NORMAL_Z:
                return True
        return False

    # -- poses -----------------------------------------------------------------------------
    def set_pose(self, k: int, T_world_object: np.ndarray) -> None:
        T_wi = np.asarray(T_world_object, float) @ self.masses[k].T_object_inertial
        pos, quat = pose_to_pq(T_wi)
        self.client.resetBasePositionAndOrientation(self.body_ids[k], pos, quat)
        self.client.resetBaseVelocity(self.body_ids[k], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])

    def get_pose(self, k: int) -> np.ndarray:
        pos, quat = self.client.getBasePositionAndOrientation(self.body_ids[k])
        return pq_to_pose(pos, quat) @ invert_transform(self.masses[k].T_object_inertial)

    def get_poses(self, default: np.ndarray | None = None) -> np.ndarray:
        """(K, 4, 4) poses now; a removed object keeps its row of ``default``."""
        poses = np.zeros((len(self.objects), 4, 4)) if default is None else default.copy()
        for k in self._present():
            poses[k] = self.get_pose(k)
        return poses

    def remove(self, k: int) -> None:
        """Take object ``k`` out of the world (carried away by the tool)."""
        self.client.removeBody(self.body_ids[k])
        self.removed.add(int(k))

    def _present(self) -> list[int]:
        return [k for k in range(len(self.objects)) if k not in self.removed]

    def sync_probes(self) -> None:
        for k in self._present():
            probe = self.probe_ids[k]
            pos, quat = pose_to_pq(self.get_pose(k))
            self.client.resetBasePositionAndOrientation(probe, pos, quat)

    # -- queries ---------------------------------------------------------------------------
    def cast_rays(self, origins: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rays against every object's exact mesh: ``(fraction (N,), object (N,))``, fraction
        ``inf`` and object -1 where a ray misses them all."""
        self.sync_probes()
        results = self.client.rayTestBatch(
            np.asarray(origins, float).tolist(),
            np.asarray(ends, float).tolist(),
            collisionFilterMask=PROBE_GROUP,
        )
        index = {probe: k for k, probe in enumerate(self.probe_ids)}
        which = np.array([index.get(r[0], -1) for r in results], dtype=np.int64)
        fraction = np.array([r[2] for r in results], dtype=np.float64)
        return np.where(which >= 0, fraction, np.inf), which

    def penetration(self, start, end, radius_m: float) -> float:
        """Deepest penetration of a solid cylinder into any object or wall."""
        bodies = (*self.probe_ids, *self.wall_ids)
        return max(
            (compute_cylinder_penetration(self.client, b, start, end, radius_m) for b in bodies),
            default=0.0,
        )

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.client.stepSimulation()

    def settle(self, max_time_s: float) -> None:
        """Step until every object is still (``WorldConfig`` thresholds) or ``max_time_s``."""
        cfg = self.config
        needed = max(1, int(round(cfg.rest_duration_s / cfg.time_step_s)))
        still = 0
        for _ in range(int(np.ceil(max_time_s / cfg.time_step_s / 4))):
            self.step(4)
            bodies = [self.body_ids[k] for k in self._present()]
            speeds = np.array([self.client.getBaseVelocity(b) for b in bodies], float)
            if not len(speeds):
                return
            lin = np.linalg.norm(speeds[:, 0], axis=1).max()
            ang = np.linalg.norm(speeds[:, 1], axis=1).max()
            if lin < cfg.rest_linear_speed_m_s and ang < cfg.rest_angular_speed_rad_s:
                still += 4
                if still >= needed:
                    return
            else:
                still = 0


@dataclass(frozen=True, eq=False)
class HeapPick:
    """What one pick from a heap did.

    Attributes
    ----------
    outcome : TrialOutcome
        The judge's outcome, as for one object (``seal_details["touched_object"]`` is the
        index of the object the cup touched, or None).
    touched : int or None
        Index of the object the cup touched (the picked one on success).
    poses_after : (K, 4, 4) float64
        Every object's pose once the heap is still again (the picked object's where it was
        carried or dropped).
    in_bin : (K,) bool
        Objects still in the bin afterwards (False for the picked object on success and for
        any that fell out).
    """

    outcome: TrialOutcome
    touched: int | None
    poses_after: np.ndarray
    in_bin: np.ndarray


def simulate_heap_pick(
    objects,
    T_world_objects: np.ndarray,
    grasp_world: SuctionGrasps,
    bin_config: BinConfig | None = None,
    config: JudgeConfig | None = None,
    rng: np.random.Generator | None = None,
) -> HeapPick:
    """Execute one suction grasp on a heap in a bin and judge it (see the module docstring).

    Parameters
    ----------
    objects : sequence of ObjectModel
    T_world_objects : (K, 4, 4) float64
    grasp_world : SuctionGrasps
        At most one grasp, world frame.
    bin_config : BinConfig, optional
    config : JudgeConfig, optional
    rng : numpy.random.Generator, optional
        Needed only with execution noise.
    """
    bin_config = bin_config or BinConfig()
    config = config or JudgeConfig()
    tool = config.tool
    objects = tuple(objects)
    poses = np.asarray(T_world_objects, dtype=np.float64).reshape(-1, 4, 4)
    if grasp_world.frame != "world":
        raise GraspError(
            f"simulate_heap_pick: grasp_world.frame={grasp_world.frame!r}; use 'world'"
        )
    if len(grasp_world) > 1:
        raise GraspError(f"simulate_heap_pick judges one grasp; got a batch of {len(grasp_world)}")
    hold = tool.holding_force_n

    def unchanged(reason, phase, poses_now, touched=None, **kw) -> HeapPick:
        outcome = _outcome(reason, phase, holding_force_n=hold, **kw)
        inside = compute_poses_in_bin(objects, poses_now, bin_config)
        return HeapPick(outcome, touched, poses_now, inside)

    if len(grasp_world) == 0 or not grasp_world.valid[0] or not objects:
        return unchanged(TrialReason.NO_GRASP, "plan", poses)
    p, v = _perturb_grasp(grasp_world.points[0], grasp_world.approaches[0], config, rng)
    angle = float(np.degrees(np.arccos(np.clip(-v[2], -1.0, 1.0))))
    details = {"approach_angle_deg": angle, "executed_point": p.tolist(),
               "executed_approach": v.tolist(), "touched_object": None}  # fmt: skip
    if angle > config.max_approach_angle_deg:
        return unchanged(TrialReason.UNREACHABLE, "approach", poses, seal_details=details)

    with HeapWorld(objects, poses, bin_config, config.world) as world:
        world.step(int(round(config.pre_settle_s / config.world.time_step_s)))
        poses_now = world.get_poses()
        frame = compute_frames(v[None])[0]
        rim_xy, inner_xy = create_cup_pattern(tool)
        origin = p - config.standoff_m * v
        length = config.standoff_m + config.contact_search_m
        starts = origin + np.concatenate([rim_xy, inner_xy]) @ frame[:, :2].T
        fraction, which = world.cast_rays(starts, starts + length * v)
        depths = fraction * length
        hit = np.isfinite(depths)
        touched = int(which[np.argmin(np.where(hit, depths, np.inf))]) if hit.any() else None
        # Rays that land on another object than the touched one find no surface of it.
        on_target = np.where(which == touched, depths, np.inf) if touched is not None else depths
        seal = compute_lip_seal(
            origin[None], v[None], on_target[None, : len(rim_xy)],
            on_target[None, len(rim_xy):], rim_xy, inner_xy, frame[None], tool,
        )  # fmt: skip
        details.update(seal.details(0), touched_object=touched)

        first = float(depths[hit].min()) if hit.any() else config.standoff_m
        last = seal.last_contact_depth_m[0]
        lip = origin + (float(last) if seal.sealed[0] else first) * v
        shaft_front = lip - tool.cup_length_m * v
        shaft_back = origin - (tool.cup_length_m + tool.shaft_length_m) * v
        table_z = min(
            compute_cylinder_min_z(origin, lip, tool.cup_body_radius_m),
            compute_cylinder_min_z(shaft_back, shaft_front, tool.shaft_radius_m),
        )
        tol = config.collision_tolerance_m
        shaft_pen = world.penetration(shaft_back, shaft_front, tool.shaft_radius_m)
        cup_stop = origin + max(first - tol * 2, 0.0) * v
        cup_pen = (
            world.penetration(origin, cup_stop, tool.cup_body_radius_m) if first > tol * 2 else 0.0
        )
        details.update(tool_min_z_m=table_z, shaft_penetration_m=shaft_pen,
                       cup_penetration_m=cup_pen)  # fmt: skip
        if table_z < -tol or shaft_pen > tol or cup_pen > tol:
            return unchanged(TrialReason.COLLISION, "approach", poses_now, touched,
                             seal_details=details)  # fmt: skip
        if not seal.sealed[0]:
            return unchanged(TrialReason.NO_SEAL, "seal", poses_now, touched, seal_details=details)

        world.set_target(touched)
        lowest = transform_points(poses_now[touched], objects[touched].vertices)[:, 2].min()
        needed = bin_config.wall_height_m + WALL_CLEARANCE_M - float(lowest)
        lift_config = config.replace(lift_height_m=max(config.lift_height_m, needed))
        outcome, _ = _execute_lift(
            world, seal.contact_points[0], seal.plane_normals[0], frame, lift_config, details,
            False,
        )  # fmt: skip
        if outcome.success:  # carried out of the bin: it stays at the destination
            world.remove(touched)
        world.settle(AFTER_SETTLE_S)
        final = world.get_poses(default=poses_now)
    inside = compute_poses_in_bin(objects, final, bin_config)
    if outcome.success:
        inside[touched] = False
    return HeapPick(outcome, touched, final, inside)
