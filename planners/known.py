"""The paper's known-model metrics as planners (Sec. VII-C): PC3D, SS, WR and RWR.

These planners know the object's mesh (``Observation.object_model``) and pose
(``Observation.T_world_object``). Each plan

1. samples ``num_candidates`` grasps uniformly on the mesh surface, approach = inward normal
   (:func:`suctionkit.contact.sample_surface_grasps`), and moves them into the world frame;
2. keeps the *reachable and visible* ones: approach within ``max_approach_angle_deg`` of
   straight down (world -z; ``approach_reference="camera"`` measures from the optical axis
   instead), grasp point at least ``min_height_m`` above the table, and (``check_visibility``)
   the point seen by the camera: it projects into the image and the line of sight from the
   camera hits the known mesh no more than ``visibility_tolerance_m`` before the point. This is
   decided on the mesh rather than on the depth image, whose noise (the paper's Gamma
   multiplier alone moves depths by ~2 cm at 0.6 m) would make a depth comparison unreliable;
3. scores them with the metric and returns world-frame grasps (with their pixels).

Metrics (all grasps are converted to the object frame; gravity comes from ``T_world_object``):

``pc3d``
    Planarity-centroid on the mesh: rays cast along the approach onto the mesh at the centre and
    ``num_rings`` x ``num_sectors`` points of the cup's disc give the footprint; its RMS error
    from the approach plane (through the hits' mean) must be at most ``planarity_threshold_m``
    with every ray landing within ``window_m`` of the grasp point along the approach (otherwise
    the patch is non-planar). Quality as for the point-cloud ``planarity_centroid``, with the
    distance to the object's centre of mass.
``spring_stretch``
    ``1 - max_stretch / cup.max_stretch`` of the seal (clipped to [0, 1]), 0 without a seal.
``wrench_resistance``
    1 if a seal forms and resists the target wrench (gravity on ``mass_kg``; None = the contact
    model's default of 1 kg, the authors' code), else 0. Ties among equal qualities are broken
    by the smaller spring stretch (the seal that deforms the cup least), then by candidate order.
``robust_wrench_resistance``
    The RWR metric: the fraction of ``num_samples`` perturbed samples (grasp pose, object pose,
    centre of mass, friction, wrench) that seal and resist. Ties are broken by the nominal
    seal's spring stretch. The perturbations are drawn from ``numpy.random.default_rng(seed)``
    on every ``score``/``plan`` call, so qualities are a deterministic function of the batch
    (``score`` on the plan's candidates reproduces the plan's qualities), but the same grasp in a
    different batch sees different samples.
"""

from __future__ import annotations

import inspect
import logging

import numpy as np

from planners.base import (
    Constraint,
    Observation,
    Planner,
    default_cup,
    instance_of,
    non_negative_int,
    one_of,
    optional,
    positive_int,
    positive_real,
    real_in,
)
from planners.pointcloud import compute_footprint_rms, compute_planarity_centroid_quality
from suctionkit.errors import ConfigError, PlannerInputError
from suctionkit.geometry import compute_frames, invert_transform, transform_points
from suctionkit.grasp import SuctionGrasps

log = logging.getLogger(__name__)

DOWN = np.array([0.0, 0.0, -1.0])
"""Straight down in the world frame (z up)."""


def _is_contact_model(value) -> bool:
    """Whether ``value`` can be read as a contact model (see ``contact_model``); a file or dict
    with an unknown key or a bad value raises its own ConfigError, which names it."""
    from pathlib import Path

    from suctionkit.contact.model import ContactModel, as_contact_model

    if value is None or isinstance(value, ContactModel):
        return True
    if isinstance(value, (str, Path, dict)):
        as_contact_model(value)
        return True
    return False


