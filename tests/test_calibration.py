"""Calibration of the contact model (``suctionkit calibrate``) and ``--contact-model``.

The trials here are synthetic records in the ``trials.jsonl`` schema on two small generated
validation objects (seed 2): their outcomes come from the robust metric under a weaker vacuum
than the paper's, so that the grid has something to find, without running the judge.
"""

from __future__ import annotations

import argparse
import json
import types

import numpy as np
import pytest

from suctionkit.errors import ConfigError, ObjectSetError
from suctionkit.grasp import SuctionGrasps

TOP = 0.025
DOWN = [0.0, 0.0, -1.0]


@pytest.fixture(scope="module")
def validation_objects(tmp_path_factory):
    from suctionkit.objects.writing import generate_objects

    folder = tmp_path_factory.mktemp("validation")
    generate_objects(folder, seed=2, count=2, classes=["basic"])
    return folder


def _records(folder, per_object: int = 8) -> list[dict]:
    """known-random-like records on every object of ``folder``: random surface grasps facing
    up in the object's first stable pose, outcomes by a vacuum of 12 N (not the paper's 250)."""
    from evaluation.calibration import create_contact_model
    from suctionkit.contact import compute_robustness, sample_surface_grasps
    from suctionkit.objects import load_object_set

    truth = create_contact_model({"vacuum_force_n": 12.0, "num_samples": 20})
    objects = load_object_set(str(folder))
    records = []
    for spec in objects:
        obj = objects.load(spec.name)
        T = np.asarray(obj.stable_poses[0], dtype=np.float64)
        grasps = sample_surface_grasps(obj, 400, np.random.default_rng(1))
        up = (T[:3, :3] @ grasps.approaches.T).T[:, 2] < -0.5
        grasps = grasps[np.flatnonzero(up)[:per_object]]
        q = compute_robustness(
            obj, grasps, truth.cup, 20, np.random.default_rng(2), truth.perturbations, T
        ).quality
        world = grasps.transformed(T, "world")
        for t in range(len(grasps)):
            records.append(
                {
                    "protocol": "known-random",
                    "object_set": str(folder),
                    "object": spec.name,
                    "class": spec.object_class,
                    "planner": "robust_wrench_resistance",
                    "trial": t,
                    "T_world_object": T.tolist(),
                    "T_world_object_given": T.tolist(),
                    "grasp": {
                        "point": world.points[t].tolist(),
                        "approach": world.approaches[t].tolist(),
                    },
                    "quality": 0.5,
                    "success": bool(q[t] >= 0.5) if t > 1 else bool(t),  # both outcomes occur
                }
            )
    return records


def _write(path, records) -> None:
    path.write_text("".join(json.dumps(r) + "\n" for r in records))


def test_calibrate_end_to_end_keeps_the_grid_point_of_highest_ap(validation_objects, tmp_path):
    from suctionkit.cli import main
    from suctionkit.contact.model import load_contact_model

    trials = tmp_path / "trials.jsonl"
    _write(trials, _records(validation_objects))
    out = tmp_path / "cal"
    argv = ["calibrate", str(trials), "--out", str(out), "--grid", "quick", "--heldout", "0.5"]
    assert main(argv) == 0
    data = json.loads((out / "calibration.json").read_text())
    assert (out / "calibration.png").stat().st_size > 0
    assert data["trials"]["count"] == 16 and len(data["trials"]["objects"]) == 2
    assert sum(o["heldout"] for o in data["trials"]["objects"]) == 1
    grid = data["grid"]
    assert len(grid) == data["search"]["points"] > 1
    best_ap = max(e["fit"]["ap"] for e in grid)
    assert data["best"]["fit"]["ap"] == best_ap
    first_best = next(e for e in grid if e["fit"]["ap"] == best_ap)
    assert data["best"]["parameters"] == first_best["parameters"]
    assert data["best"]["fit"]["ap"] >= data["paper"]["fit"]["ap"]
    assert data["paper"]["parameters"]["vacuum_force_n"] == 250.0
    assert all(e["seconds"] >= 0 and "spearman" in e["fit"] for e in grid)
    # the best parameters load back as a contact model
    model = load_contact_model(out / "calibration.json")
    assert model.cup.vacuum_force_n == data["best"]["parameters"]["vacuum_force_n"]
    assert str(tmp_path) not in json.dumps({k: data[k] for k in ("trials",)})


def test_the_best_point_is_the_one_of_highest_fitting_ap(validation_objects):
    import tempfile
    from pathlib import Path

    from evaluation.calibration import (
        PAPER,
        load_calibration_trials,
        run_calibration,
        split_objects,
    )

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "trials.jsonl"
        _write(path, _records(validation_objects, per_object=6))
        trials, models, _ = load_calibration_trials([path])
    held = split_objects(trials, 0.0, 0)
    assert not held.any()
    grid = {"vacuum_force_n": (6.0, 12.0, 250.0), "kappa": (0.001, 0.005)}
    result = run_calibration(trials, models, held, grid, j_grid=(), passes=2)
    aps = [e["fit"]["ap"] for e in result["grid"]]
    assert result["best"]["fit"]["ap"] == max(aps)
    assert result["paper"]["parameters"] == PAPER
    assert {e["varied"] for e in result["grid"]} <= {None, "vacuum_force_n", "kappa"}


