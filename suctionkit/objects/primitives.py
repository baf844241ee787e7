"""Mesh primitives the object recipes are built from: boxes, cylinders, revolutions,
extrusions of 2D profiles, height-field solids and boolean operations (manifold3d).

Lengths are in metres; every function returns a new ``trimesh.Trimesh`` (or a manifold3d
``CrossSection`` for the 2D profiles) and leaves its inputs alone.
"""

from __future__ import annotations

import numpy as np


def trimesh_module():
    """trimesh, imported on first use (importing suctionkit stays fast)."""
    import trimesh

    return trimesh


def from_manifold(solid):
    """A ``manifold3d.Manifold`` as a ``trimesh.Trimesh``."""
    mesh = solid.to_mesh()
    return trimesh_module().Trimesh(
        np.asarray(mesh.vert_properties)[:, :3].astype(np.float64),
        np.asarray(mesh.tri_verts).astype(np.int64),
        process=False,
    )


def union(meshes):
    """The boolean union of closed meshes (manifold3d)."""
    return trimesh_module().boolean.union(list(meshes), engine="manifold")


def difference(mesh, cutters):
    """``mesh`` minus every cutter (manifold3d)."""
    return trimesh_module().boolean.difference([mesh, *cutters], engine="manifold")


def intersection(meshes):
    """The boolean intersection of closed meshes (manifold3d)."""
    return trimesh_module().boolean.intersection(list(meshes), engine="manifold")


def translated(mesh, offset):
    """A copy moved by ``offset`` (3,) metres."""
    mesh = mesh.copy()
    mesh.apply_translation(np.asarray(offset, dtype=np.float64))
    return mesh


def rotated(mesh, angle_rad: float, axis):
    """A copy rotated by ``angle_rad`` about ``axis`` through the origin."""
    trimesh = trimesh_module()
    mesh = mesh.copy()
    mesh.apply_transform(trimesh.transformations.rotation_matrix(angle_rad, axis))
    return mesh


def box(extents_m, center_m=(0.0, 0.0, 0.0)):
    """An axis-aligned box of ``extents_m`` (3,) centred on ``center_m``."""
    return translated(trimesh_module().creation.box(extents=extents_m), center_m)


def cylinder(radius_m, height_m, sections, center_m=(0.0, 0.0, 0.0), axis="z"):
    """A cylinder (a regular prism for few sections) along ``axis`` about ``center_m``."""
    mesh = trimesh_module().creation.cylinder(radius=radius_m, height=height_m, sections=sections)
    if axis == "x":
        mesh = rotated(mesh, np.pi / 2, [0, 1, 0])
    elif axis == "y":
        mesh = rotated(mesh, np.pi / 2, [1, 0, 0])
    return translated(mesh, center_m)


def revolve(profile_rz, sections):
    """Revolve a closed ``(radius, z)`` profile from the axis back to the axis about z."""
    profile = np.asarray(profile_rz, dtype=np.float64)
    return trimesh_module().creation.revolve(profile, sections=sections)


def polygon(points_xy):
    """A counter-clockwise ``(N, 2)`` contour as a manifold3d ``CrossSection``."""
    import manifold3d

    pts = np.asarray(points_xy, dtype=np.float64)
    x, y = pts[:, 0], pts[:, 1]
    if np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y) < 0:
        pts = pts[::-1]
    return manifold3d.CrossSection([pts])


def rect(size_xy, center_xy=(0.0, 0.0)):
    """A rectangle profile of ``size_xy`` centred on ``center_xy`` (a ``CrossSection``)."""
    import manifold3d

    return manifold3d.CrossSection.square(tuple(size_xy), center=True).translate(tuple(center_xy))


def circle(radius_m, segments, center_xy=(0.0, 0.0)):
    """A circle profile (a regular ``segments``-gon) centred on ``center_xy``."""
    import manifold3d

    return manifold3d.CrossSection.circle(radius_m, int(segments)).translate(tuple(center_xy))


def extrude(section, height_m, plane="xy"):
    """Extrude a 2D profile by ``height_m``.

    ``plane="xy"``: profile in (x, y), extruded along +z from z = 0. ``plane="xz"``: profile in
    (x, z), extruded along y, centred on y = 0.
    """
    mesh = from_manifold(section.extrude(height_m))
    if plane == "xz":
        # (x, y, z) -> (x, -z + h/2, y): the profile's second coordinate becomes z.
        vertices = mesh.vertices[:, [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
        vertices[:, 1] += height_m / 2
        mesh = trimesh_module().Trimesh(vertices, mesh.faces, process=False)
    return mesh


def heightfield_solid(x_m, y_m, z_top_m, z_bottom_m=None):
    """A closed solid between two height fields sampled on the same grid.

    Parameters
    ----------
    x_m : (NX,) float64
    y_m : (NY,) float64
        Increasing grid coordinates.
    z_top_m : (NX, NY) float64
        Heights of the top surface.
    z_bottom_m : (NX, NY) float64, optional
        Heights of the bottom surface, below the top everywhere; flat z = 0 by default.
    """
    trimesh = trimesh_module()
    nx, ny = len(x_m), len(y_m)
    z_top = np.asarray(z_top_m, dtype=np.float64)
    z_bottom = np.zeros_like(z_top) if z_bottom_m is None else np.asarray(z_bottom_m, float)
    gx, gy = np.meshgrid(x_m, y_m, indexing="ij")
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    vertices = np.concatenate(
        [np.column_stack([xy, z_top.ravel()]), np.column_stack([xy, z_bottom.ravel()])]
    )
    n = nx * ny
    idx = np.arange(n).reshape(nx, ny)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    top = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    bottom = top[:, ::-1] + n
    # Boundary ring of the grid, counter-clockwise seen from +z, and its next vertex.
    ring = np.concatenate([idx[:-1, 0], idx[-1, :-1], idx[:0:-1, -1], idx[0, :0:-1]])
    ring1 = np.roll(ring, -1)
    walls = np.concatenate(
        [np.column_stack([ring, ring + n, ring1 + n]), np.column_stack([ring, ring1 + n, ring1])]
    )
    mesh = trimesh.Trimesh(vertices, np.concatenate([top, bottom, walls]), process=False)
    trimesh.repair.fix_normals(mesh)
    return mesh
