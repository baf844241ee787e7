"""Throughput of the contact model: seal, wrench resistance and robust wrench resistance.

Objects: the 10 x 10 x 5 cm box (12 faces), an icosphere of radius 4 cm with 5 subdivisions
(20,480 faces), and a 10 x 10 x 1 cm plate drilled with nine 3 mm holes (not convex, so sealed
grasps also cast the seal's hole lattice). 1,000 grasps are sampled uniformly on each surface
(head-on, inward normal).
Each timing is the best of ``--repeats`` runs (the CPU is shared; the best run is the least
disturbed one). The reference QP (clarabel, one solve per grasp) runs on a subsample and its
rate is extrapolated; the fast/QP ratio compares wrench-only rates on the same grasps.

Usage::

    python benchmarks/contact.py [--grasps 1000] [--samples 10] [--qp-grasps 200] [--repeats 7]

Prints a table and writes ``benchmarks/results/contact.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "contact.json"


def best_time(fn, repeats):
    """Best wall time and best process CPU time (all threads; less sensitive to other jobs on
    a shared machine) of ``repeats`` calls, and the last result."""
    times, cpus = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return min(times), min(cpus), out


def bench_object(name, obj, args):
    import open3d as o3d

    from suctionkit.contact import (
        compute_cup_rays,
        compute_robustness,
        compute_seal,
        compute_wrench_resistance,
        sample_surface_grasps,
    )
    from suctionkit.contact.seal import compute_cup_ray_array, is_hole_free
    from suctionkit.cup import SuctionCup
    from suctionkit.geometry import compute_frames

    cup = SuctionCup()
    rng = np.random.default_rng(0)
    grasps = sample_surface_grasps(obj, args.grasps, rng)
    n = len(grasps)
    _ = obj.raycasting_scene  # build the BVH outside the timings

    t_seal, _, seal = best_time(lambda: compute_seal(obj, grasps, cup, rng=rng), args.repeats)
    t_wrench, _, wrench = best_time(
        lambda: compute_wrench_resistance(obj, grasps, cup, seal=seal), args.repeats
    )
    t_robust, cpu_robust, robust = best_time(
        lambda: compute_robustness(obj, grasps, cup, args.samples, np.random.default_rng(1)),
        args.repeats,
    )
    # Embree's share: cast as many rays of the same pattern as the robust call casts.
    rows = args.samples + 1
    pts = np.repeat(grasps.points, rows, axis=0)
    app = np.repeat(grasps.approaches, rows, axis=0)
    frames = compute_frames(app, np.random.default_rng(3).uniform(0, 2 * np.pi, len(app)))
    ray_array, _ = compute_cup_ray_array(obj, pts, app, frames, cup)
    tensor = o3d.core.Tensor.from_numpy(ray_array.reshape(-1, 6))
    t_rays, _, _ = best_time(lambda: obj.raycasting_scene.cast_rays(tensor), args.repeats)
    sub = grasps[: args.qp_grasps]
    sub_seal = compute_seal(obj, sub, cup, rng=np.random.default_rng(2))
    t_qp, _, qp = best_time(
        lambda: compute_wrench_resistance(obj, sub, cup, seal=sub_seal, solver="qp"), 1
    )
    fast_sub = compute_wrench_resistance(obj, sub, cup, seal=sub_seal)
    agree = bool(np.array_equal(fast_sub.resisted, qp.resisted))
    qp_rate = len(sub) / t_qp
    rays = compute_cup_rays(cup).num_rays
    return {
        "object": name,
        "faces": int(obj.num_faces),
        "grasps": n,
        "samples_per_grasp": args.samples,
        "rays_per_sample": rays,
        "hole_lattice_rays": len(compute_cup_rays(cup).hole_homogeneous),
        "convex_skips_hole_lattice": bool(is_hole_free(obj)),
        "seal_grasps_per_s": n / t_seal,
        "wrench_grasps_per_s": n / t_wrench,
        "robust_grasps_per_s": n / t_robust,
        "robust_grasps_per_cpu_s": n / cpu_robust,
        "robust_rays_per_s": n * (args.samples + 1) * rays / t_robust,
        "embree_rays_per_s": n * (args.samples + 1) * rays / t_rays,
        "robust_time_in_cast_rays": t_rays / t_robust,
        "qp_grasps_per_s": qp_rate,
        "qp_subsample": len(sub),
        "fast_over_qp": (n / t_wrench) / qp_rate,
        "qp_fast_decisions_agree": agree,
        "sealed_fraction": float(seal.sealed.mean()),
        "resisted_fraction": float(wrench.resisted.mean()),
        "mean_robust_quality": float(robust.quality.mean()),
    }


def main(argv=None):
    import trimesh

    from suctionkit.mesh import create_box, create_object

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasps", type=int, default=1000)
    parser.add_argument("--samples", type=int, default=10)
    parser.add_argument("--qp-grasps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args(argv)

    plate = trimesh.creation.box((0.1, 0.1, 0.01))
    for x in (-0.03, 0.0, 0.03):
        for y in (-0.03, 0.0, 0.03):
            drill = trimesh.creation.cylinder(radius=0.0015, height=0.05, sections=32)
            drill.apply_translation((x, y, 0.0))
            plate = plate.difference(drill, engine="manifold")
    objects = {
        "box_10x10x5cm": create_box((0.1, 0.1, 0.05), mass_kg=1.0),
        "icosphere_r4cm_20k": create_object(
            trimesh.creation.icosphere(subdivisions=5, radius=0.04),
            mass_kg=1.0,
            compute_poses=False,
        ),
        # Not convex, so every grasp that passes the other seal tests also casts the hole
        # lattice (convex meshes cannot have holes and skip it).
        "plate_9_holes_3mm": create_object(plate, mass_kg=0.2, compute_poses=False),
    }
    rows = [bench_object(name, obj, args) for name, obj in objects.items()]

    cols = [
        ("object", "object", "{}"),
        ("faces", "faces", "{}"),
        ("rays/sample", "rays_per_sample", "{}"),
        ("seal g/s", "seal_grasps_per_s", "{:,.0f}"),
        ("wrench g/s", "wrench_grasps_per_s", "{:,.0f}"),
        (f"robust J={args.samples} g/s", "robust_grasps_per_s", "{:,.0f}"),
        ("robust g/CPU-s", "robust_grasps_per_cpu_s", "{:,.0f}"),
        ("robust Mrays/s", "robust_rays_per_s", "{:.2f}"),
        ("Embree Mrays/s", "embree_rays_per_s", "{:.2f}"),
        ("in cast_rays", "robust_time_in_cast_rays", "{:.0%}"),
        ("QP g/s", "qp_grasps_per_s", "{:,.0f}"),
        ("fast/QP", "fast_over_qp", "{:,.0f}x"),
        ("QP agrees", "qp_fast_decisions_agree", "{}"),
        ("sealed", "sealed_fraction", "{:.2f}"),
    ]
    table = [
        [fmt.format(r[key] / 1e6 if key.endswith("rays_per_s") else r[key]) for _, key, fmt in cols]
        for r in rows
    ]
    widths = [max(len(h), *(len(t[i]) for t in table)) for i, (h, _, _) in enumerate(cols)]
    print("  ".join(h.rjust(w) for (h, _, _), w in zip(cols, widths)))
    for t in table:
        print("  ".join(c.rjust(w) for c, w in zip(t, widths)))
    print(
        f"(QP rate measured on {args.qp_grasps} grasps and extrapolated; "
        f"best of {args.repeats} runs; load average {os.getloadavg()[0]:.1f} "
        f"on {os.cpu_count()} CPUs)"
    )

    args.output.parent.mkdir(parents=True, exist_ok=True)
    report = {
        "benchmark": "contact",
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average_1min": os.getloadavg()[0],
        },
        "settings": vars(args) | {"output": args.output.name},
        "results": rows,
    }
    args.output.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
