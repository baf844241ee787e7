"""The learned planners (gqcnn, gqcnn_adv, fc_gqcnn) with a randomly initialised checkpoint:
conformance, determinism, the dense form against the thumbnail network, missing extras."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("safetensors")

from planners.learned import (  # noqa: E402
    POSE_DECIMALS,
    FCGQCNNPlanner,
    GQCNNAdvPlanner,
    GQCNNPlanner,
    load_planner_model,
)
from planners.testing import check_planner, create_test_observation  # noqa: E402
from suctionkit.learn import SHIPPED_MODELS  # noqa: E402

torch.set_num_threads(1)


def save_random_network(folder, seed: int, image=(0.5, 0.02), pose_std=(0.05, 0.3)) -> str:
    """A randomly initialised ``gqcnn-cpu`` with plausible normalisation, saved in ``folder``."""
    from suctionkit.learn import GQCNN, save_model

    torch.manual_seed(seed)
    model = GQCNN("gqcnn-cpu")
    model.set_normalization(*image, [0.5, 0.0], list(pose_std))
    path = folder / f"random{seed}"
    save_model(path, model)
    return str(path)


def paper_scoring(cls) -> dict:
    """Keyword arguments that make ``cls`` score a grasp by the network at its pixel alone
    (``gqcnn`` averages over neighbours by default)."""
    return {"neighbour_px": 0} if issubclass(cls, GQCNNPlanner) else {}


@pytest.fixture(scope="module")
def random_weights(tmp_path_factory):
    """A randomly initialised default network with plausible normalisation."""
    return save_random_network(tmp_path_factory.mktemp("weights"), seed=0)


@pytest.fixture(scope="module")
def obs():
    return create_test_observation(rng=np.random.default_rng(5))


@pytest.mark.parametrize("cls", [GQCNNPlanner, GQCNNAdvPlanner, FCGQCNNPlanner])
def test_learned_planners_pass_check_planner(cls, random_weights, obs):
    plan = check_planner(cls(weights=random_weights), obs)
    assert len(plan.candidates) > 10
    camera_only = create_test_observation(known_pose=False)
    from suctionkit.image import DepthImage

    d = camera_only.depth
    bare = type(obs)(DepthImage(d.depth_m, d.intrinsics, None, None))  # no pose, no mask
    assert check_planner(cls(weights=random_weights), bare).frame == "camera"


@pytest.fixture(scope="module")
def centroid_weights(tmp_path_factory):
    """A randomly initialised network with the centroid-distance pose input."""
    from suctionkit.learn import GQCNN, save_model

    torch.manual_seed(1)
    model = GQCNN("gqcnn-cpu-of-c")
    model.set_normalization(0.5, 0.02, [0.5, 0.0, 0.03], [0.05, 0.3, 0.02])
    path = tmp_path_factory.mktemp("weights") / "centroid"
    save_model(path, model)
    return str(path)


@pytest.mark.parametrize("cls", [GQCNNPlanner, FCGQCNNPlanner])
def test_centroid_distance_input_is_the_distance_to_the_visible_centroid(
    cls, centroid_weights, obs
):
    """With ``gqcnn-cpu-of-c`` the pose stream gets a third input; the planners feed it the
    grasp's distance to the mean of the object's deprojected pixels, and the qualities are the
    network's on exactly those inputs."""
    from planners.pointcloud import compute_object_cloud

    planner = cls(weights=centroid_weights, **paper_scoring(cls))
    plan = check_planner(planner, obs)
    model, card = load_planner_model(centroid_weights)
    assert card["input"]["pose_inputs"][-1] == "centroid_distance_m"
    camera = obs.to_frame(plan.candidates, "camera")
    centroid = compute_object_cloud(obs).centroid
    from suctionkit.thumbnail import compute_pose_features

    distance = np.linalg.norm(camera.points - centroid, axis=1)
    poses = np.concatenate([compute_pose_features(camera), distance[:, None]], axis=1)
    exact = GQCNNPlanner(weights=centroid_weights, neighbour_px=0)
    thumbs = exact.thumbnails(obs, plan.candidates)
    q = (
        model.predict(
            torch.from_numpy(thumbs).unsqueeze(1), torch.from_numpy(poses.astype(np.float32))
        )
        .double()
        .numpy()
    )
    tol = 1e-5 if cls is GQCNNPlanner else 0.2  # the dense form's windows are approximate
    assert np.allclose(q, plan.candidates.qualities, atol=tol)
    # The distance matters: a network fed another centroid scores differently.
    shifted = np.concatenate([compute_pose_features(camera), distance[:, None] + 0.05], axis=1)
    q2 = (
        model.predict(
            torch.from_numpy(thumbs).unsqueeze(1), torch.from_numpy(shifted.astype(np.float32))
        )
        .double()
        .numpy()
    )
    assert not np.allclose(q, q2, atol=1e-4)


