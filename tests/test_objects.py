"""Bundled object sets, their generator (``suctionkit.objects``), and the pybullet_data loader."""

from __future__ import annotations

import json
import logging
import pickle

import numpy as np
import pytest
import trimesh

from suctionkit.errors import MeshError
from suctionkit.objects import catalog as gen
from suctionkit.objects.classes import BUNDLED_ROOT as DEFAULT_ROOT
from suctionkit.objects.primitives import heightfield_solid
from suctionkit.objects.pybullet import NUM_RANDOM_URDFS, PYBULLET_NAMED, load_pybullet_objects
from suctionkit.objects.pybullet import create_urdf_spec as _parse_urdf_spec
from suctionkit.objects.recipes import LIMITS, ObjectRecipe
from suctionkit.objects.sources import available_object_sets, load_named_object, load_object_set
from suctionkit.objects.spec import ObjectSet, ObjectSpec
from suctionkit.objects.urdf import rpy_matrix as _rpy_matrix
from suctionkit.objects.writing import generate_objects
from suctionkit.repair import repair_mesh

MANIFEST = json.loads((DEFAULT_ROOT / "manifest.json").read_text())
ENTRIES = {e["name"]: e for e in MANIFEST["objects"]}
# A sample that covers every generator family: booleans, revolutions, extrusions, height fields.
SAMPLE = [
    "box_cube",
    "chamfered_box",
    "prism_hex",
    "cylinder_chamfered",
    "bottle_water",
    "mug",
    "bracket_u",
    "toy_car",
    "tape_roll",
    "ridged_block",
    "knurled_cylinder",
    "torus",
    "bumpy_block",
    "lattice_cube",
    "thin_rod",
]


def _check_graspable(obj, entry):
    limits = LIMITS
    mesh = obj.trimesh
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert limits.min_mass_kg <= obj.mass_kg <= limits.max_mass_kg
    extents = np.sort(obj.extents)
    assert limits.min_extent_m <= extents[-1] <= limits.max_extent_m
    assert extents[0] >= limits.min_thickness_m
    # The object frame is at the centre of mass.
    np.testing.assert_allclose(obj.center_of_mass, 0.0, atol=1e-6)
    if "mass_kg" in entry:
        assert obj.mass_kg == pytest.approx(entry["mass_kg"])
    else:
        assert obj.mass_kg == pytest.approx(entry["density_kg_m3"] * mesh.volume)


# ------------------------------------------------------------------------------ manifest


def test_manifest_lists_enough_objects_per_class():
    counts = {c: 0 for c in ("basic", "typical", "adversarial", "impossible")}
    for entry in MANIFEST["objects"]:
        counts[entry["class"]] += 1
    assert counts["basic"] >= 25
    assert counts["typical"] >= 25
    # Each with an attainable grasp under the compliant judge (tests/test_attainable.py): 15
    # since issue 15 moved three objects to the impossible set and the torus out of it.
    assert counts["adversarial"] >= 15
    assert len(ENTRIES) == len(MANIFEST["objects"]), "object names must be unique"


def test_manifest_entries_are_complete():
    assert MANIFEST["seed"] == 0
    assert MANIFEST["generator_version"] == gen.GENERATOR_VERSION
    for entry in MANIFEST["objects"]:
        assert ("mass_kg" in entry) != ("density_kg_m3" in entry), entry["name"]
        assert entry["generator"] in gen.GENERATORS
        assert isinstance(entry["params"], dict)
        path = DEFAULT_ROOT / entry["file"]
        assert path.suffix == ".obj" and path.is_file(), entry["file"]
        assert path.stat().st_size < LIMITS.max_file_bytes
        assert entry["computed"]["num_faces"] <= LIMITS.max_faces


def test_manifest_matches_the_seeded_recipes():
    """The committed manifest is what the current generator writes for seed 0."""
    recipes = {r.name: r for r in gen.build_recipes(np.random.default_rng(MANIFEST["seed"]))}
    assert set(recipes) == set(ENTRIES)
    for name, recipe in recipes.items():
        entry = ENTRIES[name]
        assert entry["class"] == recipe.object_class
        assert entry["generator"] == recipe.generator
        assert entry["params"] == json.loads(json.dumps(recipe.params)), name
        assert entry.get("density_kg_m3") == recipe.density_kg_m3
        assert entry.get("mass_kg") == recipe.mass_kg