def compute_reachable(
    obs: Observation,
    grasps_world: SuctionGrasps,
    max_approach_angle_deg: float,
    approach_reference: str = "down",
    min_height_m: float = 0.002,
    check_visibility: bool = True,
    visibility_tolerance_m: float = 1e-3,
) -> tuple[np.ndarray, np.ndarray]:
    """Which world-frame grasps a top-down gripper can reach and the camera can see.

    Visibility is decided on the known mesh, not on the (possibly noisy) depth image: the point
    must project into the image and the ray from the camera centre towards it must not hit the
    object more than ``visibility_tolerance_m`` before reaching it.

    Parameters
    ----------
    obs : Observation
        Needs the camera pose ``depth.T_world_camera``, and for ``check_visibility`` the object
        model and pose.
    grasps_world : SuctionGrasps
        In the world frame.
    max_approach_angle_deg : float
        Largest angle between the approach and the reference direction.
    approach_reference : {"down", "camera"}
        World -z, or the camera's optical axis.
    min_height_m : float
        Grasp points lower than this above the table (z = 0) are unreachable.
    check_visibility : bool
        Require the point in the image and not occluded by the object.
    visibility_tolerance_m : float

    Returns
    -------
    keep : (N,) bool
    pixels : (N, 2) float64
        ``(u, v)`` image coordinates of each point (NaN behind the camera).
    """
    T_world_camera = obs.T_world_camera
    ref = DOWN if approach_reference == "down" else T_world_camera[:3, 2]
    cos_angle = grasps_world.approaches @ ref
    keep = cos_angle >= np.cos(np.deg2rad(max_approach_angle_deg)) - 1e-12
    keep &= grasps_world.points[:, 2] >= min_height_m
    points_camera = transform_points(invert_transform(T_world_camera), grasps_world.points)
    pixels = obs.intrinsics.project(points_camera)
    if check_visibility and len(grasps_world) > 0:
        import open3d as o3d

        keep &= obs.intrinsics.contains(pixels)
        T_object_world = invert_transform(obs.T_world_object)
        eye = transform_points(T_object_world, T_world_camera[None, :3, 3])[0]
        target = transform_points(T_object_world, grasps_world.points)
        ray = target - eye
        dist = np.linalg.norm(ray, axis=1)
        rays = np.concatenate(
            [np.broadcast_to(eye, ray.shape), ray / np.maximum(dist, 1e-12)[:, None]], axis=1
        ).astype(np.float32)
        scene = obs.object_model.raycasting_scene
        t_hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)
        keep &= t_hit >= dist - visibility_tolerance_m
    return keep, pixels


def _object_observation(obs: Observation, k: int) -> Observation:
    """The observation of a heap's object ``k`` alone (its model and pose)."""
    return Observation(obs.depth, object_model=obs.object_models[k],
                       T_world_object=obs.T_world_objects[k])  # fmt: skip


def _nearest_object(scene, points_world: np.ndarray) -> np.ndarray:
    """(N,) int64: the heap object whose surface is nearest to each world point."""
    import open3d as o3d

    query = o3d.core.Tensor(np.asarray(points_world, dtype=np.float32).reshape(-1, 3))
    return (
        scene.raycasting_scene.compute_closest_points(query)["geometry_ids"]
        .numpy()
        .astype(np.int64)
    )


def _visible_on(scene, T_world_camera, points_world, tolerance_m: float) -> np.ndarray:
    """(N,) bool: the camera's ray towards each point hits no mesh of the heap (a neighbour, or
    the point's own object) more than ``tolerance_m`` before it."""
    import open3d as o3d

    eye = np.asarray(T_world_camera, dtype=np.float64)[:3, 3]
    ray = np.asarray(points_world, dtype=np.float64) - eye
    dist = np.linalg.norm(ray, axis=1)
    rays = np.concatenate(
        [np.broadcast_to(eye, ray.shape), ray / np.maximum(dist, 1e-12)[:, None]], axis=1
    ).astype(np.float32)
    hits = scene.raycasting_scene.cast_rays(o3d.core.Tensor(rays))
    t_hit = hits["t_hit"].numpy().astype(np.float64)
    return t_hit >= dist - tolerance_m


