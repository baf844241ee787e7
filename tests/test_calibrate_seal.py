"""scripts/calibrate_seal.py: the cup whose seal agrees best with the judge's seal test."""

from __future__ import annotations

import json

import numpy as np
import pytest
from script_helpers import load_script

from suctionkit.contact.model import load_contact_model
from suctionkit.mesh import create_box, create_cylinder
from suctionkit.objects.sources import ObjectSetError


def _record(mesh, point, approach, reason):
    return {
        "mesh": str(mesh),
        "class": "adversarial",
        "T_world_object": np.eye(4).tolist(),
        "grasp": {"point": list(point), "approach": list(approach)},
        "success": reason == "success",
        "reason": reason,
    }


def test_the_best_cup_refuses_the_grasps_the_judge_could_not_seal(tmp_path):
    """A box top seals for every cup; a 10 mm cylinder's side seals for a 20 % stretch limit
    but not for 5 %. The judge sealed the top and not the cylinder, so the stricter cup wins;
    a collision row never reached the seal test and is left out."""
    cs = load_script("calibrate_seal")
    box, cyl = tmp_path / "box.obj", tmp_path / "cyl.obj"
    create_box((0.1, 0.1, 0.05)).trimesh.export(box)
    create_cylinder(0.01, 0.1).trimesh.export(cyl)
    rows = [_record(box, (dx, 0.0, 0.025), (0, 0, -1), "success") for dx in (-0.01, 0, 0.01)]
    rows += [_record(cyl, (0.01, 0.0, dz), (-1, 0, 0), "no_seal") for dz in (-0.01, 0.0, 0.01)]
    rows.append(_record(cyl, (0.01, 0.0, 0.02), (-1, 0, 0), "collision"))
    trials = tmp_path / "trials.jsonl"
    trials.write_text("".join(json.dumps(r) + "\n" for r in rows))
    grid = {"num_vertices": (8,), "num_spring_samples": (3,), "max_stretch": (0.2, 0.05),
            "height_m": (0.01125,)}  # fmt: skip
    record = cs.calibrate_seal([trials], grid=grid)
    assert record["rows"] == 6
    lenient, strict = record["results"]
    assert lenient["predicted_seal_rate"] == 1.0 and lenient["mcc"] == 0.0
    assert strict["precision"] == strict["recall"] == 1.0 and strict["mcc"] == pytest.approx(1.0)
    assert record["best"]["cup"]["max_stretch"] == 0.05

    out, model = tmp_path / "fit.json", tmp_path / "cup.json"
    cs.GRID = grid
    assert cs.main([str(trials), "--json", str(out), "--contact-model", str(model)]) == 0
    assert load_contact_model(model).cup.max_stretch == 0.05
    assert json.loads(out.read_text())["command"].startswith("python scripts/calibrate_seal.py")


def test_trials_of_the_test_set_are_refused(tmp_path):
    cs = load_script("calibrate_seal")
    rec = {"object_set": "typical", "object": "mug", "grasp": None, "reason": "no_grasp"}
    trials = tmp_path / "trials.jsonl"
    trials.write_text(json.dumps(rec) + "\n")
    with pytest.raises(ObjectSetError, match="test set"):
        cs.calibrate_seal([trials])


def test_a_grid_axis_can_be_replaced_and_a_bad_one_is_refused_by_name():
    cs = load_script("calibrate_seal")
    grid = cs.parse_grid(["max_stretch=0.05,0.03", "num_vertices=24"])
    assert grid["max_stretch"] == (0.05, 0.03) and grid["num_vertices"] == (24,)
    assert grid["height_m"] == cs.GRID["height_m"]
    with pytest.raises(SystemExit, match="stretch"):
        cs.parse_grid(["stretch=0.1"])
    with pytest.raises(SystemExit, match="num_vertices takes int"):
        cs.parse_grid(["num_vertices=8.5"])
