"""Calibration of the contact model on executed grasps (paper Sec. VII, "set by maximizing
average precision of the Q values using grid search for a set of grasps attempted on an ABB
YuMi robot").

Here the executed grasps are trials of the simulated judge (``suctionkit evaluate --protocol
known-random`` / ``known-best`` on VALIDATION objects) or a real robot's log in the same
minimal schema (docs/calibration.md). For every grid point of the contact model's parameters
the robust wrench resistance Q of every executed grasp is recomputed on its object, in the pose
the planner was given, and scored against the outcomes by average precision (AP) and Spearman's
rank correlation. All grasps of an object go into one batched :func:`compute_robustness` call
per grid point (each grasp with its own pose), with the same random draws at every grid point
(common random numbers), so that two grid points differ by their parameters, not their noise.

The search is coordinate descent from the paper's constants, from the judge's physical load and
from the judge's holding limits (:data:`STARTS`): each pass sweeps one parameter at a time over
its grid (:data:`GRID`) with the others at the best point so far, and keeps the value of highest
AP on the fitting objects (ties: the earlier, i.e. the current value). The best point of all
descents wins; then J is swept there as a cost-accuracy trade. The objects are split into
fitting and held-out ones (per class, by a seeded shuffle); every grid point's AP is reported on
both, the choice uses the fitting objects only.

Nothing here imports the judge (``evaluation.sim``): the trials are data.
"""

from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evaluation.metrics import compute_average_precision
from suctionkit.contact.model import ContactModel
from suctionkit.contact.robust import Perturbations, compute_robustness
from suctionkit.cup import SuctionCup
from suctionkit.errors import ConfigError, ObjectSetError
from suctionkit.geometry import invert_transform
from suctionkit.grasp import SuctionGrasps

log = logging.getLogger(__name__)

FORMAT = "suctionkit-calibration-1"

PAPER = {
    "height_m": 0.015,
    "max_stretch": 0.10,
    "vacuum_force_n": 250.0,
    "kappa": 0.005,
    "torque_scaling": 1000.0,
    "wrench_epsilon": 1e-3,
    "peel_factor": 0.0,
    "bellow_stop_rad": 0.0,
    "friction_mean": 0.5,
    "perturbation_scale": 1.0,
    "lateral_accel_m_s2": 0.0,
    "mass_kg": 1.0,
    "num_samples": 10,
}
"""The paper's (and the authors' code's) constants: the starting point and the reference."""

GRID = {
    "height_m": (0.0075, 0.01125, 0.015, 0.0225, 0.03),
    "max_stretch": (0.05, 0.075, 0.10, 0.15, 0.20, 0.30),
    "vacuum_force_n": (3.0, 4.0, 5.0, 6.0, 12.4, 25.0, 50.0, 100.0, 250.0),
    "kappa": (0.0005, 0.001, 0.0025, 0.005, 0.01, 0.02),
    "torque_scaling": (100.0, 300.0, 1000.0, 3000.0),
    "wrench_epsilon": (1e-6, 1e-5, 1e-4, 1e-3, 1e-2),
    "peel_factor": (0.0, 0.25, 0.5, 1.0, 2.0),
    "bellow_stop_rad": (0.0, 0.175, 0.262, 0.349, 0.436, 0.524),
    "friction_mean": (0.3, 0.5, 0.7, 0.9),
    "perturbation_scale": (0.0, 0.5, 1.0, 2.0),
    "lateral_accel_m_s2": (0.0, 1.5, 3.0, 6.0, 9.0, 12.0),
    "mass_kg": (0.25, 0.5, 1.0, 2.0, "object"),
}
"""Values swept per parameter (coordinate descent). 12.4 N is the judge's p*A (70 kPa over the
15 mm cup's area); V runs down to 3 N because the two-start calibration's 6 N sat on the grid's
lower edge (the wider grid keeps 6 N: ``docs/results/calibration_grid_checks.json``);
``bellow_stop_rad`` is the bellow-swing check (10-30 degrees; ``SuctionCup.bellow_stop_rad``);
``wrench_epsilon`` is the paper's epsilon, the QP residual below which a wrench counts as
resisted (``SuctionCup.wrench_epsilon``); ``perturbation_scale`` multiplies the grasp and object
translation and rotation standard deviations together; ``lateral_accel_m_s2`` is the horizontal
acceleration of the held object (``Perturbations.lateral_accel_m_s2``; 3 m/s^2 is the judge's
transport); ``"object"`` is each object's own mass."""

