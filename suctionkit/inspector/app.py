"""The browser inspector: one object on a table, what the camera saw, and why a grasp seals.

:class:`Inspector` is a thin front over a ``viser.ViserServer``. It places an object in a
stable pose on the table, renders the noisy depth image a planner sees (with
``suctionkit.sensor.sample_depth_image``, the function the evaluation's trials use, so it is
the image the planners get in a trial), asks a planner for
scored candidates and draws them as arrows coloured by quality. At the selected candidate it
seats the cup with the contact model and draws its perimeter, flexion and cone springs coloured
by stretch, with a text panel saying why the cup seals or not. The geometry to draw comes from
:mod:`suctionkit.inspector.drawing`; this module only wires it to the scene and the GUI.

With trials from an evaluation run, each trial's scene is rebuilt from its recorded seed, so the
depth image and the planner's candidates are the ones of the trial itself.

Examples
--------
>>> from suctionkit.mesh import create_box
>>> inspector = Inspector(create_box(), port=0)        # doctest: +SKIP
>>> inspector.url                                       # doctest: +SKIP
'http://127.0.0.1:41237'
"""

from __future__ import annotations

import contextlib
import copy
import io
import logging
import threading
from dataclasses import dataclass, replace

import numpy as np

from suctionkit.cup import SuctionCup
from suctionkit.errors import ConfigError, require
from suctionkit.geometry import invert_transform, transform_points
from suctionkit.grasp import SuctionGrasps
from suctionkit.inspector import drawing
from suctionkit.inspector.sources import TrialRecord

log = logging.getLogger(__name__)

CUP_RADIUS_RANGE_M = (0.003, 0.02)
"""Range of the cup radius slider."""
CUP_RADIUS_STEP_M = 0.0005
OBJECT_RGB = (205, 190, 165)
CLOUD_OBJECT_RGB = (40, 110, 200)
CLOUD_TABLE_RGB = (150, 160, 175)
CHOSEN_RGB = (30, 110, 255)
APEX_RGB = (240, 120, 20)
CONTACT_RGB = (20, 20, 20)
TABLE_CLOUD_STRIDE_PX = 4
"""Table pixels of the point cloud are drawn on a grid of this stride (object pixels all)."""
MIN_TABLE_HALF_WIDTH_M = 0.12
DEFAULT_ARROWS_SHOWN = 40
"""Candidate arrows drawn at first (the best ones); the "arrows shown" slider changes it."""
MAX_ARROWS_SHOWN = 500
DEFAULT_PLANNER = "planarity_centroid"
"""The planner shown first when none is named (the paper's best point-cloud heuristic)."""


@dataclass(frozen=True, eq=False)
class InspectorScene:
    """One placement of an object and what the camera saw of it (world frame).

    Attributes
    ----------
    obj : ObjectModel
    T_world_object : (4, 4) float64
        The object's resting pose on the table.
    depth : DepthImage
        The noisy depth image the planner sees, with intrinsics, camera pose and object mask.
    cloud_world : (P, 3) float64
        ``depth``'s valid pixels deprojected to the world frame.
    cloud_on_object : (P,) bool
        Which cloud points lie on object pixels (the rest are table).
    noise : DepthNoise
        The sensor noise that made ``depth`` (the run's, for a trial).
    plan_rng : numpy.random.Generator or None
        The planner randomness that reproduces a recorded trial (None otherwise).
    """

    obj: object
    T_world_object: np.ndarray
    depth: object
    cloud_world: np.ndarray
    cloud_on_object: np.ndarray
    noise: object
    plan_rng: np.random.Generator | None = None

    @property
    def T_world_camera(self) -> np.ndarray:
        return self.depth.T_world_camera

    def observe(self, planner):
        """What ``planner`` sees of the scene (:func:`create_observation`)."""
        return create_observation(self, planner)


@dataclass(frozen=True, eq=False)
class CandidateSet:
    """Scored candidates in the world frame, with the one that was chosen.

    Attributes
    ----------
    grasps : SuctionGrasps
        World frame, with qualities.
    chosen : int
        Index into ``grasps`` of the chosen grasp, -1 for none.
    order : (N,) int64
        Indices of ``grasps`` best first (see :func:`drawing.compute_quality_order`).
    planner : str
    error : str
        Why the planner gave no candidates, if it failed.
    recorded : bool
        The chosen grasp is a recorded (executed) trial grasp rather than the planner's pick.
    """

    grasps: SuctionGrasps
    chosen: int
    order: np.ndarray
    planner: str = ""
    error: str = ""
    recorded: bool = False

    def __len__(self) -> int:
        return len(self.grasps)

    def rank_of(self, index: int) -> int:
        """Position of candidate ``index`` in quality order."""
        return int(np.flatnonzero(self.order == index)[0])


