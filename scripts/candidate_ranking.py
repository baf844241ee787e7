"""How well do planners rank the candidates a policy sees? Measured on VALIDATION objects.

For each validation object (a folder from ``suctionkit objects generate --seed S``, S != 0; the
bundled ``fixtures/objects`` are the test set and are refused), one scene as in the novel-object
protocol (the judge's resting pose, the default sensor): one planner draws its candidates, and
every candidate (up to ``--cap``) is

- executed by the pybullet judge (with the default execution noise),
- labelled as the dataset labels it: seal and robust wrench resistance > ``--threshold`` on the
  true mesh in the true pose, 1 kg target mass (``suctionkit.contact.compute_robustness``, the
  default contact model; the threshold defaults to the datasets' stored 0.2, and the shipped
  models retrained in issue 16 use 0.3),
- scored by each ``--scorers`` planner (``Planner.score``).

Prints, per class: the judge's success rate over all candidates, and for each score the success
of its top-ranked candidate and the average precision of its ranking against the judge and
against the label. A learned planner whose label AP here is far below its validation AP on the
dataset sees other grasps at test time than it was trained on::

    suctionkit objects generate --seed 2 --count 75 --out data/val_s2
    python scripts/candidate_ranking.py data/val_s2 --candidates planarity_centroid \\
        --scorers gqcnn,planarity_centroid --threshold 0.3 --json ranking.json

The JSON records the command line it was run with.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import planners  # noqa: E402
from evaluation.backend import SimulationBackend  # noqa: E402
from evaluation.config import EvaluationConfig  # noqa: E402
from suctionkit.contact.robust import compute_robustness  # noqa: E402
from suctionkit.dataset.generate import LABEL_THRESHOLD  # noqa: E402
from suctionkit.errors import ObjectSetError  # noqa: E402
from suctionkit.geometry import invert_transform  # noqa: E402
from suctionkit.objects import load_object_folder  # noqa: E402
from suctionkit.objects.folder import read_validation_manifest  # noqa: E402


def parse_params(items: list[str]) -> dict[str, dict]:
    """``NAME.KEY=VALUE`` (VALUE as JSON where it parses, else a string)."""
    params: dict[str, dict] = defaultdict(dict)
    for item in items:
        key, _, value = item.partition("=")
        name, _, field = key.partition(".")
        try:
            params[name][field] = json.loads(value)
        except json.JSONDecodeError:
            params[name][field] = value
    return params


def measure_scene(
    backend, obj, index: int, source, scorers: dict, cap: int, threshold: float
) -> dict:
    """One scene: the source planner's candidates, judged, labelled and scored."""
    T = backend.settle(obj, np.random.default_rng(index))
    depth, _ = backend.render(
        obj, T, np.random.default_rng(1000 + index), np.random.default_rng(2000 + index)
    )
    obs = backend.observation(depth, obj, T, source)
    candidates = source.plan(obs, np.random.default_rng(3000 + index)).candidates
    candidates = obs.to_frame(candidates, "world")
    candidates = candidates[np.random.default_rng(9).permutation(len(candidates))[:cap]]
    labels = compute_robustness(
        obj,
        candidates.transformed(invert_transform(T), "object"),
        rng=np.random.default_rng(5),
        T_world_object=T,
    )
    judged = [
        backend.execute(obj, T, candidates[np.array([k])], np.random.default_rng(7 + k))
        for k in range(len(candidates))
    ]
    scores = {
        name: s.score(backend.observation(depth, obj, T, s), candidates).tolist()
        for name, s in scorers.items()
    }
    sealed = labels.nominal_sealed & labels.valid
    return {
        "object": obj.name,
        "judge": [bool(o.get("success")) for o in judged],
        "label": (sealed & (labels.quality > threshold)).tolist(),
        "rwr": np.where(sealed, labels.quality, 0.0).tolist(),
        "scores": scores,
    }


