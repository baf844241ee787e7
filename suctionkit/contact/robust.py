"""Robust wrench resistance (paper Sec. IV-C and Appendix V-A).

The quality of a grasp is the probability that it seals and resists the target wrench under
perturbations of the grasp pose, the object pose, the centre of mass, the friction coefficient
and the wrench, estimated as the mean over J samples. All N x J samples are flattened into one
batch: one ray cast recomputes the seal on every perturbed geometry, then one vectorised wrench
solve decides resistance.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, fields

import numpy as np
from scipy.special import ndtr, ndtri

from suctionkit.constants import GRAVITY_M_S2, TARGET_MASS_KG, TOL
from suctionkit.contact.seal import SealCore, compute_seal_core
from suctionkit.contact.wrench import (
    check_mass,
    compute_gravity_direction,
    compute_ring_limits,
    solve_ring_fast,
)
from suctionkit.cup import SuctionCup
from suctionkit.errors import ConfigError
from suctionkit.geometry import exp_so3

log = logging.getLogger(__name__)

ROBUST_CHUNK_ROWS = 40000
"""Perturbed samples per block (one ray cast each): bounds memory for large batches. The
random draws are made block by block, so results depend on this constant (not on anything
the caller passes)."""


@dataclass(frozen=True)
class Perturbations:
    """Standard deviations of the perturbations sampled by the robust metric.

    The paper writes them as ``N(0, s I)``; they are read as standard deviations, as the
    authors' code names them ``sigma`` (as variances, 0.001 would move the grasp point by 3 cm,
    twice the cup's diameter). The pose perturbations are the paper's (Appendix V-A); the
    friction mean and the sideways acceleration were calibrated
    (:data:`suctionkit.cup.CALIBRATION_RUN`, the highest AP on the judge's executed validation
    grasps). :meth:`paper` gives the paper's values.
    """

    grasp_point_m: float = 1e-3
    """Translation of the grasp point, per axis (the paper's; the calibration kept it)."""
    grasp_rotation_rad: float = 0.1
    """Rotation of the approach direction, per axis of the rotation vector (Lie algebra)."""
    object_translation_m: float = 1e-3
    """Translation of the object pose, per axis."""
    object_rotation_rad: float = 0.1
    """Rotation of the object pose about its centre of mass, per axis of the rotation vector;
    it moves the grasp relative to the object and turns the gravity direction."""
    center_of_mass_m: float = 2.5e-3
    """Displacement of the centre of mass, per axis."""
    friction_mean: float = 0.9
    """Mean of the friction coefficient's Gaussian (truncated to ``friction_range``): 0.9
    (calibrated, flat from 0.7 up; the paper's 0.5)."""
    friction_std: float = 0.1
    """Standard deviation of the friction coefficient's Gaussian before truncation."""
    friction_range: tuple[float, float] = (0.0, 1.0)
    """Truncation interval of the friction coefficient."""
    wrench_force_n: float = 0.01
    """Gaussian noise added to the target force, per axis (paper: N(0, 0.01 I))."""
    lateral_accel_m_s2: float = 0.0
    """Horizontal acceleration of the held object (the robot moving it away), applied at the
    centre of mass in a uniformly random horizontal direction per sample: the target force
    becomes ``m (g + a)`` with ``|a| = lateral_accel_m_s2`` perpendicular to gravity. Its
    torque about the contact grows with the height of the centre of mass below the cup, which
    gravity alone never loads (a tall object grasped on top). 0, gravity alone, is the paper's
    and the calibration's choice (with the object's own mass as the target it ranks the
    validation grasps best; with the authors' 1 kg target the calibration chose 6 m/s^2,
    docs/calibration.md); at 0 no random numbers are drawn."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if not all(np.isfinite(x) and x >= 0 for x in values):
                raise ConfigError(f"Perturbations.{f.name}={value!r} must be finite and >= 0")
        lo, hi = self.friction_range
        if not lo <= self.friction_mean <= hi:
            raise ConfigError(
                f"Perturbations.friction_mean={self.friction_mean!r} must lie in "
                f"friction_range={self.friction_range!r}"
            )

    @classmethod
    def paper(cls, **changes) -> Perturbations:
        """The paper's values (Appendix V-A): 1 mm and 0.1 rad, friction N(0.5, 0.1), gravity
        alone."""
        values = {
            "grasp_point_m": 1e-3,
            "grasp_rotation_rad": 0.1,
            "object_translation_m": 1e-3,
            "object_rotation_rad": 0.1,
            "friction_mean": 0.5,
            "lateral_accel_m_s2": 0.0,
        }
        return cls(**{**values, **changes})

    @classmethod
    def none(cls, friction: float = 0.5) -> Perturbations:
        """No perturbation at all (every sample is the nominal grasp, with a fixed friction)."""
        return cls(
            grasp_point_m=0.0,
            grasp_rotation_rad=0.0,
            object_translation_m=0.0,
            object_rotation_rad=0.0,
            center_of_mass_m=0.0,
            friction_mean=friction,
            friction_std=0.0,
            friction_range=(0.0, max(1.0, friction)),
            wrench_force_n=0.0,
            lateral_accel_m_s2=0.0,
        )


@dataclass(frozen=True, eq=False)
class RobustResult:
    """Robust wrench resistance of N grasps.

    Attributes
    ----------
    quality : (N,) float64
        Fraction of the J perturbed samples that seal and resist the wrench, in [0, 1]; 0 for
        invalid grasps (never NaN).
    valid : (N,) bool
        The nominal grasp is not degenerate (finite, unit approach, point on the surface).
    seal_fraction : (N,) float64
        Fraction of the samples that seal.
    nominal_sealed : (N,) bool
        The unperturbed grasp seals (with a random roll).
    nominal_reason : (N,) int8
        :class:`~suctionkit.contact.seal.SealReason` code of the unperturbed grasp.
    nominal_max_stretch : (N,) float64
        Spring stretch of the unperturbed grasp (the SS baseline metric).
    num_samples : int
        J.
    """

    quality: np.ndarray
    valid: np.ndarray
    seal_fraction: np.ndarray
    nominal_sealed: np.ndarray
    nominal_reason: np.ndarray
    nominal_max_stretch: np.ndarray
    num_samples: int

    def __len__(self) -> int:
        return len(self.quality)


def sample_truncated_normal(mean, std, low, high, size, rng: np.random.Generator) -> np.ndarray:
    """Draws from ``N(mean, std^2)`` truncated to ``[low, high]`` by inverting the CDF."""
    if std == 0:
        return np.full(size, np.clip(mean, low, high), dtype=np.float64)
    a, b = ndtr((low - mean) / std), ndtr((high - mean) / std)
    return mean + std * ndtri(rng.uniform(a, b, size))


def compute_robustness(
    obj,
    grasps,
    cup: SuctionCup | None = None,
    num_samples: int = 10,
    rng: np.random.Generator | None = None,
    perturbations: Perturbations | None = None,
    T_world_object=None,
    *,
    mass_kg: float = TARGET_MASS_KG,
) -> RobustResult:
    """Robust wrench resistance: the probability of sealing and resisting gravity.

    Parameters
    ----------
    obj : ObjectModel
    grasps : SuctionGrasps
        N grasps in the object frame.
    cup : SuctionCup, optional
        Defaults to ``SuctionCup()``.
    num_samples : int
        J perturbed samples per grasp (the authors' code: 10).
    rng : numpy.random.Generator, optional
        Source of all perturbations and cup rolls; ``None`` uses ``default_rng(0)`` so that
        results are reproducible.
    perturbations : Perturbations, optional
        Defaults to ``Perturbations()`` (the calibrated values; ``Perturbations.paper()`` for
        the paper's).
    T_world_object : (4, 4) or (N, 4, 4) float, optional
        Object pose; sets the nominal gravity direction (world -z) in the object frame. A stack
        gives each grasp its own pose (one batch for grasps executed in several poses).
    mass_kg : float or (N,) float
        Mass of the gravity target wrench at the centre of mass; the authors use 1.0 kg for
        every object.

    Returns
    -------
    RobustResult

    Notes
    -----
    Per sample j of grasp i: the grasp point moves by ``N(0, sp^2 I)``, the approach turns by
    ``exp(N(0, sg^2 I))``, the object pose turns by ``R_o = exp(N(0, so^2 I))`` about the centre
    of mass ``c`` and shifts by ``t_o ~ N(0, st^2 I)``; the grasp, fixed in the world, is seen
    in the moved object frame as ``p' = R_o^T (p + dp - c - t_o) + c``, ``v' = R_o^T exp(dw) v``,
    and gravity turns by ``R_o^T``. The centre of mass moves by ``N(0, sc^2 I)``, the friction
    coefficient is drawn from the truncated Gaussian and the target force gets Gaussian noise.
    With ``lateral_accel_m_s2`` > 0 the target force also gets ``m a`` along a random direction
    perpendicular to the perturbed gravity. The seal is recomputed on the perturbed grasp with a
    random roll, without the
    surface-distance validity check (a perturbed grasp is off the surface by design; the cup
    seals where its approach line meets the mesh), then the ring wrench resistance.
    """
    cup = SuctionCup() if cup is None else cup
    pert = Perturbations() if perturbations is None else perturbations
    rng = np.random.default_rng(0) if rng is None else rng
    if int(num_samples) != num_samples or num_samples < 1:
        raise ConfigError(f"num_samples={num_samples!r} must be an integer >= 1")
    n, j = len(grasps), int(num_samples)
    mass = np.broadcast_to(np.asarray(mass_kg, dtype=np.float64), (n,))
    for m in np.unique(mass):
        check_mass(float(m))
    poses = None if T_world_object is None else np.asarray(T_world_object, dtype=np.float64)
    if poses is not None and poses.ndim == 3:
        if poses.shape != (n, 4, 4):
            raise ConfigError(
                f"T_world_object of shape {poses.shape} must be (4, 4) or ({n}, 4, 4)"
            )
        gravity = np.einsum("nji,j->ni", poses[:, :3, :3], np.array([0.0, 0.0, -1.0]))
    else:
        gravity = np.broadcast_to(compute_gravity_direction(poses), (n, 3))
    chunk = max(1, ROBUST_CHUNK_ROWS // j)
    parts = [
        _robust_block(obj, grasps[s], cup, j, rng, pert, gravity[s], mass[s])
        for s in (slice(i, i + chunk) for i in range(0, n, chunk))
    ]
    if not parts:
        parts = [_robust_block(obj, grasps, cup, j, rng, pert, gravity, mass)]
    return RobustResult(
        **{
            f.name: np.concatenate([getattr(b, f.name) for b in parts])
            for f in fields(RobustResult)
            if f.name != "num_samples"
        },
        num_samples=j,
    )


def _robust_block(obj, grasps, cup, j, rng, pert, gravity, mass_kg) -> RobustResult:
    """:func:`compute_robustness` for one block of grasps (all samples in one ray cast)."""
    n = len(grasps)
    m = n * j
    com = np.asarray(obj.center_of_mass, dtype=np.float64)

    # Perturbed samples, flattened grasp-major: row i * J + s is sample s of grasp i.
    p = np.repeat(grasps.points, j, axis=0)
    v = np.repeat(grasps.approaches, j, axis=0)
    R_o = exp_so3(rng.normal(0.0, pert.object_rotation_rad, (m, 3))) if m else np.zeros((0, 3, 3))
    R_g = exp_so3(rng.normal(0.0, pert.grasp_rotation_rad, (m, 3))) if m else np.zeros((0, 3, 3))
    dp = rng.normal(0.0, pert.grasp_point_m, (m, 3))
    t_o = rng.normal(0.0, pert.object_translation_m, (m, 3))
    p_s = np.einsum("nji,nj->ni", R_o, p + dp - com - t_o) + com
    v_s = np.einsum("nji,nj->ni", R_o, np.einsum("nij,nj->ni", R_g, v))
    g_s = np.einsum("nji,nj->ni", R_o, np.repeat(gravity, j, axis=0))
    com_s = com + rng.normal(0.0, pert.center_of_mass_m, (m, 3))
    lo, hi = pert.friction_range
    mu = sample_truncated_normal(pert.friction_mean, pert.friction_std, lo, hi, m, rng)
    weight = np.repeat(mass_kg, j)[:, None] * GRAVITY_M_S2
    force = weight * g_s + rng.normal(0.0, pert.wrench_force_n, (m, 3))
    if pert.lateral_accel_m_s2 > 0 and m:
        force += (weight / GRAVITY_M_S2) * pert.lateral_accel_m_s2 * _horizontal(g_s, rng)
    roll = rng.uniform(0.0, 2.0 * np.pi, n + m)

    # One seal computation (one ray cast) for the nominal grasps and all samples.
    tol = np.concatenate([np.full(n, TOL.surface_distance_m), np.full(m, np.inf)])
    core = compute_seal_core(
        obj,
        np.concatenate([grasps.points, p_s]),
        np.concatenate([grasps.approaches, v_s]),
        cup,
        roll,
        surface_tolerance_m=tol,
    )
    nominal_valid = core.valid[:n]
    sealed = core.sealed[n:]
    resisted = _resists(core, n, sealed, com_s, force, mu, cup)
    if cup.bellow_stop_rad > 0:
        resisted &= swing_clears_stop(
            core.contact_points[n:], com_s, g_s, weight[:, 0] / GRAVITY_M_S2, cup
        )
    success = (sealed & resisted).reshape(n, j)
    quality = np.where(nominal_valid, success.mean(axis=1), 0.0)
    seal_fraction = np.where(nominal_valid, sealed.reshape(n, j).mean(axis=1), 0.0)
    return RobustResult(
        quality=quality,
        valid=nominal_valid,
        seal_fraction=seal_fraction,
        nominal_sealed=core.sealed[:n],
        nominal_reason=core.reason[:n],
        nominal_max_stretch=core.max_stretch[:n],
        num_samples=j,
    )


def swing_clears_stop(contact_points, center_of_mass, gravity, mass_kg, cup) -> np.ndarray:
    """(M,) bool: the object, hanging from the bellow at the contact point, stays short of the
    bellow's stop (:attr:`SuctionCup.bellow_stop_rad`).

    With ``h`` the depth of the centre of mass under the contact point along gravity and ``d``
    its horizontal offset, the pendulum's stiffness is ``K = k + m g h`` and its peak tilt
    ``(m g d + 2 m a |h|) / K``: the tilt that balances the offset, plus twice the tilt that
    the sideways acceleration ``a`` holds. A centre of mass above the contact point with
    ``K <= 0`` tips over. Rows with a non-finite contact point are False.

    Parameters
    ----------
    contact_points, center_of_mass : (M, 3) float
    gravity : (M, 3) float
        Gravity's direction in the same frame (normalised here).
    mass_kg : (M,) float
    cup : SuctionCup
    """
    g_hat = gravity / np.linalg.norm(gravity, axis=1, keepdims=True)
    r = np.asarray(center_of_mass, float) - np.asarray(contact_points, float)
    h = np.sum(r * g_hat, axis=1)
    d = np.linalg.norm(r - h[:, None] * g_hat, axis=1)
    weight = np.asarray(mass_kg, float) * GRAVITY_M_S2
    stiffness = cup.bellow_stiffness_nm_rad + weight * h
    torque = weight * d + 2.0 * weight / GRAVITY_M_S2 * cup.swing_accel_m_s2 * np.abs(h)
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = (stiffness > 0) & (torque <= cup.bellow_stop_rad * stiffness)
    return ok & np.all(np.isfinite(r), axis=1)


def _horizontal(gravity: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(M, 3) unit vectors perpendicular to each (unit) gravity direction, uniform in angle."""
    g = gravity / np.linalg.norm(gravity, axis=1, keepdims=True)
    helper = np.where(np.abs(g[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(g, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(g, e1)
    theta = rng.uniform(0.0, 2.0 * np.pi, (len(g), 1))
    return np.cos(theta) * e1 + np.sin(theta) * e2


def _resists(core: SealCore, offset: int, sealed, com_s, force, mu, cup) -> np.ndarray:
    """Ring-model resistance of the sealed samples (rows ``offset:`` of ``core``)."""
    resisted = np.zeros(len(sealed), dtype=bool)
    idx = np.flatnonzero(sealed)
    if not len(idx):
        return resisted
    rows = idx + offset
    wrench = np.zeros((len(idx), 6))
    wrench[:, :3] = force[idx]
    residual, _ = solve_ring_fast(
        core.frames[rows],
        core.contact_points[rows] - com_s[idx],
        wrench,
        compute_ring_limits(cup, mu[idx]),
        need_residual=False,
        epsilon=cup.wrench_epsilon,
    )
    resisted[idx] = residual <= cup.wrench_epsilon
    return resisted


def compute_robust_wrench_resistance(
    obj,
    grasps,
    cup: SuctionCup | None = None,
    num_samples: int = 10,
    rng: np.random.Generator | None = None,
    perturbations: Perturbations | None = None,
    T_world_object=None,
    *,
    mass_kg: float = TARGET_MASS_KG,
) -> np.ndarray:
    """The robust wrench resistance quality ``(N,)`` in [0, 1]; see :func:`compute_robustness`."""
    return compute_robustness(
        obj, grasps, cup, num_samples, rng, perturbations, T_world_object, mass_kg=mass_kg
    ).quality
