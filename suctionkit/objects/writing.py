"""Writing object sets: deterministic OBJ text, the manifest, and :func:`generate_objects`.

``suctionkit objects generate`` (seed 0) rebuilds the bundled sets in ``fixtures/objects``;
``--seed S --count N`` writes new objects of the training families
(:mod:`suctionkit.objects.novel`, none of them in the test set) for training and validation.
A mesh that is not a closed, outward-oriented volume, that is too large or too finely
tessellated, or whose mass or size is outside the graspable range is refused (nothing is written
for it and generation fails).
"""

from __future__ import annotations

import io
import json
import logging
import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from suctionkit.errors import MeshError, did_you_mean
from suctionkit.objects.catalog import (
    GENERATOR_VERSION,
    HELD_OUT_FAMILY_SETS,
    TRAINING_FAMILIES_VERSION,
    build_recipes,
    build_training_recipes,
    check_object,
    create_mesh,
)
from suctionkit.objects.classes import BUNDLED_ROOT, MANIFEST_NAME, OBJECT_CLASSES
from suctionkit.objects.recipes import LIMITS, Limits

log = logging.getLogger(__name__)

GENERATOR_COMMAND = "suctionkit objects generate"
"""Recorded as the manifest's ``generator``."""


def to_obj_text(mesh, header: Sequence[str] = ()) -> str:
    """A minimal, deterministic Wavefront OBJ (vertices in metres, 1-based faces)."""
    buf = io.StringIO()
    for line in header:
        buf.write(f"# {line}\n")
    np.savetxt(buf, np.asarray(mesh.vertices), fmt="v %.8f %.8f %.8f")
    np.savetxt(buf, np.asarray(mesh.faces) + 1, fmt="f %d %d %d")
    return buf.getvalue().replace("v -0.00000000", "v 0.00000000")


def to_manifest_text(manifest: dict) -> str:
    """The manifest as indented JSON with lists of numbers kept on one line."""
    text = json.dumps(manifest, indent=1)
    flat = re.compile(r"\[\s+([-+0-9.eE,\s]+?)\s+\]")
    return (
        flat.sub(lambda m: "[" + ", ".join(v.strip() for v in m.group(1).split(",")) + "]", text)
        + "\n"
    )


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def generate_objects(
    out: str | Path = BUNDLED_ROOT,
    seed: int = 0,
    names: Sequence[str] | None = None,
    limits: Limits = LIMITS,
    count: int | None = None,
    classes: Sequence[str] = OBJECT_CLASSES,
    families: str = "training",
):
    """Build, check and write objects and their manifest.

    Without ``count``: the bundled objects, whose parameters ``seed`` draws (seed 0 rebuilds
    ``fixtures/objects`` byte for byte). With ``count``: that many new objects of the training
    families, drawn by :func:`~suctionkit.objects.catalog.build_training_recipes`; none of
    their families is in the bundled test set (for training and validation).

    Parameters
    ----------
    out : str or Path
        Output folder; meshes go to ``out/<class>/<name>.obj`` and the manifest to
        ``out/manifest.json``.
    seed : int
        Seeds the parameter draws (see :func:`build_recipes`).
    names : sequence of str, optional
        Only these objects (the manifest then lists only them).
    limits : Limits
    count : int, optional
        Generate this many new objects instead of the bundled ones.
    classes : sequence of str
        With ``count``: the classes to draw from, in turn.
    families : str
        With ``count``: ``"training"``, ``"household"`` (see
        :mod:`suctionkit.objects.household`) or ``"held-out"`` (validation only; see
        :mod:`suctionkit.objects.heldout`), recorded as the manifest's ``families``.

    Returns
    -------
    manifest : dict
    objects : dict of str to ObjectModel
        The written objects as loaded back from disk, by name.

    Raises
    ------
    MeshError
        If a bundled object fails its checks; nothing of that object is written. A generated
        object (``count``) that fails them, or that the copy test of
        :mod:`suctionkit.objects.twins` finds to be a scaled copy of a test mesh, is skipped
        instead and listed under the manifest's ``skipped`` with the reason.
    """

    out = Path(out)
    if count is None:
        recipes = build_recipes(np.random.default_rng(seed))
        description = "suctionkit bundled object sets (paper Sec. VII-A classes)"
    else:
        recipes = build_training_recipes(seed, count, classes, limits, families)
        description = (
            f"suctionkit generated objects: {count} new objects of the {families} families, "
            f"none in the test set ({', '.join(dict.fromkeys(classes))}), seed {seed}"
        )
        if families in HELD_OUT_FAMILY_SETS:
            description += "; for validation only, never for training"
    if names is not None:
        unknown = sorted(set(names) - {r.name for r in recipes})
        if unknown:
            raise MeshError(
                f"names={unknown} are not among the objects to generate"
                f"{did_you_mean(unknown[0], [r.name for r in recipes])}"
            )
        recipes = [r for r in recipes if r.name in set(names)]
    entries, objects, skipped = [], {}, []
    for recipe in recipes:
        try:
            entry, loaded = _write_recipe(out, recipe, limits, count is None)
        except MeshError as exc:
            if count is None:
                raise  # the bundled sets are exact: every object must be written
            # A new variant that does not survive writing (or copies a test mesh) is dropped,
            # not the whole set, and the manifest says so.
            log.warning("skipping generated object %s: %s", recipe.name, exc)
            skipped.append({"name": recipe.name, "reason": str(exc)})
            continue
        objects[recipe.name] = loaded
        entries.append(entry)
        log.info(
            "%s/%s: %d faces, %.0f g, extents %s mm",
            recipe.object_class,
            recipe.name,
            loaded.num_faces,
            1000 * loaded.mass_kg,
            np.round(1000 * loaded.extents).astype(int).tolist(),
        )
    manifest = {
        "description": description,
        "generator": GENERATOR_COMMAND,
        "generator_version": GENERATOR_VERSION,
        "seed": int(seed),
        **({} if count is None else _family_fields(families)),
        "units": "m",
        "frame": "origin at the centre of mass (uniform density volume centroid)",
        "objects": entries,
        **({"skipped": skipped} if skipped else {}),
    }
    write_atomic(out / MANIFEST_NAME, to_manifest_text(manifest))
    return manifest, objects


