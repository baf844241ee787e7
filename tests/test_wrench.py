"""Wrench resistance of the suction ring and soft finger models on known wrenches.

Default cup: r = 7.5 mm, V = 250 N, kappa = 0.005, torque scaling s = 1000, so the elastic
torque limit is tau_max = s pi r kappa / sqrt(2) = 0.08330 N m and the tangential friction
limit is mu (f_z + V) / sqrt(3).
"""

from __future__ import annotations

import numpy as np
import pytest

from suctionkit.constants import GRAVITY_M_S2, TOL
from suctionkit.contact import (
    compute_grasp_maps,
    compute_gravity_wrench,
    compute_seal,
    compute_wrench_resistance,
)
from suctionkit.contact.wrench import compute_ring_limits, solve_ring_fast, solve_ring_qp
from suctionkit.errors import ConfigError, GraspError
from suctionkit.geometry import exp_so3, make_transform
from suctionkit.grasp import SuctionGrasps

TOP = 0.025
DOWN = [0.0, 0.0, -1.0]
MG = 1.0 * GRAVITY_M_S2


def top_grasp(x=0.0, y=0.0):
    return SuctionGrasps.from_arrays([[x, y, TOP]], [DOWN])


def tau_max(cup):
    return cup.torque_scaling * np.pi * cup.radius_m * cup.kappa / np.sqrt(2)


def test_gravity_wrench():
    np.testing.assert_allclose(compute_gravity_wrench(None), [0, 0, -MG, 0, 0, 0])
    # Object rolled +90 degrees about world x maps object +y to world +z, so gravity (world -z)
    # is object -y: R^T (0, 0, -1) = (0, -1, 0).
    T = make_transform(exp_so3([[np.pi / 2, 0, 0]])[0])
    np.testing.assert_allclose(
        compute_gravity_wrench(None, 2.0, T), [0, -2 * MG, 0, 0, 0, 0], atol=1e-12
    )


def test_head_on_top_grasp_resists_gravity(box, cup):
    # The cup pulls the box up: f_z = -m g along v = -z (world up), within f_z >= -V.
    res = compute_wrench_resistance(box, top_grasp(), cup)
    assert res.valid[0] and res.sealed[0] and res.resisted[0]
    assert res.residual[0] == 0.0
    np.testing.assert_allclose(res.contact_wrench[0], [0, 0, -MG, 0, 0, 0], atol=1e-12)


def test_pull_beyond_the_vacuum_force(box, cup):
    # 30 kg head-on: f_z would be -294.3 N < -V. Only f_z is bound and the lever arm is along
    # v, so the residual is exactly (m g - V)^2 = 44.3^2 = 1962.49.
    w = compute_gravity_wrench(box, 30.0)
    for solver in ("fast", "qp"):
        res = compute_wrench_resistance(box, top_grasp(), cup, wrench=w, solver=solver)
        assert not res.resisted[0]
        assert res.residual[0] == pytest.approx((30 * GRAVITY_M_S2 - 250.0) ** 2, rel=1e-8)


def test_side_grasp_holds_by_friction_only(box, cup):
    # v = -x on the x = +5 cm face with the COM right behind the contact point (no lever arm):
    # gravity is purely tangential. mu = 0.5 allows 0.5 * 250 / sqrt(3) = 72 N > 9.81 N;
    # mu = 0 allows no tangential force, and nothing else can push along world z, so the
    # residual is (m g)^2. With the box's own COM 5 cm away the torque m g 0.05 = 0.49 N m
    # exceeds tau_max = 0.083 N m: dropped even with friction.
    g = SuctionGrasps.from_arrays([[0.05, 0, 0]], [[-1, 0, 0]])
    com = [0.05, 0, 0]
    held = compute_wrench_resistance(box, g, cup, friction=0.5, center_of_mass=com)
    slip = compute_wrench_resistance(box, g, cup, friction=0.0, center_of_mass=com)
    assert held.resisted[0] and not slip.resisted[0]
    assert slip.residual[0] == pytest.approx(MG**2, rel=1e-9)
    assert not compute_wrench_resistance(box, g, cup, friction=0.5).resisted[0]


