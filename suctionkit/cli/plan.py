"""``suctionkit plan``: plan a suction grasp on a depth image and print it as JSON.

Example::

    suctionkit plan --planner planarity_centroid --depth depth.npy --intrinsics camera.json \\
        --camera-pose T_world_camera.json --top 5 --out plan.json

The JSON holds the chosen grasp and the ``--top`` best candidates, each with its quality, pixel,
and point/approach in the camera frame and (when the camera pose is given) the world frame.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from suctionkit.cli.objectargs import add_repair_argument

    parser.add_argument(
        "--planner", required=True, help="registered name (see `suctionkit planners`)"
    )
    parser.add_argument(
        "--depth", required=True, type=Path, help="depth image (.npy, .png mm, .tif)"
    )
    parser.add_argument(
        "--intrinsics", required=True, type=Path, help="camera intrinsics JSON (CameraIntrinsics)"
    )
    parser.add_argument(
        "--camera-pose",
        type=Path,
        help="T_world_camera as a 4x4 JSON list (or {'T_world_camera': ...}) or .npy",
    )
    parser.add_argument(
        "--mask", type=Path, help="object mask (.npy bool or .png, nonzero = object)"
    )
    parser.add_argument("--mesh", type=Path, help="object mesh, for known-model planners")
    parser.add_argument("--pose", type=Path, help="T_world_object (4x4 JSON or .npy), with --mesh")
    parser.add_argument("--mesh-scale", type=float, default=1.0, help="scale mesh units to metres")
    add_repair_argument(parser)
    parser.add_argument("--num-candidates", type=int, help="candidates to sample and score")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--top", type=int, default=5, help="best candidates to report (default 5)")
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="planner hyperparameter (VALUE parsed as JSON, else a string); repeatable",
    )
    parser.add_argument("--out", type=Path, help="also write the JSON here")


def load_transform(path: Path, key: str) -> np.ndarray:
    """A 4x4 transform from ``.npy`` or JSON (a nested list, or a dict holding it under ``key``,
    ``"matrix"`` or ``"T"``)."""
    from suctionkit.errors import ConfigError

    if path.suffix.lower() == ".npy":
        T = np.load(path)
    else:
        data = json.loads(path.read_text())
        if isinstance(data, dict):
            for k in (key, "matrix", "T"):
                if k in data:
                    data = data[k]
                    break
            else:
                raise ConfigError(
                    f"{path}: JSON object has none of the keys {key!r}, 'matrix', 'T'"
                )
        T = np.asarray(data, dtype=np.float64)
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ConfigError(f"{path}: {key} must be a finite 4x4 matrix, got shape {T.shape}")
    return T


def load_mask(path: Path) -> np.ndarray:
    from suctionkit.errors import DepthError

    if path.suffix.lower() == ".npy":
        return np.load(path).astype(bool)
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise DepthError(f"{path}: could not be read as a mask image")
    if img.ndim == 3:
        img = img.max(axis=2)
    return img > 0


def parse_params(items: list[str]) -> dict:
    from suctionkit.errors import ConfigError

    params = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--param {item!r} is not of the form KEY=VALUE")
        try:
            params[key] = json.loads(value)
        except json.JSONDecodeError:
            params[key] = value
    return params


def _grasp_entries(grasps, obs) -> list[dict]:
    """Per grasp: quality, pixel and the camera/world frame point and approach."""
    camera = obs.to_frame(grasps, "camera")
    world = obs.to_frame(grasps, "world") if obs.T_world_camera is not None else None
    pixels = grasps.pixels
    if pixels is None:
        pixels = obs.intrinsics.project(camera.points)
    entries = []
    for k in range(len(grasps)):
        entries.append(
            {
                "quality": None if grasps.qualities is None else float(grasps.qualities[k]),
                "pixel": [float(x) for x in pixels[k]],
                "camera": {
                    "point": camera.points[k].tolist(),
                    "approach": camera.approaches[k].tolist(),
                },
                "world": None
                if world is None
                else {"point": world.points[k].tolist(), "approach": world.approaches[k].tolist()},
            }
        )
    return entries


def _jsonable(value):
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


def run(args) -> int:
    import planners
    from planners.base import Observation
    from suctionkit.camera import CameraIntrinsics
    from suctionkit.errors import PlannerInputError, SuctionKitError
    from suctionkit.image import DepthImage, load_depth

    try:
        params = parse_params(args.param)
        if args.num_candidates is not None:
            params["num_candidates"] = args.num_candidates
        planner = planners.create(args.planner, **params)
        intrinsics = CameraIntrinsics.load_json(args.intrinsics)
        depth_m = load_depth(args.depth, intrinsics=intrinsics)
        T_world_camera = None
        if args.camera_pose is not None:
            T_world_camera = load_transform(args.camera_pose, "T_world_camera")
        mask = None if args.mask is None else load_mask(args.mask)
        depth = DepthImage(depth_m, intrinsics, T_world_camera, mask)
        obj = T_world_object = None
        if (args.mesh is None) != (args.pose is None):
            raise PlannerInputError("--mesh and --pose go together; give both")
        if args.mesh is not None:
            from suctionkit.mesh import load_object

            obj = load_object(args.mesh, scale=args.mesh_scale, repair=args.repair)
            T_world_object = load_transform(args.pose, "T_world_object")
        obs = Observation(depth, object_model=obj, T_world_object=T_world_object)
        start = time.perf_counter()
        plan = planner.plan(obs, rng=np.random.default_rng(args.seed))
        elapsed = time.perf_counter() - start
    except (SuctionKitError, OSError) as exc:
        print(f"suctionkit plan: error: {exc}", file=sys.stderr)
        return 2

    grasp = _grasp_entries(plan.grasp, obs)
    result = {
        "planner": args.planner,
        "params": {k: _jsonable(v) for k, v in planner.get_params().items()},
        "seed": args.seed,
        "frame": plan.frame,
        "quality": plan.quality,
        "grasp": grasp[0] if grasp else None,
        "num_candidates": len(plan.candidates),
        "top": _grasp_entries(plan.top(args.top), obs),
        "planning_time_s": elapsed,
        "T_world_camera": None if T_world_camera is None else T_world_camera.tolist(),
    }
    text = json.dumps(result, indent=2)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
        log.info("wrote %s", args.out)
    return 0
