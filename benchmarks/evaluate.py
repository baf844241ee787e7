"""Simulated evaluation trials per second per core, end to end (settle, render, plan, judge).

Runs the novel-object protocol in one process (one core) on the first ``--objects`` objects of
each bundled set, one trial each, and times every stage of every trial; then runs the same trials
through ``evaluation.runner.run_evaluation`` (records, fsync per line) for the overall rate.

    python benchmarks/evaluate.py    # centroid, planarity_centroid, robust_wrench_resistance
    python benchmarks/evaluate.py --planners centroid --objects 5

Prints a table and writes ``benchmarks/results/evaluate.json``. A planner's trials/s counts its own
plan and judge time plus the scene (settle + render) it shares with the other planners.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

# `python benchmarks/evaluate.py` puts benchmarks/ first on sys.path, where benchmarks/planners.py
# would shadow the planners package.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import numpy as np  # noqa: E402

from evaluation.backend import SimulationBackend  # noqa: E402
from evaluation.config import EvaluationConfig  # noqa: E402
from evaluation.runner import list_objects, run_evaluation  # noqa: E402
from evaluation.scenes import (  # noqa: E402
    STREAM_CAMERA,
    STREAM_NOISE,
    STREAM_PLAN,
    STREAM_SETTLE,
    compute_stable_hash,
    derive_rng,
)

RESULTS = Path(__file__).resolve().parent / "results" / "evaluate.json"


def time_stages(backend, config: EvaluationConfig) -> dict:
    """Per-stage wall times (s) of every (object, planner) trial, timed one stage at a time."""
    scene_s, plan_s, judge_s = (
        [],
        {p: [] for p in config.planners},
        {p: [] for p in config.planners},
    )
    for set_name, members in list_objects(backend, config).items():
        for name, _ in members:
            obj = backend.load_object(set_name, name)
            t0 = time.perf_counter()
            T = backend.settle(obj, derive_rng(config.seed, name, 0, STREAM_SETTLE))
            t1 = time.perf_counter()
            depth, _ = backend.render(
                obj,
                T,
                derive_rng(config.seed, name, 0, STREAM_CAMERA),
                derive_rng(config.seed, name, 0, STREAM_NOISE),
            )
            t2 = time.perf_counter()
            scene_s.append((t1 - t0, t2 - t1))
            for p in config.planners:
                planner = backend.create_planner(p, {})
                obs = backend.observation(depth, obj, T, planner)
                rng = derive_rng(config.seed, name, 0, STREAM_PLAN, compute_stable_hash(p))
                t3 = time.perf_counter()
                plan = planner.plan(obs, rng)
                t4 = time.perf_counter()
                if len(plan.grasp):
                    backend.execute(obj, T, plan.grasp, np.random.default_rng(0))
                t5 = time.perf_counter()
                plan_s[p].append(t4 - t3)
                judge_s[p].append(t5 - t4)
    settle, render = np.array(scene_s).T
    rows = []
    for p in config.planners:
        per_trial = settle.mean() + render.mean() + np.mean(plan_s[p]) + np.mean(judge_s[p])
        rows.append(
            {
                "planner": p,
                "trials": len(plan_s[p]),
                "settle_s": float(settle.mean()),
                "render_s": float(render.mean()),
                "plan_s": float(np.mean(plan_s[p])),
                "judge_s": float(np.mean(judge_s[p])),
                "trials_per_s_per_core": float(1.0 / per_trial),
            }
        )
    shared = settle.mean() + render.mean()
    together = shared + sum(np.mean(plan_s[p]) + np.mean(judge_s[p]) for p in config.planners)
    return {
        "rows": rows,
        "all_planners_trials_per_s_per_core": float(len(config.planners) / together),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--planners", default="centroid,planarity_centroid,robust_wrench_resistance"
    )
    parser.add_argument("--objects", type=int, default=3, help="objects per bundled set")
    args = parser.parse_args()
    config = EvaluationConfig(
        planners=tuple(args.planners.split(",")), trials=1, max_objects=args.objects
    )
    backend = SimulationBackend.from_config(config)
    # Warm-up outside the timings: imports, object loading and collision-shape caches.
    for set_name, members in list_objects(backend, config).items():
        for name, _ in members:
            backend.load_object(set_name, name)
    stages = time_stages(backend, config)

    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        records = run_evaluation(config, tmp, backend=backend)
        runner_s = time.perf_counter() - start

    header = f"{'planner':26s} {'trials':>6s} {'settle s':>9s} {'render s':>9s} {'plan s':>8s}"
    header += f" {'judge s':>8s} {'trials/s/core':>14s}"
    print(header)
    print("-" * len(header))
    for r in stages["rows"]:
        print(
            f"{r['planner']:26s} {r['trials']:6d} {r['settle_s']:9.3f} {r['render_s']:9.3f} "
            f"{r['plan_s']:8.3f} {r['judge_s']:8.3f} {r['trials_per_s_per_core']:14.2f}"
        )
    rate = len(records) / runner_s
    print(
        f"\nall {len(config.planners)} planners sharing each scene: "
        f"{stages['all_planners_trials_per_s_per_core']:.2f} trials/s/core (stage timings); "
        f"run_evaluation: {len(records)} trials in {runner_s:.1f} s = {rate:.2f} trials/s/core"
    )
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    out = {
        "benchmark": "evaluate",
        "description": __doc__.splitlines()[0],
        "config": config.to_dict(),
        "machine": {"python": platform.python_version(), "processor": platform.processor()},
        **stages,
        "run_evaluation": {"trials": len(records), "wall_s": runner_s, "trials_per_s": rate},
    }
    RESULTS.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