def residual_beyond_the_limit(offset, cup, arm_z=TOP):
    """Closed-form residual once the elastic torque limit binds (all other limits slack).

    alpha* needs tau_y = m g offset; only that coordinate is clipped, by eps = m g offset -
    tau_max, so min ||G beta||^2 with beta_j = eps fixed is eps^2 / ((G^T G)^-1)_jj, and row
    j of G^-1 = [[R^T, 0], [-R^T [d]x, R^T]] has squared norm 1 + |d x e_y|^2 = 1 + offset^2 +
    arm_z^2 (d = (-offset, 0, arm_z), e_y = frame y axis = -world y).
    """
    eps = max(MG * offset - tau_max(cup), 0.0)
    return eps**2 / (1 + offset**2 + arm_z**2)


def test_com_offset_where_a_1kg_object_is_first_not_held(box, cup):
    # COM shifted by delta along world x (the frame's x axis at roll 0): gravity makes a torque
    # m g delta about the contact's y axis, held exactly while m g delta <= tau_max:
    #   delta* = tau_max / (m g) = 0.0833 / 9.81 = 8.49 mm.
    # The residual tolerance 1e-3 then lets it go a little further, to where the closed-form
    # residual reaches 1e-3: eps = sqrt(1e-3 (1 + delta^2 + 0.025^2)) ~ 0.0316 N m, 11.7 mm.
    g = top_grasp()
    seal = compute_seal(box, g, cup)

    def residual(delta):
        com = np.array([delta, 0.0, 0.0])
        return compute_wrench_resistance(box, g, cup, seal=seal, center_of_mass=com).residual[0]

    def bisect(pred, lo, hi):
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if pred(mid) else (mid, hi)
        return 0.5 * (lo + hi)

    exact = bisect(lambda dl: residual(dl) > 0.0, 0.0, 0.05)
    assert exact == pytest.approx(tau_max(cup) / MG, rel=1e-5)
    assert exact * 1e3 == pytest.approx(8.49, abs=0.01)
    for delta in (0.009, 0.010, 0.011, 0.0115):
        assert residual(delta) == pytest.approx(residual_beyond_the_limit(delta, cup), rel=1e-6)
    released = bisect(lambda dl: residual(dl) > TOL.wrench_residual, 0.0, 0.05)
    closed = bisect(lambda dl: residual_beyond_the_limit(dl, cup) > TOL.wrench_residual, 0, 0.05)
    assert released == pytest.approx(closed, rel=1e-6)
    # The same through the object's own centre of mass.
    heavy_side = box.with_mass(1.0, center_of_mass=[released + 1e-4, 0, 0])
    light_side = box.with_mass(1.0, center_of_mass=[released - 1e-4, 0, 0])
    assert not compute_wrench_resistance(heavy_side, g, cup).resisted[0]
    assert compute_wrench_resistance(light_side, g, cup).resisted[0]


def test_without_torque_scaling_almost_nothing_off_centre_is_held(box, cup):
    # s = 1: tau_max = 8.3e-5 N m, delta* = 8.5 um; at 5 mm off the residual is
    # (m g 0.005)^2 / (1 + ...) = 0.0024 > 1e-3: dropped. With s = 1000 it is held.
    weak = cup.replace(torque_scaling=1.0)
    com = np.array([0.005, 0.0, 0.0])
    assert not compute_wrench_resistance(box, top_grasp(), weak, center_of_mass=com).resisted[0]
    assert compute_wrench_resistance(box, top_grasp(), cup, center_of_mass=com).resisted[0]


