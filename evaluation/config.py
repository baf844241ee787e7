"""Typed configuration of an evaluation run, saved as ``<out>/config.json``."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from evaluation.sim.judge import JudgeConfig
from suctionkit.config import ConfigMixin
from suctionkit.errors import ConfigError
from suctionkit.heap import BinConfig
from suctionkit.noise import DepthNoise
from suctionkit.objects.classes import OBJECT_CLASSES
from suctionkit.sensor import (  # noqa: F401 - the presets, re-exported for the CLI
    CARMINE_DEPTH_NOISE,
    DEFAULT_DEPTH_NOISE_PRESET,
    DEPTH_NOISE_PRESETS,
    create_depth_noise,
)

log = logging.getLogger(__name__)

PROTOCOLS = ("novel", "known-best", "known-random", "bin")
"""``novel``: plan from a noisy depth image of an object in a random resting pose (paper Table III,
Fig. 7). ``known-best``: execute the best of grasps precomputed on the mesh, ranked by each
known-model metric in a known stable pose (Table II, Fig. 6). ``known-random``: execute grasps
drawn uniformly from the reachable precomputed grasps and score each metric's predictions (Table
IV, Fig. 8). ``bin``: clear bins of settled heaps, one pick after another (past the paper)."""
PAPER_PROTOCOLS = ("novel", "known-best", "known-random")
"""The paper's protocols (``suctionkit evaluate --protocol all``)."""
DEFAULT_CYCLE_TIME_S = 8.0
"""Robot time per pick attempt besides planning, for picks per hour: an assumed cycle of a
YuMi-class arm (move over the bin, approach, seal, lift, transport, place, return out of the
camera's view) at about 1 m/s, not a measurement. For scale: Dex-Net 4.0 reports over 300 mean
picks per hour on a physical YuMi, about 12 s per pick including perception and planning."""

DEFAULT_OBJECT_SETS = OBJECT_CLASSES
DEFAULT_DEPTH_NOISE = DEPTH_NOISE_PRESETS[DEFAULT_DEPTH_NOISE_PRESET]
"""The evaluation sensor (``--depth-noise carmine``), as overrides of ``DepthNoise()``; the
presets live with the sensor (:mod:`suctionkit.sensor`)."""
DEFAULT_TRIALS = 3
"""Default trials per object (novel) or per object and stable pose (known-model protocols)."""


@dataclass(frozen=True)
class ExecutionNoise(ConfigMixin):
    """How the world differs from what the planner is told (``docs/judge.md``, "Execution
    noise", gives the reasoning for each default).

    Every protocol perturbs the executed grasp from the planned one (camera-to-robot
    calibration and the arm's repeatability); the known-model protocols, and the known-model
    planners of the novel protocol, are also given an object pose that differs from the true
    one by a hand-alignment error (the paper's objects were aligned by hand to a rendered
    template). Normal distributions; ``scaled(0)`` turns all of it off.
    """

    position_m: float = 0.001
    """Standard deviation, per world axis, of the executed contact point's offset from the
    planned one (1.7 mm RMS in 3-D: hand-eye calibration of a structured-light camera at
    0.5-0.7 m leaves 1-2 mm; the arm's repeatability, 0.02 mm, is negligible beside it)."""
    approach_rad: float = 0.0175
    """Standard deviation, per axis of a rotation vector, of the executed approach's rotation
    from the planned one (1 degree: calibration's rotation error and the tool's mounting)."""
    alignment_position_m: float = 0.002
    """Known-model protocols: standard deviation, per horizontal axis, of the true pose's
    offset from the pose given to the planner (aligning an object to a template image by hand:
    about 2 px of a Primesense at 0.6 m, 1.1 mm per px)."""
    alignment_rotation_rad: float = 0.035
    """Known-model protocols: standard deviation of the true pose's rotation about the vertical
    from the given pose (2 degrees by eye)."""

    def __post_init__(self) -> None:
        self.check_ranges(
            {
                "position_m": 0 <= self.position_m <= 0.05,
                "approach_rad": 0 <= self.approach_rad <= 0.5,
                "alignment_position_m": 0 <= self.alignment_position_m <= 0.05,
                "alignment_rotation_rad": 0 <= self.alignment_rotation_rad <= 0.5,
            },
            "standard deviations >= 0, at most 5 cm and 0.5 rad (lengths in metres, angles in "
            "radians)",
        )

    def scaled(self, factor: float) -> ExecutionNoise:
        """Every standard deviation times ``factor`` (0: no noise, 2: twice the default)."""
        if not (np.isfinite(factor) and factor >= 0):
            raise ConfigError(f"execution noise scale {factor!r} must be a finite number >= 0")
        return ExecutionNoise(**{k: v * float(factor) for k, v in self.to_dict().items()})

    @property
    def enabled(self) -> bool:
        return any(v > 0 for v in self.to_dict().values())


