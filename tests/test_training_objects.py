"""Training and validation objects are novel: no generated object (seeds other than 0) is of a
test family or a scaled, reseeded or re-parameterised copy of a test mesh (DESIGN.md, "Novel
means novel").

Only ``generate_objects``, the bundled files and the copy test of
:mod:`suctionkit.objects.twins` are used, so that the file judges any version of the generator
(it fails on the scaled-copy generator of a74f49d).
"""

from __future__ import annotations

import json

import pytest
import trimesh

from suctionkit.objects.classes import BUNDLED_ROOT
from suctionkit.objects.twins import bundled_descriptors, copy_of, shape_descriptor
from suctionkit.objects.writing import generate_objects

SEEDS = (1, 2, 3, 4)
COUNT = 15
"""Objects per seed (5 per class): every training family appears over the four seeds."""
BUNDLED = json.loads((BUNDLED_ROOT / "manifest.json").read_text())["objects"]


@pytest.fixture(scope="module")
def test_descriptors():
    return bundled_descriptors()


OTHER_FAMILY_SEEDS = {
    "held-out": (1, 2),
    "household": (7, 8),
    "held-out-curved": (1, 2),
    "held-out-smooth": (1, 2),
}
"""Seeds of the other family sets checked too: the held-out validation families (6 families,
5 objects each over both seeds), the household one (those of ``dexnet3-image-household``'s
training and validation objects, 15 each) and the curved and smooth held-out ones (Adversarial
only)."""
FAMILY_COUNT = {"held-out-curved": 5, "held-out-smooth": 15}
"""Objects per seed where not :data:`COUNT` (the curved family's level-set meshes take about
2 s each, the smooth family's under 1 s)."""


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """``{(families, seed): (manifest, objects)}`` of the training/validation objects of seeds
    1-4 and of :data:`OTHER_FAMILY_SEEDS`."""
    out = {}
    seeds = {"training": SEEDS, **OTHER_FAMILY_SEEDS}
    for families, family_seeds in seeds.items():
        for seed in family_seeds:
            folder = tmp_path_factory.mktemp(f"{families}_s{seed}")
            count = FAMILY_COUNT.get(families, COUNT)
            out[families, seed] = generate_objects(
                folder, seed=seed, count=count, families=families
            )
    return out


def test_descriptors_recognise_a_scaled_copy(test_descriptors):
    """The check can fail: a scaled test mesh is found, a different one is not."""
    entry = next(e for e in BUNDLED if e["name"] == "mug")
    mug = trimesh.load(BUNDLED_ROOT / entry["file"], process=False)
    scaled = mug.copy()
    scaled.apply_scale(1.13)
    assert copy_of(shape_descriptor(scaled), test_descriptors) == ["mug"]
    stretched = mug.copy()
    stretched.apply_scale([1.3, 1.0, 0.8])
    assert copy_of(shape_descriptor(stretched), test_descriptors) == []


def test_no_generated_object_is_of_a_test_family(generated):
    test_generators = {e["generator"] for e in BUNDLED}
    test_names = {e["name"] for e in BUNDLED}
    for key, (manifest, _) in generated.items():
        seed = key[1]
        for entry in manifest["objects"]:
            family = entry["name"].rsplit(f"_s{seed}_", 1)[0]
            assert entry["generator"] not in test_generators, (key, entry["name"])
            assert family not in test_names, (key, entry["name"])


def test_no_generated_object_is_a_scaled_copy_of_a_test_mesh(generated, test_descriptors):
    copies = {}
    for (families, seed), (_, objects) in generated.items():
        for name, obj in objects.items():
            found = copy_of(shape_descriptor(obj.trimesh), test_descriptors)
            if found:
                copies[f"{families} s{seed}/{name}"] = found
    assert not copies, f"generated objects that copy test meshes: {copies}"


def test_counts_per_class_are_kept(generated):
    """Every class gets its share of every seed's objects (none is dropped); the household
    set has Typical families only, the curved and smooth held-out sets Adversarial ones."""
    for (families, seed), (manifest, _) in generated.items():
        classes = [e["class"] for e in manifest["objects"]]
        if families == "household":
            assert classes == ["typical"] * COUNT, (seed, classes)
            continue
        if families in ("held-out-curved", "held-out-smooth"):
            assert classes == ["adversarial"] * FAMILY_COUNT[families], (seed, classes)
            continue
        for cls in ("basic", "typical", "adversarial"):
            assert classes.count(cls) == COUNT // 3, (families, seed, classes)
