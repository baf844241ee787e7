"""The catalogue of object families: every generator by name, the bundled recipes (seed 0),
and new objects of other families for training and validation.

``build_recipes(default_rng(0))`` lists the bundled objects of ``fixtures/objects`` (the test
set). :func:`build_training_recipes` draws new objects from the training families of
:mod:`suctionkit.objects.novel`, none of which the test set holds, for dataset generation and
tuning.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from suctionkit.errors import ConfigError, MeshError, did_you_mean
from suctionkit.objects import (
    adversarial,
    basic,
    heldout,
    heldout_curved,
    heldout_smooth,
    household,
    novel,
    typical,
)
from suctionkit.objects.classes import OBJECT_CLASSES
from suctionkit.objects.primitives import trimesh_module
from suctionkit.objects.recipes import LIMITS, Limits, ObjectRecipe, mm

GENERATOR_VERSION = "1.0"
"""Bumped whenever a generator function or the recipe list changes the written meshes."""
TRAINING_FAMILIES_VERSION = "2.0"
"""Version of the training families (:mod:`suctionkit.objects.novel`), recorded in generated
manifests as ``training_families_version``; bumped whenever they change the written meshes.
1.0 was the scaled copies of the bundled families, withdrawn: they copied the test set."""

GENERATORS: dict[str, Callable] = {
    f.__name__: f
    for module in (
        basic,
        typical,
        adversarial,
        novel,
        household,
        heldout,
        heldout_curved,
        heldout_smooth,
    )
    for f in module.GENERATORS
}
"""Generator functions by name, as recorded in the manifest's ``generator`` field."""

BASIC_JITTER = (0.92, 1.08)
"""Range of the factor the Basic solids' dimensions are jittered by in the bundled recipes."""
VARIANT_DENSITY = (0.85, 1.15)
"""Range of the factor a training object's drawn density is multiplied by."""
VARIANT_ATTEMPTS = 20
"""Draws tried per training object before its family is reported as unable to fit the
limits."""


def build_recipes(rng: np.random.Generator) -> list[ObjectRecipe]:
    """The bundled objects, with parameters drawn from ``rng`` where they vary.

    Basic solids' dimensions are jittered by +-8 % about their nominal sizes; random surfaces get
    an integer seed. Everything else is fixed. The classes draw from ``rng`` in the order Basic,
    Typical, Adversarial.

    Parameters
    ----------
    rng : numpy.random.Generator

    Returns
    -------
    list of ObjectRecipe
    """

    def jitter(dims):
        return mm(np.asarray(dims) * rng.uniform(*BASIC_JITTER, size=np.shape(dims)))

    recipes: list[ObjectRecipe] = []

    def add(name, cls, generator, density=None, mass=None, **params):
        recipes.append(ObjectRecipe(name, cls, generator, params, density, mass))

    basic.add_recipes(add, jitter, rng)
    typical.add_recipes(add, jitter, rng)
    adversarial.add_recipes(add, jitter, rng)
    return recipes


FAMILY_SETS = ("training", "household", "held-out", "held-out-curved", "held-out-smooth")
"""Which families :func:`build_training_recipes` draws from: ``"training"``
(:mod:`suctionkit.objects.novel`, for datasets and validation), ``"household"``
(:mod:`suctionkit.objects.household`, open containers and rounded solids, added to datasets in
round 11 with a stream of their own) or ``"held-out"`` (:mod:`suctionkit.objects.heldout`,
validation only: no network trains on them) or ``"held-out-curved"``
(:mod:`suctionkit.objects.heldout_curved`, smooth lobed Adversarial solids, validation only,
added in round 15) or ``"held-out-smooth"`` (:mod:`suctionkit.objects.heldout_smooth`, light
smooth convex Adversarial pebbles, validation only, added in round 17)."""
HELD_OUT_FAMILY_SETS = ("held-out", "held-out-curved", "held-out-smooth")
"""The family sets for validation only: no dataset draws them, ``dataset generate`` refuses them."""
FAMILY_STREAMS = {
    "training": 2,
    "held-out": 3,
    "household": 4,
    "held-out-curved": 5,
    "held-out-smooth": 6,
}
"""The second word of each family set's random stream (``default_rng([seed, stream])``)."""