def create_sensor_noise(run_config: dict | None = None):
    """The sensor noise of a run's ``config.json``, or the evaluation's default sensor
    (``suctionkit.sensor`` preset ``carmine``) without one.

    A config this version cannot read is reported and replaced by the default.
    """
    from suctionkit.sensor import DEFAULT_DEPTH_NOISE_PRESET, create_depth_noise

    if not run_config:
        return create_depth_noise(DEFAULT_DEPTH_NOISE_PRESET)
    from evaluation.config import EvaluationConfig  # reading a run

    try:
        return EvaluationConfig.from_dict(run_config).depth_noise
    except ConfigError as exc:
        log.warning("run config not understood (%s); using the default sensor", exc)
        return create_depth_noise(DEFAULT_DEPTH_NOISE_PRESET)


def create_observation(scene: InspectorScene, planner):
    """A planner's view of the scene: the image, plus the model and its pose for known-model
    planners (as in the evaluation's trials)."""
    from planners.base import Observation

    if getattr(planner, "requires_model", False):
        return Observation(scene.depth, object_model=scene.obj, T_world_object=scene.T_world_object)
    return Observation(scene.depth)


def create_inspector_scene(
    obj,
    camera_rng: np.random.Generator,
    noise_rng: np.random.Generator,
    T_world_object: np.ndarray | None = None,
    noise=None,
    plan_rng: np.random.Generator | None = None,
) -> InspectorScene:
    """Place ``obj`` on the table and render the noisy depth image a planner would see.

    Parameters
    ----------
    obj : ObjectModel
    camera_rng, noise_rng : numpy.random.Generator
        Draw the camera pose (the paper's distribution) and the depth noise.
    T_world_object : (4, 4) float, optional
        Defaults to the object's most probable stable pose with its centre of mass over the
        table centre (where the sampled cameras look).
    noise : DepthNoise, optional
        The sensor's noise; defaults to the evaluation's (:func:`create_sensor_noise`).
    plan_rng : numpy.random.Generator, optional
        Kept with the scene for the first plan (reproduces a recorded trial).

    Returns
    -------
    InspectorScene
    """
    from suctionkit.camera import CameraIntrinsics
    from suctionkit.sensor import sample_depth_image

    noise = create_sensor_noise() if noise is None else noise
    if T_world_object is None:
        T_world_object = np.array(obj.stable_poses[0], dtype=np.float64)
        T_world_object[:2, 3] -= transform_points(T_world_object, obj.center_of_mass[None])[0, :2]
    T_world_object = np.asarray(T_world_object, dtype=np.float64)
    depth, _ = sample_depth_image(
        obj, T_world_object, CameraIntrinsics.primesense(), noise, camera_rng, noise_rng
    )
    valid = depth.valid_mask
    on_object = valid if depth.mask is None else valid & depth.mask
    rows, cols = np.indices(valid.shape)
    on_grid = (rows % TABLE_CLOUD_STRIDE_PX == 0) & (cols % TABLE_CLOUD_STRIDE_PX == 0)
    keep = on_object | (valid & on_grid)
    cloud = depth.to_point_cloud(frame="world", organized=True).points
    return InspectorScene(
        obj=obj,
        T_world_object=T_world_object,
        depth=depth,
        cloud_world=cloud[keep.reshape(-1)],
        cloud_on_object=on_object[keep],
        noise=noise,
        plan_rng=plan_rng,
    )


def create_trial_scene(trial: TrialRecord, obj, noise=None):
    """Rebuild the scene of a recorded trial from its seed (same camera, noise and planner rng).

    ``noise`` must be the run's (:func:`create_sensor_noise` of its config) for the image to be
    the one the planner saw. Known-model protocols record no camera; their scene gets the
    camera the novel protocol would have drawn for that trial, for display only.
    """
    from evaluation.scenes import (  # reading a run: its seeding
        STREAM_CAMERA,
        STREAM_NOISE,
        STREAM_PLAN,
        compute_stable_hash,
        derive_rng,
    )

    name, seed, t = trial.object_name, trial.seed, trial.trial
    scene = create_inspector_scene(
        obj,
        derive_rng(seed, name, t, STREAM_CAMERA),
        derive_rng(seed, name, t, STREAM_NOISE),
        T_world_object=trial.T_world_object,
        noise=noise,
        plan_rng=derive_rng(seed, name, t, STREAM_PLAN, compute_stable_hash(trial.planner)),
    )
    if trial.T_world_camera is not None and not np.allclose(
        trial.T_world_camera, scene.T_world_camera, atol=1e-9
    ):
        log.warning(
            "trial %d: the rebuilt camera pose differs from the recorded one; the run was made "
            "with other code or settings, so the image is not the one the planner saw",
            trial.index,
        )
    return scene


