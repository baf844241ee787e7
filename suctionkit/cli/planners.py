"""``suctionkit planners``: list the registered grasp planners, one line each."""

from __future__ import annotations

import json


def add_arguments(parser) -> None:
    parser.add_argument(
        "--json", action="store_true", help="print {name: {description, requires_model}} as JSON"
    )


def run(args) -> int:
    import planners

    names = planners.available()
    specs = planners.registry.specs()
    if args.json:
        out = {
            name: {
                "description": desc,
                "requires_model": specs[name].requires_model,
                "source": specs[name].source,
            }
            for name, desc in names.items()
        }
        print(json.dumps(out, indent=2))
        return 0
    width = max((len(n) for n in names), default=0)
    for name, desc in names.items():
        print(f"{name:<{width}}  {desc}")
    return 0
