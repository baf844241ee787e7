"""The suction cup: geometry and material of the compliant spring model (paper Sec. IV)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suctionkit.config import ConfigMixin

CALIBRATION_RUN = (
    "docs/results/calibration_lateral.json: `suctionkit calibrate trials90 --out "
    "calib90-lateral` on 1,345 known-random trials (`suctionkit evaluate --protocol "
    "known-random --objects objects90 --trials 5`) of 90 generated validation objects "
    "(`suctionkit objects generate --seed 2 --count 90`); held-out AP 0.855 (Spearman 0.703) "
    "at J = 40 against the paper constants' 0.618 (0.476) and the previous calibration's "
    "0.846 (0.666, docs/results/calibration.json, before the sideways acceleration existed)"
)
"""The run that chose the calibrated defaults of :class:`SuctionCup` and
:class:`~suctionkit.contact.Perturbations` (docs/calibration.md)."""


@dataclass(frozen=True)
class SuctionCup(ConfigMixin):
    """A circular single-bellow suction cup, modelled as a conical spring system.

    Defaults are the paper's hardware (15 mm diameter cup) and model constants (see
    ``DESIGN.md`` for each source), except the cone height and kappa, which the calibration
    chose (:data:`CALIBRATION_RUN`; the paper's values are :meth:`paper`).

    Examples
    --------
    >>> cup = SuctionCup()
    >>> round(cup.radius_m * 2, 3)
    0.015
    >>> wide = cup.replace(radius_m=0.01)
    """

    radius_m: float = 0.0075
    """Radius r of the contact ring (the paper's cup is 15 mm in diameter)."""
    height_m: float = 0.03
    """Cone height h of the undeformed spring pyramid. h = 4r (calibrated, :data:`CALIBRATION_RUN`:
    the highest AP of the robust metric on the judge's executed validation grasps; the paper's
    h = 2r ranked them worse): the cone springs reach the 10 % limit at about 23 degrees of
    surface tilt, the range of a single bellow fold (roughly 10-20 degrees of angle compensation;
    the judge's bellow stops at 20 degrees and its lip conforms to gentle curvature). h = 2r would
    reject tilts above ~14 degrees, h = r above ~11."""
    num_vertices: int = 8
    """Number n of perimeter vertices (the paper's Fig. 2 uses 8)."""
    num_spring_samples: int = 3
    """Extra points sampled along each perimeter spring between vertices, so that the rim is
    checked to lie on the surface the whole way (catches edges, ridges and holes)."""
    max_stretch: float = 0.10
    """Largest allowed relative change in any spring's length (paper: 10 %, from ref. [26])."""
    vacuum_force_n: float = 250.0
    """Vacuum force V in newtons (paper)."""
    kappa: float = 0.02
    """Material limit kappa bounding the elastic restoring torques: calibrated
    (:data:`CALIBRATION_RUN`), four times the paper's 0.005. Only the product with
    ``torque_scaling`` enters the torque limits (``s pi r kappa / sqrt(2)``)."""
    torque_scaling: float = 1000.0
    """Scale applied to the elastic torque limits (authors' code)."""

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
        }
        self.check_ranges(
            checks,
            "radius/height > 0, num_vertices integer >= 4, 0 < max_stretch < 1, forces and "
            "limits >= 0",
        )

    @classmethod
    def paper(cls, **changes) -> SuctionCup:
        """The paper's constants (h = 2r = 15 mm, kappa = 0.005), for comparisons with the paper
        and for the analytic tests whose numbers are derived from them."""
        return cls(**{"height_m": 0.015, "kappa": 0.005, **changes})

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