@pytest.fixture(scope="module")
def radius_weights(tmp_path_factory):
    """A randomly initialised network with the centroid-distance and visible-radius inputs."""
    from suctionkit.learn import GQCNN, save_model

    torch.manual_seed(2)
    model = GQCNN("gqcnn-cpu-of-cr")
    model.set_normalization(0.5, 0.02, [0.5, 0.0, 0.03, 0.03], [0.05, 0.3, 0.02, 0.01])
    path = tmp_path_factory.mktemp("weights") / "radius"
    save_model(path, model)
    return str(path)


@pytest.mark.parametrize("cls", [GQCNNPlanner, FCGQCNNPlanner])
def test_visible_radius_input_is_the_rms_radius_of_the_visible_points(cls, radius_weights, obs):
    """With ``gqcnn-cpu-of-cr`` the fourth pose input is the RMS distance of the object's
    deprojected pixels to their mean, the same for every grasp on one object; the planners'
    qualities are the network's on exactly those inputs, and the radius changes them."""
    from planners.pointcloud import compute_object_cloud
    from suctionkit.thumbnail import compute_pose_features

    plan = check_planner(cls(weights=radius_weights, **paper_scoring(cls)), obs)
    model, card = load_planner_model(radius_weights)
    assert card["input"]["pose_inputs"][-2:] == ["centroid_distance_m", "visible_radius_m"]
    cloud = compute_object_cloud(obs)
    radius = np.sqrt(np.mean(np.sum((cloud.points - cloud.points.mean(axis=0)) ** 2, axis=1)))
    assert cloud.radius == pytest.approx(radius)
    assert 0.005 < radius < 0.1  # a small object a few centimetres across
    camera = obs.to_frame(plan.candidates, "camera")
    distance = np.linalg.norm(camera.points - cloud.centroid, axis=1)

    def predict(r):
        columns = [compute_pose_features(camera), distance[:, None], np.full((len(camera), 1), r)]
        poses = np.round(np.concatenate(columns, axis=1), POSE_DECIMALS).astype(np.float32)
        thumbs = GQCNNPlanner(weights=radius_weights).thumbnails(obs, plan.candidates)
        x = torch.from_numpy(thumbs).unsqueeze(1)
        return model.predict(x, torch.from_numpy(poses)).double().numpy()

    tol = 1e-5 if cls is GQCNNPlanner else 0.2  # the dense form's windows are approximate
    assert np.allclose(predict(radius), plan.candidates.qualities, atol=tol)
    assert not np.allclose(predict(radius), predict(radius + 0.05), atol=1e-4)


def test_cem_keeps_the_authors_settings_and_is_deterministic(random_weights, obs):
    p = GQCNNPlanner(weights=random_weights, neighbour_px=0)
    params = p.get_params()
    assert (params["num_seed_samples"], params["num_gmm_samples"], params["num_iters"]) == (
        250,
        50,
        3,
    )
    assert (params["gmm_refit_p"], params["gmm_component_frac"], params["gmm_reg_covar"]) == (
        0.25,
        0.4,
        0.01,
    )
    a, b = p.plan(obs, rng=3), p.plan(obs, rng=3)
    assert np.array_equal(a.candidates.points, b.candidates.points)
    assert np.array_equal(a.candidates.qualities, b.candidates.qualities)
    c = p.plan(obs, rng=4)
    assert not np.array_equal(a.candidates.points, c.candidates.points)
    # The last iteration's GMM samples are the candidates (at most num_gmm_samples).
    assert len(a.candidates) <= 50
    seeds_only = GQCNNPlanner(weights=random_weights, num_iters=0).plan(obs, rng=3)
    assert len(seeds_only.candidates) == 250


def test_cem_qualities_are_the_networks_on_the_thumbnails(random_weights, obs):
    p = GQCNNPlanner(weights=random_weights, neighbour_px=0)
    plan = p.plan(obs, rng=0)
    thumbs = p.thumbnails(obs, plan.candidates)
    assert thumbs.shape == (len(plan.candidates), 32, 32) and thumbs.dtype == np.float32
    model, _ = load_planner_model(random_weights)
    camera = obs.to_frame(plan.candidates, "camera")
    from suctionkit.thumbnail import compute_pose_features

    poses = torch.from_numpy(compute_pose_features(camera))
    q = model.predict(torch.from_numpy(thumbs).unsqueeze(1), poses).double().numpy()
    assert np.allclose(q, plan.candidates.qualities, atol=1e-5)


