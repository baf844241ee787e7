"""The simulated suction tool: a bellow cup on a shaft, its dense seal test and holding limits.

This is the judge's own model of the paper's hardware (a 15 mm single-bellow silicone cup on a
VM5-NC-class vacuum generator, paper Sec. VII-B). It shares no code with the planners' spring
model (``suctionkit.contact``): the seal is decided from a dense rim and interior of ray hits on
the exact mesh, with tolerances of a physical lip and bellow, and the holding limits from the
vacuum pressure, the generator's payload and the lip's friction.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from suctionkit.config import ConfigMixin
from suctionkit.constants import GRAVITY_M_S2


@dataclass(frozen=True)
class SuctionToolConfig(ConfigMixin):
    """Geometry, compliance and holding capacity of the simulated suction tool.

    Defaults model the paper's hardware; ``docs/judge.md`` gives the reasoning for each value.

    Examples
    --------
    >>> tool = SuctionToolConfig()
    >>> round(tool.holding_force_n, 2)  # capped by the 0.9 kg payload
    8.83
    """

    cup_radius_m: float = 0.0075
    """Radius of the lip's sealing circle (15 mm diameter cup, paper Sec. VII-B)."""
    cup_body_radius_m: float = 0.009
    """Outer radius of the cup and bellow body, swept for collisions (lip wall ~1.5 mm)."""
    cup_length_m: float = 0.02
    """Length of cup and bellow from the lip to the fitting on the shaft."""
    shaft_radius_m: float = 0.01
    """Radius of the tool body behind the cup (a 20 mm diameter shaft)."""
    shaft_length_m: float = 0.10
    """Length of the tool body behind the cup that must clear the object and table."""
    bellow_travel_m: float = 0.004
    """Axial stroke of the bellow: the largest spread of the rim's contact depths that the
    bellow can take up once the tilt and offset of the rim's best-fit plane are removed (the
    bellow absorbs those by tilting and compressing as a whole)."""
    max_surface_angle_deg: float = 15.0
    """Largest angle between the cup axis and the normal of the rim's best-fit plane that the
    lip seals on (the bellow's angle compensation)."""
    lip_conform_m: float = 0.0003
    """Largest deviation of the rim from its smooth part (the rim's residual from the best-fit
    plane with its Fourier terms up to ``lip_smooth_order`` removed) that the soft lip can
    follow. A saddle or a cylinder is smooth and passes; a step or a narrow ridge is not."""
    lip_smooth_order: int = 3
    """Highest order of the rim residual's Fourier terms (about the cup axis) that the bellow
    and lip follow by bending as a whole: order 2 is a saddle or cylinder, 3 a twisted one."""
    max_inner_protrusion_m: float = 0.004
    """Surface inside the ring may rise this far above the rim plane into the cup's interior."""
    max_inner_gap_m: float = 0.005
    """Surface inside the ring lying farther than this behind the rim plane counts as a hole
    (an opening the vacuum leaks through)."""
    num_rim_points: int = 72
    """Rays on the sealing circle (every 5 degrees: an arc of 0.65 mm between rays)."""
    inner_ring_fractions: tuple[float, ...] = (0.25, 0.5, 0.75)
    """Radii of the inner rings of rays, as fractions of the cup radius (plus one centre ray)."""
    vacuum_pressure_pa: float = 70_000.0
    """Pressure difference the generator holds under the cup (VM5-NC class: 0.6-0.8 bar).
    Times the cup area it is the vacuum's force on the lip, ``suction_force_n``."""
    payload_kg: float = 0.9
    """Rated payload of the vacuum system (paper Sec. VII-B: about 0.9 kg); the pull-off limit
    ``holding_force_n`` is the suction force capped at ``payload_kg * g``."""
    friction_coefficient: float = 0.5
    """Coulomb friction between the silicone lip and the object (the paper's mean mu)."""
    peel_factor: float = 1.0
    """Peel capacity ``eta`` as a fraction of the tipping moment of the ring about its edge,
    ``r * (p A - pull)``."""
    bellow_tilt_stiffness_nm_rad: float = 0.1
    """Restoring torque per radian of the bellow's tilt (bending) from its axis."""
    bellow_twist_stiffness_nm_rad: float = 0.3
    """Restoring torque per radian of twist about the cup axis (a bellow is stiff in torsion)."""
    bellow_damping_nms_rad: float = 0.01
    """Viscous damping of the bellow's tilt and twist (silicone is lossy)."""
    bellow_max_tilt_deg: float = 20.0
    """The bellow's largest tilt: its folds close there and it stops as a hard stop."""
    bellow_stop_stiffness_nm_rad: float = 5.0
    """Stiffness of the hard stop beyond ``bellow_max_tilt_deg`` (closed folds are far
    stiffer than the open bellow)."""
    bellow_stop_damping_nms_rad: float = 0.02
    """Damping of the hard stop (no bounce off the closed folds)."""

    def __post_init__(self) -> None:
        fractions = tuple(self.inner_ring_fractions)
        object.__setattr__(self, "inner_ring_fractions", fractions)
        checks = {
            "cup_radius_m": self.cup_radius_m > 0,
            "cup_body_radius_m": self.cup_body_radius_m >= self.cup_radius_m,
            "cup_length_m": self.cup_length_m > 0,
            "shaft_radius_m": self.shaft_radius_m > 0,
            "shaft_length_m": self.shaft_length_m >= 0,
            "bellow_travel_m": self.bellow_travel_m >= 0,
            "max_surface_angle_deg": 0 <= self.max_surface_angle_deg < 90,
            "lip_conform_m": self.lip_conform_m >= 0,
            "lip_smooth_order": int(self.lip_smooth_order) == self.lip_smooth_order
            and 0 <= self.lip_smooth_order <= 8,
            "max_inner_protrusion_m": self.max_inner_protrusion_m >= 0,
            "max_inner_gap_m": self.max_inner_gap_m >= 0,
            "num_rim_points": int(self.num_rim_points) == self.num_rim_points
            and self.num_rim_points >= 8,
            "inner_ring_fractions": all(0 < f < 1 for f in fractions),
            "vacuum_pressure_pa": 0 < self.vacuum_pressure_pa <= 101_325,
            "payload_kg": self.payload_kg > 0,
            "friction_coefficient": self.friction_coefficient >= 0,
            "peel_factor": self.peel_factor > 0,
            "bellow_tilt_stiffness_nm_rad": self.bellow_tilt_stiffness_nm_rad >= 0,
            "bellow_twist_stiffness_nm_rad": self.bellow_twist_stiffness_nm_rad >= 0,
            "bellow_damping_nms_rad": self.bellow_damping_nms_rad >= 0,
            "bellow_max_tilt_deg": 0 < self.bellow_max_tilt_deg < 90,
            "bellow_stop_stiffness_nm_rad": self.bellow_stop_stiffness_nm_rad > 0,
            "bellow_stop_damping_nms_rad": self.bellow_stop_damping_nms_rad >= 0,
        }
        self.check_ranges(
            checks,
            "lengths > 0, cup_body_radius_m >= cup_radius_m, angle in [0, 90), "
            "num_rim_points integer >= 8, lip_smooth_order integer in [0, 8], ring "
            "fractions in (0, 1), pressure in (0, 101325] Pa, stiffnesses and damping >= 0, "
            "bellow_max_tilt_deg in (0, 90)",
        )

    @property
    def cup_area_m2(self) -> float:
        return float(np.pi * self.cup_radius_m**2)

    @property
    def suction_force_n(self) -> float:
        """Pressure times cup area (about 12 N at 0.7 bar for a 15 mm cup)."""
        return self.vacuum_pressure_pa * self.cup_area_m2

    @property
    def holding_force_n(self) -> float:
        """Largest pull-off force the cup resists: suction force capped by the payload."""
        return float(min(self.suction_force_n, self.payload_kg * GRAVITY_M_S2))


