"""Seal formation on analytic micro-scenes (answers worked out on paper in the comments).

Default cup: r = 7.5 mm, h = 15 mm, n = 8 vertices, k = 3 samples per perimeter spring,
10 % stretch limit. Rest lengths: perimeter chord 2 r sin(pi/8) = 5.740 mm, flexion chord
2 r sin(pi/4) = 10.607 mm, cone sqrt(r^2 + h^2) = 16.771 mm.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from suctionkit.contact import SealReason, compute_cup_rays, compute_seal
from suctionkit.cup import SuctionCup
from suctionkit.grasp import SuctionGrasps
from suctionkit.mesh import create_object

DOWN = [0.0, 0.0, -1.0]
TOP = 0.025  # top face of the 10 x 10 x 5 cm box fixture


def grasps(points, approaches):
    return SuctionGrasps.from_arrays(points, approaches)


def make_object(mesh, mass_kg=0.1):
    return create_object(mesh, mass_kg=mass_kg, compute_poses=False)


def test_flat_box_top_seals_head_on(box, cup):
    # A plane orthogonal to v: every ray hits at depth 0, no spring changes length, and the
    # apex sits exactly h above the contact point.
    p = np.array([0.01, -0.005, TOP])
    seal = compute_seal(box, grasps([p], [DOWN]), cup)
    assert seal.reason_names == ["sealed"]
    assert seal.valid[0] and seal.sealed[0]
    assert seal.max_stretch[0] == pytest.approx(0.0, abs=1e-5)
    np.testing.assert_allclose(seal.contact_points[0], p, atol=1e-6)
    np.testing.assert_allclose(seal.apex[0], p + [0, 0, cup.height_m], atol=1e-6)
    np.testing.assert_allclose(seal.frames[0][:, 2], DOWN)
    radial = np.linalg.norm(seal.perimeter[0] - p, axis=1)
    np.testing.assert_allclose(radial, cup.radius_m, atol=1e-6)
    k1 = cup.num_spring_samples + 1
    assert seal.rim.shape == (1, cup.num_vertices * k1, 3)
    np.testing.assert_allclose(seal.rim[0, ::k1], seal.perimeter[0])


def test_random_roll_changes_frame_but_not_a_flat_seal(box, cup):
    p = np.tile([0.0, 0.0, TOP], (5, 1))
    seal = compute_seal(box, grasps(p, [DOWN] * 5), cup, rng=np.random.default_rng(3))
    assert np.all(seal.sealed)
    x_axes = seal.frames[:, :, 0]
    assert np.ptp(x_axes[:, 0]) > 0.1  # different rolls
    np.testing.assert_allclose(np.einsum("ij,ij->i", x_axes, seal.frames[:, :, 2]), 0, atol=1e-12)


def test_grasp_near_box_edge_does_not_seal(box, cup):
    # 3 mm from the x = +5 cm edge the ring (radius 7.5 mm) hangs 4.5 mm over the edge:
    # the outer rim rays pass beside the side face and miss the box.
    near = [0.047, 0.0, TOP]
    inside = [0.05 - cup.radius_m - 1e-3, 0.0, TOP]  # whole ring on the face: seals
    seal = compute_seal(box, grasps([near, inside], [DOWN, DOWN]), cup)
    assert seal.reason_names == ["no_contact", "sealed"]
    assert not seal.sealed[0]
    assert np.isinf(seal.max_stretch[0])
    assert np.isnan(seal.perimeter[0]).any()


def test_plate_with_a_hole_inside_the_ring(cup):
    # A 2 mm radius through hole at the grasp point: the centre ray falls through, the r/2
    # rays (3.75 mm out) and the rim (7.5 mm) land on the plate.
    plate = trimesh.creation.box((0.06, 0.06, 0.01))
    drill = trimesh.creation.cylinder(radius=0.002, height=0.03, sections=32)
    obj = make_object(plate.difference(drill))
    seal = compute_seal(obj, grasps([[0, 0, 0.005], [0.02, 0.0, 0.005]], [DOWN, DOWN]), cup)
    assert seal.reason_names == ["hole", "sealed"]
    assert seal.valid[0]


def drilled_plate(centre_xy, diameter_m, thickness_m=0.004):
    """A 5 x 5 cm plate (top face at z = 0) with one vertical through-hole. The 48-gon drill's
    inscribed circle is within 0.2 % of ``diameter_m``."""
    plate = trimesh.creation.box((0.05, 0.05, thickness_m))
    plate.apply_translation((0.0, 0.0, -0.5 * thickness_m))
    drill = trimesh.creation.cylinder(radius=0.5 * diameter_m, height=0.05, sections=48)
    drill.apply_translation((*centre_xy, 0.0))
    return make_object(plate.difference(drill, engine="manifold"))


def test_3mm_hole_5mm_from_the_centre_is_found_at_every_roll(cup):
    """The issue's case: the 8 r/2 and centre rays alone miss it at most rolls."""
    obj = drilled_plate((0.005, 0.0), 0.003)
    n = 360
    g = grasps(np.zeros((n, 3)), [DOWN] * n)
    seal = compute_seal(obj, g, cup, rng=np.random.default_rng(0))
    assert set(seal.reason_names) == {"hole"} and seal.valid.all()


