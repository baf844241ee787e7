"""The planner interface: what a planner sees (:class:`Observation`), what it returns
(:class:`GraspPlan`), and the scikit-learn-like :class:`Planner` base class.

Frames
------
A plan's grasps (the chosen one and every scored candidate) are in the WORLD frame when the
observation's camera pose ``depth.T_world_camera`` is known, else in the CAMERA frame (OpenCV: x
right, y down, z forward). ``Planner.score`` accepts grasps in the camera, world or (for known-model
planners) object frame and converts them itself.

Writing a planner
-----------------
Subclass :class:`Planner`, take every hyperparameter as a keyword argument of ``__init__`` and only
store it there (``self.num_candidates = num_candidates``), describe what each accepts in
``_parameter_constraints``, and implement two hooks, both over whole batches:

- ``_prepare(obs) -> context`` (optional): per-observation work shared by the two hooks below
  (segmentation, a KD-tree), done once per ``plan``/``score`` call;
- ``_sample_candidates(obs, context, rng) -> SuctionGrasps`` in any frame the observation can
  convert (camera, world, object);
- ``_score(obs, context, grasps) -> (qualities (N,), details dict of (N,) arrays)`` for valid
  grasps in ``obs.output_frame``. ``details["tiebreak"]``, when present, breaks ties between
  equal qualities (higher wins).

Then run :func:`planners.testing.check_planner` on it.
"""

from __future__ import annotations

import inspect
import logging
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from suctionkit.errors import ConfigError, PlannerInputError
from suctionkit.geometry import invert_transform
from suctionkit.grasp import SuctionGrasps

if TYPE_CHECKING:  # pragma: no cover
    from suctionkit.image import DepthImage
    from suctionkit.mesh import ObjectModel

log = logging.getLogger(__name__)

FRAMES = ("camera", "world", "object")


def _check_transform(name: str, T) -> np.ndarray | None:
    if T is None:
        return None
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise PlannerInputError(
            f"Observation.{name} must be a finite (4, 4) transform, got shape {T.shape}"
        )
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-5) or not np.allclose(T[3], [0, 0, 0, 1]):
        raise PlannerInputError(f"Observation.{name} is not a rigid transform: {T.tolist()}")
    return T


