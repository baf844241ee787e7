"""scripts/scale_density.py: a heavier copy of an object folder, nothing else changed."""

from __future__ import annotations

import json

import pytest
from script_helpers import load_script


def test_a_scaled_copy_changes_only_the_densities_and_refuses_to_overwrite(tmp_path):
    sd = load_script("scale_density")
    src = tmp_path / "val"
    (src / "basic").mkdir(parents=True)
    (src / "basic" / "a.obj").write_text("v 0 0 0\n")
    manifest = {
        "seed": 26,
        "objects": [
            {
                "name": "a",
                "class": "basic",
                "file": "basic/a.obj",
                "density_kg_m3": 500.0,
                "computed": {"mass_kg": 0.05, "volume_m3": 1e-4},
            }
        ],
    }
    (src / "manifest.json").write_text(json.dumps(manifest))
    dst = tmp_path / "val_x2"
    assert sd.main([str(src), str(dst), "2"]) == 0
    out = json.loads((dst / "manifest.json").read_text())
    assert out["objects"][0]["density_kg_m3"] == 1000.0
    assert out["objects"][0]["computed"] == {"mass_kg": 0.1, "volume_m3": 1e-4}
    assert out["density_scale"] == {"factor": 2.0, "source": str(src)}
    assert (dst / "basic" / "a.obj").read_text() == "v 0 0 0\n"
    assert json.loads((src / "manifest.json").read_text()) == manifest  # source untouched
    with pytest.raises(SystemExit, match="already exists"):
        sd.main([str(src), str(dst), "2"])
    with pytest.raises(SystemExit, match="a positive number"):
        sd.main([str(src), str(tmp_path / "z"), "0"])
    manifest["objects"][0] = {"name": "b", "class": "basic", "file": "basic/a.obj", "mass_kg": 1}
    (src / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(SystemExit, match="'b' has no density_kg_m3"):
        sd.main([str(src), str(tmp_path / "y"), "2"])
    assert not (tmp_path / "y").exists()


def test_classes_scales_only_the_named_classes(tmp_path):
    sd = load_script("scale_density")
    src = tmp_path / "val"
    objects = []
    for name, cls in (("a", "basic"), ("b", "typical"), ("c", "adversarial")):
        (src / cls).mkdir(parents=True)
        (src / cls / f"{name}.obj").write_text("v 0 0 0\n")
        objects.append(
            {
                "name": name,
                "class": cls,
                "file": f"{cls}/{name}.obj",
                "density_kg_m3": 500.0,
                "computed": {"mass_kg": 0.05},
            }
        )
    (src / "manifest.json").write_text(json.dumps({"objects": objects}))
    dst = tmp_path / "val_bt2"
    assert sd.main([str(src), str(dst), "2", "--classes", "basic,typical"]) == 0
    out = json.loads((dst / "manifest.json").read_text())
    assert [o["density_kg_m3"] for o in out["objects"]] == [1000.0, 1000.0, 500.0]
    assert [o["computed"]["mass_kg"] for o in out["objects"]] == [0.1, 0.1, 0.05]
    assert out["density_scale"]["classes"] == ["basic", "typical"]
    with pytest.raises(SystemExit, match="--classes heavy not in the folder"):
        sd.main([str(src), str(tmp_path / "z"), "2", "--classes", "heavy"])
    assert not (tmp_path / "z").exists()