def test_seed_changes_drawn_parameters_only():
    a = {r.name: r.params for r in gen.build_recipes(np.random.default_rng(0))}
    b = {r.name: r.params for r in gen.build_recipes(np.random.default_rng(1))}
    assert a["box_cube"] != b["box_cube"]  # jittered dimensions
    assert a["bumpy_block"]["seed"] != b["bumpy_block"]["seed"]
    assert a["mug"] == b["mug"]  # fixed design


# ------------------------------------------------------------------------------ bundled sets


def test_set_names_and_sizes():
    assert {"basic", "typical", "adversarial", "all", "pybullet"} <= set(available_object_sets())
    sets = {name: load_object_set(name) for name in ("basic", "typical", "adversarial")}
    everything = load_object_set("all")
    possible = [e for e in ENTRIES.values() if e["class"] != "impossible"]
    assert len(everything) == sum(len(s) for s in sets.values()) == len(possible)
    for name, oset in sets.items():
        assert all(spec.object_class == name for spec in oset)
        assert oset.names == everything.by_class(name).names
    assert len(sets["basic"]) >= 25 and len(sets["typical"]) >= 25
    assert len(sets["adversarial"]) >= 5


@pytest.mark.parametrize("name", SAMPLE)
def test_bundled_sample_loads_as_graspable_closed_volume(name):
    obj = load_named_object(name)
    assert obj.name == name
    _check_graspable(obj, ENTRIES[name])


@pytest.mark.slow
def test_every_bundled_object_loads():
    for spec in load_object_set("all"):
        _check_graspable(spec.load(), ENTRIES[spec.name])


def test_box_mass_is_density_times_its_extents():
    entry = ENTRIES["box_cube"]
    obj = load_named_object("box_cube")
    extents = np.array(entry["params"]["extents_m"])
    np.testing.assert_allclose(np.sort(obj.extents), np.sort(extents), atol=1e-8)
    assert obj.mass_kg == pytest.approx(entry["density_kg_m3"] * np.prod(extents), rel=1e-6)


def test_prism_volume_is_polygon_area_times_height():
    p = ENTRIES["prism_hex"]["params"]
    n, r, h = p["num_sides"], p["circumradius_m"], p["height_m"]
    area = 0.5 * n * r**2 * np.sin(2 * np.pi / n)
    assert load_named_object("prism_hex").trimesh.volume == pytest.approx(area * h, rel=1e-6)


def test_tape_roll_volume_is_an_annulus():
    p = ENTRIES["tape_roll"]["params"]
    n = p["sections"]
    polygon = 0.5 * n * np.sin(2 * np.pi / n)  # area of a unit-circumradius n-gon
    expected = polygon * (p["outer_radius_m"] ** 2 - p["inner_radius_m"] ** 2) * p["width_m"]
    assert load_named_object("tape_roll").trimesh.volume == pytest.approx(expected, rel=1e-6)


def test_loading_is_cached_and_specs_are_hashable_and_picklable():
    spec = load_object_set("adversarial").spec("torus")
    assert load_named_object(spec) is load_named_object("torus") is spec.load()
    assert pickle.loads(pickle.dumps(spec)) == spec
    assert hash(spec) == hash(pickle.loads(pickle.dumps(spec)))


# ------------------------------------------------------------------------------ generator


@pytest.mark.parametrize("name", ["box_cube", "mug", "bumpy_block", "knurled_cylinder"])
def test_regenerating_from_manifest_params_reproduces_the_file(name):
    entry = ENTRIES[name]
    mesh = gen.create_mesh(entry["generator"], entry["params"])
    stored = trimesh.load(DEFAULT_ROOT / entry["file"], process=False)

    # Compared as vertex sets, so that a boolean engine that only reorders its output passes.
    def ordered(v):
        v = np.round(np.asarray(v), 7)
        return v[np.lexsort(v.T[::-1])]

    assert len(stored.faces) == len(mesh.faces)
    np.testing.assert_allclose(ordered(stored.vertices), ordered(mesh.vertices), atol=2e-7)
    assert stored.volume == pytest.approx(mesh.volume, rel=1e-6)