def summarise(scenes: list[dict]) -> dict:
    """Per class (and ``all``): base rate, and per score top-1 success and APs."""
    from sklearn.metrics import average_precision_score

    out: dict[str, dict] = {}
    groups = defaultdict(list)
    for s in scenes:
        groups[s["class"]].append(s)
        groups["all"].append(s)
    for cls, group in sorted(groups.items()):
        judge = np.concatenate([s["judge"] for s in group])
        label = np.concatenate([s["label"] for s in group])
        row = {"scenes": len(group), "candidates": len(judge), "judge_success": judge.mean()}
        names = ["rwr_label"] + list(group[0]["scores"])
        for name in names:
            q = [np.asarray(s["rwr"] if name == "rwr_label" else s["scores"][name]) for s in group]
            top = [s["judge"][int(np.argmax(v))] for s, v in zip(group, q, strict=True)]
            allq = np.concatenate(q)
            row[name] = {
                "top1_success": float(np.mean(top)),
                "ap_judge": float(average_precision_score(judge, allq)) if judge.any() else None,
                "ap_label": float(average_precision_score(label, allq)) if label.any() else None,
            }
        out[cls] = row
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("objects", help="folder of generated validation objects (seed != 0)")
    parser.add_argument(
        "--candidates", default="planarity_centroid", help="the planner whose candidates are ranked"
    )
    parser.add_argument("--scorers", default="gqcnn,planarity_centroid")
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME.KEY=VALUE",
        help="a planner parameter, e.g. gqcnn.weights=runs/x/model",
    )
    parser.add_argument("--max-objects", type=int, default=36)
    parser.add_argument("--cap", type=int, default=40, help="candidates judged per scene")
    parser.add_argument(
        "--threshold",
        type=float,
        default=LABEL_THRESHOLD,
        help="label: seal and RWR > this (default: the datasets' 0.2)",
    )
    parser.add_argument("--json", type=Path, default=None)
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    try:
        manifest = read_validation_manifest(args.objects)
    except ObjectSetError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    params = parse_params(args.param)
    backend = SimulationBackend.from_config(EvaluationConfig())
    source = planners.create(args.candidates, **params.get(args.candidates, {}))
    scorers = {n: planners.create(n, **params.get(n, {})) for n in args.scorers.split(",")}
    specs = list(load_object_folder(args.objects))
    specs = specs[:: max(1, len(specs) // args.max_objects)][: args.max_objects]
    scenes = []
    for i, spec in enumerate(specs):
        scene = measure_scene(backend, spec.load(), i, source, scorers, args.cap, args.threshold)
        scene["class"] = spec.object_class
        scenes.append(scene)
        print(f"{i + 1}/{len(specs)} {spec.name}: judge success "
              f"{np.mean(scene['judge']):.2f} over {len(scene['judge'])}", flush=True)  # fmt: skip
    summary = summarise(scenes)
    names = ["rwr_label"] + list(scorers)
    print(f"\n{'class':12s} {'score':24s} {'top-1 %':>8s} {'AP judge':>9s} {'AP label':>9s}")
    for cls, row in summary.items():
        print(f"{cls:12s} {'(every candidate)':24s} {100 * row['judge_success']:8.0f}")
        for name in names:
            r = row[name]
            fmt = lambda v: f"{v:9.3f}" if v is not None else f"{'-':>9s}"  # noqa: E731
            print(f"{'':12s} {name:24s} {100 * r['top1_success']:8.0f} {fmt(r['ap_judge'])} "
                  f"{fmt(r['ap_label'])}")  # fmt: skip
    if args.json:
        command = shlex.join(["python", "scripts/candidate_ranking.py", *argv])
        args.json.write_text(json.dumps({"command": command, "threshold": args.threshold,
                                         "objects": str(args.objects), "seed_of_objects":
                                         manifest.get("seed"), "candidates":
                                         args.candidates, "params": params, "summary": summary,
                                         "scenes": scenes}, indent=1) + "\n")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