def create_cup_pattern(tool: SuctionToolConfig) -> tuple[np.ndarray, np.ndarray]:
    """Ray footprints of the rim and the ring's interior in the cup frame's xy plane.

    Returns
    -------
    rim_xy : (R, 2) float64
        ``num_rim_points`` points on the sealing circle.
    inner_xy : (I, 2) float64
        The centre and rings at ``inner_ring_fractions`` of the radius, with points spaced
        like the rim's (at least 6 per ring).
    """
    r = tool.cup_radius_m
    theta = np.linspace(0.0, 2.0 * np.pi, tool.num_rim_points, endpoint=False)
    rim_xy = r * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    rings = [np.zeros((1, 2))]
    for k, f in enumerate(tool.inner_ring_fractions):
        n = max(6, int(round(tool.num_rim_points * f)))
        # Stagger successive rings so that rays do not line up radially.
        t = (np.arange(n) + 0.5 * (k % 2)) * (2.0 * np.pi / n)
        rings.append(f * r * np.stack([np.cos(t), np.sin(t)], axis=1))
    return rim_xy, np.concatenate(rings)


SEAL_REASONS = (
    "sealed",
    "missed_object",
    "rim_miss",
    "hole",
    "tilt",
    "bellow_travel",
    "lip_shape",
    "protrusion",
)
"""Seal verdicts, in the order they are tested (the first failing one is reported)."""


