"""Robust wrench resistance: perturbation sampling and the Monte-Carlo quality.

Numbers used below (the paper's cup): a spring first exceeds 10 % at a tilt of 13.9 degrees
(0.2424 rad) when a vertex faces the tilt, about 15 degrees between vertices; a 1 kg object is
dropped once the lever arm exceeds ~11.7 mm along a frame axis (test_wrench.py).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.stats import truncnorm

from suctionkit.contact import (
    Perturbations,
    compute_robust_wrench_resistance,
    compute_robustness,
    compute_wrench_resistance,
)
from suctionkit.contact.robust import sample_truncated_normal
from suctionkit.errors import ConfigError
from suctionkit.geometry import exp_so3, make_transform
from suctionkit.grasp import SuctionGrasps

TOP = 0.025
PAPER = Perturbations.paper()
"""The analytic numbers here are the paper's cup (the ``cup`` fixture) under the paper's
perturbations; the calibrated defaults' sideways acceleration would load the paper cup's
torque limit as well."""
DOWN = [0.0, 0.0, -1.0]


def top_grasps(xs):
    return SuctionGrasps.from_arrays([[x, 0.0, TOP] for x in xs], [DOWN] * len(xs))


def test_head_on_at_the_centre_of_a_large_face_is_robust(box, cup):
    # The paper's perturbations: the approach tilts by grasp and object rotations, each N(0, 0.1^2)
    # per axis, so the tilt is roughly Rayleigh with sigma = 0.1 sqrt(2); P(tilt < 0.2424) =
    # 1 - exp(-0.2424^2 / (2 * 0.02)) = 0.77 (a little more between vertices). The lever arm
    # (COM 2.5 mm, grasp point 1 mm, object rotation 0.1 * 25 mm per axis) stays well under
    # 11.7 mm, so almost every sealed sample holds.
    res = compute_robustness(
        box,
        top_grasps([0.0]),
        cup,
        num_samples=1000,
        rng=np.random.default_rng(0),
        perturbations=Perturbations.paper(),
    )
    assert res.valid[0] and res.nominal_sealed[0]
    assert 0.74 < res.seal_fraction[0] < 0.86
    assert res.quality[0] > 0.6
    assert res.quality[0] >= res.seal_fraction[0] - 0.02


def test_seal_fraction_under_approach_rotation_only(box, cup):
    # Only the approach turns (0.1 rad per axis): the tilt is Rayleigh(0.1), and the seal holds
    # iff tilt < 13.9..15 degrees: P between 1 - exp(-0.2424^2 / 0.02) = 0.947 and 0.967.
    pert = Perturbations(0.0, 0.1, 0.0, 0.0, 0.0, wrench_force_n=0.0)
    res = compute_robustness(
        box,
        top_grasps([0.0]),
        cup,
        num_samples=2000,
        perturbations=pert,
        rng=np.random.default_rng(1),
    )
    assert 0.935 < res.seal_fraction[0] < 0.978  # binomial sd 0.005


def test_without_perturbations_the_quality_is_the_nominal_verdict(box, cup):
    # No noise: each sample is the nominal grasp (with a random roll), so the quality is 0 or 1
    # and equals seal & wrench resistance of the nominal grasp. The elastic torque limit is a
    # box in the (rolled) contact frame: a 1 kg object is held up to 11.7 mm from the COM
    # along a frame axis and up to ~16.5 mm along a diagonal, so offsets outside 11.7..17 mm
    # have the same verdict at every roll.
    xs = [0.0, 0.005, 0.011, 0.02, 0.03, 0.047]
    g = top_grasps(xs)
    res = compute_robustness(
        box, g, cup, num_samples=3, perturbations=Perturbations.none(), rng=np.random.default_rng(2)
    )
    nominal = compute_wrench_resistance(box, g, cup, friction=0.5)
    np.testing.assert_array_equal(res.quality, nominal.resisted.astype(float))
    np.testing.assert_array_equal(res.quality, [1, 1, 1, 0, 0, 0])
    assert res.nominal_reason.tolist()[-1] == 2  # near the edge: no contact


def test_sideways_acceleration_loads_the_height_of_the_centre_of_mass(box, cup):
    # A head-on grasp over the COM of the 5 cm box: gravity makes no torque, a sideways
    # acceleration a makes m a h with h = 25 mm. The paper cup's elastic torque limit (1 kg) is
    # 0.115 N m along a frame axis and 0.162 N m along a diagonal (with the residual tolerance),
    # so a = 2 m/s^2 (0.05 N m) holds at every direction and roll and a = 8 (0.2 N m) at none;
    # the 8 N of shear is far inside the friction limit (mu V = 125 N).
    g = top_grasps([0.0])
    quality = {}
    for a in (0.0, 2.0, 8.0):
        pert = dataclasses.replace(Perturbations.none(), lateral_accel_m_s2=a)
        res = compute_robustness(
            box, g, cup, num_samples=200, perturbations=pert, rng=np.random.default_rng(3)
        )
        quality[a] = res.quality[0]
    assert quality == {0.0: 1.0, 2.0: 1.0, 8.0: 0.0}


def test_sideways_acceleration_is_horizontal_and_uniform_in_direction():
    from suctionkit.contact.robust import _horizontal

    rng = np.random.default_rng(0)
    gravity = exp_so3(rng.normal(0.0, 1.0, (4000, 3))) @ np.array([0.0, 0.0, -1.0])
    u = _horizontal(gravity, rng)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("ni,ni->n", u, gravity), 0.0, atol=1e-12)
    flat = _horizontal(np.tile([0.0, 0.0, -1.0], (4000, 1)), rng)  # gravity straight down
    angle = np.arctan2(flat[:, 1], flat[:, 0])
    counts, _ = np.histogram(angle, bins=8, range=(-np.pi, np.pi))
    assert counts.min() > 400 and counts.max() < 600  # 500 expected per octant


def test_paper_perturbations_and_zero_acceleration_draw_the_same_numbers(box, cup):
    # lateral_accel_m_s2 = 0 draws nothing: the paper's model is reproduced bit for bit.
    g = top_grasps([0.0, 0.01, 0.02])
    a = compute_robustness(box, g, cup, 20, np.random.default_rng(5), Perturbations.paper())
    same = Perturbations(
        grasp_point_m=1e-3,
        grasp_rotation_rad=0.1,
        object_translation_m=1e-3,
        object_rotation_rad=0.1,
        lateral_accel_m_s2=0.0,
    )
    b = compute_robustness(box, g, cup, 20, np.random.default_rng(5), same)
    np.testing.assert_array_equal(a.quality, b.quality)
    assert Perturbations.paper().lateral_accel_m_s2 == 0.0
    assert Perturbations.paper().friction_mean == 0.5  # the calibrated default is 0.9


def test_edge_grasp_is_not_robust_and_rows_do_not_mix(box, cup):
    # 3 mm from the edge the ring overhangs by 4.5 mm. The point is 54 mm from the COM, so the
    # 0.1 rad object rotation moves it by ~5 mm: a few samples land far enough inside to seal,
    # but none holds 1 kg on a 47 mm lever arm.
    res = compute_robustness(
        box,
        top_grasps([0.0, 0.047, 0.0]),
        cup,
        num_samples=100,
        rng=np.random.default_rng(3),
        perturbations=Perturbations.paper(),
    )
    assert res.quality[1] == 0.0 and res.seal_fraction[1] < 0.2
    assert not res.nominal_sealed[1]
    assert res.quality[0] > 0.6 and res.quality[2] > 0.6


def test_gravity_direction_follows_the_object_pose(box, cup):
    # Rolled 90 degrees about world x the box's top face (object +z) faces world -y: a grasp
    # there holds gravity by friction with a 25 mm lever arm to the COM, m g 0.025 = 0.245 N m
    # > tau_max = 0.083 N m, so it drops.
    T = make_transform(exp_so3([[np.pi / 2, 0, 0]])[0])
    g = top_grasps([0.0])
    upright = compute_robust_wrench_resistance(box, g, cup, 50, np.random.default_rng(4), PAPER)
    rolled = compute_robust_wrench_resistance(
        box, g, cup, 50, np.random.default_rng(4), PAPER, T_world_object=T
    )
    assert upright[0] > 0.6 and rolled[0] == 0.0


def test_degenerate_grasps_give_zero_quality_and_the_rest_is_computed(box, cup):
    g = SuctionGrasps.from_arrays(
        [[0, 0, TOP], [0, 0, TOP], [np.nan, 0, 0], [0, 0, TOP + 0.05], [0.001, 0, TOP]],
        [DOWN, [0, 0, 0], DOWN, DOWN, DOWN],
    )
    res = compute_robustness(
        box, g, cup, num_samples=50, rng=np.random.default_rng(5), perturbations=PAPER
    )
    assert res.valid.tolist() == [True, False, False, False, True]
    assert np.all(np.isfinite(res.quality)) and np.all((res.quality >= 0) & (res.quality <= 1))
    np.testing.assert_array_equal(res.quality[1:4], 0.0)
    assert res.quality[0] > 0.6 and res.quality[4] > 0.6


def test_reproducible_and_default_rng(box, cup):
    g = top_grasps([0.0, 0.02])
    a = compute_robust_wrench_resistance(box, g, cup, 20, np.random.default_rng(9))
    b = compute_robust_wrench_resistance(box, g, cup, 20, np.random.default_rng(9))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(
        compute_robust_wrench_resistance(box, g, cup), compute_robust_wrench_resistance(box, g, cup)
    )
    assert len(compute_robustness(box, SuctionGrasps.empty(), cup)) == 0


def test_truncated_normal_friction():
    rng = np.random.default_rng(6)
    mu = sample_truncated_normal(0.5, 0.1, 0.0, 1.0, 50_000, rng)
    assert mu.min() >= 0 and mu.max() <= 1
    assert mu.mean() == pytest.approx(0.5, abs=0.003) and mu.std() == pytest.approx(0.1, rel=0.02)
    # Heavy truncation: compare with scipy's truncated normal moments.
    mu = sample_truncated_normal(0.9, 0.3, 0.0, 1.0, 50_000, rng)
    ref = truncnorm((0 - 0.9) / 0.3, (1 - 0.9) / 0.3, loc=0.9, scale=0.3)
    assert mu.max() <= 1.0
    assert mu.mean() == pytest.approx(ref.mean(), abs=0.004)
    assert mu.std() == pytest.approx(ref.std(), rel=0.03)


def test_perturbation_validation():
    with pytest.raises(ConfigError, match="grasp_point_m=-0.001"):
        Perturbations(grasp_point_m=-1e-3)
    with pytest.raises(ConfigError, match="friction_mean"):
        Perturbations(friction_mean=1.5)
    with pytest.raises(ConfigError, match="num_samples"):
        compute_robustness(None, top_grasps([0.0]), num_samples=0)


def test_large_batches_are_processed_in_blocks(box, cup, monkeypatch):
    import suctionkit.contact.robust as robust_module

    monkeypatch.setattr(robust_module, "ROBUST_CHUNK_ROWS", 40)  # 4 grasps of 10 samples
    g = top_grasps([0.0, 0.047] * 7)
    res = compute_robustness(
        box, g, cup, num_samples=10, rng=np.random.default_rng(8), perturbations=PAPER
    )
    assert len(res) == 14 and res.num_samples == 10
    assert np.all(res.quality[1::2] == 0.0)  # the edge grasps, in every block
    assert res.quality[0::2].mean() > 0.6  # the centre grasps
    assert np.all(res.nominal_sealed[0::2]) and not np.any(res.nominal_sealed[1::2])


def test_bellow_swing_holds_a_slab_only_while_it_stays_short_of_the_stop():
    """A slab of mass m held on its top face d from its centre of mass, h = 12.5 mm above it,
    hangs from the bellow as a pendulum of stiffness K = k + m g h. It is carried iff the
    offset's torque plus twice the transport's, m g d + 2 m a h, stays within stop * K: up to
    3.8 mm for 0.5 kg and 14.5 mm for 0.2 kg at the judge's k = 0.1 N m/rad, a = 3 m/s^2 and
    a 20 degree stop. The QP's limits are out of the way, so only the swing decides."""
    import trimesh

    from suctionkit.constants import GRAVITY_M_S2
    from suctionkit.contact.robust import Perturbations, compute_robustness
    from suctionkit.cup import SuctionCup
    from suctionkit.grasp import SuctionGrasps
    from suctionkit.mesh import create_object

    offsets = np.arange(0.0, 0.03, 0.0002)
    grasps = SuctionGrasps(
        np.c_[offsets, np.zeros_like(offsets), np.full_like(offsets, 0.0125)],
        np.tile([0.0, 0.0, -1.0], (len(offsets), 1)),
        "object",
    )
    stop = np.radians(20.0)
    cup = SuctionCup(vacuum_force_n=250.0, kappa=1.0, bellow_stop_rad=stop)
    limits = []
    for mass in (0.5, 0.2):
        slab = create_object(
            trimesh.creation.box((0.2, 0.13, 0.025)), name="slab", mass_kg=mass,
            compute_poses=False,
        )  # fmt: skip

        def held(c, slab=slab, mass=mass):
            return compute_robustness(
                slab, grasps, cup=c, num_samples=1, rng=np.random.default_rng(0),
                perturbations=Perturbations.none(friction=0.9), T_world_object=np.eye(4),
                mass_kg=mass,
            ).quality > 0.5  # fmt: skip

        weight, h = mass * GRAVITY_M_S2, 0.0125
        d_limit = (stop * (0.1 + weight * h) - 2 * mass * 3.0 * h) / weight
        limits.append(round(d_limit * 1000, 1))
        swing = held(cup)
        assert swing[offsets <= d_limit - 1e-4].all() and not swing[offsets > d_limit + 1e-4].any()
        assert held(cup.replace(bellow_stop_rad=0.0)).all()  # off: the paper's model holds all
    assert limits == [3.8, 14.5]


