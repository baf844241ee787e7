"""Simulated trials per second per core of the judge alone (settle + execute), by object.

For each object: the VHACD decomposition is built once into a fresh cache (its cold time is
reported separately; later runs read the cache), then ``--trials`` trials each drop and settle
the object (``settle_object``) and execute a top-down grasp above its centre of mass
(``run_trial``). CPU time (``time.process_time``, this process only) is measured per stage.

    python benchmarks/evaluate_sim.py                  # 5 trials on 6 bundled objects
    python benchmarks/evaluate_sim.py --trials 20 --objects box_cube,mug

Prints a table and writes ``benchmarks/results/evaluate_sim.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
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
        "faces": int(obj.num_faces),
        "mass_kg": float(obj.mass_kg),
        "world_build_cold_s": build_s,
        "settle_ms": 1e3 * float(np.mean(settle_s)),
        "trial_ms": 1e3 * float(np.mean(trial_s)),
        "trials_per_s_per_core": float(1.0 / per_trial),
        "outcomes": reasons,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--objects", default=DEFAULT_OBJECTS)
    args = parser.parse_args()
    config = JudgeConfig()
    with tempfile.TemporaryDirectory() as cache:
        os.environ["SUCTIONKIT_CACHE"] = cache  # cold VHACD builds, timed honestly
        rows = [bench_object(n, args.trials, config) for n in args.objects.split(",")]
    header = (
        f"{'object':<14}{'faces':>7}{'cold build s':>14}{'settle ms':>11}{'trial ms':>10}"
        f"{'trials/s/core':>15}  outcomes"
    )
    print(header)
    print("-" * len(header))
    for r in rows:
        print(
            f"{r['object']:<14}{r['faces']:>7}{r['world_build_cold_s']:>14.2f}"
            f"{r['settle_ms']:>11.1f}{r['trial_ms']:>10.1f}{r['trials_per_s_per_core']:>15.1f}"
            f"  {r['outcomes']}"
        )
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(
        json.dumps(
            {
                "benchmark": "evaluate_sim",
                "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "machine": platform.platform(),
                "python": platform.python_version(),
                "trials_per_object": args.trials,
                "timing": "CPU seconds of this process (time.process_time)",
                "rows": rows,
            },
            indent=2,
        )
    )
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
