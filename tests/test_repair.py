"""The repair ladder: no step opens a closed mesh; strict / auto / hull go as far as they say."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from suctionkit.errors import MeshError
from suctionkit.mesh import create_object, load_object
from suctionkit.repair import (
    compute_boundary_loops,
    compute_remesh_pitch,
    count_open_edges,
    repair_mesh,
)


def _box_with_a_sliver_closing_a_crack(extents=(0.1, 0.08, 0.06)):
    """A watertight box whose top face has a T-junction at the midpoint m of its edge p-q with
    the +x side: the top uses p-m and m-q, the side uses p-q, and the zero-area triangle
    (p, q, m) closes the crack between them. Removing that sliver opens the box."""
    box = trimesh.creation.box(extents)
    v, f = np.asarray(box.vertices), np.asarray(box.faces)
    top = np.flatnonzero(box.face_normals[:, 2] > 0.5)
    side = np.flatnonzero(box.face_normals[:, 0] > 0.5)
    p, q = np.intersect1d(np.unique(f[top]), np.unique(f[side]))
    m = len(v)
    vertices = np.vstack([v, (v[p] + v[q]) / 2])
    new_top = []
    for tri in f[top]:
        if p in tri and q in tri:
            a, b = tri.copy(), tri.copy()
            a[list(tri).index(q)] = m
            b[list(tri).index(p)] = m
            new_top += [a, b]
        else:
            new_top.append(tri)
    faces = np.vstack([np.delete(f, top, axis=0), new_top])
    for sliver in ([p, q, m], [q, p, m]):
        mesh = trimesh.Trimesh(vertices, np.vstack([faces, sliver]), process=False)
        if mesh.is_watertight and mesh.is_winding_consistent:
            return mesh
    raise AssertionError("test mesh construction failed")


def test_a_zero_area_triangle_that_closes_a_crack_is_kept():
    mesh = _box_with_a_sliver_closing_a_crack()
    assert mesh.area_faces.min() == 0.0 and mesh.is_watertight
    dropped = mesh.copy()
    dropped.update_faces(dropped.nondegenerate_faces(height=1e-12))
    assert not dropped.is_watertight  # what the loader used to do
    for repair in ("strict", "auto"):
        obj = create_object(mesh, density_kg_m3=1000.0, repair=repair)
        assert obj.trimesh.is_watertight and obj.trimesh.is_winding_consistent
        assert obj.trimesh.volume == pytest.approx(0.1 * 0.08 * 0.06, rel=1e-9)
        assert obj.mass_kg == pytest.approx(1000.0 * 0.1 * 0.08 * 0.06, rel=1e-9)


def test_the_sliver_box_loads_closed_from_a_file(tmp_path):
    path = tmp_path / "cracked.obj"
    path.write_text(trimesh.exchange.obj.export_obj(_box_with_a_sliver_closing_a_crack()))
    obj = load_object(path)
    assert obj.trimesh.is_watertight
    assert obj.trimesh.volume == pytest.approx(0.1 * 0.08 * 0.06, rel=1e-6)


def test_stl_soup_is_merged_and_the_step_recorded():
    box = trimesh.creation.box((0.05, 0.04, 0.03))
    soup = trimesh.Trimesh(
        box.triangles.reshape(-1, 3), np.arange(36).reshape(-1, 3), process=False
    )
    assert not soup.is_watertight
    obj = create_object(soup, mass_kg=0.1, repair="strict")
    assert obj.trimesh.is_watertight
    assert any("merged 28 duplicate vertices" in r for r in obj.repairs)
    assert create_object(box, mass_kg=0.1).repairs == ()


def test_no_step_makes_a_closed_mesh_worse():
    # Two boxes touching along a face, stored as separate closed parts: welding their shared
    # vertices would make the shared face's edges non-manifold, so that weld is undone.
    a = trimesh.creation.box((0.04, 0.04, 0.04))
    b = a.copy()
    b.apply_translation((0.04, 0.0, 0.0))
    both = trimesh.util.concatenate([a, b])
    result = repair_mesh(both, "auto")
    assert result.closed and count_open_edges(result.mesh) == 0
    assert result.mesh.volume == pytest.approx(2 * 0.04**3, rel=1e-6)


def test_overlapping_parts_are_united_under_auto_only():
    a = trimesh.creation.box((0.04, 0.04, 0.04))
    b = a.copy()
    b.apply_translation((0.02, 0.0, 0.0))
    both = trimesh.util.concatenate([a, b])
    united = create_object(both, density_kg_m3=1000.0)
    assert united.trimesh.volume == pytest.approx(1.5 * 0.04**3, rel=1e-6)
    assert any("boolean union" in r for r in united.repairs)
    strict = create_object(both, density_kg_m3=1000.0, repair="strict")
    assert strict.repairs == ()  # closed as stored; strict does not unite


def test_small_hole_is_filled_by_auto_not_strict(tmp_path):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    holed = trimesh.Trimesh(box.vertices, box.faces[1:], process=False)  # one triangle missing
    path = tmp_path / "holed.obj"
    holed.export(path)
    with pytest.raises(MeshError, match=r"holed\.obj.*repair='auto'"):
        load_object(path, repair="strict")
    obj = load_object(path)
    assert obj.trimesh.is_watertight
    assert obj.trimesh.volume == pytest.approx(0.05**3, rel=1e-6)
    assert any("filled holes" in r for r in obj.repairs)


def _sphere_with_a_curved_hole(n_faces=5, radius=0.05):
    """An icosphere with a strip of ``n_faces`` adjacent faces removed: the hole's boundary is
    one loop of n_faces + 2 edges that does not lie in a plane."""
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=radius)
    neighbours = {i: set() for i in range(len(sphere.faces))}
    for a, b in sphere.face_adjacency:
        neighbours[a].add(b)
        neighbours[b].add(a)
    strip = [0]
    while len(strip) < n_faces:  # each next face touches the last one only: a strip, not a fan
        earlier = set(strip[:-1])
        strip.append(
            min(f for f in neighbours[strip[-1]] if f not in strip and not neighbours[f] & earlier)
        )
    keep = np.ones(len(sphere.faces), dtype=bool)
    keep[strip] = False
    return sphere, trimesh.Trimesh(sphere.vertices, sphere.faces[keep], process=False)


def _six_panel_box(side_m=0.1, gap_m=0.002):
    """A box made of six separate square panels (two triangles each), each inset by ``gap_m``
    from the box's edges: 24 open edges, no two panels sharing or nearly sharing a vertex."""
    vertices, faces = [], []
    half, inset = side_m / 2, side_m / 2 - gap_m
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        for sign in (-1.0, 1.0):
            corners = []
            for a, b in ((-inset, -inset), (inset, -inset), (inset, inset), (-inset, inset)):
                p = np.zeros(3)
                p[axis], p[u], p[v] = sign * half, a, b
                corners.append(p)
            n = len(vertices)
            vertices += corners
            tris = [[n, n + 1, n + 2], [n, n + 2, n + 3]]
            normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
            if normal[axis] * sign < 0:
                tris = [[a, c, b] for a, b, c in tris]
            faces += tris
    return trimesh.Trimesh(np.array(vertices), np.array(faces), process=False)