class KnownModelPlanner(Planner):
    """Shared machinery of the known-model planners (not registered itself).

    On a heap (``Observation.object_models`` and ``T_world_objects``) they sample
    ``num_candidates`` surface grasps on every object, keep those reachable and visible on the
    heap's meshes (a neighbour in front hides a point), and score each grasp on the object whose
    surface is nearest to it, as if it were alone: the contact models see one object, so a
    neighbour in the cup's or the shaft's way is not theirs to notice."""

    requires_model = True
    _parameter_constraints = {
        "num_candidates": positive_int(),
        "max_approach_angle_deg": real_in(0.0, 90.0),
        "approach_reference": one_of("down", "camera"),
        "min_height_m": Constraint(
            lambda v: isinstance(v, (int, float)) and np.isfinite(v), "a finite number"
        ),
        "check_visibility": one_of(True, False),
        "visibility_tolerance_m": positive_real(),
        "cup": instance_of("suctionkit.cup:SuctionCup"),
        "num_rings": positive_int(),
        "num_sectors": positive_int(),
        "window_m": optional(positive_real()),
        "planarity_threshold_m": positive_real(),
        "centroid_scale_m": positive_real(),
        "nonplanar_factor": real_in(0.0, 1.0),
        "friction": real_in(0.0, 10.0),
        "mass_kg": Constraint(
            lambda v: v is None or v == "object" or positive_real().check(v),
            "None (1 kg, the authors' target), 'object' (the known object's mass) or a "
            "positive finite number of kilograms",
        ),
        "num_samples": positive_int(),
        "seed": non_negative_int(),
        "perturbations": instance_of("suctionkit.contact:Perturbations"),
        "contact_model": Constraint(
            _is_contact_model,
            "None, a suctionkit.contact.model.ContactModel, its dict, or the path of a "
            "contact-model JSON file (calibration.json or a plain one, docs/calibration.md)",
        ),
    }

    def _contact_model(self):
        """The planner's ``contact_model`` as a ContactModel (None when not given), refusing
        it together with an explicit ``cup``, ``perturbations``, ``mass_kg``, ``num_samples``
        or ``friction`` (which would silently disagree with it)."""
        from suctionkit.contact.model import as_contact_model

        model = as_contact_model(getattr(self, "contact_model", None))
        if model is None:
            return None
        defaults = {
            p.name: p.default for p in inspect.signature(type(self).__init__).parameters.values()
        }
        clash = [
            name
            for name in ("cup", "perturbations", "mass_kg", "num_samples", "friction")
            if name in defaults and getattr(self, name) != defaults[name]
        ]
        if clash:
            raise ConfigError(
                f"{self._label()}: contact_model sets {clash} already; give either the contact "
                "model or these parameters, not both"
            )
        return model

    def _cup(self):
        model = self._contact_model()
        return model.cup if model is not None else default_cup(self.cup)

    def _check_observation(self, obs: Observation) -> Observation:
        if isinstance(obs, Observation) and obs.object_models is not None:
            if obs.T_world_camera is None:
                raise PlannerInputError(
                    f"planner {self._label()!r} needs the heap's camera pose (depth.T_world_camera)"
                )
            return obs
        return super()._check_observation(obs)

    def _prepare(self, obs: Observation):
        """A heap's scene of every known model (for visibility and for telling which object a
        grasp lies on); None for one object."""
        if obs.object_models is None:
            return None
        from suctionkit.scene import create_scene

        return create_scene(obs.object_models, obs.T_world_objects)

    def _sample_candidates(self, obs, context, rng) -> SuctionGrasps:
        if obs.object_models is not None:
            return self._sample_heap_candidates(obs, context, rng)
        from suctionkit.contact import sample_surface_grasps

        grasps = sample_surface_grasps(obs.object_model, self.num_candidates, rng)
        world = obs.to_frame(grasps, "world")
        keep, pixels = compute_reachable(
            obs,
            world,
            self.max_approach_angle_deg,
            self.approach_reference,
            self.min_height_m,
            self.check_visibility,
            self.visibility_tolerance_m,
        )
        world = SuctionGrasps(world.points, world.approaches, "world", None, pixels)
        log.debug("%s: %d of %d surface samples reachable", self._label(), keep.sum(), len(keep))
        return world[keep]

    def _sample_heap_candidates(self, obs, scene, rng) -> SuctionGrasps:
        """``num_candidates`` surface samples on each of a heap's objects, reachable and (on
        the heap's meshes, neighbours included) visible."""
        from suctionkit.contact import sample_surface_grasps

        parts = []
        for k, model in enumerate(obs.object_models):
            sub = _object_observation(obs, k)
            world = sub.to_frame(sample_surface_grasps(model, self.num_candidates, rng), "world")
            keep, pixels = compute_reachable(
                sub, world, self.max_approach_angle_deg, self.approach_reference,
                self.min_height_m, False,
            )  # fmt: skip
            if self.check_visibility and keep.any():
                keep &= obs.intrinsics.contains(pixels)
                keep &= _visible_on(
                    scene, obs.T_world_camera, world.points, self.visibility_tolerance_m
                )
            parts.append(SuctionGrasps(world.points, world.approaches, "world", None, pixels)[keep])
        if not parts:
            return SuctionGrasps.empty("world")
        return SuctionGrasps(
            np.concatenate([g.points for g in parts]).reshape(-1, 3),
            np.concatenate([g.approaches for g in parts]).reshape(-1, 3),
            "world",
            None,
            np.concatenate([g.pixels for g in parts]).reshape(-1, 2),
        )

    def _score(self, obs, context, grasps):
        if obs.object_models is None:
            return self._score_object(obs, obs.to_frame(grasps, "object"))
        # A heap: each grasp is scored on the object whose surface is nearest to its point.
        world = obs.to_frame(grasps, "world")
        q = np.zeros(len(world))
        details: dict = {}
        if len(world) == 0 or not obs.object_models:
            return q, details
        owner = _nearest_object(context, world.points)
        for k in np.unique(owner):
            rows = np.flatnonzero(owner == k)
            sub = _object_observation(obs, int(k))
            qk, dk = self._score_object(sub, sub.to_frame(world[rows], "object"))
            q[rows] = qk
            for key, values in dk.items():
                values = np.asarray(values)
                if key not in details:
                    fill = -np.inf if key == "tiebreak" else np.nan
                    details[key] = np.full(len(world), fill, dtype=np.float64)
                details[key][rows] = values
        details["object_index"] = owner.astype(np.float64)
        return q, details

    def _score_object(self, obs: Observation, grasps: SuctionGrasps):
        raise NotImplementedError


