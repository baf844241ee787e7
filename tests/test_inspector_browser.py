"""End to end in a real browser: the inspector served by viser, driven by headless Chromium.

Skipped only where Debian's ``/usr/bin/chromium`` is missing; Playwright never downloads one.
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from suctionkit.inspector.screenshot import CHROMIUM

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"no browser at {CHROMIUM}"),
]


@pytest.fixture(scope="module")
def inspector():
    """An inspector on a free port, started in a background thread."""
    from suctionkit.inspector.app import Inspector
    from suctionkit.mesh import create_box

    box = create_box((0.08, 0.06, 0.04), mass_kg=0.2)
    started: dict = {}

    def start():
        try:
            started["inspector"] = Inspector(box, planner="planarity_centroid", port=0, seed=1)
        except BaseException as exc:  # re-raised in the test thread
            started["error"] = exc

    thread = threading.Thread(target=start, daemon=True)
    thread.start()
    thread.join(timeout=60)
    if "error" in started:
        raise started["error"]
    inspector = started["inspector"]
    yield inspector
    inspector.close()


def test_page_draws_the_scene_and_a_cup_radius_change_redraws_the_springs(inspector):
    from suctionkit.inspector.screenshot import (
        count_changed_pixels,
        count_foreground_pixels,
        open_page,
        wait_for_canvas_change,
        wait_for_stable_canvas,
    )

    assert inspector.url.startswith("http://127.0.0.1:")
    assert inspector.selected >= 0 and len(inspector.candidates) > 0
    with open_page(inspector.url, width_px=800, height_px=600) as page:
        # The whole scene: object, table, cloud and candidate arrows fill part of the canvas.
        scene = wait_for_stable_canvas(page)
        colors = len(np.unique(scene.reshape(-1, 3), axis=0))
        foreground = count_foreground_pixels(scene)
        assert scene.shape[:2] == (600, 800)
        assert colors > 200, colors
        assert foreground > 0.02 * scene.shape[0] * scene.shape[1], foreground

        # Close in on the selected grasp so that the cup fills the view, then widen the cup.
        inspector.zoom_to_selected()
        zoomed = wait_for_canvas_change(page, scene)
        assert count_changed_pixels(scene, zoomed) > 1000
        zoomed = wait_for_stable_canvas(page, timeout_s=30)

        springs = inspector.server.scene.get_handle_by_name("/selected/springs")
        before_points = np.array(springs.points)
        before_text = inspector.gui_seal_text.content
        inspector.gui_radius.value = 14.0  # the slider's Python handle, as a user would drag it

        after_springs = inspector.server.scene.get_handle_by_name("/selected/springs")
        after_points = np.array(after_springs.points)
        assert inspector.cup.radius_m == pytest.approx(0.014)
        assert "cup radius 14.0 mm" in inspector.gui_seal_text.content
        assert inspector.gui_seal_text.content != before_text
        # Server side: the rim (the first n (k + 1) segments) widened to the new radius.
        cup = inspector.cup
        num_rim = cup.num_vertices * (cup.num_spring_samples + 1)

        def rim_radius(points):
            rim = points[:num_rim, 0]
            return np.linalg.norm(rim - rim.mean(axis=0), axis=1).mean()

        assert rim_radius(before_points) < 0.009 < 0.012 < rim_radius(after_points)
        # Browser side: the canvas shows it.
        widened = wait_for_canvas_change(page, zoomed, timeout_s=30)
        assert count_changed_pixels(zoomed, widened) > 200


@pytest.fixture(scope="module")
def bin_inspector(tmp_path_factory):
    """``suctionkit inspect --bin --results RUN`` on a tiny bin run of three boxes."""
    pytest.importorskip("pybullet")
    import argparse

    import trimesh

    from evaluation.config import EvaluationConfig
    from evaluation.runner import run_evaluation
    from suctionkit.cli import inspect as cli

    root = tmp_path_factory.mktemp("bin")
    folder = root / "objects" / "basic"
    folder.mkdir(parents=True)
    for name, extents in (("small", (0.04, 0.03, 0.03)), ("flat", (0.06, 0.05, 0.02)),
                          ("cube", (0.04, 0.04, 0.04))):  # fmt: skip
        trimesh.creation.box(extents=extents).export(folder / f"{name}.stl")
    config = EvaluationConfig(
        protocols=("bin",), object_sets=(str(root / "objects"),),
        planners=("planarity_centroid",), bins=1, objects_per_bin=3, max_consecutive_failures=2,
    )  # fmt: skip
    run_evaluation(config, root / "run")
    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    inspector = cli.create_inspector(
        parser.parse_args(["--bin", "--results", str(root / "run"), "--port", "0"])
    )
    yield inspector
    inspector.close()


def test_bin_page_draws_the_heap_and_the_next_pick_redraws_it(bin_inspector):
    from suctionkit.inspector.screenshot import (
        count_changed_pixels,
        count_foreground_pixels,
        open_page,
        wait_for_canvas_change,
        wait_for_stable_canvas,
    )

    inspector = bin_inspector
    assert inspector.pick.pick == 0 and len(inspector.view.objects) == 3
    assert len(inspector.candidates) > 0
    with open_page(inspector.url, width_px=800, height_px=600) as page:
        scene = wait_for_stable_canvas(page)
        assert count_foreground_pixels(scene) > 0.02 * scene.shape[0] * scene.shape[1]
        assert len(np.unique(scene.reshape(-1, 3), axis=0)) > 200
        # The heap's meshes are on the page: hiding them changes the canvas.
        inspector.gui_visible["/heap"].value = False
        hidden = wait_for_canvas_change(page, scene)
        assert count_changed_pixels(scene, hidden) > 500
        inspector.gui_visible["/heap"].value = True
        shown = wait_for_canvas_change(page, hidden)
        assert count_changed_pixels(hidden, shown) > 500
        shown = wait_for_stable_canvas(page)
        # The next pick: another heap (or the same one, seen by another camera).
        inspector.gui_next.value = True
        assert inspector.pick.pick == 1
        after = wait_for_canvas_change(page, shown)
        assert count_changed_pixels(shown, after) > 200