@dataclass(frozen=True, eq=False)
class Observation:
    """What a planner sees.

    Attributes
    ----------
    depth : DepthImage
        Depth image in metres (0 or NaN = missing) with its intrinsics and, where known, the camera
        pose ``depth.T_world_camera`` (4, 4).
    mask : (H, W) bool or None
        Object pixels. ``None`` falls back to ``depth.mask``, then to
        :func:`suctionkit.image.segment_object`.
    object_model : ObjectModel or None
        The known object, for known-model planners only (``Planner.requires_model``).
    T_world_object : (4, 4) float64 or None
        Pose of ``object_model`` in the world, for known-model planners only.
    heap : bool
        The scene may hold several objects (a bin; :mod:`suctionkit.heap`): planners segment
        the object pixels into objects (:func:`suctionkit.segmentation.segment_objects`) and
        judge each candidate by the object it lies on (e.g. that object's centroid). True
        whenever ``bin_mask`` or ``object_models`` is given.
    bin_mask : (H, W) bool or None
        Pixels over the bin's floor (:func:`suctionkit.heap.compute_bin_mask`); object pixels
        outside it (the walls, the table around the bin) are ignored. Without it (and without
        an object mask) everything above the table counts, the bin's walls included.
    object_models : tuple of ObjectModel or None
        A heap's known objects, for known-model planners only; ``T_world_objects`` their poses.
    T_world_objects : (K, 4, 4) float64 or None

    Examples
    --------
    >>> obs = Observation(depth)                                    # doctest: +SKIP
    >>> obs = Observation(depth, object_model=obj, T_world_object=T)  # doctest: +SKIP
    >>> obs = Observation(depth, bin_mask=compute_bin_mask(depth, bin))  # a heap  # doctest: +SKIP
    """

    depth: DepthImage
    mask: np.ndarray | None = None
    object_model: ObjectModel | None = None
    T_world_object: np.ndarray | None = None
    heap: bool = False
    bin_mask: np.ndarray | None = None
    object_models: tuple | None = None
    T_world_objects: np.ndarray | None = None

    def __post_init__(self) -> None:
        depth_m = getattr(self.depth, "depth_m", None)
        if depth_m is None or getattr(self.depth, "intrinsics", None) is None:
            raise PlannerInputError(
                f"Observation.depth must be a suctionkit.image.DepthImage with intrinsics, "
                f"got {type(self.depth).__name__}"
            )
        if self.mask is not None:
            mask = np.asarray(self.mask)
            if mask.shape != depth_m.shape:
                raise PlannerInputError(
                    f"Observation.mask has shape {mask.shape}; it must match the depth image "
                    f"{depth_m.shape}"
                )
            object.__setattr__(self, "mask", mask.astype(bool, copy=False))
        object.__setattr__(
            self, "T_world_object", _check_transform("T_world_object", self.T_world_object)
        )
        if self.bin_mask is not None:
            bin_mask = np.asarray(self.bin_mask)
            if bin_mask.shape != depth_m.shape:
                raise PlannerInputError(
                    f"Observation.bin_mask has shape {bin_mask.shape}; it must match the depth "
                    f"image {depth_m.shape}"
                )
            object.__setattr__(self, "bin_mask", bin_mask.astype(bool, copy=False))
        if self.object_models is not None:
            models = tuple(self.object_models)
            poses = np.asarray(self.T_world_objects, dtype=np.float64).reshape(-1, 4, 4)
            if len(poses) != len(models):
                raise PlannerInputError(
                    f"Observation has {len(models)} object_models but "
                    f"{len(poses)} T_world_objects (one (4, 4) pose each)"
                )
            for k, T in enumerate(poses):
                _check_transform(f"T_world_objects[{k}]", T)
            object.__setattr__(self, "object_models", models)
            object.__setattr__(self, "T_world_objects", poses)
        if self.bin_mask is not None or self.object_models is not None:
            object.__setattr__(self, "heap", True)

    @property
    def intrinsics(self):
        return self.depth.intrinsics

    @property
    def T_world_camera(self) -> np.ndarray | None:
        return getattr(self.depth, "T_world_camera", None)

    @property
    def object_mask(self) -> np.ndarray | None:
        """(H, W) bool: ``mask``, else ``depth.mask``, else None (planners segment themselves)."""
        if self.mask is not None:
            return self.mask
        m = getattr(self.depth, "mask", None)
        return None if m is None else np.asarray(m, dtype=bool)

    @property
    def output_frame(self) -> str:
        """``"world"`` when the camera pose is known, else ``"camera"``."""
        return "camera" if self.T_world_camera is None else "world"

    def transform(self, to_frame: str, from_frame: str) -> np.ndarray:
        """``T_to_from`` (4, 4) between ``"camera"``, ``"world"`` and ``"object"``.

        Raises
        ------
        PlannerInputError
            When the camera pose or object pose needed for the conversion is missing.
        """
        for f in (to_frame, from_frame):
            if f not in FRAMES:
                raise PlannerInputError(f"unknown frame {f!r}; known frames: {FRAMES}")

        def T_world(frame):
            if frame == "world":
                return np.eye(4)
            if frame == "camera":
                if self.T_world_camera is None:
                    raise PlannerInputError(
                        "the camera pose (depth.T_world_camera) is unknown, so grasps cannot be "
                        "converted between the camera and the world/object frames"
                    )
                return np.asarray(self.T_world_camera, dtype=np.float64)
            if self.T_world_object is None:
                raise PlannerInputError(
                    "Observation.T_world_object is None, so grasps cannot be converted to or "
                    "from the object frame"
                )
            return self.T_world_object

        if to_frame == from_frame:
            return np.eye(4)
        return invert_transform(T_world(to_frame)) @ T_world(from_frame)

    def to_frame(self, grasps: SuctionGrasps, frame: str) -> SuctionGrasps:
        """``grasps`` expressed in ``frame`` (a no-op when already there)."""
        if grasps.frame == frame:
            return grasps
        return grasps.transformed(self.transform(frame, grasps.frame), frame)