def compute_candidates(
    scene: InspectorScene,
    planner: str,
    rng: np.random.Generator,
    params: dict | None = None,
    recorded: SuctionGrasps | None = None,
) -> CandidateSet:
    """Run a registered planner on ``scene`` and collect its scored candidates (world frame).

    Parameters
    ----------
    scene : InspectorScene or HeapView
        Anything with ``observe(planner) -> Observation``.
    planner : str
        A name from ``planners.available()``.
    rng : numpy.random.Generator
    params : dict, optional
        Planner hyperparameters.
    recorded : SuctionGrasps, optional
        A recorded grasp (world frame, with its quality) to mark as chosen instead of the
        planner's choice; it is added to the candidates if the planner did not produce it.

    Returns
    -------
    CandidateSet
        Empty, with ``error`` set, if the planner raised (the inspector stays usable).
    """
    import planners

    try:
        p = planners.create(planner, **(params or {}))
        obs = scene.observe(p)
        plan = p.plan(obs, rng=rng)
        candidates, chosen = plan.candidates, plan.grasp
        if candidates.frame != "world":
            candidates = obs.to_frame(candidates, "world")
            chosen = obs.to_frame(chosen, "world")
    except Exception as exc:  # show why in the GUI rather than stop the server
        log.warning("planner %s failed: %s: %s", planner, type(exc).__name__, exc)
        candidates = SuctionGrasps.empty("world").with_qualities(np.zeros(0))
        chosen = candidates
        error = f"{type(exc).__name__}: {exc}"
    else:
        error = ""
    if recorded is not None:
        chosen = recorded
    grasps, index = merge_chosen(candidates, chosen)
    order = drawing.compute_quality_order(grasps.qualities)
    return CandidateSet(grasps, index, order, planner, error, recorded is not None)


def compute_network_input(
    scene: InspectorScene, planner: str, grasp: SuctionGrasps, params: dict | None = None
) -> np.ndarray | None:
    """The depth thumbnail a learned planner's network sees for ``grasp`` (world frame), as an
    RGB image, or None for planners without one (only the GQ-CNN planners have ``thumbnails``)."""
    import planners

    p = planners.create(planner, **(params or {}))
    if not hasattr(p, "thumbnails") or len(grasp) == 0:
        return None
    thumb = p.thumbnails(create_observation(scene, p), grasp)[0]
    rgb = drawing.colorize_depth(thumb)
    return np.repeat(np.repeat(rgb, 4, axis=0), 4, axis=1)  # 32 px -> 128 px, nearest


def merge_chosen(candidates: SuctionGrasps, chosen: SuctionGrasps, atol_m: float = 1e-9):
    """Find ``chosen`` (a batch of 0 or 1) among ``candidates``, prepending it if absent.

    Returns
    -------
    grasps : SuctionGrasps
    index : int
        Row of the chosen grasp in ``grasps``, -1 if ``chosen`` is empty.
    """
    if len(chosen) == 0:
        return candidates, -1
    chosen = chosen[:1]
    if len(candidates):
        gap = np.max(np.abs(candidates.points - chosen.points), axis=1) + np.max(
            np.abs(candidates.approaches - chosen.approaches), axis=1
        )
        if gap.min() <= atol_m:
            return candidates, int(np.argmin(gap))
    if chosen.qualities is None:
        chosen = chosen.with_qualities(np.full(1, np.nan))
    return SuctionGrasps.concatenate([chosen, candidates]), 0


def compute_selected_seal(scene: InspectorScene, grasp_world: SuctionGrasps, cup, seed: int):
    """Seat ``cup`` at world-frame grasps; the ``SealResult`` with its geometry in the world.

    The seal is computed in the object frame, where the contact model works, with the surface
    distance check off: the cup is seated where the approach line first meets the mesh, however
    far the (noisy) grasp point is from it; the inspector's text panel reports that gap.
    ``seed`` fixes the cup's random roll, so that a changed cup radius redraws the same grasp.
    """
    from suctionkit.contact import compute_seal

    grasp_object = grasp_world.transformed(invert_transform(scene.T_world_object), "object")
    seal = compute_seal(
        scene.obj,
        grasp_object,
        cup=cup,
        rng=np.random.default_rng(seed),
        surface_tolerance_m=np.inf,
    )

    def to_world(points):
        points = np.asarray(points, dtype=np.float64)
        return transform_points(scene.T_world_object, points.reshape(-1, 3)).reshape(points.shape)

    return replace(
        seal,
        perimeter=to_world(seal.perimeter),
        rim=to_world(seal.rim),
        apex=to_world(seal.apex),
        contact_points=to_world(seal.contact_points),
    )


