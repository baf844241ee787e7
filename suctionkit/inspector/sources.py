"""What the inspector can open: a mesh file, a bundled fixture object, or an evaluation run.

Evaluation runs are read with the evaluation package's own reader
(``evaluation.runner.load_trial_records``); fixture objects come from
``suctionkit.objects``. Both are imported only when used.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from suctionkit.errors import ConfigError
from suctionkit.grasp import SuctionGrasps
from suctionkit.mesh import MESH_SUFFIXES, load_object

log = logging.getLogger(__name__)

TRIALS_FILE = "trials.jsonl"
CONFIG_FILE = "config.json"


@dataclass(frozen=True, eq=False)
class TrialRecord:
    """One evaluation trial, as recorded in ``<run>/trials.jsonl`` (world frame).

    Attributes
    ----------
    index : int
        Position in ``trials.jsonl`` (0-based).
    protocol, object_set, object_name, object_class, planner : str
    trial, seed : int
    T_world_object : (4, 4) float64 or None
    T_world_camera : (4, 4) float64 or None
        None for the known-model protocols, which have no camera.
    grasp : SuctionGrasps
        The executed grasp (a batch of one, world frame, with its quality), or empty.
    quality : float
        The planner's predicted quality (NaN when it gave none).
    success : bool
    reason : str
        The judge's reason (``evaluation.sim.TrialReason``), or one of the runner's:
        ``"planner_error"``, ``"setup_error"``, ``"judge_error"``.
    error : str
    """

    index: int
    protocol: str
    object_set: str
    object_name: str
    object_class: str
    planner: str
    trial: int
    seed: int
    T_world_object: np.ndarray | None
    T_world_camera: np.ndarray | None
    grasp: SuctionGrasps
    quality: float
    success: bool
    reason: str
    error: str = ""

    @classmethod
    def from_dict(cls, record: dict, index: int = 0) -> TrialRecord:
        """Parse one record written by ``evaluation.runner.make_record``."""

        def transform(key):
            value = record.get(key)
            return None if value is None else np.asarray(value, dtype=np.float64).reshape(4, 4)

        quality = record.get("quality")
        quality = float("nan") if quality is None else float(quality)
        g = record.get("grasp")
        if g:
            grasp = SuctionGrasps.from_arrays(
                [g["point"]], [g["approach"]], frame="world", qualities=[quality]
            )
        else:
            grasp = SuctionGrasps.empty("world").with_qualities(np.zeros(0))
        return cls(
            index=int(index),
            protocol=str(record.get("protocol", "novel")),
            object_set=str(record.get("object_set", "")),
            object_name=str(record["object"]),
            object_class=str(record.get("class", "")),
            planner=str(record.get("planner", "")),
            trial=int(record.get("trial", index)),
            seed=int(record.get("seed", 0)),
            T_world_object=transform("T_world_object"),
            T_world_camera=transform("T_world_camera"),
            grasp=grasp,
            quality=quality,
            success=bool(record.get("success", False)),
            reason=str(record.get("reason", "")),
            error=str(record.get("error") or ""),
        )

    @property
    def label(self) -> str:
        """One line naming the trial, for the trial dropdown."""
        verdict = "ok" if self.success else "FAIL"
        return f"{self.index}: {self.object_name} #{self.trial} {self.planner} {verdict}"

    def summary_markdown(self) -> str:
        q = "n/a" if not np.isfinite(self.quality) else f"{self.quality:.3f}"
        outcome = "**success**" if self.success else "**failure**"
        lines = [
            f"`{self.object_set}/{self.object_name}` ({self.object_class}), trial {self.trial}, "
            f"protocol `{self.protocol}`",
            f"planner `{self.planner}`, predicted quality {q}",
            f"outcome {outcome}, reason `{self.reason}`",
        ]
        if self.error:
            lines.append(f"error: `{self.error}`")
        return "\n\n".join(lines)


def load_run(run_dir: str | Path) -> tuple[dict, list[TrialRecord]]:
    """The config and trials of an evaluation run folder.

    Parameters
    ----------
    run_dir : str or Path
        A folder holding ``trials.jsonl`` (and normally ``config.json``).

    Returns
    -------
    config : dict
        ``config.json`` as a dict (empty if missing).
    trials : list of TrialRecord
        In file order.

    Raises
    ------
    ConfigError
        The folder has no ``trials.jsonl``, it holds no trials, or ``config.json`` is not JSON.
    evaluation.runner.RunError
        A line of ``trials.jsonl`` other than a truncated last one is corrupt.
    """
    import json

    from evaluation.runner import load_trial_records

    run_dir = Path(run_dir)
    path = run_dir / TRIALS_FILE
    if not path.is_file():
        raise ConfigError(f"--run/--results {str(run_dir)!r}: no {TRIALS_FILE} in that folder")
    records = load_trial_records(path)
    if not records:
        raise ConfigError(f"--run/--results {str(run_dir)!r}: {TRIALS_FILE} holds no trials")
    config_path = run_dir / CONFIG_FILE
    try:
        config = json.loads(config_path.read_text()) if config_path.is_file() else {}
    except json.JSONDecodeError as exc:
        raise ConfigError(
            f"--run/--results {str(run_dir)!r}: {CONFIG_FILE} is not JSON ({exc})"
        ) from exc
    return config, [TrialRecord.from_dict(r, i) for i, r in enumerate(records)]


def resolve_object(spec: str, repair: str = "auto"):
    """A mesh file, or a bundled object by name (``"basic/box_cube"``, ``"mug"``), as an
    ``ObjectModel``.

    Raises
    ------
    MeshError
        A mesh file that cannot be used.
    ConfigError
        Neither a mesh file nor a known object (the message suggests close names).
    """
    from suctionkit.objects import load_named_object as load_fixture_object

    path = Path(spec)
    if path.suffix.lower() in MESH_SUFFIXES or path.is_file():
        return load_object(path, repair=repair)
    return load_fixture_object(spec, repair=repair)


def load_trial_object(object_set: str, name: str):
    """The object a trial names (cached by ``suctionkit.objects``)."""
    from suctionkit.objects import load_named_object as load_fixture_object
    from suctionkit.objects import load_object_set

    if object_set:
        return load_object_set(object_set).load(name)
    return load_fixture_object(name)
