"""One entry point to every object source: bundled sets, pybullet's objects, your folders.

Example
-------
>>> from suctionkit.objects import load_object_set
>>> basic = load_object_set("basic")
>>> len(basic) >= 25
True
>>> obj = basic.load(basic.names[0])
"""

from __future__ import annotations

from pathlib import Path

from suctionkit.errors import ObjectSetError, did_you_mean
from suctionkit.mesh import ObjectModel
from suctionkit.objects.bundled import load_bundled_set
from suctionkit.objects.classes import IMPOSSIBLE, OBJECT_CLASSES
from suctionkit.objects.folder import is_object_folder, load_object_folder
from suctionkit.objects.pybullet import (
    PYBULLET_NAMED,
    RANDOM_URDF_PATTERN,
    load_pybullet_objects,
)
from suctionkit.objects.spec import ObjectSet, ObjectSpec, load_spec
from suctionkit.repair import DEFAULT_REPAIR

OBJECT_SET_NAMES = (*OBJECT_CLASSES, IMPOSSIBLE, "all", "pybullet", "pybullet-test")
PYBULLET_TEST_RANGE = range(900, 1000)
"""``random_urdfs`` held out as test objects (the ``pybullet-test`` set); 000-799 train and
800-899 validate."""
"""Named object sets; any existing folder path is accepted too (see
:mod:`suctionkit.objects.folder`)."""


def available_object_sets() -> list[str]:
    """Names understood by :func:`load_object_set` (besides folder paths).

    ``"basic"``, ``"typical"``, ``"adversarial"`` (bundled), ``"impossible"`` (bundled objects
    with no grasp the judge accepts), ``"all"`` (the three bundled classes together),
    ``"pybullet"`` (objects shipped with pybullet, when it is installed) and ``"pybullet-test"``
    (its ``random_urdfs`` 900-999, held out as test objects).
    """
    names = [*OBJECT_CLASSES, IMPOSSIBLE, "all"]
    try:
        import pybullet_data  # noqa: F401

        names.extend(["pybullet", "pybullet-test"])
    except ImportError:
        pass
    return names


def load_object_set(
    name: str | Path, root: str | Path | None = None, repair: str = DEFAULT_REPAIR
) -> ObjectSet:
    """An object set by name, or a folder of meshes by its path.

    Parameters
    ----------
    name : str or Path
        One of :func:`available_object_sets`, or a folder (:mod:`suctionkit.objects.folder`).
    root : str or Path, optional
        Folder with ``manifest.json`` for the bundled sets (default ``fixtures/objects``).
    repair : str
        Repair mode the meshes are loaded with (:data:`suctionkit.repair.REPAIR_MODES`).

    Raises
    ------
    ObjectSetError
        (a ``ValueError``) for an unknown name, with close matches, a broken manifest, or a
        folder without a loadable mesh.
    """
    name = str(name)
    if name == "pybullet":
        return load_pybullet_objects(repair=repair)
    if name == "pybullet-test":
        held_out = [f"random_{i:03d}" for i in PYBULLET_TEST_RANGE]
        return ObjectSet(name, load_pybullet_objects(names=held_out, repair=repair).specs)
    if name in OBJECT_SET_NAMES:
        return load_bundled_set(name, root, repair)
    if is_object_folder(name) or "/" in name or name.startswith("."):
        return load_object_folder(name, repair=repair)
    raise ObjectSetError(
        f"object set {name!r} is unknown{did_you_mean(name, OBJECT_SET_NAMES)} "
        f"(known: {list(OBJECT_SET_NAMES)}, or the path of a folder of meshes)"
    )


def load_named_object(spec_or_name: ObjectSpec | str, repair: str = DEFAULT_REPAIR) -> ObjectModel:
    """Load an object from its spec or by name, cached per process.

    Parameters
    ----------
    spec_or_name : ObjectSpec or str
        A spec, or the name of a bundled object (``"mug"``, ``"torus"``), optionally as
        ``"set/name"`` (``"pybullet/duck_vhacd"``, ``"pybullet/random_042"``). Bare names are
        looked up in the bundled sets first, then among pybullet's objects.
    repair : str
        Repair mode for a name (a spec carries its own).

    Returns
    -------
    ObjectModel
        Named after the spec, with the spec's mass (or density times volume). Shared between
        callers: do not mutate its arrays.

    Raises
    ------
    ObjectSetError
        Unknown name (with close matches).
    MeshError
        The mesh cannot be read or made a closed volume.
    """
    if isinstance(spec_or_name, ObjectSpec):
        return load_spec(spec_or_name)
    return load_spec(find_spec(spec_or_name, repair))


def find_spec(name: str, repair: str = DEFAULT_REPAIR) -> ObjectSpec:
    """The spec of a named object (see :func:`load_named_object`)."""
    if "/" in name:
        set_name, obj_name = name.split("/", 1)
        if set_name in OBJECT_SET_NAMES:
            return load_object_set(set_name, repair=repair).spec(obj_name)
    bundled = ObjectSet(  # every bundled object, the impossible ones too
        "bundled",
        load_bundled_set("all", repair=repair).specs
        + load_bundled_set(IMPOSSIBLE, repair=repair).specs,
    )
    if name in bundled:
        return bundled.spec(name)
    if name in PYBULLET_NAMED or RANDOM_URDF_PATTERN.match(name):
        return load_pybullet_objects(names=[name], repair=repair).spec(name)
    candidates = [*bundled.names, *PYBULLET_NAMED]
    raise ObjectSetError(
        f"object {name!r} is not a bundled or pybullet object{did_you_mean(name, candidates)} "
        "(pybullet's random objects are 'random_000' ... 'random_999')"
    )
