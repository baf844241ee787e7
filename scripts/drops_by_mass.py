"""Why do sealed grasps drop? Drop rate by object mass and offset from the centre of mass.

Reads ``trials.jsonl`` of ``suctionkit evaluate`` runs on VALIDATION objects (the object set
named in each record; test-set objects are refused as ``suctionkit calibrate`` refuses them) and
keeps the grasps the judge sealed (outcome ``success``, ``dropped_lifting`` or
``dropped_transport``). For each planner it tabulates the drop rate by object mass and by the
horizontal distance from the grasp point to the centre of mass, gives the area under the ROC
curve of mass, offset, mass times offset, the height of the centre of mass under the cup and the
peak tilt of the judge's bellow (:func:`bellow_swing`) as predictors of a drop, and how well the
shipped contact model's Q (``ContactModel()``, recomputed for every grasp in its executed pose)
ranks holds above drops (average precision, with the hold rate as the AP of a random ranking),
and per mass bin and outcome the quality each planner recorded (``gqcnn``: its network's
prediction) against that model's Q at J = 40, the label the network learns. ``PATH=TAG`` names
the run a file came from (two runs of one planner with other weights)::

    python scripts/drops_by_mass.py results/val6-lateral-pc/trials.jsonl \\
        results/val6-physical/trials.jsonl=physical \\
        --json docs/results/validation_drops_by_mass.json
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from evaluation.calibration import (  # noqa: E402
    check_validation_object,
    compute_qualities,
    load_calibration_trials,
    score,
)
from suctionkit.contact.model import ContactModel  # noqa: E402
from suctionkit.objects.sources import load_object_set  # noqa: E402

SEALED = ("success", "dropped_lifting", "dropped_transport")
MASS_BINS_KG = (0.0, 0.1, 0.2, 0.3, 0.4, 0.7)
OFFSET_BINS_MM = (0.0, 5.0, 10.0, 15.0, 20.0, 1000.0)


def _auc(score_values: np.ndarray, positive: np.ndarray) -> float | None:
    from sklearn.metrics import roc_auc_score

    if positive.all() or not positive.any():
        return None
    return round(float(roc_auc_score(positive, score_values)), 3)


def _shipped_parameters() -> dict:
    model = ContactModel()
    cup, pert = model.cup, model.perturbations
    return {
        "height_m": cup.height_m,
        "max_stretch": cup.max_stretch,
        "vacuum_force_n": cup.vacuum_force_n,
        "kappa": cup.kappa,
        "torque_scaling": cup.torque_scaling,
        "friction_mean": pert.friction_mean,
        "perturbation_scale": 1.0,
        "lateral_accel_m_s2": pert.lateral_accel_m_s2,
        "mass_kg": model.mass_kg,
        "num_samples": model.num_samples,
    }


def read_sealed(paths, classes) -> list[dict]:
    """The judge-sealed grasps of ``paths`` on objects of ``classes``, with mass and offsets."""
    sets: dict = {}
    rows = []
    for item in paths:
        path, _, tag = str(item).partition("=")
        for line in Path(path).read_text().splitlines():
            if not line.strip():
                continue
            rec = json.loads(line)
            if rec.get("reason") not in SEALED or rec.get("class") not in classes:
                continue
            check_validation_object(rec)
            name = str(rec["object_set"])
            if name not in sets:
                sets[name] = (load_object_set(name), {})
            objects, masses = sets[name]
            if rec["object"] not in masses:
                masses[rec["object"]] = objects.load(rec["object"]).mass_kg
            T = np.asarray(rec["T_world_object"], dtype=np.float64)
            point = np.asarray(rec["grasp"]["point"], dtype=np.float64)
            rows.append(
                {
                    "record": rec,
                    "planner": f"{rec['planner']} ({tag})" if tag else rec["planner"],
                    "mass_kg": masses[rec["object"]],
                    "offset_m": float(np.linalg.norm((point - T[:3, 3])[:2])),
                    "com_depth_m": float(point[2] - T[2, 3]),
                    "dropped": not rec["success"],
                }
            )
    return rows


def bellow_swing(mass, offset, depth):
    """The judge's bellow as a pendulum, quasi-statically: the tilt that balances the offset's
    torque, ``m g d / K``, plus twice the tilt the transport's sideways acceleration holds,
    ``2 m a h / K`` (an undamped step response overshoots to twice its rest), with the
    pendulum's stiffness ``K = k + m g h`` (bellow tilt stiffness ``k``, centre of mass ``h``
    under the lip). Returns the peak tilt (radians) and the judge's tilt stop (radians); the
    judge's own values, read from its configuration (docs/judge.md)."""
    from evaluation.sim.judge import JudgeConfig
    from evaluation.sim.tool import SuctionToolConfig
    from suctionkit.constants import GRAVITY_M_S2

    tool, judge = SuctionToolConfig(), JudgeConfig()
    stiffness = tool.bellow_tilt_stiffness_nm_rad + mass * GRAVITY_M_S2 * depth
    peak = (
        mass * GRAVITY_M_S2 * offset + 2.0 * mass * judge.transport_accel_m_s2 * depth
    ) / stiffness
    return peak, np.radians(tool.bellow_max_tilt_deg)


