"""End-to-end tests of ``suctionkit planners`` and ``suctionkit plan`` on a depth image rendered
from a bundled fixture object."""

from __future__ import annotations

import json

import numpy as np
import pytest

import planners
from suctionkit.cli import main

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
BOX = ROOT / "fixtures" / "objects" / "basic" / "box_cube.obj"


@pytest.fixture(scope="module")
def scene_files(tmp_path_factory):
    """box_cube (6.1 x 5.8 x 5.6 cm) resting on the table, seen from 0.6 m, 10 degrees off
    vertical; depth .npy, intrinsics JSON, camera pose JSON, object pose .npy and the mesh."""
    from suctionkit.camera import CameraIntrinsics, create_look_at
    from suctionkit.mesh import load_object
    from suctionkit.render import render_depth
    from suctionkit.scene import create_scene

    obj = load_object(BOX, density_kg_m3=600.0)
    T_world_object = obj.stable_poses[0]
    intr = CameraIntrinsics.primesense()
    tilt = np.deg2rad(10.0)
    T_world_camera = create_look_at([0.6 * np.sin(tilt), 0.0, 0.6 * np.cos(tilt)], [0, 0, 0])
    depth = render_depth(create_scene(obj, T_world_object), intr, T_world_camera)
    d = tmp_path_factory.mktemp("scene")
    np.save(d / "depth.npy", depth.depth_m)
    intr.save_json(d / "camera.json")
    (d / "T_world_camera.json").write_text(json.dumps({"T_world_camera": T_world_camera.tolist()}))
    np.save(d / "T_world_object.npy", T_world_object)
    np.save(d / "mask.npy", depth.mask)
    top_z = float((obj.vertices @ T_world_object[:3, :3].T + T_world_object[:3, 3])[:, 2].max())
    return {"dir": d, "T_world_camera": T_world_camera, "top_z": top_z, "intr": intr}


def _args(files, *extra):
    d = files["dir"]
    return [
        "plan",
        "--depth",
        str(d / "depth.npy"),
        "--intrinsics",
        str(d / "camera.json"),
        *extra,
    ]


def test_planners_lists_every_registered_planner(capsys):
    assert main(["planners"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == list(planners.available())
    assert main(["planners", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["pc3d"]["requires_model"] is True and data["centroid"]["requires_model"] is False


def test_plan_point_cloud_planner_end_to_end(scene_files, tmp_path, capsys):
    out = tmp_path / "plan.json"
    rc = main(
        _args(
            scene_files,
            "--planner",
            "planarity_centroid",
            "--camera-pose",
            str(scene_files["dir"] / "T_world_camera.json"),
            "--num-candidates",
            "100",
            "--seed",
            "3",
            "--top",
            "4",
            "--out",
            str(out),
        )
    )
    assert rc == 0
    printed = json.loads(capsys.readouterr().out)
    written = json.loads(out.read_text())
    assert printed == written
    assert written["planner"] == "planarity_centroid" and written["frame"] == "world"
    assert written["params"]["num_candidates"] == 100 and written["seed"] == 3
    assert written["num_candidates"] > 10 and len(written["top"]) == 4
    g = written["grasp"]
    assert g["quality"] == written["quality"] == written["top"][0]["quality"]
    qualities = [t["quality"] for t in written["top"]]
    assert qualities == sorted(qualities, reverse=True)
    # The best planar patch nearest the centroid is on the box's top face, approached from above.
    world_p, world_v = np.array(g["world"]["point"]), np.array(g["world"]["approach"])
    assert world_p[2] == pytest.approx(scene_files["top_z"], abs=2e-3)
    assert world_v @ [0, 0, -1] > np.cos(np.deg2rad(5))
    assert np.linalg.norm(world_p[:2]) < 0.015
    # Camera and world entries are the same grasp; the pixel is the camera point's projection.
    T = scene_files["T_world_camera"]
    cam_p = np.array(g["camera"]["point"])
    assert T[:3, :3] @ cam_p + T[:3, 3] == pytest.approx(world_p, abs=1e-9)
    assert scene_files["intr"].project(cam_p[None])[0] == pytest.approx(g["pixel"], abs=0.51)


def test_plan_same_seed_same_output_and_mask_option(scene_files, capsys):
    base = _args(
        scene_files, "--planner", "centroid", "--mask", str(scene_files["dir"] / "mask.npy")
    )
    assert main(base + ["--seed", "1"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(base + ["--seed", "1"]) == 0
    second = json.loads(capsys.readouterr().out)
    first.pop("planning_time_s"), second.pop("planning_time_s")
    assert first == second
    # Without a camera pose everything is in the camera frame and there is no world entry.
    assert first["frame"] == "camera" and first["grasp"]["world"] is None


def test_plan_known_model_planner_with_mesh_and_pose(scene_files, capsys):
    d = scene_files["dir"]
    rc = main(
        _args(
            scene_files,
            "--planner",
            "pc3d",
            "--camera-pose",
            str(d / "T_world_camera.json"),
            "--mesh",
            str(BOX),
            "--pose",
            str(d / "T_world_object.npy"),
            "--param",
            "num_candidates=300",
        )
    )
    assert rc == 0
    result = json.loads(capsys.readouterr().out)
    assert result["params"]["num_candidates"] == 300
    p = np.array(result["grasp"]["world"]["point"])
    assert p[2] == pytest.approx(scene_files["top_z"], abs=1e-6)  # top face, exactly on the mesh


def test_plan_errors_are_reported_not_raised(scene_files, capsys):
    # A known-model planner without the model.
    rc = main(_args(scene_files, "--planner", "pc3d"))
    err = capsys.readouterr().err
    assert rc == 2 and "'pc3d' needs a known object model" in err and "object_model" in err
    # A misspelled planner and a bad hyperparameter.
    assert main(_args(scene_files, "--planner", "planarity_centriod")) == 2
    assert "did you mean 'planarity_centroid'" in capsys.readouterr().err
    assert main(_args(scene_files, "--planner", "planarity", "--param", "plane=best")) == 2
    assert "plane='best' is invalid" in capsys.readouterr().err
    # --mesh without --pose.
    assert main(_args(scene_files, "--planner", "pc3d", "--mesh", str(BOX))) == 2
    assert "--mesh and --pose" in capsys.readouterr().err