def test_a_second_start_reaches_coupled_parameters(validation_objects, monkeypatch):
    # A stand-in for Q that ranks the outcomes perfectly only when V and the target mass move
    # TOGETHER to the judge's physical load; either one alone is worse than the paper's point.
    # One-at-a-time descent from the paper's constants cannot get there; the PHYSICAL start can.
    import tempfile
    from pathlib import Path

    import evaluation.calibration as calibration

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "trials.jsonl"
        _write(path, _records(validation_objects, per_object=6))
        trials, models, _ = calibration.load_calibration_trials([path])
    success = trials.success.astype(float)
    noise = np.random.default_rng(0).random(len(trials))

    def fake_qualities(trials_, models_, parameters, seed=0):
        physical = parameters["vacuum_force_n"] == 12.4 and parameters["mass_kg"] == "object"
        paper_v = parameters["vacuum_force_n"] == 250.0 and parameters["mass_kg"] == 1.0
        weight = 1.0 if physical else (0.3 if paper_v else 0.0)
        return weight * success + (1 - weight) * noise, 0.0

    monkeypatch.setattr(calibration, "compute_qualities", fake_qualities)
    held = calibration.split_objects(trials, 0.0, 0)
    grid = {"vacuum_force_n": (12.4, 250.0), "mass_kg": (1.0, "object")}
    one = calibration.run_calibration(
        trials, models, held, grid, j_grid=(), starts=(calibration.PAPER,)
    )
    both = calibration.run_calibration(trials, models, held, grid, j_grid=())
    assert one["best"]["parameters"]["vacuum_force_n"] == 250.0  # stuck at the paper's point
    assert both["best"]["parameters"]["vacuum_force_n"] == 12.4
    assert both["best"]["parameters"]["mass_kg"] == "object" and both["best"]["start"] == 1
    assert both["best"]["fit"]["ap"] == pytest.approx(1.0)
    assert both["paper"]["parameters"] == calibration.PAPER
    assert [s["start"] for s in both["sweeps"]][:2] == [0, 0]


@pytest.mark.parametrize(
    "object_set, name, match",
    [
        ("basic", "box_small", "test set"),
        ("pybullet", "random_950", "900-999"),
        ("pybullet", "random_100", "800-899"),
    ],
)
def test_test_set_records_are_refused(tmp_path, object_set, name, match):
    from evaluation.calibration import load_calibration_trials

    record = {"object_set": object_set, "object": name, "grasp": None, "success": False}
    path = tmp_path / "trials.jsonl"
    _write(path, [record])
    with pytest.raises(ObjectSetError, match=match):
        load_calibration_trials([path])


def test_seed_zero_folders_and_fixture_meshes_are_refused(tmp_path, capsys):
    from suctionkit.cli import main

    folder = tmp_path / "objs"
    folder.mkdir()
    (folder / "manifest.json").write_text(json.dumps({"seed": 0, "objects": []}))
    path = tmp_path / "trials.jsonl"
    _write(path, [{"object_set": str(folder), "object": "x", "grasp": None, "success": False}])
    assert main(["calibrate", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "test set" in capsys.readouterr().err
    from pathlib import Path

    mesh = next((Path(__file__).resolve().parents[1] / "fixtures" / "objects").rglob("*.obj"))
    _write(path, [{"mesh": str(mesh), "grasp": None, "success": False}])
    assert main(["calibrate", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "test set" in capsys.readouterr().err


def _plain_model(tmp_path, **cup):
    path = tmp_path / "model.json"
    path.write_text(json.dumps({"cup": cup, "mass_kg": "object", "num_samples": 7}))
    return path


def test_contact_model_file_errors_name_the_unknown_key(tmp_path):
    from suctionkit.contact.model import load_contact_model

    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"cup": {"vacuum_force": 1.0}}))
    with pytest.raises(ConfigError, match="vacuum_force"):
        load_contact_model(bad)
    bad.write_text(json.dumps({"vacuum": 1.0}))
    with pytest.raises(ConfigError, match="no field.*vacuum"):
        load_contact_model(bad)
    bad.write_text(json.dumps({"perturbations": {"sigma": 1.0}}))
    with pytest.raises(ConfigError, match="sigma"):
        load_contact_model(bad)


def test_contact_model_reaches_the_known_model_planners(tmp_path, box):
    import planners

    weak = _plain_model(tmp_path, vacuum_force_n=0.5)
    grasps = SuctionGrasps.from_arrays([[0.0, 0.0, TOP]], [DOWN])
    light = box.with_mass(0.2)  # the calibrated V (6 N) holds 0.2 kg, not the 1 kg box
    obs = types.SimpleNamespace(object_model=light, T_world_object=np.eye(4))
    default = planners.create("robust_wrench_resistance")
    weak_rwr = planners.create("robust_wrench_resistance", contact_model=str(weak))
    q_default, _ = default._score_object(obs, grasps)
    q_weak, _ = weak_rwr._score_object(obs, grasps)
    assert q_default[0] > 0.5 and q_weak[0] == 0.0  # 0.5 N of vacuum cannot hold 0.2 kg
    wr = planners.create("wrench_resistance", contact_model=str(weak))
    assert wr._score_object(obs, grasps)[0][0] == 0.0
    assert wr._cup().vacuum_force_n == 0.5
    with pytest.raises(ConfigError, match="not both"):
        planners.create(
            "robust_wrench_resistance", contact_model=str(weak), num_samples=3
        )._score_object(obs, grasps)
    with pytest.raises(ConfigError, match="missing.json"):
        planners.create("pc3d", contact_model=str(tmp_path / "missing.json"))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"cup": {"vacuum": 1.0}}))
    with pytest.raises(ConfigError, match="vacuum"):
        planners.create("spring_stretch", contact_model=str(bad))


