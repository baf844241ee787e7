"""Apply the project's validation rule for choosing a network: compare candidates on runs of
``suctionkit evaluate`` on VALIDATION objects, from exact success counts.

The rule (declared before each run, docs/results/validation_*.json): a candidate replaces the
baseline only if its mean Basic + Typical success, averaged over the validation sets with equal
weights, is higher than the baseline's in the same sets, and its AP averaged over the sets is
not lower by more than ``--ap-tolerance`` points on any class. ``--min-gain POINTS`` asks for
a margin (a gain of at least POINTS, for rules that require more than the seed spread). Each
candidate is named with its runs, ``NAME=RUN[:PLANNER],RUN[:PLANNER],...`` (one run per
validation set, in the same order for every candidate; the planner defaults to ``gqcnn``); the
first is the baseline::

    python scripts/validation_choice.py \\
        lateral=results/val6-base-s2,results/val6-base-s3 \\
        cr48=results/val6-cr48-s2,results/val6-cr48-s3 --json choice.json

Runs on the bundled test objects are refused: the test set chooses nothing.

``--bootstrap N`` adds, for information only (the verdict is the rule's, from the counts), a
95 % interval of each candidate's mean Basic + Typical gain: the objects of every set and class
are resampled with replacement N times, the same draw for the baseline and the candidate (both
ran the same objects: a paired bootstrap over objects, from each run's ``trials.jsonl``), and
the share of draws whose gain reaches ``--min-gain`` is reported beside it.

``--score-classes typical`` scores other classes than Basic + Typical, for sets that hold only
some classes (the open-container sets of rule 15 are Typical only): the score is the mean of
those classes' success rates, its keys are named after them (``mean_typical``,
``typical_gain``; the default gives ``mean_basic_typical``), and AP is compared on every class
that all the runs hold.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

CLASSES = ("basic", "typical", "adversarial")
TEST_SETS = {"basic", "typical", "adversarial", "impossible", "pybullet-test"}


def load_run(spec: str) -> dict:
    """Per class ``(successes, trials, ap)`` of one planner in one run (``RUN[:PLANNER]``)."""
    run, _, planner = spec.partition(":")
    planner = planner or "gqcnn"
    path = Path(run) / "results.json"
    if not path.is_file():
        raise SystemExit(f"{spec}: {path} not found (a suctionkit evaluate output folder?)")
    results = json.loads(path.read_text())
    sets = set(results.get("config", {}).get("object_sets") or [])
    if sets & TEST_SETS:
        raise SystemExit(
            f"{spec}: the run is on the test object set(s) {sorted(sets & TEST_SETS)}; choose "
            "on validation objects only (suctionkit evaluate --objects data/val_sS)"
        )
    by_class = results["protocols"]["novel"]["by_class"]
    if planner not in by_class:
        raise SystemExit(f"{spec}: no planner {planner!r} in the run (it has {sorted(by_class)})")
    rows = by_class[planner]
    return {
        c: (rows[c]["success_rate"]["successes"], rows[c]["trials"], rows[c]["ap"])
        for c in CLASSES
        if c in rows
    }


def load_object_counts(spec: str) -> dict:
    """Per class, ``{object: (successes, trials)}`` of one planner in one run, from its
    ``trials.jsonl`` (novel protocol)."""
    run, _, planner = spec.partition(":")
    planner = planner or "gqcnn"
    path = Path(run) / "trials.jsonl"
    if not path.is_file():
        raise SystemExit(f"{spec}: {path} not found (--bootstrap needs the per-trial records)")
    counts = {c: {} for c in CLASSES}
    with path.open() as f:
        for line in f:
            if not line.strip():
                continue
            row = json.loads(line)
            if row.get("planner") != planner or row.get("protocol", "novel") != "novel":
                continue
            if row.get("class") not in counts:
                continue
            s, n = counts[row["class"]].get(row["object"], (0, 0))
            counts[row["class"]][row["object"]] = (s + bool(row["success"]), n + 1)
    return counts


def bootstrap_gain(
    base_specs: list[str],
    cand_specs: list[str],
    resamples: int,
    min_gain: float,
    seed: int = 0,
    score_classes: tuple[str, ...] = ("basic", "typical"),
) -> dict:
    """Paired bootstrap over objects of the candidate's mean score gain (points; the score is
    the mean success of ``score_classes``): the 95 % interval and the share of draws with a gain
    of at least ``min_gain`` (or above 0 when ``min_gain`` is 0)."""
    rng = np.random.default_rng(seed)
    gain = np.zeros(resamples)
    for base_spec, cand_spec in zip(base_specs, cand_specs):
        base, cand = load_object_counts(base_spec), load_object_counts(cand_spec)
        per_class = []
        for c in score_classes:
            if set(base[c]) != set(cand[c]) or not base[c]:
                raise SystemExit(
                    f"{base_spec} and {cand_spec}: not the same {c} objects; a paired "
                    "bootstrap needs both planners on the same validation set"
                )
            names = sorted(base[c])
            b = np.array([base[c][o] for o in names], dtype=np.float64)
            k = np.array([cand[c][o] for o in names], dtype=np.float64)
            draw = rng.integers(0, len(names), size=(resamples, len(names)))
            rate_b = b[draw, 0].sum(axis=1) / b[draw, 1].sum(axis=1)
            rate_k = k[draw, 0].sum(axis=1) / k[draw, 1].sum(axis=1)
            per_class.append(100.0 * (rate_k - rate_b))
        gain += sum(per_class) / len(per_class)
    gain /= len(base_specs)
    reached = gain >= min_gain if min_gain != 0 else gain > 0
    low, high = np.percentile(gain, [2.5, 97.5])
    return {
        "resamples": resamples,
        "seed": seed,
        "gain_ci95": [round(float(low), 2), round(float(high), 2)],
        "share_reaching_min_gain": round(float(reached.mean()), 4),
    }


def summarise(runs: list[dict], score_classes: tuple[str, ...] = ("basic", "typical")) -> dict:
    """The score (mean success of ``score_classes``) per set and its mean, mean Adversarial
    success where the runs hold Adversarial objects, and mean AP of every class all the runs
    hold, in percent. The score's keys are named after its classes (``mean_basic_typical``)."""

    def pct(row):
        return 100.0 * row[0] / row[1]

    for i, r in enumerate(runs):
        missing = [c for c in score_classes if c not in r]
        if missing:
            raise SystemExit(f"run {i + 1} has no {missing} objects to score (--score-classes)")
    label = "_".join(score_classes)
    held = [c for c in CLASSES if all(c in r for r in runs)]
    score = [sum(pct(r[c]) for c in score_classes) / len(score_classes) for r in runs]
    summary = {
        f"{label}_by_set": [round(v, 2) for v in score],
        f"mean_{label}": round(sum(score) / len(runs), 2),
    }
    if "adversarial" in held:
        summary["mean_adversarial"] = round(sum(pct(r["adversarial"]) for r in runs) / len(runs), 2)
    summary["mean_ap"] = {c: round(100.0 * sum(r[c][2] for r in runs) / len(runs), 2) for c in held}
    return summary


