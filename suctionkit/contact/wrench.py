"""Wrench resistance of a sealed suction contact (paper Sec. IV-B and Appendix III).

Suction ring model
------------------
In the contact frame (origin at the contact point, z = v into the object) the cup applies
``alpha = (f_x, f_y, f_z, tau_x, tau_y, tau_z)`` to the object, with ``f_N = f_z + V`` and the
linear constraints of Appendix III-B::

    sqrt(3)|f_x| <= mu f_N          sqrt(3)|f_y| <= mu f_N          sqrt(3)|tau_z| <= s r mu f_N
    sqrt(2)|tau_x| <= s pi r kappa  sqrt(2)|tau_y| <= s pi r kappa  f_z >= -V

where ``s = cup.torque_scaling``. With a peel factor ``eta = cup.peel_factor > 0`` (beyond the
paper; 0 by default) the bending torques are also bounded by the ring's tipping moment::

    sqrt(2)|tau_x| <= eta r f_N      sqrt(2)|tau_y| <= eta r f_N

in physical units (not scaled by ``s``), so the torque a grasp resists shrinks as the target's
pull takes the vacuum's push off the lip. The grasp map ``G`` (6 x 6) is the adjoint taking contact
wrenches to object-frame wrenches about the centre of mass::

    G = [[R, 0], [[d]x R, R]],   d = contact point - centre of mass,   R = contact frame.

The grasp resists ``w`` iff ``min_{alpha in F} ||G alpha + w||^2 <= epsilon``
(``SuctionCup.wrench_epsilon``, the paper's epsilon; the authors' 1e-3 by default).

Torque scaling, as in the authors' code
---------------------------------------
Dex-Net's ``PointGraspMetrics3D.suction_wrench_resistance`` (``dexnet/grasping/quality.py``)
multiplies the three torque limits (torsional friction and both elastic limits) by
``torque_scaling`` (1000 in their configs) and also multiplies the torque part of the target
wrench by it, while the moment arms of the contact forces in its wrench basis stay unscaled.
Its target wrench is gravity at the centre of mass, whose torque about the centre of mass is
zero, so its test is exactly the physical one above with every torque limit multiplied by
``s``: the elastic limit becomes ``s pi r kappa / sqrt(2)`` = 0.083 N m for the default cup (a
1 kg object is held up to 8.5 mm of lever arm), and the torsional limit ``s r mu f_N / sqrt(3)``
is so large that it never binds. We keep target wrenches in physical units (we do not scale
their torque), which only differs from the authors' code for targets with a torque about the
centre of mass.

Fast exact path
---------------
``G`` is square and invertible (``G^{-1} = [[R^T, 0], [-R^T [d]x, R^T]]``), so the unique
``alpha* = -G^{-1} w`` resists ``w`` exactly iff it is feasible. Where it is not, the residual
is ``min ||G (alpha - alpha*)||^2`` over the feasible set: the singular values of ``G`` are
known in closed form (``1 + |d|^2/2 +- |d| sqrt(1 + |d|^2/4)`` and 1), so the problem is very
well conditioned for lever arms of centimetres, and projected gradient with the exact
Euclidean projection onto the constraint set (a one-dimensional piecewise quadratic, solved
exactly) converges to machine precision in tens of iterations. The closed-form projection
also gives a bracket ``sigma_min^2 dist^2 <= residual <= ||G (P alpha* - alpha*)||^2`` that
decides most rows without iterating.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass

import numpy as np

from suctionkit.constants import GRAVITY_M_S2, TARGET_MASS_KG, TOL
from suctionkit.cup import SuctionCup
from suctionkit.errors import ConfigError, GraspError
from suctionkit.geometry import skew

log = logging.getLogger(__name__)

MODELS = ("ring", "soft_finger")
SOLVERS = ("fast", "qp")
PG_MAX_ITERATIONS = 500
"""Cap on projected-gradient iterations of the fast path (typically 10-40 are used)."""
PG_STEP_TOL = 1e-12
"""Stop a row's iterations when its step is below this times (1 + |alpha|)."""
_SUBSETS = np.array(list(itertools.product((0.0, 1.0), repeat=3)))  # (8, 3)


