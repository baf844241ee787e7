"""``suctionkit objects`` and ``--objects DIR``: generate, list, show, evaluate your own folder."""

from __future__ import annotations

import json

import pytest
import trimesh

from suctionkit.cli import main


def test_generate_new_objects_then_list_and_show_them(tmp_path, capsys):
    out = tmp_path / "train"
    argv = ["objects", "generate", "--seed", "5", "--count", "2", "--classes", "typical",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert "wrote 2 objects" in capsys.readouterr().out
    manifest = json.loads((out / "manifest.json").read_text())
    names = [e["name"] for e in manifest["objects"]]
    assert all("_s5_" in n for n in names) and {e["class"] for e in manifest["objects"]} == {
        "typical"
    }
    assert main(["objects", "list", str(out)]) == 0
    listed = capsys.readouterr().out
    assert all(n in listed for n in names) and "2 objects (typical: 2)" in listed
    assert main(["objects", "show", str(out), names[0]]) == 0
    shown = capsys.readouterr().out
    assert "class           typical" in shown and "closed: True" in shown


def _assert_dataset_generate_refuses(objects, families, tmp_path, capsys):
    """``dataset generate --objects OBJECTS`` exits 2 naming the folder and its family set, and
    writes nothing."""
    capsys.readouterr()
    data = tmp_path / "data"
    argv = ["dataset", "generate", "--objects", str(objects), "--out", str(data), "--workers",
            "1", "--no-progress"]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert str(objects) in err and families in err and "must not" in err
    assert not data.exists()


def test_held_out_objects_are_generated_marked_and_refused_as_training_data(tmp_path, capsys):
    """``--families held-out`` writes validation objects of the held-out families, says so in
    the manifest, and ``dataset generate`` refuses the folder without writing anything."""
    from suctionkit.objects.heldout import FAMILIES as HELD_OUT

    out = tmp_path / "held_out"
    argv = ["objects", "generate", "--seed", "5", "--count", "3", "--families", "held-out",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["families"] == "held-out" and "validation only" in manifest["description"]
    held_out = {f for families in HELD_OUT.values() for f, _, _ in families}
    assert {e["name"].rsplit("_s5_", 1)[0] for e in manifest["objects"]} <= held_out
    _assert_dataset_generate_refuses(out, "'held-out'", tmp_path, capsys)
    assert main(["objects", "generate", "--families", "held-out"]) == 2
    assert "--families needs --count" in capsys.readouterr().err


def test_generate_count_needs_out_and_show_suggests_names(capsys):
    assert main(["objects", "generate", "--count", "3"]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["objects", "show", "mgu"]) == 2
    assert "did you mean 'mug'" in capsys.readouterr().err


def test_show_lists_the_repairs_of_a_pybullet_object(capsys):
    pytest.importorskip("pybullet_data")
    assert main(["objects", "show", "pybullet/lego"]) == 0
    assert "- filled holes" in capsys.readouterr().out


def test_evaluate_a_folder_of_mixed_meshes_with_a_broken_one(tmp_path, capsys):
    pytest.importorskip("pybullet")
    meshes = tmp_path / "meshes"
    (meshes / "basic").mkdir(parents=True)
    trimesh.creation.box((0.08, 0.06, 0.04)).export(meshes / "basic" / "tea_box.stl")
    trimesh.creation.cylinder(0.03, 0.08, sections=32).export(meshes / "tin.ply")
    (meshes / "cracked.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 3\n")  # index out of range
    out = tmp_path / "run"
    argv = ["evaluate", "--objects", str(meshes), "--planners", "centroid", "--trials", "1",
            "--out", str(out), "--workers", "1", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "cracked.obj" in captured.err
    records = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    assert sorted((r["object"], r["class"]) for r in records) == [
        ("tea_box", "basic"),
        ("tin", "unclassified"),
    ]
    report = (out / "report.md").read_text()
    assert "Skipped object files" in report and "cracked.obj" in report
    assert "unclassified" in captured.out  # its own class in the results table


def test_inspect_opens_an_object_of_a_folder(tmp_path, monkeypatch):
    import argparse

    pytest.importorskip("viser")
    from suctionkit.cli import inspect
    from suctionkit.inspector import app

    shown = {}

    class FakeInspector:
        def __init__(self, obj=None, **kwargs):
            shown["obj"] = obj

    monkeypatch.setattr(app, "Inspector", FakeInspector)
    trimesh.creation.box((0.05, 0.04, 0.03)).export(tmp_path / "a_box.stl")
    trimesh.creation.icosphere(2, 0.02).export(tmp_path / "ball.obj")
    parser = argparse.ArgumentParser()
    inspect.add_arguments(parser)
    inspect.create_inspector(parser.parse_args(["--objects", str(tmp_path)]))
    assert shown["obj"].name == "a_box"
    inspect.create_inspector(parser.parse_args(["--objects", str(tmp_path), "ball"]))
    assert shown["obj"].name == "ball"


@pytest.mark.parametrize(
    "families, family",
    [("held-out-curved", "blended_spheres"), ("held-out-smooth", "smooth_pebble")],
)
def test_generate_adversarial_held_out_sets_write_validation_objects_only(
    families, family, tmp_path, capsys
):
    """``--families held-out-curved`` (blended spheres) and ``held-out-smooth`` (pebbles) write
    Adversarial objects of their one family, with the family set's version, say they are for
    validation only, and ``dataset generate`` refuses them like the other held-out set."""
    out = tmp_path / families
    argv = ["objects", "generate", "--seed", "5", "--count", "2", "--families", families,
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["families"] == families
    assert manifest[families.replace("-", "_") + "_families_version"] == "1.0"
    assert "validation only" in manifest["description"]
    assert [e["class"] for e in manifest["objects"]] == ["adversarial"] * 2
    assert all(e["name"].startswith(f"{family}_s5_") for e in manifest["objects"])
    _assert_dataset_generate_refuses(out, f"'{families}'", tmp_path, capsys)