def test_2mm_holes_anywhere_inside_the_ring_at_random_rolls(cup):
    """Drilled plates with 2 mm holes at random positions inside the ring's inscribed circle,
    each grasped at its centre at 50 random rolls: every one is a hole; the same plate grasped
    far from its hole seals."""
    from suctionkit.contact.seal import MIN_HOLE_DIAMETER_M

    rng = np.random.default_rng(11)
    inner = cup.radius_m * np.cos(np.pi / cup.num_vertices)
    a = 0.5 * MIN_HOLE_DIAMETER_M
    for _ in range(12):
        rho = (inner - a) * np.sqrt(rng.uniform(0.0, 1.0))
        phi = rng.uniform(0.0, 2.0 * np.pi)
        obj = drilled_plate((rho * np.cos(phi), rho * np.sin(phi)), MIN_HOLE_DIAMETER_M)
        far = [-0.012, -0.012, 0.0] if rho * np.cos(phi) > -0.004 else [0.012, 0.012, 0.0]
        n = 50
        g = grasps([[0.0, 0.0, 0.0]] * n + [far] * n, [DOWN] * (2 * n))
        seal = compute_seal(obj, g, cup, rng=rng)
        assert seal.reason_names[:n] == ["hole"] * n, (rho, phi)
        assert seal.reason_names[n:] == ["sealed"] * n, (rho, phi)


def test_hole_lattice_covers_the_ring():
    """Every point of the ring's inscribed circle, less a hole radius, is within the covering
    radius (0.9 of a 1 mm hole radius) of some lattice point."""
    from suctionkit.contact.seal import create_hole_lattice

    inner = 0.0075 * np.cos(np.pi / 8)
    lattice = create_hole_lattice(inner, 0.002)
    rng = np.random.default_rng(0)
    rho = (inner - 0.001) * np.sqrt(rng.uniform(0, 1, 20000))
    phi = rng.uniform(0, 2 * np.pi, 20000)
    q = np.stack([rho * np.cos(phi), rho * np.sin(phi)], axis=1)
    nearest = np.min(np.linalg.norm(q[:, None] - lattice[None], axis=2), axis=1)
    assert nearest.max() < 0.9e-3 + 1e-9
    assert np.hypot(*lattice.T).max() < inner  # all inside the ring


def test_only_non_convex_meshes_cast_the_hole_lattice(box):
    """A convex body has no hole inside a ring whose rim rays all hit, so it skips the lattice;
    a plate with one 1 mm hole in 30 x 30 cm is not convex (its volume is within 1e-4 of its
    hull's, so a volume test would call it convex)."""
    from suctionkit.contact.seal import is_hole_free

    assert is_hole_free(box)
    big = trimesh.creation.box((0.3, 0.3, 0.004))
    drill = trimesh.creation.cylinder(radius=0.0005, height=0.05, sections=24)
    holed = make_object(big.difference(drill, engine="manifold"))
    assert not is_hole_free(holed)
    far = compute_seal(holed, grasps([[0.05, 0.05, 0.002]], [DOWN]), SuctionCup())
    assert far.reason_names == ["sealed"]
    plate = drilled_plate((0.004, -0.003), 0.002)
    assert not is_hole_free(plate)