def test_contact_model_on_the_evaluate_and_dataset_command_lines(tmp_path):
    from suctionkit.cli import evaluate
    from suctionkit.dataset.generate import DatasetConfig, compute_robust_arguments

    path = _plain_model(tmp_path, height_m=0.02)
    parser = argparse.ArgumentParser()
    evaluate.add_arguments(parser)
    args = parser.parse_args(
        ["--protocol", "known-random", "--planners", "pc3d,robust_wrench_resistance",
         "--contact-model", str(path)]
    )  # fmt: skip
    config = evaluate.resolve_config(args)
    for name in ("pc3d", "robust_wrench_resistance"):
        assert config.planner_params[name]["contact_model"]["cup"]["height_m"] == 0.02
    args = parser.parse_args(["--planners", "centroid", "--contact-model", str(path)])
    with pytest.raises(ConfigError, match="takes a contact model"):
        evaluate.resolve_config(args)

    from suctionkit.contact.model import load_contact_model

    config = DatasetConfig(contact_model=load_contact_model(path).to_dict())
    obj = types.SimpleNamespace(mass_kg=0.3)
    kwargs = compute_robust_arguments(obj, config)
    assert kwargs["cup"].height_m == 0.02 and kwargs["mass_kg"] == 0.3
    assert kwargs["num_samples"] == 7
    assert DatasetConfig.from_dict(config.to_dict()) == config
    with pytest.raises(ConfigError, match="not both|either"):
        DatasetConfig(contact_model=config.contact_model, num_robust_samples=3)


def test_j_grid_option_parses_positive_integers_and_refuses_the_rest():
    from suctionkit.cli.calibrate import _parse_j_grid
    from suctionkit.errors import ConfigError

    assert _parse_j_grid("5,10, 80") == (5, 10, 80)
    for bad in ("", "0,5", "ten", "5,-1"):
        with pytest.raises(ConfigError, match="--j-grid"):
            _parse_j_grid(bad)


def test_recorded_paths_are_relative_and_keep_a_symlinks_name(tmp_path, monkeypatch):
    """calibration.json names trials as given, relative to the working directory: a symlink
    in it keeps its own name (not the last two parts of its target), and a path outside it
    keeps only its last two parts, never a machine path."""
    from suctionkit.cli.calibrate import _portable

    target = tmp_path / "elsewhere" / "trials90"
    target.mkdir(parents=True)
    work = tmp_path / "work"
    (work / "results").mkdir(parents=True)
    (work / "results" / "trials90").symlink_to(target)
    (work / "results" / "own").mkdir()
    monkeypatch.chdir(work)
    assert _portable("results/trials90") == "results/trials90"
    assert _portable(work / "results" / "own") == "results/own"
    assert _portable(target) == "elsewhere/trials90"


def test_a_target_mass_floor_lifts_light_objects_only(tmp_path):
    from suctionkit.contact.model import ContactModel, load_contact_model
    from suctionkit.dataset.generate import DatasetConfig, compute_robust_arguments

    path = tmp_path / "floor.json"
    path.write_text(json.dumps({"mass_kg": "object", "min_mass_kg": 0.25}))
    model = load_contact_model(path)
    light, heavy = types.SimpleNamespace(mass_kg=0.1), types.SimpleNamespace(mass_kg=0.4)
    assert model.target_mass_kg(light) == 0.25 and model.target_mass_kg(heavy) == 0.4
    assert ContactModel(mass_kg=0.1, min_mass_kg=0.3).target_mass_kg(heavy) == 0.3
    assert ContactModel().target_mass_kg(light) == 0.1  # no floor by default
    assert ContactModel.from_dict(model.to_dict()) == model
    config = DatasetConfig(contact_model=model.to_dict())
    assert compute_robust_arguments(light, config)["mass_kg"] == 0.25
    for bad in (-0.1, float("inf"), "heavy", True):
        with pytest.raises(ConfigError, match="min_mass_kg"):
            ContactModel(min_mass_kg=bad)