def random_wrench_problem(box, cup, n, rng):
    """Random wrenches on a handful of sealed grasps on the box, at mixed scales."""
    pts = [
        [0, 0, TOP],
        [0.02, 0.01, TOP],
        [0.04, -0.03, TOP],
        [0.05, 0, 0],
        [0, 0, -TOP],
        [0.01, 0.05, 0.01],
    ]
    app = [DOWN, DOWN, DOWN, [-1, 0, 0], [0, 0, 1], [0, -1, 0]]
    seal = compute_seal(box, SuctionGrasps.from_arrays(pts, app), cup, rng=rng)
    assert np.all(seal.sealed)
    gi = rng.integers(0, len(pts), n)
    force_scale = 10 ** rng.uniform(0, 2.5, n)
    torque_scale = 10 ** rng.uniform(-3, 0, n)
    w = np.concatenate(
        [
            rng.normal(size=(n, 3)) * force_scale[:, None],
            rng.normal(size=(n, 3)) * torque_scale[:, None],
        ],
        axis=1,
    )
    mu = rng.uniform(0, 1, n)
    R, p = seal.frames[gi], seal.contact_points[gi]
    return R, p, p - box.center_of_mass, w, compute_ring_limits(cup, mu)


def explicit_constraints_hold(alpha, limits, tol=1e-9):
    """The ring constraints written out as in Appendix III-B (independent of project_ring)."""
    fx, fy, fz, tx, ty, tz = alpha.T
    fn = fz + limits.vacuum
    mu = limits.tangential * np.sqrt(3)
    srmu = limits.torsional * np.sqrt(3)
    lim = np.sqrt(2) * limits.elastic
    return (
        (np.sqrt(3) * np.abs(fx) <= mu * fn + tol)
        & (np.sqrt(3) * np.abs(fy) <= mu * fn + tol)
        & (np.sqrt(3) * np.abs(tz) <= srmu * fn + tol)
        & (np.sqrt(2) * np.abs(tx) <= lim + tol)
        & (np.sqrt(2) * np.abs(ty) <= lim + tol)
        & (fz >= -limits.vacuum - tol)
    )


def test_fast_path_agrees_with_qp_on_10000_random_wrenches(box, cup):
    # All 10,000 through the fast path; exact feasibility of alpha* = -G^-1 w (by a generic
    # linear solve and the written-out constraints) must match "residual == 0"; the reference
    # QP (clarabel) on a 600-row subsample must match the residual; the 1e-3 decision must
    # match on the subsample. (The full 10,000-row QP comparison is the slow test below.)
    rng = np.random.default_rng(7)
    R, p, d, w, limits = random_wrench_problem(box, cup, 10_000, rng)
    residual, alpha = solve_ring_fast(R, d, w, limits)
    assert np.all(explicit_constraints_hold(alpha, limits))
    G = compute_grasp_maps(p, R, box.center_of_mass)
    a_star = np.linalg.solve(G, -w[:, :, None])[:, :, 0]
    exact = explicit_constraints_hold(a_star, limits, tol=0.0)
    assert 0.05 < exact.mean() < 0.5  # both kinds are well represented
    np.testing.assert_array_equal(residual[exact], 0.0)
    assert np.all(residual[~exact] > 0.0)
    decided, _ = solve_ring_fast(R, d, w, limits, need_residual=False)
    np.testing.assert_array_equal(decided <= TOL.wrench_residual, residual <= TOL.wrench_residual)

    sub = rng.choice(len(w), 600, replace=False)
    ref, ref_alpha = solve_ring_qp(G[sub], w[sub], limits.take(sub))
    assert np.all(explicit_constraints_hold(ref_alpha, limits.take(sub), tol=1e-6))
    np.testing.assert_allclose(residual[sub], ref, rtol=1e-7, atol=1e-8)
    np.testing.assert_array_equal(residual[sub] <= TOL.wrench_residual, ref <= TOL.wrench_residual)


@pytest.mark.slow
def test_fast_path_agrees_with_qp_on_all_10000(box, cup):
    rng = np.random.default_rng(11)
    R, p, d, w, limits = random_wrench_problem(box, cup, 10_000, rng)
    residual, _ = solve_ring_fast(R, d, w, limits)
    ref, _ = solve_ring_qp(compute_grasp_maps(p, R, box.center_of_mass), w, limits)
    np.testing.assert_allclose(residual, ref, rtol=1e-7, atol=1e-8)
    near = np.abs(ref - TOL.wrench_residual) < 1e-8
    agree = (residual <= TOL.wrench_residual) == (ref <= TOL.wrench_residual)
    assert np.all(agree | near)