class Inspector:
    """A viser server showing one object, its candidate grasps and the cup's spring model.

    Parameters
    ----------
    obj : ObjectModel, optional
        The object to inspect; not needed when ``trials`` are given (each names its own).
    planner : str, optional
        Initial planner; defaults to the shown trial's, else :data:`DEFAULT_PLANNER`.
    cup : SuctionCup, optional
    host : str
        Interface to bind; ``127.0.0.1`` (the default) serves this machine only.
    port : int
        TCP port; 0 picks a free one. A taken port moves on to the next free one.
    seed : int
        Seeds the camera pose, depth noise and planner sampling.
    trials : list of TrialRecord, optional
        Evaluation trials to step through; needs ``load_object``.
    first_trial : int
        Position in ``trials`` of the trial shown first.
    load_object : callable, optional
        ``(object_set, name) -> ObjectModel`` for the objects that ``trials`` name.
    run_config : dict, optional
        The run's ``config.json`` (planner hyperparameters).

    Attributes
    ----------
    server : viser.ViserServer
    scene : InspectorScene
    candidates : CandidateSet
    seal : SealResult or None
        Of the selected grasp only (a batch of one), geometry in the world frame.
    cup : SuctionCup
        The cup as set by the radius slider.
    """

    def __init__(
        self,
        obj=None,
        *,
        planner: str | None = None,
        cup: SuctionCup | None = None,
        host: str = "127.0.0.1",
        port: int = 8080,
        seed: int = 0,
        trials: list[TrialRecord] | None = None,
        first_trial: int = 0,
        load_object=None,
        run_config: dict | None = None,
    ) -> None:
        import planners

        viser = require("viser", "inspect")
        if obj is None and not trials:
            raise ConfigError("Inspector needs an object or a non-empty list of trials")
        if trials and load_object is None:
            raise ConfigError("Inspector(trials=...) needs load_object to find the trial objects")
        names = list(planners.available())
        if not names:
            raise ConfigError("no planners are registered (planners.available() is empty)")
        if trials and not 0 <= first_trial < len(trials):
            raise ConfigError(f"first_trial={first_trial} is not in [0, {len(trials)})")
        if planner is None:
            first = trials[first_trial].planner if trials else DEFAULT_PLANNER
            planner = first if first in names else names[0]
        if planner not in names:
            raise ConfigError(f"planner={planner!r} is not registered; available: {names}")

        self._lock = threading.RLock()
        self._rng = np.random.default_rng(seed)
        self._trials = list(trials or [])
        self._trial: TrialRecord | None = None
        self._load_object = load_object
        self._run_config = dict(run_config or {})
        self._noise = create_sensor_noise(self._run_config)
        self._last_plan_rng: np.random.Generator | None = None
        self._planner_names = names
        self._seal_seed = seed
        self.cup = cup or SuctionCup()
        self.scene: InspectorScene | None = None
        self.candidates: CandidateSet | None = None
        self.seal = None

        self.server = create_server(viser, host, port)
        try:
            self._build_gui(planner, first_trial)
            with self._lock:
                if self._trials:
                    self._show_trial(first_trial)
                else:
                    self._show_object(obj)
        except BaseException:
            self.close()  # do not leave a half-built server listening
            raise
        log.info("inspector serving on %s", self.url)

    # ---------------------------------------------------------------------------- public API
    @property
    def url(self) -> str:
        host = self.server.get_host()
        host = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{host}:{self.server.get_port()}"

    @property
    def rank(self) -> int:
        """Quality rank of the selected candidate (0 = best)."""
        n = 0 if self.candidates is None else len(self.candidates)
        return int(np.clip(int(self.gui_candidate.value), 0, max(n - 1, 0)))

    @property
    def selected(self) -> int:
        """Index into ``candidates.grasps`` of the selected grasp (-1 for none)."""
        if self.candidates is None or len(self.candidates) == 0:
            return -1
        return int(self.candidates.order[self.rank])

    def select(self, rank: int) -> None:
        """Select the candidate at quality ``rank`` (0 = best), as the slider does."""
        with self._lock:
            if int(self.gui_candidate.value) == int(rank):
                self._update_seal()
            else:
                self.gui_candidate.value = int(rank)  # fires the slider's callback

    def zoom_to_selected(self, distance_m: float | None = None) -> None:
        """Point the cameras at the selected grasp from ``distance_m`` (default 10 cup radii),
        from the gripper's side, along a line of sight the object does not block."""
        index = self.selected
        if index < 0:
            return
        point = self.candidates.grasps.points[index]
        approach = self.candidates.grasps.approaches[index]
        distance_m = distance_m or 10.0 * self.cup.radius_m
        direction = compute_clear_view(
            self.scene.obj, self.scene.T_world_object, point, approach, distance_m
        )
        self.frame_camera(point, distance_m, direction)

    def close(self) -> None:
        """Stop the server."""
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()

    # ---------------------------------------------------------------------------- GUI
    def _build_gui(self, planner: str, first_trial: int) -> None:
        gui = self.server.gui
        self.gui_trial = None
        with gui.add_folder("Scene"):
            self.gui_scene_text = gui.add_markdown("")
            if self._trials:
                self.gui_trial = gui.add_dropdown(
                    "trial",
                    [t.label for t in self._trials],
                    initial_value=self._trials[first_trial].label,
                )
                self.gui_trial_text = gui.add_markdown("")
                self.gui_trial.on_update(lambda _: self._locked(self._show_trial, None))
        with gui.add_folder("Planner"):
            self.gui_planner = gui.add_dropdown(
                "planner", self._planner_names, initial_value=planner
            )
            self.gui_resample = gui.add_button("resample candidates")
            self.gui_shown = gui.add_slider(
                "arrows shown", min=1, max=MAX_ARROWS_SHOWN, step=1,
                initial_value=DEFAULT_ARROWS_SHOWN,
                hint="draw this many of the best candidates (the chosen one always)",
            )  # fmt: skip
            self.gui_plan_text = gui.add_markdown("")
            self.gui_planner.on_update(lambda _: self._locked(self._replan, False))
            self.gui_resample.on_click(lambda _: self._locked(self._replan, False))
            self.gui_shown.on_update(lambda _: self._locked(self._draw_candidates))
        with gui.add_folder("Selected grasp"):
            self.gui_candidate = gui.add_slider(
                "candidate rank", min=0, max=1, step=1, initial_value=0
            )
            self.gui_chosen = gui.add_button("select chosen grasp")
            self.gui_zoom = gui.add_button("zoom to selected grasp")
            lo, hi = CUP_RADIUS_RANGE_M
            self.gui_radius = gui.add_slider(
                "cup radius (mm)",
                min=lo * 1e3,
                max=hi * 1e3,
                step=CUP_RADIUS_STEP_M * 1e3,
                initial_value=float(np.clip(self.cup.radius_m, lo, hi) * 1e3),
            )
            self.gui_seal_text = gui.add_markdown("")
            self.gui_network_input = gui.add_image(
                np.zeros((128, 128, 3), np.uint8), label="network input", format="png",
                visible=False,
            )  # fmt: skip
            self.gui_candidate.on_update(lambda _: self._locked(self._update_seal))
            self.gui_chosen.on_click(lambda _: self._locked(self._select_chosen))
            self.gui_zoom.on_click(lambda _: self._locked(self.zoom_to_selected))
            self.gui_radius.on_update(lambda _: self._locked(self._on_radius))
        with gui.add_folder("Depth image (planner input)"):
            self.gui_depth = gui.add_image(np.zeros((48, 64, 3), np.uint8), format="jpeg")
        with gui.add_folder("Show", expand_by_default=False):
            self._show_boxes = add_show_checkboxes(
                gui,
                self.server,
                (
                    ("point cloud", "/cloud"),
                    ("object mesh", "/object"),
                    ("candidates", "/candidates"),
                    ("camera", "/camera"),
                ),
            )
            self.gui_opacity = gui.add_slider(
                "mesh opacity", min=0.1, max=1.0, step=0.05, initial_value=1.0,
                hint="see candidates inside hollow objects",
            )  # fmt: skip
            self.gui_opacity.on_update(lambda e: self._set_opacity(float(e.target.value)))

    def _locked(self, fn, *args) -> None:
        with self._lock:
            fn(*args)

    def _set_opacity(self, opacity: float) -> None:
        handle = self.server.scene.get_handle_by_name("/object")
        if handle is not None:
            handle.opacity = None if opacity >= 1.0 else opacity

    def _apply_visibility(self) -> None:
        """Re-apply the "Show" checkboxes to freshly drawn nodes."""
        apply_visibility(self.server, self._show_boxes)

    # ---------------------------------------------------------------------------- updates
    def _show_trial(self, index: int | None) -> None:
        if index is None:
            labels = [t.label for t in self._trials]
            index = labels.index(str(self.gui_trial.value))
        trial = self._trials[int(index)]
        obj = self._load_object(trial.object_set, trial.object_name)
        self.gui_trial_text.content = trial.summary_markdown()
        self._trial = trial
        self.scene = None  # the planner dropdown's callback must not plan on the old scene
        if trial.planner in self._planner_names:
            self.gui_planner.value = trial.planner
        self.scene = create_trial_scene(trial, obj, self._noise)
        self._draw_scene()
        self._replan(True)

    def _show_object(self, obj) -> None:
        self.scene = create_inspector_scene(obj, self._rng, self._rng, noise=self._noise)
        self._draw_scene()
        self._replan(True)

    def _replan(self, first: bool, same_draw: bool = False) -> None:
        """Plan on the scene with the selected planner and the slider's cup.

        ``first``: the first plan of a trial's own planner reuses the trial's seed (same
        candidates, the recorded grasp marked chosen). ``same_draw``: repeat the last plan's
        randomness, so that only the cup changes (the radius slider).
        """
        if self.scene is None:
            return
        planner = str(self.gui_planner.value)
        trial = self._trial
        reproduce = first and trial is not None and trial.planner == planner
        if same_draw and self._last_plan_rng is not None:
            rng = copy.deepcopy(self._last_plan_rng)
        elif reproduce and self.scene.plan_rng is not None:
            rng = self.scene.plan_rng
        else:
            rng = self._rng
        self._last_plan_rng = copy.deepcopy(rng)
        params = dict(self._run_config.get("planner_params", {}).get(planner, {}))
        if accepts_cup(planner):
            params["cup"] = self.cup
        recorded = trial.grasp if reproduce else None
        self._plan_params = params
        self.candidates = compute_candidates(self.scene, planner, rng, params, recorded)
        if not same_draw:
            self._seal_seed = int(self._rng.integers(2**31))
        n = len(self.candidates)
        self._draw_candidates()
        self.gui_candidate.max = max(n - 1, 1)
        self.gui_candidate.disabled = n == 0
        self._select_chosen()

    def _select_chosen(self) -> None:
        c = self.candidates
        self.select(c.rank_of(c.chosen) if c is not None and c.chosen >= 0 else 0)

    def _on_radius(self) -> None:
        """A new cup: re-plan with it (same planner randomness), then re-seat it."""
        self.cup = self.cup.replace(radius_m=float(self.gui_radius.value) * 1e-3)
        self._replan(False, same_draw=True)

    # ---------------------------------------------------------------------------- drawing
    def _draw_scene(self) -> None:
        s, scene = self.scene, self.server.scene
        obj = s.obj
        vertices = transform_points(s.T_world_object, obj.vertices)
        radius = float(obj.bounding_radius_m)
        self._arrow_length_m = float(np.clip(0.5 * radius, 0.015, 0.05))
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        centre = 0.5 * (lo + hi)
        half = max(MIN_TABLE_HALF_WIDTH_M, 2.5 * radius)
        scene.add_grid(
            "/table",
            width=2 * half,
            height=2 * half,
            cell_size=0.01,
            section_size=0.05,
            plane_color=(238, 238, 238),
            plane_opacity=1.0,
            position=(centre[0], centre[1], -2e-4),
        )
        opacity = float(self.gui_opacity.value)
        mesh = scene.add_mesh_simple(
            "/object",
            vertices,
            obj.faces,
            color=OBJECT_RGB,
            opacity=None if opacity >= 1.0 else opacity,
        )
        mesh.on_click(self._on_click)
        colors = np.where(s.cloud_on_object[:, None], CLOUD_OBJECT_RGB, CLOUD_TABLE_RGB)
        scene.add_point_cloud(
            "/cloud",
            s.cloud_world.astype(np.float32),
            colors=colors.astype(np.uint8),
            point_size=0.0002,
            point_shape="circle",
            precision="float32",
        )
        K = s.depth.intrinsics
        scene.add_camera_frustum(
            "/camera",
            fov=2.0 * float(np.arctan2(K.height / 2.0, K.fy)),
            aspect=K.width / K.height,
            scale=0.04,
            color=(90, 90, 90),
            wxyz=_wxyz(s.T_world_camera[:3, :3]),
            position=s.T_world_camera[:3, 3],
        )
        self.gui_depth.image = drawing.colorize_depth(s.depth.depth_m)
        dist = float(np.linalg.norm(s.T_world_camera[:3, 3] - centre))
        self.gui_scene_text.content = (
            f"`{obj.name}`: {1e3 * float(obj.extents.max()):.0f} mm across, "
            f"{obj.mass_kg:.3f} kg, {len(obj.faces)} faces. Camera {dist:.2f} m away; "
            f"{int(s.cloud_on_object.sum())} object points (blue), table points grey."
        )
        self._apply_visibility()
        self.frame_camera(centre, max(5.0 * radius, 0.2))

    def frame_camera(self, look_at, distance_m: float, direction=(0.9, -1.0, 0.9)) -> None:
        """Point new and connected browsers' cameras at ``look_at`` from ``distance_m`` away."""
        frame_camera(self.server, look_at, distance_m, direction)

    def _draw_candidates(self) -> None:
        c = self.candidates
        if c is None:
            return
        # The chosen arrow hovers above the cup's apex, pointing down its axis, so the springs
        # stay visible.
        g = c.grasps
        num_shown = draw_plan(
            self.server, c, self.gui_shown.value, self._arrow_length_m, (0.01, 0.05, 0.15),
            self._arrow_length_m, (0.025, 0.07, 0.2), 1.3 * self.cup.height_m, self._trial,
        )  # fmt: skip
        self._apply_visibility()
        if c.error:
            text = f"`{c.planner}` failed: `{c.error}`"
        else:
            q = g.qualities[c.chosen] if c.chosen >= 0 else np.nan
            best = "no grasp chosen" if c.chosen < 0 else f"chosen quality {_fmt(q)}"
            text = f"`{c.planner}`: {len(c)} candidates, {best}."
        self.gui_plan_text.content = (
            f"{text}\n\nArrows (best {num_shown} of {len(c)}): quality red (0) to green (1); "
            "the blue one points at the chosen grasp. Click the object to select the nearest "
            "candidate."
        )

    def _update_seal(self) -> None:
        scene = self.server.scene
        index = self.selected
        if index < 0:
            self.seal = None
            self._remove("/selected")
            self.gui_seal_text.content = "No candidates to inspect."
            return
        grasp = self.candidates.grasps[index]
        self.seal = compute_selected_seal(self.scene, grasp, self.cup, self._seal_seed)
        springs = drawing.compute_seal_springs(self.seal, 0)
        colors = drawing.compute_stretch_colors(springs.stretch[0], self.cup.max_stretch)
        drawn = np.all(np.isfinite(springs.points[0]), axis=(1, 2))
        r = self.cup.radius_m
        scene.add_line_segments(
            "/selected/springs",
            springs.points[0][drawn],
            np.repeat(colors[drawn][:, None], 2, axis=1),
            thickness=0.1 * r,
        )
        apex = self.seal.apex[0]
        scene.add_icosphere(
            "/selected/apex",
            radius=0.12 * r,
            color=APEX_RGB,
            position=apex if np.all(np.isfinite(apex)) else grasp.points[0],
            visible=bool(np.all(np.isfinite(apex))),
        )
        scene.add_icosphere(
            "/selected/contact", radius=0.08 * r, color=CONTACT_RGB, position=grasp.points[0]
        )
        self.gui_seal_text.content = self._selected_report(grasp, index)
        self._show_network_input(grasp)

    def _show_network_input(self, grasp: SuctionGrasps) -> None:
        """The learned planners' thumbnail of the selected grasp (hidden for other planners)."""
        try:
            image = compute_network_input(
                self.scene, str(self.gui_planner.value), grasp, getattr(self, "_plan_params", {})
            )
        except Exception as exc:  # display only: never stop the inspector
            log.warning("network input not shown: %s: %s", type(exc).__name__, exc)
            image = None
        self.gui_network_input.visible = image is not None
        if image is not None:
            self.gui_network_input.image = image

    def _selected_report(self, grasp: SuctionGrasps, index: int) -> str:
        c = self.candidates
        chosen = " (**chosen**)" if index == c.chosen else ""
        gap_m = float(np.linalg.norm(self.seal.contact_points[0] - grasp.points[0]))
        lines = [
            f"rank {self.rank + 1} of {len(c)}, quality {_fmt(grasp.qualities[0])}{chosen}",
            f"cup radius {1e3 * self.cup.radius_m:.1f} mm; grasp point "
            f"{1e3 * gap_m:.1f} mm from where the cup meets the surface"
            if np.isfinite(gap_m)
            else f"cup radius {1e3 * self.cup.radius_m:.1f} mm; the approach misses the mesh",
            drawing.format_seal_report(self.seal, 0, self.cup.max_stretch),
            "Springs: green within the stretch limit, red beyond; orange ball = apex.",
        ]
        return "\n\n".join(lines)

    def _remove(self, name: str) -> None:
        remove_node(self.server, name)

    def _on_click(self, event) -> None:
        with self._lock:
            if self.candidates is None or len(self.candidates) == 0:
                return
            g = self.candidates.grasps
            points = np.where(g.valid[:, None], g.points, np.nan)
            index = drawing.compute_nearest_to_ray(points, event.ray_origin, event.ray_direction)
            if index >= 0:
                self.select(self.candidates.rank_of(index))