def test_generate_writes_loadable_meshes_and_manifest(tmp_path):
    manifest, objects = generate_objects(tmp_path, seed=0, names=["box_small", "thin_rod"])
    assert [e["name"] for e in manifest["objects"]] == ["box_small", "thin_rod"]
    oset = load_object_set("all", root=tmp_path)
    assert oset.names == ("box_small",)  # the rod is in the impossible set, not in "all"
    oset = ObjectSet("both", oset.specs + load_object_set("impossible", root=tmp_path).specs)
    assert (tmp_path / "impossible" / "thin_rod.obj").read_text() == (
        DEFAULT_ROOT / "impossible" / "thin_rod.obj"
    ).read_text()
    assert oset.load("thin_rod").mass_kg == pytest.approx(objects["thin_rod"].mass_kg)


@pytest.mark.parametrize("names", [["box_cube", "mug", "bumpy_block", "knurled_cylinder"]])
def test_seed_0_rebuilds_bundled_meshes_byte_for_byte(tmp_path, names):
    generate_objects(tmp_path, seed=0, names=names)
    for name in names:
        rel = ENTRIES[name]["file"]
        assert (tmp_path / rel).read_bytes() == (DEFAULT_ROOT / rel).read_bytes(), rel


@pytest.mark.slow
def test_seed_0_rebuilds_every_bundled_file_byte_for_byte(tmp_path):
    generate_objects(tmp_path, seed=0)
    stored = sorted(p.relative_to(DEFAULT_ROOT) for p in DEFAULT_ROOT.rglob("*") if p.is_file())
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    assert written == stored
    for rel in stored:
        assert (tmp_path / rel).read_bytes() == (DEFAULT_ROOT / rel).read_bytes(), rel


def test_training_recipes_are_deterministic_and_of_the_training_families():
    from suctionkit.objects.novel import FAMILIES

    bundled = {r.name: r for r in gen.build_recipes(np.random.default_rng(0))}
    a = gen.build_training_recipes(seed=7, count=6)
    again = gen.build_training_recipes(seed=7, count=6)
    assert [(r.name, r.params) for r in a] == [(r.name, r.params) for r in again]
    assert [r.object_class for r in a] == ["basic", "typical", "adversarial"] * 2
    assert len({r.name for r in a}) == 6
    bundled_generators = {r.generator for r in bundled.values()}
    for r in a:
        family = r.name.rsplit("_s7_", 1)[0]
        assert (family, r.generator) in {(f, g) for f, g, _ in FAMILIES[r.object_class]}
        assert r.generator not in bundled_generators and family not in bundled
    b = gen.build_training_recipes(seed=8, count=3)
    assert [r.params for r in a[:3]] != [r.params for r in b]
    only = gen.build_training_recipes(seed=7, count=3, classes=["adversarial"])
    assert {r.object_class for r in only} == {"adversarial"}
    with pytest.raises(ValueError, match="did you mean 'typical'"):
        gen.build_training_recipes(seed=7, count=3, classes=["typcal"])
    with pytest.raises(ValueError, match="count=0"):
        gen.build_training_recipes(seed=7, count=0)