def test_sphere_smaller_than_cup_does_not_seal(small_sphere, cup):
    # Sphere radius 5 mm < cup radius 7.5 mm: every rim ray passes beside the sphere.
    seal = compute_seal(small_sphere, grasps([[0, 0, 0.005]], [DOWN]), cup)
    assert seal.reason_names == ["no_contact"]
    assert seal.valid[0]


def test_sphere_larger_than_cup_seals_and_stretch_matches_geometry(cup):
    # Sphere radius R = 5 cm, head-on at the pole. Rim sample at planar radius rho lies at
    # depth R - sqrt(R^2 - rho^2); all vertices at the same depth d, so the apex is h above
    # their plane and the cone springs keep their rest length. The perimeter spring follows
    # the surface and bows outwards only slightly: stretch well under the limit.
    R, r = 0.05, cup.radius_m
    obj = make_object(trimesh.creation.icosphere(subdivisions=6, radius=R))
    seal = compute_seal(obj, grasps([[0, 0, R]], [DOWN]), cup)
    assert seal.reason_names == ["sealed"]
    d = R - np.sqrt(R * R - r * r)
    depth = seal.contact_points[0, 2] - seal.perimeter[0, :, 2]
    np.testing.assert_allclose(depth, d, atol=1.5e-4)  # tessellation error of the icosphere
    assert np.abs(seal.cone_stretch[0]).max() < 0.01
    assert seal.max_stretch[0] < 0.02


def tilted_approach(theta):
    return np.array([np.sin(theta), 0.0, -np.cos(theta)])


def analytic_max_stretch(theta, frame, cup):
    """Largest |stretch| when the undeformed n-gon is projected along v onto the plane z = const.

    A vertex at planar offset u = r (cos phi_i x + sin phi_i y) lands at depth
    d_i = (u . e_z) / cos(theta) along v. sum_i d_i = 0, so the apex is h above the grasp point
    (t = h). Cone spring: sqrt(r^2 + (h + d_i)^2) / sqrt(r^2 + h^2); perimeter and flexion
    springs lie on the plane: sqrt(c0^2 + (d_j - d_i)^2) / c0 with their planar chords c0.
    """
    r, h, n = cup.radius_m, cup.height_m, cup.num_vertices
    phi = 2 * np.pi * np.arange(n) / n
    u = r * (np.cos(phi)[:, None] * frame[:, 0] + np.sin(phi)[:, None] * frame[:, 1])
    d = u[:, 2] / np.cos(theta)
    cone = np.sqrt(r**2 + (h + d) ** 2) / np.hypot(r, h) - 1
    c1, c2 = cup.perimeter_rest_length_m, cup.flexion_rest_length_m
    per = np.sqrt(c1**2 + (np.roll(d, -1) - d) ** 2) / c1 - 1
    flex = np.sqrt(c2**2 + (np.roll(d, -2) - d) ** 2) / c2 - 1
    return np.abs(np.concatenate([cone, per, flex])).max()


def bisect(exceeds, lo, hi, iters=40):
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if exceeds(mid) else (mid, hi)
    return 0.5 * (lo + hi)


def test_tilt_at_which_a_spring_first_exceeds_the_limit(box, cup):
    # Tilting v by theta against the flat top face is the same as tilting the plane under a
    # head-on cup. With n = 8 and roll 0 one vertex lies in the tilt direction (d = r tan
    # theta), so the cone spring to that vertex fails first:
    #   sqrt(r^2 + (h + r tan theta)^2) = 1.1 sqrt(r^2 + h^2)  ->  tan theta = 0.2473,
    #   theta = 13.89 degrees (perimeter/flexion chords only reach 10 % near 24.6 degrees).
    p = [0.0, 0.0, TOP]

    def implementation(theta):
        seal = compute_seal(box, grasps([p], [tilted_approach(theta)]), cup)
        return seal.max_stretch[0] > cup.max_stretch

    def analytic(theta):
        f = compute_seal(box, grasps([p], [tilted_approach(theta)]), cup).frames[0]
        return analytic_max_stretch(theta, f, cup) > cup.max_stretch

    theta_impl = bisect(implementation, 0.0, np.radians(40))
    theta_ana = bisect(analytic, 0.0, np.radians(40))
    closed_form = np.arctan(
        (
            np.sqrt(
                (1 + cup.max_stretch) ** 2 * (cup.radius_m**2 + cup.height_m**2) - cup.radius_m**2
            )
            - cup.height_m
        )
        / cup.radius_m
    )
    assert np.degrees(theta_ana) == pytest.approx(np.degrees(closed_form), abs=1e-6)
    assert np.degrees(theta_impl) == pytest.approx(np.degrees(theta_ana), abs=0.01)
    assert np.degrees(theta_impl) == pytest.approx(13.886, abs=0.01)
    # Below the threshold it seals, above it fails for stretch.
    below = compute_seal(box, grasps([p], [tilted_approach(theta_impl - 0.01)]), cup)
    above = compute_seal(box, grasps([p], [tilted_approach(theta_impl + 0.01)]), cup)
    assert below.reason_names == ["sealed"] and above.reason_names == ["stretch"]
    # Signed stretches: the cone spring to the deepest vertex is the longest.
    deepest = np.argmax(np.einsum("ij,j->i", above.perimeter[0] - p, tilted_approach(theta_impl)))
    assert np.argmax(above.cone_stretch[0]) == deepest