@dataclass(frozen=True, eq=False)
class GraspPlan:
    """A planner's answer.

    Attributes
    ----------
    grasp : SuctionGrasps
        The chosen grasp, a batch of 1 with its quality set, or an empty batch (no grasp).
    quality : float or None
        Quality of the chosen grasp in [0, 1]; None when there is no grasp.
    candidates : SuctionGrasps
        Every scored candidate with ``qualities`` set, in the same frame as ``grasp`` (world when
        the camera pose is known, else camera).
    planner : str
        Registered name (or class name) of the planner that made the plan.
    index : int or None
        Row of ``grasp`` in ``candidates``.
    details : dict of str to (N,) arrays
        Per-candidate intermediate values (e.g. ``"planarity_rms_m"``), for inspection.
    """

    grasp: SuctionGrasps
    quality: float | None
    candidates: SuctionGrasps
    planner: str = ""
    index: int | None = None
    details: Mapping[str, np.ndarray] = field(default_factory=dict)

    @property
    def frame(self) -> str:
        return self.candidates.frame

    @property
    def is_empty(self) -> bool:
        return len(self.grasp) == 0

    def top(self, k: int) -> SuctionGrasps:
        """The ``k`` best candidates, best first (ties keep candidate order)."""
        if self.candidates.qualities is None or len(self.candidates) == 0:
            return self.candidates[np.zeros(0, dtype=int)]
        order = np.argsort(-self.candidates.qualities, kind="stable")
        return self.candidates[order[: max(int(k), 0)]]

    def to_dict(self) -> dict:
        """JSON-ready dict: planner, frame, quality, index, grasp and candidates (lists)."""
        return {
            "planner": self.planner,
            "frame": self.frame,
            "quality": self.quality,
            "index": self.index,
            "grasp": self.grasp.to_dict(),
            "candidates": self.candidates.to_dict(),
        }

    @classmethod
    def empty(cls, frame: str, planner: str = "") -> GraspPlan:
        e = SuctionGrasps(np.zeros((0, 3)), np.zeros((0, 3)), frame, np.zeros(0))
        return cls(grasp=e, quality=None, candidates=e, planner=planner)


def compute_ranking(qualities: np.ndarray, tiebreak: np.ndarray | None = None) -> np.ndarray:
    """Indices best first: by quality, then ``tiebreak`` (larger first, NaN last), then index.

    Parameters
    ----------
    qualities : (N,) float64
    tiebreak : (N,) float64 or None

    Returns
    -------
    order : (N,) int64
    """
    q = np.asarray(qualities, dtype=np.float64)
    if tiebreak is None:
        return np.argsort(-q, kind="stable")
    tb = np.nan_to_num(np.asarray(tiebreak, dtype=np.float64), nan=-np.inf)
    # np.lexsort sorts by the last key first and is stable; negate for "largest first".
    return np.lexsort((-tb, -q))


@dataclass(frozen=True)
class Constraint:
    """What a hyperparameter accepts: a predicate and its description for error messages."""

    check: Callable[[Any], bool]
    accepted: str


