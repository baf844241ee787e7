"""What the bin inspector shows: a heap in its bin, the image the planner saw, its segments.

Heaps are rebuilt with the bin protocol's own functions (``evaluation.protocols.bin``), never a
copy of them: :func:`sample_fresh_heap` draws a bin's objects (``choose_bin_objects``) and
settles them (``compute_heap_before``), exactly as ``suctionkit evaluate --protocol bin`` does
for the same seed; :class:`BinRun` rebuilds the heap any pick of a run started from with
``compute_heap_before`` (the initial heap for the first pick, else the previous record's
``heap_after``, the function a resumed run continues with), and :func:`create_heap_view`
renders it with ``observe_heap`` (the camera and noise of that bin and pick) and segments it
as the planners do (``planners.pointcloud.compute_object_cloud``).

Examples
--------
>>> run = load_bin_run("results/bin")                       # doctest: +SKIP
>>> pick = run.picks_of("planarity_centroid", 0)[2]          # doctest: +SKIP
>>> view = run.create_view(pick)                             # doctest: +SKIP
>>> view.object_names, view.segments.max()                   # doctest: +SKIP
(('mug', 'soap_bar', 'toy_car', 'box_cube'), 4)
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from suctionkit.errors import ConfigError
from suctionkit.grasp import SuctionGrasps

log = logging.getLogger(__name__)

TRIALS_FILE = "trials.jsonl"
CONFIG_FILE = "config.json"
CLOUD_STRIDE_PX = 4
"""Pixels that are not object pixels (floor, walls) are drawn on a grid of this stride."""


@dataclass(frozen=True, eq=False)
class BinPick:
    """One pick of a bin run (a record of ``trials.jsonl``, protocol ``bin``).

    Attributes
    ----------
    index : int
        Line of the record in ``trials.jsonl`` (0-based).
    planner : str
    bin : int
    pick : int
    record : dict
        The whole record (``evaluation.protocols.bin`` lists its fields).
    """

    index: int
    planner: str
    bin: int
    pick: int
    record: dict

    @property
    def name(self) -> str:
        """The bin's name (the record's ``object``, e.g. ``"bin-000"``)."""
        return str(self.record["object"])

    @property
    def success(self) -> bool:
        return bool(self.record.get("success", False))

    @property
    def reason(self) -> str:
        return str(self.record.get("reason", ""))

    @property
    def grasp(self) -> SuctionGrasps:
        """The executed grasp (world frame, a batch of one with its quality), or empty."""
        from suctionkit.inspector.sources import TrialRecord

        return TrialRecord.from_dict(self.record, self.index).grasp

    @property
    def label(self) -> str:
        verdict = "ok" if self.success else "FAIL"
        return f"pick {self.pick}: {self.record.get('picked_object') or '-'} {verdict}"

    def summary_markdown(self) -> str:
        """The pick's outcome, in a few lines of markdown."""
        r = self.record
        q = r.get("quality")
        quality = "n/a" if q is None else f"{float(q):.3f}"
        outcome = "**success**" if self.success else "**failure**"
        lines = [
            f"`{self.name}` pick {self.pick}, planner `{self.planner}`, predicted quality "
            f"{quality}",
            f"outcome {outcome}, reason `{self.reason}`; cup touched "
            f"`{r.get('picked_object') or 'nothing'}`",
            f"objects {r.get('objects_before')} before, {r.get('objects_remaining')} after"
            + (f"; left the bin: {', '.join(r['removed_objects'])}" if r.get("removed_objects")
               else ""),
        ]  # fmt: skip
        if r.get("bin_done"):
            lines.append(f"the bin ends here: `{r.get('stop_reason')}`")
        if r.get("error"):
            lines.append(f"error: `{r['error']}`")
        return "\n\n".join(lines)


@dataclass(frozen=True, eq=False)
class HeapView:
    """A heap in its bin as one pick's camera saw it (world frame).

    Attributes
    ----------
    name : str
        The bin (``"bin-000"``).
    pick : int
        The pick whose camera and noise made the image.
    objects : tuple of ObjectModel
        The objects in the bin now.
    object_names : tuple of str
    present : tuple of int
        Their indices into the bin's objects (``bin_objects``).
    T_world_objects : (K, 4, 4) float64
    depth : DepthImage
        The noisy image the planner sees, with intrinsics and camera pose.
    segments : (H, W) int32
        The planners' segmentation of ``depth``: 0 background, 1..n the segments.
    cloud_world : (P, 3) float64
        Valid pixels deprojected to the world: every object pixel, the others on a grid.
    cloud_segments : (P,) int32
        The segment of each cloud point (0: not an object pixel).
    observe : callable
        ``planner -> Observation``: what that planner sees (the image above; a known-model
        planner also gets the models, with the protocol's alignment error).
    bin : BinConfig
        The bin the heap lies in.
    """

    name: str
    pick: int
    objects: tuple
    object_names: tuple
    present: tuple
    T_world_objects: np.ndarray
    depth: object
    segments: np.ndarray
    cloud_world: np.ndarray
    cloud_segments: np.ndarray
    observe: object
    bin: object

    @property
    def T_world_camera(self) -> np.ndarray:
        return self.depth.T_world_camera


