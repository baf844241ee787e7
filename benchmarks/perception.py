"""Perception throughput: noisy renders, image grasp candidates and thumbnails per second.

Scenes are one bundled fixture object per class (Basic, Typical, Adversarial) in a random
resting pose on the table, seen from the paper's camera distribution (Appendix V) through the
Primesense preset. Each figure is the median over repeats (best in brackets); the CPU is shared,
so expect spread. Writes ``benchmarks/results/perception.json``.

    python benchmarks/perception.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from suctionkit.camera import CameraIntrinsics, sample_camera_poses
from suctionkit.candidates import sample_image_grasps
from suctionkit.noise import apply_depth_noise
from suctionkit.objects import OBJECT_CLASSES, load_object_set
from suctionkit.render import render_depth
from suctionkit.scene import create_scene, sample_object_pose
from suctionkit.thumbnail import compute_pose_features, compute_thumbnails

RESULTS = Path(__file__).resolve().parent / "results" / "perception.json"


def measure(cases, repeats: int) -> list[tuple[float, float]]:
    """(median, best) items per second of each case ``(name, unit, fn, count)``.

    Repeats are interleaved across cases, so that load from other processes on the shared CPU
    affects every case alike.
    """
    for _, _, fn, _ in cases:
        fn()  # warm caches (ray-casting structures, ray tables, lru caches)
    times = np.zeros((repeats, len(cases)))
    for r in range(repeats):
        for k, (_, _, fn, _) in enumerate(cases):
            t0 = time.perf_counter()
            fn()
            times[r, k] = time.perf_counter() - t0
    counts = np.array([c[3] for c in cases], dtype=float)
    return [(float(n / np.median(t)), float(n / t.min())) for n, t in zip(counts, times.T)]


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args(argv)
    repeats = 3 if args.quick else 7
    rng = np.random.default_rng(0)
    cam = CameraIntrinsics.primesense()

    objects = []
    for cls in OBJECT_CLASSES:
        objset = load_object_set(cls)
        objects.append(objset.load(objset.names[0]))
    scenes = [create_scene(o, sample_object_pose(o, rng)) for o in objects]
    for s in scenes:
        _ = s.raycasting_scene  # build once, as a dataset generator reusing a scene would
    n_render = 20
    cams = sample_camera_poses(n_render, rng)

    def noisy_renders(normals: bool):
        def run():
            for i, T in enumerate(cams):
                clean = render_depth(scenes[i % 3], cam, T, compute_normals=normals)
                apply_depth_noise(clean, rng)

        return run

    def renders_new_scene():
        for i, T in enumerate(cams[:6]):
            obj = objects[i % 3]
            scene = create_scene(obj, sample_object_pose(obj, rng))
            apply_depth_noise(render_depth(scene, cam, T, compute_normals=False), rng)

    def clean_renders():
        for i, T in enumerate(cams):
            render_depth(scenes[i % 3], cam, T, compute_normals=False)

    clean_images = [render_depth(s, cam, T, compute_normals=False) for s, T in zip(scenes, cams)]

    def noise_only():
        for i in range(n_render):
            apply_depth_noise(clean_images[i % 3], rng)

    noisy = [apply_depth_noise(render_depth(s, cam, T), rng) for s, T in zip(scenes, cams)]
    n_cand = 1000

    def candidates():
        for im in noisy:
            sample_image_grasps(im, n_cand, rng)

    grasps = sample_image_grasps(noisy[1], 2000, rng)
    n_thumb = 50_000
    batch = grasps[np.arange(n_thumb) % len(grasps)]

    buffer = np.zeros((n_thumb, 32, 32), dtype=np.float32)

    def thumbnails():
        compute_thumbnails(noisy[1], batch, out=buffer)
        compute_pose_features(batch)

    def thumbnails_fresh():
        compute_thumbnails(noisy[1], batch)

    cases = [
        ("noisy renders (640x480, no normals)", "renders/s", noisy_renders(False), n_render),
        ("noisy renders (with normals)", "renders/s", noisy_renders(True), n_render),
        ("clean renders (no noise, no normals)", "renders/s", clean_renders, n_render),
        ("depth noise only (Gamma + GP)", "images/s", noise_only, n_render),
        ("noisy renders, new scene each (BVH build)", "renders/s", renders_new_scene, 6),
        ("image grasp candidates (estimated normals)", "grasps/s", candidates, 3 * n_cand),
        ("thumbnails 96->32 + pose features (batch 50k)", "thumbs/s", thumbnails, n_thumb),
        ("thumbnails, fresh 200 MB output each call", "thumbs/s", thumbnails_fresh, n_thumb),
    ]
    rows = [
        (name, unit, *stats) for (name, unit, _, _), stats in zip(cases, measure(cases, repeats))
    ]
    width = max(len(r[0]) for r in rows)
    print(f"{'measurement':<{width}}  {'unit':<10} {'median':>10} {'best':>10}")
    for name, unit, med, best in rows:
        print(f"{name:<{width}}  {unit:<10} {med:>10.1f} {best:>10.1f}")
    result = {
        "benchmark": "perception",
        "objects": [o.name for o in objects],
        "intrinsics": cam.to_dict(),
        "repeats": repeats,
        "cpu_count": os.cpu_count(),
        "load_average_1_5_15min": list(os.getloadavg()),
        "platform": platform.platform(),
        "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "targets": {"noisy renders (640x480, no normals)": 60.0, "thumbnails": 50_000.0},
        "rows": [{"name": n, "unit": u, "median": m, "best": b} for n, u, m, b in rows],
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {RESULTS}")
    return result


if __name__ == "__main__":
    main()