PHYSICAL = {**PAPER, "vacuum_force_n": 12.4, "mass_kg": "object"}
"""The second starting point: the paper's constants with the judge's physical load, the vacuum
force ``p A`` of its cup (70 kPa over the 15 mm cup, 12.4 N) and each object's own mass in place
of the authors' 250 N and 1 kg. V and the target mass are coupled (at V = 12.4 N a 1 kg target
leaves 2.6 N to hold with, and at 250 N the object's mass hardly matters), so a descent that
moves one parameter at a time from the paper's point never reaches this region."""

JUDGE_LIMITS = {
    **PHYSICAL,
    "peel_factor": 1.0,
    "wrench_epsilon": 1e-6,
    "kappa": 0.02,
    "lateral_accel_m_s2": 3.0,
    "bellow_stop_rad": 0.349,
}
"""The third starting point: the judge's own holding limits written in the contact model's
terms (docs/judge.md): the lip's peel limit ``eta r N`` with eta = 1, an exact QP decision
(epsilon 1e-6), an elastic limit out of the way (kappa 0.02 gives 0.33 N m) and the judge's
sideways transport acceleration of 3 m/s^2 and its bellow's 20 degree stop
(``SuctionCup.bellow_stop_rad``), on ``PHYSICAL``'s vacuum force and own mass. The
peel limit only binds with a small epsilon (the authors' 1e-3 lets 0.03 N m through), a
coupled move that neither other start reaches one parameter at a time."""

STARTS = (PAPER, PHYSICAL, JUDGE_LIMITS)
"""Starting points of the coordinate descent (:func:`run_calibration`): each is descended
separately and the best fitting AP over all of them wins."""

J_GRID = (5, 10, 20, 40)
"""J values of the final cost-accuracy sweep at the best point."""

CUP_KEYS = (
    "height_m",
    "max_stretch",
    "vacuum_force_n",
    "kappa",
    "torque_scaling",
    "wrench_epsilon",
    "peel_factor",
    "bellow_stop_rad",
)
SCALED_PERTURBATIONS = (
    "grasp_point_m",
    "grasp_rotation_rad",
    "object_translation_m",
    "object_rotation_rad",
)


def create_contact_model(parameters: dict) -> ContactModel:
    """The :class:`ContactModel` of a grid point (keys of :data:`PAPER`; missing ones take the
    paper's value, unknown ones raise)."""
    unknown = sorted(set(parameters) - set(PAPER))
    if unknown:
        raise ConfigError(f"unknown calibration parameter(s) {unknown}; known: {sorted(PAPER)}")
    p = {**PAPER, **parameters}
    cup = SuctionCup().replace(**{k: float(p[k]) for k in CUP_KEYS})
    base = Perturbations.paper()
    scale = float(p["perturbation_scale"])
    pert = Perturbations(
        **{
            **{k: getattr(base, k) for k in base.__dataclass_fields__},
            **{k: getattr(base, k) * scale for k in SCALED_PERTURBATIONS},
            "friction_mean": float(p["friction_mean"]),
            "lateral_accel_m_s2": float(p["lateral_accel_m_s2"]),
        }
    )
    mass = p["mass_kg"] if p["mass_kg"] == "object" else float(p["mass_kg"])
    return ContactModel(
        cup=cup, perturbations=pert, mass_kg=mass, num_samples=int(p["num_samples"])
    )


# ----------------------------------------------------------------------------- trials
@dataclass(frozen=True, eq=False)
class CalibrationTrials:
    """Executed grasps, one row each, grouped by object.

    Attributes
    ----------
    objects : list of dict
        ``{"key", "set", "name", "class"}`` per object (``key`` indexes :attr:`object_index`).
    object_index : (N,) int64
    points, approaches : (N, 3) float64
        The grasp in the object frame of the pose the planner was given.
    poses : (N, 4, 4) float64
        That pose, ``T_world_object_given`` (or ``T_world_object`` where none was given).
    success : (N,) bool
    reference : dict of str to (N,) float64
        Qualities the trials' planners recorded (NaN where a planner did not score the row).
    """

    objects: list
    object_index: np.ndarray
    points: np.ndarray
    approaches: np.ndarray
    poses: np.ndarray
    success: np.ndarray
    reference: dict

    def __len__(self) -> int:
        return len(self.success)


