"""Tiny object folders and specs for the dataset tests."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import trimesh

from suctionkit.mesh import load_object


@dataclass(frozen=True)
class MeshSpec:
    """A mesh file as the generator sees an object (name, class, load())."""

    name: str
    path: Path
    object_class: str = "unclassified"
    mass_kg: float = 0.2

    def load(self):
        return load_object(self.path, mass_kg=self.mass_kg, name=self.name)


def write_tiny_objects(folder: Path, broken: bool = False) -> list[MeshSpec]:
    """A box, a cylinder and a capsule as OBJ/STL/PLY files (and a broken file on request)."""
    folder.mkdir(parents=True, exist_ok=True)
    meshes = {
        "box.obj": trimesh.creation.box((0.08, 0.06, 0.04)),
        "can.stl": trimesh.creation.cylinder(radius=0.03, height=0.08, sections=48),
        "pill.ply": trimesh.creation.capsule(height=0.06, radius=0.02, count=(16, 16)),
    }
    specs = []
    for name, mesh in meshes.items():
        mesh.export(folder / name)
        specs.append(MeshSpec(Path(name).stem, folder / name))
    if broken:
        (folder / "broken.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
        specs.append(MeshSpec("broken", folder / "broken.obj"))
    return specs