def _is_real(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and bool(np.isfinite(v))


def positive_int() -> Constraint:
    return Constraint(
        lambda v: isinstance(v, numbers.Integral) and not isinstance(v, bool) and v > 0,
        "a positive integer",
    )


def non_negative_int() -> Constraint:
    return Constraint(
        lambda v: isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 0,
        "a non-negative integer",
    )


def positive_real() -> Constraint:
    return Constraint(lambda v: _is_real(v) and v > 0, "a positive finite number")


def real_in(lo: float, hi: float) -> Constraint:
    return Constraint(lambda v: _is_real(v) and lo <= v <= hi, f"a number in [{lo}, {hi}]")


def one_of(*values) -> Constraint:
    return Constraint(lambda v: v in values, f"one of {values}")


def optional(c: Constraint) -> Constraint:
    return Constraint(lambda v: v is None or c.check(v), f"None or {c.accepted}")


def instance_of(type_path: str, allow_none: bool = True) -> Constraint:
    """An instance of the class at ``"module:Name"`` (imported only when checked)."""

    def check(v):
        if v is None:
            return allow_none
        import importlib

        module, name = type_path.split(":")
        return isinstance(v, getattr(importlib.import_module(module), name))

    return Constraint(check, ("None or " if allow_none else "") + f"a {type_path.split(':')[1]}")


def default_cup(cup):
    """``cup``, or ``SuctionCup()`` when it is None (the planners' ``cup`` hyperparameter)."""
    from suctionkit.cup import SuctionCup

    return SuctionCup() if cup is None else cup


def as_generator(rng) -> np.random.Generator:
    """A ``numpy.random.Generator`` from a Generator, a seed, or None (fresh entropy)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, (numbers.Integral, np.random.SeedSequence)):
        return np.random.default_rng(rng)
    raise ConfigError(
        f"rng={rng!r} is not a numpy.random.Generator, an integer seed, a SeedSequence or None"
    )


class Planner:
    """Base class of suction grasp planners (scikit-learn-like).

    ``__init__`` of a subclass only stores its keyword hyperparameters; they are validated once
    per call of :meth:`plan` / :meth:`score` (and by :func:`planners.create`) against
    ``_parameter_constraints``, with a :class:`~suctionkit.errors.ConfigError` naming the bad
    value and what is accepted.

    Class attributes
    ----------------
    name : str
        Registered name (set by the registry on creation; the class name otherwise).
    requires_model : bool
        True for planners that need ``Observation.object_model`` and ``T_world_object``.
    """

    name: ClassVar[str] = ""
    requires_model: ClassVar[bool] = False
    _parameter_constraints: ClassVar[dict[str, Constraint]] = {}

    # -- hyperparameters ----------------------------------------------------------------------
    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [
            p.name
            for p in sig.parameters.values()
            if p.name != "self" and p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)
        ]

    def get_params(self) -> dict[str, Any]:
        """The hyperparameters, by name, as stored by ``__init__``."""
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params) -> Planner:
        """Change hyperparameters in place (unknown names are an error); returns ``self``."""
        known = self._param_names()
        unknown = sorted(set(params) - set(known))
        if unknown:
            raise ConfigError(
                f"{type(self).__name__} has no hyperparameter(s) {unknown}; known: {known}"
            )
        for k, v in params.items():
            setattr(self, k, v)
        return self

    def _check_params(self) -> None:
        constraints: dict[str, Constraint] = {}
        for klass in reversed(type(self).__mro__):
            constraints.update(getattr(klass, "_parameter_constraints", {}))
        for name, value in self.get_params().items():
            c = constraints.get(name)
            if c is not None and not c.check(value):
                raise ConfigError(
                    f"{self._label()}: {name}={value!r} is invalid; expected {c.accepted}"
                )

    def _label(self) -> str:
        return self.name or type(self).__name__

    def __repr__(self) -> str:
        defaults = {
            p.name: p.default for p in inspect.signature(type(self).__init__).parameters.values()
        }
        shown = []
        for k, v in self.get_params().items():
            d = defaults.get(k, inspect.Parameter.empty)
            try:
                same = d is not inspect.Parameter.empty and bool(d == v)
            except Exception:  # arrays and such: show them
                same = False
            if not same:
                shown.append(f"{k}={v!r}")
        return f"{type(self).__name__}({', '.join(shown)})"

    # -- observation checks ----------------------------------------------------------------------
    def _check_observation(self, obs: Observation) -> Observation:
        if not isinstance(obs, Observation):
            raise PlannerInputError(
                f"{self._label()}: expected a planners.Observation, got {type(obs).__name__}"
            )
        if self.requires_model:
            missing = [n for n in ("object_model", "T_world_object") if getattr(obs, n) is None]
            if obs.T_world_camera is None:
                missing.append("depth.T_world_camera")
            if missing:
                raise PlannerInputError(
                    f"planner {self._label()!r} needs a known object model in a known pose and "
                    f"a known camera pose, but the observation has no {', '.join(missing)}; "
                    "use a point-cloud planner (e.g. 'planarity_centroid') for unknown objects"
                )
        return obs

    # -- public API ----------------------------------------------------------------------------
    def plan(self, obs: Observation, rng: np.random.Generator | int | None = None) -> GraspPlan:
        """Sample candidates, score them and choose the best.

        Parameters
        ----------
        obs : Observation
        rng : numpy.random.Generator, int or None
            Randomness for candidate sampling; a seed or Generator makes the plan reproducible.

        Returns
        -------
        GraspPlan
            The best grasp (batch of 0 or 1), its quality (None without a grasp) and all scored
            candidates, in ``obs.output_frame`` (world when the camera pose is known, else camera).
            An empty scene (no object pixels, all depth missing, nothing reachable) gives an empty
            plan, never an exception.
        """
        self._check_params()
        obs = self._check_observation(obs)
        rng = as_generator(rng)
        frame = obs.output_frame
        context = self._prepare(obs)
        candidates = self._sample_candidates(obs, context, rng)
        if candidates.frame != frame:
            candidates = obs.to_frame(candidates, frame)
        candidates = candidates[candidates.valid]
        if len(candidates) == 0:
            log.debug("%s: no candidates", self._label())
            return GraspPlan.empty(frame, self._label())
        qualities, details = self._checked_score(obs, context, candidates)
        candidates = candidates.with_qualities(qualities)
        best = int(compute_ranking(qualities, details.get("tiebreak"))[0])
        return GraspPlan(
            grasp=candidates[best],
            quality=float(qualities[best]),
            candidates=candidates,
            planner=self._label(),
            index=best,
            details=details,
        )

    def score(self, obs: Observation, grasps: SuctionGrasps) -> np.ndarray:
        """Qualities in [0, 1] of given grasps.

        Parameters
        ----------
        obs : Observation
        grasps : SuctionGrasps
            In the camera, world or object frame (converted with the observation's poses).
            Degenerate rows (see ``SuctionGrasps.valid``) score 0.

        Returns
        -------
        qualities : (N,) float64
            The same values ``plan`` gives these grasps as candidates.
        """
        return self.rank(obs, grasps)[1]

    def rank(self, obs: Observation, grasps: SuctionGrasps) -> tuple[np.ndarray, np.ndarray]:
        """Order given grasps best first, the way ``plan`` chooses among its candidates.

        Parameters
        ----------
        obs : Observation
        grasps : SuctionGrasps
            In the camera, world or object frame; degenerate rows score 0 and rank last.

        Returns
        -------
        order : (N,) int64
            Indices into ``grasps``, best first: by quality, then by the planner's tie-break
            (e.g. the least-stretched seal among equally resisting grasps), then by index.
        qualities : (N,) float64
            The same values ``score`` gives.
        """
        self._check_params()
        obs = self._check_observation(obs)
        grasps = obs.to_frame(grasps, obs.output_frame)
        qualities = np.zeros(len(grasps))
        tiebreak = np.full(len(grasps), -np.inf)
        ok = grasps.valid
        if np.any(ok):
            q, details = self._checked_score(obs, self._prepare(obs), grasps[ok])
            qualities[ok] = q
            if details.get("tiebreak") is not None:
                tiebreak[ok] = details["tiebreak"]
            else:
                tiebreak[ok] = 0.0
        return compute_ranking(qualities, tiebreak), qualities

    def _checked_score(self, obs, context, grasps):
        q, details = self._score(obs, context, grasps)
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (len(grasps),):
            raise RuntimeError(
                f"{self._label()}._score returned shape {q.shape} for {len(grasps)} grasps"
            )
        bad = ~np.isfinite(q)
        if np.any(bad):
            log.warning("%s: %d non-finite qualities set to 0", self._label(), int(bad.sum()))
            q = np.where(bad, 0.0, q)
        return np.clip(q, 0.0, 1.0), dict(details)

    # -- hooks ---------------------------------------------------------------------------------
    def _prepare(self, obs: Observation):
        """Per-observation work shared by sampling and scoring; returns a context (or None)."""
        return None

    def _sample_candidates(self, obs: Observation, context, rng: np.random.Generator):
        """Candidate grasps (SuctionGrasps in the camera, world or object frame)."""
        raise NotImplementedError

    def _score(self, obs: Observation, context, grasps: SuctionGrasps):
        """``(qualities (N,), details)`` for valid grasps in ``obs.output_frame``."""
        raise NotImplementedError