_COMMON_DOC = """
    num_candidates : int
        Surface samples drawn per plan, before the reachability filter (which keeps roughly
        10-40 % of them: the faces turned up towards the camera).
    max_approach_angle_deg : float
        Largest angle between the approach and straight down (or the optical axis). The default,
        60 degrees, is the simulated judge's reachability limit
        (``evaluation.sim.JudgeConfig.max_approach_angle_deg``).
    approach_reference : {"down", "camera"}
    min_height_m : float
        Smallest grasp point height above the table.
    check_visibility : bool
        Keep only grasp points the camera sees (line of sight on the known mesh).
    visibility_tolerance_m : float
    cup : SuctionCup, optional
        ``SuctionCup()`` when None.
    contact_model : ContactModel, dict or str, optional
        A whole contact model (``suctionkit.contact.model``; a path reads a ``calibration.json``
        or a plain contact-model file): its cup, and for the wrench metrics its perturbations,
        target mass, J and friction mean. It cannot be combined with those parameters."""


def _common_init(self, kw) -> None:
    for name in (
        "num_candidates",
        "max_approach_angle_deg",
        "approach_reference",
        "min_height_m",
        "check_visibility",
        "visibility_tolerance_m",
        "cup",
        "contact_model",
    ):
        setattr(self, name, kw[name])


