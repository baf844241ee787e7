"""The repair ladder: no step opens a closed mesh; strict / auto / hull go as far as they say."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from suctionkit.errors import MeshError
from suctionkit.mesh import create_object, load_object
from suctionkit.repair import count_open_edges, repair_mesh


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


def test_an_unrepairable_mesh_names_the_file_the_cause_and_the_hull_option(tmp_path):
    box = trimesh.creation.box((0.1, 0.1, 0.01))
    top, side = box.face_normals[:, 2] > 0.5, box.face_normals[:, 0] > 0.5
    path = tmp_path / "open.obj"
    trimesh.Trimesh(box.vertices, box.faces[~(top | side)], process=False).export(path)
    with pytest.raises(MeshError, match=r"open\.obj.*edges.*repair='hull'") as info:
        load_object(path)
    assert "closed volume" in str(info.value)
    hull = load_object(path, repair="hull")
    assert hull.trimesh.volume == pytest.approx(0.1 * 0.1 * 0.01, rel=1e-6)
    assert any("convex hull" in r for r in hull.repairs)


def test_unknown_repair_mode_suggests_one(tmp_path):
    with pytest.raises(MeshError, match="did you mean 'strict'"):
        create_object(trimesh.creation.box((0.05, 0.05, 0.05)), repair="strikt")
