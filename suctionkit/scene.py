"""Scenes: objects resting on a table, and the paper's object pose distribution (Appendix V)."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from suctionkit.errors import ConfigError
from suctionkit.geometry import make_transform, transform_points
from suctionkit.mesh import ObjectModel

log = logging.getLogger(__name__)

TABLE_SIZE_M = (2.0, 2.0)
"""Default table extent along world x and y: large enough that no sampled camera
(r <= 0.7 m, polar angle <= 0.1 pi, 640 x 480 at 525 px) sees past its edge."""


@dataclass(frozen=True, eq=False)
class Scene:
    """Objects resting on a table at z = 0 (world frame, z up).

    Attributes
    ----------
    objects : tuple of ObjectModel
    poses : (K, 4, 4) float64
        ``T_world_object`` of each object.
    table_size_m : (2,) float or None
        Extent of the table rectangle centred at the world origin; None for no table.
    fixtures : (B, 2, 3) float64
        Static axis-aligned boxes (min, max corner, world frame) that the camera sees but that
        are not objects: a bin's walls (:mod:`suctionkit.heap`). Rendered, never in the object
        mask. Empty by default.
    """

    objects: tuple[ObjectModel, ...]
    poses: np.ndarray
    table_size_m: tuple[float, float] | None = TABLE_SIZE_M
    fixtures: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))

    def __post_init__(self) -> None:
        objects = tuple(self.objects)
        if not all(isinstance(o, ObjectModel) for o in objects):
            raise ConfigError(
                f"Scene.objects must be ObjectModel instances, got {[type(o) for o in objects]}"
            )
        poses = np.asarray(self.poses, dtype=np.float64).reshape(-1, 4, 4)
        if len(poses) != len(objects):
            raise ConfigError(
                f"Scene has {len(objects)} objects but {len(poses)} poses (one (4, 4) each)"
            )
        if not np.all(np.isfinite(poses)):
            raise ConfigError("Scene.poses must be finite (4, 4) transforms")
        fixtures = np.asarray(self.fixtures, dtype=np.float64).reshape(-1, 2, 3)
        if not (np.all(np.isfinite(fixtures)) and np.all(fixtures[:, 1] > fixtures[:, 0])):
            raise ConfigError("Scene.fixtures must be finite (B, 2, 3) boxes with min < max")
        object.__setattr__(self, "objects", objects)
        object.__setattr__(self, "poses", poses)
        object.__setattr__(self, "fixtures", fixtures)
        if self.table_size_m is not None:
            size = tuple(float(s) for s in np.broadcast_to(self.table_size_m, (2,)))
            if not all(np.isfinite(s) and s > 0 for s in size):
                raise ConfigError(f"Scene.table_size_m={self.table_size_m!r} must be > 0")
            object.__setattr__(self, "table_size_m", size)

    def __len__(self) -> int:
        return len(self.objects)

    def vertices_world(self, index: int) -> np.ndarray:
        """(V, 3) float64 vertices of object ``index`` in the world frame."""
        return transform_points(self.poses[index], self.objects[index].vertices)

    @cached_property
    def bounds_world(self) -> np.ndarray:
        """(K, 2, 3) float64 world-frame axis-aligned bounds (min, max corner) of each object."""
        if not self.objects:
            return np.zeros((0, 2, 3))
        return np.stack(
            [
                np.stack([v.min(axis=0), v.max(axis=0)])
                for v in (self.vertices_world(i) for i in range(len(self)))
            ]
        )

    @cached_property
    def raycasting_scene(self):
        """An Open3D ``RaycastingScene`` of the objects in the world frame (geometry id ``k``
        for object ``k``), then the fixtures (ids ``K`` on), built once per scene. The table is
        not in it: renderers intersect the plane z = 0 analytically."""
        import open3d as o3d

        scene = o3d.t.geometry.RaycastingScene()
        for i, obj in enumerate(self.objects):
            scene.add_triangles(
                o3d.core.Tensor(self.vertices_world(i).astype(np.float32)),
                o3d.core.Tensor(obj.faces.astype(np.uint32)),
            )
        for vertices, faces in (_box_triangles(box) for box in self.fixtures):
            scene.add_triangles(
                o3d.core.Tensor(vertices.astype(np.float32)), o3d.core.Tensor(faces)
            )
        return scene


def _box_triangles(box: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (8, 3), faces (12, 3) uint32)`` of an axis-aligned box ``(min, max)``."""
    import trimesh

    lo, hi = box
    mesh = trimesh.creation.box(extents=hi - lo)
    return np.asarray(mesh.vertices) + (lo + hi) / 2, np.asarray(mesh.faces, dtype=np.uint32)


def create_scene(obj, T_world_object, table_size_m=TABLE_SIZE_M, fixtures=None) -> Scene:
    """A scene of one object (or a sequence of objects) at the given pose(s).

    Parameters
    ----------
    obj : ObjectModel or sequence of ObjectModel
    T_world_object : (4, 4) or (K, 4, 4) float
    table_size_m : (2,) float or None
    fixtures : (B, 2, 3) float, optional
        Static boxes (a bin's walls).
    """
    objects = (obj,) if isinstance(obj, ObjectModel) else tuple(obj)
    fixtures = np.zeros((0, 2, 3)) if fixtures is None else fixtures
    return Scene(objects, np.asarray(T_world_object, dtype=np.float64), table_size_m, fixtures)


def sample_object_pose(
    obj: ObjectModel,
    rng: np.random.Generator,
    planar_range_m: float = 0.1,
    pose_index: int | None = None,
) -> np.ndarray:
    """A resting pose from the paper's state distribution (Appendix V).

    A stable pose is drawn with its probability, then rotated about the vertical through the
    centre of mass by ``theta ~ U[0, 2 pi)`` and moved so that the centre of mass lies at
    ``(x, y) ~ U([-r, r]^2)`` with ``r = planar_range_m``.

    Parameters
    ----------
    obj : ObjectModel
    rng : numpy.random.Generator
    planar_range_m : float
        Half-width of the square of planar positions (paper: 0.1 m).
    pose_index : int, optional
        Use this stable pose instead of drawing one (dataset generation iterates over poses).

    Returns
    -------
    T_world_object : (4, 4) float64
    """
    if not (np.isfinite(planar_range_m) and planar_range_m >= 0):
        raise ConfigError(f"planar_range_m={planar_range_m!r} must be >= 0")
    probs = np.asarray(obj.stable_pose_probabilities, dtype=np.float64)
    if pose_index is None:
        k = int(rng.choice(len(probs), p=probs / probs.sum()))
    elif 0 <= pose_index < len(probs):
        k = int(pose_index)
    else:
        raise ConfigError(f"pose_index={pose_index!r}: {obj.name} has {len(probs)} stable poses")
    T_stable = obj.stable_poses[k]
    com_world = transform_points(T_stable, obj.center_of_mass[None])[0]
    theta = rng.uniform(0.0, 2.0 * np.pi)
    xy = rng.uniform(-planar_range_m, planar_range_m, size=2)
    c, s = np.cos(theta), np.sin(theta)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    to_axis = make_transform(translation=[-com_world[0], -com_world[1], 0.0])
    to_place = make_transform(Rz, [xy[0], xy[1], 0.0])
    return to_place @ to_axis @ T_stable


def sample_scene(
    obj: ObjectModel,
    rng: np.random.Generator,
    planar_range_m: float = 0.1,
    table_size_m=TABLE_SIZE_M,
) -> Scene:
    """A one-object scene with its pose drawn by :func:`sample_object_pose`."""
    return create_scene(obj, sample_object_pose(obj, rng, planar_range_m), table_size_m)