@dataclass(frozen=True, eq=False)
class WrenchResult:
    """Wrench resistance of N grasps.

    Attributes
    ----------
    valid : (N,) bool
        The seal computation found a contact point and frame.
    sealed : (N,) bool
    resisted : (N,) bool
        Sealed and ``residual <= cup.wrench_epsilon``.
    residual : (N,) float64
        ``min_{alpha in F} ||G alpha + w||^2`` (N^2 and (N m)^2 summed); 0 where ``-w`` is
        exactly in the contact wrench set; ``+inf`` where there is no contact point.
    contact_wrench : (N, m) float64
        The minimising ``alpha`` in the contact frame (m = 6 for the ring model, 4 for the soft
        finger model); NaN where there is no contact point.
    """

    valid: np.ndarray
    sealed: np.ndarray
    resisted: np.ndarray
    residual: np.ndarray
    contact_wrench: np.ndarray

    def __len__(self) -> int:
        return len(self.valid)


def compute_gravity_wrench(obj, mass_kg: float = TARGET_MASS_KG, T_world_object=None) -> np.ndarray:
    """The wrench of gravity on a mass at the centre of mass, in the object frame.

    Parameters
    ----------
    obj : ObjectModel
        The object (kept for a uniform signature): gravity acts at its centre of mass, the
        point object wrenches are taken about, so the torque is zero and only the pose
        matters. The mass is ``mass_kg``, not ``obj.mass_kg``.
    mass_kg : float
        The authors' code uses 1.0 kg for every object.
    T_world_object : (4, 4) float, optional
        Pose of the object; gravity is world -z. ``None`` is the identity.

    Returns
    -------
    wrench : (6,) float64
        ``(f, tau)``: ``f = m g R_world_object^T (0, 0, -1)``, ``tau = 0``.
    """
    del obj
    check_mass(mass_kg)
    wrench = np.zeros(6)
    wrench[:3] = mass_kg * GRAVITY_M_S2 * compute_gravity_direction(T_world_object)
    return wrench


def check_mass(mass_kg: float) -> None:
    """Raise :class:`~suctionkit.errors.ConfigError` unless ``mass_kg`` is finite and >= 0."""
    if not (np.isfinite(mass_kg) and mass_kg >= 0):
        raise ConfigError(f"mass_kg={mass_kg!r} must be a finite number >= 0")


def compute_gravity_direction(T_world_object=None) -> np.ndarray:
    """The direction of gravity (world -z) in the object frame.

    Parameters
    ----------
    T_world_object : (4, 4) float, optional
        Pose of the object. ``None`` is the identity.

    Returns
    -------
    direction : (3,) float64
        ``R_world_object^T (0, 0, -1)``.
    """
    R = np.eye(3) if T_world_object is None else np.asarray(T_world_object, float)[:3, :3]
    return R.T @ np.array([0.0, 0.0, -1.0])


def compute_grasp_maps(contact_points, frames, center_of_mass) -> np.ndarray:
    """Adjoints ``G`` (N, 6, 6) from contact-frame wrenches to object wrenches about the COM.

    Parameters
    ----------
    contact_points : (N, 3) float
    frames : (N, 3, 3) float
        Contact frames (columns x, y, z).
    center_of_mass : (3,) or (N, 3) float
    """
    R = np.asarray(frames, dtype=np.float64)
    d = np.asarray(contact_points, dtype=np.float64) - np.asarray(center_of_mass, np.float64)
    G = np.zeros((len(R), 6, 6))
    G[:, :3, :3] = R
    G[:, 3:, 3:] = R
    G[:, 3:, :3] = skew(d) @ R
    return G


