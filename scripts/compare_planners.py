"""How far apart are two planners? A paired bootstrap over objects of the differences in success
and in AP, from the per-trial records of ``suctionkit evaluate`` runs.

Each side is ``RUN[:PLANNER],RUN[:PLANNER],...``: one run per object set, the same sets in the
same order on both sides (the planner defaults to ``gqcnn``). The two sides may be two planners
of one run or two runs of the same objects. Per class, the figures are the mean over the sets of
each set's success rate and AP (as ``suctionkit evaluate`` computes AP: every trial's recorded
quality against its outcome, no grasp scored 0), and the score is the mean success of
``--score-classes`` (Basic + Typical by default). The bootstrap redraws, in every set and class,
the objects with replacement, the same draw for both sides, and recomputes every figure on the
drawn objects' trials::

    python scripts/compare_planners.py results/test9:gqcnn results/test9:planarity_centroid \\
        --bootstrap 2000 --json comparison.json

It reports and chooses nothing, so runs of the test set are allowed: it says how much of a
difference the trials can resolve, and ``share_all`` is the share of draws in which the first
side's score is at least the second's and its AP at least the second's on every class, the
shape of issue 16's must-show. Choosing between networks stays with
``scripts/validation_choice.py``, which refuses test-set runs.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from evaluation.metrics import compute_average_precision  # noqa: E402
from evaluation.records import RunError, load_trial_records  # noqa: E402

CLASSES = ("basic", "typical", "adversarial")


def load_trials(spec: str, protocol: str = "novel") -> dict:
    """``{class: {object: (qualities, successes)}}`` of one planner in one run (``RUN[:PLANNER]``);
    a no-grasp trial's quality is NaN."""
    run, _, planner = spec.partition(":")
    planner = planner or "gqcnn"
    path = Path(run) / "trials.jsonl"
    if not path.is_file():
        raise SystemExit(f"{spec}: {path} not found (a suctionkit evaluate output folder?)")
    rows: dict = {}
    planners = set()
    try:
        records = load_trial_records(path)
    except RunError as err:
        raise SystemExit(f"{spec}: {err}") from None
    for record in records:
        if record.get("protocol") != protocol:
            continue
        planners.add(record.get("planner"))
        if record.get("planner") != planner or record.get("class") not in CLASSES:
            continue
        q, s = rows.setdefault(record["class"], {}).setdefault(record["object"], ([], []))
        quality = record.get("quality")
        q.append(math.nan if quality is None else float(quality))
        s.append(bool(record["success"]))
    if not rows:
        raise SystemExit(
            f"{spec}: no {protocol} trials of planner {planner!r} in {path} "
            f"(planners there: {sorted(p for p in planners if p)})"
        )
    return {
        c: {o: (np.array(q), np.array(s)) for o, (q, s) in objects.items()}
        for c, objects in rows.items()
    }


def _figures(objects: dict, names: list[str], draw: np.ndarray) -> tuple[float, float]:
    """Success rate and AP of the trials of ``names[draw]`` (objects repeated as drawn)."""
    q = np.concatenate([objects[names[i]][0] for i in draw])
    s = np.concatenate([objects[names[i]][1] for i in draw])
    return float(s.mean()), compute_average_precision(q, s)


def compare(
    specs_a: list[str],
    specs_b: list[str],
    resamples: int = 0,
    seed: int = 0,
    score_classes: tuple[str, ...] = ("basic", "typical"),
    protocol: str = "novel",
) -> dict:
    """Observed figures of both sides and, with ``resamples``, the bootstrap of their
    differences (first side minus second, in points)."""
    if len(specs_a) != len(specs_b):
        raise SystemExit(
            f"{len(specs_a)} runs against {len(specs_b)}: give one run per object set on both "
            "sides, in the same order"
        )
    sets = []
    for a, b in zip(specs_a, specs_b):
        ta, tb = load_trials(a, protocol), load_trials(b, protocol)
        if set(ta) != set(tb):
            raise SystemExit(
                f"{a} and {b}: not the same classes ({sorted(ta)} against {sorted(tb)})"
            )
        for c in ta:
            if set(ta[c]) != set(tb[c]):
                raise SystemExit(
                    f"{a} and {b}: not the same {c} objects; a paired comparison needs both "
                    "sides on the same objects"
                )
        sets.append((ta, tb))
    classes = [c for c in CLASSES if all(c in ta for ta, _ in sets)]
    names = [{c: sorted(ta[c]) for c in classes} for ta, _ in sets]
    missing = [c for c in score_classes if c not in classes]
    if missing:
        raise SystemExit(
            f"--score-classes {','.join(missing)}: not in every run (runs hold {classes})"
        )

    def figures(draws) -> dict:
        """Per side and class, the mean over sets of success (%) and AP (points)."""
        out = {side: {c: [0.0, 0.0] for c in classes} for side in (0, 1)}
        for (ta, tb), set_names, set_draws in zip(sets, names, draws):
            for c in classes:
                draw = set_draws[c] if set_draws is not None else np.arange(len(set_names[c]))
                for side, trials in ((0, ta), (1, tb)):
                    rate, ap = _figures(trials[c], set_names[c], draw)
                    out[side][c][0] += 100.0 * rate / len(sets)
                    out[side][c][1] += 100.0 * ap / len(sets)
        return out

    def summary(side: dict) -> dict:
        return {
            "score": float(np.mean([side[c][0] for c in score_classes])),
            "success_pct": {c: side[c][0] for c in classes},
            "ap": {c: side[c][1] for c in classes},
        }

    observed = figures([None] * len(sets))
    a, b = summary(observed[0]), summary(observed[1])
    result = {
        "first": list(specs_a),
        "second": list(specs_b),
        "protocol": protocol,
        "score_classes": list(score_classes),
        "objects": {c: sum(len(ta[c]) for ta, _ in sets) for c in classes},
        "observed": {
            "first": _rounded(a),
            "second": _rounded(b),
            "difference": _rounded(_difference(a, b, classes)),
        },
    }
    if resamples:
        rng = np.random.default_rng(seed)
        diffs = []
        for _ in range(resamples):
            draws = [
                {c: rng.integers(0, len(ta[c]), size=len(ta[c])) for c in classes} for ta, _ in sets
            ]
            f = figures(draws)
            diffs.append(_difference(summary(f[0]), summary(f[1]), classes))
        result["bootstrap"] = _bootstrap_summary(diffs, classes, resamples, seed)
    return result