def check_validation_object(record: dict) -> None:
    """Refuse a record whose object is not a validation object (or a user's own mesh).

    Raises
    ------
    ObjectSetError
        Bundled sets (``fixtures/objects``: the test set), folders without a validation
        manifest or with seed 0, pybullet objects other than ``random_800`` ... ``random_899``.
    """
    from suctionkit.objects.folder import is_object_folder, read_validation_manifest
    from suctionkit.objects.sources import OBJECT_SET_NAMES

    if "mesh" in record:
        mesh = Path(record["mesh"]).expanduser().resolve()
        fixtures = (Path(__file__).resolve().parents[1] / "fixtures" / "objects").resolve()
        if mesh.is_relative_to(fixtures):
            raise ObjectSetError(
                f"trial of {record['mesh']!r}: fixtures/objects is the test set; calibrate on "
                "validation objects or your own robot's objects"
            )
        return
    object_set, name = str(record.get("object_set")), str(record.get("object"))
    if object_set == "pybullet":
        if name.startswith("random_") and name[7:].isdigit() and 800 <= int(name[7:]) <= 899:
            return
        held = name.startswith("random_") and name[7:].isdigit() and int(name[7:]) >= 900
        raise ObjectSetError(
            f"trial of pybullet {name!r}: "
            + (
                "random_urdfs 900-999 are the held-out test objects"
                if held
                else "only random_urdfs 800-899 are validation objects"
            )
            + "; calibrate on validation objects only"
        )
    if object_set in OBJECT_SET_NAMES:
        raise ObjectSetError(
            f"trial of {name!r} in the bundled set {object_set!r}: the bundled objects "
            "(fixtures/objects, seed 0) are the test set; calibrate on validation objects "
            "(`suctionkit objects generate --seed 2 --count N --out DIR`)"
        )
    if not is_object_folder(object_set):
        raise ObjectSetError(f"trial of {name!r}: object set {object_set!r} is not a folder")
    read_validation_manifest(object_set)


def _load_object(record: dict, cache: dict):
    from suctionkit.objects import load_object_set
    from suctionkit.objects.spec import ObjectSpec, load_spec

    if "mesh" in record:
        key = ("mesh", str(record["mesh"]))
        if key not in cache:
            spec = ObjectSpec(
                name=record.get("object") or Path(record["mesh"]).stem,
                object_class=record.get("class", "unclassified"),
                path=Path(record["mesh"]).expanduser(),
                mass_kg=record.get("mass_kg"),
            )
            cache[key] = (load_spec(spec), spec.name, spec.object_class, str(record["mesh"]))
        return key, cache[key]
    key = (str(record["object_set"]), str(record["object"]))
    if key not in cache:
        obj = load_object_set(key[0]).load(key[1])
        cache[key] = (obj, key[1], record.get("class", "unclassified"), key[0])
    return key, cache[key]