def test_a_curved_hole_of_five_faces_is_filled_by_auto(tmp_path):
    sphere, holed = _sphere_with_a_curved_hole(5)
    assert count_open_edges(holed) == 7
    (loop_edges,) = compute_boundary_loops(holed)
    loop = holed.vertices[np.unique(loop_edges)]
    centred = loop - loop.mean(axis=0)
    assert np.linalg.svd(centred, compute_uv=False)[-1] > 1e-4  # the loop is not planar
    unfilled = holed.copy()
    trimesh.repair.fill_holes(unfilled)
    assert count_open_edges(unfilled) == 7  # trimesh's filler leaves it open
    path = tmp_path / "holed_sphere.obj"
    holed.export(path)
    with pytest.raises(MeshError, match=r"holed_sphere\.obj.*repair='auto'"):
        load_object(path, repair="strict")
    obj = load_object(path, compute_poses=False)
    assert obj.trimesh.is_watertight and obj.trimesh.is_winding_consistent
    assert obj.trimesh.volume == pytest.approx(sphere.volume, rel=0.02)
    step = next(r for r in obj.repairs if "curved patches" in r)
    assert "1 hole of 7 edges" in step and "volume" in step


def test_a_large_non_planar_hole_is_filled_and_the_volume_kept():
    # A flat box missing its top and one side: one L-shaped loop of 6 edges in two planes.
    box = trimesh.creation.box((0.1, 0.1, 0.01))
    top, side = box.face_normals[:, 2] > 0.5, box.face_normals[:, 0] > 0.5
    result = repair_mesh(trimesh.Trimesh(box.vertices, box.faces[~(top | side)], process=False))
    assert result.closed
    assert result.mesh.volume == pytest.approx(0.1 * 0.1 * 0.01, rel=0.02)