NO_EXECUTION_NOISE = ExecutionNoise().scaled(0.0)
"""The noise-free world (a config saved before execution noise existed ran without it)."""


@dataclass(frozen=True)
class EvaluationConfig(ConfigMixin):
    """Everything that determines the trials of a run (and so must match when it is resumed).

    Built from keywords or :meth:`from_dict`; nested configurations may be given as dicts of
    their fields and are validated when the config is built.

    Attributes
    ----------
    protocols : tuple of str
        Any of :data:`PROTOCOLS`.
    object_sets : tuple of str
        Names understood by ``suctionkit.objects.load_object_set`` (or folders of meshes).
    planners : tuple of str
        Planners of the novel-object protocol (registry names), resolved before the run starts.
    model_planners : tuple of str
        Planners whose ``score`` ranks / classifies mesh grasps in the known-model protocols.
    trials : int
        Novel protocol: trials per object. Known-model protocols: trials per object and stable
        pose (the paper: 5 per pose for Table II; 125 per object for Table IV).
    seed : int
        Root of every trial's random stream (see ``evaluation.runner.derive_rng``).
    max_objects : int or None
        Use only the first ``max_objects`` objects of each set (for quick runs).
    planner_params : dict
        ``{planner name: {keyword: value}}`` passed to ``planners.create``.
    judge : JudgeConfig
        The simulated judge. Its own execution-noise fields must stay 0: the run's execution
        noise is ``execution_noise``, which the judge is given when the run starts.
    depth_noise : DepthNoise
        The evaluation's sensor. The default (``carmine``) models the paper's physical sensor
        rather than its training augmentation: correlated Gaussian noise of 2 mm (the paper's
        5 mm was chosen by grid search as a training-data model; under it a flat face measures
        3-5 mm RMS from its approach plane and the image planners' normals are off by 15-30
        degrees, more than the cup tolerates), and no multiplicative Gamma term: one draw of it
        scales the whole image by about +-3 % (1 sigma), i.e. shifts an object 0.6 m away by
        about 2 cm, a depth-calibration error that a real cell removes by registering the
        table, and that would make every planner miss the surface by more than the cup's
        radius. ``DepthNoise()`` is the paper's full training model.
    execution_noise : ExecutionNoise
        How the executed grasp and the true pose differ from the plan and the given pose.
    num_mesh_grasps : int
        Known-model protocols: grasps sampled once per object on the mesh (the paper: 1000).
    num_stable_poses : int
        Known-model protocols: the object is presented in each of its most probable
        ``num_stable_poses`` stable poses (the paper: 3).
    reachable_angle_deg : float
        Known-model protocols: a mesh grasp is reachable in a stable pose iff its approach is
        within this angle of straight down and its contact point is above the table.
    accuracy_threshold : float
        Classification accuracy predicts success iff quality > this.
    repair : str
        How far the mesh loader may repair objects (``suctionkit.repair.REPAIR_MODES``:
        ``strict``, ``auto``, ``remesh``, ``hull``); matters for folders of your own meshes.
    bins : int
        Bin protocol: heaps to clear (each planner clears its own copy of every heap).
    objects_per_bin : int
        Bin protocol: objects dropped into each bin, drawn without replacement from all the
        run's object sets together (with replacement when they hold fewer).
    max_consecutive_failures : int
        Bin protocol: a planner gives up on a bin after this many failed picks in a row.
    picks_per_object : float
        Bin protocol: pick budget per bin, ``ceil(picks_per_object * objects_per_bin)``.
    cycle_time_s : float
        Bin protocol: robot time per executed pick besides planning, for picks per hour
        (:data:`DEFAULT_CYCLE_TIME_S`).
    bin : BinConfig
        Bin protocol: the bin, its camera and the settling (``suctionkit.heap.BinConfig``).
    """

    protocols: tuple[str, ...] = ("novel",)
    object_sets: tuple[str, ...] = DEFAULT_OBJECT_SETS
    planners: tuple[str, ...] = ()
    model_planners: tuple[str, ...] = ()
    trials: int = DEFAULT_TRIALS
    seed: int = 0
    max_objects: int | None = None
    planner_params: dict = field(default_factory=dict)
    judge: JudgeConfig = field(default_factory=JudgeConfig)
    depth_noise: DepthNoise = field(default_factory=lambda: DepthNoise(**DEFAULT_DEPTH_NOISE))
    execution_noise: ExecutionNoise = field(default_factory=ExecutionNoise)
    num_mesh_grasps: int = 1000
    num_stable_poses: int = 3
    reachable_angle_deg: float = 60.0
    accuracy_threshold: float = 0.5
    repair: str = "auto"
    bins: int = 2
    objects_per_bin: int = 6
    max_consecutive_failures: int = 3
    picks_per_object: float = 2.0
    cycle_time_s: float = DEFAULT_CYCLE_TIME_S
    bin: BinConfig = field(default_factory=BinConfig)

    def __post_init__(self) -> None:
        for name in ("protocols", "object_sets", "planners", "model_planners"):
            value = getattr(self, name)
            if isinstance(value, str) or not all(isinstance(v, str) for v in value):
                raise ConfigError(
                    f"EvaluationConfig.{name} must be a sequence of names, got {value!r}"
                )
            object.__setattr__(self, name, tuple(value))
        for name, cls in (
            ("judge", JudgeConfig),
            ("depth_noise", DepthNoise),
            ("execution_noise", ExecutionNoise),
            ("bin", BinConfig),
        ):
            value = getattr(self, name)
            if isinstance(value, dict):
                object.__setattr__(self, name, cls.from_dict(value))
            elif not isinstance(value, cls):
                raise ConfigError(
                    f"EvaluationConfig.{name} must be a {cls.__name__} (or a dict of its "
                    f"fields), got {type(value).__name__}"
                )
        from suctionkit.repair import REPAIR_MODES

        if self.repair not in REPAIR_MODES:
            raise ConfigError(
                f"EvaluationConfig.repair={self.repair!r}: choose from {list(REPAIR_MODES)}"
            )
        unknown = sorted(set(self.protocols) - set(PROTOCOLS))
        if unknown or not self.protocols:
            raise ConfigError(
                f"EvaluationConfig.protocols={list(self.protocols)!r}: unknown {unknown}; "
                f"choose from {list(PROTOCOLS)}"
            )

        def count(value, low):
            return isinstance(value, int) and not isinstance(value, bool) and value >= low

        self.check_ranges(
            {
                "trials": count(self.trials, 1),
                "num_mesh_grasps": count(self.num_mesh_grasps, 1),
                "num_stable_poses": count(self.num_stable_poses, 1),
                "max_objects": self.max_objects is None or count(self.max_objects, 1),
                "seed": count(self.seed, 0),
                "reachable_angle_deg": 0 < self.reachable_angle_deg <= 90,
                "accuracy_threshold": 0 <= self.accuracy_threshold <= 1,
                "bins": count(self.bins, 1),
                "objects_per_bin": count(self.objects_per_bin, 1),
                "max_consecutive_failures": count(self.max_consecutive_failures, 1),
                "picks_per_object": self.picks_per_object >= 1,
                "cycle_time_s": self.cycle_time_s >= 0,
            },
            "trials, num_mesh_grasps, num_stable_poses and max_objects integers >= 1 (or "
            "max_objects None), seed an integer >= 0, reachable_angle_deg in (0, 90], "
            "accuracy_threshold in [0, 1], bins, objects_per_bin and max_consecutive_failures "
            "integers >= 1, picks_per_object >= 1, cycle_time_s >= 0",
        )
        if self.judge.position_noise_m or self.judge.approach_noise_rad:
            raise ConfigError(
                "EvaluationConfig.judge sets position_noise_m="
                f"{self.judge.position_noise_m!r} / approach_noise_rad="
                f"{self.judge.approach_noise_rad!r}; set a run's execution noise through "
                "execution_noise (position_m, approach_rad) instead"
            )

    @property
    def pick_budget(self) -> int:
        """Bin protocol: most picks per bin, ``ceil(picks_per_object * objects_per_bin)``."""
        return int(np.ceil(self.picks_per_object * self.objects_per_bin - 1e-9))

    @property
    def executing_judge(self) -> JudgeConfig:
        """The judge with this run's execution noise on the executed grasp."""
        return self.judge.replace(
            position_noise_m=self.execution_noise.position_m,
            approach_noise_rad=self.execution_noise.approach_rad,
        )

    @classmethod
    def from_dict(cls, data: dict) -> EvaluationConfig:
        """Inverse of :meth:`to_dict`; an unknown key is an error. A dict without
        ``execution_noise`` (saved before it existed) reads as a run without it."""
        data = dict(data)
        data.setdefault("execution_noise", NO_EXECUTION_NOISE.to_dict())
        return super().from_dict(data)

    def differing_keys(self, other: EvaluationConfig) -> list[str]:
        """Names of the fields whose values differ from ``other``'s (JSON-normalised)."""
        a = json.loads(json.dumps(self.to_dict()))
        b = json.loads(json.dumps(other.to_dict()))
        return sorted(k for k in a if a[k] != b.get(k))

    def save_json(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n")

    @classmethod
    def load_json(cls, path: str | Path) -> EvaluationConfig:
        try:
            data = json.loads(Path(path).read_text())
        except json.JSONDecodeError as exc:
            raise ConfigError(f"evaluation config {str(path)!r} is not valid JSON: {exc}") from exc
        return cls.from_dict(data)