def load_calibration_trials(paths) -> tuple[CalibrationTrials, dict, list]:
    """Read executed grasps from ``trials.jsonl`` files (or a robot log in the same schema).

    Rows without a grasp (``no_grasp``, ``planner_error``, ``setup_error``) are skipped; a
    ``judge_error`` stays a failure, as in every metric. Records of the known-model protocols
    that are the same execution (one grasp scored by several planners) become one row.

    Returns
    -------
    trials : CalibrationTrials
    models : dict
        ``object key -> ObjectModel``.
    files : list of dict
        ``{"path", "records", "rows"}`` per file.

    Raises
    ------
    ObjectSetError
        A record of a test-set (or training) object; see :func:`check_validation_object`.
    ConfigError
        A record without ``success`` or a ``grasp`` with ``point`` and ``approach``.
    """
    cache: dict = {}
    checked: set = set()
    rows: dict = {}
    files = []
    refs: set = set()
    for path in paths:
        path = Path(path)
        count, before = 0, len(rows)
        for i, line in enumerate(path.read_text().splitlines()):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                log.warning("%s line %d is not JSON (a truncated last line?); skipped", path, i + 1)
                continue
            count += 1
            where = (rec.get("mesh"), rec.get("object_set"), rec.get("object"))
            if where not in checked:
                check_validation_object(rec)
                checked.add(where)
            grasp = rec.get("grasp")
            if grasp is None:
                continue
            if "success" not in rec or not {"point", "approach"} <= set(grasp):
                raise ConfigError(
                    f"{path} line {i + 1}: a trial needs 'success' and grasp 'point' and "
                    "'approach' (docs/calibration.md)"
                )
            key, (obj, name, cls, set_name) = _load_object(rec, cache)
            pose = rec.get("T_world_object_given") or rec.get("T_world_object")
            T = np.eye(4) if pose is None else np.asarray(pose, dtype=np.float64)
            point = np.asarray(grasp["point"], dtype=np.float64)
            approach = np.asarray(grasp["approach"], dtype=np.float64)
            if grasp.get("frame", "world") == "world":
                T_inv = invert_transform(T)
                point = T_inv[:3, :3] @ point + T_inv[:3, 3]
                approach = T_inv[:3, :3] @ approach
            if "protocol" in rec and "trial" in rec:
                row_key = (
                    rec["protocol"],
                    key,
                    rec["trial"],
                    point.round(9).tobytes(),
                    approach.round(9).tobytes(),
                )
            else:
                row_key = (str(path), i)
            row = rows.setdefault(
                row_key,
                {
                    "key": key,
                    "name": name,
                    "class": cls,
                    "set": set_name,
                    "pose": T,
                    "point": point,
                    "approach": approach,
                    "success": bool(rec["success"]),
                    "reference": {},
                },
            )
            if rec.get("planner") and rec.get("quality") is not None:
                row["reference"][rec["planner"]] = float(rec["quality"])
                refs.add(rec["planner"])
        files.append({"path": str(path), "records": count, "rows": len(rows) - before})
    if not rows:
        raise ConfigError(f"no executed grasp in {[str(p) for p in paths]}")
    ordered = sorted(rows.values(), key=lambda r: (r["class"], r["name"], str(r["key"])))
    keys = list(dict.fromkeys(r["key"] for r in ordered))
    index = {k: i for i, k in enumerate(keys)}
    objects = []
    for k in keys:
        first = next(r for r in ordered if r["key"] == k)
        objects.append(
            {"key": k, "set": first["set"], "name": first["name"], "class": first["class"]}
        )
    trials = CalibrationTrials(
        objects=objects,
        object_index=np.array([index[r["key"]] for r in ordered], dtype=np.int64),
        points=np.array([r["point"] for r in ordered]),
        approaches=np.array([r["approach"] for r in ordered]),
        poses=np.array([r["pose"] for r in ordered]),
        success=np.array([r["success"] for r in ordered], dtype=bool),
        reference={
            name: np.array([r["reference"].get(name, np.nan) for r in ordered])
            for name in sorted(refs)
        },
    )
    models = {k: cache[k][0] for k in keys}
    return trials, models, files


def split_objects(trials: CalibrationTrials, heldout_fraction: float, seed: int) -> np.ndarray:
    """``(num_objects,) bool``: True for held-out objects, ``round(fraction * n)`` per class
    by a seeded shuffle (at least one fitting object per class)."""
    if not 0.0 <= heldout_fraction < 1.0:
        raise ConfigError(f"heldout_fraction={heldout_fraction!r} must be in [0, 1)")
    rng = np.random.default_rng(seed)
    held = np.zeros(len(trials.objects), dtype=bool)
    classes = sorted({o["class"] for o in trials.objects})
    for cls in classes:
        members = np.array([i for i, o in enumerate(trials.objects) if o["class"] == cls])
        k = min(int(round(heldout_fraction * len(members))), len(members) - 1)
        held[rng.permutation(members)[:k]] = True
    return held


