"""How the evaluation's conclusions move with the judge's assumptions (``docs/judge.md``).

Runs the novel-object protocol on the first ``--max-objects`` objects of each bundled class with
a few planners, once with the default judge and once per changed assumption, **one at a time**
(every other field keeps its default):

- peel capacity ``peel_factor`` (eta): x0.5 and x2 (default 1);
- vacuum ``vacuum_pressure_pa``: 50 and 90 kPa (default 70 kPa). It sets the lip's normal force
  ``p A`` (8.8 and 15.9 N, default 12.4 N) and so peel, shear and twist; the pull-off limit is
  ``min(p A, payload g)``, 8.8 N in all three;
- lip compliance ``lip_conform_m``: 0.15 and 0.6 mm (default 0.3 mm);
- bellow stiffness ``bellow_tilt_stiffness_nm_rad``: 0.03 and 0.3 N m/rad (default 0.1), and
  the rigid weld (``attachment="rigid"``) as the stiff extreme;
- transport acceleration ``transport_accel_m_s2``: 1 and 5 m/s^2 (default 3).

Every run uses the same seed, so the same scenes and images; only the judge changes. Prints a
table of success per planner and class, writes it as JSON, and draws one panel per class with
one line per planner over the ranges::

    python scripts/judge_sensitivity.py --workers 2 --max-objects 12 \
        --json docs/judge_sensitivity.json --plot docs/judge_sensitivity.png
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from evaluation.config import EvaluationConfig  # noqa: E402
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
        ("peel capacity", "x0.5", with_tool(peel_factor=0.5)),
        ("peel capacity", "x2", with_tool(peel_factor=2.0)),
        ("vacuum", "50 kPa", with_tool(vacuum_pressure_pa=50_000.0)),
        ("vacuum", "90 kPa", with_tool(vacuum_pressure_pa=90_000.0)),
        ("lip compliance", "0.15 mm", with_tool(lip_conform_m=0.00015)),
        ("lip compliance", "0.6 mm", with_tool(lip_conform_m=0.0006)),
        ("bellow stiffness", "0.03 N m/rad", with_tool(bellow_tilt_stiffness_nm_rad=0.03)),
        ("bellow stiffness", "0.3 N m/rad", with_tool(bellow_tilt_stiffness_nm_rad=0.3)),
        ("bellow stiffness", "rigid", {"judge": judge.replace(attachment="rigid")}),
        ("transport accel.", "1 m/s2", {"judge": judge.replace(transport_accel_m_s2=1.0)}),
        ("transport accel.", "5 m/s2", {"judge": judge.replace(transport_accel_m_s2=5.0)}),
    ]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--planners", default="centroid,planarity_centroid,robust_wrench_resistance"
    )
    parser.add_argument("--max-objects", type=int, default=12)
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
        latest = {(r["planner"], r["class"]): r["success"] for r in rows[-3 * len(planner_names) :]}
        summary = "  ".join(f"{p}/{c[:3]} {v:.2f}" for (p, c), v in latest.items())
        print(f"{group:17s} {label:11s} {summary}", flush=True)
    if args.json:
        command = "python scripts/judge_sensitivity.py " + " ".join(
            sys.argv[1:] if argv is None else argv
        )
        args.json.write_text(json.dumps({"command": command, "settings": vars(args) | {
                                         "json": str(args.json), "plot": str(args.plot)},
                                         "rows": rows}, indent=1) + "\n")  # fmt: skip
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
