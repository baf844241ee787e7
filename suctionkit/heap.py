"""Heap scenes: a bin on the table with several objects dropped into it and settled.

A heap is an ordinary :class:`~suctionkit.scene.Scene` whose objects lie in a bin: the bin's
floor is the table plane z = 0 and its four walls are the scene's ``fixtures`` (static boxes
the camera sees but that are never object pixels). Rendering, noise and the sensor path are the
single-object ones (:func:`suctionkit.sensor.sample_scene_depth_image`), with the camera drawn
from the paper's distribution but farther back (``BinConfig.camera_radius_m``) so that it sees
the whole bin.

Settling (:func:`settle_heap`) drops the objects into the bin in pybullet (the ``sim`` extra,
imported only there), one after another: each from a random orientation over a random point
of the bin, just above the heap so far, simulated until everything is still. The objects
collide as their convex hulls here (settling only needs plausible resting poses; the
judge in ``evaluation.sim`` simulates concave objects by their convex decompositions and lets
the heap settle again for ``JudgeConfig.pre_settle_s`` before each pick).

Examples
--------
>>> import numpy as np
>>> from suctionkit.mesh import create_box
>>> boxes = [create_box((0.05, 0.04, 0.03), mass_kg=0.1, name=f"b{i}") for i in range(3)]
>>> heap = sample_heap(boxes, np.random.default_rng(0))  # doctest: +SKIP
>>> len(heap), heap.fixtures.shape  # doctest: +SKIP
(3, (4, 2, 3))
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from suctionkit.config import ConfigMixin
from suctionkit.constants import GRAVITY_M_S2
from suctionkit.errors import ConfigError, require
from suctionkit.geometry import invert_transform, make_transform, transform_points
from suctionkit.mesh import ObjectModel
from suctionkit.scene import Scene, create_scene

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BinConfig(ConfigMixin):
    """A bin (its geometry and camera) and how objects are settled into it."""

    inner_size_m: tuple[float, float] = (0.30, 0.24)
    """Inside extent of the bin along world x and y, centred at the origin (a 30 x 24 cm tote
    holds six of the bundled objects, the largest of which is 22 cm long)."""
    wall_height_m: float = 0.06
    """Height of the walls above the floor (the table plane z = 0)."""
    wall_thickness_m: float = 0.01
    camera_radius_m: tuple[float, float] = (0.65, 0.75)
    """Distance of the camera from the bin centre (polar angle and azimuth as the paper's
    distribution): at 0.65 m a Primesense sees about 0.36 x 0.27 m at the top of the walls,
    the whole bin."""
    drop_gap_m: float = 0.02
    """Vertical gap between consecutive objects of the stack that is released into the bin
    (the lowest starts this far above the walls)."""
    wall_margin_m: float = 0.01
    """Dropped objects start this far inside the walls (their horizontal extent permitting)."""
    friction: float = 0.5
    """Coulomb friction between objects, floor and walls (as ``WorldConfig``)."""
    rolling_friction: float = 1e-3
    spinning_friction: float = 1e-3
    time_step_s: float = 1.0 / 240.0
    rest_linear_speed_m_s: float = 5e-3
    """Every object counts as still below this speed (and the angular one)."""
    rest_angular_speed_rad_s: float = 5e-2
    rest_duration_s: float = 0.1
    max_settle_time_s: float = 4.0
    """Time cap on settling; a heap still moving then is returned with a warning."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "inner_size_m", tuple(float(s) for s in self.inner_size_m))
        object.__setattr__(self, "camera_radius_m", tuple(float(s) for s in self.camera_radius_m))
        lo, hi = self.camera_radius_m
        self.check_ranges(
            {
                "inner_size_m": len(self.inner_size_m) == 2 and min(self.inner_size_m) > 0,
                "wall_height_m": self.wall_height_m > 0,
                "wall_thickness_m": self.wall_thickness_m > 0,
                "camera_radius_m": 0 < lo <= hi,
                "drop_gap_m": self.drop_gap_m >= 0,
                "wall_margin_m": self.wall_margin_m >= 0,
                "friction": self.friction >= 0,
                "rolling_friction": self.rolling_friction >= 0,
                "spinning_friction": self.spinning_friction >= 0,
                "time_step_s": 0 < self.time_step_s <= 0.01,
                "rest_linear_speed_m_s": self.rest_linear_speed_m_s > 0,
                "rest_angular_speed_rad_s": self.rest_angular_speed_rad_s > 0,
                "rest_duration_s": self.rest_duration_s >= 0,
                "max_settle_time_s": self.max_settle_time_s > 0,
            },
            "sizes > 0, 0 < camera radius low <= high, gaps, margins and frictions >= 0, time "
            "step in (0, 0.01] s",
        )