def test_swing_check_refuses_an_inverted_pendulum_and_bad_settings():
    from suctionkit.contact.robust import swing_clears_stop
    from suctionkit.cup import SuctionCup
    from suctionkit.errors import ConfigError

    cup = SuctionCup(bellow_stop_rad=0.35)
    down = np.array([[0.0, 0.0, -1.0]] * 3)
    contact = np.zeros((3, 3))
    com = np.array([[0.0, 0.0, -0.02], [0.0, 0.0, 0.02], [0.0, 0.0, 0.02]])  # below, above x2
    ok = swing_clears_stop(contact, com, down, np.array([0.2, 0.2, 1.0]), cup)
    # Below the cup: stable. Above it: 0.2 kg is held up by the bellow (K = 0.1 - 0.04 > 0,
    # and 2 m a h = 0.024 > 0.35 K = 0.021: swings into the stop), 1 kg tips over (K < 0).
    assert ok.tolist() == [True, False, False]
    assert swing_clears_stop(contact, com, down, np.array([0.05] * 3), cup)[1]
    for bad in ({"bellow_stop_rad": -0.1}, {"bellow_stop_rad": 2.0},
                {"bellow_stiffness_nm_rad": 0.0}, {"swing_accel_m_s2": -1.0}):  # fmt: skip
        with pytest.raises(ConfigError):
            SuctionCup(**bad)
