"""Trial records: one JSON line per finished trial, written once, read back after interruptions.

A run lives in one folder::

    <out>/config.json     the EvaluationConfig; a resume into a folder with another one is refused
    <out>/trials.jsonl    one JSON record per finished trial, flushed and fsync'ed per line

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
Bin-protocol records (one per pick) add the heap's fields listed in :mod:`evaluation.protocols.bin`.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import numpy as np

from evaluation.scenes import STREAM_JUDGE, TrialScene, derive_rng
from suctionkit.errors import ConfigError, SuctionKitError
from suctionkit.grasp import SuctionGrasps

log = logging.getLogger(__name__)

CONFIG_FILE = "config.json"
TRIALS_FILE = "trials.jsonl"

KEY_FIELDS = ("protocol", "object_set", "object", "planner", "trial")

ERROR_REASONS = ("planner_error", "setup_error", "judge_error")
"""Reasons of trials in which something raised. They are failures like any other (a robot whose
planner crashes or whose scene cannot be handled did not pick the object), counted in every
metric and listed with their exception in the report."""


class RunError(SuctionKitError, RuntimeError):
    """A run that cannot start or continue (folder holds another run, a worker died)."""


class ResumeError(ConfigError):
    """Resuming into a folder whose saved config differs from the requested one."""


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