def test_held_out_families_share_nothing_with_the_training_or_test_families():
    from suctionkit.objects.heldout import FAMILIES as HELD_OUT
    from suctionkit.objects.household import FAMILIES as HOUSEHOLD
    from suctionkit.objects.novel import FAMILIES as TRAINING

    def names(table):
        return {f for fams in table.values() for f, _, _ in fams}, {
            g for fams in table.values() for _, g, _ in fams
        }

    held_families, held_generators = names(HELD_OUT)
    train_families, train_generators = names(TRAINING)
    home_families, home_generators = names(HOUSEHOLD)
    assert not home_families & train_families and not home_generators & train_generators
    train_families |= home_families
    train_generators |= home_generators
    bundled = gen.build_recipes(np.random.default_rng(0))
    assert not held_families & (train_families | {r.name for r in bundled})
    assert not held_generators & (train_generators | {r.generator for r in bundled})
    a = gen.build_training_recipes(seed=7, count=6, families="held-out")
    assert [r.object_class for r in a] == ["basic", "typical", "adversarial"] * 2
    assert {r.name.rsplit("_s7_", 1)[0] for r in a} <= held_families
    assert {r.generator for r in gen.build_training_recipes(seed=7, count=30)} <= (train_generators)
    with pytest.raises(ValueError, match="did you mean 'held-out'"):
        gen.build_training_recipes(seed=7, count=3, families="heldout")
    with pytest.raises(ValueError, match="household families have no family.*'typical'"):
        gen.build_training_recipes(seed=7, count=3, classes=["basic"], families="household")


@pytest.mark.parametrize(
    "families,cls,family",
    [(s, c, f[0]) for s in gen.FAMILY_SETS for c in ("basic", "typical", "adversarial")
     for f in gen.family_table(s)[c]],
)  # fmt: skip
def test_every_training_family_draws_closed_graspable_objects(families, cls, family):
    """Three draws of each family (training and held-out) build closed volumes within the
    limits (a failing draw is redrawn by the catalogue; here none may fail three times in a
    row)."""
    _, generator, draw = next(f for f in gen.family_table(families)[cls] if f[0] == family)
    rng = np.random.default_rng(11)
    built = 0
    for _ in range(6):
        params, density = draw(rng)
        recipe = ObjectRecipe(family, cls, generator, params, density)
        try:
            gen.check_object(gen.create_mesh(generator, params), recipe)
        except MeshError as exc:
            assert "mass" in str(exc) or "extent" in str(exc), exc  # only size limits refuse
            continue
        built += 1
    assert built >= 3


def test_generated_variants_load_within_the_limits(tmp_path):
    manifest, objects = generate_objects(tmp_path, seed=3, count=3)
    oset = load_object_set("all", root=tmp_path)
    assert len(oset) == 3 and manifest["seed"] == 3
    assert not set(oset.names) & set(ENTRIES)
    entries = {e["name"]: e for e in manifest["objects"]}
    for spec in oset:
        _check_graspable(oset.load(spec.name), entries[spec.name])


def test_generator_refuses_broken_or_ungraspable_meshes():
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    recipe = ObjectRecipe("cube", "basic", "create_box_solid", {}, density_kg_m3=1000.0)
    gen.check_object(box, recipe)  # 125 g, 5 cm: fine
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-1], process=False)
    with pytest.raises(MeshError, match="basic/cube.*not a closed"):
        gen.check_object(open_box, recipe)
    heavy = ObjectRecipe("brick", "basic", "create_box_solid", {}, density_kg_m3=8000.0)
    with pytest.raises(MeshError, match="mass 1.000 kg"):
        gen.check_object(box, heavy)
    huge = trimesh.creation.box((0.4, 0.05, 0.01))
    with pytest.raises(MeshError, match="largest extent 0.4000"):
        gen.check_object(huge, recipe)
    with pytest.raises(MeshError, match="generator='create_blob'"):
        gen.create_mesh("create_blob", {})


def test_heightfield_solid_is_closed_with_the_integrated_volume():
    x = np.linspace(0.0, 0.04, 9)
    y = np.linspace(0.0, 0.02, 5)
    gx, _ = np.meshgrid(x, y, indexing="ij")
    z_top = 0.01 + 0.1 * gx  # a plane: the grid triangulates it exactly
    mesh = heightfield_solid(x, y, z_top, np.full_like(z_top, 0.002))
    assert mesh.is_volume
    # Mean thickness over the rectangle: 0.01 + 0.1 * 0.02 - 0.002.
    assert mesh.volume == pytest.approx(0.04 * 0.02 * (0.01 + 0.002 - 0.002), rel=1e-9)


