"""Every Adversarial object has a grasp the judge accepts under execution noise (the paper's
Adversarial objects have few grasps, not none); the ``impossible`` set holds the ones that do
not. The search uses the judge itself, over the mesh grasps of the known-model protocols."""

from __future__ import annotations

import pytest

pytest.importorskip("pybullet")

from evaluation.attainable import find_attainable_grasp  # noqa: E402
from suctionkit.mesh import create_box, create_sphere  # noqa: E402


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SUCTIONKIT_CACHE", str(tmp_path / "cache"))


def test_a_box_is_attainable_and_a_small_sphere_is_not():
    box = create_box((0.06, 0.05, 0.04), mass_kg=0.2, name="box")
    found = find_attainable_grasp(box, "box", repeats=5)
    assert found.found and found.successes >= 4 and len(found.grasp_object) == 1
    tiny = create_sphere(0.005, mass_kg=0.005, name="tiny")  # smaller than the 15 mm cup
    none = find_attainable_grasp(tiny, "tiny", repeats=5, max_screened=10)
    assert not none.found and none.successes == 0 and none.screened > 0


@pytest.mark.slow
def test_every_adversarial_object_has_an_attainable_grasp():
    from suctionkit.objects import load_object_set

    adversarial = load_object_set("adversarial")
    assert len(adversarial.specs) >= 15
    missing = []
    for spec in adversarial.specs:
        result = find_attainable_grasp(adversarial.load(spec.name), spec.name)
        if not result.found:
            missing.append(f"{spec.name} (best {result.successes}/{result.repeats})")
    assert not missing, missing