def test_dense_scores_approximate_the_thumbnail_network(random_weights, obs):
    """The FC planner's windows sit within half a cell and half a rotation bin of each
    candidate's own thumbnail, so its scores track the thumbnail network's closely."""
    fc = FCGQCNNPlanner(weights=random_weights, num_angles=16, upsample=2)
    plan = fc.plan(obs, rng=0)
    cem = GQCNNPlanner(weights=random_weights, neighbour_px=0)
    exact = cem.score(obs, plan.candidates)
    dense = plan.candidates.qualities
    assert np.corrcoef(exact, dense)[0, 1] > 0.85
    assert np.median(np.abs(exact - dense)) < 0.05


def test_missing_torch_names_the_learn_extra(random_weights, monkeypatch):
    from suctionkit.errors import MissingExtraError

    monkeypatch.setitem(sys.modules, "torch", None)
    with pytest.raises(MissingExtraError, match=r"suctionkit\[learn\]"):
        load_planner_model(random_weights + "-other")


def test_a_mismatched_checkpoint_is_refused_by_the_planner(random_weights, obs, tmp_path):
    from suctionkit.learn import ModelCardError
    from suctionkit.learn.checkpoint import checkpoint_paths

    weights, card_path = checkpoint_paths(random_weights)
    card = json.loads(card_path.read_text())
    card["architecture_spec"]["merge_fc"] = 7
    (tmp_path / "bad.json").write_text(json.dumps(card))
    (tmp_path / "bad.safetensors").write_bytes(weights.read_bytes())
    with pytest.raises(ModelCardError, match="differs from the code"):
        GQCNNPlanner(weights=str(tmp_path / "bad")).plan(obs, rng=0)


def test_fc_planner_refuses_a_same_padded_network(obs, tmp_path):
    from suctionkit.errors import ConfigError
    from suctionkit.learn import GQCNN, save_model

    save_model(tmp_path / "paper", GQCNN("gqcnn-3.0"))
    with pytest.raises(ConfigError, match="valid"):
        FCGQCNNPlanner(weights=str(tmp_path / "paper")).plan(obs, rng=0)


def test_inspector_shows_the_thumbnail_the_network_saw(random_weights):
    import planners
    from suctionkit.inspector.app import Inspector, compute_network_input
    from suctionkit.mesh import create_box

    planners.register("gqcnn_random_test", GQCNNPlanner, overwrite=True)
    box = create_box((0.07, 0.05, 0.03), mass_kg=0.2, name="box_cube")
    params = {"gqcnn_random_test": {"weights": random_weights}}
    try:
        inspector = Inspector(
            box,
            planner="gqcnn_random_test",
            port=0,
            seed=5,
            run_config={"planner_params": params},
        )
        try:
            c = inspector.candidates
            assert c.error == "" and len(c) > 0
            assert inspector.gui_network_input.visible
            image = compute_network_input(
                inspector.scene, "gqcnn_random_test", c.grasps[c.chosen : c.chosen + 1],
                params["gqcnn_random_test"],
            )  # fmt: skip
            assert image.shape == (128, 128, 3) and image.dtype == np.uint8
            inspector.gui_planner.value = "planarity_centroid"  # no network: hidden
            assert not inspector.gui_network_input.visible
        finally:
            inspector.close()
    finally:
        planners.unregister("gqcnn_random_test")


def _bundled_names() -> set[str]:
    from suctionkit.objects.classes import MANIFEST_NAME

    root = Path(__file__).resolve().parents[1] / "fixtures" / "objects"
    return {e["name"] for e in json.loads((root / MANIFEST_NAME).read_text())["objects"]}