# ----------------------------------------------------------------------------- scoring
def compute_qualities(
    trials: CalibrationTrials, models: dict, parameters: dict, seed: int = 0
) -> tuple[np.ndarray, float]:
    """Q of every row under the contact model of ``parameters``; one batched robust-metric
    call per object. Returns ``(Q (N,), seconds)``."""
    model = create_contact_model(parameters)
    q = np.zeros(len(trials))
    start = time.perf_counter()
    for i, info in enumerate(trials.objects):
        rows = np.flatnonzero(trials.object_index == i)
        obj = models[info["key"]]
        grasps = SuctionGrasps(trials.points[rows], trials.approaches[rows], "object")
        q[rows] = compute_robustness(
            obj,
            grasps,
            model.cup,
            model.num_samples,
            np.random.default_rng([seed, i]),
            model.perturbations,
            trials.poses[rows],
            mass_kg=model.target_mass_kg(obj),
        ).quality
    return q, time.perf_counter() - start


def compute_spearman(q: np.ndarray, success: np.ndarray) -> float | None:
    """Spearman's rank correlation of quality and outcome (None when either is constant)."""
    from scipy.stats import spearmanr

    if len(q) < 2 or np.all(q == q[0]) or success.all() or not success.any():
        return None
    return float(spearmanr(q, success.astype(float)).statistic)


def score(q: np.ndarray, success: np.ndarray) -> dict:
    """``{"ap", "spearman", "trials"}`` of qualities against outcomes."""
    ap = compute_average_precision(q, success)
    return {
        "ap": None if not np.isfinite(ap) else float(ap),
        "spearman": compute_spearman(q, success),
        "trials": int(len(q)),
    }


def _key(parameters: dict) -> str:
    return json.dumps({k: parameters[k] for k in sorted(parameters)})