def compute_bin_walls(config: BinConfig) -> np.ndarray:
    """(4, 2, 3) float64: the walls as axis-aligned boxes (min, max corner), world frame.

    The walls stand on the table outside the inner rectangle: -x, +x (full outer length in y),
    then -y, +y (between them).
    """
    hx, hy = config.inner_size_m[0] / 2, config.inner_size_m[1] / 2
    t, h = config.wall_thickness_m, config.wall_height_m
    return np.array(
        [
            [[-hx - t, -hy - t, 0.0], [-hx, hy + t, h]],
            [[hx, -hy - t, 0.0], [hx + t, hy + t, h]],
            [[-hx, -hy - t, 0.0], [hx, -hy, h]],
            [[-hx, hy, 0.0], [hx, hy + t, h]],
        ]
    )


def create_heap_scene(objects, T_world_objects, config: BinConfig | None = None) -> Scene:
    """The scene of a heap: the objects at their poses in the bin of ``config`` (its walls as
    fixtures). ``objects`` may be empty (a bare bin)."""
    config = config or BinConfig()
    objects = tuple(objects)
    poses = np.asarray(T_world_objects, dtype=np.float64).reshape(-1, 4, 4)
    return create_scene(objects, poses, fixtures=compute_bin_walls(config))


def compute_inside_bin(points_world: np.ndarray, config: BinConfig) -> np.ndarray:
    """(N,) bool: world points over the bin's floor, inside its walls."""
    p = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
    hx, hy = config.inner_size_m[0] / 2, config.inner_size_m[1] / 2
    return (np.abs(p[:, 0]) <= hx) & (np.abs(p[:, 1]) <= hy)


def compute_objects_in_bin(scene: Scene, config: BinConfig) -> np.ndarray:
    """(K,) bool: objects of ``scene`` in the bin (:func:`compute_poses_in_bin`)."""
    return compute_poses_in_bin(scene.objects, scene.poses, config)


def compute_poses_in_bin(objects, T_world_objects: np.ndarray, config: BinConfig) -> np.ndarray:
    """(K,) bool: objects whose centre of mass is over the bin's floor and not below it."""
    objects = tuple(objects)
    if not objects:
        return np.zeros(0, dtype=bool)
    poses = np.asarray(T_world_objects, dtype=np.float64).reshape(-1, 4, 4)
    com = np.stack([transform_points(T, o.center_of_mass[None])[0] for o, T in zip(objects, poses)])
    return compute_inside_bin(com, config) & (com[:, 2] > -0.01)


def compute_bin_mask(depth, config: BinConfig) -> np.ndarray:
    """(H, W) bool: valid pixels whose world point lies over the bin's floor (inside the walls,
    below their top plus the camera's view of what is in the bin); needs the camera pose.

    The walls themselves are outside the mask: their tops and outer faces lie outside the inner
    rectangle, and their inner faces are at most a wall thickness away from it and lower than
    the objects' tops only near the floor.
    """
    if depth.T_world_camera is None:
        raise ConfigError("compute_bin_mask needs the camera pose (depth.T_world_camera)")
    points = transform_points(depth.T_world_camera, depth.to_points_camera().reshape(-1, 3))
    hx, hy = config.inner_size_m[0] / 2, config.inner_size_m[1] / 2
    inside = (np.abs(points[:, 0]) < hx - 1e-3) & (np.abs(points[:, 1]) < hy - 1e-3)
    return inside.reshape(depth.shape) & depth.valid_mask