class PC3DPlanner(KnownModelPlanner):
    """Known model: planarity-centroid on the 3D mesh (paper VII-C).

    Parameters
    ----------{common}
    num_rings, num_sectors : int
        Disc samples: the centre plus ``num_rings`` rings of ``num_sectors`` rays.
    window_m : float, optional
        Largest axial offset of a disc hit from the grasp point; None uses the cup's height.
    planarity_threshold_m, centroid_scale_m, nonplanar_factor : float
        As for the point-cloud ``planarity_centroid``.
    """

    def __init__(
        self,
        *,
        num_candidates: int = 300,
        max_approach_angle_deg: float = 60.0,
        approach_reference: str = "down",
        min_height_m: float = 0.002,
        check_visibility: bool = True,
        visibility_tolerance_m: float = 1e-3,
        cup=None,
        contact_model=None,
        num_rings: int = 3,
        num_sectors: int = 8,
        window_m: float | None = None,
        planarity_threshold_m: float = 1e-3,
        centroid_scale_m: float = 0.02,
        nonplanar_factor: float = 0.1,
    ):
        _common_init(self, locals())
        self.num_rings = num_rings
        self.num_sectors = num_sectors
        self.window_m = window_m
        self.planarity_threshold_m = planarity_threshold_m
        self.centroid_scale_m = centroid_scale_m
        self.nonplanar_factor = nonplanar_factor

    def _score_object(self, obs, grasps):
        obj = obs.object_model
        cup = self._cup()
        rms = compute_mesh_planarity(
            obj,
            grasps.points,
            grasps.approaches,
            cup.radius_m,
            cup.height_m if self.window_m is None else self.window_m,
            self.num_rings,
            self.num_sectors,
        )
        dist = np.linalg.norm(grasps.points - obj.center_of_mass, axis=1)
        q = compute_planarity_centroid_quality(
            rms, dist, self.planarity_threshold_m, self.centroid_scale_m, self.nonplanar_factor
        )
        return q, {"planarity_rms_m": rms, "centroid_distance_m": dist}


def compute_mesh_planarity(
    obj,
    points: np.ndarray,
    approaches: np.ndarray,
    radius_m: float,
    window_m: float,
    num_rings: int = 3,
    num_sectors: int = 8,
) -> np.ndarray:
    """RMS error of the mesh from the approach plane over the cup's disc, by ray casting.

    One batched ``cast_rays`` call: for each grasp, rays along ``v`` from outside the object
    through the centre and ``num_rings x num_sectors`` points of the disc of radius ``radius_m``.

    Parameters
    ----------
    obj : ObjectModel
    points, approaches : (N, 3) float64
        Object frame.
    radius_m, window_m : float
        Disc radius; a hit farther than ``window_m`` from ``p`` along ``v`` (or a miss) makes the
        footprint unsupported.

    Returns
    -------
    rms : (N,) float64
        ``inf`` where unsupported.
    """
    import open3d as o3d

    n = len(points)
    if n == 0:
        return np.zeros(0)
    radii = np.repeat(radius_m * np.arange(1, num_rings + 1) / num_rings, num_sectors)
    phi = np.tile(2 * np.pi * np.arange(num_sectors) / num_sectors, num_rings)
    disc = np.concatenate([[[0.0, 0.0]], np.stack([radii * np.cos(phi), radii * np.sin(phi)], 1)])
    k = len(disc)
    frames = compute_frames(approaches)
    offsets = np.einsum("nij,kj->nki", frames[:, :, :2], disc)  # (N, K, 3)
    standoff = 2.0 * obj.bounding_radius_m + window_m
    v = np.broadcast_to(approaches[:, None, :], (n, k, 3))
    origins = points[:, None, :] + offsets - standoff * v
    rays = np.concatenate([origins, v], axis=2).reshape(-1, 6).astype(np.float32)
    t = obj.raycasting_scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    axial = (t.astype(np.float64) - standoff).reshape(n, k)
    supported = np.all(np.isfinite(axial) & (np.abs(axial) <= window_m), axis=1)
    index = np.repeat(np.arange(n), k)
    flat_axial = np.where(np.isfinite(axial), axial, 0.0).reshape(-1)
    d = (offsets + flat_axial.reshape(n, k)[:, :, None] * v).reshape(-1, 3)
    rms, _ = compute_footprint_rms(index, d, flat_axial, n, "approach")
    return np.where(supported, rms, np.inf)