def tabulate(rows: list[dict]) -> dict:
    """Drop rates by mass bin and by (mass, offset) bin, and the predictors' ROC AUC."""
    mass = np.array([r["mass_kg"] for r in rows])
    offset = np.array([r["offset_m"] for r in rows])
    depth = np.array([r["com_depth_m"] for r in rows])
    dropped = np.array([r["dropped"] for r in rows])
    peak, stop = bellow_swing(mass, offset, np.abs(depth))
    by_mass, by_both = {}, defaultdict(dict)
    for lo, hi in zip(MASS_BINS_KG[:-1], MASS_BINS_KG[1:]):
        k = (mass >= lo) & (mass < hi)
        label = f"{lo:.1f}-{hi:.1f} kg"
        by_mass[label] = {"sealed": int(k.sum()), "drop_rate": _rate(dropped[k])}
        for a, b in zip(OFFSET_BINS_MM[:-1], OFFSET_BINS_MM[1:]):
            j = k & (offset * 1000 >= a) & (offset * 1000 < b)
            if j.any():
                key = f"{a:.0f}-{b:.0f} mm" if b < 1000 else f">= {a:.0f} mm"
                by_both[label][key] = {"sealed": int(j.sum()), "drop_rate": _rate(dropped[j])}
    return {
        "sealed": len(rows),
        "drops": int(dropped.sum()),
        "drop_rate_by_mass": by_mass,
        "drop_rate_by_mass_and_offset": dict(by_both),
        "median_offset_mm": {
            "held": round(float(np.median(offset[~dropped]) * 1000), 1)
            if (~dropped).any()
            else None,
            "dropped": round(float(np.median(offset[dropped]) * 1000), 1)
            if dropped.any()
            else None,
        },
        "drop_auc": {
            "mass": _auc(mass, dropped),
            "offset": _auc(offset, dropped),
            "mass_times_offset": _auc(mass * offset, dropped),
            "com_depth": _auc(depth, dropped),
            "bellow_peak_tilt": _auc(peak, dropped),
        },
        "bellow_peak_tilt_past_stop": {
            "dropped": _rate(peak[dropped] > stop),
            "held": _rate(peak[~dropped] > stop),
        },
    }


def _median_mm(values: np.ndarray) -> float | None:
    return round(float(np.median(values) * 1000), 1) if len(values) else None


def _rate(values: np.ndarray) -> float | None:
    return round(float(values.mean()), 3) if len(values) else None