@dataclass(frozen=True)
class RingLimits:
    """Per-row parameters of the suction ring constraint set (see the module docstring).

    Attributes
    ----------
    tangential : (N,) float64
        ``mu / sqrt(3)``: bound on ``|f_x|, |f_y|`` per newton of ``f_N``.
    torsional : (N,) float64
        ``s r mu / sqrt(3)``: bound on ``|tau_z|`` per newton of ``f_N``.
    elastic : float
        ``s pi r kappa / sqrt(2)``: bound on ``|tau_x|, |tau_y|`` in N m.
    vacuum : float
        ``V`` in newtons.
    peel : float
        ``eta r / sqrt(2)``: bound on ``|tau_x|, |tau_y|`` per newton of ``f_N``; 0 is no peel
        limit (the paper's model).
    """

    tangential: np.ndarray
    torsional: np.ndarray
    elastic: float
    vacuum: float
    peel: float = 0.0

    def take(self, index) -> RingLimits:
        """The limits of some rows."""
        return RingLimits(
            self.tangential[index], self.torsional[index], self.elastic, self.vacuum, self.peel
        )

    def bending_bound(self, fn: np.ndarray) -> np.ndarray:
        """Bound on ``|tau_x|, |tau_y|`` for normal forces ``fn``: the elastic limit, or the
        smaller of it and the peel limit."""
        if self.peel > 0:
            return np.minimum(self.elastic, self.peel * np.maximum(fn, 0.0))
        return np.full(np.shape(fn), self.elastic)


def compute_ring_limits(cup: SuctionCup, friction) -> RingLimits:
    """Constraint parameters of the ring model for friction coefficients ``(N,)``."""
    mu = np.atleast_1d(np.asarray(friction, dtype=np.float64))
    s = cup.torque_scaling
    return RingLimits(
        tangential=mu / np.sqrt(3.0),
        torsional=s * cup.radius_m * mu / np.sqrt(3.0),
        elastic=s * np.pi * cup.radius_m * cup.kappa / np.sqrt(2.0),
        vacuum=cup.vacuum_force_n,
        peel=cup.peel_factor * cup.radius_m / np.sqrt(2.0),
    )


def project_ring(alpha: np.ndarray, limits: RingLimits) -> np.ndarray:
    """Euclidean projection of contact wrenches ``(N, 6)`` onto the ring constraint set.

    The elastic torques are boxes (clipped). ``(f_x, f_y, tau_z)`` are bounded by ``c_j u``
    with ``u = f_z + V >= 0``; for fixed ``u`` the nearest point clips them, leaving the convex
    piecewise quadratic ``g(u) = (u - u0)^2 + sum_j max(|x_j| - c_j u, 0)^2``. Its minimiser is
    ``(u0 + sum_S c_j |x_j|) / (1 + sum_S c_j^2)`` for the set S of clipped components; all 8
    candidates (and u = 0) are evaluated and the best is kept, which is exact because g is
    convex and its true minimiser is one of them.

    With a peel limit the bending torques are bounded by ``min(e, p u)`` instead: five
    components scale with ``u``, each clipped one either on its cone (``c_j u``) or, for the
    torques, on the elastic box (no dependence on ``u``). ``g`` stays convex (``min`` of linear
    functions is concave), so its minimiser is one of the 32 subset stationary points, ``u = 0``
    or the kink ``u = e / p``.
    """
    if limits.peel > 0:
        return _project_ring_peel(alpha, limits)
    out = np.empty_like(alpha)
    e = limits.elastic
    out[:, 3] = np.clip(alpha[:, 3], -e, e)
    out[:, 4] = np.clip(alpha[:, 4], -e, e)
    x = np.abs(alpha[:, [0, 1, 5]])  # (N, 3)
    c = np.stack([limits.tangential, limits.tangential, limits.torsional], axis=-1)
    u0 = alpha[:, 2] + limits.vacuum
    num = u0[:, None] + (c * x) @ _SUBSETS.T  # (N, 8)
    den = 1.0 + (c * c) @ _SUBSETS.T
    cand = np.concatenate([np.maximum(num / den, 0.0), np.zeros((len(x), 1))], axis=1)
    gap = np.maximum(x[:, None, :] - c[:, None, :] * cand[:, :, None], 0.0)
    cost = (cand - u0[:, None]) ** 2 + np.sum(gap * gap, axis=2)
    u = cand[np.arange(len(x)), np.argmin(cost, axis=1)]
    bound = c * u[:, None]
    y = np.clip(alpha[:, [0, 1, 5]], -bound, bound)
    out[:, 0], out[:, 1], out[:, 5] = y[:, 0], y[:, 1], y[:, 2]
    # Keep f_z bit-exact where it was feasible, so that a feasible alpha projects onto itself.
    out[:, 2] = np.where(u == u0, alpha[:, 2], u - limits.vacuum)
    return out


_SUBSETS5 = np.array(list(itertools.product((0.0, 1.0), repeat=5)))  # (32, 5)


