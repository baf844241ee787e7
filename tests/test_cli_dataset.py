"""``suctionkit dataset generate|info|show`` end to end on a tiny folder of meshes."""

from __future__ import annotations

import json

import numpy as np
from dataset_helpers import write_tiny_objects

from suctionkit.cli import main
from suctionkit.dataset import open_dataset


def test_generate_info_show(tmp_path, capsys):
    write_tiny_objects(tmp_path / "objects", broken=True)
    out = tmp_path / "out"
    args = [
        "dataset",
        "generate",
        "--objects",
        str(tmp_path / "objects"),
        "--out",
        str(out),
        "--grasps-per-object",
        "80",
        "--stable-poses",
        "2",
        "--images-per-pose",
        "2",
        "--seed",
        "1",
        "--workers",
        "1",
        "--no-progress",
    ]
    assert main(args) == 0
    captured = capsys.readouterr()
    assert "datapoints from 3 objects" in captured.out and "positive fraction" in captured.out
    assert "broken.obj" in captured.err
    ds = open_dataset(out)
    labels = ds.load_field("seal").astype(bool) & (
        ds.load_field("robust_suction_wrench_resistance") > 0.2
    )
    assert labels.any() and not labels.all()
    card = (out / "README.md").read_text()
    assert "suctionkit dataset generate" in card and "broken.obj" in card
    assert json.loads((out / "config.json").read_text())["generation"]["config"]["seed"] == 1

    # The same folder again without --resume is refused; with --resume it is already complete.
    assert main(args) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(args + ["--resume"]) == 0
    assert "0 tasks run" in capsys.readouterr().out
    # Another configuration is refused even with --resume.
    other = [("2" if a == "1" and args[i - 1] == "--seed" else a) for i, a in enumerate(args)]
    assert main(other + ["--resume"]) == 2
    assert "another configuration" in capsys.readouterr().err

    assert main(["dataset", "info", str(out)]) == 0
    info = capsys.readouterr().out
    assert f"{ds.num_datapoints:,} datapoints" in info and "split object_wise" in info
    png = tmp_path / "grid.png"
    assert main(["dataset", "show", str(out), "--out", str(png), "--count", "4"]) == 0
    assert png.stat().st_size > 5000
    import matplotlib.image

    assert np.asarray(matplotlib.image.imread(png)).std() > 0.05


def test_info_names_a_folder_that_is_not_a_dataset(tmp_path, capsys):
    assert main(["dataset", "info", str(tmp_path)]) == 2
    assert "no tensors/" in capsys.readouterr().err


def test_generate_with_image_grasps(tmp_path, capsys):
    write_tiny_objects(tmp_path / "objects")
    out = tmp_path / "out"
    args = [
        "dataset",
        "generate",
        "--objects",
        str(tmp_path / "objects"),
        "--out",
        str(out),
        "--grasp-source",
        "image",
        "--grasps-per-image",
        "30",
        "--noise",
        "carmine",
        "--stable-poses",
        "1",
        "--images-per-pose",
        "2",
        "--workers",
        "1",
        "--no-progress",
    ]
    assert main(args) == 0
    config = json.loads((out / "config.json").read_text())["generation"]["config"]
    assert (config["grasp_source"], config["grasps_per_image"], config["noise"]) == (
        "image",
        30,
        "carmine",
    )
    assert "each image's own" in (out / "README.md").read_text()
    assert np.bincount(open_dataset(out).load_field("image_labels")).max() <= 30


def test_generate_with_a_seal_contact_model(tmp_path, capsys):
    """``--seal-contact-model FILE``: recorded in the dataset's config; a missing file is named."""
    write_tiny_objects(tmp_path / "objects")
    model = tmp_path / "tall_cup.json"
    model.write_text(json.dumps({"cup": {"height_m": 0.03, "max_stretch": 0.1}}))
    args = ["dataset", "generate", "--objects", str(tmp_path / "objects"), "--grasp-source",
            "image", "--grasps-per-image", "20", "--stable-poses", "1", "--images-per-pose", "1",
            "--workers", "1", "--no-progress"]  # fmt: skip
    assert main(args + ["--out", str(tmp_path / "out"), "--seal-contact-model", str(model)]) == 0
    config = json.loads((tmp_path / "out" / "config.json").read_text())["generation"]["config"]
    assert config["seal_contact_model"]["cup"]["height_m"] == 0.03
    assert config["seal_contact_model"]["cup"]["max_stretch"] == 0.1
    missing = tmp_path / "nope.json"
    assert main(args + ["--out", str(tmp_path / "o2"), "--seal-contact-model", str(missing)]) == 2
    assert "nope.json" in capsys.readouterr().err and not (tmp_path / "o2").exists()


def test_heap_options_are_checked_and_name_the_input(tmp_path, capsys):
    import pytest

    write_tiny_objects(tmp_path / "objects")
    base = [
        "dataset",
        "generate",
        "--objects",
        str(tmp_path / "objects"),
        "--out",
        str(tmp_path / "out"),
        "--scene",
        "heap",
        "--workers",
        "1",
        "--no-progress",
    ]
    with pytest.raises(SystemExit):
        main(base + ["--target-mass", "heavy"])
    assert "--target-mass 'heavy'" in capsys.readouterr().err
    # --scene heap draws its grasps from the images; asking for mesh grasps is refused.
    assert main(base + ["--grasp-source", "mesh"]) == 2
    assert "grasp_source='image'" in capsys.readouterr().err
    assert main(base + ["--objects-per-heap", "2", "--min-objects-per-heap", "3"]) == 2
    assert "min_objects_per_heap=3" in capsys.readouterr().err
    (tmp_path / "bin.json").write_text('{"inner_size": [0.3, 0.2]}')
    assert main(base + ["--bin-config", str(tmp_path / "bin.json")]) == 2
    assert "inner_size" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing was started