def test_adversarial_surfaces_are_textured_on_both_faces():
    """Flat-faced resting poses would expose a sealable face; ridges go top and bottom."""
    obj = load_named_object("ridged_block")
    normals = obj.face_normals
    areas = obj.trimesh.area_faces
    horizontal = np.abs(normals[:, 2]) > 0.999
    assert areas[horizontal].sum() < 0.01 * areas.sum()


# ------------------------------------------------------------------------------ names


def test_unknown_names_suggest_close_matches():
    with pytest.raises(ValueError, match="did you mean 'adversarial'"):
        load_object_set("adverserial")
    with pytest.raises(ValueError, match="did you mean 'pybullet'"):
        load_object_set("pybulet")
    with pytest.raises(ValueError, match="did you mean 'box_cube'"):
        load_object_set("basic").load("box_cub")
    with pytest.raises(ValueError, match="did you mean 'torus'"):
        load_named_object("torsu")
    with pytest.raises(ValueError, match="did you mean 'duck_vhacd'"):
        load_pybullet_objects(names=["duck"])


def test_duplicate_names_in_a_set_are_refused(tmp_path):
    spec = ObjectSpec("a", "basic", tmp_path / "a.obj", mass_kg=0.1)
    with pytest.raises(ValueError, match="duplicate object names"):
        ObjectSet("x", (spec, spec))


# ------------------------------------------------------------------------------ pybullet