def set_node_visible(server, name: str, visible: bool) -> None:
    """Show or hide scene node ``name`` if it exists."""
    handle = server.scene.get_handle_by_name(name)
    if handle is not None:
        handle.visible = bool(visible)


def add_show_checkboxes(gui, server, nodes) -> dict:
    """One checkbox per ``(label, node)`` (in the caller's "Show" folder), each showing or
    hiding its node. Returns ``node -> checkbox``."""
    boxes = {}
    for label, node in nodes:
        box = gui.add_checkbox(label, True)
        box.on_update(lambda e, node=node: set_node_visible(server, node, e.target.value))
        boxes[node] = box
    return boxes


def apply_visibility(server, boxes: dict) -> None:
    """Re-apply unchecked "Show" boxes to freshly drawn nodes."""
    for node, box in boxes.items():
        if not box.value:
            set_node_visible(server, node, False)


def remove_node(server, name: str) -> None:
    """Remove scene node ``name`` if it exists."""
    handle = server.scene.get_handle_by_name(name)
    if handle is not None:
        handle.remove()


def draw_plan(
    server,
    candidates: CandidateSet,
    num_shown: int,
    length_m: float,
    widths: tuple[float, float, float],
    chosen_length_m: float,
    chosen_widths: tuple[float, float, float],
    chosen_offset_m: float,
    executed=None,
) -> int:
    """The best ``num_shown`` candidates as arrows coloured by quality, the chosen grasp as a
    blue arrow ending ``chosen_offset_m`` above its point, and, for a recorded grasp, the label
    of its executed outcome (``executed``: a record with ``success`` and ``reason``).

    ``widths`` and ``chosen_widths`` are (shaft radius, head radius, head length) as fractions of
    the arrow's length. Nodes ``/candidates``, ``/chosen`` and ``/chosen_label``. Returns the
    number of candidate arrows drawn.
    """
    c, scene, g = candidates, server.scene, candidates.grasps
    shown = c.order[: int(num_shown)]
    shown = shown[g.valid[shown]]
    if len(shown):
        scene.add_arrows(
            "/candidates",
            drawing.compute_grasp_arrows(g.points[shown], g.approaches[shown], length_m),
            drawing.compute_quality_colors(g.qualities[shown]),
            shaft_radius=widths[0] * length_m,
            head_radius=widths[1] * length_m,
            head_length=widths[2] * length_m,
        )
    else:
        remove_node(server, "/candidates")
    if c.chosen < 0:
        remove_node(server, "/chosen")
        remove_node(server, "/chosen_label")
        return len(shown)
    v = g.approaches[c.chosen]
    tip = g.points[c.chosen] - chosen_offset_m * v
    scene.add_arrows(
        "/chosen",
        drawing.compute_grasp_arrows(tip[None], v[None], chosen_length_m),
        CHOSEN_RGB,
        shaft_radius=chosen_widths[0] * chosen_length_m,
        head_radius=chosen_widths[1] * chosen_length_m,
        head_length=chosen_widths[2] * chosen_length_m,
    )
    if c.recorded and executed is not None:
        outcome = "success" if executed.success else "failure"
        scene.add_label(
            "/chosen_label",
            f"executed: {outcome} ({executed.reason})",
            position=tip - chosen_length_m * v,
            anchor="bottom-center",
        )
    else:
        remove_node(server, "/chosen_label")
    return len(shown)


