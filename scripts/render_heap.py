"""Render the documentation picture of a heap: the depth image with a planner's candidates and
its chosen grasp, and the segmentation the planner scored them on.

The heap is the first bin of the bin protocol's default run (``suctionkit evaluate --protocol bin
--object-sets basic,typical --objects-per-bin 6``, seed 0): the same objects, settled with the
same seed, seen by the same camera with the evaluation's sensor noise. Writes ``docs/heap.png``.

    python scripts/render_heap.py [--planner planarity_centroid] [--out docs/heap.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

DOCS = Path(__file__).resolve().parents[1] / "docs"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planner", default="planarity_centroid")
    parser.add_argument("--object-sets", default="basic,typical")
    parser.add_argument("--objects-per-bin", type=int, default=6)
    parser.add_argument("--bin", type=int, default=0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=DOCS / "heap.png")
    args = parser.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import planners
    from evaluation.backend import SimulationBackend
    from evaluation.config import EvaluationConfig
    from evaluation.protocols.bin import bin_name, choose_bin_objects
    from evaluation.runner import list_objects
    from evaluation.scenes import STREAM_CAMERA, STREAM_NOISE, STREAM_SETTLE, derive_rng
    from planners.pointcloud import compute_object_cloud

    config = EvaluationConfig(
        protocols=("bin",), object_sets=tuple(args.object_sets.split(",")),
        planners=(args.planner,), objects_per_bin=args.objects_per_bin, seed=args.seed,
    )  # fmt: skip
    backend = SimulationBackend.from_config(config)
    members = choose_bin_objects(config, list_objects(backend, config), args.bin)
    objects = [backend.load_object(s, n) for s, n, _ in members]
    name = bin_name(args.bin)
    poses = backend.sample_heap(objects, derive_rng(args.seed, name, 0, STREAM_SETTLE))
    depth, _ = backend.render_heap(
        objects, poses,
        derive_rng(args.seed, name, 0, STREAM_CAMERA), derive_rng(args.seed, name, 0, STREAM_NOISE),
    )  # fmt: skip
    planner = planners.create(args.planner)
    obs = backend.heap_observation(depth, objects, poses, planner)
    plan = planner.plan(obs, rng=0)
    cloud = compute_object_cloud(obs)
    segments = np.zeros(depth.shape, dtype=np.int32)
    segments[cloud.mask] = cloud.labels

    camera = obs.to_frame(plan.candidates, "camera")
    px = depth.intrinsics.project(camera.points)
    best = depth.intrinsics.project(obs.to_frame(plan.grasp, "camera").points)[0]
    d = np.where(depth.depth_m > 0, depth.depth_m, np.nan)
    fig, axes = plt.subplots(1, 2, figsize=(12.5, 4.9))
    ax = axes[0]
    ax.imshow(d, cmap="gray_r")
    order = np.argsort(plan.candidates.qualities)
    sc = ax.scatter(px[order, 0], px[order, 1], c=plan.candidates.qualities[order], s=9,
                    cmap="viridis", vmin=0, vmax=1)  # fmt: skip
    ax.scatter([best[0]], [best[1]], marker="*", s=260, c="red", edgecolors="white", lw=1.2)
    fig.colorbar(sc, ax=ax, fraction=0.035, label=f"{args.planner} quality")
    ax.set_title(f"{name}: {len(objects)} objects, {len(plan.candidates)} candidates, "
                 f"chosen (red star) q = {plan.quality:.2f}", fontsize=10)  # fmt: skip
    ax = axes[1]
    shown = np.where(segments > 0, segments, np.nan)
    ax.imshow(d, cmap="gray_r", alpha=0.5)
    ax.imshow(shown, cmap="tab10", interpolation="nearest", vmin=0.5, vmax=10.5)
    ax.scatter([best[0]], [best[1]], marker="*", s=260, c="red", edgecolors="white", lw=1.2)
    ax.set_title(f"segments ({int(segments.max())}); objects: "
                 + ", ".join(n for _, n, _ in members), fontsize=9)  # fmt: skip
    for a in axes:
        a.set_xticks([])
        a.set_yticks([])
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}: {len(plan.candidates)} candidates, quality {plan.quality:.3f}, "
          f"grasp {plan.grasp.points[0].round(3).tolist()}")  # fmt: skip


if __name__ == "__main__":
    main()
