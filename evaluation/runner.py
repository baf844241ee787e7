"""Seeded, resumable trial runner: object sets x planners x trials (paper Sec. VII, Appendix I).

A run lives in one folder::

    <out>/config.json     the EvaluationConfig; a resume into a folder with another one is refused
    <out>/trials.jsonl    one JSON record per finished trial, flushed and fsync'ed per line

Every trial's randomness comes from :func:`derive_rng` over ``(seed, object name, trial index,
stream)``, never from the order trials run in, so a run is reproducible with any number of
workers, and every planner sees the SAME resting pose, camera pose and noisy depth image (and the
judge draws the same physical randomness) for a given object and trial: the scene is settled and
rendered once per (object, trial) and shared by the planners.

A resumed run reads the existing records (dropping a truncated last line, which an interrupted
write can leave), and runs only the missing ``(protocol, object set, object, planner, trial)`` keys.

Protocols (see :data:`evaluation.config.PROTOCOLS`):

``novel``
    settle the object in a random resting pose, render a noisy depth image from a random camera,
    ``planner.plan`` one grasp, execute it in the judge (paper Table III, Fig. 7).
``known-best``, ``known-random``
    see :mod:`evaluation.protocols` (paper Tables II and IV, Figs. 6 and 8).

Record fields: ``protocol, object_set, object, class, planner, trial, seed, T_world_object,
T_world_camera, T_world_object_given`` (the pose a known-model planner was given: the true pose
plus a hand-alignment error; None for image-only planners), ``grasp`` (the planned grasp,
``{"point", "approach"}`` in the world frame, or None; the judge executes it with execution
noise and records what it executed in ``outcome["seal_details"]``), ``quality`` (None without a
quality), ``success, reason, phase, planning_time_s, model_known`` (the planner was given the
object's mesh and pose), ``outcome`` (the judge's full dict), ``error``.
``reason`` is the judge's reason, or ``"no_grasp"`` (the planner returned nothing; not executed),
``"planner_error"`` (the planner raised), ``"setup_error"`` (loading, settling or rendering the
scene raised) or ``"judge_error"`` (the judge raised). Every one of them is a failure that counts
in every metric (see :data:`ERROR_REASONS`); ``error`` holds the exception's text.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from evaluation.config import EvaluationConfig, ExecutionNoise
from evaluation.sim.judge import JudgeConfig
from suctionkit.errors import ConfigError, SuctionKitError
from suctionkit.grasp import SuctionGrasps
from suctionkit.noise import DepthNoise

log = logging.getLogger(__name__)

CONFIG_FILE = "config.json"
TRIALS_FILE = "trials.jsonl"

# Random streams of one (object, trial): independent, so that a change in how much randomness one
# step consumes never shifts another step.
STREAM_SETTLE, STREAM_CAMERA, STREAM_NOISE, STREAM_PLAN, STREAM_JUDGE = 0, 1, 2, 3, 4
STREAM_MESH_GRASPS, STREAM_POSE, STREAM_PICK, STREAM_ALIGN = 5, 6, 7, 8

KEY_FIELDS = ("protocol", "object_set", "object", "planner", "trial")

ERROR_REASONS = ("planner_error", "setup_error", "judge_error")
"""Reasons of trials in which something raised. They are failures like any other (a robot whose
planner crashes or whose scene cannot be handled did not pick the object), counted in every
metric and listed with their exception in the report."""


class RunError(SuctionKitError, RuntimeError):
    """A run that cannot start or continue (folder holds another run, a worker died)."""


class ResumeError(ConfigError):
    """Resuming into a folder whose saved config differs from the requested one."""


# ----------------------------------------------------------------------------- randomness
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


# ----------------------------------------------------------------------------- JSONL records
def record_key(record: dict) -> tuple:
    """``(protocol, object_set, object, planner, trial)`` of a record."""
    return tuple(record[k] for k in KEY_FIELDS)


def load_trial_records(path: str | Path, repair: bool = False) -> list[dict]:
    """Read ``trials.jsonl``, skipping a truncated last line.

    Parameters
    ----------
    path : str or Path
        A missing file reads as no records.
    repair : bool
        Cut a truncated last line off the file, so that appending continues on a clean line.

    Raises
    ------
    RunError
        A line other than the last one is not valid JSON (the file was edited or corrupted).
    """
    path = Path(path)
    if not path.exists():
        return []
    data = path.read_bytes()
    lines = data.split(b"\n")
    # A complete file ends with "\n", so the last element is b"". Anything else is a partial write.
    tail = lines.pop()
    records: list[dict] = []
    good_bytes = 0
    for i, line in enumerate(lines):
        try:
            rec = json.loads(line)
            if not isinstance(rec, dict):
                raise ValueError("not an object")
            record_key(rec)
        except (ValueError, KeyError) as exc:
            if i == len(lines) - 1 and not tail:
                tail = line  # a complete but unreadable last line: treat as truncated
                break
            raise RunError(
                f"{str(path)!r} line {i + 1} is not a trial record ({exc}); only a truncated "
                "last line can be repaired"
            ) from exc
        records.append(rec)
        good_bytes += len(line) + 1
    if tail:
        log.warning(
            "%s: dropping a truncated last line (%d bytes); that trial runs again",
            path,
            len(tail),
        )
        if repair:
            with open(path, "r+b") as f:
                f.truncate(good_bytes)
                f.flush()
                os.fsync(f.fileno())
    return records


class TrialWriter:
    """Appends records to ``trials.jsonl``, one line each, flushed and fsync'ed per line."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - closed in close()

    def write(self, record: dict) -> None:
        line = json.dumps(record, allow_nan=False, separators=(",", ":"))
        self._file.write(line + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> TrialWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def format_error(exc: BaseException) -> str:
    """``"TypeName: message"`` of an exception, for records and logs."""
    return f"{type(exc).__name__}: {exc}"


NO_GRASP_OUTCOME = {"success": False, "reason": "no_grasp", "phase": None}


def _float_or_none(value) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if np.isfinite(value) else None


def _jsonable(value):
    """Outcome dicts from the judge may hold numpy values: make them plain JSON."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _float_or_none(value)
    return value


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


def make_record(
    scene: TrialScene,
    planner: str,
    trial: int,
    outcome: dict,
    grasp_world: SuctionGrasps | None = None,
    quality=None,
    planning_time_s: float | None = None,
    error: str | None = None,
    model_known: bool = False,
) -> dict:
    """One JSON-ready trial record (see the module docstring for the fields)."""
    unit = scene.unit
    grasp = None
    if grasp_world is not None and len(grasp_world):
        grasp = {
            "point": grasp_world.points[0].tolist(),
            "approach": grasp_world.approaches[0].tolist(),
        }
    return {
        "protocol": unit.protocol,
        "object_set": unit.object_set,
        "object": unit.object_name,
        "class": unit.object_class,
        "planner": planner,
        "trial": int(trial),
        "seed": int(scene.seed),
        "T_world_object": _matrix_or_none(scene.T_world_object),
        "T_world_camera": _matrix_or_none(scene.T_world_camera),
        "T_world_object_given": _matrix_or_none(scene.T_world_object_given)
        if model_known or unit.protocol != "novel"  # the known-model protocols give the pose
        else None,
        "grasp": grasp,
        "quality": _float_or_none(quality),
        "success": bool(outcome.get("success", False)),
        "reason": str(outcome.get("reason", "")),
        "phase": outcome.get("phase"),
        "planning_time_s": _float_or_none(planning_time_s),
        "model_known": bool(model_known),
        "outcome": _jsonable(outcome),
        "error": error,
    }


def _matrix_or_none(T) -> list | None:
    return None if T is None else np.asarray(T, dtype=np.float64).tolist()


def emit_setup_failure(scene: TrialScene, exc: Exception, emit) -> None:
    """Record every missing trial of a unit whose scene could not be set up."""
    unit = scene.unit
    log.warning(
        "%s %s unit %d: setup failed: %s",
        unit.protocol,
        unit.object_name,
        unit.index,
        format_error(exc),
    )
    outcome = {"success": False, "reason": "setup_error", "phase": "setup"}
    for planner_name, trial in unit.todo:
        emit(make_record(scene, planner_name, trial, outcome, error=format_error(exc)))


# ----------------------------------------------------------------------------- services
@lru_cache(maxsize=8)
def _object_set(name: str, repair: str = "auto"):
    from suctionkit.objects import load_object_set

    return load_object_set(name, repair=repair)


@lru_cache(maxsize=256)
def _load_object(set_name: str, object_name: str, repair: str = "auto"):
    return _object_set(set_name, repair).load(object_name)


_PLANNERS: dict[str, object] = {}


@dataclass(frozen=True)
class SimulationBackend:
    """What a trial needs from the rest of suctionkit: object sets, the pybullet judge, the
    renderer and noise model, the planner registry and the mesh grasp sampler.

    The runner only talks to this object, so tests can pass a fast fake with the same methods.
    It is picklable (workers rebuild their caches on first use).

    Attributes
    ----------
    judge : JudgeConfig
        The judge, with the run's execution noise (``EvaluationConfig.executing_judge``).
    depth_noise : DepthNoise
        The sensor's noise (``EvaluationConfig.depth_noise``).
    intrinsics : str
        Camera preset (a ``CameraIntrinsics`` class method); the paper's camera is a Primesense.
    repair : str
        Repair mode objects are loaded with (``EvaluationConfig.repair``).
    """

    judge: JudgeConfig = field(default_factory=JudgeConfig)
    depth_noise: DepthNoise = field(default_factory=lambda: EvaluationConfig().depth_noise)
    intrinsics: str = "primesense"
    repair: str = "auto"

    @classmethod
    def from_config(cls, config: EvaluationConfig) -> SimulationBackend:
        """The backend of a run: its judge (with execution noise), its sensor, its repair."""
        return cls(
            judge=config.executing_judge, depth_noise=config.depth_noise, repair=config.repair
        )

    # -- objects
    def list_objects(self, object_set: str) -> list[tuple[str, str]]:
        """``[(object name, object class)]`` of a set, in the set's order."""
        return [
            (spec.name, spec.object_class) for spec in _object_set(object_set, self.repair).specs
        ]

    def load_object(self, object_set: str, object_name: str):
        return _load_object(object_set, object_name, self.repair)

    # -- scene
    def settle(self, obj, rng: np.random.Generator) -> np.ndarray:
        """A random resting pose from the judge's physics (drop and settle)."""
        from evaluation.sim import settle_object

        T = settle_object(obj, rng, config=self.judge.world)
        return np.asarray(T, dtype=np.float64)

    def render(self, obj, T_world_object, camera_rng, noise_rng):
        """A noisy depth image of the object on the table and the camera pose.

        The noisy image keeps the renderer's object mask (the paper segments the isolated
        object by workspace bounds) but not its true-mesh normals, which a sensor lacks.
        """
        from suctionkit.camera import CameraIntrinsics, sample_camera_poses
        from suctionkit.noise import apply_depth_noise
        from suctionkit.render import render_depth
        from suctionkit.scene import create_scene

        intrinsics = getattr(CameraIntrinsics, self.intrinsics)()
        T_world_camera = sample_camera_poses(1, camera_rng)[0]
        scene = create_scene(obj, T_world_object)
        clean = render_depth(scene, intrinsics, T_world_camera, compute_normals=False)
        return apply_depth_noise(clean, noise_rng, self.depth_noise), T_world_camera

    def observation(self, depth, obj, T_world_object, planner):
        """The planner's view: the image, plus the model and its pose for known-model planners."""
        from planners.base import Observation

        if getattr(planner, "requires_model", False):
            return Observation(depth, object_model=obj, T_world_object=T_world_object)
        return Observation(depth)

    # -- planners
    def create_planner(self, name: str, params: dict):
        key = json.dumps([name, params], sort_keys=True, default=str)
        if key not in _PLANNERS:
            import planners

            _PLANNERS[key] = planners.create(name, **params)
        return _PLANNERS[key]

    # -- judge
    def execute(self, obj, T_world_object, grasp_world: SuctionGrasps, rng) -> dict:
        from evaluation.sim import run_trial

        outcome = run_trial(obj, T_world_object, grasp_world, config=self.judge, rng=rng)
        return outcome.to_dict()

    # -- known-model protocols
    def sample_mesh_grasps(self, obj, n: int, rng: np.random.Generator) -> SuctionGrasps:
        from suctionkit.contact import sample_surface_grasps

        return sample_surface_grasps(obj, n, rng)


# ----------------------------------------------------------------------------- units of work
def plan_units(
    config: EvaluationConfig, objects: dict[str, list[tuple[str, str]]], done: set
) -> list[TrialUnit]:
    """Every unit with at least one missing key, in a deterministic order.

    Parameters
    ----------
    objects : dict
        ``{object set: [(object name, class)]}`` (already cut to ``max_objects``).
    done : set of tuple
        Keys (:func:`record_key`) already recorded.
    """
    units = []
    for protocol in config.protocols:
        if protocol == "novel":
            planner_names, groups, per_group = config.planners, config.trials, 1
        else:
            planner_names = config.model_planners
            groups, per_group = config.num_stable_poses, config.trials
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


def run_novel_unit(backend, config: EvaluationConfig, unit: TrialUnit, emit) -> None:
    """Run the novel-object trials of one (object, trial): one scene, every missing planner."""
    seed, name, trial = config.seed, unit.object_name, unit.index
    scene = TrialScene(unit, seed)
    try:
        obj = backend.load_object(unit.object_set, name)
        T_world_object = backend.settle(obj, derive_rng(seed, name, trial, STREAM_SETTLE))
        scene = TrialScene(unit, seed, obj, T_world_object)
        depth, T_world_camera = backend.render(
            obj,
            T_world_object,
            derive_rng(seed, name, trial, STREAM_CAMERA),
            derive_rng(seed, name, trial, STREAM_NOISE),
        )
        T_given = sample_alignment_error(
            obj, T_world_object, config.execution_noise, derive_rng(seed, name, trial, STREAM_ALIGN)
        )
        scene = TrialScene(unit, seed, obj, T_world_object, T_world_camera, T_given)
    except Exception as exc:
        emit_setup_failure(scene, exc, emit)
        return
    for planner_name, t in unit.todo:
        grasp, quality, elapsed, error, model_known = None, None, None, None, False
        try:
            planner = backend.create_planner(
                planner_name, config.planner_params.get(planner_name, {})
            )
            model_known = bool(getattr(planner, "requires_model", False))
            obs = backend.observation(depth, obj, T_given if model_known else T_world_object,
                                      planner)  # fmt: skip
            plan_rng = derive_rng(seed, name, t, STREAM_PLAN, compute_stable_hash(planner_name))
            start = time.perf_counter()
            plan = planner.plan(obs, plan_rng)
            elapsed = time.perf_counter() - start
            grasp = plan.grasp
            if grasp.frame != "world":
                grasp = obs.to_frame(grasp, "world")
            quality = plan.quality
        except Exception as exc:
            error = format_error(exc)
            log.warning("planner %s failed on %s trial %d: %s", planner_name, name, t, error)
        record = judge_grasp(
            backend, scene, planner_name, t, grasp, quality, elapsed, error, None, model_known
        )
        emit(record)


def judge_grasp(
    backend,
    scene: TrialScene,
    planner_name: str,
    trial: int,
    grasp: SuctionGrasps | None,
    quality: float | None,
    planning_time_s: float | None,
    planner_error: str | None = None,
    outcome_cache: dict | None = None,
    model_known: bool = False,
) -> dict:
    """Execute a planned grasp (world frame) in the judge and build its record.

    A planner error or an empty grasp is recorded without calling the judge. ``outcome_cache``
    (optional) shares the outcome of identical (trial, grasp) executions between planners; the
    judge's randomness depends only on (seed, object, trial), so sharing changes no result.
    """
    if planner_error is not None:
        outcome = {"success": False, "reason": "planner_error", "phase": "plan"}
        return make_record(
            scene, planner_name, trial, outcome, None, None, planning_time_s, planner_error,
            model_known,
        )  # fmt: skip
    if grasp is None or len(grasp) == 0:
        return make_record(
            scene, planner_name, trial, NO_GRASP_OUTCOME, None, None, planning_time_s, None,
            model_known,
        )  # fmt: skip
    grasp = grasp[:1]
    cache_key = (trial, grasp.points.tobytes(), grasp.approaches.tobytes())
    error = None
    if outcome_cache is not None and cache_key in outcome_cache:
        outcome = outcome_cache[cache_key]
    else:
        rng = derive_rng(scene.seed, scene.unit.object_name, trial, STREAM_JUDGE)
        try:
            outcome = backend.execute(scene.obj, scene.T_world_object, grasp, rng)
        except Exception as exc:
            error = format_error(exc)
            log.warning("judge failed on %s trial %d: %s", scene.unit.object_name, trial, error)
            outcome = {"success": False, "reason": "judge_error", "phase": "judge"}
        if outcome_cache is not None and error is None:
            outcome_cache[cache_key] = outcome
    return make_record(
        scene, planner_name, trial, outcome, grasp, quality, planning_time_s, error, model_known
    )


def run_unit(backend, config: EvaluationConfig, unit: TrialUnit, emit: Callable) -> None:
    """Run one unit, calling ``emit(record)`` as each trial finishes."""
    if unit.protocol == "novel":
        run_novel_unit(backend, config, unit, emit)
    else:
        from evaluation.protocols import run_known_unit

        run_known_unit(backend, config, unit, emit)


_RECORD_QUEUE = None
"""In a pool worker: the queue that carries each finished record to the writing process."""


def _init_worker(queue) -> None:
    """Process-pool initializer (top level, so spawn can import it)."""
    global _RECORD_QUEUE
    _RECORD_QUEUE = queue


def _run_unit_streaming(backend, config_dict: dict, unit: TrialUnit) -> int:
    """Process-pool entry point: run one unit, sending each record as it finishes; returns how
    many records were sent."""
    sent = 0

    def send(record: dict) -> None:
        nonlocal sent
        _RECORD_QUEUE.put(record)
        sent += 1

    run_unit(backend, EvaluationConfig.from_dict(config_dict), unit, send)
    return sent


# ----------------------------------------------------------------------------- the run
def prepare_run_dir(out_dir: str | Path, config: EvaluationConfig, resume: bool) -> list[dict]:
    """Create or reopen a run folder; return the records already there.

    Raises
    ------
    ResumeError
        ``resume`` and the saved config differs (the message names the differing keys).
    RunError
        Not ``resume`` and the folder already holds trials.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    config_path, trials_path = out / CONFIG_FILE, out / TRIALS_FILE
    if config_path.exists():
        saved = EvaluationConfig.load_json(config_path)
        if not resume and trials_path.exists() and trials_path.stat().st_size > 0:
            raise RunError(
                f"{str(out)!r} already holds a run ({trials_path.name}); pass resume=True "
                "(--resume) to continue it, or choose another output folder"
            )
        if resume:
            diff = saved.differing_keys(config)
            if diff:
                a, b = saved.to_dict(), config.to_dict()
                detail = "; ".join(f"{k}: saved {a[k]!r}, requested {b[k]!r}" for k in diff)
                raise ResumeError(
                    f"cannot resume into {str(out)!r}: its config differs in {diff} ({detail}). "
                    "Resume with the same options, or choose another output folder"
                )
    elif resume and trials_path.exists():
        raise ResumeError(f"cannot resume into {str(out)!r}: it has trials but no {CONFIG_FILE}")
    if not config_path.exists() or not resume:
        tmp = config_path.with_suffix(".json.tmp")
        config.save_json(tmp)
        os.replace(tmp, config_path)
    records = load_trial_records(trials_path, repair=True) if resume else []
    seen: set = set()
    unique = []
    for rec in records:
        key = record_key(rec)
        if key in seen:
            log.warning("duplicate trial record %s ignored", key)
            continue
        seen.add(key)
        unique.append(rec)
    return unique


def list_objects(backend, config: EvaluationConfig) -> dict[str, list[tuple[str, str]]]:
    """``{set: [(object, class)]}``, cut to ``config.max_objects`` per set."""
    out = {}
    for set_name in config.object_sets:
        members = list(backend.list_objects(set_name))
        out[set_name] = members[: config.max_objects] if config.max_objects else members
    return out


def run_evaluation(
    config: EvaluationConfig,
    out_dir: str | Path,
    backend=None,
    workers: int = 1,
    resume: bool = False,
    progress: bool = False,
) -> list[dict]:
    """Run (or resume) every trial of ``config``, appending records to ``<out>/trials.jsonl``.

    Parameters
    ----------
    config : EvaluationConfig
        With ``planners`` / ``model_planners`` resolved to explicit names.
    out_dir : str or Path
    backend : SimulationBackend or compatible, optional
        Defaults to ``SimulationBackend.from_config(config)``.
    workers : int
        1 runs in this process; more uses a spawn ``ProcessPoolExecutor`` of that many processes.
    resume : bool
        Continue a run in ``out_dir`` (its config must match), running only missing trials.
    progress : bool
        Show a tqdm progress bar on stderr.

    Returns
    -------
    list of dict
        Every record of the run (the earlier ones first), one per key.
    """
    if not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers={workers!r} must be an integer >= 1")
    if backend is None:
        backend = SimulationBackend.from_config(config)
    # Fail fast on unknown planners or hyperparameters, before anything is written.
    for name in dict.fromkeys(config.planners + config.model_planners):
        backend.create_planner(name, config.planner_params.get(name, {}))
    unused = sorted(set(config.planner_params) - set(config.planners + config.model_planners))
    if unused:
        raise ConfigError(
            f"planner_params names planner(s) {unused} that this run does not use; "
            f"its planners are {sorted(set(config.planners + config.model_planners))}"
        )
    records = prepare_run_dir(out_dir, config, resume)
    done = {record_key(r) for r in records}
    units = plan_units(config, list_objects(backend, config), done)
    total = sum(len(u.todo) for u in units)
    log.info("%d trials to run in %d units (%d already recorded)", total, len(units), len(records))
    from tqdm import tqdm

    bar = tqdm(total=total, file=sys.stderr, disable=not progress, unit="trial", desc="trials")
    with TrialWriter(Path(out_dir) / TRIALS_FILE) as writer:

        def emit(record: dict) -> None:
            key = record_key(record)
            if key in done:  # cannot happen for a correct unit; never write a key twice
                log.warning("trial %s produced twice; keeping the first", key)
                return
            writer.write(record)
            done.add(key)
            records.append(record)
            bar.set_postfix_str(f"{record['planner']} {record['object']}", refresh=False)
            bar.update(1)

        try:
            if workers == 1 or len(units) <= 1:
                for unit in units:
                    run_unit(backend, config, unit, emit)
            else:
                _run_pool(backend, config, units, workers, emit)
        finally:
            bar.close()
    return records


def _run_pool(backend, config, units: list[TrialUnit], workers: int, emit) -> None:
    """Run units on a spawn process pool; workers stream records back through a queue, so each
    is written as soon as its trial finishes, whichever worker ran it."""
    import multiprocessing
    import queue as queue_module
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    config_dict = config.to_dict()
    context = multiprocessing.get_context("spawn")
    records = context.Queue()
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_init_worker, initargs=(records,)
    )
    received = expected = 0  # records drained; records sent by the units that returned

    def drain(timeout_s: float) -> None:
        nonlocal received
        try:
            record = records.get(timeout=timeout_s)
        except queue_module.Empty:
            return
        received += 1
        emit(record)

    try:
        futures = [pool.submit(_run_unit_streaming, backend, config_dict, u) for u in units]
        pending = set(futures)
        # A unit's records can still be in the queue's pipe after its future is done.
        while pending or received < expected:
            drain(0.05)
            for future in [f for f in pending if f.done()]:
                pending.discard(future)
                expected += future.result()
    except BrokenProcessPool as exc:
        for _ in range(100):  # keep what the other workers already sent
            drain(0.01)
        raise RunError(
            "a worker process died; the finished trials are saved, resume the run to finish it"
        ) from exc
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