def create_server(viser, host: str, port: int):
    """A quiet ``viser.ViserServer`` with the inspectors' theme, +z up and plain lights."""
    with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner; we log
        server = viser.ViserServer(host=host, port=port, verbose=False)
    if port and server.get_port() != port:
        log.warning("port %d is taken; serving on %d", port, server.get_port())
    server.gui.configure_theme(show_share_button=False)
    server.scene.set_up_direction("+z")
    # Plain lights instead of the image-based environment map: prefiltering the map costs
    # seconds per page load in software WebGL (headless browsers, remote desktops).
    server.scene.configure_environment_map(None)
    server.scene.configure_default_lights(True, cast_shadow=False)
    server.scene.add_light_hemisphere(
        "/lights/sky", sky_color=(255, 255, 255), ground_color=(120, 120, 130),
        intensity=1.2, position=(0.0, 0.0, 1.0),
    )  # fmt: skip
    return server


def frame_camera(server, look_at, distance_m: float, direction=(0.9, -1.0, 0.9)) -> None:
    """Point a server's new and connected browsers' cameras at ``look_at`` from ``distance_m``
    away along ``direction``."""
    d = np.asarray(direction, dtype=np.float64)
    look_at = np.asarray(look_at, dtype=np.float64)
    position = look_at + distance_m * d / np.linalg.norm(d)
    server.initial_camera.near = 0.002
    server.initial_camera.fov = np.deg2rad(50.0)
    server.initial_camera.look_at = look_at
    server.initial_camera.position = position
    for client in server.get_clients().values():
        client.camera.look_at = look_at
        client.camera.position = position


