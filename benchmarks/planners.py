"""Median planning time per grasp for every registered planner on 640 x 480 scenes.

Each scene is a bundled fixture object in a random resting pose on the table, seen from a camera
drawn from the paper's distribution (Primesense intrinsics, 0.5-0.7 m, up to 18 degrees off
vertical), with the paper's depth noise. Every planner plans on the same scenes; the first plan
per planner and scene is a warm-up and is not timed. The paper's learned policy took 3.0 s per
grasp on a desktop GPU.

    python benchmarks/planners.py [--objects box_cube,mug,ridged_block] [--repeats 5]

Prints a table and writes ``benchmarks/results/planners.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# This file is called planners.py: keep `import planners` from importing it instead of the
# package when it is run as a script (its folder is sys.path[0]).
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def load_fixture(name: str):
    from suctionkit.errors import ObjectSetError
    from suctionkit.objects import load_object_set

    bundled = load_object_set("all")
    try:
        spec = bundled.spec(name)
    except ObjectSetError as exc:
        raise SystemExit(str(exc)) from None
    return spec.load(), spec.object_class


def make_scene(obj, rng):
    import planners
    from suctionkit.camera import CameraIntrinsics, sample_camera_poses
    from suctionkit.noise import DepthNoise, apply_depth_noise
    from suctionkit.render import render_depth
    from suctionkit.scene import create_scene, sample_object_pose

    T_world_object = sample_object_pose(obj, rng)
    T_world_camera = sample_camera_poses(1, rng)[0]
    depth = render_depth(
        create_scene(obj, T_world_object), CameraIntrinsics.primesense(), T_world_camera
    )
    noisy = apply_depth_noise(depth, rng, DepthNoise(gamma_enabled=False))
    return planners.Observation(noisy, object_model=obj, T_world_object=T_world_object)


def main(argv=None) -> int:
    import planners

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", default="box_cube,mug,ridged_block")
    parser.add_argument("--scenes", type=int, default=2, help="scenes per object")
    parser.add_argument("--repeats", type=int, default=3, help="timed plans per scene")
    parser.add_argument("--planners", default="", help="comma-separated names (default: all)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/planners.json")
    args = parser.parse_args(argv)

    names = [n for n in args.planners.split(",") if n] or list(planners.available())
    rng = np.random.default_rng(args.seed)
    scenes = []
    for name in args.objects.split(","):
        obj, klass = load_fixture(name)
        for _ in range(args.scenes):
            scenes.append((name, klass, make_scene(obj, rng)))

    results = {}
    for pname in names:
        planner = planners.create(pname)
        times, counts, found = [], [], []
        for k, (_, _, obs) in enumerate(scenes):
            planner.plan(obs, rng=np.random.default_rng([args.seed, k, 999]))  # warm-up
            for r in range(args.repeats):
                t0 = time.perf_counter()
                plan = planner.plan(obs, rng=np.random.default_rng([args.seed, k, r]))
                times.append(time.perf_counter() - t0)
                counts.append(len(plan.candidates))
                found.append(not plan.is_empty)
        t = np.array(times)
        results[pname] = {
            "median_s": float(np.median(t)),
            "p90_s": float(np.quantile(t, 0.9)),
            "max_s": float(t.max()),
            "plans": len(t),
            "mean_candidates_scored": float(np.mean(counts)),
            "num_candidates_sampled": planner.get_params()["num_candidates"],
            "fraction_with_grasp": float(np.mean(found)),
            "requires_model": planner.requires_model,
        }

    header = (
        f"{'planner':<26} {'median ms':>9} {'p90 ms':>8} {'max ms':>8} {'scored':>7} {'grasp':>6}"
    )
    print(header)
    print("-" * len(header))
    for pname, r in results.items():
        print(
            f"{pname:<26} {1e3 * r['median_s']:9.1f} {1e3 * r['p90_s']:8.1f} "
            f"{1e3 * r['max_s']:8.1f} {r['mean_candidates_scored']:7.1f} "
            f"{r['fraction_with_grasp']:6.2f}"
        )
    print("(paper: the learned GQ-CNN policy took 3.0 s per grasp on a desktop GPU)")

    out = {
        "benchmark": "planners",
        "description": "planning time per grasp, 640x480 noisy depth, paper camera distribution",
        "objects": [{"name": n, "class": c} for n, c, _ in scenes[:: args.scenes]],
        "scenes_per_object": args.scenes,
        "repeats_per_scene": args.repeats,
        "seed": args.seed,
        "machine": {
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
            "load_average_1min_at_end": os.getloadavg()[0],
        },
        "results": results,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