def test_public_solvers_agree_on_gravity_with_offsets(box, cup, rng):
    g = SuctionGrasps.from_arrays(
        rng.uniform(-0.04, 0.04, (40, 3)) * [1, 1, 0] + [0, 0, TOP], [DOWN] * 40
    )
    fast = compute_wrench_resistance(box, g, cup, friction=0.3)
    qp = compute_wrench_resistance(box, g, cup, friction=0.3, solver="qp")
    np.testing.assert_array_equal(fast.resisted, qp.resisted)
    np.testing.assert_allclose(fast.residual, qp.residual, rtol=1e-7, atol=1e-8)
    # A lever arm over ~1.2 cm along a frame axis (tau_max / m g plus the tolerance) drops it.
    far = np.abs(g.points[:, :2]).max(axis=1) > 0.0125  # per-axis torque box at roll 0
    assert not np.any(fast.resisted & far)


def test_soft_finger_never_resists_a_tangent_torque(box, cup):
    # Proposition 2: (0, tau_e) with tau_e in the tangent plane is orthogonal to the soft finger
    # basis at the contact. About the COM a force f adds d x f, which trades force residual for
    # torque residual: min |f|^2 + |d x f - tau|^2 = tau^2 / (1 + |d|^2) (tau orthogonal to d),
    # with mu = 0 no tangential force at all: tau^2. At tau = 0.05 N m both exceed 1e-3 for any
    # friction, while the ring model holds it exactly (0.05 < tau_max = 0.083).
    tau = 0.05
    w = np.array([0, 0, 0, tau, 0, 0])
    g = top_grasp()
    for mu in (0.0, 0.5, 1.0, 10.0):
        soft = compute_wrench_resistance(box, g, cup, wrench=w, friction=mu, model="soft_finger")
        expected = tau**2 if mu == 0 else tau**2 / (1 + TOP**2)
        assert soft.residual[0] == pytest.approx(expected, rel=1e-6)
        assert soft.sealed[0] and not soft.resisted[0]
        assert soft.contact_wrench.shape == (1, 4)
    ring = compute_wrench_resistance(box, g, cup, wrench=w, friction=0.5)
    assert ring.resisted[0] and ring.residual[0] == 0.0
    # Gravity head-on is fine for both.
    assert compute_wrench_resistance(box, g, cup, model="soft_finger").resisted[0]


def test_unsealed_and_degenerate_rows(box, cup):
    g = SuctionGrasps.from_arrays(
        [[0, 0, TOP], [0.048, 0, TOP], [np.nan, 0, 0], [0, 0, TOP]],
        [DOWN, DOWN, DOWN, [0, 0, 0]],
    )
    res = compute_wrench_resistance(box, g, cup)
    assert res.valid.tolist() == [True, True, False, False]
    assert res.resisted.tolist() == [True, False, False, False]
    assert not np.isnan(res.residual).any()
    assert np.isinf(res.residual[2:]).all()
    assert np.isfinite(res.residual[1])  # edge grasp: no seal, but the contact is analysed


def test_argument_errors(box, cup):
    g = top_grasp()
    with pytest.raises(ConfigError, match="model='cup'"):
        compute_wrench_resistance(box, g, cup, model="cup")
    with pytest.raises(ConfigError, match="solver"):
        compute_wrench_resistance(box, g, cup, solver="slow")
    with pytest.raises(GraspError, match=r"\(6,\)"):
        compute_wrench_resistance(box, g, cup, wrench=[1, 2, 3])
    with pytest.raises(ConfigError, match="friction"):
        compute_wrench_resistance(box, g, cup, friction=-0.1)