def test_rpy_matrix_follows_urdf_fixed_axes():
    np.testing.assert_allclose(_rpy_matrix([0, 0, np.pi / 2]) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(_rpy_matrix([np.pi / 2, 0, 0]) @ [0, 1, 0], [0, 0, 1], atol=1e-12)
    # Roll first, then yaw: x stays x under roll, then yaw takes it to y.
    R = _rpy_matrix([np.pi / 2, 0, np.pi / 2])
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(R @ [0, 1, 0], [0, 0, 1], atol=1e-12)


def _raw_extents(spec, kind="visual"):
    entry = spec.params[kind][0]
    raw = trimesh.load(spec.params["data_root"] + "/" + entry["file"], force="mesh")
    return raw.extents * np.asarray(entry["scale"])


def test_pybullet_duck_has_the_urdf_scale_and_mass():
    oset = load_pybullet_objects(names=["duck_vhacd"])
    spec = oset.spec("duck_vhacd")
    assert spec.params["visual"][0]["scale"] == [0.05, 0.05, 0.05]
    duck = oset.load("duck_vhacd")
    assert duck.mass_kg == pytest.approx(0.1)
    np.testing.assert_allclose(duck.extents, _raw_extents(spec), rtol=1e-6)
    assert duck.trimesh.is_volume
    assert 0.05 < duck.extents.max() < 0.1  # a rubber duck, not a 1.7 m one


@pytest.mark.parametrize("name", ["random_000", "random_123", "random_777"])
def test_pybullet_random_urdfs_have_their_scale(name):
    spec = load_pybullet_objects(names=[name]).spec(name)
    scale = spec.params["visual"][0]["scale"]
    assert scale == [0.015, 0.015, 0.015]
    obj = load_named_object(spec)
    assert obj.mass_kg == pytest.approx(0.1)
    assert obj.trimesh.is_volume
    # Merging convex parts by a union keeps the bounding box.
    np.testing.assert_allclose(obj.extents, _raw_extents(spec), rtol=1e-5, atol=1e-7)


def test_pybullet_origin_rotation_is_applied():
    """lego.urdf's brick (about 0.032 x 0.023 x 0.032 with its studs) has rpy = (pi/2, 0, 0).

    Its visual mesh has a hole and unmerged edges that the repair ladder closes (it used to
    fall back to the collision box)."""
    lego = load_named_object("pybullet/lego")
    assert any("filled holes" in r for r in lego.repairs)
    np.testing.assert_allclose(np.sort(lego.extents), [0.023, 0.032, 0.032], atol=5e-4)
    np.testing.assert_allclose(lego.extents[2], 0.023, atol=1e-4)


def test_pybullet_set_lists_named_and_random_objects():
    everything = load_pybullet_objects()
    assert {"duck_vhacd", "teddy_vhacd", "mug", "cube_small", "sphere_small"} <= set(
        everything.names
    )
    assert sum(n.startswith("random_") for n in everything.names) >= 990
    named = load_pybullet_objects(include_random=False)
    assert not any(n.startswith("random_") for n in named.names)
    assert all(s.object_class == "pybullet" for s in named)
    assert load_object_set("pybullet").names == everything.names


def _write_urdf(folder, mesh_file, scale="1 1 1", xyz="0 0 0", mass="0.2"):
    urdf = folder / "thing.urdf"
    urdf.write_text(
        f"""<robot name="thing"><link name="base">
  <inertial><origin xyz="0 0 0"/><mass value="{mass}"/></inertial>
  <visual><origin rpy="0 0 0" xyz="{xyz}"/>
    <geometry><mesh filename="{mesh_file}" scale="{scale}"/></geometry></visual>
</link></robot>"""
    )
    return urdf


def test_multi_part_obj_is_merged_by_a_union(tmp_path):
    a = trimesh.creation.box((1.0, 1.0, 1.0))
    b = trimesh.creation.box((1.0, 1.0, 1.0))
    b.apply_translation((0.5, 0.0, 0.0))
    union = repair_mesh(trimesh.util.concatenate([a, b]), "auto")
    assert union.closed and union.mesh.volume == pytest.approx(1.5)

    trimesh.util.concatenate([a, b]).export(tmp_path / "two.obj")
    urdf = _write_urdf(tmp_path, "two.obj", scale="0.02 0.04 0.06", xyz="0.1 0 0")
    spec = _parse_urdf_spec("thing", urdf, tmp_path)
    obj = load_named_object(spec)
    np.testing.assert_allclose(obj.extents, [0.03, 0.04, 0.06], atol=1e-9)
    assert obj.trimesh.volume == pytest.approx(1.5 * 0.02 * 0.04 * 0.06)
    assert obj.bounds[0, 0] == pytest.approx(0.1 - 0.01)  # the origin's xyz is applied
    assert obj.mass_kg == pytest.approx(0.2)


def test_open_meshes_are_skipped_with_a_warning(tmp_path, caplog):
    box = trimesh.creation.box((1.0, 1.0, 1.0))
    trimesh.Trimesh(box.vertices, box.faces[:6]).export(tmp_path / "open.obj")
    bad = _parse_urdf_spec(
        "open_thing", _write_urdf(tmp_path, "open.obj", "0.05 0.05 0.05"), tmp_path
    )
    good = load_object_set("basic").spec("box_cube")
    with pytest.raises(MeshError, match="closed volume"):
        load_named_object(bad)
    with caplog.at_level(logging.WARNING, logger="suctionkit.objects"):
        loaded = ObjectSet("mixed", (good, bad)).load_all(skip_invalid=True)
    assert [o.name for o in loaded] == ["box_cube"]
    assert "open_thing" in caplog.text


def test_urdf_without_a_positive_mass_is_refused(tmp_path):
    trimesh.creation.box((0.05, 0.05, 0.05)).export(tmp_path / "box.obj")
    with pytest.raises(ValueError, match="positive mass"):
        _parse_urdf_spec("thing", _write_urdf(tmp_path, "box.obj", mass="0"), tmp_path)


def test_every_named_pybullet_object_loads_as_a_closed_volume():
    named = load_pybullet_objects(include_random=False)
    objects = named.load_all(skip_invalid=False)
    assert len(objects) == len(named) >= 9
    for obj, spec in zip(objects, named):
        assert obj.trimesh.is_volume, spec.name
        assert obj.mass_kg == pytest.approx(spec.mass_kg)
        assert 0.01 < obj.extents.max() < 0.25, spec.name


@pytest.mark.slow
def test_nearly_all_random_urdfs_load_and_the_rest_are_skipped_with_a_warning(caplog):
    with caplog.at_level(logging.WARNING, logger="suctionkit.objects"):
        valid = load_pybullet_objects(validate=True)
    skipped = NUM_RANDOM_URDFS + len(PYBULLET_NAMED) - len(valid)
    assert len(valid) >= 1000  # all but random_168 (NaN vertices)
    assert caplog.text.count("skipping pybullet object") == skipped


def _seal_fraction(name, n=300):
    from suctionkit.contact import compute_seal, sample_surface_grasps

    rng = np.random.default_rng(0)
    obj = load_named_object(name)
    return float(np.mean(compute_seal(obj, sample_surface_grasps(obj, n, rng), rng=rng).sealed))


def test_adversarial_objects_have_few_sealable_points_and_basic_ones_many():
    """The classes mean what the paper says under the project's own seal model."""
    for name in ("box_flat", "plate_thin", "cylinder_tall"):
        assert _seal_fraction(name) > 0.5, name
    for name in ("ridged_block", "corrugated_block", "pyramid_cluster", "dimpled_sphere"):
        assert _seal_fraction(name) < 0.1, name
    for name in ("lattice_cube", "perforated_block", "heat_sink", "thin_rod"):
        assert _seal_fraction(name) < 0.1, name


# ------------------------------------------------------------------------------ corpus

# Refused before the repair ladder, measured on this project's machine: by the URDF loader
# (14) and by suctionkit.load_object on the random meshes themselves (23).
REFUSED_BEFORE_URDF = [86, 168, 316, 338, 378, 395, 444, 505, 703, 748, 782, 806, 895, 990]
REFUSED_BEFORE_MESH = [37, 99, 110, 121, 168, 230, 295, 302, 315, 384, 395, 429, 433, 439, 454,
                       523, 720, 741, 782, 815, 824, 853, 922]  # fmt: skip
UNLOADABLE = {168: "NaN or infinite"}  # every vertex of its visual and collision mesh is NaN


@pytest.mark.slow
def test_every_pybullet_mesh_loads_or_raises_a_mesh_error(capsys):
    """Every mesh of every URDF in pybullet_data goes through suctionkit.load_object; the only
    exception allowed is MeshError, and it names the file."""
    from suctionkit.mesh import load_object as load_mesh
    from suctionkit.objects.pybullet import list_urdf_meshes

    rows = list_urdf_meshes()
    closed, repaired, refused = 0, 0, []
    for path, scale, _ in rows:
        try:
            obj = load_mesh(path, scale=scale, compute_poses=False)
        except MeshError as exc:
            assert str(path) in str(exc)
            refused.append(str(exc))
            continue
        assert obj.trimesh.is_watertight and obj.trimesh.volume > 0, path
        closed += 1
        repaired += bool(obj.repairs)
    missing = sum("no such mesh file" in r for r in refused)
    with capsys.disabled():
        print(
            f"\npybullet_data: {len(rows)} URDF meshes, {closed} load closed ({repaired} "
            f"repaired), {len(refused)} refused ({missing} files missing)"
        )
    assert closed >= 0.9 * (len(rows) - missing)


@pytest.mark.slow
@pytest.mark.parametrize("index", sorted(set(REFUSED_BEFORE_URDF) | set(REFUSED_BEFORE_MESH)))
def test_random_urdfs_refused_before_now_load_under_auto(index):
    from suctionkit.mesh import load_object as load_mesh

    name = f"random_{index:03d}"
    spec = load_pybullet_objects(names=[name]).spec(name)
    mesh_file = f"{spec.params['data_root']}/random_urdfs/{index:03d}/{index:03d}.obj"
    if index in UNLOADABLE:
        with pytest.raises(MeshError, match=UNLOADABLE[index]):
            load_named_object(spec)
        return
    obj = load_named_object(spec)
    assert obj.trimesh.is_watertight and obj.trimesh.volume > 0
    mesh = load_mesh(mesh_file, scale=0.015, compute_poses=False)
    assert mesh.trimesh.is_watertight and mesh.trimesh.volume > 0


def test_pybullet_test_set_is_random_urdfs_900_to_999():
    pytest.importorskip("pybullet_data")
    held_out = load_object_set("pybullet-test")
    assert held_out.name == "pybullet-test"
    assert held_out.names == tuple(f"random_{i:03d}" for i in range(900, 1000))