def choose(
    summaries: dict,
    ap_tolerance: float,
    min_gain: float = 0.0,
    score_classes: tuple[str, ...] = ("basic", "typical"),
) -> dict:
    """Each candidate against the first (the baseline): passes or not, and why. Without a
    margin (``min_gain`` 0) the candidate must be strictly higher; with one, at least that much
    higher; a negative margin is a non-inferiority rule (at most that much lower passes)."""
    label = "_".join(score_classes)
    names = list(summaries)
    base = summaries[names[0]]
    verdicts = {}
    for name in names[1:]:
        s = summaries[name]
        ap_drop = {c: round(base["mean_ap"][c] - s["mean_ap"][c], 2) for c in base["mean_ap"]}
        gain = round(s[f"mean_{label}"] - base[f"mean_{label}"], 2)
        higher = gain >= min_gain if min_gain != 0 else gain > 0
        ap_ok = all(d <= ap_tolerance for d in ap_drop.values())
        verdicts[name] = {
            "passes": bool(higher and ap_ok),
            f"{label}_gain": gain,
            "ap_drop": ap_drop,
        }
    return verdicts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("candidates", nargs="+", metavar="NAME=RUN[:PLANNER],...")
    parser.add_argument("--ap-tolerance", type=float, default=2.0, metavar="POINTS")
    parser.add_argument(
        "--min-gain",
        type=float,
        default=0.0,
        metavar="POINTS",
        help="the least mean score gain that passes (default 0: strictly higher)",
    )
    parser.add_argument(
        "--score-classes",
        default="basic,typical",
        metavar="A,B",
        help="the classes whose mean success is the score (default basic,typical)",
    )
    parser.add_argument(
        "--bootstrap",
        type=int,
        default=0,
        metavar="N",
        help="also a paired bootstrap over objects (N draws) of each gain (information only)",
    )
    parser.add_argument("--json", type=Path, help="write the summaries and verdicts here")
    args = parser.parse_args(argv)
    score_classes = tuple(c for c in args.score_classes.split(",") if c)
    if not score_classes or set(score_classes) - set(CLASSES):
        parser.error(f"--score-classes: classes among {','.join(CLASSES)}")
    label = "_".join(score_classes)

    runs, specs_of = {}, {}
    for item in args.candidates:
        name, sep, specs = item.partition("=")
        if not sep or not specs:
            parser.error(f"{item!r}: expected NAME=RUN[:PLANNER],RUN[:PLANNER],...")
        specs_of[name] = specs.split(",")
        runs[name] = [load_run(s) for s in specs_of[name]]
    counts = {len(v) for v in runs.values()}
    if len(counts) != 1:
        parser.error(f"every candidate needs the same number of runs (got {sorted(counts)})")
    if len(runs) < 2:
        parser.error("name a baseline and at least one candidate")
    summaries = {name: summarise(r, score_classes) for name, r in runs.items()}
    verdicts = choose(summaries, args.ap_tolerance, args.min_gain, score_classes)
    if args.bootstrap < 0:
        parser.error("--bootstrap: a number of draws >= 0")
    if args.bootstrap:
        first = next(iter(specs_of))
        for name in verdicts:
            verdicts[name]["bootstrap"] = bootstrap_gain(
                specs_of[first], specs_of[name], args.bootstrap, args.min_gain, 0, score_classes
            )

    short = "+".join(c[0].upper() for c in score_classes)  # B+T by default
    held = list(next(iter(summaries.values()))["mean_ap"])
    ap_head = "/".join(c[0].upper() for c in held)
    print(
        f"{'candidate':24s} {short + ' by set':32s} {'mean ' + short:>8s} {'adv':>6s}  AP {ap_head}"
    )
    for name, s in summaries.items():
        by_set = " ".join(f"{v:6.2f}" for v in s[f"{label}_by_set"])
        ap = " / ".join(f"{s['mean_ap'][c]:.1f}" for c in held)
        adversarial = f"{s['mean_adversarial']:6.2f}" if "mean_adversarial" in s else f"{'-':>6s}"
        print(f"{name:24s} {by_set:32s} {s[f'mean_{label}']:8.2f} {adversarial}  {ap}")
    baseline = next(iter(summaries))
    for name, v in verdicts.items():
        word = "passes" if v["passes"] else "fails"
        print(
            f"{name} {word} against {baseline}: {short} {v[f'{label}_gain']:+.2f}, AP drop "
            + " / ".join(f"{v['ap_drop'][c]:+.2f}" for c in held)
            + f" (tolerance {args.ap_tolerance:g}, least gain {args.min_gain:g})"
        )
        if "bootstrap" in v:
            b = v["bootstrap"]
            print(
                f"  paired bootstrap over objects ({b['resamples']} draws): {short} gain 95 % "
                f"[{b['gain_ci95'][0]:+.2f}, {b['gain_ci95'][1]:+.2f}], share of draws "
                f"reaching the least gain {b['share_reaching_min_gain']:.3f}"
            )
    if args.json is not None:
        args.json.write_text(
            json.dumps(
                {
                    "command": "python scripts/validation_choice.py "
                    + " ".join(sys.argv[1:] if argv is None else argv),
                    "baseline": baseline,
                    "score_classes": list(score_classes),
                    "min_gain": args.min_gain,
                    "ap_tolerance": args.ap_tolerance,
                    "summaries": summaries,
                    "verdicts": verdicts,
                },
                indent=1,
            )
            + "\n"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
