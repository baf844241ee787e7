"""``suctionkit inspect``: open the browser inspector on an object or an evaluation run.

Examples
--------
::

    suctionkit inspect basic/box_cube                  # a bundled object
    suctionkit inspect path/to/part.obj --planner pc3d
    suctionkit inspect --run runs/eval                 # step through an evaluation's trials
    suctionkit inspect runs/eval#12                    # ... starting at trial 12
    suctionkit inspect --objects my_meshes mug         # an object of your own folder
    suctionkit inspect --bin --object-sets basic,typical --objects-per-bin 6 --seed 0
                                                       # a fresh heap: bin 0 of that bin run
    suctionkit inspect --bin --results runs/bin        # step through a bin run's picks
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading
from pathlib import Path

from suctionkit.errors import ConfigError, SuctionKitError

log = logging.getLogger(__name__)


def _names(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from evaluation.config import DEFAULT_OBJECT_SETS
    from suctionkit.cli.objectargs import add_objects_argument, add_repair_argument, positive_int

    parser.add_argument(
        "source",
        nargs="?",
        metavar="MESH_OR_SCENE",
        help="a mesh file (OBJ, STL, PLY, GLB, OFF), a bundled object ('basic/box_cube' or "
        "'box_cube'), or an evaluation run folder, optionally with '#TRIAL'; with --run, a "
        "trial index or an object name to start at",
    )
    add_objects_argument(parser, repeatable=False)
    add_repair_argument(parser)
    parser.add_argument("--planner", metavar="NAME", help="initial planner (see `planners`)")
    parser.add_argument("--port", type=int, default=8080, help="TCP port (default 8080)")
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="interface to bind (default 127.0.0.1: this machine only; 0.0.0.0 serves the network)",
    )
    parser.add_argument(
        "--run",
        "--results",
        dest="run",
        metavar="FOLDER",
        help="an evaluation run folder to step through (with --bin: a bin-protocol run)",
    )
    parser.add_argument(
        "--bin",
        action="store_true",
        help="a heap in a bin: with --run/--results the picks of a `suctionkit evaluate "
        "--protocol bin` run, else a fresh heap, bin 0 of such a run of --object-sets / "
        "--objects, --objects-per-bin and --seed",
    )
    parser.add_argument(
        "--object-sets",
        type=_names,
        default=None,
        metavar="A,B",
        help="with --bin: the object sets a fresh heap is drawn from (as `evaluate`; default "
        f"{','.join(DEFAULT_OBJECT_SETS)})",
    )
    parser.add_argument(
        "--objects-per-bin",
        type=positive_int,
        default=None,
        metavar="K",
        help="with --bin: objects dropped into a fresh heap (as `evaluate`; default 6)",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="camera, noise and planner seed (a fresh --bin heap: the seed of the bin run whose "
        "bin 0 it is; a run's heaps use the run's seed)",
    )
    parser.add_argument(
        "--cup-radius-mm", type=float, default=None, help="initial cup radius (default 7.5)"
    )


def _split_run(source: str | None, run: str | None) -> tuple[str | None, str | None]:
    """``(run folder, start)`` from the positional source and ``--run``."""
    if run is not None:
        return run, source
    if source is None:
        return None, None
    folder, sep, start = source.partition("#")
    path = Path(folder)
    if path.name == "trials.jsonl":
        path = path.parent
    if path.is_dir() and (path / "trials.jsonl").is_file():
        return str(path), (start if sep else None)
    return None, None


def _start_index(trials, start: str | None) -> int:
    """The trial to open first: an index into ``trials`` or the first trial of an object."""
    if start is None or start == "":
        return 0
    if start.isdigit():
        index = int(start)
        if not 0 <= index < len(trials):
            raise ConfigError(f"trial {index} is out of range: the run has {len(trials)} trials")
        return index
    for trial in trials:
        if start in (trial.object_name, f"{trial.object_set}/{trial.object_name}"):
            return trial.index
    names = sorted({t.object_name for t in trials})
    raise ConfigError(f"no trial of object {start!r} in the run; its objects are {names}")


def create_bin_inspector(args: argparse.Namespace):
    """The :class:`~suctionkit.inspector.heap_app.BinInspector` of ``inspect --bin``."""
    from suctionkit.inspector.heap_app import BinInspector
    from suctionkit.inspector.heaps import load_bin_run, sample_fresh_heap

    run, _ = _split_run(args.source, args.run)
    if run is None and args.source is not None:
        raise ConfigError(
            f"inspect --bin: {args.source!r} is not a run folder with trials.jsonl; give a bin "
            "run's folder (--results DIR) or nothing for a fresh heap"
        )
    common = dict(planner=args.planner, host=args.host, port=args.port, seed=args.seed)
    if run is not None:
        given = [
            "--" + option.replace("_", "-")
            for option in ("object_sets", "objects", "objects_per_bin")
            if getattr(args, option, None) is not None
        ]
        if given:
            raise ConfigError(
                f"inspect --bin --results {run!r}: {', '.join(given)} choose a fresh heap's "
                "objects; a run's heaps are its own"
            )
        bin_run = load_bin_run(run)
        log.info("bin run %s: %d picks by %s", run, len(bin_run.picks), bin_run.planners)
        return BinInspector(run=bin_run, **common)
    from evaluation.config import EvaluationConfig

    object_sets = args.object_sets
    if getattr(args, "objects", None):
        object_sets = (*(object_sets or ()), args.objects)
    changes = {"protocols": ("bin",), "seed": args.seed, "repair": getattr(args, "repair", "auto")}
    if object_sets is not None:
        changes["object_sets"] = object_sets
    if args.objects_per_bin is not None:
        changes["objects_per_bin"] = args.objects_per_bin
    config = EvaluationConfig(**changes)
    if args.planner is not None:
        import planners

        planners.get_spec(args.planner)  # an unknown name fails here, before the heap settles
    return BinInspector(sample_fresh_heap(config), **common)


def create_inspector(args: argparse.Namespace):
    """The :class:`~suctionkit.inspector.app.Inspector` that ``args`` ask for (serving)."""
    if getattr(args, "bin", False):
        return create_bin_inspector(args)
    for option in ("object_sets", "objects_per_bin"):
        if getattr(args, option, None) is not None:
            option = "--" + option.replace("_", "-")
            raise ConfigError(f"{option} chooses the objects of a heap; it needs --bin")
    from suctionkit.cup import SuctionCup
    from suctionkit.inspector.app import Inspector
    from suctionkit.inspector.sources import load_run, load_trial_object, resolve_object

    cup = SuctionCup()
    if args.cup_radius_mm is not None:
        cup = cup.replace(radius_m=float(args.cup_radius_mm) * 1e-3)
    common = dict(planner=args.planner, cup=cup, host=args.host, port=args.port, seed=args.seed)
    run, start = _split_run(args.source, args.run)
    if run is not None:
        config, trials = load_run(run)
        if all(t.protocol == "bin" for t in trials):
            log.info("%s is a bin-protocol run: opening the bin inspector", run)
            return create_bin_inspector(args)
        first = _start_index(trials, start)
        log.info("run %s: %d trials, starting at trial %d", run, len(trials), first)
        return Inspector(
            trials=trials,
            first_trial=first,
            load_object=load_trial_object,
            run_config=config,
            **common,
        )
    repair = getattr(args, "repair", "auto")
    if getattr(args, "objects", None):
        from suctionkit.objects import load_object_set

        folder = load_object_set(args.objects, repair=repair)
        name = args.source or folder.names[0]
        log.info("%s: %d objects; showing %s", args.objects, len(folder), name)
        return Inspector(folder.load(name), **common)
    if args.source is None:
        raise ConfigError(
            "give MESH_OR_SCENE (a mesh file, object name or run folder), --run, or --objects DIR"
        )
    return Inspector(resolve_object(args.source, repair=repair), **common)


def run(args: argparse.Namespace, stop: threading.Event | None = None) -> int:
    """Start the inspector, print its URL and serve until Ctrl-C (or until ``stop`` is set)."""
    try:
        inspector = create_inspector(args)
    except (SuctionKitError, ValueError, OSError) as exc:
        print(f"suctionkit inspect: error: {exc}", file=sys.stderr)
        return 2
    print(f"suctionkit inspector: {inspector.url}  (Ctrl-C to stop)", flush=True)
    stop = stop or threading.Event()
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        inspector.close()
    return 0