def load_sealed_trials(rows: list[dict]):
    """``rows`` as calibration trials (one row per execution, also across runs; each tagged
    with its planner, so ``trials.reference`` is keyed by the tagged name), and their objects."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        sealed = Path(tmp) / "sealed.jsonl"
        with sealed.open("w") as f:
            for i, r in enumerate(rows):
                rec = {**r["record"], "planner": r["planner"], "trial": i}
                f.write(json.dumps(rec) + "\n")
        trials, models, _ = load_calibration_trials([sealed])
    return trials, models


def contact_model_ranking(rows: list[dict], parameters: dict | None = None) -> dict:
    """AP and Spearman of a contact model's Q for hold against drop on ``rows``: the shipped
    model, or the grid point ``parameters`` of ``suctionkit calibrate``."""
    trials, models = load_sealed_trials(rows)
    q, _ = compute_qualities(trials, models, parameters or _shipped_parameters())
    return {
        **score(q, trials.success),
        "hold_rate": round(float(trials.success.mean()), 3),
        "note": "AP of a random ranking is the hold rate",
    }


def network_against_label(rows: list[dict], num_samples: int = 40) -> dict:
    """Per planner, object-mass bin and outcome: the quality the planner recorded (for
    ``gqcnn`` its network's prediction) against the shipped contact model's Q recomputed with
    ``num_samples`` samples (the label the network was trained to predict). Everything is read
    in the calibration trials' own row order (sorted by object), each row tagged with its
    planner."""
    trials, models = load_sealed_trials(rows)
    parameters = {**_shipped_parameters(), "num_samples": num_samples}
    label, _ = compute_qualities(trials, models, parameters)
    mass = np.array([models[o["key"]].mass_kg for o in trials.objects])[trials.object_index]
    dropped = ~trials.success
    out: dict = {}
    for planner, recorded in sorted(trials.reference.items()):
        mine = np.isfinite(recorded)
        table = {}
        for lo, hi in zip(MASS_BINS_KG[:-1], MASS_BINS_KG[1:]):
            for name, outcome in (("held", False), ("dropped", True)):
                k = mine & (mass >= lo) & (mass < hi) & (dropped == outcome)
                if k.any():
                    table[f"{lo:.1f}-{hi:.1f} kg {name}"] = {
                        "grasps": int(k.sum()),
                        "recorded_quality": round(float(recorded[k].mean()), 2),
                        "contact_model_q": round(float(label[k].mean()), 2),
                    }
        out[planner] = table
    return {"num_samples": num_samples, "by_planner": out}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "trials", nargs="+", help="trials.jsonl of evaluate runs; PATH=TAG tags its planners"
    )
    parser.add_argument("--classes", default="basic,typical", help="object classes to keep")
    parser.add_argument("--json", help="write the tables here")
    parser.add_argument(
        "--calibration",
        action="append",
        default=[],
        help="calibration.json whose best parameters are ranked as well (repeatable)",
    )
    args = parser.parse_args(argv)
    rows = read_sealed(args.trials, set(args.classes.split(",")))
    if not rows:
        print("no sealed grasp in the given trials", file=sys.stderr)
        return 2
    result = {
        "command": "python scripts/drops_by_mass.py " + " ".join(sys.argv[1:]),
        "classes": args.classes.split(","),
        "all_planners": tabulate(rows),
        "by_planner": {
            p: tabulate([r for r in rows if r["planner"] == p])
            for p in sorted({r["planner"] for r in rows})
        },
        "shipped_contact_model": contact_model_ranking(rows),
        "recorded_quality_against_label": network_against_label(rows),
        "calibrations": {
            path: {
                "parameters": (best := json.loads(Path(path).read_text())["best"]["parameters"]),
                **contact_model_ranking(rows, best),
            }
            for path in args.calibration
        },
    }
    print(json.dumps({k: v for k, v in result.items() if k != "by_planner"}, indent=1))
    for p, t in result["by_planner"].items():
        print(f"{p}: {t['drops']} drops of {t['sealed']} sealed; by mass", {
            k: v["drop_rate"] for k, v in t["drop_rate_by_mass"].items()
        }, "median offset", t["median_offset_mm"])  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