def sample_drop_pose(obj: ObjectModel, rng: np.random.Generator, config: BinConfig, z_m: float):
    """A release pose ``T_world_object`` (4, 4): a uniform orientation, the centre over a uniform
    point of the bin (kept ``wall_margin_m`` from the walls where the object's size allows), the
    lowest point at height ``z_m``."""
    from scipy.spatial.transform import Rotation

    hx, hy = config.inner_size_m[0] / 2, config.inner_size_m[1] / 2
    R = Rotation.random(random_state=rng).as_matrix()
    v = obj.vertices @ R.T
    lo, hi = v.min(axis=0), v.max(axis=0)
    centre = (lo + hi) / 2
    room = np.maximum(np.array([hx, hy]) - (hi - lo)[:2] / 2 - config.wall_margin_m, 0.0)
    xy = rng.uniform(-room, room)
    return make_transform(R, np.array([xy[0] - centre[0], xy[1] - centre[1], z_m - lo[2]]))


class _HeapSim:
    """The settling world: floor, walls and the objects as convex hulls (pybullet DIRECT)."""

    def __init__(self, config: BinConfig):
        from suctionkit.native import silence_native_stdout

        with silence_native_stdout((1, 2)):  # pybullet prints its build time on import
            pybullet = require("pybullet", "sim")
        from pybullet_utils import bullet_client

        self.pybullet, self.config = pybullet, config
        with silence_native_stdout():
            self.client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        c = self.client
        c.setGravity(0.0, 0.0, -GRAVITY_M_S2)
        c.setPhysicsEngineParameter(fixedTimeStep=config.time_step_s)
        static = [c.createMultiBody(0, c.createCollisionShape(pybullet.GEOM_PLANE))]
        for lo, hi in compute_bin_walls(config):
            shape = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=((hi - lo) / 2).tolist())
            static.append(c.createMultiBody(0, shape, basePosition=((lo + hi) / 2).tolist()))
        for body in static:
            c.changeDynamics(body, -1, lateralFriction=1.0, restitution=0.0)
        self.bodies: list[int] = []
        self.coms: list[np.ndarray] = []

    def add(self, obj: ObjectModel, T_world_object: np.ndarray) -> int:
        c, cfg = self.client, self.config
        hull = obj.trimesh.convex_hull
        shape = c.createCollisionShape(
            self.pybullet.GEOM_MESH, vertices=np.asarray(hull.vertices).tolist()
        )
        com = np.asarray(obj.center_of_mass, dtype=np.float64)
        body = c.createMultiBody(
            baseMass=float(obj.mass_kg),
            baseCollisionShapeIndex=shape,
            baseInertialFramePosition=com.tolist(),
        )
        c.changeDynamics(
            body,
            -1,
            lateralFriction=cfg.friction,
            rollingFriction=cfg.rolling_friction,
            spinningFriction=cfg.spinning_friction,
            restitution=0.0,
            collisionMargin=1e-4,
        )
        self.bodies.append(body)
        self.coms.append(com)
        self.place(len(self.bodies) - 1, T_world_object)
        return body

    def place(self, k: int, T_world_object: np.ndarray) -> None:
        from scipy.spatial.transform import Rotation

        # pybullet's base pose is the inertial frame's (the centre of mass, object axes).
        T = np.asarray(T_world_object, dtype=np.float64) @ make_transform(translation=self.coms[k])
        body = self.bodies[k]
        quat = Rotation.from_matrix(T[:3, :3]).as_quat().tolist()
        self.client.resetBasePositionAndOrientation(body, T[:3, 3].tolist(), quat)
        self.client.resetBaseVelocity(body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])

    def pose(self, k: int) -> np.ndarray:
        from scipy.spatial.transform import Rotation

        pos, quat = self.client.getBasePositionAndOrientation(self.bodies[k])
        T = make_transform(Rotation.from_quat(quat).as_matrix(), np.asarray(pos))
        return T @ invert_transform(make_transform(translation=self.coms[k]))

    def top_z(self) -> float:
        """Highest point of the objects placed so far (0: the floor)."""
        tops = [self.client.getAABB(b)[1][2] for b in self.bodies]
        return max(tops, default=0.0)

    def settle(self, max_time_s: float) -> bool:
        """Step until every object has been still for ``rest_duration_s``; False at the cap."""
        cfg, c = self.config, self.client
        needed = max(1, int(round(cfg.rest_duration_s / cfg.time_step_s)))
        max_steps = int(np.ceil(max_time_s / cfg.time_step_s))
        still = steps = 0
        while steps < max_steps:
            for _ in range(4):
                c.stepSimulation()
            steps += 4
            speeds = np.array([c.getBaseVelocity(b) for b in self.bodies], dtype=np.float64)
            lin = np.linalg.norm(speeds[:, 0], axis=1).max()
            ang = np.linalg.norm(speeds[:, 1], axis=1).max()
            if lin < cfg.rest_linear_speed_m_s and ang < cfg.rest_angular_speed_rad_s:
                still += 4
                if still >= needed:
                    return True
            else:
                still = 0
        return False

    def close(self) -> None:
        self.client.disconnect()