def _project_ring_peel(alpha: np.ndarray, limits: RingLimits) -> np.ndarray:
    """:func:`project_ring` with the peel limit (``limits.peel > 0``)."""
    cols = [0, 1, 5, 3, 4]
    n = len(alpha)
    x = np.abs(alpha[:, cols])  # (N, 5)
    p, e = limits.peel, limits.elastic
    c = np.stack(
        [limits.tangential, limits.tangential, limits.torsional, np.full(n, p), np.full(n, p)],
        axis=-1,
    )
    cap = np.array([np.inf, np.inf, np.inf, e, e])
    u0 = alpha[:, 2] + limits.vacuum
    num = u0[:, None] + (c * x) @ _SUBSETS5.T  # (N, 32)
    den = 1.0 + (c * c) @ _SUBSETS5.T
    cand = np.concatenate(
        [np.maximum(num / den, 0.0), np.zeros((n, 1)), np.full((n, 1), e / p)], axis=1
    )
    bound = np.minimum(c[:, None, :] * cand[:, :, None], cap)  # (N, 34, 5)
    gap = np.maximum(x[:, None, :] - bound, 0.0)
    cost = (cand - u0[:, None]) ** 2 + np.sum(gap * gap, axis=2)
    u = cand[np.arange(n), np.argmin(cost, axis=1)]
    b = np.minimum(c * u[:, None], cap)
    out = np.empty_like(alpha)
    out[:, cols] = np.clip(alpha[:, cols], -b, b)
    out[:, 2] = np.where(u == u0, alpha[:, 2], u - limits.vacuum)
    return out


def _apply_G(R, d, alpha):
    """``G alpha`` for frames R (N,3,3), lever arms d (N,3), contact wrenches (N,6)."""
    f = np.einsum("nij,nj->ni", R, alpha[:, :3])
    tau = np.cross(d, f) + np.einsum("nij,nj->ni", R, alpha[:, 3:])
    return np.concatenate([f, tau], axis=1)


def _apply_Gt(R, d, wrench):
    """``G^T w`` for ``w = (f, tau)``: ``(R^T (f + tau x d), R^T tau)``."""
    f, tau = wrench[:, :3], wrench[:, 3:]
    af = np.einsum("nji,nj->ni", R, f + np.cross(tau, d))
    at = np.einsum("nji,nj->ni", R, tau)
    return np.concatenate([af, at], axis=1)


def solve_ring_fast(
    frames,
    lever_arms,
    wrench,
    limits: RingLimits,
    need_residual: bool = True,
    epsilon: float = TOL.wrench_residual,
) -> tuple[np.ndarray, np.ndarray]:
    """Residuals of the ring-model QP for N grasps, vectorised (the fast exact path).

    Parameters
    ----------
    frames : (N, 3, 3) float64
    lever_arms : (N, 3) float64
        Contact point minus centre of mass.
    wrench : (N, 6) float64
        Wrenches to resist, object frame, about the centre of mass.
    limits : RingLimits
        With ``(N,)`` friction-dependent fields.
    need_residual : bool
        If False, only rows whose resistance the closed-form bracket cannot decide are iterated;
        the others get a bound on the correct side of ``epsilon`` instead of the exact residual.
    epsilon : float
        The resistance threshold those bounds decide against (``SuctionCup.wrench_epsilon``).

    Returns
    -------
    residual : (N,) float64
    alpha : (N, 6) float64
        Minimiser (contact frame).
    """
    R, d, w = frames, lever_arms, wrench
    # alpha* = -G^{-1} w, with G^{-1} = [[R^T, 0], [-R^T [d]x, R^T]].
    f, tau = w[:, :3], w[:, 3:]
    a_star = np.empty_like(w)
    a_star[:, :3] = -np.einsum("nji,nj->ni", R, f)
    a_star[:, 3:] = -np.einsum("nji,nj->ni", R, tau - np.cross(d, f))
    alpha = a_star.copy()
    residual = np.zeros(len(w))
    out = np.flatnonzero(~ring_feasible(a_star, limits))
    if not len(out):
        return residual, alpha
    delta2 = np.sum(d[out] * d[out], axis=1)
    s_max2 = 1.0 + 0.5 * delta2 + np.sqrt(delta2 * (1.0 + 0.25 * delta2))
    s_min2 = 1.0 / s_max2  # G^{-1} has the same form, so sigma_min = 1 / sigma_max
    if not need_residual:
        # Rows farther than one violated half-space allows are decided without projecting.
        far = s_min2 * _halfspace_distance(a_star[out], limits.take(out)) ** 2
        residual[out] = far
        keep = far <= epsilon
        out, s_max2, s_min2 = out[keep], s_max2[keep], s_min2[keep]
        if not len(out):
            return residual, alpha
    # Infeasible alpha*: bracket the residual with the exact projection, iterate if needed.
    R, d, a_out, lim = R[out], d[out], a_star[out], limits.take(out)
    proj = project_ring(a_out, lim)
    diff = proj - a_out
    upper = np.sum(_apply_G(R, d, diff) ** 2, axis=1)
    lower = s_min2 * np.sum(diff * diff, axis=1)
    todo = upper > 0.0
    if not need_residual:
        todo &= (lower <= epsilon) & (upper > epsilon)
    idx = np.flatnonzero(todo)
    if len(idx):
        proj[idx], upper[idx] = _projected_gradient(
            R[idx],
            d[idx],
            a_out[idx],
            proj[idx],
            lim.take(idx),
            s_max2[idx],
            s_min2[idx],
            decide=None if need_residual else epsilon,
        )
    alpha[out], residual[out] = proj, upper
    return residual, alpha


