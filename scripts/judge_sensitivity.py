"""How the evaluation's conclusions move with the judge's assumptions (``docs/judge.md``).

Runs the novel-object protocol on the first ``--max-objects`` objects of each bundled class with
a few planners, once with the default judge and once per changed assumption:

- lip conformance ``lip_conform_m``: 0.5 mm and 3 mm (default 1 mm);
- transport acceleration ``transport_accel_m_s2``: 1 and 5 m/s^2 (default 3);
- peel capacity: ``peel_factor`` and ``vacuum_pressure_pa`` halved, and doubled (the pressure
  capped at one atmosphere, 101.3 kPa, i.e. x1.45);
- execution noise: 0 and 2x the default.

Every run uses the same seed, so the same scenes and images; only the judge (or the execution
noise) changes. Prints a table of success per planner and class, writes it as JSON, and draws
one panel per class with one line per planner over the ranges::

    python scripts/judge_sensitivity.py --json docs/judge_sensitivity.json \
        --plot docs/judge_sensitivity.png
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from evaluation.config import EvaluationConfig, ExecutionNoise  # noqa: E402
from evaluation.runner import run_evaluation  # noqa: E402
from evaluation.sim import JudgeConfig  # noqa: E402

CLASSES = ("basic", "typical", "adversarial")


def variants() -> list[tuple[str, str, dict]]:
    """``(range, label, EvaluationConfig changes)``; the default first."""
    judge = JudgeConfig()
    tool = judge.tool

    def with_tool(**kw):
        return {"judge": judge.replace(tool=tool.replace(**kw))}

    return [
        ("default", "default", {}),
        ("lip conformance", "0.5 mm", with_tool(lip_conform_m=0.0005)),
        ("lip conformance", "3 mm", with_tool(lip_conform_m=0.003)),
        ("transport accel.", "1 m/s2", {"judge": judge.replace(transport_accel_m_s2=1.0)}),
        ("transport accel.", "5 m/s2", {"judge": judge.replace(transport_accel_m_s2=5.0)}),
        ("peel capacity", "x0.5", with_tool(peel_factor=0.5, vacuum_pressure_pa=35_000.0)),
        ("peel capacity", "x2 (1 atm)", with_tool(peel_factor=2.0, vacuum_pressure_pa=101_325.0)),
        ("execution noise", "0", {"execution_noise": ExecutionNoise().scaled(0.0)}),
        ("execution noise", "2x", {"execution_noise": ExecutionNoise().scaled(2.0)}),
    ]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--planners", default="centroid,planarity_centroid,robust_wrench_resistance"
    )
    parser.add_argument("--max-objects", type=int, default=8)
    parser.add_argument("--trials", type=int, default=2)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--plot", type=Path, default=None)
    args = parser.parse_args(argv)
    planner_names = tuple(args.planners.split(","))
    rows = []
    for group, label, changes in variants():
        config = EvaluationConfig(
            planners=planner_names, object_sets=CLASSES, trials=args.trials,
            max_objects=args.max_objects, **changes,
        )  # fmt: skip
        with tempfile.TemporaryDirectory() as out:
            records = run_evaluation(config, out, workers=args.workers)
        for p in planner_names:
            for c in CLASSES:
                group_records = [r for r in records if r["planner"] == p and r["class"] == c]
                n = len(group_records)
                reasons: dict[str, int] = {}
                for r in group_records:
                    reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
                rows.append({"range": group, "value": label, "planner": p, "class": c,
                             "trials": n, "success": sum(r["success"] for r in group_records)
                             / max(n, 1), "reasons": reasons})  # fmt: skip
        latest = {(r["planner"], r["class"]): r["success"] for r in rows[-3 * len(planner_names):]}
        summary = "  ".join(f"{p}/{c[:3]} {v:.2f}" for (p, c), v in latest.items())
        print(f"{group:17s} {label:11s} {summary}", flush=True)
    if args.json:
        args.json.write_text(json.dumps({"settings": vars(args) | {"json": str(args.json),
                                         "plot": str(args.plot)}, "rows": rows}, indent=1)
                             + "\n")  # fmt: skip
    if args.plot:
        plot(rows, planner_names, args.plot)
    return 0


def plot(rows, planner_names, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys((r["range"], r["value"]) for r in rows))
    fig, axes = plt.subplots(1, len(CLASSES), figsize=(13, 4.2), sharey=True)
    x = range(len(labels))
    for ax, c in zip(axes, CLASSES):
        for i, p in enumerate(planner_names):
            y = [next(r["success"] for r in rows if (r["range"], r["value"]) == lab
                      and r["planner"] == p and r["class"] == c) for lab in labels]  # fmt: skip
            ax.plot(x, y, "o-", color=plt.get_cmap("tab10")(i), label=p, ms=4)
        ax.set_xticks(list(x))
        ax.set_xticklabels([f"{g}\n{v}" if v != "default" else "default" for g, v in labels],
                           rotation=60, ha="right", fontsize=7)  # fmt: skip
        ax.set_title(c)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate")
    axes[-1].legend(fontsize=8, loc="upper right")
    fig.suptitle("success per planner and class as one judge assumption changes")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