def test_wrench_epsilon_is_the_slack_past_the_elastic_torque_limit():
    """A slab held on its top face at offset d from the centre of mass needs the elastic torque
    m g d. The limits bound each of the ring's two torque axes by L = s pi r kappa / sqrt(2), so
    with a tight epsilon the slab is held for every ring roll up to m g d = L and for none past
    sqrt(2) L. The authors' 1e-3 is a squared residual in N^2 and N^2 m^2: it lets the torque run
    past the limit by up to about sqrt(1e-3) N m, here more than the calibrated limit itself."""
    import trimesh

    from suctionkit.contact.robust import Perturbations, compute_robustness
    from suctionkit.cup import SuctionCup
    from suctionkit.mesh import create_object

    mass = 0.434
    slab = create_object(
        trimesh.creation.box((0.2, 0.13, 0.025)), name="slab", mass_kg=mass, compute_poses=False
    )
    offsets = np.arange(0.0, 0.016, 0.00025)
    grasps = SuctionGrasps(
        np.c_[offsets, np.zeros_like(offsets), np.full_like(offsets, 0.0125)],
        np.tile([0.0, 0.0, -1.0], (len(offsets), 1)),
        "object",
    )

    def held(cup):
        return compute_robustness(
            slab, grasps, cup=cup, num_samples=1, rng=np.random.default_rng(0),
            perturbations=Perturbations.none(friction=0.9), T_world_object=np.eye(4),
            mass_kg=mass,
        ).quality > 0.5  # fmt: skip

    cup = SuctionCup()
    limit = cup.torque_scaling * np.pi * cup.radius_m * cup.kappa / np.sqrt(2.0)
    d_limit = limit / (mass * GRAVITY_M_S2)
    tight = held(cup.replace(wrench_epsilon=1e-8))
    assert tight[offsets <= d_limit].all() and not tight[offsets > np.sqrt(2) * d_limit].any()
    loose = held(cup.replace(wrench_epsilon=1e-3))
    assert loose[offsets <= d_limit].all()
    slack = (offsets[loose].max() - np.sqrt(2) * d_limit) * mass * GRAVITY_M_S2  # N m past
    assert 0.5 * limit < slack <= np.sqrt(1e-3) * 1.1
    with pytest.raises(ConfigError, match="wrench_epsilon"):
        SuctionCup(wrench_epsilon=0.0)


def explicit_peel_holds(alpha, limits, tol=1e-9):
    """The peel rows written out: sqrt(2)|tau_x|, sqrt(2)|tau_y| <= eta r f_N."""
    eta_r = limits.peel * np.sqrt(2)
    fn = alpha[:, 2] + limits.vacuum
    return (np.sqrt(2) * np.abs(alpha[:, 3]) <= eta_r * fn + tol) & (
        np.sqrt(2) * np.abs(alpha[:, 4]) <= eta_r * fn + tol
    )