@pytest.mark.parametrize("name", SHIPPED_MODELS)
def test_shipped_models_load_and_their_cards_are_consistent(name):
    """Every shipped card: architecture, preset, metrics, label threshold; the retrained ones
    also say how their noise was applied and list no twin of a bundled test object."""
    from suctionkit.learn import DEFAULT_ARCHITECTURE, load_model, shipped_model_path
    from suctionkit.learn.checkpoint import checkpoint_paths

    path = shipped_model_path(name)
    weights, card_path = checkpoint_paths(path)
    assert weights.stat().st_size < 4e6  # a few MB at most
    model, card = load_model(path)  # checks spec, input size, checksum
    expected = "gqcnn-cpu-of-c" if name.startswith("gqcnn-dn3-centroid") else DEFAULT_ARCHITECTURE
    assert card["architecture"] == (
        "gqcnn-cpu-of-cr48" if name.startswith("gqcnn-dn3-cr48") else expected
    )
    training = card["training"]
    assert training["command"].startswith("suctionkit train --dataset")
    assert (
        training["preset"]
        == {
            "gqcnn-dn3": "dexnet3",
            "gqcnn-adv": "dexnet3-adv",
            "gqcnn-dn3-image": "dexnet3-image",
            "gqcnn-dn3-centroid": "dexnet3-image",
            "gqcnn-dn3-centroid-soft": "dexnet3-image",
            "gqcnn-dn3-centroid-lateral": "dexnet3-image",
            "gqcnn-dn3-centroid-physical": "dexnet3-image",
            "gqcnn-dn3-cr48": "dexnet3-image",
            "gqcnn-dn3-cr48-seed1": "dexnet3-image",
            "gqcnn-dn3-cr48-sealcal": "dexnet3-image",
            "gqcnn-dn3-cr48-sealcal-seed1": "dexnet3-image",
            "gqcnn-heap": "dexnet4-heap",
        }[name]
    )
    assert training["dataset_card"].startswith("# Dex-Net 3.0 suction dataset")
    assert isinstance(training["seed"], int)
    for metric in ("val_accuracy", "val_ap"):
        values = card["metrics"][metric]
        assert set(values) == {"image_wise", "object_wise"}
        assert all(0.0 <= v <= 1.0 for v in values.values())
    # Every shipped model was retrained on the calibrated labels (issue 16) at the re-derived
    # threshold 0.3 (docs/dataset.md), on objects of the training families only.
    # gqcnn's network fits the label's sample mean (train --target robustness), the rest the
    # binary label.
    soft = (
        "gqcnn-dn3-centroid-soft",
        "gqcnn-dn3-centroid-lateral",
        "gqcnn-dn3-centroid-physical",
        "gqcnn-dn3-cr48",
        "gqcnn-dn3-cr48-seed1",
        "gqcnn-dn3-cr48-sealcal",
        "gqcnn-dn3-cr48-sealcal-seed1",
    )
    target = "robustness" if name in soft else "binary"
    assert card["label"].get("target", "binary") == target
    assert card["label"]["threshold"] == 0.3
    noise = training["noise"]
    noise_free_dataset = name in ("gqcnn-dn3", "gqcnn-adv")
    assert noise["dataset"] == "none" if noise_free_dataset else noise["online"] == "none"
    objects = [o["name"] for o in training["dataset_config"]["generation"]["objects"]]
    families = {re.split(r"_s\d+_", o)[0] for o in objects}
    assert objects and not families & _bundled_names()
    norm = card["normalization"]
    assert float(model.image_std) == pytest.approx(norm["image_std"])


def test_weights_may_name_a_shipped_model():
    from suctionkit.learn import shipped_model_path

    planner = GQCNNPlanner(weights="gqcnn-dn3")
    assert planner.weights_path() == shipped_model_path("gqcnn-dn3")
    assert GQCNNPlanner(weights="runs/x/model").weights_path() == Path("runs/x/model")


def test_cem_final_samples_stay_spread_over_distinct_pixels(random_weights, obs):
    """The mixture is fitted in the elite set's standardised space, as the authors fit it, so
    the regulariser 0.01 is a hundredth of the elite variance, not 0.01 px^2: the last
    iteration's 50 draws land on many pixels, not the 2-5 that a pixel-space fit collapses to
    (measured on this scene, seeds 3-10: 5, 3, 4, 2, 5, 2, 3, 4 before; 21, 14, 8, 16, 14, 6,
    22, 9 after). A single run may converge tightly on its own, so the median is checked."""
    p = GQCNNPlanner(weights=random_weights)
    context = p._prepare(obs)
    v0, _, u0, _ = context.window
    counts = []
    for seed in range(3, 11):
        plan = p.plan(obs, rng=seed)
        camera = obs.to_frame(plan.candidates, "camera")
        pixels = np.rint(obs.intrinsics.project(camera.points)).astype(int)
        counts.append(len(np.unique(pixels, axis=0)))
        # Every candidate lies on a qualifying object pixel (the authors' segmask filter).
        assert context.ok[pixels[:, 1] - v0, pixels[:, 0] - u0].all()
    assert np.median(counts) >= 8, f"distinct pixels of the last 50 draws per seed: {counts}"