def create_heap_view(
    backend, config, name: str, pick: int, objects, present, poses, names=None
) -> HeapView:
    """Render and segment the heap of ``present`` (indices into the bin's ``objects``) at
    ``poses`` with the camera and noise of pick ``pick`` of bin ``name``
    (``evaluation.protocols.bin.observe_heap``).

    Parameters
    ----------
    backend : SimulationBackend
    config : EvaluationConfig
    name : str
    pick : int
    objects : sequence of ObjectModel
        Every object of the bin, in ``bin_objects`` order.
    present : sequence of int
    poses : (len(present), 4, 4) float
    names : sequence of str, optional
        The objects' names in the run (``bin_objects``); default their models' names.
    """
    from evaluation.protocols.bin import observe_heap
    from planners.pointcloud import compute_object_cloud

    present = tuple(int(k) for k in present)
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    objects = tuple(objects)
    names = tuple(o.name for o in objects) if names is None else tuple(names)

    def observe(planner):
        return observe_heap(backend, config, name, pick, objects, present, poses, planner)[0]

    obs = observe(None)  # the image-only view; every planner sees this image
    cloud = compute_object_cloud(obs)
    depth = obs.depth
    segments = np.zeros(depth.shape, dtype=np.int32)
    if cloud.labels is not None:
        segments[cloud.mask] = cloud.labels
    valid = depth.valid_mask
    rows, cols = np.indices(valid.shape)
    on_grid = (rows % CLOUD_STRIDE_PX == 0) & (cols % CLOUD_STRIDE_PX == 0)
    keep = (segments > 0) | (valid & on_grid)
    keep &= valid
    points = depth.to_point_cloud(frame="world", organized=True).points
    return HeapView(
        name=name,
        pick=int(pick),
        objects=tuple(objects[k] for k in present),
        object_names=tuple(names[k] for k in present),
        present=present,
        T_world_objects=poses,
        depth=depth,
        segments=segments,
        cloud_world=points[keep.reshape(-1)],
        cloud_segments=segments[keep],
        observe=observe,
        bin=config.bin,
    )


def sample_fresh_heap(config, index: int = 0, backend=None) -> HeapView:
    """Bin ``index`` of a bin-protocol run of ``config``, before its first pick: the same
    objects (``choose_bin_objects``), settled with the same seed (``compute_heap_before``) and
    seen by the same camera as in ``suctionkit evaluate --protocol bin`` with that config.

    Parameters
    ----------
    config : EvaluationConfig
        Its ``object_sets``, ``objects_per_bin``, ``seed``, ``bin`` and sensor are used.
    index : int
    backend : SimulationBackend, optional
        Default ``SimulationBackend.from_config(config)``.

    Raises
    ------
    ConfigError
        The object sets hold no objects.
    """
    from evaluation.backend import SimulationBackend
    from evaluation.protocols.bin import bin_name, choose_bin_objects, compute_heap_before
    from evaluation.runner import list_objects

    backend = backend or SimulationBackend.from_config(config)
    members = choose_bin_objects(config, list_objects(backend, config), index)
    if not members:
        raise ConfigError(f"object sets {list(config.object_sets)} hold no objects to heap")
    objects = [backend.load_object(s, n) for s, n, _ in members]
    name = bin_name(index)
    present, poses = compute_heap_before(backend, config.seed, name, objects)
    log.info("%s: settled %s", name, ", ".join(o.name for o in objects))
    names = [n for _, n, _ in members]
    return create_heap_view(backend, config, name, 0, objects, present, poses, names)


