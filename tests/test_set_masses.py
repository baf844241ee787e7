"""scripts/set_masses.py: per-class masses of an object set, as the evaluator loads them."""

from __future__ import annotations

import json

from script_helpers import load_script


def test_masses_are_the_loaded_objects_masses_by_class(tmp_path, capsys):
    sm = load_script("set_masses")
    from suctionkit.objects.sources import load_object_set

    objects = load_object_set("adversarial")
    expected = sorted(float(objects.load(n).mass_kg) for n in objects.names)
    got = sm.masses("adversarial")
    assert list(got) == ["adversarial"]
    assert sorted(got["adversarial"]) == expected
    out = tmp_path / "m.json"
    assert sm.main(["adversarial", "--json", str(out)]) == 0
    row = json.loads(out.read_text())["masses"]["adversarial"]["adversarial"]
    assert row["objects"] == len(expected)
    assert row["min_kg"] == round(expected[0], 4) and row["max_kg"] == round(expected[-1], 4)
    assert expected[0] <= row["median_kg"] <= expected[-1]
    assert "adversarial" in capsys.readouterr().out