def test_taller_cup_tolerates_more_tilt(box):
    # Same closed form with h = 4 r: tan theta = (sqrt(1.21 * 17 r^2 - r^2) - 4 r) / r -> 23.0 deg.
    cup = SuctionCup.paper(height_m=0.03)  # the 10 % stretch limit of the closed form
    p = [0.0, 0.0, TOP]
    ok = compute_seal(
        box,
        grasps([p, p], [tilted_approach(np.radians(22.5)), tilted_approach(np.radians(23.5))]),
        cup,
    )
    assert ok.reason_names == ["sealed", "stretch"]


def test_bump_inside_the_ring_collides_with_the_cone(cup):
    # A pin of radius 1 mm stands under the r/2 interior ray at (3.75 mm, 0) (roll 0 puts the
    # frame's x axis on world x for v = -z). The cone surface above that ray is halfway
    # between rim and apex: 7.5 mm above the face. A 10 mm pin reaches into the cone; a 5 mm
    # pin stays below it (and, away from the rim, changes no spring).
    base = trimesh.creation.box((0.06, 0.06, 0.01))
    results = []
    for height in (0.010, 0.005):
        pin = trimesh.creation.cylinder(radius=0.001, height=height, sections=24)
        pin.apply_translation([0.00375, 0.0, 0.005 + height / 2 - 1e-4])
        obj = make_object(base.union(pin))
        seal = compute_seal(obj, grasps([[0, 0, 0.005]], [DOWN]), cup)
        np.testing.assert_allclose(seal.frames[0][:, 0], [1, 0, 0], atol=1e-12)
        results.append(seal.reason_names[0])
    assert results == ["cone_collision", "sealed"]


def test_occluded_approach_is_a_collision_not_invalid(cup):
    # A shelf 2 cm above the floor slab covers the grasp point: the point is on the surface
    # (valid) but the cup meets the shelf first.
    floor = trimesh.creation.box((0.08, 0.08, 0.01))
    wall = trimesh.creation.box((0.01, 0.08, 0.03))
    wall.apply_translation([-0.035, 0.0, 0.015])
    shelf = trimesh.creation.box((0.08, 0.08, 0.01))
    shelf.apply_translation([0.0, 0.0, 0.03])
    obj = make_object(floor.union(wall).union(shelf))
    seal = compute_seal(obj, grasps([[0.0, 0.0, 0.005], [0.0, 0.0, 0.035]], [DOWN, DOWN]), cup)
    assert seal.valid.tolist() == [True, True]
    assert seal.reason_names == ["cone_collision", "sealed"]


def test_degenerate_grasps_are_invalid_and_the_rest_is_computed(box, cup):
    points = [
        [0.0, 0.0, TOP],  # good
        [0.0, 0.0, TOP],  # zero approach
        [np.nan, 0.0, TOP],  # NaN point
        [0.0, 0.0, TOP + 0.05],  # 5 cm above the face along the approach
        [0.0, 0.0, TOP - 0.01],  # 1 cm inside the box
        [0.01, 0.01, TOP],  # good
    ]
    approaches = [DOWN, [0, 0, 0], DOWN, DOWN, DOWN, DOWN]
    seal = compute_seal(box, grasps(points, approaches), cup, rng=np.random.default_rng(0))
    assert seal.valid.tolist() == [True, False, False, False, False, True]
    assert seal.sealed.tolist() == [True, False, False, False, False, True]
    assert seal.reason_names[1:5] == ["invalid"] * 4
    assert np.all(np.isinf(seal.max_stretch[1:5]))
    assert not np.isnan(seal.max_stretch).any()