class BinRun:
    """The picks of a bin run folder (``suctionkit evaluate --protocol bin``), with what is
    needed to rebuild any of them.

    Parameters
    ----------
    folder : Path
    config : EvaluationConfig
        The run's ``config.json``.
    picks : list of BinPick
        Every bin record, in file order.
    backend : SimulationBackend, optional
        Default ``SimulationBackend.from_config(config)``.
    """

    def __init__(self, folder, config, picks: list[BinPick], backend=None) -> None:
        from evaluation.backend import SimulationBackend

        self.folder = Path(folder)
        self.config = config
        self.picks = list(picks)
        self.backend = backend or SimulationBackend.from_config(config)
        self._first_heaps: dict[str, tuple] = {}  # settling is the slow part; same per planner
        self._by_key = {(p.planner, p.bin, p.pick): p for p in self.picks}

    @property
    def planners(self) -> list[str]:
        """The run's planners, in order of first appearance."""
        return list(dict.fromkeys(p.planner for p in self.picks))

    def bins(self, planner: str) -> list[int]:
        """The bins ``planner`` has picks in, ascending."""
        return sorted({p.bin for p in self.picks if p.planner == planner})

    def picks_of(self, planner: str, bin_index: int) -> list[BinPick]:
        """The picks of one planner in one bin, in pick order."""
        picks = [p for p in self.picks if p.planner == planner and p.bin == int(bin_index)]
        return sorted(picks, key=lambda p: p.pick)

    def load_objects(self, pick: BinPick) -> list:
        """Every object of the pick's bin (``bin_objects``), as the run loaded them."""
        objects = []
        for set_name, name, _ in pick.record["bin_objects"]:
            try:
                objects.append(self.backend.load_object(set_name, name))
            except Exception as exc:
                raise ConfigError(
                    f"{self.folder}: {pick.name} holds object {name!r} of set {set_name!r}, "
                    f"which does not load here ({type(exc).__name__}: {exc})"
                ) from exc
        return objects

    def compute_heap_before(self, pick: BinPick, objects=None) -> tuple[list[int], np.ndarray]:
        """The heap ``pick`` started from: ``(present, poses)`` (indices into the bin's
        objects and their poses), by ``evaluation.protocols.bin.compute_heap_before`` on the
        previous record of the same planner and bin (none for the first pick).

        Raises
        ------
        ConfigError
            The record of the pick before is missing from ``trials.jsonl`` or has no heap.
        """
        from evaluation.protocols.bin import compute_heap_before

        objects = self.load_objects(pick) if objects is None else objects
        if pick.pick == 0:
            if pick.name not in self._first_heaps:
                present, poses = compute_heap_before(
                    self.backend, self.config.seed, pick.name, objects
                )
                self._first_heaps[pick.name] = (present, poses)
            present, poses = self._first_heaps[pick.name]
            return list(present), poses.copy()
        previous = self._by_key.get((pick.planner, pick.bin, pick.pick - 1))
        if previous is None:
            raise ConfigError(
                f"{self.folder / TRIALS_FILE}: no record of {pick.name} pick {pick.pick - 1} "
                f"by {pick.planner}, so the heap of pick {pick.pick} cannot be rebuilt"
            )
        try:
            return compute_heap_before(
                self.backend, self.config.seed, pick.name, objects, previous.record
            )
        except ValueError as exc:
            raise ConfigError(f"{self.folder / TRIALS_FILE}: {exc}") from exc

    def create_view(self, pick: BinPick) -> HeapView:
        """The heap ``pick`` started from, as its camera saw it.

        A rebuilt camera pose that differs from the recorded one (a run made with other code
        or settings) is logged: the image is then not the one the planner saw.
        """
        objects = self.load_objects(pick)
        present, poses = self.compute_heap_before(pick, objects)
        names = [n for _, n, _ in pick.record["bin_objects"]]
        view = create_heap_view(
            self.backend, self.config, pick.name, pick.pick, objects, present, poses, names
        )
        recorded = pick.record.get("T_world_camera")
        if recorded is not None and not np.allclose(recorded, view.T_world_camera, atol=1e-9):
            log.warning(
                "%s pick %d: the rebuilt camera pose differs from the recorded one; the run "
                "was made with other code or settings",
                pick.name,
                pick.pick,
            )
        return view

    def plan_rng(self, pick: BinPick) -> np.random.Generator:
        """The planner randomness of ``pick`` (``derive_plan_rng``): re-planning with it
        reproduces the run's candidates."""
        from evaluation.protocols.bin import derive_plan_rng

        return derive_plan_rng(self.config.seed, pick.name, pick.pick, pick.planner)


def load_bin_run(folder: str | Path, backend=None) -> BinRun:
    """The bin picks of an evaluation run folder.

    Parameters
    ----------
    folder : str or Path
        A folder written by ``suctionkit evaluate --protocol bin`` (``trials.jsonl`` and
        ``config.json``).
    backend : SimulationBackend, optional

    Raises
    ------
    ConfigError
        No ``trials.jsonl`` or ``config.json`` there, no bin-protocol record in it, or a
        ``config.json`` this version cannot read.
    """
    from evaluation.config import EvaluationConfig
    from evaluation.records import load_trial_records

    folder = Path(folder)
    path = folder / TRIALS_FILE
    if not path.is_file():
        raise ConfigError(f"--run/--results {str(folder)!r}: no {TRIALS_FILE} in that folder")
    records = load_trial_records(path)
    picks = [
        BinPick(i, str(r["planner"]), int(r["bin"]), int(r["pick"]), r)
        for i, r in enumerate(records)
        if r.get("protocol") == "bin"
    ]
    if not picks:
        protocols = sorted({str(r.get("protocol")) for r in records})
        raise ConfigError(
            f"--run/--results {str(folder)!r}: {TRIALS_FILE} holds no bin-protocol records "
            f"({len(records)} records, protocols {protocols}); make one with `suctionkit "
            "evaluate --protocol bin`"
        )
    config_path = folder / CONFIG_FILE
    if not config_path.is_file():
        raise ConfigError(
            f"--run/--results {str(folder)!r}: no {CONFIG_FILE}; the heaps cannot be rebuilt "
            "without the run's seed, bin and sensor"
        )
    try:
        config = EvaluationConfig.load_json(config_path)
    except (ValueError, OSError) as exc:
        raise ConfigError(
            f"--run/--results {str(folder)!r}: {CONFIG_FILE} not understood: {exc}"
        ) from exc
    return BinRun(folder, config, picks, backend)
