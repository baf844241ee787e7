import numpy as np
import pytest
import trimesh

from suctionkit import MeshError, load_object
from suctionkit.mesh import create_object


def test_box_mass_com_and_stable_poses(box):
    assert box.mass_kg == pytest.approx(1.0)
    np.testing.assert_allclose(box.center_of_mass, 0.0, atol=1e-12)
    # Two large faces (10 x 10 cm) are the most probable rest poses, and each pose rests on z=0.
    assert len(box.stable_poses) == 6
    assert box.stable_pose_probabilities.sum() == pytest.approx(1.0)
    assert box.stable_pose_probabilities[0] > box.stable_pose_probabilities[-1]
    for T in box.stable_poses:
        z = box.vertices @ T[:3, :3].T + T[:3, 3]
        assert z[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    top = box.stable_poses[0]
    z = (box.vertices @ top[:3, :3].T + top[:3, 3])[:, 2]
    assert z.max() == pytest.approx(0.05, abs=1e-9)


def test_density_gives_mass(tmp_path):
    path = tmp_path / "cube.stl"
    trimesh.creation.box((0.1, 0.1, 0.1)).export(path)
    obj = load_object(path, density_kg_m3=500.0)
    assert obj.mass_kg == pytest.approx(0.5)
    assert obj.name == "cube"


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply", ".off", ".glb"])
def test_formats_round_trip(tmp_path, suffix):
    mesh = trimesh.creation.cylinder(radius=0.02, height=0.05, sections=32)
    path = tmp_path / f"cyl{suffix}"
    mesh.export(path)
    obj = load_object(path, mass_kg=0.2)
    assert obj.trimesh.is_watertight
    assert obj.trimesh.volume == pytest.approx(mesh.volume, rel=1e-6)


def test_inverted_winding_is_repaired():
    mesh = trimesh.creation.box((0.05, 0.05, 0.05))
    flipped = trimesh.Trimesh(mesh.vertices, mesh.faces[:, ::-1], process=False)
    obj = create_object(flipped, mass_kg=1.0)
    assert obj.trimesh.volume > 0
    # Outward normals: the top face's normal points up.
    top = obj.face_normals[np.argmax(obj.trimesh.triangles_center[:, 2])]
    assert top[2] == pytest.approx(1.0)


def test_bad_meshes_name_the_file(tmp_path):
    missing = tmp_path / "nope.obj"
    with pytest.raises(MeshError, match="nope.obj"):
        load_object(missing)
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing\n")
    with pytest.raises(MeshError, match="empty.obj"):
        load_object(empty)
    junk = tmp_path / "junk.stl"
    junk.write_bytes(b"\x00\x01garbage")
    with pytest.raises(MeshError, match="junk.stl"):
        load_object(junk)
    fbx = tmp_path / "x.fbx"
    fbx.write_text("")
    with pytest.raises(MeshError, match="unsupported"):
        load_object(fbx)


def test_open_surface_is_rejected_for_volume(tmp_path):
    # Two separate flat sheets at right angles (an L with a gap at the corner): no hole filler
    # closes a flat sheet into a volume, no inside test finds one between them; only their
    # convex hull (a wedge) is a volume.
    opened = trimesh.Trimesh(
        [[0.01, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0.01, 0.1, 0],
         [0, 0, 0.01], [0, 0.1, 0.01], [0, 0.1, 0.1], [0, 0, 0.1]],
        [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]],
        process=False,
    )  # fmt: skip
    path = tmp_path / "open.obj"
    opened.export(path)
    with pytest.raises(MeshError, match="closed volume"):
        load_object(path)
    obj = load_object(path, mass_kg=0.3, require_closed=False)
    assert obj.mass_kg == 0.3


def test_non_finite_and_wrong_units():
    mesh = trimesh.creation.box((0.05, 0.05, 0.05))
    v = mesh.vertices.copy()
    v[0, 0] = np.nan
    with pytest.raises(MeshError, match="NaN"):
        create_object(trimesh.Trimesh(v, mesh.faces, process=False), name="nanbox")
    big = trimesh.creation.box((50.0, 50.0, 50.0))
    with pytest.raises(MeshError, match="millimetres"):
        create_object(big, name="mmbox")