def _family_fields(families: str) -> dict:
    """The manifest fields that say which family set a generated folder was drawn from."""
    if families == "training":
        return {"training_families_version": TRAINING_FAMILIES_VERSION}
    if families == "household":
        from suctionkit.objects.household import HOUSEHOLD_FAMILIES_VERSION

        return {"families": families, "household_families_version": HOUSEHOLD_FAMILIES_VERSION}
    if families == "held-out-curved":
        from suctionkit.objects.heldout_curved import HELD_OUT_CURVED_FAMILIES_VERSION

        return {
            "families": families,
            "held_out_curved_families_version": HELD_OUT_CURVED_FAMILIES_VERSION,
        }
    if families == "held-out-smooth":
        from suctionkit.objects.heldout_smooth import HELD_OUT_SMOOTH_FAMILIES_VERSION

        return {
            "families": families,
            "held_out_smooth_families_version": HELD_OUT_SMOOTH_FAMILIES_VERSION,
        }
    from suctionkit.objects.heldout import HELD_OUT_FAMILIES_VERSION

    return {"families": families, "held_out_families_version": HELD_OUT_FAMILIES_VERSION}


def _write_recipe(out: Path, recipe, limits: Limits, bundled: bool):
    """Build, check and write one object; returns its manifest entry and the loaded object."""
    from suctionkit.mesh import load_object

    mesh = create_mesh(recipe.generator, recipe.params)
    check_object(mesh, recipe, limits)
    rel = Path(recipe.object_class) / f"{recipe.name}.obj"
    if not bundled:
        from suctionkit.objects.twins import bundled_descriptors, copy_of, shape_descriptor

        twins = copy_of(shape_descriptor(mesh), bundled_descriptors())
        if twins:
            raise MeshError(
                f"{rel}: a scaled copy of the test mesh {twins[0]} by the copy test of "
                "suctionkit.objects.twins; a test object's copy never trains or tunes anything, "
                "so it is not written"
            )
    text = to_obj_text(
        mesh,
        header=[
            f"suctionkit {'bundled' if bundled else 'generated'} object "
            f"{recipe.name} ({recipe.object_class})",
            f"generator {recipe.generator} version {GENERATOR_VERSION}; units m; "
            "origin at the centre of mass",
        ],
    )
    if len(text.encode()) > limits.max_file_bytes:
        raise MeshError(
            f"{rel}: {len(text.encode())} bytes; at most {limits.max_file_bytes} accepted"
        )
    (out / recipe.object_class).mkdir(parents=True, exist_ok=True)
    write_atomic(out / rel, text)
    loaded = load_object(
        out / rel,
        mass_kg=recipe.mass_kg,
        density_kg_m3=recipe.density_kg_m3,
        name=recipe.name,
    )
    if abs(loaded.trimesh.volume - mesh.volume) > 1e-6 * mesh.volume + 1e-12:
        (out / rel).unlink()
        raise MeshError(f"{rel}: volume changed when read back; the file was removed")
    entry = {
        "name": recipe.name,
        "class": recipe.object_class,
        "file": rel.as_posix(),
    }
    if recipe.mass_kg is not None:
        entry["mass_kg"] = recipe.mass_kg
    else:
        entry["density_kg_m3"] = recipe.density_kg_m3
    entry.update(
        generator=recipe.generator,
        params=recipe.params,
        computed={
            "mass_kg": round(loaded.mass_kg, 5),
            "volume_m3": float(f"{loaded.trimesh.volume:.6g}"),
            "extents_m": np.round(loaded.extents, 5).tolist(),
            "num_faces": int(loaded.num_faces),
        },
    )
    return entry, loaded