def family_table(families: str = "training") -> dict:
    """The ``{class: ((family, generator, draw), ...)}`` table of a family set."""
    if families not in FAMILY_SETS:
        raise ConfigError(
            f"families={families!r} is unknown{did_you_mean(families, FAMILY_SETS)} "
            f"(known: {list(FAMILY_SETS)})"
        )
    modules = {
        "training": novel,
        "household": household,
        "held-out": heldout,
        "held-out-curved": heldout_curved,
        "held-out-smooth": heldout_smooth,
    }
    return modules[families].FAMILIES


def build_training_recipes(
    seed: int,
    count: int,
    classes: Sequence[str] = OBJECT_CLASSES,
    limits: Limits = LIMITS,
    families: str = "training",
) -> list[ObjectRecipe]:
    """New objects for training and validation, from families the test set does not hold.

    Object ``i`` belongs to class ``classes[i % len(classes)]`` and to the next family of that
    class (:data:`suctionkit.objects.novel.FAMILIES`, visited in a seeded order, in turn); its
    parameters and density are drawn by the family's draw function, and its density (or mass)
    is then multiplied by a factor in :data:`VARIANT_DENSITY`. A draw whose mesh falls outside
    ``limits`` is drawn again (at most :data:`VARIANT_ATTEMPTS` times). No family is one of
    the bundled (test) objects', so no object is a scaled or reseeded copy of a test object
    (``tests/test_objects.py`` checks it with scale-invariant shape descriptors).

    Parameters
    ----------
    seed : int
        Seeds every draw; the same seed gives the same recipes. The presets use seeds other
        than 0 (the bundled test set's seed), one per role.
    count : int
        Number of objects, spread over the classes in turn.
    classes : sequence of str
        Any of :data:`~suctionkit.objects.classes.OBJECT_CLASSES`.
    limits : Limits
    families : str
        One of :data:`FAMILY_SETS`: the training families (the default) or the held-out
        families of :mod:`suctionkit.objects.heldout`, for validation on shapes no network
        has trained on, or the household families (same seed, other objects: the sets never
        share a family). Classes a set has no family of are left out.

    Returns
    -------
    list of ObjectRecipe
        Named ``<family>_s<seed>_<i>`` (e.g. ``superquadric_s7_0002``), unique.

    Raises
    ------
    ConfigError
        A bad ``count`` or unknown class.
    MeshError
        A family could not be drawn within ``limits``.
    """
    table = family_table(families)
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ConfigError(f"count={count!r} must be a positive integer")
    classes = list(dict.fromkeys(classes))
    for cls in classes:
        if cls not in OBJECT_CLASSES:
            raise ConfigError(
                f"class {cls!r} is unknown{did_you_mean(cls, OBJECT_CLASSES)} "
                f"(known: {list(OBJECT_CLASSES)})"
            )
    classes = [cls for cls in classes if table[cls]]
    if not classes:
        raise ConfigError(
            f"the {families} families have no family of the classes asked for "
            f"(they have: {[c for c in OBJECT_CLASSES if table[c]]})"
        )
    # Stream 2: neither the bundled (seed 0) draws nor the former scaled-variant stream 1;
    # the other family sets have streams of their own.
    rng = np.random.default_rng([int(seed), FAMILY_STREAMS[families]])
    order = {cls: rng.permutation(len(table[cls])) for cls in classes}
    recipes = []
    for i in range(int(count)):
        cls = classes[i % len(classes)]
        j = i // len(classes)
        family, generator, draw = table[cls][order[cls][j % len(table[cls])]]
        recipes.append(_draw_recipe(f"{family}_s{seed}_{i:04d}", cls, generator, draw, rng, limits))
    return recipes


