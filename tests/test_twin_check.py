"""``scripts/twin_check.py``: a scaled test mesh in a folder is named as a copy (exit 1); an
object of another family is not (exit 0)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import trimesh

from suctionkit.objects.classes import BUNDLED_ROOT

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "twin_check.py"


def _script():
    spec = importlib.util.spec_from_file_location("twin_check", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _folder(root: Path, meshes: dict) -> Path:
    for name, mesh in meshes.items():
        (root / "adversarial").mkdir(parents=True, exist_ok=True)
        mesh.export(root / "adversarial" / f"{name}.obj")
    return root


def test_a_scaled_test_mesh_is_named_and_fails_the_check(tmp_path, capsys):
    torus = trimesh.load(BUNDLED_ROOT / "adversarial" / "torus.obj", process=False)
    torus.apply_scale(1.2)
    box = trimesh.creation.box((0.05, 0.03, 0.011))  # no test box is this flat and narrow
    folder = _folder(tmp_path / "set", {"big_torus": torus, "flat_bar": box})
    out = tmp_path / "margins.json"
    assert _script().main([str(folder), "--json", str(out)]) == 1
    printed = capsys.readouterr().out
    assert "big_torus copies torus" in printed and "flat_bar copies" not in printed
    record = json.loads(out.read_text())["folders"][str(folder)]
    assert list(record["copies"]) == ["big_torus"] and record["least_margin"] < 1
    assert record["objects"] == 2


def test_objects_of_other_shapes_pass(tmp_path):
    box = trimesh.creation.box((0.05, 0.03, 0.011))
    assert _script().main([str(_folder(tmp_path / "set", {"flat_bar": box}))]) == 0


def test_generate_objects_drops_a_copy_of_a_test_mesh_and_says_so(tmp_path, monkeypatch):
    """A generated recipe whose mesh is a test object's (here the bundled torus's own recipe,
    renamed) is not written; the other object is, and the manifest lists the dropped one."""
    import dataclasses

    import numpy as np

    from suctionkit.objects import writing
    from suctionkit.objects.catalog import build_recipes, build_training_recipes

    torus = next(r for r in build_recipes(np.random.default_rng(0)) if r.name == "torus")
    novel = build_training_recipes(5, 1, families="held-out-smooth")[0]
    copy = dataclasses.replace(torus, name="torus_s5_0001")
    monkeypatch.setattr(writing, "build_training_recipes", lambda *a, **k: [novel, copy])
    manifest, objects = writing.generate_objects(tmp_path, seed=5, count=2)
    assert list(objects) == [novel.name]
    assert [e["name"] for e in manifest["objects"]] == [novel.name]
    assert manifest["skipped"][0]["name"] == "torus_s5_0001"
    assert "copy of the test mesh torus" in manifest["skipped"][0]["reason"]
    assert not (tmp_path / "adversarial" / "torus_s5_0001.obj").exists()