@dataclass(frozen=True, eq=False)
class SealCheck:
    """The dense seal test for a batch of N cup placements.

    Attributes
    ----------
    sealed : (N,) bool
    reason : (N,) str
        One of :data:`SEAL_REASONS`.
    contact_points : (N, 3) float64
        Where the approach line meets the rim's best-fit plane (NaN without one).
    plane_normals : (N, 3) float64
        Unit normal of the rim plane, pointing back toward the tool (NaN without one).
    rim_hit_fraction, inner_hit_fraction : (N,) float64
    tilt_deg : (N,) float64
        Angle between the cup axis and the rim plane's normal.
    depth_range_m : (N,) float64
        Spread of rim contact depths along the approach (tilt included).
    plane_deviation_m : (N,) float64
        Largest distance of a rim point from the best-fit plane.
    residual_range_m : (N,) float64
        Spread of the rim's distances from the best-fit plane: what the bellow's stroke must
        take up once it has tilted and moved onto the plane.
    lip_residual_m : (N,) float64
        Largest distance of a rim point from the rim's smooth shape (the plane residual less
        its Fourier terms up to ``lip_smooth_order``): what the lip itself must follow.
    inner_protrusion_m, inner_gap_m : (N,) float64
        Largest rise of the interior above, and drop below, the rim plane (missed interior
        rays count as an infinite gap).
    first_contact_depth_m, last_contact_depth_m : (N,) float64
        Depth along the approach (from the ray origins) of the first and the last rim point
        to touch; NaN where no rim ray hit.
    """

    sealed: np.ndarray
    reason: np.ndarray
    contact_points: np.ndarray
    plane_normals: np.ndarray
    rim_hit_fraction: np.ndarray
    inner_hit_fraction: np.ndarray
    tilt_deg: np.ndarray
    depth_range_m: np.ndarray
    plane_deviation_m: np.ndarray
    residual_range_m: np.ndarray
    lip_residual_m: np.ndarray
    inner_protrusion_m: np.ndarray
    inner_gap_m: np.ndarray
    first_contact_depth_m: np.ndarray
    last_contact_depth_m: np.ndarray

    def details(self, i: int = 0) -> dict:
        """Row ``i`` as a JSON-ready dict (NaN and inf become None)."""

        def clean(x):
            x = float(x)
            return x if np.isfinite(x) else None

        out = {"sealed": bool(self.sealed[i]), "reason": str(self.reason[i])}
        for name in (
            "rim_hit_fraction",
            "inner_hit_fraction",
            "tilt_deg",
            "depth_range_m",
            "plane_deviation_m",
            "residual_range_m",
            "lip_residual_m",
            "inner_protrusion_m",
            "inner_gap_m",
            "first_contact_depth_m",
            "last_contact_depth_m",
        ):
            out[name] = clean(getattr(self, name)[i])
        out["contact_point"] = [clean(x) for x in self.contact_points[i]]
        out["plane_normal"] = [clean(x) for x in self.plane_normals[i]]
        return out


