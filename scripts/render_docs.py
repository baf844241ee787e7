"""Render the documentation depth images: one noisy view per object class.

Each object (Basic, Typical, Adversarial) rests in a stable pose drawn by its probability, placed
uniformly on the table and seen from the paper's camera distribution (Appendix V) through the
Primesense preset, with the paper's Gamma and GP depth noise. Sampled image grasp candidates are
drawn on top. Writes ``docs/depth_<class>.png``.

    python scripts/render_docs.py [--seed 3]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

OBJECTS = {"basic": "cylinder_puck", "typical": "mug", "adversarial": "knurled_cylinder"}
DOCS = Path(__file__).resolve().parents[1] / "docs"


def render_class(object_class: str, name: str, rng: np.random.Generator, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from suctionkit.camera import CameraIntrinsics, sample_camera_poses
    from suctionkit.candidates import sample_image_grasps
    from suctionkit.noise import apply_depth_noise
    from suctionkit.objects import load_object_set
    from suctionkit.render import render_depth
    from suctionkit.scene import create_scene, sample_object_pose

    obj = load_object_set(object_class).load(name)
    cam = CameraIntrinsics.primesense()
    T_world_camera = sample_camera_poses(1, rng)[0]
    scene = create_scene(obj, sample_object_pose(obj, rng))
    clean = render_depth(scene, cam, T_world_camera, compute_normals=False)
    noisy = apply_depth_noise(clean, rng)
    grasps = sample_image_grasps(noisy, 60, rng)

    depth = noisy.depth_m
    obj_depth = depth[noisy.mask]
    lo, hi = float(obj_depth.min()) - 0.01, float(np.percentile(depth, 99)) + 0.005
    r = np.linalg.norm(T_world_camera[:3, 3])
    polar = np.degrees(np.arccos(T_world_camera[2, 3] / r))

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [1.35, 1]})
    im = axes[0].imshow(depth, cmap="viridis_r", vmin=lo, vmax=hi)
    axes[0].set_title(f"{object_class}: {name}  (camera r = {r:.2f} m, polar {polar:.1f} deg)")
    axes[0].set_xlabel("u (px)")
    axes[0].set_ylabel("v (px)")
    fig.colorbar(im, ax=axes[0], label="depth (m)", fraction=0.035)
    # Close-up of the object with the candidates' pixels and approach projections.
    rows, cols = np.flatnonzero(noisy.mask.any(1)), np.flatnonzero(noisy.mask.any(0))
    pad = 25
    v0, v1 = max(rows[0] - pad, 0), min(rows[-1] + pad, depth.shape[0])
    u0, u1 = max(cols[0] - pad, 0), min(cols[-1] + pad, depth.shape[1])
    axes[1].imshow(
        depth[v0:v1, u0:u1],
        cmap="viridis_r",
        vmin=lo,
        vmax=hi,
        extent=(u0 - 0.5, u1 - 0.5, v1 - 0.5, v0 - 0.5),
    )
    if len(grasps):
        tilt = np.degrees(np.arccos(np.clip(grasps.approaches[:, 2], -1, 1)))
        end = cam.project(grasps.points + 0.01 * grasps.approaches)
        for (u, v), (eu, ev) in zip(grasps.pixels, end):
            axes[1].plot([u, eu], [v, ev], color="white", lw=0.8)
        sc = axes[1].scatter(
            grasps.pixels[:, 0], grasps.pixels[:, 1], c=tilt, cmap="autumn", s=10, vmin=0, vmax=30
        )
        fig.colorbar(sc, ax=axes[1], label="approach tilt from optical axis (deg)", fraction=0.05)
    axes[1].set_title(f"{len(grasps)} image grasp candidates (1 cm approach stubs)")
    fig.tight_layout()
    path = out / f"depth_{object_class}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--out", type=Path, default=DOCS)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    for object_class, name in OBJECTS.items():
        print(render_class(object_class, name, rng, args.out))


if __name__ == "__main__":
    main()
