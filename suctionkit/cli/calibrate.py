"""``suctionkit calibrate``: fit the contact model's parameters to executed grasps.

The paper's calibration step: for every grid point of the contact model (cone height, spring
stretch limit, vacuum force V, kappa, torque scaling, epsilon, friction mean, perturbation scale,
sideways acceleration, target mass, and J as a cost-accuracy trade; coordinate descent from the
paper's constants and from the judge's physical load) recompute the robust wrench resistance Q
of every executed grasp and keep the parameters whose Q ranks the outcomes best (average
precision). The trials are ``trials.jsonl`` files of ``suctionkit evaluate --protocol
known-random`` (or known-best) on VALIDATION objects, or a robot's log in the same schema
(docs/calibration.md). Test-set objects are refused. Writes ``calibration.json`` (best and
paper parameters with their AP, the whole grid, the trials used, the command) and
``calibration.png`` (AP over each parameter) to --out. Measured on the project's 2-core
machine: 1,345 trials of 90 objects, 181 grid points in 58 s (docs/calibration.md).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.description = __doc__
    parser.add_argument(
        "trials",
        nargs="+",
        type=Path,
        metavar="TRIALS",
        help="trials.jsonl files (or run folders holding one)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="DIR",
        help="folder for calibration.json and calibration.png",
    )
    parser.add_argument(
        "--heldout",
        type=float,
        default=1 / 3,
        metavar="F",
        help="fraction of each class's objects held out of the fit (default 1/3)",
    )
    parser.add_argument(
        "--passes",
        type=int,
        default=2,
        metavar="P",
        help="coordinate-descent passes over the parameters (default 2; stops "
        "early when a pass changes nothing)",
    )
    parser.add_argument(
        "--j-grid",
        metavar="J,J",
        help="the J values of the final sweep (default 5,10,20,40: evaluation.calibration.J_GRID)",
    )
    parser.add_argument(
        "--grid",
        choices=("default", "quick"),
        default="default",
        help="default: the full grid (evaluation.calibration.GRID); quick: two "
        "values per parameter and J in (5, 10), for smoke tests",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="S",
        help="seed of the held-out split and of the perturbation draws",
    )


def _portable(path: Path) -> str:
    """A path relative to the working directory when inside it, else its last two parts (no
    machine paths in calibration.json)."""
    path = Path(path)
    for here, there in (
        (Path.cwd(), Path(os.path.abspath(path))),
        (Path.cwd().resolve(), path.resolve()),
    ):
        try:  # as given first: a symlink inside the working directory keeps its own name
            return there.relative_to(here).as_posix()
        except ValueError:
            continue
    return Path(*path.resolve().parts[-2:]).as_posix()


def _quick_grid() -> tuple[dict, tuple]:
    from evaluation.calibration import GRID, PAPER

    grid = {}
    for name, values in GRID.items():
        other = next(v for v in values if v != PAPER[name])
        grid[name] = (PAPER[name], other)
    return grid, (5, 10)


def run(args: argparse.Namespace) -> int:
    from evaluation.calibration import (
        FORMAT,
        GRID,
        J_GRID,
        load_calibration_trials,
        plot_calibration,
        run_calibration,
        split_objects,
        write_json_atomic,
    )
    from suctionkit.errors import SuctionKitError

    files = [p / "trials.jsonl" if p.is_dir() else p for p in args.trials]
    for f in files:
        if not f.is_file():
            print(f"error: {f}: no such trials file", file=sys.stderr)
            return 2
    start = time.perf_counter()
    try:
        trials, models, file_info = load_calibration_trials(files)
        heldout = split_objects(trials, args.heldout, args.seed)
        grid, j_grid = _quick_grid() if args.grid == "quick" else (GRID, J_GRID)
        if args.j_grid:
            j_grid = _parse_j_grid(args.j_grid)
        print(
            f"{len(trials)} executed grasps ({int(trials.success.sum())} successes) on "
            f"{len(trials.objects)} objects: {int((~heldout).sum())} fitting, "
            f"{int(heldout.sum())} held out",
            file=sys.stderr,
        )

        def progress(entry) -> None:
            name = entry["varied"]
            start = ("paper constants", "physical start")[min(entry.get("start", 0), 1)]
            label = f"{name}={entry['parameters'][name]}" if name else start
            print(
                f"  {label}: fit AP {entry['fit']['ap']:.3f}, "
                f"held-out AP {entry['heldout']['ap'] or 0:.3f}, {entry['seconds']:.1f} s",
                file=sys.stderr,
            )

        result = run_calibration(
            trials, models, heldout, grid, j_grid, args.passes, args.seed, progress
        )
    except SuctionKitError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    elapsed = time.perf_counter() - start
    command = (
        ["suctionkit", "calibrate"]
        + [_portable(a) if Path(a).exists() else a for a in sys.argv[2:]]
        if sys.argv[1:2] == ["calibrate"]
        else ["suctionkit", "calibrate", "..."]
    )
    for info in file_info:
        info["path"] = _portable(info["path"])
    objects = [
        {
            "set": _portable(o["set"]) if Path(o["set"]).exists() else o["set"],
            "name": o["name"],
            "class": o["class"],
            "heldout": bool(h),
            "trials": int((trials.object_index == i).sum()),
            "successes": int(trials.success[trials.object_index == i].sum()),
        }
        for i, (o, h) in enumerate(zip(trials.objects, heldout, strict=True))
    ]
    improved = (result["best"]["heldout"]["ap"] or 0.0) > (result["paper"]["heldout"]["ap"] or 0.0)
    out = {
        "format": FORMAT,
        "command": shlex.join(command),
        "trials": {
            "files": file_info,
            "count": len(trials),
            "successes": int(trials.success.sum()),
            "objects": objects,
        },
        **result,
        "heldout_improved": bool(improved),
        "elapsed_s": elapsed,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(args.out / "calibration.json", out)
    plot_calibration(result, args.out / "calibration.png")
    best, paper = result["best"], result["paper"]

    def fmt(s):
        ap = "n/a" if s["ap"] is None else f"{s['ap']:.3f}"
        rho = "n/a" if s["spearman"] is None else f"{s['spearman']:.3f}"
        return f"AP {ap}, Spearman {rho} ({s['trials']} trials)"

    print(f"grid: {len(result['grid'])} points in {elapsed:.0f} s")
    print(f"paper:      {paper['parameters']}")
    print(f"  fitting objects:  {fmt(paper['fit'])}")
    print(f"  held-out objects: {fmt(paper['heldout'])}")
    print(f"calibrated: {best['parameters']}")
    print(f"  fitting objects:  {fmt(best['fit'])}")
    print(f"  held-out objects: {fmt(best['heldout'])}")
    print(f"  {best['seconds_per_grasp'] * 1e3:.2f} ms per grasp")
    for name, ref in result["reference"].items():
        print(f"recorded {name}: fitting {fmt(ref['fit'])}; held-out {fmt(ref['heldout'])}")
    print(
        "the calibrated model "
        + ("beats" if improved else "does not beat")
        + " the paper constants on the held-out objects"
    )
    print(f"wrote {args.out / 'calibration.json'} and {args.out / 'calibration.png'}")
    return 0


def _parse_j_grid(text: str) -> tuple[int, ...]:
    """``"5,10,40"`` to ``(5, 10, 40)``; refuses anything but positive integers."""
    from suctionkit.errors import ConfigError

    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        values = ()
    if not values or min(values) < 1:
        raise ConfigError(f"--j-grid {text!r}: give positive integers separated by commas")
    return values
