"""What a trial needs from the rest of suctionkit: objects, the sensor, planners, the judge.

:class:`SimulationBackend` is the only thing the protocols talk to, so tests can pass a fast
fake with the same methods.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from evaluation.config import EvaluationConfig
from evaluation.sim.judge import JudgeConfig
from suctionkit.grasp import SuctionGrasps
from suctionkit.heap import BinConfig
from suctionkit.noise import DepthNoise


@lru_cache(maxsize=8)
def _object_set(name: str, repair: str = "auto"):
    from suctionkit.objects import load_object_set

    return load_object_set(name, repair=repair)


@lru_cache(maxsize=256)
def _load_object(set_name: str, object_name: str, repair: str = "auto"):
    return _object_set(set_name, repair).load(object_name)


_PLANNERS: dict[str, object] = {}


@dataclass(frozen=True)
class SimulationBackend:
    """What a trial needs from the rest of suctionkit: object sets, the pybullet judge, the
    renderer and noise model, the planner registry and the mesh grasp sampler.

    The runner only talks to this object, so tests can pass a fast fake with the same methods.
    It is picklable (workers rebuild their caches on first use).

    Attributes
    ----------
    judge : JudgeConfig
        The judge, with the run's execution noise (``EvaluationConfig.executing_judge``).
    depth_noise : DepthNoise
        The sensor's noise (``EvaluationConfig.depth_noise``).
    intrinsics : str
        Camera preset (a ``CameraIntrinsics`` class method); the paper's camera is a Primesense.
    repair : str
        Repair mode objects are loaded with (``EvaluationConfig.repair``).
    bin : BinConfig
        The bin of the bin protocol (``EvaluationConfig.bin``).
    """

    judge: JudgeConfig = field(default_factory=JudgeConfig)
    depth_noise: DepthNoise = field(default_factory=lambda: EvaluationConfig().depth_noise)
    intrinsics: str = "primesense"
    repair: str = "auto"
    bin: BinConfig = field(default_factory=BinConfig)

    @classmethod
    def from_config(cls, config: EvaluationConfig) -> SimulationBackend:
        """The backend of a run: its judge (with execution noise), its sensor, its repair, its
        bin."""
        return cls(
            judge=config.executing_judge,
            depth_noise=config.depth_noise,
            repair=config.repair,
            bin=config.bin,
        )

    # -- objects
    def list_objects(self, object_set: str) -> list[tuple[str, str]]:
        """``[(object name, object class)]`` of a set, in the set's order."""
        return [
            (spec.name, spec.object_class) for spec in _object_set(object_set, self.repair).specs
        ]

    def load_object(self, object_set: str, object_name: str):
        return _load_object(object_set, object_name, self.repair)

    # -- scene
    def settle(self, obj, rng: np.random.Generator) -> np.ndarray:
        """A random resting pose from the judge's physics (drop and settle)."""
        from evaluation.sim import settle_object

        T = settle_object(obj, rng, config=self.judge.world)
        return np.asarray(T, dtype=np.float64)

    def render(self, obj, T_world_object, camera_rng, noise_rng):
        """The noisy depth image of the object on the table and the camera pose
        (``suctionkit.sensor.sample_depth_image`` with this backend's camera and noise)."""
        from suctionkit.camera import CameraIntrinsics
        from suctionkit.sensor import sample_depth_image

        intrinsics = getattr(CameraIntrinsics, self.intrinsics)()
        return sample_depth_image(
            obj, T_world_object, intrinsics, self.depth_noise, camera_rng, noise_rng
        )

    def observation(self, depth, obj, T_world_object, planner):
        """The planner's view: the image, plus the model and its pose for known-model planners."""
        from planners.base import Observation

        if getattr(planner, "requires_model", False):
            return Observation(depth, object_model=obj, T_world_object=T_world_object)
        return Observation(depth)

    # -- planners
    def create_planner(self, name: str, params: dict):
        key = json.dumps([name, params], sort_keys=True, default=str)
        if key not in _PLANNERS:
            import planners

            _PLANNERS[key] = planners.create(name, **params)
        return _PLANNERS[key]

    # -- judge
    def execute(self, obj, T_world_object, grasp_world: SuctionGrasps, rng) -> dict:
        from evaluation.sim import run_trial

        outcome = run_trial(obj, T_world_object, grasp_world, config=self.judge, rng=rng)
        return outcome.to_dict()

    # -- heaps (bin protocol)
    def sample_heap(self, objects, rng: np.random.Generator) -> np.ndarray:
        """(K, 4, 4) resting poses of ``objects`` dropped into the bin
        (``suctionkit.heap.settle_heap``)."""
        from suctionkit.heap import settle_heap

        return settle_heap(objects, rng, self.bin)

    def render_heap(self, objects, T_world_objects, camera_rng, noise_rng):
        """The noisy depth image of the heap in its bin and the camera pose, the camera drawn
        over the bin (``BinConfig.camera_radius_m``)."""
        from suctionkit.camera import CameraIntrinsics
        from suctionkit.heap import create_heap_scene
        from suctionkit.sensor import sample_scene_depth_image

        intrinsics = getattr(CameraIntrinsics, self.intrinsics)()
        scene = create_heap_scene(objects, T_world_objects, self.bin)
        return sample_scene_depth_image(
            scene, intrinsics, self.depth_noise, camera_rng, noise_rng,
            camera_radius_m=self.bin.camera_radius_m,
        )  # fmt: skip

    def heap_observation(self, depth, objects, T_world_objects, planner):
        """A heap planner's view: the image with the bin's mask, plus the models and their
        poses for known-model planners."""
        from planners.base import Observation
        from suctionkit.heap import compute_bin_mask

        bin_mask = compute_bin_mask(depth, self.bin)
        if getattr(planner, "requires_model", False):
            return Observation(
                depth, bin_mask=bin_mask, object_models=tuple(objects),
                T_world_objects=np.asarray(T_world_objects),
            )  # fmt: skip
        return Observation(depth, bin_mask=bin_mask)

    def execute_heap(self, objects, T_world_objects, grasp_world: SuctionGrasps, rng) -> dict:
        """One pick from the heap (``evaluation.sim.heap.simulate_heap_pick``): ``{"outcome",
        "touched", "poses_after", "in_bin"}``."""
        from evaluation.sim.heap import simulate_heap_pick

        pick = simulate_heap_pick(
            objects, T_world_objects, grasp_world, self.bin, config=self.judge, rng=rng
        )
        return {
            "outcome": pick.outcome.to_dict(),
            "touched": pick.touched,
            "poses_after": np.asarray(pick.poses_after),
            "in_bin": np.asarray(pick.in_bin, dtype=bool),
        }

    # -- known-model protocols
    def sample_mesh_grasps(self, obj, n: int, rng: np.random.Generator) -> SuctionGrasps:
        from suctionkit.contact import sample_surface_grasps

        return sample_surface_grasps(obj, n, rng)