@pytest.fixture(scope="module")
def other_weights(tmp_path_factory):
    """A second random network with other weights and normalisation, for ensembles."""
    return save_random_network(
        tmp_path_factory.mktemp("weights2"), seed=1, image=(0.55, 0.03), pose_std=(0.06, 0.25)
    )


def test_an_ensemble_scores_the_mean_of_its_members(random_weights, other_weights, obs):
    """``weights=a+b`` (or a list) ranks grasps by the mean of the members' predictions, each
    member with its own normalisation; an ensemble of one network twice is that network."""
    grasps = GQCNNPlanner(weights=random_weights).plan(obs, rng=0).candidates
    qa = GQCNNPlanner(weights=random_weights).rank(obs, grasps)[1]
    qb = GQCNNPlanner(weights=other_weights).rank(obs, grasps)[1]
    assert not np.allclose(qa, qb)
    both = GQCNNPlanner(weights=f"{random_weights}+{other_weights}")
    assert both.weights_paths() == [Path(random_weights), Path(other_weights)]
    assert np.allclose(both.rank(obs, grasps)[1], (qa + qb) / 2, atol=1e-9)
    listed = GQCNNPlanner(weights=[other_weights, random_weights]).rank(obs, grasps)[1]
    assert np.allclose(listed, (qa + qb) / 2, atol=1e-9)
    twice = GQCNNPlanner(weights=[random_weights, random_weights]).plan(obs, rng=3)
    once = GQCNNPlanner(weights=random_weights).plan(obs, rng=3)
    assert np.array_equal(twice.candidates.points, once.candidates.points)


def test_ensemble_weights_are_validated_and_fc_refuses_them(random_weights):
    for bad in ("a++b", "+a", [], ["a", ""], 3):
        with pytest.raises(ValueError, match="weights"):
            GQCNNPlanner(weights=bad).plan(create_test_observation(rng=np.random.default_rng(0)))
    fc = FCGQCNNPlanner(weights=[random_weights, random_weights])
    with pytest.raises(ValueError, match="one network"):
        fc.fc_model()


def test_neighbour_mean_is_the_mean_over_the_pixel_and_its_eight_neighbours(random_weights, obs):
    """``neighbour_px=N`` scores a grasp by the mean of the network's quality at its pixel and
    at the 8 pixels N away (0 off the candidate field); ``neighbour_px=0`` is the plain
    planner."""
    from planners.learned import compute_candidate_field, grasps_at_pixels

    plain = GQCNNPlanner(weights=random_weights, neighbour_px=0)
    grasps = plain.plan(obs, rng=0).candidates[:6]
    # The paper's policy (neighbour_px 0) scores each grasp by the network alone.
    q_net = plain.qualities(
        obs,
        compute_candidate_field(obs, plain.max_approach_angle_deg, plain.margin_px),
        obs.to_frame(grasps, "camera"),
    )
    assert np.allclose(plain.rank(obs, grasps)[1], q_net, atol=1e-9)
    # gqcnn's default is 2; the other GQ-CNN planners keep the paper's 0.
    assert GQCNNPlanner().effective_neighbour_px() == 2
    assert GQCNNAdvPlanner().effective_neighbour_px() == 0
    q_plain = plain.rank(obs, grasps)[1]
    q_mean = GQCNNPlanner(weights=random_weights, neighbour_px=2).rank(obs, grasps)[1]
    ctx = compute_candidate_field(obs, plain.max_approach_angle_deg, plain.margin_px)
    v0, _, u0, _ = ctx.window
    camera = obs.to_frame(grasps, "camera")
    uv = np.rint(obs.intrinsics.project(camera.points)).astype(int)
    expected = []
    for (u, v), q0 in zip(uv, q_plain):
        total, off_field = q0, 0
        for dr in (-2, 0, 2):
            for dc in (-2, 0, 2):
                if dr == dc == 0:
                    continue
                r, c = v - v0 + dr, u - u0 + dc
                if 0 <= r < ctx.ok.shape[0] and 0 <= c < ctx.ok.shape[1] and ctx.ok[r, c]:
                    g = grasps_at_pixels(obs, ctx, [r], [c])
                    total += plain.qualities(obs, ctx, g)[0]
                else:
                    off_field += 1
        expected.append(total / 9)
    assert np.allclose(q_mean, expected, atol=1e-6)
    assert not np.allclose(q_mean, q_plain)
    with pytest.raises(Exception, match="neighbour_px"):
        GQCNNPlanner(weights=random_weights, neighbour_px=-1).plan(obs, rng=0)