def _halfspace_distance(alpha: np.ndarray, limits: RingLimits) -> np.ndarray:
    """Lower bound on the distance from each ``alpha`` to the ring set: the largest distance
    to one of its 11 half-spaces (e.g. ``(|f_x| - c f_N) / sqrt(1 + c^2)`` for the friction
    rows, ``|tau_x| - tau_max`` for the elastic rows, ``-f_N`` for the suction row)."""
    fn = alpha[:, 2] + limits.vacuum
    a, b = limits.tangential, limits.torsional
    na, nb = np.sqrt(1.0 + a * a), np.sqrt(1.0 + b * b)
    gaps = np.stack(
        [
            (np.abs(alpha[:, 0]) - a * fn) / na,
            (np.abs(alpha[:, 1]) - a * fn) / na,
            (np.abs(alpha[:, 5]) - b * fn) / nb,
            np.abs(alpha[:, 3]) - limits.elastic,
            np.abs(alpha[:, 4]) - limits.elastic,
            -fn,
        ],
        axis=1,
    )
    if limits.peel > 0:  # the peel half-spaces |tau| <= p f_N
        p = limits.peel
        peel = (np.abs(alpha[:, [3, 4]]) - p * fn[:, None]) / np.sqrt(1.0 + p * p)
        gaps = np.concatenate([gaps, peel], axis=1)
    return np.maximum(gaps.max(axis=1), 0.0)


def ring_feasible(alpha: np.ndarray, limits: RingLimits) -> np.ndarray:
    """(N,) bool: contact wrenches ``(N, 6)`` that satisfy every ring constraint exactly."""
    fn = alpha[:, 2] + limits.vacuum
    bending = limits.bending_bound(fn)
    return (
        (fn >= 0.0)
        & (np.abs(alpha[:, 0]) <= limits.tangential * fn)
        & (np.abs(alpha[:, 1]) <= limits.tangential * fn)
        & (np.abs(alpha[:, 5]) <= limits.torsional * fn)
        & (np.abs(alpha[:, 3]) <= bending)
        & (np.abs(alpha[:, 4]) <= bending)
    )