class SpringStretchPlanner(KnownModelPlanner):
    """Known model: 1 - max spring stretch / limit of the seal, 0 without a seal (paper VII-C).

    Parameters
    ----------{common}
    """

    def __init__(
        self,
        *,
        num_candidates: int = 300,
        max_approach_angle_deg: float = 60.0,
        approach_reference: str = "down",
        min_height_m: float = 0.002,
        check_visibility: bool = True,
        visibility_tolerance_m: float = 1e-3,
        cup=None,
        contact_model=None,
    ):
        _common_init(self, locals())

    def _score_object(self, obs, grasps):
        from suctionkit.contact import compute_seal

        cup = self._cup()
        seal = compute_seal(obs.object_model, grasps, cup)
        stretch = np.asarray(seal.max_stretch, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            q = np.clip(1.0 - stretch / cup.max_stretch, 0.0, 1.0)
        q = np.where(seal.sealed & np.isfinite(stretch), q, 0.0)
        return q, {"max_stretch": stretch, "sealed": np.asarray(seal.sealed)}


def _stretch_tiebreak(max_stretch) -> tuple[np.ndarray, np.ndarray]:
    """The seal's spring stretch and the tiebreak that prefers the least-stretched seal.

    Parameters
    ----------
    max_stretch : (N,) float
        ``SealResult.max_stretch`` (``inf`` where there is no seal).

    Returns
    -------
    stretch : (N,) float64
    tiebreak : (N,) float64
        ``-stretch``, ``-inf`` where the stretch is not finite.
    """
    stretch = np.asarray(max_stretch, dtype=np.float64)
    return stretch, np.where(np.isfinite(stretch), -stretch, -np.inf)


class WrenchResistancePlanner(KnownModelPlanner):
    """Known model: 1 if a seal forms and resists gravity, else 0 (paper VII-C).

    Parameters
    ----------{common}
    friction : float
        Coulomb friction coefficient: 0.9, the calibrated friction mean
        (``suctionkit.cup.CALIBRATION_RUN``; the paper's 0.5).
    mass_kg : float, "object" or None
        Mass whose weight is the target wrench. None (default) is the calibrated contact
        model's target, each object's own mass (``suctionkit.constants.DEFAULT_TARGET_MASS``);
        ``1.0`` is the authors' 1 kg for every object. With the paper's cup (V = 250 N) a 1 kg
        target stood in for the loads a quasi-static model leaves out and kept the chosen grasp
        near the centre of mass; with the calibrated V = 6 N the object's own weight does that.
    """

    def __init__(
        self,
        *,
        num_candidates: int = 300,
        max_approach_angle_deg: float = 60.0,
        approach_reference: str = "down",
        min_height_m: float = 0.002,
        check_visibility: bool = True,
        visibility_tolerance_m: float = 1e-3,
        cup=None,
        contact_model=None,
        friction: float = 0.9,
        mass_kg: float | str | None = None,
    ):
        _common_init(self, locals())
        self.friction = friction
        self.mass_kg = mass_kg

    def _score_object(self, obs, grasps):
        from suctionkit.contact import (
            compute_gravity_wrench,
            compute_seal,
            compute_wrench_resistance,
        )

        obj, cup = obs.object_model, self._cup()
        model = self._contact_model()
        seal = compute_seal(obj, grasps, cup)
        mass = model.target_mass_kg(obj) if model else _target_mass(self.mass_kg, obj)
        friction = model.perturbations.friction_mean if model else self.friction
        wrench = compute_gravity_wrench(obj, mass, obs.T_world_object)
        wr = compute_wrench_resistance(
            obj,
            grasps,
            cup,
            wrench=wrench,
            friction=friction,
            seal=seal,
            T_world_object=obs.T_world_object,
        )
        ok = np.asarray(seal.sealed) & np.asarray(wr.resisted)
        stretch, tiebreak = _stretch_tiebreak(seal.max_stretch)
        return ok.astype(np.float64), {
            "max_stretch": stretch,
            "residual": np.asarray(wr.residual, dtype=np.float64),
            "tiebreak": tiebreak,
        }


def _target_mass(mass_kg, obj) -> float:
    """The mass whose weight a wrench-resistance planner must hold (see ``mass_kg``)."""
    from suctionkit.constants import DEFAULT_TARGET_MASS

    if mass_kg is None:
        mass_kg = DEFAULT_TARGET_MASS
    return float(obj.mass_kg) if mass_kg == "object" else float(mass_kg)


class RobustWrenchResistancePlanner(KnownModelPlanner):
    """Known model: wrench resistance averaged over perturbations (RWR, paper VII-C).

    Parameters
    ----------{common}
    num_samples : int
        Perturbed samples per grasp. 20, the calibration's best point
        (``suctionkit.cup.CALIBRATION_RUN``, ``suctionkit calibrate`` on known-random trials of
        90 seed-2 validation objects): fitting AP 0.925 against 0.905 at the authors' 10 and
        0.919 at 40.
    seed : int
        Seed of the perturbation samples (see the module docstring).
    perturbations : suctionkit.contact.Perturbations, optional
        Perturbation standard deviations; None uses the contact model's defaults.
    mass_kg : float, "object" or None
        As for ``wrench_resistance``: None (default) is the calibrated target, each object's
        own mass; ``1.0`` the authors' 1 kg.
    """

    def __init__(
        self,
        *,
        num_candidates: int = 300,
        max_approach_angle_deg: float = 60.0,
        approach_reference: str = "down",
        min_height_m: float = 0.002,
        check_visibility: bool = True,
        visibility_tolerance_m: float = 1e-3,
        cup=None,
        contact_model=None,
        num_samples: int = 20,
        seed: int = 0,
        perturbations=None,
        mass_kg: float | str | None = None,
    ):
        _common_init(self, locals())
        self.num_samples = num_samples
        self.seed = seed
        self.perturbations = perturbations
        self.mass_kg = mass_kg

    def _score_object(self, obs, grasps):
        from suctionkit.contact import compute_robust_wrench_resistance, compute_seal

        obj, cup = obs.object_model, self._cup()
        model = self._contact_model()
        q = compute_robust_wrench_resistance(
            obj,
            grasps,
            cup,
            num_samples=model.num_samples if model else self.num_samples,
            rng=np.random.default_rng(self.seed),
            perturbations=model.perturbations if model else self.perturbations,
            T_world_object=obs.T_world_object,
            mass_kg=model.target_mass_kg(obj) if model else _target_mass(self.mass_kg, obj),
        )
        stretch, tiebreak = _stretch_tiebreak(compute_seal(obj, grasps, cup).max_stretch)
        return np.asarray(q, dtype=np.float64), {"max_stretch": stretch, "tiebreak": tiebreak}


for _cls in (
    PC3DPlanner,
    SpringStretchPlanner,
    WrenchResistancePlanner,
    RobustWrenchResistancePlanner,
):
    _cls.__doc__ = _cls.__doc__.replace("{common}", _COMMON_DOC)
