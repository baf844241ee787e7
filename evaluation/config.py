"""Typed configuration of an evaluation run, saved as ``<out>/config.json``."""

from __future__ import annotations

import dataclasses
import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

from suctionkit.errors import ConfigError

log = logging.getLogger(__name__)

PROTOCOLS = ("novel", "known-best", "known-random")
"""``novel``: plan from a noisy depth image of an object in a random resting pose (paper Table III,
Fig. 7). ``known-best``: execute the best of grasps precomputed on the mesh, ranked by each
known-model metric in a known stable pose (Table II, Fig. 6). ``known-random``: execute grasps
drawn uniformly from the reachable precomputed grasps and score each metric's predictions (Table
IV, Fig. 8)."""

DEFAULT_OBJECT_SETS = ("basic", "typical", "adversarial")
CARMINE_DEPTH_NOISE = {"gamma_enabled": False, "gp_sigma_m": 0.002}
"""A Primesense Carmine 1.09 at 0.5-0.7 m: the paper's correlated Gaussian noise structure with a
per-pixel standard deviation of 2 mm (structured-light sensors of this class measure about 1-3 mm
of depth noise at this range), and no multiplicative Gamma term (see ``depth_noise`` below)."""
DEFAULT_DEPTH_NOISE = CARMINE_DEPTH_NOISE
"""The evaluation sensor (``--depth-noise carmine``)."""
DEPTH_NOISE_PRESETS = {
    "carmine": CARMINE_DEPTH_NOISE,
    "gp": {"gamma_enabled": False},
    "paper": {},
    "none": {"gamma_enabled": False, "gp_enabled": False},
}
"""Named sensor models: ``carmine`` (default; 2 mm correlated noise), ``gp`` (the paper's 5 mm
correlated noise without its Gamma term), ``paper`` (the full training model of Appendix V:
Gamma(1000, 0.001) times the depth plus 5 mm correlated noise), ``none``."""
DEFAULT_TRIALS = 3
"""Default trials per object (novel) or per object and stable pose (known-model protocols)."""


@dataclass(frozen=True)
class EvaluationConfig:
    """Everything that determines the trials of a run (and so must match when it is resumed).

    Attributes
    ----------
    protocols : tuple of str
        Any of :data:`PROTOCOLS`.
    object_sets : tuple of str
        Names understood by ``evaluation.objectsets.load_object_set``.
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
    judge : dict
        Overrides of the simulated judge's top-level ``JudgeConfig`` fields.
    depth_noise : dict
        Overrides of ``suctionkit.noise.DepthNoise`` for the evaluation's sensor. The default
        (``carmine``) models the paper's physical sensor rather than its training augmentation:
        correlated Gaussian noise of 2 mm (the paper's 5 mm was chosen by grid search as a
        training-data model; under it a flat face measures 3-5 mm RMS from its approach plane
        and the image planners' normals are off by 15-30 degrees, more than the cup tolerates),
        and no multiplicative Gamma term: one draw of it scales the whole image by about +-3 %
        (1 sigma), i.e. shifts an object 0.6 m away by about 2 cm, a depth-calibration error
        that a real cell removes by registering the table, and that would make every planner
        miss the surface by more than the cup's radius. ``{}`` is the paper's full training
        model.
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
    """

    protocols: tuple[str, ...] = ("novel",)
    object_sets: tuple[str, ...] = DEFAULT_OBJECT_SETS
    planners: tuple[str, ...] = ()
    model_planners: tuple[str, ...] = ()
    trials: int = DEFAULT_TRIALS
    seed: int = 0
    max_objects: int | None = None
    planner_params: dict = field(default_factory=dict)
    judge: dict = field(default_factory=dict)
    depth_noise: dict = field(default_factory=lambda: dict(DEFAULT_DEPTH_NOISE))
    num_mesh_grasps: int = 1000
    num_stable_poses: int = 3
    reachable_angle_deg: float = 60.0
    accuracy_threshold: float = 0.5

    def __post_init__(self) -> None:
        for name in ("protocols", "object_sets", "planners", "model_planners"):
            value = getattr(self, name)
            if isinstance(value, str) or not all(isinstance(v, str) for v in value):
                raise ConfigError(
                    f"EvaluationConfig.{name} must be a sequence of names, got {value!r}"
                )
            object.__setattr__(self, name, tuple(value))
        unknown = sorted(set(self.protocols) - set(PROTOCOLS))
        if unknown or not self.protocols:
            raise ConfigError(
                f"EvaluationConfig.protocols={list(self.protocols)!r}: unknown {unknown}; "
                f"choose from {list(PROTOCOLS)}"
            )
        for name, low in (("trials", 1), ("num_mesh_grasps", 1), ("num_stable_poses", 1)):
            value = getattr(self, name)
            if not isinstance(value, int) or value < low:
                raise ConfigError(f"EvaluationConfig.{name}={value!r} must be an integer >= {low}")
        if self.max_objects is not None and (
            not isinstance(self.max_objects, int) or self.max_objects < 1
        ):
            raise ConfigError(
                f"EvaluationConfig.max_objects={self.max_objects!r} must be None or an integer >= 1"
            )
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"EvaluationConfig.seed={self.seed!r} must be an integer >= 0")
        if not 0 < self.reachable_angle_deg <= 90:
            raise ConfigError(
                f"EvaluationConfig.reachable_angle_deg={self.reachable_angle_deg!r} "
                "must be in (0, 90]"
            )
        if not 0 <= self.accuracy_threshold <= 1:
            raise ConfigError(
                f"EvaluationConfig.accuracy_threshold={self.accuracy_threshold!r} must be in [0, 1]"
            )

    def to_dict(self) -> dict:
        """JSON-ready dict (tuples become lists)."""
        d = dataclasses.asdict(self)
        for name in ("protocols", "object_sets", "planners", "model_planners"):
            d[name] = list(d[name])
        return d

    @classmethod
    def from_dict(cls, data: dict) -> EvaluationConfig:
        """Inverse of :meth:`to_dict`; an unknown key is an error."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(
                f"evaluation config has unknown keys {unknown}; known keys are {sorted(known)}"
            )
        return cls(**data)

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