def _projected_gradient(R, d, a_star, alpha, limits, s_max2, s_min2, decide=None):
    """Minimise ``||G (alpha - a*)||^2`` over the ring set by projected gradient.

    With ``g = G^T G (alpha - a*)`` (half the gradient, eigenvalues of ``G^T G`` in
    ``[sigma_min^2, sigma_max^2]``) the step ``2 / (sigma_max^2 + sigma_min^2)`` is the optimal
    fixed step: the gradient map contracts by ``q = (kappa - 1) / (kappa + 1)``,
    ``kappa = sigma_max^2 / sigma_min^2``, and the projection is non-expansive, so the
    iterates converge linearly at that rate (about 0.05 per step for a 5 cm lever arm).

    With ``decide`` (a residual threshold) a row stops as soon as its verdict is certain: its
    residual is at most ``decide``, or the contraction bound
    ``|alpha_k - alpha_opt| <= q / (1 - q) |alpha_k - alpha_{k-1}|`` shows that the optimum's
    residual exceeds it. The returned residual then lies on the correct side of ``decide``.
    """
    step = 2.0 / (s_max2 + s_min2)
    kappa = s_max2 / s_min2
    ratio = (kappa - 1.0) / 2.0  # q / (1 - q) with q = (kappa - 1) / (kappa + 1)
    s_max = np.sqrt(s_max2)
    active = np.arange(len(alpha))
    for _ in range(PG_MAX_ITERATIONS):
        a = alpha[active]
        Ra, da, sa = R[active], d[active], a_star[active]
        g = _apply_Gt(Ra, da, _apply_G(Ra, da, a - sa))
        new = project_ring(a - step[active, None] * g, limits.take(active))
        delta = new - a
        alpha[active] = new
        keep = np.max(np.abs(delta), axis=1) > PG_STEP_TOL * (1.0 + np.max(np.abs(new), axis=1))
        if decide is not None:
            f = np.sum(_apply_G(Ra, da, new - sa) ** 2, axis=1)
            err = ratio[active] * np.linalg.norm(delta, axis=1)
            lower = np.maximum(np.sqrt(f) - s_max[active] * err, 0.0) ** 2
            keep &= (f > decide) & (lower <= decide)
        active = active[keep]
        if not len(active):
            break
    else:
        log.debug("projected gradient hit %d iterations on %d rows", PG_MAX_ITERATIONS, len(active))
    residual = np.sum(_apply_G(R, d, alpha - a_star) ** 2, axis=1)
    return alpha, residual


def _clarabel():
    import clarabel  # a core dependency, imported only where the reference QP runs

    return clarabel


def solve_ring_qp(G, wrench, limits: RingLimits) -> tuple[np.ndarray, np.ndarray]:
    """Reference path: the ring-model QP posed directly for clarabel, one solve per grasp.

    ``min (1/2) alpha^T (2 G^T G) alpha + (2 G^T w)^T alpha`` subject to the 11 linear
    inequalities ``A alpha <= b`` of the ring model (15 with the peel limit; ``s = b - A alpha``
    in the nonnegative cone). Slow; used to test the fast path and for multi-contact
    generalisations.

    Returns
    -------
    residual : (N,) float64
        ``||G alpha + w||^2`` at the solution.
    alpha : (N, 6) float64
    """

    clarabel = _clarabel()
    n = len(G)
    tang, tors = limits.tangential, limits.torsional
    e, V = limits.elastic, limits.vacuum
    settings = _settings(clarabel)
    residual = np.full(n, np.inf)
    alpha = np.full((n, 6), np.nan)
    s3, s2 = np.sqrt(3.0), np.sqrt(2.0)
    for i in range(n):
        mu3, tz = tang[i] * s3, tors[i] * s3  # mu and s r mu
        # Rows: +-sqrt3 f_x - mu f_z <= mu V, same for f_y, +-sqrt3 tau_z - s r mu f_z <= s r mu V,
        # +-sqrt2 tau_x <= s pi r kappa, same for tau_y, -f_z <= V.
        A = np.zeros((11, 6))
        b = np.zeros(11)
        for row, (j, lim) in enumerate(((0, mu3), (1, mu3), (5, tz))):
            for sign_row, sign in ((2 * row, 1.0), (2 * row + 1, -1.0)):
                A[sign_row, j], A[sign_row, 2] = sign * s3, -lim
                b[sign_row] = lim * V
        for row, j in ((6, 3), (8, 4)):
            A[row, j], A[row + 1, j] = s2, -s2
            b[row] = b[row + 1] = s2 * e
        A[10, 2], b[10] = -1.0, V
        if limits.peel > 0:  # +-tau_x - p f_z <= p V, same for tau_y
            P = np.zeros((4, 6))
            P[[0, 1], 3], P[[2, 3], 4] = (1.0, -1.0), (1.0, -1.0)
            P[:, 2] = -limits.peel
            A, b = np.vstack([A, P]), np.concatenate([b, np.full(4, limits.peel * V)])
        x = _solve_shifted(
            clarabel, settings, G[i], wrench[i], A, b, [clarabel.NonnegativeConeT(len(b))], i
        )
        alpha[i] = x
        residual[i] = float(np.sum((G[i] @ x + wrench[i]) ** 2))
    return residual, alpha


