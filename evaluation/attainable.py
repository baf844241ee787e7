"""Is an object graspable at all? Search the judge itself for a grasp that works under noise.

The paper's Adversarial objects have *few* suction grasps, not none: its RWR reached 92 % on them.
An object on which the judge accepts no grasp belongs to a separate ``impossible`` set (the
paper's Fig. 9 failure modes). :func:`find_attainable_grasp` decides which, with the judge and
the known-best protocol's own conditions:

1. the object's precomputed mesh grasps (``suctionkit.contact.sample_surface_grasps``, the same
   draw as the known-model protocols) in each of its ``num_stable_poses`` most probable stable
   poses, the reachable ones in a random order;
2. a screen: each candidate executed once, without noise, until ``max_screened`` per pose;
3. a candidate that succeeds is repeated ``repeats`` times as a known-best repeat is: a new planar
   position and rotation, a new hand-alignment error, execution noise on the executed grasp.
   It is *attainable* when at least ``min_success_rate`` of the repeats succeed.

``python -m evaluation.attainable adversarial`` prints one line per object (``--json FILE`` also
writes them, with the command line).
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from dataclasses import dataclass

import numpy as np

from evaluation.config import EvaluationConfig
from evaluation.protocols.known import compute_reachable, sample_stable_pose
from evaluation.scenes import STREAM_MESH_GRASPS, derive_rng, sample_alignment_error
from suctionkit.grasp import SuctionGrasps

log = logging.getLogger(__name__)

STREAM_ATTAINABLE = 20
"""Random stream of the search (apart from every protocol's streams)."""


@dataclass(frozen=True)
class AttainableGrasp:
    """The result of a search on one object.

    Attributes
    ----------
    found : bool
        Some grasp succeeded in at least ``min_success_rate`` of its repeats.
    pose_index : int
        Stable pose (0 = most probable) of the best grasp tried (-1 without one).
    grasp_object : SuctionGrasps
        That grasp in the object frame (empty without one).
    successes, repeats : int
        Its noisy repeats.
    screened : int
        Candidates executed in the screen, over all poses.
    """

    found: bool
    pose_index: int
    grasp_object: SuctionGrasps
    successes: int
    repeats: int
    screened: int

    @property
    def success_rate(self) -> float:
        return self.successes / self.repeats if self.repeats else 0.0


def find_attainable_grasp(
    obj,
    name: str,
    config: EvaluationConfig | None = None,
    repeats: int = 10,
    min_success_rate: float = 0.8,
    max_screened: int = 60,
) -> AttainableGrasp:
    """Search the judge for a grasp of ``obj`` that works under the run's noise.

    Parameters
    ----------
    obj : ObjectModel
    name : str
        The object's name (seeds its mesh grasps as the protocols do).
    config : EvaluationConfig, optional
        Judge, execution noise, ``num_mesh_grasps``, ``num_stable_poses``,
        ``reachable_angle_deg`` and ``seed``; defaults to ``EvaluationConfig()``.
    repeats : int
        Noisy repeats of a candidate that passed the screen.
    min_success_rate : float
        Fraction of the repeats that must succeed.
    max_screened : int
        Candidates screened per stable pose.

    Returns
    -------
    AttainableGrasp
        The first grasp that reaches ``min_success_rate``, else the best one tried.
    """
    from evaluation.sim import run_trial
    from suctionkit.contact import sample_surface_grasps

    config = config or EvaluationConfig()
    need = math.ceil(min_success_rate * repeats - 1e-9)
    noisy = config.executing_judge
    clean = config.judge
    mesh_rng = derive_rng(config.seed, name, 0, STREAM_MESH_GRASPS)
    grasps = sample_surface_grasps(obj, config.num_mesh_grasps, mesh_rng)
    best = AttainableGrasp(False, -1, SuctionGrasps.empty("object"), 0, 0, 0)
    screened = 0
    for pose in range(min(config.num_stable_poses, len(obj.stable_poses))):
        rng = derive_rng(config.seed, name, pose, STREAM_ATTAINABLE)
        T = sample_stable_pose(obj, pose, rng)
        reachable = np.flatnonzero(
            compute_reachable(grasps.transformed(T, "world"), config.reachable_angle_deg)
        )
        for index in rng.permutation(reachable)[:max_screened]:
            g = grasps[int(index)]
            screened += 1
            if not run_trial(obj, T, g.transformed(T, "world"), config=clean).success:
                continue
            wins = 0
            for j in range(repeats):
                T_true = sample_stable_pose(obj, pose, rng)
                T_given = sample_alignment_error(obj, T_true, config.execution_noise, rng)
                executed = g.transformed(T_given, "world")
                wins += run_trial(obj, T_true, executed, config=noisy, rng=rng).success
                if wins + (repeats - 1 - j) < need:
                    break  # cannot reach the rate any more
            if wins > best.successes:
                best = AttainableGrasp(False, pose, g, wins, repeats, screened)
            if wins >= need:
                return AttainableGrasp(True, pose, g, wins, repeats, screened)
    return AttainableGrasp(False, best.pose_index, best.grasp_object, best.successes,
                           best.repeats, screened)  # fmt: skip


def main(argv=None) -> int:
    from suctionkit.objects import load_object_set

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("object_set", help="e.g. adversarial")
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--max-screened", type=int, default=60)
    parser.add_argument("--objects", default="", help="comma-separated subset of names")
    parser.add_argument("--json", default=None, metavar="FILE", help="also write the rows here")
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    rows = []
    logging.basicConfig(level=logging.WARNING)
    subset = {n for n in args.objects.split(",") if n}
    found = 0
    object_set = load_object_set(args.object_set)
    for spec in object_set.specs:
        if subset and spec.name not in subset:
            continue
        result = find_attainable_grasp(
            object_set.load(spec.name), spec.name, repeats=args.repeats,
            max_screened=args.max_screened,
        )  # fmt: skip
        found += result.found
        rows.append(
            {
                "object": spec.name,
                "attainable": bool(result.found),
                "successes": int(result.successes),
                "repeats": int(result.repeats),
                "pose_index": None if result.pose_index is None else int(result.pose_index),
                "screened": int(result.screened),
            }
        )
        print(
            f"{spec.name:22s} {'attainable' if result.found else 'impossible':10s} "
            f"best {result.successes}/{result.repeats} in pose {result.pose_index}, "
            f"{result.screened} screened",
            flush=True,
        )
    print(f"{found} attainable", flush=True)
    if args.json:
        import json
        import shlex
        from pathlib import Path

        command = shlex.join(["python", "-m", "evaluation.attainable", *argv])
        payload = {"command": command, "attainable": found, "rows": rows}
        Path(args.json).write_text(json.dumps(payload, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