def _difference(a: dict, b: dict, classes) -> dict:
    return {
        "score": a["score"] - b["score"],
        "success_pct": {c: a["success_pct"][c] - b["success_pct"][c] for c in classes},
        "ap": {c: a["ap"][c] - b["ap"][c] for c in classes},
    }


def _rounded(row: dict) -> dict:
    return {
        "score": round(row["score"], 2),
        "success_pct": {c: round(v, 2) for c, v in row["success_pct"].items()},
        "ap": {c: round(v, 2) for c, v in row["ap"].items()},
    }


def _bootstrap_summary(diffs: list[dict], classes, resamples: int, seed: int) -> dict:
    def ci(values) -> list[float]:
        low, high = np.percentile(values, [2.5, 97.5])
        return [round(float(low), 2), round(float(high), 2)]

    score = np.array([d["score"] for d in diffs])
    ap = {c: np.array([d["ap"][c] for d in diffs]) for c in classes}
    success = {c: np.array([d["success_pct"][c] for d in diffs]) for c in classes}
    both = (score >= 0) & np.all([ap[c] >= 0 for c in classes], axis=0)
    return {
        "resamples": resamples,
        "seed": seed,
        "score_ci95": ci(score),
        "success_ci95": {c: ci(success[c]) for c in classes},
        "ap_ci95": {c: ci(ap[c]) for c in classes},
        "share_score_at_least": round(float((score >= 0).mean()), 4),
        "share_ap_at_least": {c: round(float((ap[c] >= 0).mean()), 4) for c in classes},
        "share_all": round(float(both.mean()), 4),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("first", help="RUN[:PLANNER],... (one run per object set)")
    parser.add_argument("second", help="RUN[:PLANNER],... (the same sets, in the same order)")
    parser.add_argument("--bootstrap", type=int, default=2000, help="draws (0: observed only)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--protocol", default="novel")
    parser.add_argument("--score-classes", default="basic,typical")
    parser.add_argument("--json", type=Path, help="write the comparison here")
    args = parser.parse_args(argv)
    if args.bootstrap < 0:
        parser.error("--bootstrap: a number of draws >= 0")
    score_classes = tuple(c for c in args.score_classes.split(",") if c)
    unknown = [c for c in score_classes if c not in CLASSES]
    if unknown or not score_classes:
        parser.error(f"--score-classes {args.score_classes!r}: give some of {', '.join(CLASSES)}")
    result = compare(
        args.first.split(","), args.second.split(","), args.bootstrap, args.seed, score_classes,
        args.protocol,
    )  # fmt: skip
    result = {
        "command": "python scripts/compare_planners.py "
        + shlex.join(sys.argv[1:] if argv is None else argv),
        **result,
    }
    obs, classes = result["observed"], list(result["observed"]["difference"]["ap"])
    print(
        f"{'':12s}{'score':>8s}  "
        + "  ".join(f"{c[:5]:>11s}" for c in classes)
        + "   (success % / AP)"
    )
    for name in ("first", "second", "difference"):
        row = obs[name]
        cells = "  ".join(f"{row['success_pct'][c]:5.1f}/{row['ap'][c]:5.1f}" for c in classes)
        print(f"{name:12s}{row['score']:8.2f}  {cells}")
    if "bootstrap" in result:
        b = result["bootstrap"]
        print(
            f"paired bootstrap over objects ({b['resamples']} draws), 95 %: score "
            f"{b['score_ci95']}; AP "
            + ", ".join(f"{c} {b['ap_ci95'][c]}" for c in classes)
            + f"; share of draws with the first side at least as good in score and every AP: "
            f"{b['share_all']}"
        )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