def _solve_shifted(clarabel, settings, G, w, A, b, cones, row):
    """Solve ``min ||G x + w||^2 s.t. b - A x in cones`` with clarabel.

    The variable is shifted by the least-squares solution ``x_ls`` of ``G x = -w``, so that
    the objective is ``||G (x - x_ls)||^2`` without the constant ``|w|^2``: the solver's
    relative tolerances then apply to the residual itself rather than to ``|w|^2``.
    """
    import scipy.sparse as sp

    x_ls = np.linalg.lstsq(G, -w, rcond=None)[0]
    P = sp.csc_matrix(np.triu(2.0 * G.T @ G))
    q = np.zeros(G.shape[1])
    sol = clarabel.DefaultSolver(P, q, sp.csc_matrix(A), b - A @ x_ls, cones, settings).solve()
    status = str(sol.status)
    if not status.endswith("Solved"):
        log.warning("clarabel status %s for grasp %d", status, row)
    return np.asarray(sol.x) + x_ls


def solve_soft_finger_qp(G4, wrench, friction, torsion, vacuum) -> tuple[np.ndarray, np.ndarray]:
    """The soft finger suction model (Appendix III-C) with clarabel, one solve per grasp.

    Basis ``(f_x, f_y, f_z, tau_z)`` with ``||(f_x, f_y)|| <= mu f_N`` (a second-order cone),
    ``|tau_z| <= gamma f_N`` and ``f_N = f_z + V >= 0``.

    Parameters
    ----------
    G4 : (N, 6, 4) float64
        The grasp map restricted to the soft finger basis (columns 0, 1, 2, 5 of the ring map).
    wrench : (N, 6) float64
    friction, torsion : (N,) float64
        ``mu`` and ``gamma``.
    vacuum : float
    """

    clarabel = _clarabel()
    n = len(G4)
    mu = np.broadcast_to(np.asarray(friction, float), (n,))
    gamma = np.broadcast_to(np.asarray(torsion, float), (n,))
    settings = _settings(clarabel)
    residual = np.full(n, np.inf)
    alpha = np.full((n, 4), np.nan)
    for i in range(n):
        # SOC rows: (mu (f_z + V), f_x, f_y) in the second-order cone.
        A = np.zeros((6, 4))
        b = np.zeros(6)
        A[0, 2], b[0] = -mu[i], mu[i] * vacuum
        A[1, 0] = A[2, 1] = -1.0
        # Linear rows: +-tau_z - gamma f_z <= gamma V, -f_z <= V.
        A[3, 3], A[3, 2], b[3] = 1.0, -gamma[i], gamma[i] * vacuum
        A[4, 3], A[4, 2], b[4] = -1.0, -gamma[i], gamma[i] * vacuum
        A[5, 2], b[5] = -1.0, vacuum
        cones = [clarabel.SecondOrderConeT(3), clarabel.NonnegativeConeT(3)]
        x = _solve_shifted(clarabel, settings, G4[i], wrench[i], A, b, cones, i)
        alpha[i] = x
        residual[i] = float(np.sum((G4[i] @ x + wrench[i]) ** 2))
    return residual, alpha


def _settings(clarabel):
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = 1e-10
    settings.tol_gap_rel = 1e-10
    settings.tol_feas = 1e-10
    return settings


