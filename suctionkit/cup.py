"""The suction cup: geometry and material of the compliant spring model (paper Sec. IV)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suctionkit.config import ConfigMixin

CALIBRATION_RUN = (
    "docs/results/calibration_two_starts.json: `suctionkit calibrate trials90 --out "
    "calib90-two-starts` on 1,345 known-random trials (`suctionkit evaluate --protocol "
    "known-random --objects objects90 --trials 5`) of 90 generated validation objects "
    "(`suctionkit objects generate --seed 2 --count 90`); coordinate descent from the paper's "
    "constants and from the judge's physical load; held-out AP 0.943 (Spearman 0.801) at J = 20 "
    "against the paper constants' 0.618 (0.476) and the first calibration's 0.846 (0.666, "
    "docs/results/calibration.json)"
)
"""The run that chose the calibrated defaults of :class:`SuctionCup`,
:class:`~suctionkit.contact.Perturbations` and the target mass (docs/calibration.md)."""


@dataclass(frozen=True)
class SuctionCup(ConfigMixin):
    """A circular single-bellow suction cup, modelled as a conical spring system.

    Defaults are the paper's hardware (15 mm diameter cup, 8 vertices, torque scaling 1000)
    with the cone height, stretch limit, V and kappa the calibration chose
    (:data:`CALIBRATION_RUN`; the paper's values are :meth:`paper`).

    Examples
    --------
    >>> cup = SuctionCup()
    >>> round(cup.radius_m * 2, 3)
    0.015
    >>> wide = cup.replace(radius_m=0.01)
    """

    radius_m: float = 0.0075
    """Radius r of the contact ring (the paper's cup is 15 mm in diameter)."""
    height_m: float = 0.01125
    """Cone height h of the undeformed spring pyramid: 1.5 r (calibrated, :data:`CALIBRATION_RUN`;
    the paper's h = 2r = 15 mm ranks the judge's executed validation grasps a little worse, 0.895
    against 0.902 fitting AP in the descent's last sweep). With the 20 % stretch limit the cone
    springs tolerate about as much surface tilt as the paper's h with 10 %."""
    num_vertices: int = 8
    """Number n of perimeter vertices (the paper's Fig. 2 uses 8)."""
    num_spring_samples: int = 3
    """Extra points sampled along each perimeter spring between vertices, so that the rim is
    checked to lie on the surface the whole way (catches edges, ridges and holes)."""
    max_stretch: float = 0.20
    """Largest allowed relative change in any spring's length: 20 % (calibrated,
    :data:`CALIBRATION_RUN`; the paper's 10 %, from its ref. [26], rejects curved patches that
    the judge's conforming lip seals)."""
    vacuum_force_n: float = 6.0
    """Vacuum force V in newtons: 6 N (calibrated, :data:`CALIBRATION_RUN`, with each object's own
    mass as the target; flat from 4.5 to 12.4 N, the judge's p A, and far below the paper's
    250 N, at which the object's weight hardly loads the seal). The pull of the target weight
    leaves ``V - m g`` to press the lip, so heavy objects are held only near their centre of
    mass, as the judge's bellows cup holds them."""
    kappa: float = 0.001
    """Material limit kappa bounding the elastic restoring torques: 0.001 (calibrated,
    :data:`CALIBRATION_RUN`; the paper's 0.005). Only the product with ``torque_scaling``
    enters the torque limits (``s pi r kappa / sqrt(2)`` = 0.017 N m here, 0.083 N m with the
    paper's); :attr:`wrench_epsilon` lets about 0.03 N m more through."""
    torque_scaling: float = 1000.0
    """Scale applied to the elastic torque limits (authors' code)."""
    wrench_epsilon: float = 1e-3
    """The paper's epsilon: a sealed grasp resists a wrench iff the ring QP's residual
    ``min ||G alpha + w||^2`` is at most this (authors' code: 1e-3). The residual adds squared
    newtons and squared newton-metres, so 1e-3 lets a torque up to about 0.03 N m past the
    elastic limit, more than the calibrated limit itself (0.017 N m); the paper grid-searched
    epsilon with the other constants, and ``suctionkit calibrate`` sweeps it."""
    peel_factor: float = 0.0
    """Peel limit eta, beyond the paper's model: the ring tips about its edge once a bending
    torque exceeds the vacuum's remaining push on the lip times the lever arm ``r``, so
    ``sqrt(2)|tau_x|, sqrt(2)|tau_y| <= eta r f_N`` with ``f_N = f_z + V`` (the judge's peel limit
    ``eta r N``, docs/judge.md; in physical units, not multiplied by ``torque_scaling``). Unlike
    the elastic limit it shrinks as the target's pull grows, so a heavy object is held only
    close to its centre of mass. 0 turns it off (the paper's model), the default: the
    calibration with it in the grid (docs/results/calibration_peel.json, ``suctionkit calibrate
    results/trials90 results/val6-lateral-pc results/val6-cr results/val6-physical --out
    results/calib-peel``) chose 0.5 at the same held-out AP as without it (0.861 against
    0.862), because at the authors' epsilon the peel rows hardly bind."""
    bellow_stop_rad: float = 0.0
    """Beyond the paper's model: the tilt at which the bellow's folds close. A sealed grasp also
    needs the object, hanging from the bellow as a pendulum, to stay short of this tilt: the
    offset's torque ``m g d`` plus twice the torque of the transport's sideways acceleration
    ``m a h`` (an undamped swing overshoots to twice its rest), over the pendulum's stiffness
    ``k + m g h`` (``d`` the horizontal offset and ``h`` the depth of the centre of mass under
    the contact point, along gravity). Checked per perturbed sample in the robust metric. 0
    turns it off (the paper's model), the default. The judge's closed-form peak tilt predicts
    its validation policies' drops with a ROC AUC of 0.989
    (docs/results/validation_drops_by_mass.json), but past its stop the judge's lip still holds
    a light object; the calibration with this check in the grid
    (docs/results/calibration_swing.json, ``suctionkit calibrate results/trials90
    results/val6-lateral-pc results/val6-cr results/val6-physical --out results/calib-swing``)
    chose 30 degrees, the grid's edge, at the same held-out AP as without it (0.861), so it
    stays off."""
    bellow_stiffness_nm_rad: float = 0.1
    """``k``, the bellow's tilt stiffness for :attr:`bellow_stop_rad` (the judge's assumption,
    docs/judge.md)."""
    swing_accel_m_s2: float = 3.0
    """``a``, the sideways acceleration that swings the object for :attr:`bellow_stop_rad` (the
    judge's transport, docs/judge.md)."""

    def __post_init__(self) -> None:
        checks = {
            "radius_m": self.radius_m > 0,
            "height_m": self.height_m > 0,
            "num_vertices": int(self.num_vertices) == self.num_vertices and self.num_vertices >= 4,
            "num_spring_samples": self.num_spring_samples >= 0,
            "max_stretch": 0 < self.max_stretch < 1,
            "vacuum_force_n": self.vacuum_force_n >= 0,
            "kappa": self.kappa >= 0,
            "torque_scaling": self.torque_scaling > 0,
            "wrench_epsilon": self.wrench_epsilon > 0 and np.isfinite(self.wrench_epsilon),
            "peel_factor": self.peel_factor >= 0 and np.isfinite(self.peel_factor),
            "bellow_stop_rad": 0 <= self.bellow_stop_rad < np.pi / 2,
            "bellow_stiffness_nm_rad": self.bellow_stiffness_nm_rad > 0
            and np.isfinite(self.bellow_stiffness_nm_rad),
            "swing_accel_m_s2": self.swing_accel_m_s2 >= 0 and np.isfinite(self.swing_accel_m_s2),
        }
        self.check_ranges(
            checks,
            "radius/height > 0, num_vertices integer >= 4, 0 < max_stretch < 1, forces and "
            "limits >= 0, wrench_epsilon > 0 and finite, peel_factor >= 0 and finite, "
            "0 <= bellow_stop_rad < pi/2, bellow stiffness > 0, swing acceleration >= 0",
        )

    @classmethod
    def paper(cls, **changes) -> SuctionCup:
        """The paper's constants (h = 2r = 15 mm, 10 % stretch, V = 250 N, kappa = 0.005, the
        authors' epsilon 1e-3), for
        comparisons with the paper and for the analytic tests whose numbers are derived from
        them."""
        values = {
            "height_m": 0.015,
            "max_stretch": 0.10,
            "vacuum_force_n": 250.0,
            "kappa": 0.005,
            "wrench_epsilon": 1e-3,
            "peel_factor": 0.0,
            "bellow_stop_rad": 0.0,
        }
        return cls(**{**values, **changes})

    @property
    def diameter_m(self) -> float:
        return 2.0 * self.radius_m

    @property
    def area_m2(self) -> float:
        return float(np.pi * self.radius_m**2)

    @property
    def perimeter_rest_length_m(self) -> float:
        """Rest length of a perimeter spring (chord between adjacent vertices)."""
        return 2.0 * self.radius_m * float(np.sin(np.pi / self.num_vertices))

    @property
    def flexion_rest_length_m(self) -> float:
        """Rest length of a flexion spring (chord from v_i to v_{i+2})."""
        return 2.0 * self.radius_m * float(np.sin(2.0 * np.pi / self.num_vertices))

    @property
    def cone_rest_length_m(self) -> float:
        """Rest length of a cone spring (v_i to the apex)."""
        return float(np.hypot(self.radius_m, self.height_m))
