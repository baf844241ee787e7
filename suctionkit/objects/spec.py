"""Object specs and sets: where an object comes from and how heavy it is, loaded lazily.

An :class:`ObjectSpec` names one object (a mesh file or a URDF) with its class, mass or
density, scale and repair mode; :class:`ObjectSet` is an ordered, named collection of them.
Loading is cached per process and returns a shared :class:`~suctionkit.mesh.ObjectModel`.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from suctionkit.errors import MeshError, ObjectSetError, did_you_mean
from suctionkit.mesh import ObjectModel
from suctionkit.repair import DEFAULT_REPAIR

log = logging.getLogger(__name__)

LOAD_CACHE_SIZE = 2048
"""Objects kept loaded per process (pybullet's 1,000 random objects fit)."""


@dataclass(frozen=True)
class ObjectSpec:
    """Where one object comes from and how heavy it is; loading is deferred and cached.

    Attributes
    ----------
    name : str
        Unique within its set.
    object_class : str
        ``"basic"``, ``"typical"``, ``"adversarial"``, ``"unclassified"`` or ``"pybullet"``.
    path : Path
        The mesh file, or the URDF (pybullet).
    mass_kg : float or None
    density_kg_m3 : float or None
        At most one is set; with neither the mesh's volume times the default density is used.
    scale : float
        Multiplies the mesh's coordinates (0.001 for a file in millimetres).
    repair : str
        Repair mode of the loader (:data:`suctionkit.repair.REPAIR_MODES`).
    params : dict
        Bundled: the generator name and its exact parameters (``{"generator": ..., **params}``).
        pybullet: the parsed URDF geometry (see :func:`suctionkit.objects.urdf.read_urdf`).
        Folders: ``units`` when millimetres were detected. Not part of equality or hashing.
    """

    name: str
    object_class: str
    path: Path
    mass_kg: float | None = None
    density_kg_m3: float | None = None
    scale: float = 1.0
    repair: str = DEFAULT_REPAIR
    params: dict = field(default_factory=dict, compare=False, repr=False)

    def load(self) -> ObjectModel:
        """The object as an :class:`~suctionkit.mesh.ObjectModel` (cached per process)."""
        return load_spec(self)


@dataclass(frozen=True)
class ObjectSet:
    """A named, ordered collection of :class:`ObjectSpec`.

    Attributes
    ----------
    name : str
    specs : tuple of ObjectSpec
    skipped : tuple of (str, str)
        ``(file, reason)`` of what a loader could not use (object folders), for reports.
    """

    name: str
    specs: tuple[ObjectSpec, ...]
    skipped: tuple[tuple[str, str], ...] = ()

    def __post_init__(self):
        names = [s.name for s in self.specs]
        if len(set(names)) != len(names):
            dupes = sorted({n for n in names if names.count(n) > 1})
            raise ObjectSetError(f"object set {self.name!r}: duplicate object names {dupes}")

    def __len__(self) -> int:
        return len(self.specs)

    def __iter__(self) -> Iterator[ObjectSpec]:
        return iter(self.specs)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    @functools.cached_property
    def _index(self) -> dict[str, ObjectSpec]:
        return {s.name: s for s in self.specs}

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.specs)

    @property
    def classes(self) -> tuple[str, ...]:
        """The classes present, in order of first appearance."""
        return tuple(dict.fromkeys(s.object_class for s in self.specs))

    def spec(self, name: str) -> ObjectSpec:
        """The spec of one object; unknown names get a "did you mean" suggestion."""
        try:
            return self._index[name]
        except KeyError:
            raise ObjectSetError(
                f"object {name!r} is not in set {self.name!r}{did_you_mean(name, self.names)}"
            ) from None

    def load(self, name: str) -> ObjectModel:
        """Load one object by name (cached per process)."""
        return load_spec(self.spec(name))

    def subset(self, names: Sequence[str]) -> ObjectSet:
        """The named objects, in the given order."""
        return ObjectSet(self.name, tuple(self.spec(n) for n in names), self.skipped)

    def by_class(self, object_class: str) -> ObjectSet:
        """The objects of one class."""
        return ObjectSet(
            object_class, tuple(s for s in self.specs if s.object_class == object_class)
        )

    def with_repair(self, repair: str) -> ObjectSet:
        """The same objects loaded with another repair mode."""
        return ObjectSet(
            self.name,
            tuple(dataclasses.replace(s, repair=repair) for s in self.specs),
            self.skipped,
        )

    def load_all(self, skip_invalid: bool = True) -> list[ObjectModel]:
        """Load every object; with ``skip_invalid`` a broken one is logged and skipped.

        Raises
        ------
        MeshError
            If ``skip_invalid`` is False and an object cannot be made a closed volume.
        """
        out = []
        for spec in self.specs:
            try:
                out.append(load_spec(spec))
            except MeshError as exc:
                if not skip_invalid:
                    raise
                log.warning("skipping %s/%s: %s", self.name, spec.name, exc)
        return out


@functools.lru_cache(maxsize=LOAD_CACHE_SIZE)
def load_spec(spec: ObjectSpec) -> ObjectModel:
    """Load the object a spec names (cached per process; do not mutate the result).

    Raises
    ------
    MeshError
        The mesh cannot be read or made a closed volume under ``spec.repair``.
    """
    from suctionkit.mesh import load_object as load_mesh

    if spec.path.suffix.lower() == ".urdf":
        from suctionkit.objects.urdf import create_urdf_object

        return create_urdf_object(
            spec.name, spec.params, spec.mass_kg, source=str(spec.path), repair=spec.repair
        )
    obj = load_mesh(
        spec.path,
        mass_kg=spec.mass_kg,
        density_kg_m3=spec.density_kg_m3,
        scale=spec.scale,
        name=spec.name,
        repair=spec.repair,
    )
    units = spec.params.get("units")
    if units:
        obj = dataclasses.replace(obj, repairs=(units, *obj.repairs))
    return obj