def compute_rim_roughness(residual: np.ndarray, rim_xy: np.ndarray, order: int) -> np.ndarray:
    """The part of a rim residual that is not a smooth bend of the lip.

    Parameters
    ----------
    residual : (N, R) float64
        Signed distances of the R rim points from a reference plane.
    rim_xy : (R, 2) float64
        Where the rim points sit in the cup's plane (their angle about the cup axis is used).
    order : int
        Fourier terms ``cos(k theta)``, ``sin(k theta)`` for ``k <= order`` are the smooth
        part, fitted by least squares and removed.

    Returns
    -------
    roughness : (N, R) float64
        The residual less its smooth part. A saddle ``a cos(2 theta)`` leaves nothing at
        ``order >= 2``; a 1 mm step across the cup leaves about 0.45 mm at ``order = 3``.
    """
    basis, pseudo_inverse = _fourier_basis(rim_xy.tobytes(), len(rim_xy), int(order))
    return residual - (residual @ pseudo_inverse.T) @ basis.T


@functools.lru_cache(maxsize=16)
def _fourier_basis(rim_bytes: bytes, num_points: int, order: int):
    """The rim's Fourier basis up to ``order`` and its pseudo-inverse (cached per pattern)."""
    rim_xy = np.frombuffer(rim_bytes, dtype=np.float64).reshape(num_points, 2)
    theta = np.arctan2(rim_xy[:, 1], rim_xy[:, 0])
    k = np.arange(1, order + 1)
    basis = np.concatenate(
        [np.ones((len(theta), 1)), np.cos(np.outer(theta, k)), np.sin(np.outer(theta, k))],
        axis=1,
    )
    return basis, np.linalg.pinv(basis)


