"""Your own object folders: classes from subfolders, manifest, units, broken files skipped."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
import trimesh

from suctionkit.errors import ObjectSetError
from suctionkit.objects import load_object_folder, load_object_set
from suctionkit.objects.classes import UNCLASSIFIED


def _write(path, mesh):
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(path)
    return path


@pytest.fixture
def folder(tmp_path):
    """Mixed formats, three classes and an unclassified scan, one broken file, a duplicate stem."""
    root = tmp_path / "meshes"
    _write(root / "basic" / "box.stl", trimesh.creation.box((0.06, 0.04, 0.03)))
    _write(root / "typical" / "can.ply", trimesh.creation.cylinder(0.03, 0.1, sections=32))
    _write(root / "adversarial" / "ball.glb", trimesh.creation.icosphere(3, 0.03))
    _write(root / "scans" / "box.off", trimesh.creation.box((0.05, 0.05, 0.05)))
    _write(root / "part_mm.obj", trimesh.creation.box((80.0, 40.0, 20.0)))  # millimetres
    (root / "broken.stl").write_bytes(b"solid nothing\nendsolid nothing\n")
    (root / "notes.txt").write_text("not a mesh")
    return root


def test_classes_names_units_and_broken_files(folder, caplog):
    with caplog.at_level(logging.WARNING, logger="suctionkit.objects"):
        oset = load_object_folder(folder)
    classes = {s.name: s.object_class for s in oset}
    assert classes == {
        "ball": "adversarial",
        "box": "basic",
        "box_2": UNCLASSIFIED,  # scans/box.off: the stem is taken, made unique
        "can": "typical",
        "part_mm": UNCLASSIFIED,
    }
    assert [f.rsplit("/", 1)[-1] for f, _ in oset.skipped] == ["broken.stl"]
    assert "broken.stl" in caplog.text
    box = oset.load("box")
    assert box.mass_kg == pytest.approx(1000.0 * 0.06 * 0.04 * 0.03)  # default density
    part = oset.load("part_mm")
    np.testing.assert_allclose(np.sort(part.extents), [0.02, 0.04, 0.08], atol=1e-9)
    assert "millimetres" in part.repairs[0]
    assert load_object_set(str(folder)).names == oset.names  # a folder is an object set name


def test_manifest_gives_names_masses_and_densities(folder):
    manifest = {
        "objects": [
            {"file": "basic/box.stl", "name": "tea_box", "mass_kg": 0.2},
            {"file": "typical/can.ply", "density_kg_m3": 500.0},
            {"file": "scans/box.off", "class": "typical"},
        ]
    }
    (folder / "manifest.json").write_text(json.dumps(manifest))
    oset = load_object_folder(folder)
    assert oset.load("tea_box").mass_kg == pytest.approx(0.2)
    can = oset.load("can")
    assert can.mass_kg == pytest.approx(500.0 * can.trimesh.volume)
    assert oset.spec("box").object_class == "typical"


@pytest.mark.parametrize(
    "entry, message",
    [
        ({"name": "x"}, "needs a 'file'"),
        ({"file": "basic/box.stl", "mass": 1}, "unknown keys"),
        ({"file": "basic/box.stl", "mass_kg": -1}, "must be a positive"),
        ({"file": "basic/box.stl", "class": "fancy"}, "class 'fancy'"),
        ({"file": "gone.obj"}, "do not exist"),
    ],
)
def test_bad_manifest_entries_name_the_problem(folder, entry, message):
    (folder / "manifest.json").write_text(json.dumps({"objects": [entry]}))
    with pytest.raises(ObjectSetError, match=message):
        load_object_folder(folder)


def _two_sheets():
    """Two separate flat sheets at right angles: no repair below 'hull' makes them a volume."""
    return trimesh.Trimesh(
        [[0.01, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0.01, 0.1, 0],
         [0, 0, 0.01], [0, 0.1, 0.01], [0, 0.1, 0.1], [0, 0, 0.1]],
        [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]],
        process=False,
    )  # fmt: skip


def test_a_folder_without_a_loadable_mesh_lists_every_reason(tmp_path):
    (tmp_path / "a.stl").write_bytes(b"garbage")
    _two_sheets().export(tmp_path / "b.obj")  # no repair below 'hull' closes it
    with pytest.raises(ObjectSetError, match=r"(?s)no mesh.*a\.stl.*b\.obj"):
        load_object_folder(tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ObjectSetError, match="no mesh files"):
        load_object_folder(empty)
    with pytest.raises(ObjectSetError, match="no such object folder"):
        load_object_folder(tmp_path / "missing")


def test_repair_mode_reaches_the_folder(tmp_path):
    _two_sheets().export(tmp_path / "open.obj")
    _write(tmp_path / "ok.stl", trimesh.creation.box((0.05, 0.05, 0.05)))
    assert load_object_folder(tmp_path).names == ("ok",)
    hull = load_object_folder(tmp_path, repair="hull")
    assert hull.names == ("ok", "open") or set(hull.names) == {"ok", "open"}
    assert any("convex hull" in r for r in hull.load("open").repairs)


def test_tuning_scripts_refuse_the_test_set(tmp_path):
    import json

    from suctionkit.errors import ObjectSetError
    from suctionkit.objects.classes import BUNDLED_ROOT
    from suctionkit.objects.folder import read_validation_manifest

    with pytest.raises(ObjectSetError, match="seed 0"):
        read_validation_manifest(BUNDLED_ROOT)
    with pytest.raises(ObjectSetError, match="no manifest.json"):
        read_validation_manifest(tmp_path)
    (tmp_path / "manifest.json").write_text(json.dumps({"seed": 2}))
    assert read_validation_manifest(tmp_path)["seed"] == 2
