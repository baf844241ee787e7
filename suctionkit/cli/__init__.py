"""The ``suctionkit`` command line.

Each subcommand lives in its own module under ``suctionkit.cli`` exposing
``add_arguments(parser)`` and ``run(args) -> int``; modules are imported only when their
subcommand runs, so ``suctionkit --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

# name -> (module, one-line help). Order is the order shown in --help.
COMMANDS = {
    "evaluate": ("suctionkit.cli.evaluate", "run simulated grasp trials and write a report"),
    "planners": ("suctionkit.cli.planners", "list the registered grasp planners"),
    "plan": ("suctionkit.cli.plan", "plan a suction grasp on a depth image"),
    "inspect": ("suctionkit.cli.inspect", "open the browser inspector (viser)"),
    "objects": ("suctionkit.cli.objects", "generate, list and show object sets"),
    "dataset": ("suctionkit.cli.dataset", "generate, describe and show Dex-Net 3.0 datasets"),
    "train": ("suctionkit.cli.train", "train a GQ-CNN on a tensor dataset"),
    "calibrate": (
        "suctionkit.cli.calibrate",
        "fit the contact model's parameters to executed grasps (highest AP)",
    ),
    "analyze": ("suctionkit.cli.analyze", "score a GQ-CNN checkpoint on a tensor dataset"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="suctionkit",
        description="suctionkit: robust suction grasps from depth images (Dex-Net 3.0).",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        # Arguments are added lazily in main() for the chosen command only.
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    # Find the subcommand, import only its module, and let it add its arguments.
    # -h is held back until the subcommand's own arguments exist, so its help lists them.
    head = [a for a in argv if a not in ("-h", "--help")]
    known, _ = parser.parse_known_args(head)
    if known.command is None and len(head) != len(argv):
        parser.print_help()
        return 0
    if known.command is None:
        parser.print_help()
        return 2
    module = importlib.import_module(COMMANDS[known.command][0])
    sub_parser = parser._subparsers._group_actions[0].choices[known.command]  # noqa: SLF001
    module.add_arguments(sub_parser)
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    return int(module.run(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
