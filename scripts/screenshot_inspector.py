"""Screenshot the browser inspector on a bundled object, cup springs in view: docs/inspector.png.

The default scene is a planner's chosen grasp that fails: the centroid planner, on the noisy
cloud of the toy car, picks a point on the roof's edge; the cup folds over it and the springs
beyond the 10 % limit show red.

Starts an :class:`~suctionkit.inspector.app.Inspector` on a free local port, selects the
planner's chosen grasp, points the camera at it, and photographs the page with Debian's headless
Chromium (``/usr/bin/chromium``; nothing is downloaded)::

    python scripts/screenshot_inspector.py
    python scripts/screenshot_inspector.py --object typical/soap_bar --planner planarity_centroid
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

log = logging.getLogger("screenshot_inspector")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="typical/toy_car", help="bundled object or mesh file")
    parser.add_argument("--planner", default="centroid")
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--rank", type=int, default=None, help="candidate rank (default: chosen)")
    parser.add_argument(
        "--distance-radii", type=float, default=13.0, help="camera distance in cup radii"
    )
    parser.add_argument("--arrows", type=int, default=10, help="candidate arrows shown")
    parser.add_argument("--width", type=int, default=1400)
    parser.add_argument("--height", type=int, default=1000)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "inspector.png")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")

    from suctionkit.inspector.app import Inspector
    from suctionkit.inspector.screenshot import (
        dismiss_notifications,
        open_page,
        wait_for_stable_canvas,
    )
    from suctionkit.inspector.sources import resolve_object

    inspector = Inspector(resolve_object(args.object), planner=args.planner, port=0, seed=args.seed)
    try:
        inspector.gui_shown.value = args.arrows
        if args.rank is not None:
            inspector.select(args.rank)
        inspector.zoom_to_selected(args.distance_radii * inspector.cup.radius_m)
        with open_page(inspector.url, args.width, args.height, timeout_s=60) as page:
            wait_for_stable_canvas(page, timeout_s=60)
            dismiss_notifications(page)
            wait_for_stable_canvas(page, timeout_s=10)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(args.out))
        c = inspector.candidates
        seal = inspector.seal
        log.info(
            "%s with %s: %d candidates, selected rank %d (quality %.3f), seal %s, max stretch %.3f",
            inspector.scene.obj.name,
            c.planner,
            len(c),
            inspector.rank,
            float(c.grasps.qualities[inspector.selected]),
            seal.reason_names[0],
            float(seal.max_stretch[0]),
        )
        print(f"wrote {args.out}")
    finally:
        inspector.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