def compute_wrench_resistance(
    obj,
    grasps,
    cup: SuctionCup | None = None,
    wrench=None,
    friction=0.5,
    seal=None,
    model: str = "ring",
    solver: str = "fast",
    T_world_object=None,
    *,
    center_of_mass=None,
) -> WrenchResult:
    """Whether each sealed grasp resists a wrench (paper Sec. IV-B, Appendix III).

    Parameters
    ----------
    obj : ObjectModel
    grasps : SuctionGrasps
        N grasps in the object frame.
    cup : SuctionCup, optional
        Defaults to ``SuctionCup()``.
    wrench : (6,) or (N, 6) float, optional
        Wrench ``(f, tau)`` on the object in the object frame about the centre of mass, to be
        resisted. ``None``: gravity on 1 kg (the authors' code), direction from
        ``T_world_object``.
    friction : float or (N,) float
        Friction coefficient mu (>= 0).
    seal : SealResult, optional
        A seal already computed for these grasps (its contact points and frames are used);
        ``None`` computes one with roll 0. The elastic torque limits bound ``tau_x`` and
        ``tau_y`` separately (a box in the contact frame, Appendix III-B), so a verdict near
        the limit depends on the cup's roll; pass a seal computed with an ``rng`` to sample it.
    model : {"ring", "soft_finger"}
        The suction ring model, or the soft finger model of Appendix III-C (``gamma = s r mu``,
        always solved by clarabel: its friction cone has no closed-form fast path).
    solver : {"fast", "qp"}
        The vectorised exact path, or the reference QP solved by clarabel per grasp.
    T_world_object : (4, 4) float, optional
        Object pose; only sets the gravity direction when ``wrench`` is None.
    center_of_mass : (3,) or (N, 3) float, optional
        Overrides ``obj.center_of_mass`` (the wrench is about this point).

    Returns
    -------
    WrenchResult

    Examples
    --------
    >>> from suctionkit.mesh import create_box
    >>> from suctionkit.grasp import SuctionGrasps
    >>> box = create_box((0.1, 0.1, 0.05))
    >>> g = SuctionGrasps.from_arrays([[0, 0, 0.025]], [[0, 0, -1]])
    >>> bool(compute_wrench_resistance(box, g).resisted[0])
    True
    """
    from suctionkit.contact.seal import compute_seal

    cup = SuctionCup() if cup is None else cup
    if model not in MODELS:
        raise ConfigError(f"model={model!r} is not one of {MODELS}")
    if solver not in SOLVERS:
        raise ConfigError(f"solver={solver!r} is not one of {SOLVERS}")
    n = len(grasps)
    if seal is None:
        seal = compute_seal(obj, grasps, cup)
    elif len(seal) != n:
        raise GraspError(f"seal has {len(seal)} rows but there are {n} grasps")
    if wrench is None:
        wrench = compute_gravity_wrench(obj, 1.0, T_world_object)
    wrench = np.asarray(wrench, dtype=np.float64)
    if wrench.shape not in ((6,), (n, 6)):
        raise GraspError(f"wrench must have shape (6,) or ({n}, 6), got {wrench.shape}")
    wrench = np.broadcast_to(wrench, (n, 6))
    mu = np.broadcast_to(np.asarray(friction, dtype=np.float64), (n,))
    if not np.all(np.isfinite(mu) & (mu >= 0)):
        raise ConfigError(f"friction must be finite and >= 0, got {np.asarray(friction)!r}")
    com = obj.center_of_mass if center_of_mass is None else np.asarray(center_of_mass, float)
    com = np.broadcast_to(com, (n, 3))

    ok = seal.valid & np.all(np.isfinite(seal.contact_points), axis=1)
    idx = np.flatnonzero(ok)
    m = 6 if model == "ring" else 4
    residual = np.full(n, np.inf)
    alpha = np.full((n, m), np.nan)
    if len(idx):
        R = seal.frames[idx]
        d = seal.contact_points[idx] - com[idx]
        w = np.ascontiguousarray(wrench[idx])
        if model == "ring":
            limits = compute_ring_limits(cup, mu[idx])
            if solver == "fast":
                res, a = solve_ring_fast(R, d, w, limits)
            else:
                res, a = solve_ring_qp(
                    compute_grasp_maps(seal.contact_points[idx], R, com[idx]), w, limits
                )
        else:
            G4 = compute_grasp_maps(seal.contact_points[idx], R, com[idx])[:, :, [0, 1, 2, 5]]
            gamma = cup.torque_scaling * cup.radius_m * mu[idx]
            res, a = solve_soft_finger_qp(G4, w, mu[idx], gamma, cup.vacuum_force_n)
        residual[idx], alpha[idx] = res, a
    resisted = seal.sealed & (residual <= cup.wrench_epsilon)
    return WrenchResult(
        valid=ok,
        sealed=seal.sealed.copy(),
        resisted=resisted,
        residual=residual,
        contact_wrench=alpha,
    )
