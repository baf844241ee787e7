"""A pybullet world holding a table and one object, and the settling of objects onto the table.

Each :class:`SimWorld` owns its own ``BulletClient`` in DIRECT mode, so several worlds can live
in one process (one per worker thread or trial). The object appears twice:

- a *dynamic* body whose collision shape is a VHACD convex decomposition (concavities kept),
  with the mesh's mass, centre of mass and inertia, and
- a *probe* body holding the exact triangle mesh (``GEOM_FORCE_CONCAVE_TRIMESH``), static and
  excluded from the dynamics by its collision filter, used by the judge for ray casts and
  swept-volume queries. It is moved onto the dynamic body's pose before each query.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from evaluation.sim.collision import (
    VhacdParams,
    count_convex_parts,
    is_convex,
    load_convex_decomposition,
    silence_native_stdout,
)
from suctionkit.config import ConfigMixin
from suctionkit.constants import GRAVITY_M_S2
from suctionkit.errors import require
from suctionkit.geometry import invert_transform, make_transform
from suctionkit.mesh import ObjectModel

log = logging.getLogger(__name__)

DYNAMIC_GROUP = 1
"""Collision filter group of the table and the dynamic object."""
PROBE_GROUP = 2
"""Collision filter group of the exact-mesh probe body; rays cast with this mask see only it."""


@dataclass(frozen=True)
class WorldConfig(ConfigMixin):
    """Physics and settling parameters of the simulated workspace."""

    time_step_s: float = 1.0 / 240.0
    """Physics step (pybullet's default; its contact solver is tuned for it)."""
    solver_iterations: int = 50
    """Constraint solver iterations per step (pybullet's default)."""
    object_table_friction: float = 0.5
    """Coulomb friction between object and table (plastic or cardboard on a laminated table,
    roughly 0.3-0.6)."""
    rolling_friction: float = 1e-3
    """Rolling friction coefficient (metres, torque per newton of normal force) so that round
    objects come to rest within about a second; with 1e-4 a can still rolls at 8 cm/s after
    3 s. It is higher than hard plastic's rolling resistance (about 0.03 of a 3 cm radius), which
    shortens how far round objects roll, not where they can rest."""
    spinning_friction: float = 1e-3
    """Torsional friction coefficient (metres), for the same reason."""
    restitution: float = 0.0
    """Object-table restitution; plastic parts dropped a few cm barely bounce."""
    collision: str = "vhacd"
    """Dynamic collision geometry: ``"vhacd"`` (convex decomposition, keeps concavities) or
    ``"convex_hull"``. Convex meshes always use their hull."""
    vhacd: VhacdParams = field(default_factory=VhacdParams)
    """Parameters of the convex decomposition."""
    collision_margin_m: float = 1e-4
    """Collision margin of the object's convex parts. Bullet's default (1 mm here) would
    leave the object floating that far above the table."""
    drop_height_m: float = 0.03
    """Gap between the table and the object's lowest point when it is released."""
    planar_offset_m: float = 0.1
    """The resting pose's centre of mass is placed uniformly in ``[-d, d]^2`` (the paper's
    planar pose distribution, ``DESIGN.md``)."""
    rest_linear_speed_m_s: float = 2e-3
    """Below this centre-of-mass speed (and the angular one) the object counts as still."""
    rest_angular_speed_rad_s: float = 2e-2
    """Angular speed threshold for "still"."""
    rest_duration_s: float = 0.1
    """The object is at rest once it has been still for this long."""
    max_settle_time_s: float = 3.0
    """Time cap on settling; a pose that is still moving then is returned with a warning."""

    def __post_init__(self) -> None:
        checks = {
            "time_step_s": 0 < self.time_step_s <= 0.01,
            "solver_iterations": self.solver_iterations >= 1,
            "object_table_friction": self.object_table_friction >= 0,
            "rolling_friction": self.rolling_friction >= 0,
            "spinning_friction": self.spinning_friction >= 0,
            "restitution": 0 <= self.restitution <= 1,
            "collision": self.collision in ("vhacd", "convex_hull"),
            "collision_margin_m": 0 <= self.collision_margin_m <= 0.01,
            "drop_height_m": self.drop_height_m >= 0,
            "planar_offset_m": self.planar_offset_m >= 0,
            "rest_linear_speed_m_s": self.rest_linear_speed_m_s > 0,
            "rest_angular_speed_rad_s": self.rest_angular_speed_rad_s > 0,
            "rest_duration_s": self.rest_duration_s >= 0,
            "max_settle_time_s": self.max_settle_time_s > 0,
        }
        self.check_ranges(
            checks,
            "time step in (0, 0.01] s, frictions and thresholds >= 0, collision 'vhacd' "
            "or 'convex_hull'",
        )


@dataclass(frozen=True, eq=False)
class MassProperties:
    """Inertial frame of an object.

    Attributes
    ----------
    mass_kg : float
    T_object_inertial : (4, 4) float64
        Principal inertial frame (origin at the centre of mass) in the object frame.
    principal_inertia : (3,) float64
        Principal moments, kg m^2.
    """

    mass_kg: float
    T_object_inertial: np.ndarray
    principal_inertia: np.ndarray


def compute_mass_properties(obj: ObjectModel) -> MassProperties:
    """Mass, centre of mass and principal inertia of a uniform-density object.

    The inertia tensor of the closed mesh is scaled to ``obj.mass_kg`` and moved to
    ``obj.center_of_mass`` with the parallel-axis theorem (an object whose centre of mass was
    set by hand keeps the mesh's mass distribution, shifted). Open surfaces use the inertia of
    their bounding box.
    """
    mesh = obj.trimesh
    m = float(obj.mass_kg)
    com = np.asarray(obj.center_of_mass, dtype=np.float64)
    if mesh.is_volume and mesh.volume > 0:
        inertia = np.asarray(mesh.moment_inertia, dtype=np.float64) * (m / mesh.mass)
        d = com - np.asarray(mesh.center_mass, dtype=np.float64)
    else:
        log.warning("%s is not a closed volume; using its bounding box's inertia", obj.name)
        e2 = obj.extents**2
        inertia = np.diag(m / 12.0 * np.array([e2[1] + e2[2], e2[0] + e2[2], e2[0] + e2[1]]))
        d = com - obj.bounds.mean(axis=0)
    inertia = inertia + m * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    return MassProperties(m, make_transform(axes, com), np.maximum(moments, 1e-12))


def pose_to_pq(T: np.ndarray) -> tuple[list, list]:
    """A (4, 4) transform as pybullet's (position, xyzw quaternion) lists."""
    return T[:3, 3].tolist(), Rotation.from_matrix(T[:3, :3]).as_quat().tolist()


def pq_to_pose(position, quaternion) -> np.ndarray:
    """pybullet's (position, xyzw quaternion) as a (4, 4) transform."""
    return make_transform(Rotation.from_quat(quaternion).as_matrix(), np.asarray(position))


def create_dynamic_shape(client, obj: ObjectModel, cfg: WorldConfig) -> int:
    """The dynamic collision shape of ``obj`` in ``client``: its convex decomposition (VHACD,
    cached) or, for convex meshes and one-part decompositions, its exact hull."""
    import pybullet

    c = client
    path = None
    if cfg.collision == "vhacd" and not is_convex(obj.vertices, obj.faces):
        path = load_convex_decomposition(obj.vertices, obj.faces, cfg.vhacd)
        if path is None:
            log.warning(
                "%s: convex decomposition failed; simulating its convex hull instead "
                "(concavities are filled)",
                obj.name,
            )
    if path is not None and count_convex_parts(path) > 1:
        return c.createCollisionShape(pybullet.GEOM_MESH, fileName=str(path))
    # One part: the exact hull is tighter than VHACD's simplified one (at most
    # ``max_vertices_per_hull`` vertices, which bulges past curved surfaces).
    hull = obj.trimesh.convex_hull
    return c.createCollisionShape(pybullet.GEOM_MESH, vertices=hull.vertices.tolist())


def add_object_bodies(
    client, obj: ObjectModel, cfg: WorldConfig
) -> tuple[int, int, MassProperties]:
    """Add ``obj`` to ``client`` twice: the dynamic body (convex parts, the mesh's mass
    properties, ``cfg``'s contact parameters) and the static exact-mesh probe (parked 10 m
    below the table). Collision filters are the caller's to set.

    Returns
    -------
    object_id, probe_id : int
    mass : MassProperties
    """
    import pybullet

    c = client
    mass = compute_mass_properties(obj)
    inertial_pos, inertial_quat = pose_to_pq(mass.T_object_inertial)
    object_id = c.createMultiBody(
        baseMass=mass.mass_kg,
        baseCollisionShapeIndex=create_dynamic_shape(c, obj, cfg),
        baseInertialFramePosition=inertial_pos,
        baseInertialFrameOrientation=inertial_quat,
    )
    # pybullet multiplies the two bodies' coefficients; the plane's are 1.
    c.changeDynamics(
        object_id,
        -1,
        localInertiaDiagonal=mass.principal_inertia.tolist(),
        lateralFriction=cfg.object_table_friction,
        rollingFriction=cfg.rolling_friction,
        spinningFriction=cfg.spinning_friction,
        restitution=cfg.restitution,
        collisionMargin=cfg.collision_margin_m,
    )
    probe_shape = c.createCollisionShape(
        pybullet.GEOM_MESH,
        vertices=obj.vertices.tolist(),
        indices=obj.faces.astype(np.int32).ravel().tolist(),
        flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH,
    )
    probe_id = c.createMultiBody(0, probe_shape, basePosition=[0.0, 0.0, -10.0])
    return object_id, probe_id, mass


class ClientOwner:
    """A world that owns one ``BulletClient``: ``close()`` disconnects it (once), and the world
    is a context manager that closes on exit."""

    client = None

    def _connect(self):
        """Open ``self.client`` in DIRECT mode with gravity and ``self.config``'s time step and
        solver iterations; returns the ``pybullet`` module."""
        with silence_native_stdout((1, 2)):  # pybullet prints its build time on import
            pybullet = require("pybullet", "sim")
        from pybullet_utils import bullet_client

        with silence_native_stdout():
            self.client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        cfg = self.config
        self.client.setGravity(0.0, 0.0, -GRAVITY_M_S2)
        self.client.setPhysicsEngineParameter(
            fixedTimeStep=cfg.time_step_s, numSolverIterations=cfg.solver_iterations
        )
        return pybullet

    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SimWorld(ClientOwner):
    """A table plane at z = 0 and one object, in a private pybullet DIRECT client.

    Parameters
    ----------
    obj : ObjectModel
    config : WorldConfig, optional

    Attributes
    ----------
    client : pybullet_utils.bullet_client.BulletClient
    plane_id, object_id, probe_id : int
        Body ids of the table, the dynamic object and the exact-mesh probe.
    mass : MassProperties

    Examples
    --------
    >>> with SimWorld(create_box((0.05, 0.05, 0.05), mass_kg=0.1)) as world:  # doctest: +SKIP
    ...     world.set_object_pose(np.eye(4))
    """

    def __init__(self, obj: ObjectModel, config: WorldConfig | None = None) -> None:
        self.obj = obj
        self.config = config or WorldConfig()
        pybullet = self._connect()
        c, cfg = self.client, self.config
        plane_shape = c.createCollisionShape(pybullet.GEOM_PLANE)
        self.plane_id = c.createMultiBody(0, plane_shape)
        c.changeDynamics(self.plane_id, -1, lateralFriction=1.0, restitution=1.0)

        self.object_id, self.probe_id, self.mass = add_object_bodies(c, obj, cfg)
        for body in (self.plane_id, self.object_id):
            c.setCollisionFilterGroupMask(body, -1, DYNAMIC_GROUP, DYNAMIC_GROUP)
        # The probe's mask admits rays (group 1) but its group is outside every body's mask.
        c.setCollisionFilterGroupMask(self.probe_id, -1, PROBE_GROUP, DYNAMIC_GROUP)
        c.setCollisionFilterPair(self.probe_id, self.object_id, -1, -1, 0)

    # -- poses ---------------------------------------------------------------------------

    def set_object_pose(self, T_world_object: np.ndarray) -> None:
        """Place the dynamic object (at rest) and the probe at ``T_world_object`` (4, 4)."""
        T_wi = np.asarray(T_world_object, float) @ self.mass.T_object_inertial
        pos, quat = pose_to_pq(T_wi)
        self.client.resetBasePositionAndOrientation(self.object_id, pos, quat)
        self.client.resetBaseVelocity(self.object_id, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        self.sync_probe()

    def get_object_pose(self) -> np.ndarray:
        """``T_world_object`` (4, 4) of the dynamic object now."""
        pos, quat = self.client.getBasePositionAndOrientation(self.object_id)
        return pq_to_pose(pos, quat) @ invert_transform(self.mass.T_object_inertial)

    def get_object_speeds(self) -> tuple[float, float]:
        """Linear speed of the centre of mass (m/s) and angular speed (rad/s)."""
        lin, ang = self.client.getBaseVelocity(self.object_id)
        return float(np.linalg.norm(lin)), float(np.linalg.norm(ang))

    def sync_probe(self) -> None:
        """Move the exact-mesh probe onto the dynamic object's current pose."""
        pos, quat = pose_to_pq(self.get_object_pose())
        self.client.resetBasePositionAndOrientation(self.probe_id, pos, quat)

    # -- queries -------------------------------------------------------------------------

    def cast_rays(self, origins: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cast rays against the object's exact mesh (in its current pose).

        Parameters
        ----------
        origins, ends : (N, 3) float64
            World-frame segment ends.

        Returns
        -------
        fraction : (N,) float64
            Hit position along each segment in [0, 1]; ``inf`` where the ray missed.
        normals : (N, 3) float64
            World-frame surface normals at the hits (zero where missed).
        """
        self.sync_probe()
        origins = np.asarray(origins, dtype=np.float64)
        ends = np.asarray(ends, dtype=np.float64)
        results = self.client.rayTestBatch(
            origins.tolist(), ends.tolist(), collisionFilterMask=PROBE_GROUP
        )
        ids = np.array([r[0] for r in results])
        fraction = np.array([r[2] for r in results], dtype=np.float64)
        normals = np.array([r[4] for r in results], dtype=np.float64).reshape(-1, 3)
        hit = ids == self.probe_id
        return np.where(hit, fraction, np.inf), np.where(hit[:, None], normals, 0.0)

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.client.stepSimulation()

    def is_supported(self) -> bool:
        """Whether the table pushes on the object (after the last step). Manifold points
        persist a few mm past separation; only pushing ones count."""
        contacts = self.client.getContactPoints(self.object_id, self.plane_id)
        return any(pt[9] > 0.0 for pt in contacts)

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass


def sample_drop_pose(obj: ObjectModel, rng: np.random.Generator, config: WorldConfig):
    """A random ``T_world_object`` (4, 4) whose lowest point is ``drop_height_m`` above z = 0.

    The orientation is uniform on SO(3); the centre of mass is over the table origin.
    """
    R = Rotation.random(random_state=rng).as_matrix()
    com = R @ obj.center_of_mass
    z_min = (obj.vertices @ R.T)[:, 2].min()
    return make_transform(R, np.array([-com[0], -com[1], config.drop_height_m - z_min]))


def settle_object(
    obj: ObjectModel, rng: np.random.Generator, config: WorldConfig | None = None
) -> np.ndarray:
    """Drop an object from a random orientation and return its resting pose on the table.

    The object is released ``drop_height_m`` above the table with a uniformly random
    orientation and simulated until it has been still (both speed thresholds) for
    ``rest_duration_s``, or ``max_settle_time_s`` has passed. The resting pose is then slid
    in the table plane so that its centre of mass lies at a uniform random offset in
    ``[-planar_offset_m, planar_offset_m]^2`` (a planar translation keeps a resting pose at
    rest). The same ``rng`` state gives the same pose.

    Parameters
    ----------
    obj : ObjectModel
    rng : numpy.random.Generator
    config : WorldConfig, optional

    Returns
    -------
    T_world_object : (4, 4) float64
    """
    config = config or WorldConfig()
    T_drop = sample_drop_pose(obj, rng, config)
    offset = rng.uniform(-config.planar_offset_m, config.planar_offset_m, size=2)
    with SimWorld(obj, config) as world:
        world.set_object_pose(T_drop)
        still_steps_needed = max(1, int(round(config.rest_duration_s / config.time_step_s)))
        max_steps = int(np.ceil(config.max_settle_time_s / config.time_step_s))
        check_every = 4
        still = 0
        steps = 0
        while steps < max_steps:
            world.step(check_every)
            steps += check_every
            lin, ang = world.get_object_speeds()
            if lin < config.rest_linear_speed_m_s and ang < config.rest_angular_speed_rad_s:
                still += check_every
                if still >= still_steps_needed:
                    break
            else:
                still = 0
        else:
            log.warning(
                "%s still moving after %.1f s of settling (%.3g m/s, %.3g rad/s)",
                obj.name,
                config.max_settle_time_s,
                lin,
                ang,
            )
        T = world.get_object_pose()
    com_world = T[:3, :3] @ obj.center_of_mass + T[:3, 3]
    T[:2, 3] += offset - com_world[:2]
    log.debug("%s settled after %.2f s", obj.name, steps * config.time_step_s)
    return T