def compute_lip_seal(
    origins: np.ndarray,
    approaches: np.ndarray,
    rim_depths: np.ndarray,
    inner_depths: np.ndarray,
    rim_xy: np.ndarray,
    inner_xy: np.ndarray,
    frames: np.ndarray,
    tool: SuctionToolConfig,
) -> SealCheck:
    """Decide whether the lip seals, from the depths at which the rays hit the surface.

    Every ray ``k`` of placement ``n`` starts at ``origins[n] + frames[n] @ (xy_k, 0)`` and runs
    along ``approaches[n]``; its depth is the distance travelled to the first hit (``inf`` for a
    miss). The cup seals iff every rim ray hits; every interior ray hits; the rim's best-fit
    plane is within ``max_surface_angle_deg`` of facing the cup (the bellow tilts onto it and
    compresses to it, which takes up the plane's tilt and offset); the rim's distances from that
    plane spread by at most ``bellow_travel_m`` (the stroke that is left to the bellow); the
    residual is smooth: no rim point is more than ``lip_conform_m`` from its Fourier terms up to
    ``lip_smooth_order`` (a saddle or cylinder bends the lip as a whole, a step or narrow ridge
    must be followed by the lip alone); and the interior neither rises more than
    ``max_inner_protrusion_m`` into the cup nor drops more than ``max_inner_gap_m`` behind the
    plane.

    Parameters
    ----------
    origins : (N, 3) float64
        Ray origin of the cup centre, on the approach line.
    approaches : (N, 3) float64
        Unit approach directions.
    rim_depths : (N, R) float64
    inner_depths : (N, I) float64
    rim_xy : (R, 2) float64
    inner_xy : (I, 2) float64
    frames : (N, 3, 3) float64
        Cup frames (columns x, y, z = approach).
    tool : SuctionToolConfig

    Returns
    -------
    SealCheck
    """
    n = len(origins)
    v = approaches[:, None, :]

    def to_points(xy, depths):
        lateral = np.einsum("nij,kj->nki", frames[:, :, :2], xy)
        return (
            origins[:, None, :]
            + lateral
            + np.where(np.isfinite(depths), depths, 0.0)[..., None] * v
        )

    rim_hit = np.isfinite(rim_depths)
    inner_hit = np.isfinite(inner_depths)
    rim_pts = to_points(rim_xy, rim_depths)
    inner_pts = to_points(inner_xy, inner_depths)
    all_rim = rim_hit.all(axis=1)

    with np.errstate(invalid="ignore"):
        any_rim = rim_hit.any(axis=1)
        first = np.where(any_rim, np.min(np.where(rim_hit, rim_depths, np.inf), axis=1), np.nan)
        last = np.where(any_rim, np.max(np.where(rim_hit, rim_depths, -np.inf), axis=1), np.nan)
    depth_range = last - first

    # Best-fit plane of the rim (only meaningful where every rim ray hit).
    centroid = rim_pts.mean(axis=1)
    _, _, vt = np.linalg.svd(rim_pts - centroid[:, None, :])
    normal = vt[:, 2, :]
    normal = np.where(np.sum(normal * approaches, axis=1, keepdims=True) > 0, -normal, normal)
    cos_tilt = np.clip(-np.sum(normal * approaches, axis=1), -1.0, 1.0)
    tilt_deg = np.degrees(np.arccos(cos_tilt))
    residual = np.einsum("nkj,nj->nk", rim_pts - centroid[:, None, :], normal)
    deviation = np.abs(residual).max(axis=1)
    residual_range = residual.max(axis=1) - residual.min(axis=1)
    lip_residual = np.abs(compute_rim_roughness(residual, rim_xy, tool.lip_smooth_order)).max(
        axis=1
    )
    height = np.einsum("nkj,nj->nk", inner_pts - centroid[:, None, :], normal)
    protrusion = np.where(inner_hit, height, -np.inf).max(axis=1)
    gap = np.where(inner_hit, -height, np.inf).max(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.sum((centroid - origins) * normal, axis=1) / np.sum(approaches * normal, axis=1)
    contact = origins + t[:, None] * approaches

    failures = np.stack(
        [
            ~(any_rim | inner_hit.any(axis=1)),
            ~all_rim,
            ~inner_hit.all(axis=1),
            tilt_deg > tool.max_surface_angle_deg,
            residual_range > tool.bellow_travel_m,
            lip_residual > tool.lip_conform_m,
            protrusion > tool.max_inner_protrusion_m,
        ],
        axis=1,
    )
    # A finite gap that is too deep is a hole as well (reported with the missed rays).
    failures[:, 2] |= gap > tool.max_inner_gap_m
    sealed = ~failures.any(axis=1)
    first_fail = np.argmax(failures, axis=1)
    reason = np.where(sealed, SEAL_REASONS[0], np.asarray(SEAL_REASONS[1:])[first_fail])

    invalid_plane = ~all_rim
    nan3 = np.full((n, 3), np.nan)
    return SealCheck(
        sealed=sealed,
        reason=reason,
        contact_points=np.where(invalid_plane[:, None], nan3, contact),
        plane_normals=np.where(invalid_plane[:, None], nan3, normal),
        rim_hit_fraction=rim_hit.mean(axis=1),
        inner_hit_fraction=inner_hit.mean(axis=1),
        tilt_deg=np.where(invalid_plane, np.nan, tilt_deg),
        depth_range_m=depth_range,
        plane_deviation_m=np.where(invalid_plane, np.nan, deviation),
        residual_range_m=np.where(invalid_plane, np.nan, residual_range),
        lip_residual_m=np.where(invalid_plane, np.nan, lip_residual),
        inner_protrusion_m=np.where(invalid_plane, np.nan, protrusion),
        inner_gap_m=np.where(invalid_plane, np.nan, gap),
        first_contact_depth_m=first,
        last_contact_depth_m=last,
    )


_EYE3 = np.eye(3)


def compute_bellow_torque(
    rotation_vector: np.ndarray,
    angular_velocity: np.ndarray,
    axis: np.ndarray,
    inertia_inverse: np.ndarray,
    dt_s: float,
    tool: SuctionToolConfig,
    external_torque: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """The bellow's restoring torque on a held object for one time step.

    The bellow is a rotational spring and damper about the lip centre: stiffness
    ``bellow_tilt_stiffness_nm_rad`` across the cup axis and ``bellow_twist_stiffness_nm_rad``
    about it, damping ``bellow_damping_nms_rad``, and past ``bellow_max_tilt_deg`` a hard stop
    (``bellow_stop_stiffness_nm_rad``, ``bellow_stop_damping_nms_rad``) on the tilt. The
    torque is integrated implicitly (backward Euler on the object's inertia M about the lip),
    so the stiff stop stays stable for light objects with a small inertia at any time step:

    ``tau = -(I + dt R M^-1)^-1 (K phi + stop + R (omega + dt M^-1 tau_ext))``, ``R = dt K + C``,

    where ``tau_ext`` is the rest of the torque about the lip expected during the step
    (gravity and the tool's acceleration); with it, a held object at rest feels exactly
    ``-K phi``.

    Parameters
    ----------
    rotation_vector : (3,) float64
        Rotation from the tool's frame to the lip's, as a rotation vector in world axes.
    angular_velocity : (3,) float64
        The object's angular velocity relative to the tool, world axes (rad/s).
    axis : (3,) float64
        Unit cup axis of the tool (world).
    inertia_inverse : (3, 3) float64
        Inverse of the object's inertia tensor about the lip centre, world axes (1/(kg m^2)).
    dt_s : float
    tool : SuctionToolConfig
    external_torque : (3,) float64, optional
        ``tau_ext`` above, world axes (N m); zero if not given.

    Returns
    -------
    torque : (3,) float64
        Torque the bellow applies to the object, world axes (N m).
    tilt_rad : float
        The bellow's tilt: the rotation vector's part across the cup axis.

    Examples
    --------
    >>> tool = SuctionToolConfig()
    >>> tau, tilt = compute_bellow_torque(
    ...     np.array([0.1, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, -1.0]),
    ...     np.eye(3), 1e-9, tool)
    >>> round(float(tau[0]), 4), round(tilt, 3)  # a static spring: -k theta
    (-0.01, 0.1)
    """
    k_tilt, k_twist = tool.bellow_tilt_stiffness_nm_rad, tool.bellow_twist_stiffness_nm_rad
    twist = float(axis @ rotation_vector)
    tilt_vec = rotation_vector - twist * axis
    tilt = float(np.sqrt(tilt_vec @ tilt_vec))
    spring = k_tilt * tilt_vec + (k_twist * twist) * axis
    rate = (dt_s * k_tilt + tool.bellow_damping_nms_rad) * _EYE3 + (
        dt_s * (k_twist - k_tilt)
    ) * np.outer(axis, axis)
    limit = np.radians(tool.bellow_max_tilt_deg)
    if tilt > limit:
        u = tilt_vec / tilt
        k_stop = tool.bellow_stop_stiffness_nm_rad
        spring = spring + (k_stop * (tilt - limit)) * u
        rate = rate + (dt_s * k_stop + tool.bellow_stop_damping_nms_rad) * np.outer(u, u)
    predicted = angular_velocity
    if external_torque is not None:
        predicted = predicted + dt_s * (inertia_inverse @ external_torque)
    system = _EYE3 + dt_s * (rate @ inertia_inverse)
    torque = -np.linalg.solve(system, spring + rate @ predicted)
    return torque, tilt


def compute_rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """The rotation vector (axis times angle) of a (3, 3) rotation by less than pi."""
    cos = min(1.0, max(-1.0, 0.5 * (rotation[0, 0] + rotation[1, 1] + rotation[2, 2] - 1.0)))
    angle = float(np.arccos(cos))
    skew = np.array(
        [
            rotation[2, 1] - rotation[1, 2],
            rotation[0, 2] - rotation[2, 0],
            rotation[1, 0] - rotation[0, 1],
        ]
    )
    if angle < 1e-7:
        return 0.5 * skew
    return skew * (angle / (2.0 * np.sin(angle)))


def compute_alignment(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector ``a`` onto unit vector ``b``, (3, 3)."""
    from scipy.spatial.transform import Rotation

    cross = np.cross(a, b)
    s, c = np.linalg.norm(cross), float(np.dot(a, b))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        ortho = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return Rotation.from_rotvec(np.pi * ortho / np.linalg.norm(ortho)).as_matrix()
    return Rotation.from_rotvec(cross / s * np.arctan2(s, c)).as_matrix()
