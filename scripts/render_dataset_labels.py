"""Draw the grasps one dataset image sees, coloured by their label (docs/dataset_labels.png).

    python scripts/render_dataset_labels.py --objects /work/data/dexnet3-objects/train_s1

Uses generated training objects (never test objects): a bottle or mug and a Basic object, in
their most probable stable pose, 400 surface grasps, one image from the paper's camera model.
"""

from __future__ import annotations

import argparse

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from suctionkit.camera import CameraIntrinsics, sample_camera_poses  # noqa: E402
from suctionkit.dataset.generate import (  # noqa: E402
    DatasetConfig,
    compute_object_grasps,
    compute_pose_labels,
    compute_visible_grasps,
)
from suctionkit.geometry import invert_transform  # noqa: E402
from suctionkit.objects import load_object_folder  # noqa: E402
from suctionkit.render import render_depth  # noqa: E402
from suctionkit.scene import create_scene, sample_object_pose  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", required=True, help="a folder of generated training objects")
    parser.add_argument("--out", default="docs/dataset_labels.png")
    args = parser.parse_args()
    specs = list(load_object_folder(args.objects))
    picks = [s for s in specs if "bottle" in s.name or "mug" in s.name][:1]
    picks += [s for s in specs if s.object_class == "basic"][:1]
    config = DatasetConfig(grasps_per_object=400)
    intrinsics = CameraIntrinsics.primesense()
    fig, axes = plt.subplots(1, len(picks), figsize=(6 * len(picks), 5), squeeze=False)
    for ax, spec in zip(axes[0], picks):
        obj = spec.load()
        grasps = compute_object_grasps(obj, config)
        rwr, seal = compute_pose_labels(obj, grasps, 0, config)
        rng = np.random.default_rng(3)
        T_world_object = sample_object_pose(obj, rng, 0.1, pose_index=0)
        T_world_camera = sample_camera_poses(1, rng)[0]
        image = render_depth(
            create_scene(obj, T_world_object), intrinsics, T_world_camera, compute_normals=False
        )
        T_camera_object = invert_transform(T_world_camera) @ T_world_object
        keep, seen = compute_visible_grasps(grasps, T_camera_object, image, intrinsics, config)
        label = seal[keep] & (rwr[keep] > config.label_threshold)
        v, u = np.nonzero(image.mask)
        ax.imshow(image.depth_m, cmap="gray")
        ax.set_xlim(u.min() - 40, u.max() + 40)
        ax.set_ylim(v.max() + 40, v.min() - 40)
        ax.scatter(*seen.pixels[~label].T, c="r", s=8, label="negative")
        ax.scatter(*seen.pixels[label].T, c="lime", s=12, label="positive")
        ax.set_title(
            f"{spec.name}: {len(keep)} of {len(grasps)} grasps seen, {int(label.sum())} positive",
            fontsize=9,
        )
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