def _draw_recipe(name, cls, generator, draw, rng, limits: Limits) -> ObjectRecipe:
    reasons = []
    for _ in range(VARIANT_ATTEMPTS):
        params, density = draw(rng)
        factor = float(rng.uniform(*VARIANT_DENSITY))
        recipe = ObjectRecipe(name, cls, generator, params, round(density * factor, 1))
        try:
            check_object(create_mesh(recipe.generator, recipe.params), recipe, limits)
        except (MeshError, ValueError) as exc:
            reasons.append(str(exc))
            continue
        return recipe
    raise MeshError(
        f"{name}: no draw of family {generator!r} fits the limits in {VARIANT_ATTEMPTS} "
        f"attempts (last: {reasons[-1]})"
    )


def create_mesh(generator: str, params: dict):
    """Build one object's mesh from its manifest entry, with its centre of mass at the origin.

    Parameters
    ----------
    generator : str
        A key of :data:`GENERATORS`.
    params : dict
        Keyword arguments of that generator, exactly as recorded in the manifest.

    Returns
    -------
    trimesh.Trimesh
        Closed, outward-oriented, in metres, translated so that its volume centroid is at the
        origin.
    """
    trimesh = trimesh_module()
    if generator not in GENERATORS:
        raise MeshError(f"generator={generator!r} is unknown; known: {sorted(GENERATORS)}")
    mesh = GENERATORS[generator](**params)
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)
    trimesh.repair.fix_normals(mesh)
    if mesh.is_volume:
        mesh.apply_translation(-mesh.center_mass)
    return mesh


def check_object(mesh, recipe: ObjectRecipe, limits: Limits = LIMITS):
    """Validate a generated mesh as suctionkit will load it; raise :class:`MeshError` if not.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        From :func:`create_mesh`.
    recipe : ObjectRecipe
        Supplies the name (for messages), the class, and the mass or density.
    limits : Limits
        Closed volume, face count, largest and smallest extent, mass, and the centre of mass
        at the origin are checked.

    Returns
    -------
    ObjectModel
        The mesh as :func:`suctionkit.mesh.create_object` builds it, with the recipe's mass.
    """
    from suctionkit.mesh import create_object

    label = f"{recipe.object_class}/{recipe.name}"
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
        raise MeshError(
            f"{label}: generated mesh is not a closed outward volume (watertight="
            f"{mesh.is_watertight}, winding consistent={mesh.is_winding_consistent}, "
            f"volume={mesh.volume:.3g})"
        )
    if len(mesh.faces) > limits.max_faces:
        raise MeshError(f"{label}: {len(mesh.faces)} faces; at most {limits.max_faces} accepted")
    obj = create_object(
        mesh,
        name=recipe.name,
        mass_kg=recipe.mass_kg,
        density_kg_m3=recipe.density_kg_m3,
        compute_poses=True,
    )
    extents = np.sort(obj.extents)
    if not limits.min_extent_m <= extents[-1] <= limits.max_extent_m:
        raise MeshError(
            f"{label}: largest extent {extents[-1]:.4f} m is outside "
            f"[{limits.min_extent_m}, {limits.max_extent_m}] m"
        )
    if extents[0] < limits.min_thickness_m:
        raise MeshError(
            f"{label}: smallest extent {extents[0]:.4f} m is below {limits.min_thickness_m} m"
        )
    if not limits.min_mass_kg <= obj.mass_kg <= limits.max_mass_kg:
        raise MeshError(
            f"{label}: mass {obj.mass_kg:.3f} kg is outside "
            f"[{limits.min_mass_kg}, {limits.max_mass_kg}] kg"
        )
    if np.linalg.norm(obj.center_of_mass) > 1e-6:
        raise MeshError(f"{label}: centre of mass {obj.center_of_mass} is not at the origin")
    return obj