def test_fast_path_agrees_with_qp_with_the_peel_limit(box, cup):
    """With the peel limit the bending torques are bounded by min(elastic, eta r f_N / sqrt 2):
    the fast path's projection (32 stationary points, u = 0 and the kink) against clarabel on
    the explicit 15-row QP, at loads where each of the two limits binds."""
    peel_cup = cup.replace(vacuum_force_n=12.4, kappa=0.001, peel_factor=1.0)
    rng = np.random.default_rng(5)
    R, p, d, _, limits = random_wrench_problem(box, peel_cup, 3000, rng)
    assert limits.peel == pytest.approx(0.0075 / np.sqrt(2))
    # Contact wrenches near the hold's boundary (pulls up to V, small shear and twist, bending
    # torques of the order of both limits), mapped to the object wrenches they would resist.
    a_star = np.c_[
        rng.normal(0, 0.3, (3000, 2)),
        rng.uniform(-12.4, 0.0, 3000),
        rng.normal(0, 0.02, (3000, 2)),
        rng.normal(0, 0.002, 3000),
    ]
    G = compute_grasp_maps(p, R, box.center_of_mass)
    w = -np.einsum("nij,nj->ni", G, a_star)
    residual, alpha = solve_ring_fast(R, d, w, limits)
    assert np.all(explicit_constraints_hold(alpha, limits) & explicit_peel_holds(alpha, limits))
    exact = explicit_constraints_hold(a_star, limits, 0.0) & explicit_peel_holds(a_star, limits, 0)
    elastic_only = explicit_constraints_hold(a_star, limits, 0.0) & ~exact
    assert 0.05 < exact.mean() < 0.6 and elastic_only.mean() > 0.01  # the peel rows bind
    np.testing.assert_array_equal(residual[exact], 0.0)
    assert np.all(residual[~exact] > 0.0)
    eps = peel_cup.wrench_epsilon
    decided, _ = solve_ring_fast(R, d, w, limits, need_residual=False, epsilon=eps)
    np.testing.assert_array_equal(decided <= eps, residual <= eps)
    sub = rng.choice(len(w), 400, replace=False)
    ref, ref_alpha = solve_ring_qp(G[sub], w[sub], limits.take(sub))
    assert np.all(explicit_peel_holds(ref_alpha, limits.take(sub), tol=1e-6))
    np.testing.assert_allclose(residual[sub], ref, rtol=1e-6, atol=1e-9)
    # A peel limit far above the elastic one changes nothing.
    loose = compute_ring_limits(cup.replace(vacuum_force_n=12.4, kappa=0.001), limits.tangential)
    wide = compute_ring_limits(peel_cup.replace(peel_factor=1e6), limits.tangential)
    base, _ = solve_ring_fast(R, d, w, loose)
    same, _ = solve_ring_fast(R, d, w, wide)
    far = base > 0
    np.testing.assert_allclose(same, base, rtol=1e-9, atol=1e-12)
    assert far.any()


def test_peel_limit_holds_a_heavy_slab_only_near_its_centre_of_mass():
    """A slab of mass m held on its top face d from its centre of mass needs the torque m g d
    about one ring axis and pulls m g off the lip, leaving f_N = V - m g. With the elastic limit
    out of the way and a tight epsilon it is held iff sqrt(2) m g d <= eta r (V - m g): a
    0.5 kg slab up to 8.1 mm at eta = 1 and V = 12.4 N, a 0.8 kg one up to 3.1 mm, and one
    heavier than V / g nowhere."""
    import trimesh

    from suctionkit.contact.robust import Perturbations, compute_robustness
    from suctionkit.cup import SuctionCup
    from suctionkit.mesh import create_object

    offsets = np.arange(0.0, 0.012, 0.0001)
    grasps = SuctionGrasps(
        np.c_[offsets, np.zeros_like(offsets), np.full_like(offsets, 0.0125)],
        np.tile([0.0, 0.0, -1.0], (len(offsets), 1)),
        "object",
    )
    cup = SuctionCup(vacuum_force_n=12.4, kappa=1.0, wrench_epsilon=1e-10, peel_factor=1.0)
    limits = []
    for mass in (0.5, 0.8, 1.3):
        slab = create_object(
            trimesh.creation.box((0.2, 0.13, 0.025)), name="slab", mass_kg=mass,
            compute_poses=False,
        )  # fmt: skip
        held = compute_robustness(
            slab, grasps, cup=cup, num_samples=1, rng=np.random.default_rng(0),
            perturbations=Perturbations.none(friction=0.9), T_world_object=np.eye(4),
            mass_kg=mass,
        ).quality > 0.5  # fmt: skip
        weight = mass * GRAVITY_M_S2
        d_limit = max(cup.radius_m * (cup.vacuum_force_n - weight), 0.0) / (np.sqrt(2) * weight)
        limits.append(round(d_limit * 1000, 1))
        # Ring rolls are sampled, so the bound holds on the ring's diagonal axes up to sqrt(2).
        assert not held[offsets > np.sqrt(2) * d_limit + 2e-4].any()
        if d_limit > 0:
            assert held[offsets <= d_limit - 2e-4].all()
        else:
            assert not held.any()
    assert limits == [8.1, 3.1, 0.0]
    with pytest.raises(ConfigError, match="peel_factor"):
        SuctionCup(peel_factor=-1.0)
