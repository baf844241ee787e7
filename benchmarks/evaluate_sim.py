"""Simulated trials per second per core of the judge alone (settle + execute), by object.

For each object: the VHACD decomposition is built once into a fresh cache (its cold time is
reported separately; later runs read the cache), then ``--trials`` trials each drop and settle
the object (``settle_object``) and execute a top-down grasp above its centre of mass
(``run_trial``). CPU time (``time.process_time``, this process only) is measured per stage.

    python benchmarks/evaluate_sim.py                  # 5 trials on 6 bundled objects
    python benchmarks/evaluate_sim.py --trials 20 --objects box_cube,mug

Each object is judged with every ``--attachments`` (default: the compliant ``bellows`` and
the ``rigid`` weld that preceded it) on the same poses and grasps in one run, so their trial
times compare as a ratio on the same machine and load. ``--baseline-rev REV`` also runs this
benchmark as it was at git revision ``REV`` (a temporary worktree, its own code, right after
this one) and prints each object's trial time against it: the judge before and after a change,
in one run::

    python benchmarks/evaluate_sim.py --baseline-rev a74f49d

Prints a table and writes ``benchmarks/results/evaluate_sim.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from evaluation.sim import JudgeConfig, SimWorld, run_trial, settle_object
from suctionkit.grasp import SuctionGrasps
from suctionkit.objects import load_named_object

RESULTS = Path(__file__).resolve().parent / "results" / "evaluate_sim.json"
DEFAULT_OBJECTS = "box_cube,bar_flat,mug,bracket_l,heat_sink,sphere_17mm"


def top_down_grasp(obj, T_world_object, world: SimWorld) -> SuctionGrasps:
    """A vertical grasp on the highest surface point above the centre of mass."""
    com = T_world_object[:3, :3] @ obj.center_of_mass + T_world_object[:3, 3]
    fraction, _ = world.cast_rays(com[None] + [0.0, 0.0, 1.0], com[None] - [0.0, 0.0, 1.0])
    z = 1.0 + com[2] - 2.0 * fraction[0] if np.isfinite(fraction[0]) else com[2]
    return SuctionGrasps.from_arrays([[com[0], com[1], z]], [[0.0, 0.0, -1.0]], frame="world")


def bench_object(name: str, trials: int, config: JudgeConfig) -> dict:
    """Time ``trials`` settle-and-execute trials of one object with one judge config."""
    obj = load_named_object(name)
    t0 = time.process_time()
    SimWorld(obj, config.world).close()  # builds the VHACD cache entry (cold)
    build_s = time.process_time() - t0
    settle_s, trial_s, reasons = [], [], {}
    for i in range(trials):
        rng = np.random.default_rng(i)
        t0 = time.process_time()
        T = settle_object(obj, rng, config.world)
        t1 = time.process_time()
        with SimWorld(obj, config.world) as world:
            world.set_object_pose(T)
            grasp = top_down_grasp(obj, T, world)
        t2 = time.process_time()
        outcome = run_trial(obj, T, grasp, config)
        t3 = time.process_time()
        settle_s.append(t1 - t0)
        trial_s.append(t3 - t2)
        reasons[outcome.reason] = reasons.get(outcome.reason, 0) + 1
    per_trial = np.mean(settle_s) + np.mean(trial_s)
    return {
        "object": name,
        "attachment": config.attachment,
        "faces": int(obj.num_faces),
        "mass_kg": float(obj.mass_kg),
        "world_build_cold_s": build_s,
        "settle_ms": 1e3 * float(np.mean(settle_s)),
        "trial_ms": 1e3 * float(np.mean(trial_s)),
        "trials_per_s_per_core": float(1.0 / per_trial),
        "outcomes": reasons,
    }


def run_baseline(rev: str, trials: int, objects: str) -> dict:
    """Run this benchmark as it was at git revision ``rev``, in a temporary worktree."""
    import subprocess

    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "baseline"
        subprocess.run(
            ["git", "-C", str(root), "worktree", "add", "--detach", str(tree), rev],
            check=True,
            capture_output=True,
        )
        try:
            env = {**os.environ, "PYTHONPATH": str(tree)}
            subprocess.run(
                [sys.executable, "benchmarks/evaluate_sim.py", "--trials", str(trials),
                 "--objects", objects],
                cwd=tree, env=env, check=True, capture_output=True,
            )  # fmt: skip
            result = json.loads((tree / "benchmarks/results/evaluate_sim.json").read_text())
        finally:
            subprocess.run(
                ["git", "-C", str(root), "worktree", "remove", "--force", str(tree)],
                check=False,
                capture_output=True,
            )
    return {"revision": rev, "rows": result["rows"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--objects", default=DEFAULT_OBJECTS)
    parser.add_argument("--attachments", default="bellows,rigid")
    parser.add_argument("--baseline-rev", default=None)
    args = parser.parse_args()
    attachments = args.attachments.split(",")
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        os.environ["SUCTIONKIT_CACHE"] = cache  # cold VHACD builds, timed honestly
        for n in args.objects.split(","):
            for attachment in attachments:
                rows.append(bench_object(n, args.trials, JudgeConfig(attachment=attachment)))
    header = (
        f"{'object':<14}{'attachment':>11}{'faces':>7}{'cold build s':>14}{'settle ms':>11}"
        f"{'trial ms':>10}{'trials/s/core':>15}  outcomes"
    )
    print(header)
    print("-" * len(header))
    for r in rows:
        print(
            f"{r['object']:<14}{r['attachment']:>11}{r['faces']:>7}"
            f"{r['world_build_cold_s']:>14.2f}{r['settle_ms']:>11.1f}{r['trial_ms']:>10.1f}"
            f"{r['trials_per_s_per_core']:>15.1f}  {r['outcomes']}"
        )
    ratios = {}
    if len(attachments) > 1:
        base, other = attachments[0], attachments[1]
        for n in args.objects.split(","):
            a = next(r for r in rows if r["object"] == n and r["attachment"] == base)
            b = next(r for r in rows if r["object"] == n and r["attachment"] == other)
            ratios[n] = a["trial_ms"] / b["trial_ms"]
        total = sum(r["trial_ms"] for r in rows if r["attachment"] == base) / sum(
            r["trial_ms"] for r in rows if r["attachment"] == other
        )
        print(
            f"trial time {base} / {other}: "
            + ", ".join(f"{n} {v:.2f}" for n, v in ratios.items())
            + f"; all objects {total:.2f}"
        )
        ratios["all"] = total
    baseline = None
    if args.baseline_rev:
        baseline = run_baseline(args.baseline_rev, args.trials, args.objects)
        first = attachments[0]
        print(f"\ntrial ms: {first} here against revision {args.baseline_rev} (ratio < 1: faster)")
        for n in args.objects.split(","):
            a = next(r for r in rows if r["object"] == n and r["attachment"] == first)
            b = next(r for r in baseline["rows"] if r["object"] == n)
            ratio = a["trial_ms"] / b["trial_ms"]
            print(f"{n:<14}{a['trial_ms']:>8.1f}{b['trial_ms']:>8.1f}{ratio:>7.2f}")
        here = sum(r["trial_ms"] for r in rows if r["attachment"] == first)
        there = sum(r["trial_ms"] for r in baseline["rows"])
        print(f"all objects: {here / there:.2f}")
        baseline["ratio_all"] = here / there
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(
        json.dumps(
            {
                "benchmark": "evaluate_sim",
                "command": "python benchmarks/evaluate_sim.py "
                f"--trials {args.trials} --objects {args.objects} "
                f"--attachments {args.attachments}"
                + (f" --baseline-rev {args.baseline_rev}" if args.baseline_rev else ""),
                "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "machine": platform.platform(),
                "python": platform.python_version(),
                "trials_per_object": args.trials,
                "timing": "CPU seconds of this process (time.process_time)",
                "trial_ms_ratio": ratios,
                "rows": rows,
                "baseline": baseline,
            },
            indent=2,
        )
    )
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