MAX_DROP_ATTEMPTS = 3
"""An object that ends outside the bin is dropped again (a new draw) up to this many times."""


def settle_heap(objects, rng: np.random.Generator, config: BinConfig | None = None) -> np.ndarray:
    """Drop ``objects`` into the bin one after another in pybullet; return their resting poses.

    Each object is released ``drop_gap_m`` above the heap so far, from a random orientation
    over a random point of the bin (:func:`sample_drop_pose`), and simulated until everything
    is still (or ``max_settle_time_s``) before the next one. An object that bounces out of the
    bin is dropped again, up to :data:`MAX_DROP_ATTEMPTS` times (then it stays where it fell,
    with a warning). The same ``rng`` state gives the same heap.

    Parameters
    ----------
    objects : sequence of ObjectModel
    rng : numpy.random.Generator
    config : BinConfig, optional

    Returns
    -------
    T_world_objects : (K, 4, 4) float64
    """
    config = config or BinConfig()
    objects = tuple(objects)
    if not all(isinstance(o, ObjectModel) for o in objects):
        raise ConfigError("settle_heap: objects must be ObjectModel instances")
    if not objects:
        return np.zeros((0, 4, 4))
    sim = _HeapSim(config)
    try:
        for k, obj in enumerate(objects):
            for attempt in range(MAX_DROP_ATTEMPTS):
                T = sample_drop_pose(obj, rng, config, sim.top_z() + config.drop_gap_m)
                if attempt == 0:
                    sim.add(obj, T)
                else:
                    sim.place(k, T)
                if not sim.settle(config.max_settle_time_s):
                    log.warning("heap: still moving %.1f s after dropping %s",
                                config.max_settle_time_s, obj.name)  # fmt: skip
                com = transform_points(sim.pose(k), obj.center_of_mass[None])
                if compute_inside_bin(com, config)[0]:
                    break
            else:
                log.warning("heap: %s fell out of the bin %d times", obj.name, MAX_DROP_ATTEMPTS)
        poses = np.stack([sim.pose(k) for k in range(len(objects))])
    finally:
        sim.close()
    return poses


def sample_heap(objects, rng: np.random.Generator, config: BinConfig | None = None) -> Scene:
    """A heap scene: ``objects`` dropped into the bin and settled (:func:`settle_heap`)."""
    config = config or BinConfig()
    return create_heap_scene(objects, settle_heap(objects, rng, config), config)
