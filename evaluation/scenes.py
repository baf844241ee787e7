"""Trial scenes and their seeding: which randomness a trial draws, and what its planners share.

Every trial's randomness comes from :func:`derive_rng` over ``(seed, object name, trial index,
stream)``, never from the order trials run in, so a run is reproducible with any number of
workers, and every planner sees the SAME resting pose, camera pose and noisy depth image (and the
judge draws the same physical randomness, execution noise included) for a given object and
trial: the scene is settled and rendered once per (object, trial) and shared by the planners.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from evaluation.config import ExecutionNoise

# Random streams of one (object, trial): independent, so that a change in how much randomness one
# step consumes never shifts another step.
STREAM_SETTLE, STREAM_CAMERA, STREAM_NOISE, STREAM_PLAN, STREAM_JUDGE = 0, 1, 2, 3, 4
STREAM_MESH_GRASPS, STREAM_POSE, STREAM_PICK, STREAM_ALIGN = 5, 6, 7, 8


def compute_stable_hash(text: str) -> int:
    """A 32-bit hash of ``text`` that is the same in every process (unlike ``hash``)."""
    return zlib.crc32(text.encode("utf-8"))


def derive_rng(seed: int, object_name: str, trial: int, *stream: int) -> np.random.Generator:
    """The generator of one random stream of one (object, trial).

    ``numpy.random.SeedSequence(seed, spawn_key=(crc32(object_name), trial, *stream))``: the same
    arguments give the same stream in any process and any run order.

    Examples
    --------
    >>> a = derive_rng(0, "mug", 3, STREAM_CAMERA).random()
    >>> b = derive_rng(0, "mug", 3, STREAM_CAMERA).random()
    >>> a == b
    True
    """
    key = (compute_stable_hash(object_name), int(trial), *(int(s) for s in stream))
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=key))


def sample_alignment_error(
    obj, T_world_object: np.ndarray, noise: ExecutionNoise, rng: np.random.Generator
) -> np.ndarray:
    """The pose a known-model planner is given for an object truly at ``T_world_object``.

    A hand alignment to a template leaves the object in its stable pose on the table, off by a
    planar offset of ``N(0, alignment_position_m)`` per horizontal axis and a turn about the
    vertical through the centre of mass of ``N(0, alignment_rotation_rad)``. Returns the
    given ``T_world_object`` (4, 4); with no alignment noise, a copy of the true one.
    """
    T = np.array(T_world_object, dtype=np.float64)
    dx, dy = rng.normal(0.0, noise.alignment_position_m, 2)
    theta = rng.normal(0.0, noise.alignment_rotation_rad)
    com = T[:3, :3] @ np.asarray(getattr(obj, "center_of_mass", np.zeros(3)), float) + T[:3, 3]
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    delta = np.eye(4)
    delta[:3, :3] = R
    delta[:3, 3] = com - R @ com + np.array([dx, dy, 0.0])
    return delta @ T


@dataclass(frozen=True)
class TrialUnit:
    """Trials that share one scene: one object and one trial (novel) or one stable pose
    (known-model protocols), with the keys still to run.

    Attributes
    ----------
    protocol, object_set, object_name, object_class : str
    index : int
        Novel: the trial index. Known-model protocols: the stable pose index.
    todo : tuple of (planner, trial)
        The missing keys of this unit.
    """

    protocol: str
    object_set: str
    object_name: str
    object_class: str
    index: int
    todo: tuple[tuple[str, int], ...]


@dataclass(frozen=True, eq=False)
class TrialScene:
    """What the trials of one unit share: the object, its pose and the camera pose.

    Poses are ``None`` when setting the scene up failed before they were known.
    """

    unit: TrialUnit
    seed: int
    obj: object = None
    T_world_object: np.ndarray | None = None
    T_world_camera: np.ndarray | None = None
    T_world_object_given: np.ndarray | None = None
    """The pose known-model planners were given (true pose plus hand-alignment error)."""


def make_units(
    protocol: str, planner_names, groups: int, per_group: int, objects: dict, done: set
) -> list[TrialUnit]:
    """Units of ``groups`` groups of ``per_group`` consecutive trial indices per object, each
    with the ``(planner, trial)`` keys of ``protocol`` not in ``done``."""
    units = []
    for set_name, members in objects.items():
        for name, cls in members:
            for g in range(groups):
                trials = range(g * per_group, (g + 1) * per_group)
                todo = tuple(
                    (p, t)
                    for t in trials
                    for p in planner_names
                    if (protocol, set_name, name, p, t) not in done
                )
                if todo:
                    units.append(TrialUnit(protocol, set_name, name, cls, g, todo))
    return units
