"""The objects that ship with pybullet (``pybullet_data``), read at run time.

Its 1,000 ``random_urdfs`` and a few named objects (duck, teddy, mug, lego brick, ...), each read
by :mod:`suctionkit.objects.urdf`. The mass is the URDF's ``<mass>``; the centre of mass is the
mesh's volume centroid (uniform density; the URDF's inertial origin is kept in
``spec.params["urdf_inertial_xyz"]``). ``random_urdfs`` 900-999 are held out as test objects:
train on 000-799 and validate on 800-899.
"""

from __future__ import annotations

import functools
import logging
import re
from collections.abc import Sequence
from pathlib import Path

from suctionkit.errors import MeshError, ObjectSetError, did_you_mean
from suctionkit.objects.classes import PYBULLET_CLASS
from suctionkit.objects.spec import ObjectSet, ObjectSpec, load_spec
from suctionkit.objects.urdf import read_urdf
from suctionkit.repair import DEFAULT_REPAIR

log = logging.getLogger(__name__)

NUM_RANDOM_URDFS = 1000
PYBULLET_NAMED = {
    "duck_vhacd": "duck_vhacd.urdf",
    "teddy_vhacd": "teddy_vhacd.urdf",
    "mug": "objects/mug.urdf",
    "lego": "lego/lego.urdf",
    "cube_small": "cube_small.urdf",
    "sphere_small": "sphere_small.urdf",
    "jenga": "jenga/jenga.urdf",
    "domino": "domino/domino.urdf",
    "block": "block.urdf",
}
"""Named single-body objects of ``pybullet_data`` (name -> URDF path inside the package)."""
RANDOM_URDF_PATTERN = re.compile(r"^random_(\d{3})$")


def pybullet_data_path() -> Path:
    """The installed ``pybullet_data`` folder (``MissingExtraError`` without the sim extra)."""
    from suctionkit.errors import require

    return Path(require("pybullet_data", "sim").getDataPath())


def load_pybullet_objects(
    names: Sequence[str] | None = None,
    include_random: bool = True,
    validate: bool = False,
    repair: str = DEFAULT_REPAIR,
) -> ObjectSet:
    """The objects that ship with pybullet, read from the installed ``pybullet_data``.

    Parameters
    ----------
    names : sequence of str, optional
        Only these objects: keys of :data:`PYBULLET_NAMED` and/or ``"random_NNN"``. Default: all
        named objects, plus the random ones if ``include_random``.
    include_random : bool
        With ``names=None``, also include the 1,000 ``random_urdfs/NNN/NNN.urdf``.
    validate : bool
        Load every object now (slow for the random ones: seconds per hundred) and skip, with a
        warning, those that cannot be made a closed volume. Without it only URDFs that cannot
        be parsed are skipped; :meth:`ObjectSet.load_all` skips broken meshes later.
    repair : str
        Repair mode the meshes are loaded with (:data:`suctionkit.repair.REPAIR_MODES`).

    Returns
    -------
    ObjectSet
        Named ``"pybullet"``; every spec has ``object_class="pybullet"``, ``path`` the URDF.

    Raises
    ------
    ObjectSetError
        An unknown name in ``names`` (with close matches).
    MissingExtraError
        pybullet is not installed.
    """
    data = pybullet_data_path().resolve()
    if names is None:
        wanted = list(PYBULLET_NAMED)
        if include_random:
            wanted += [f"random_{i:03d}" for i in range(NUM_RANDOM_URDFS)]
    else:
        wanted = list(names)
    specs = []
    for name in wanted:
        _pybullet_urdf(name)  # unknown names raise even when others are skipped
        try:
            spec = _pybullet_spec(name, data, repair)
        except (ObjectSetError, MeshError) as exc:
            if names is not None:
                raise
            log.warning("skipping pybullet object %s: %s", name, exc)
            continue
        if validate:
            try:
                load_spec(spec)
            except MeshError as exc:
                log.warning("skipping pybullet object %s: %s", name, exc)
                continue
        specs.append(spec)
    return ObjectSet("pybullet", tuple(specs))


@functools.lru_cache(maxsize=2 * NUM_RANDOM_URDFS)
def _pybullet_spec(name: str, data: Path, repair: str = DEFAULT_REPAIR) -> ObjectSpec:
    return create_urdf_spec(name, data / _pybullet_urdf(name), data, repair=repair)


def create_urdf_spec(
    name: str, urdf: Path, data: Path, repair: str = DEFAULT_REPAIR, object_class=PYBULLET_CLASS
) -> ObjectSpec:
    """The spec of a single-body URDF whose meshes are stored relative to ``data``."""
    params = read_urdf(urdf, data)
    return ObjectSpec(
        name=name,
        object_class=object_class,
        path=urdf,
        mass_kg=params.pop("mass_kg"),
        repair=repair,
        params=params,
    )


def _pybullet_urdf(name: str) -> str:
    if name in PYBULLET_NAMED:
        return PYBULLET_NAMED[name]
    match = RANDOM_URDF_PATTERN.match(name)
    if match and int(match.group(1)) < NUM_RANDOM_URDFS:
        return f"random_urdfs/{match.group(1)}/{match.group(1)}.urdf"
    raise ObjectSetError(
        f"pybullet object {name!r} is unknown{did_you_mean(name, list(PYBULLET_NAMED))} "
        f"(known: {sorted(PYBULLET_NAMED)} and 'random_000' ... 'random_{NUM_RANDOM_URDFS - 1}')"
    )


def list_urdf_meshes(data: Path | None = None) -> list[tuple[Path, float, Path]]:
    """Every mesh file that a URDF in ``pybullet_data`` names, with its scale.

    Returns
    -------
    list of (mesh path, scale, URDF)
        One row per distinct (file, scale), sorted; the scale is the mean of the URDF's
        ``scale`` attribute (1 without one). Files that do not exist are listed too (loading
        them raises :class:`~suctionkit.errors.MeshError`); URDFs that are not XML are left out.
    """
    import xml.etree.ElementTree as ET

    data = (data or pybullet_data_path()).resolve()
    rows: dict[tuple[Path, float], Path] = {}
    for urdf in sorted(data.rglob("*.urdf")):
        try:
            root = ET.parse(urdf).getroot()
        except (OSError, ET.ParseError):
            continue
        for element in root.iter("mesh"):
            filename = element.get("filename")
            if not filename:
                continue
            try:
                scale = [float(v) for v in (element.get("scale") or "1").split()]
            except ValueError:
                continue
            key = ((urdf.parent / filename).resolve(), float(sum(scale) / len(scale)))
            rows.setdefault(key, urdf)
    return [(path, scale, urdf) for (path, scale), urdf in sorted(rows.items())]
