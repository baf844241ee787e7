"""Screenshot the bin inspector on a heap with a planner's candidates: docs/heap_candidates.png.

The heap is bin 0 of the bin protocol's run of the README (``suctionkit evaluate --protocol bin
--object-sets basic,typical --objects-per-bin 6``, seed 0; the heap of ``docs/heap.png``), as
``suctionkit inspect --bin --object-sets basic,typical --objects-per-bin 6 --seed 0`` shows it:
the objects' meshes in the bin, the point cloud of the planner's image coloured by segment, and
the planner's candidates on every object as arrows coloured by quality (red 0 to green 1), the
chosen one in blue. Photographed with Debian's headless Chromium (``/usr/bin/chromium``;
nothing is downloaded)::

    python scripts/screenshot_heap.py
    python scripts/screenshot_heap.py --planner fc_gqcnn --out /tmp/heap_fc.png
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

log = logging.getLogger("screenshot_heap")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planner", default="planarity_centroid")
    parser.add_argument("--object-sets", default="basic,typical")
    parser.add_argument("--objects-per-bin", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--arrows", type=int, default=200, help="candidate arrows shown")
    parser.add_argument("--distance", type=float, default=0.58, help="view distance in metres")
    parser.add_argument(
        "--offset", type=float, default=0.08, help="look this far right of the bin centre (m)"
    )
    parser.add_argument("--width", type=int, default=1400)
    parser.add_argument("--height", type=int, default=950)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "heap_candidates.png")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")

    from evaluation.config import EvaluationConfig
    from suctionkit.inspector.app import frame_camera
    from suctionkit.inspector.heap_app import VIEW_DIRECTION, BinInspector
    from suctionkit.inspector.heaps import sample_fresh_heap
    from suctionkit.inspector.screenshot import (
        dismiss_notifications,
        open_page,
        wait_for_stable_canvas,
    )

    config = EvaluationConfig(
        protocols=("bin",), object_sets=tuple(args.object_sets.split(",")),
        objects_per_bin=args.objects_per_bin, seed=args.seed,
    )  # fmt: skip
    inspector = BinInspector(sample_fresh_heap(config), planner=args.planner, port=0)
    try:
        inspector.gui_shown.value = args.arrows
        inspector.gui_visible["/camera"].value = False  # the frustum sits outside this close view
        # Look a little to the screen's right of the bin centre, so that the GUI panel on the
        # right covers floor rather than the bin.
        right = np.cross(-np.asarray(VIEW_DIRECTION, float), (0.0, 0.0, 1.0))
        look_at = np.array([0.0, 0.0, 0.02]) + args.offset * right / np.linalg.norm(right)
        frame_camera(inspector.server, look_at, args.distance, VIEW_DIRECTION)
        with open_page(inspector.url, args.width, args.height, timeout_s=60) as page:
            wait_for_stable_canvas(page, timeout_s=60)
            toasts = page.locator(".mantine-Notification-root")
            for _ in range(20):  # viser's toast may arrive after the scene
                dismiss_notifications(page)
                page.wait_for_timeout(500)
                if toasts.count() == 0:
                    break
            log.info("notifications left: %d", toasts.count())
            wait_for_stable_canvas(page, timeout_s=10)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(args.out))
        c, view = inspector.candidates, inspector.view
        q = c.grasps.qualities
        log.info("chosen grasp at %s", np.round(c.grasps.points[c.chosen], 3).tolist())
        log.info(
            "%s: %s; %d segments; %s: %d candidates on %d segments, quality %.3f-%.3f, chosen %.3f",
            view.name,
            ", ".join(view.object_names),
            int(view.segments.max()),
            c.planner,
            len(c),
            len(np.unique(inspector.segments_of(c.grasps.points[c.grasps.valid]))),
            float(np.nanmin(q)),
            float(np.nanmax(q)),
            float(q[c.chosen]),
        )
        print(f"wrote {args.out}")
    finally:
        inspector.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
