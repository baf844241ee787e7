"""``suctionkit evaluate``: run simulated grasp trials and write the paper's tables and figures.

With no arguments: the bundled Basic, Typical and Adversarial object sets, every registered
planner, the novel-object protocol, 3 trials per object, a report in
``results/evaluate-<UTC time>``. The default trial count is sized so that the heuristic
planners finish in minutes on the project's 2-core machine and slower (learned) planners and
busier machines stay within about ten; ``report.md`` counts the trials of each planner.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

log = logging.getLogger(__name__)

PROTOCOL_CHOICES = ("novel", "known-best", "known-random", "bin", "all")


def _names(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return names


def _int_at_least(low: int):
    """An argparse type: an integer >= ``low``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = low - 1
        if value < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}")
        return value

    return parse


_positive_int = _int_at_least(1)
_nonnegative_int = _int_at_least(0)


def _nonnegative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (value >= 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return value


def _planner_param(text: str) -> tuple[str, str, object]:
    """``NAME.KEY=VALUE`` -> ``(name, key, value)``; VALUE is JSON when it parses, else text."""
    import json

    target, sep, raw = text.partition("=")
    name, dot, key = target.partition(".")
    if not (sep and dot and name and key):
        raise argparse.ArgumentTypeError(
            f"expected PLANNER.PARAM=VALUE (e.g. planarity_centroid.num_candidates=200), "
            f"got {text!r}"
        )
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return name, key, value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from evaluation.config import DEFAULT_OBJECT_SETS, DEFAULT_TRIALS
    from suctionkit.cli.objectargs import add_objects_argument, add_repair_argument

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.description = __doc__
    # Defaults are None so that --resume can tell given options from omitted ones: omitted ones
    # are taken from the run being resumed, given ones must match it.
    parser.add_argument(
        "--object-sets",
        type=_names,
        default=None,
        metavar="A,B",
        help=f"object sets (basic, typical, adversarial, pybullet); default "
        f"{','.join(DEFAULT_OBJECT_SETS)}",
    )
    add_objects_argument(parser)
    add_repair_argument(parser, default=None)
    parser.add_argument(
        "--planners",
        type=_names,
        default=None,
        metavar="A,B",
        help="registered planner names (see `suctionkit planners`); default: every registered "
        "planner for the novel protocol, every known-model planner for the known-model ones",
    )
    parser.add_argument(
        "--planner-param",
        type=_planner_param,
        action="append",
        default=None,
        metavar="PLANNER.PARAM=VALUE",
        help="a planner hyperparameter (repeatable), e.g. planarity_centroid.num_candidates=200",
    )
    parser.add_argument(
        "--contact-model",
        type=Path,
        default=None,
        metavar="FILE",
        help="a contact model for the known-model planners (pc3d, spring_stretch, "
        "wrench_resistance, robust_wrench_resistance): a calibration.json of `suctionkit "
        "calibrate` (its best parameters) or a plain contact-model JSON (docs/calibration.md)",
    )
    parser.add_argument(
        "--protocol",
        choices=PROTOCOL_CHOICES,
        default=None,
        help="novel: plan from depth images (paper Table III); known-best: best precomputed "
        "grasp by each known-model metric (Table II); known-random: classify random reachable "
        "grasps (Table IV); all: the three; bin: clear bins of settled heaps pick by pick "
        "(--bins, --objects-per-bin). Default novel",
    )
    parser.add_argument(
        "--bins", type=_positive_int, default=None, metavar="N",
        help="bin protocol: heaps to clear per planner (default 2)",
    )  # fmt: skip
    parser.add_argument(
        "--objects-per-bin", type=_positive_int, default=None, metavar="K",
        help="bin protocol: objects dropped into each bin, drawn from all the object sets "
        "(default 6)",
    )  # fmt: skip
    parser.add_argument(
        "--max-failures", type=_positive_int, default=None, metavar="F",
        help="bin protocol: a planner gives up on a bin after F failed picks in a row "
        "(default 3)",
    )  # fmt: skip
    parser.add_argument(
        "--picks-per-object", type=_nonnegative_float, default=None, metavar="X",
        help="bin protocol: pick budget per bin, X times the objects in it (default 2)",
    )  # fmt: skip
    parser.add_argument(
        "--cycle-time", type=_nonnegative_float, default=None, metavar="S",
        help="bin protocol: robot seconds per executed pick besides planning, for picks per "
        "hour (default 8, an assumed arm cycle)",
    )  # fmt: skip
    parser.add_argument(
        "--trials",
        type=_positive_int,
        default=None,
        metavar="N",
        help=f"trials per object (novel) or per object and stable pose (known-model); default "
        f"{DEFAULT_TRIALS}: the three bundled sets with every registered planner in minutes on "
        "two cores (report.md counts each planner's trials; the paper: 5 per object)",
    )
    parser.add_argument(
        "--seed", type=_nonnegative_int, default=None, metavar="S", help="default 0"
    )
    parser.add_argument(
        "--max-objects",
        type=_positive_int,
        default=None,
        metavar="K",
        help="use only the first K objects of each set (quick runs)",
    )
    parser.add_argument(
        "--mesh-grasps",
        type=_positive_int,
        default=None,
        metavar="M",
        help="known-model protocols: grasps precomputed per object; default 1000 (the paper's)",
    )
    parser.add_argument(
        "--depth-noise",
        choices=("carmine", "gp", "paper", "none"),
        default=None,
        help="sensor noise of the rendered images: carmine (default) is correlated Gaussian "
        "noise of 2 mm, like the paper's Primesense Carmine at 0.5-0.7 m; gp is the paper's "
        "5 mm training noise without its multiplicative Gamma term (which alone shifts an "
        "object 0.6 m away by ~2 cm); paper is the full training model; none is clean depth",
    )
    parser.add_argument(
        "--execution-noise",
        type=_nonnegative_float,
        default=None,
        metavar="SCALE",
        help="scale of the execution noise (docs/judge.md): the executed grasp is off the "
        "planned one by 1 mm and 1 degree (1 sigma), and known-model planners get a pose off "
        "the true one by a 2 mm / 2 degree hand alignment. 1 is the default, 0 turns it off, 2 "
        "doubles it",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="run folder (trials.jsonl, config.json, results.json, report.md, PNGs); default "
        "results/evaluate-<UTC time>",
    )
    parser.add_argument(
        "--workers",
        type=_positive_int,
        default=max(1, os.cpu_count() or 1),
        metavar="N",
        help="local processes (default: one per CPU); the records do not depend on it",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out: only missing trials run; options not given are taken "
        "from it, given ones must match it",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def resolve_config(args: argparse.Namespace):
    """The ``EvaluationConfig`` of the command line (with the saved one's values on resume)."""
    from evaluation.config import (
        PAPER_PROTOCOLS,
        EvaluationConfig,
        ExecutionNoise,
        create_depth_noise,
    )
    from evaluation.records import CONFIG_FILE

    saved = None
    if args.resume and args.out is not None and (args.out / CONFIG_FILE).exists():
        saved = EvaluationConfig.load_json(args.out / CONFIG_FILE)
    if args.protocol is None:
        protocols = saved.protocols if saved else ("novel",)
    else:
        protocols = PAPER_PROTOCOLS if args.protocol == "all" else (args.protocol,)
    planner_names, model_planners = _resolve_planners(args.planners, protocols, saved)
    base = saved or EvaluationConfig()
    changes = {"protocols": protocols, "planners": planner_names, "model_planners": model_planners}
    object_sets = args.object_sets
    if args.objects:
        object_sets = (*(object_sets or ()), *args.objects)
    for field, value in (
        ("object_sets", object_sets),
        ("repair", args.repair),
        ("trials", args.trials),
        ("seed", args.seed),
        ("max_objects", args.max_objects),
        ("num_mesh_grasps", args.mesh_grasps),
        ("bins", args.bins),
        ("objects_per_bin", args.objects_per_bin),
        ("max_consecutive_failures", args.max_failures),
        ("picks_per_object", args.picks_per_object),
        ("cycle_time_s", args.cycle_time),
        (
            "depth_noise",
            None if args.depth_noise is None else create_depth_noise(args.depth_noise).to_dict(),
        ),
        (
            "execution_noise",
            None
            if args.execution_noise is None
            else ExecutionNoise().scaled(args.execution_noise).to_dict(),
        ),
    ):
        if value is not None:
            changes[field] = value
    if args.planner_param:
        params: dict = {}
        for name, key, value in args.planner_param:
            params.setdefault(name, {})[key] = value
        changes["planner_params"] = params
    if getattr(args, "contact_model", None) is not None:
        changes["planner_params"] = _with_contact_model(
            changes.get("planner_params", base.planner_params),
            args.contact_model,
            dict.fromkeys(planner_names + model_planners),
        )
    data = {**base.to_dict(), **changes}
    return EvaluationConfig.from_dict(data)


def _with_contact_model(params: dict, path: Path, names) -> dict:
    """``planner_params`` with the contact model of ``path`` (as its dict, so that config.json
    records the parameters themselves) given to every planner of ``names`` that takes one.

    Raises
    ------
    ConfigError
        The file is unreadable or holds unknown keys, or no planner of the run takes a contact
        model.
    """
    import inspect

    from planners.registry import get_spec
    from suctionkit.contact.model import load_contact_model
    from suctionkit.errors import ConfigError

    model = load_contact_model(path).to_dict()
    takers = [
        n for n in names if "contact_model" in inspect.signature(get_spec(n).load()).parameters
    ]
    if not takers:
        raise ConfigError(
            f"--contact-model: none of the run's planners {list(names)} takes a contact model "
            "(the known-model planners pc3d, spring_stretch, wrench_resistance and "
            "robust_wrench_resistance do)"
        )
    out = {k: dict(v) for k, v in params.items()}
    for n in takers:
        out.setdefault(n, {})["contact_model"] = model
    return out


def _skipped_files(config) -> list[tuple[str, str]]:
    """``[(file, reason)]`` of the mesh files the run's object folders could not load."""
    from suctionkit.objects import load_object_set
    from suctionkit.objects.folder import is_object_folder

    skipped = []
    for name in config.object_sets:
        if is_object_folder(name):
            skipped += load_object_set(name, repair=config.repair).skipped
    return skipped


def _resolve_planners(requested, protocols, saved):
    """``(novel planners, model planners)``; unknown names fail with a "did you mean"."""
    import planners
    from planners.registry import get_spec

    image = {"novel", "bin"}  # protocols whose planners plan from images
    if requested is None and saved is not None:
        return (
            saved.planners if image & set(protocols) else (),
            saved.model_planners if set(protocols) - image else (),
        )
    if requested is None:
        names = tuple(planners.available())
        model = tuple(n for n in names if get_spec(n).requires_model)
    else:
        for n in requested:
            get_spec(n)  # raises UnknownPlannerError naming close matches
        names = model = tuple(requested)
    return (
        names if image & set(protocols) else (),
        model if set(protocols) - image else (),
    )


def run(args: argparse.Namespace) -> int:
    from evaluation.report import format_bin_table, format_results_table, write_report
    from evaluation.runner import run_evaluation
    from suctionkit.errors import SuctionKitError

    if args.out is None:
        if args.resume:
            print("error: --resume needs --out DIR (the run to continue)", file=sys.stderr)
            return 2
        args.out = Path("results") / time.strftime("evaluate-%Y%m%d-%H%M%S", time.gmtime())
    try:
        config = resolve_config(args)
        start = time.perf_counter()
        from tqdm.contrib.logging import logging_redirect_tqdm

        with logging_redirect_tqdm():  # log lines above the progress bar, not through it
            records = run_evaluation(
                config,
                args.out,
                workers=args.workers,
                resume=args.resume,
                progress=not args.no_progress,
            )
        elapsed = time.perf_counter() - start
        skipped = _skipped_files(config)
        results = write_report(records, args.out, {**config.to_dict(), "skipped_objects": skipped})
    except KeyboardInterrupt:
        print(
            f"\ninterrupted; the finished trials are saved. Continue with:\n"
            f"  suctionkit evaluate --resume --out {args.out}",
            file=sys.stderr,
        )
        return 130
    except SuctionKitError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for protocol in config.protocols:
        print(f"\n{protocol} protocol")
        if protocol == "bin":
            print(format_bin_table(results))
        else:
            print(format_results_table(results, protocol))
    for file, reason in skipped:
        print(f"skipped {file}: {reason}", file=sys.stderr)
    print(
        f"\n{len(records)} trials in the run ({elapsed:.0f} s this time). "
        f"Report: {args.out / 'report.md'}, metrics: {args.out / 'results.json'}"
    )
    return 0