def accepts_cup(planner: str) -> bool:
    """Whether a registered planner takes a ``cup`` hyperparameter (the seal-based ones)."""
    import inspect

    import planners

    try:
        cls = type(planners.create(planner))
    except Exception:
        return False
    return "cup" in inspect.signature(cls.__init__).parameters


def compute_clear_view(
    obj, T_world_object, point, approach, distance_m: float, tilt_deg=(45.0, 30.0, 60.0, 15.0, 0.0)
) -> np.ndarray:
    """A viewing direction onto a grasp that the object does not block.

    Candidate directions lean away from the approach (the gripper's side) by each of
    ``tilt_deg`` at 12 azimuths, preferring those that look down on the scene; the first whose
    line of sight from the grasp point is free of the mesh for ``distance_m`` is returned,
    else the one with the longest free sight.

    Parameters
    ----------
    obj : ObjectModel
    T_world_object : (4, 4) float
    point, approach : (3,) float
        The grasp in the world frame.
    distance_m : float
        Camera distance that must be clear.
    tilt_deg : sequence of float
        Angles from ``-approach`` to try, in order of preference.

    Returns
    -------
    (3,) float64
        Unit direction from the grasp point towards the camera (world frame).
    """
    import open3d as o3d

    from suctionkit.geometry import compute_frames, transform_vectors

    approach = np.asarray(approach, dtype=np.float64)
    R = compute_frames(approach[None])[0]  # columns x, y, z = approach
    tilt = np.deg2rad(np.asarray(tilt_deg, dtype=np.float64))[:, None]
    azimuth = np.linspace(0.0, 2.0 * np.pi, 12, endpoint=False)[None, :]
    local = np.stack(
        [
            np.sin(tilt) * np.cos(azimuth),
            np.sin(tilt) * np.sin(azimuth),
            -np.cos(tilt) * np.ones_like(azimuth),
        ],
        axis=-1,
    ).reshape(-1, 3)
    directions = local @ R.T
    # Within each tilt, prefer looking down on the scene (the table hides the view from below).
    order = np.lexsort((-directions[:, 2], np.repeat(np.arange(len(tilt)), azimuth.size)))
    directions = directions[order]
    T_object_world = invert_transform(np.asarray(T_world_object, dtype=np.float64))
    origin = transform_points(T_object_world, (point - 1e-3 * approach)[None])[0]
    rays = np.concatenate(
        [np.broadcast_to(origin, directions.shape), transform_vectors(T_object_world, directions)],
        axis=1,
    ).astype(np.float32)
    t_hit = obj.raycasting_scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    clear = (t_hit >= distance_m) & (directions[:, 2] > 0.0)
    best = int(np.argmax(clear)) if np.any(clear) else int(np.argmax(t_hit))
    return directions[best]


def _fmt(q) -> str:
    return "n/a" if q is None or not np.isfinite(q) else f"{float(q):.3f}"


def _wxyz(R: np.ndarray) -> np.ndarray:
    """Quaternion ``(w, x, y, z)`` of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])
