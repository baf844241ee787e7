"""The bin inspector: a heap in its bin, its segments, a planner's candidates on every object,
and the picks of a bin run one after another.

:class:`BinInspector` is a thin front over a ``viser.ViserServer``, like
:class:`~suctionkit.inspector.app.Inspector`; the heaps come from
:mod:`suctionkit.inspector.heaps` (rebuilt with the bin protocol's own functions) and the
candidates from :func:`~suctionkit.inspector.app.compute_candidates`. It shows the bin's walls,
the objects' meshes, the point cloud of the planner's image coloured by segment (grey: not an
object pixel), the candidates as arrows coloured by quality from red (0) to green (1) and the
chosen grasp in blue, with the depth image and the segmentation beside.

Two modes:

- a fresh heap (``view``): bin 0 of a bin run of the given config, before its first pick; the
  planner dropdown re-plans on it;
- a bin run (``run``): dropdowns choose the planner and the bin, a slider and buttons step through
  the bin's picks; each shows the heap the pick started from, the image the planner saw, the
  planner's candidates re-planned with the pick's own randomness, the executed grasp and its
  outcome.

Examples
--------
>>> from suctionkit.inspector.heaps import load_bin_run
>>> inspector = BinInspector(run=load_bin_run("results/bin"), port=0)   # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import io
import logging
import threading

import numpy as np

from suctionkit.errors import ConfigError, require
from suctionkit.geometry import invert_transform, transform_points
from suctionkit.heap import compute_bin_walls
from suctionkit.inspector import drawing
from suctionkit.inspector.app import (
    DEFAULT_ARROWS_SHOWN,
    DEFAULT_PLANNER,
    MAX_ARROWS_SHOWN,
    OBJECT_RGB,
    _fmt,
    _wxyz,
    add_show_checkboxes,
    apply_visibility,
    compute_candidates,
    create_server,
    draw_plan,
    frame_camera,
    remove_node,
)

log = logging.getLogger(__name__)

PICKED_RGB = (240, 150, 60)
"""Mesh colour of the object the cup touched in the shown pick."""
WALL_RGB = (120, 125, 135)
ARROW_LENGTH_M = 0.03
VIEW_DIRECTION = (0.45, -0.75, 1.3)
"""Default viewing direction onto the bin (mostly from above, like the bin camera)."""
VIEW_DISTANCE_M = 0.62


class BinInspector:
    """A viser server showing a heap, its segments and a planner's candidates on every object.

    Parameters
    ----------
    view : HeapView, optional
        A fresh heap (:func:`~suctionkit.inspector.heaps.sample_fresh_heap`); any registered
        planner can be chosen.
    run : BinRun, optional
        A bin run (:func:`~suctionkit.inspector.heaps.load_bin_run`) to step through; exactly
        one of ``view`` and ``run``.
    planner : str, optional
        Initial planner: for a fresh heap any registered one (default
        :data:`~suctionkit.inspector.app.DEFAULT_PLANNER`), for a run one of its planners
        (default its first).
    planner_params : dict, optional
        ``{planner: hyperparameters}`` for a fresh heap (a run uses its own).
    host, port : str, int
        As :class:`~suctionkit.inspector.app.Inspector`.
    seed : int
        Planner randomness of a fresh heap's plans.

    Attributes
    ----------
    server : viser.ViserServer
    view : HeapView
        The heap shown.
    pick : BinPick or None
        The run's pick shown (None for a fresh heap).
    candidates : CandidateSet
    gui_visible : dict
        The "Show" checkboxes by scene node (``"/cloud"``, ``"/heap"``, ``"/candidates"``,
        ``"/camera"``).
    """

    def __init__(
        self,
        view=None,
        *,
        run=None,
        planner: str | None = None,
        planner_params: dict | None = None,
        host: str = "127.0.0.1",
        port: int = 8080,
        seed: int = 0,
    ) -> None:
        import planners

        viser = require("viser", "inspect")
        if (view is None) == (run is None):
            raise ConfigError("BinInspector needs exactly one of view (a fresh heap) and run")
        if run is not None:
            names = run.planners
            planner = names[0] if planner is None else planner
            if planner not in names:
                raise ConfigError(
                    f"--planner {planner!r}: the run {str(run.folder)!r} has no picks by it; "
                    f"its planners are {names}"
                )
        else:
            names = list(planners.available())
            if planner is None:
                planner = DEFAULT_PLANNER if DEFAULT_PLANNER in names else names[0]
            if planner not in names:
                raise ConfigError(f"--planner {planner!r} is not registered; available: {names}")
        self._lock = threading.RLock()
        self._rng = np.random.default_rng(seed)
        self._run = run
        self._planner_names = names
        self._planner_params = dict(planner_params or {})
        self.view = view
        self.pick = None
        self._object_handles: list = []
        self.candidates = None
        self.server = create_server(viser, host, port)
        try:
            self._build_gui(planner)
            with self._lock:
                if run is not None:
                    self._show_bin()
                else:
                    self._draw_heap()
                    self._replan()
            frame_camera(self.server, (0.0, 0.0, 0.03), VIEW_DISTANCE_M, VIEW_DIRECTION)
        except BaseException:
            self.close()
            raise
        log.info("bin inspector serving on %s", self.url)

    # ---------------------------------------------------------------------------- public API
    @property
    def url(self) -> str:
        host = self.server.get_host()
        host = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{host}:{self.server.get_port()}"

    @property
    def picks(self) -> list:
        """The picks of the selected planner and bin (empty for a fresh heap)."""
        if self._run is None:
            return []
        return self._run.picks_of(str(self.gui_planner.value), int(self.gui_bin.value))

    def show_pick(self, k: int) -> None:
        """Show pick ``k`` of the selected planner and bin, as the slider does."""
        with self._lock:
            k = int(np.clip(k, 0, max(len(self.picks) - 1, 0)))
            if int(self.gui_pick.value) == k:
                self._show_pick()
            else:
                self.gui_pick.value = k  # fires the slider's callback

    def close(self) -> None:
        """Stop the server."""
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()

    # ---------------------------------------------------------------------------- GUI
    def _build_gui(self, planner: str) -> None:
        gui = self.server.gui
        with gui.add_folder("Heap"):
            self.gui_scene_text = gui.add_markdown("")
        with gui.add_folder("Planner"):
            self.gui_planner = gui.add_dropdown(
                "planner", self._planner_names, initial_value=planner
            )
            if self._run is not None:
                bins = [str(b) for b in self._run.bins(planner)]
                self.gui_bin = gui.add_dropdown("bin", bins, initial_value=bins[0])
                self.gui_pick = gui.add_slider("pick", min=0, max=1, step=1, initial_value=0)
                self.gui_previous = gui.add_button("previous pick")
                self.gui_next = gui.add_button("next pick")
                self.gui_pick_text = gui.add_markdown("")
                self.gui_planner.on_update(lambda _: self._locked(self._on_planner))
                self.gui_bin.on_update(lambda _: self._locked(self._show_bin))
                self.gui_pick.on_update(lambda _: self._locked(self._show_pick))
                self.gui_previous.on_click(lambda _: self.show_pick(int(self.gui_pick.value) - 1))
                self.gui_next.on_click(lambda _: self.show_pick(int(self.gui_pick.value) + 1))
            else:
                self.gui_planner.on_update(lambda _: self._locked(self._replan))
            self.gui_shown = gui.add_slider(
                "arrows shown", min=1, max=MAX_ARROWS_SHOWN, step=1,
                initial_value=DEFAULT_ARROWS_SHOWN, hint="draw this many of the best candidates",
            )  # fmt: skip
            self.gui_plan_text = gui.add_markdown("")
            self.gui_shown.on_update(lambda _: self._locked(self._draw_candidates))
        with gui.add_folder("Depth image (planner input)"):
            self.gui_depth = gui.add_image(np.zeros((48, 64, 3), np.uint8), format="jpeg")
        with gui.add_folder("Segments"):
            self.gui_segments = gui.add_image(np.zeros((48, 64, 3), np.uint8), format="png")
        with gui.add_folder("Show", expand_by_default=False):
            self.gui_visible = add_show_checkboxes(
                gui,
                self.server,
                (
                    ("point cloud", "/cloud"),
                    ("object meshes", "/heap"),
                    ("candidates", "/candidates"),
                    ("camera", "/camera"),
                ),
            )

    def _locked(self, fn, *args) -> None:
        with self._lock:
            fn(*args)

    def _remove(self, name: str) -> None:
        remove_node(self.server, name)

    # ---------------------------------------------------------------------------- updates
    def _on_planner(self) -> None:
        """Another planner of the run: its bins, starting at its first."""
        bins = [str(b) for b in self._run.bins(str(self.gui_planner.value))]
        current = str(self.gui_bin.value)
        self.gui_bin.options = bins
        if current in bins:
            self._show_bin()
        else:
            self.gui_bin.value = bins[0]  # fires _show_bin

    def _show_bin(self) -> None:
        n = len(self.picks)
        self.gui_pick.max = max(n - 1, 1)
        self.gui_pick.disabled = n <= 1
        self.show_pick(0)

    def _show_pick(self) -> None:
        picks = self.picks
        k = int(np.clip(int(self.gui_pick.value), 0, len(picks) - 1))
        pick = picks[k]
        self.pick = pick
        self.view = self._run.create_view(pick)
        self.gui_pick_text.content = f"{k + 1} of {len(picks)} picks.\n\n" + pick.summary_markdown()
        self.gui_previous.disabled = k == 0
        self.gui_next.disabled = k == len(picks) - 1
        self._draw_heap()
        self._replan()

    def _replan(self) -> None:
        """Plan on the heap: a run's pick with its planner's own randomness and the executed
        grasp marked chosen, a fresh heap with the inspector's."""
        planner = str(self.gui_planner.value)
        if self.pick is not None:
            params = dict(self._run.config.planner_params.get(planner, {}))
            rng = self._run.plan_rng(self.pick)
            recorded = self.pick.grasp
            recorded = recorded if len(recorded) else None
        else:
            params = dict(self._planner_params.get(planner, {}))
            rng, recorded = self._rng, None
        self.candidates = compute_candidates(self.view, planner, rng, params, recorded)
        self._draw_candidates()

    # ---------------------------------------------------------------------------- drawing
    def _draw_heap(self) -> None:
        v, scene = self.view, self.server.scene
        walls = compute_bin_walls(v.bin)
        scene.add_grid(
            "/table", width=0.6, height=0.5, cell_size=0.01, section_size=0.05,
            plane_color=(238, 238, 238), plane_opacity=1.0, position=(0.0, 0.0, -2e-4),
        )  # fmt: skip
        for i, (lo, hi) in enumerate(walls):
            scene.add_box(
                f"/bin/wall_{i}", color=WALL_RGB, dimensions=tuple(hi - lo),
                position=tuple((lo + hi) / 2), opacity=0.6, cast_shadow=False,
            )  # fmt: skip
        for handle in self._object_handles:
            handle.remove()
        self._object_handles = []
        self.server.scene.add_frame("/heap", show_axes=False)
        picked = None if self.pick is None else self.pick.record.get("picked_object")
        T_picked = None if self.pick is None else self.pick.record.get("T_world_object")
        for i, (obj, T) in enumerate(zip(v.objects, v.T_world_objects)):
            is_picked = (
                T_picked is not None
                and v.object_names[i] == picked
                and np.allclose(T, T_picked, atol=1e-9)
            )
            handle = scene.add_mesh_simple(
                f"/heap/object_{i}", transform_points(T, obj.vertices), obj.faces,
                color=PICKED_RGB if is_picked else OBJECT_RGB,
            )  # fmt: skip
            self._object_handles.append(handle)
        colors = drawing.compute_segment_colors(v.cloud_segments)
        scene.add_point_cloud(
            "/cloud", v.cloud_world.astype(np.float32), colors=colors, point_size=0.0009,
            point_shape="circle", precision="float32",
        )  # fmt: skip
        K = v.depth.intrinsics
        T_wc = v.T_world_camera
        scene.add_camera_frustum(
            "/camera", fov=2.0 * float(np.arctan2(K.height / 2.0, K.fy)), aspect=K.width / K.height,
            scale=0.05, color=(90, 90, 90), wxyz=_wxyz(T_wc[:3, :3]), position=T_wc[:3, 3],
        )  # fmt: skip
        self.gui_depth.image = drawing.colorize_depth(v.depth.depth_m)
        self.gui_segments.image = drawing.compute_segment_colors(v.segments)
        names = ", ".join(f"`{n}`" for n in v.object_names) or "none"
        self.gui_scene_text.content = (
            f"`{v.name}`, pick {v.pick}: {len(v.objects)} objects in the bin ({names}); the "
            f"planners' segmentation finds {int(v.segments.max())} segments (cloud coloured per "
            "segment, grey: floor and walls)."
            + ("" if picked is None else f" Orange: `{picked}`, the object the cup touched.")
        )
        self._apply_visibility()

    def _draw_candidates(self) -> None:
        c = self.candidates
        if c is None:
            return
        g, length = c.grasps, ARROW_LENGTH_M
        num_shown = draw_plan(
            self.server, c, self.gui_shown.value, length, (0.02, 0.07, 0.2),
            2.0 * length, (0.04, 0.1, 0.2), 0.5 * length, self.pick,
        )  # fmt: skip
        self._apply_visibility()
        if c.error:
            text = f"`{c.planner}` failed: `{c.error}`"
        else:
            q = g.qualities[c.chosen] if c.chosen >= 0 else np.nan
            what = "executed" if c.recorded else "chosen"
            best = "no grasp chosen" if c.chosen < 0 else f"{what} grasp quality {_fmt(q)}"
            on = len(np.unique(self.segments_of(g.points[g.valid]))) if len(g) else 0
            text = f"`{c.planner}`: {len(c)} candidates on {on} segments, {best}."
        self.gui_plan_text.content = (
            f"{text}\n\nArrows (best {num_shown} of {len(c)}): quality red (0) to green (1); "
            "the blue one is the " + ("executed" if c.recorded else "chosen") + " grasp."
        )

    def segments_of(self, points_world: np.ndarray) -> np.ndarray:
        """(M,) int32: the segments under those of ``points_world`` that project onto one in
        the view's image (points off every segment are left out)."""
        v = self.view
        px = v.depth.intrinsics.project(
            transform_points(invert_transform(v.T_world_camera), points_world)
        )
        uv = np.rint(px).astype(np.int64)
        h, w = v.segments.shape
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        labels = np.zeros(len(uv), dtype=np.int32)
        labels[inside] = v.segments[uv[inside, 1], uv[inside, 0]]
        return labels[labels > 0]

    def _apply_visibility(self) -> None:
        apply_visibility(self.server, self.gui_visible)