def test_point_within_the_surface_tolerance_is_projected(box, cup):
    # 1 mm above the face (a perturbed grasp point) is still valid and re-projected.
    seal = compute_seal(box, grasps([[0, 0, TOP + 1e-3]], [DOWN]), cup)
    assert seal.sealed[0]
    np.testing.assert_allclose(seal.contact_points[0], [0, 0, TOP], atol=1e-6)
    off = compute_seal(box, grasps([[0, 0, TOP + 0.05]], [DOWN]), cup, surface_tolerance_m=np.inf)
    assert off.sealed[0]


def test_empty_batch(box, cup):
    seal = compute_seal(box, SuctionGrasps.empty(), cup)
    assert len(seal) == 0 and seal.rim.shape == (0, 32, 3)


def test_ray_budget(cup):
    # 1 centre + n/2 interior + n (k + 1) rim rays = 1 + 4 + 32.
    assert compute_cup_rays(cup).num_rays == 37
    assert SealReason.STRETCH == 5


def test_spring_stretches_on_a_plane_match_the_projection_geometry(box, cup):
    # Random tilts (up to 20 degrees, any direction) and random rolls on the flat top face:
    # every signed spring stretch equals the closed form of analytic_max_stretch's springs.
    rng = np.random.default_rng(12)
    n_grasps = 200
    theta = rng.uniform(0, np.radians(20), n_grasps)
    psi = rng.uniform(0, 2 * np.pi, n_grasps)
    v = np.stack([np.sin(theta) * np.cos(psi), np.sin(theta) * np.sin(psi), -np.cos(theta)], 1)
    p = np.column_stack([rng.uniform(-0.02, 0.02, (n_grasps, 2)), np.full(n_grasps, TOP)])
    seal = compute_seal(box, grasps(p, v), cup, rng=rng)
    r, h, n = cup.radius_m, cup.height_m, cup.num_vertices
    phi = 2 * np.pi * np.arange(n) / n
    x, y = seal.frames[:, :, 0], seal.frames[:, :, 1]
    d = r * (np.cos(phi) * x[:, 2:3] + np.sin(phi) * y[:, 2:3]) / np.cos(theta)[:, None]
    cone = np.sqrt(r**2 + (h + d) ** 2) / np.hypot(r, h) - 1
    c1, c2 = cup.perimeter_rest_length_m, cup.flexion_rest_length_m
    per = np.sqrt(c1**2 + (np.roll(d, -1, axis=1) - d) ** 2) / c1 - 1
    flex = np.sqrt(c2**2 + (np.roll(d, -2, axis=1) - d) ** 2) / c2 - 1
    np.testing.assert_allclose(seal.cone_stretch, cone, atol=2e-5)
    np.testing.assert_allclose(seal.perimeter_stretch, per, atol=2e-5)
    np.testing.assert_allclose(seal.flexion_stretch, flex, atol=2e-5)
    worst = np.abs(np.concatenate([cone, per, flex], axis=1)).max(axis=1)
    np.testing.assert_allclose(seal.max_stretch, worst, atol=2e-5)
    away = np.abs(worst - cup.max_stretch) > 1e-4
    np.testing.assert_array_equal(seal.sealed[away], worst[away] <= cup.max_stretch)
    assert 0.2 < seal.sealed.mean() < 0.9


def test_blocked_batches_give_the_same_result(box, cup, monkeypatch):
    import suctionkit.contact.seal as seal_module

    g = grasps(
        np.column_stack([np.linspace(-0.05, 0.05, 101), np.zeros(101), np.full(101, TOP)]),
        [DOWN] * 101,
    )
    whole = compute_seal(box, g, cup, rng=np.random.default_rng(4))
    monkeypatch.setattr(seal_module, "SEAL_CHUNK_ROWS", 16)
    blocked = compute_seal(box, g, cup, rng=np.random.default_rng(4))
    for name in ("valid", "sealed", "reason", "max_stretch", "rim", "apex", "frames"):
        np.testing.assert_array_equal(getattr(whole, name), getattr(blocked, name))