def test_the_curved_hole_filler_never_keeps_a_fill_that_leaves_the_mesh_open():
    # Filling each open panel of a panelled box closes it into a flat two-sided sheet of no
    # volume: not a closed volume, so the step is not kept.
    result = repair_mesh(_six_panel_box(), "auto")
    assert not result.closed
    assert not any("curved patches" in r for r in result.repairs)


def test_an_open_panelled_box_is_refused_by_auto_naming_remesh_and_loads_under_remesh(tmp_path):
    path = tmp_path / "panels.obj"
    _six_panel_box().export(path)
    with pytest.raises(MeshError, match=r"panels\.obj.*edges.*repair='remesh'") as info:
        load_object(path)
    assert "closed volume" in str(info.value) and "repair='hull'" in str(info.value)
    obj = load_object(path, repair="remesh", compute_poses=False)
    assert obj.trimesh.is_watertight and obj.trimesh.is_winding_consistent
    assert obj.trimesh.volume == pytest.approx(0.1**3, rel=0.15)
    assert obj.mass_kg == pytest.approx(1000.0 * obj.trimesh.volume)
    step = obj.repairs[-1]
    assert step.startswith("rebuilt a closed surface") and "mm cells" in step
    assert "volume" in step and "%" in step
    assert not any("filled holes" in r for r in obj.repairs)  # auto's discarded steps
    # remesh comes before the hull: hull mode takes the rebuilt surface, not the hull.
    hull = load_object(path, repair="hull", compute_poses=False)
    assert not any("convex hull" in r for r in hull.repairs)


def test_no_filler_closes_open_panels_into_flat_sheets():
    # Filling a panel's 4-edge loop closes it with a copy of itself: a part of no volume, which
    # manifold3d then drops. With a closed box beside the panels, the rest would pass as closed
    # and the panels would vanish from the object.
    panels = _six_panel_box()
    box = trimesh.creation.box((0.04, 0.04, 0.04))
    box.apply_translation((0.05, 0.0, 0.0))
    both = trimesh.util.concatenate([panels, box])
    auto = repair_mesh(both, "auto")
    assert not auto.closed and not any("manifold" in r for r in auto.repairs)
    result = repair_mesh(both, "remesh")
    assert result.closed and "rebuilt a closed surface" in result.repairs[-1]
    # The union of the panelled box and the closed box that sticks out of it by half.
    assert result.mesh.volume == pytest.approx(0.1**3 + 0.5 * 0.04**3, rel=0.15)


def test_remesh_leaves_a_closed_mesh_alone():
    box = trimesh.creation.box((0.05, 0.04, 0.03))
    assert repair_mesh(box, "remesh").repairs == ()


def test_remesh_cells_follow_the_cup_size_within_limits():
    assert compute_remesh_pitch([0.1, 0.05, 0.05]) == pytest.approx(0.0075 / 4)
    assert compute_remesh_pitch([0.1, 0.05, 0.05], cup_radius_m=0.01) == pytest.approx(0.0025)
    assert compute_remesh_pitch([1.0, 0.1, 0.1]) == pytest.approx(1.0 / 128)
    assert compute_remesh_pitch([0.02, 0.01, 0.01]) == pytest.approx(0.02 / 24)


def test_an_unrepairable_mesh_names_the_file_the_cause_and_the_next_option(tmp_path):
    # One flat open sheet encloses nothing: no rung can make it a volume.
    path = tmp_path / "sheet.obj"
    sheet = trimesh.Trimesh(
        [[0, 0, 0], [0.1, 0, 0.02], [0.1, 0.1, 0.03], [0, 0.1, 0.01]], [[0, 1, 2], [0, 2, 3]]
    )
    sheet.export(path)
    with pytest.raises(MeshError, match=r"sheet\.obj.*edges.*repair='remesh'") as info:
        load_object(path)
    assert "closed volume" in str(info.value)
    with pytest.raises(MeshError, match=r"sheet\.obj.*repair='remesh'.*repair='hull'"):
        load_object(path, repair="remesh")
    with pytest.raises(MeshError, match=r"sheet\.obj.*require_closed=False"):
        load_object(path, repair="hull")


def test_unknown_repair_mode_suggests_one(tmp_path):
    with pytest.raises(MeshError, match="did you mean 'strict'"):
        create_object(trimesh.creation.box((0.05, 0.05, 0.05)), repair="strikt")