def run_calibration(
    trials: CalibrationTrials,
    models: dict,
    heldout: np.ndarray,
    grid: dict | None = None,
    j_grid=J_GRID,
    passes: int = 2,
    seed: int = 0,
    progress=None,
    starts=STARTS,
) -> dict:
    """Coordinate descent over ``grid`` from each of ``starts`` (default :data:`PAPER` and
    :data:`PHYSICAL` and :data:`JUDGE_LIMITS`), then a J sweep at the best point; see the module
    docstring.

    Returns
    -------
    dict
        ``{"paper", "best", "grid", "reference", "search"}``; every grid entry holds its
        ``parameters``, ``varied``, ``pass``, ``start`` (index into ``starts``), ``fit`` and
        ``heldout`` scores (AP, Spearman), ``seconds`` and ``seconds_per_grasp``.
    """
    grid = GRID if grid is None else grid
    starts = [dict(PAPER, **start) for start in starts] or [dict(PAPER)]
    unknown = sorted(set(grid).union(*starts) - set(PAPER))
    if unknown:
        raise ConfigError(f"unknown grid parameter(s) {unknown}; known: {sorted(PAPER)}")
    held_rows = heldout[trials.object_index]
    fit_rows = ~held_rows
    entries: dict = {}

    start_index = 0

    def evaluate(parameters: dict, varied: str | None, pass_index: int) -> dict:
        key = _key(parameters)
        if key not in entries:
            q, seconds = compute_qualities(trials, models, parameters, seed)
            entries[key] = {
                "parameters": dict(parameters),
                "varied": varied,
                "pass": pass_index,
                "start": start_index,
                "fit": score(q[fit_rows], trials.success[fit_rows]),
                "heldout": score(q[held_rows], trials.success[held_rows]),
                "all": score(q, trials.success),
                "seconds": seconds,
                "seconds_per_grasp": seconds / max(len(trials), 1),
            }
            if progress is not None:
                progress(entries[key])
        return entries[key]

    def fit_ap(entry) -> float:
        ap = entry["fit"]["ap"]
        return -1.0 if ap is None else ap

    sweeps = []
    best = None
    for start_index, start in enumerate(starts):
        current = dict(start)
        start_best = evaluate(current, None, 0)
        for pass_index in range(1, passes + 1):
            changed = False
            for name, values in grid.items():
                results = [evaluate({**current, name: v}, name, pass_index) for v in values]
                sweeps.append(
                    {
                        "start": start_index,
                        "pass": pass_index,
                        "parameter": name,
                        "values": list(values),
                        "fit_ap": [r["fit"]["ap"] for r in results],
                        "heldout_ap": [r["heldout"]["ap"] for r in results],
                    }
                )
                top = max(results, key=fit_ap)
                if fit_ap(top) > fit_ap(start_best):
                    start_best, changed = top, True
                    current = dict(top["parameters"])
            if not changed:
                break
        if best is None or fit_ap(start_best) > fit_ap(best):
            best = start_best  # the earlier start wins ties (the paper's first)
    current = dict(best["parameters"])
    if j_grid:
        results = [
            evaluate({**current, "num_samples": int(j)}, "num_samples", passes + 1) for j in j_grid
        ]
        sweeps.append(
            {
                "start": best["start"],
                "pass": passes + 1,
                "parameter": "num_samples",
                "values": list(j_grid),
                "fit_ap": [r["fit"]["ap"] for r in results],
                "heldout_ap": [r["heldout"]["ap"] for r in results],
                "seconds_per_grasp": [r["seconds_per_grasp"] for r in results],
            }
        )
    grid_list = list(entries.values())
    best = max(grid_list, key=fit_ap)  # the first of equal APs: the paper's, or the earlier
    reference = {}
    for name, values in trials.reference.items():
        has = np.isfinite(values)
        reference[name] = {
            "fit": score(values[has & fit_rows], trials.success[has & fit_rows]),
            "heldout": score(values[has & held_rows], trials.success[has & held_rows]),
            "all": score(values[has], trials.success[has]),
        }
    paper = entries[_key(PAPER)]
    return {
        "paper": {**paper, "contact_model": create_contact_model(paper["parameters"]).to_dict()},
        "best": {**best, "contact_model": create_contact_model(best["parameters"]).to_dict()},
        "grid": grid_list,
        "sweeps": sweeps,
        "reference": reference,
        "search": {
            "method": "coordinate descent from each start (the paper's constants, then the "
            "judge's physical load): each pass sweeps one parameter over its values with the "
            "others at the best point so far and keeps the highest AP on the fitting objects; "
            "the best point over all starts wins and J is swept there",
            "starts": starts,
            "passes": passes,
            "grid": {k: list(v) for k, v in grid.items()},
            "j_grid": list(j_grid or ()),
            "seed": seed,
            "points": len(grid_list),
        },
    }


def write_json_atomic(path: str | Path, data: dict) -> None:
    """Write JSON to ``path`` through a temporary file and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
    os.replace(tmp, path)


def plot_calibration(result: dict, path: str | Path) -> None:
    """AP (fitting and held-out objects) over each parameter's last sweep of the descent that
    found the best point, one panel each, written atomically as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    win = result["best"].get("start", 0)  # the descent that found the best point
    last = {}
    for sweep in result["sweeps"]:
        if sweep.get("start", 0) == win:
            last[sweep["parameter"]] = sweep
    names = list(last)
    cols = 3
    rows = max(1, -(-len(names) // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    best = result["best"]["parameters"]
    for ax, name in zip(axes.flat, names, strict=False):
        sweep = last[name]
        x = np.arange(len(sweep["values"]))
        fit = [np.nan if a is None else a for a in sweep["fit_ap"]]
        held = [np.nan if a is None else a for a in sweep["heldout_ap"]]
        ax.plot(x, fit, "o-", label="fitting objects")
        ax.plot(x, held, "s--", label="held-out objects")
        ax.set_xticks(x, [str(v) for v in sweep["values"]], fontsize=8)
        ax.set_title(f"{name} (pass {sweep['pass']}; best {best[name]})", fontsize=9)
        ax.set_ylabel("AP of Q")
        ax.grid(alpha=0.3)
        if str(PAPER[name]) in [str(v) for v in sweep["values"]]:
            ax.axvline(
                [str(v) for v in sweep["values"]].index(str(PAPER[name])),
                color="grey",
                lw=0.8,
                ls=":",
            )
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle("Contact model calibration: AP of robust wrench resistance (dotted: paper)")
    fig.tight_layout()
    path = Path(path)
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
