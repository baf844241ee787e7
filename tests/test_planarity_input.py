"""The ``footprint_rms_m`` GQ-CNN pose input (rule 23): the cup footprint's planarity on the
object's points, analytically on synthetic surfaces, in the dataset generator (an opt-in field
that changes no other field) and in the learned planners (the same number the dataset stores)."""

from __future__ import annotations

import numpy as np
import pytest

from suctionkit.dataset import DatasetConfig
from suctionkit.planarity import FOOTPRINT_RMS_CAP_M, compute_footprint_input

TINY = DatasetConfig(
    grasps_per_object=120, stable_poses=2, images_per_pose=2, seed=1, datapoints_per_file=64
)
"""test_dataset.py's tiny configuration."""

PITCH_M = 0.4e-3
"""Grid spacing of the synthetic clouds: about 15 points across the 7.5 mm cup radius."""


def surface(height, half_m=0.02, pitch_m=PITCH_M):
    """(M, 3) points ``(x, y, height(x, y))`` on a square grid, camera frame (z is depth)."""
    g = np.arange(-half_m, half_m + 1e-12, pitch_m)
    x, y = np.meshgrid(g, g, indexing="ij")
    x, y = x.ravel(), y.ravel()
    return np.stack([x, y, 0.6 + height(x, y)], axis=1)


def footprint_at(cloud, point=(0.0, 0.0)):
    """The input at ``point`` (x, y) on the cloud, approached along +z (into the image)."""
    p = np.array([[point[0], point[1], 0.6]])
    return compute_footprint_input(cloud, p, np.array([[0.0, 0.0, 1.0]]))[0]


def test_a_plane_reads_zero_and_a_tilted_plane_its_analytic_rms():
    """Flat: 0. Tilted by theta against the approach: the points' axial offsets are
    ``rho cos(phi) tan(theta)`` over the disc of radius r, whose RMS is ``r tan(theta) / 2``."""
    assert footprint_at(surface(lambda x, y: 0 * x)) == pytest.approx(0.0, abs=1e-9)
    theta = np.deg2rad(10.0)
    tilted = footprint_at(surface(lambda x, y: np.tan(theta) * x))
    assert tilted == pytest.approx(0.0075 * np.tan(theta) / 2, rel=0.03)


def test_a_corrugation_reads_its_amplitude_over_root_two():
    """A sine ridge of amplitude A and a wavelength well below the cup's disc: RMS about
    ``A / sqrt(2)``; the same ridge five times taller is capped at 5 mm."""
    a, wavelength = 0.8e-3, 3e-3
    ridge = footprint_at(surface(lambda x, y: a * np.sin(2 * np.pi * x / wavelength)))
    assert ridge == pytest.approx(a / np.sqrt(2), rel=0.1)
    tall = footprint_at(surface(lambda x, y: 10 * a * np.sin(2 * np.pi * x / wavelength)))
    assert tall == FOOTPRINT_RMS_CAP_M


def test_an_overhanging_footprint_takes_the_cap():
    """Half the disc off the edge of a flat face: unsupported, the cap, not the (zero) error of
    the half that is there."""
    cloud = surface(lambda x, y: 0 * x)
    edge = cloud[cloud[:, 0] <= 0.0]
    assert footprint_at(edge, (0.0, 0.0)) == FOOTPRINT_RMS_CAP_M
    assert footprint_at(edge, (-0.01, 0.0)) == pytest.approx(0.0, abs=1e-9)


def test_the_dataset_field_is_opt_in_and_changes_no_other_field(tmp_path):
    """``footprint_input``: one more field, in [0, cap], read under the evaluation sensor's
    noise from a stream of its own, so every other field is byte-equal to the run without it;
    the record of a run without it is as before."""
    from dataset_helpers import write_tiny_objects

    from suctionkit.dataset import generate_dataset, open_dataset
    from suctionkit.dataset.generate import FIELDS

    specs = write_tiny_objects(tmp_path / "objects")
    config = TINY.replace(grasp_source="image", grasps_per_image=40)
    generate_dataset(specs, tmp_path / "plain", config)
    generate_dataset(specs, tmp_path / "fp", config.replace(footprint_input=True))
    plain, fp = open_dataset(tmp_path / "plain"), open_dataset(tmp_path / "fp")
    assert plain.num_datapoints == fp.num_datapoints > 50
    assert "footprint_rms_m" not in plain.fields
    for field in FIELDS:
        np.testing.assert_array_equal(fp.load_field(field), plain.load_field(field), field)
    rms = fp.load_field("footprint_rms_m")
    assert rms.dtype == np.float32
    assert np.all((rms >= 0) & (rms <= FOOTPRINT_RMS_CAP_M + 1e-9))
    # Flat faces of the tiny boxes read near the sensor's noise, edges at the cap: both occur.
    assert np.mean(rms < 2.5e-3) > 0.2 and np.any(rms == np.float32(FOOTPRINT_RMS_CAP_M))
    assert fp.config["generation"]["config"]["footprint_input"] is True
    assert "footprint_input" not in plain.config["generation"]["config"]


def test_an_architecture_reading_the_footprint_refuses_a_dataset_without_it(tmp_path):
    pytest.importorskip("torch")
    from dataset_helpers import write_tiny_objects

    from suctionkit.dataset import generate_dataset
    from suctionkit.errors import ConfigError
    from suctionkit.learn import TrainConfig, train
    from suctionkit.learn.networks import get_architecture

    spec = get_architecture("gqcnn-cpu-of-cr48-fp")
    assert spec.pose_inputs[-1] == "footprint_rms_m" and spec.crop_px == 48
    specs = write_tiny_objects(tmp_path / "objects")
    generate_dataset(specs, tmp_path / "plain", TINY.replace(grasp_source="image", crop_px=48))
    with pytest.raises(ConfigError, match="footprint_rms_m"):
        train(tmp_path / "plain", tmp_path / "run", TrainConfig(architecture=spec.name))


def test_the_planners_feed_the_footprint_the_dataset_would_store(tmp_path):
    """``gqcnn`` with a ``-fp`` network: its pose input is
    :func:`compute_footprint_input` on the segmented object's cloud, the qualities are the
    network's on exactly those inputs, and the input matters."""
    torch = pytest.importorskip("torch")
    pytest.importorskip("safetensors")
    from planners.learned import POSE_DECIMALS, GQCNNPlanner, load_planner_model
    from planners.pointcloud import PlanarityCentroidPlanner, compute_object_cloud
    from planners.testing import check_planner, create_test_observation
    from suctionkit.learn import GQCNN, save_model
    from suctionkit.thumbnail import compute_pose_features

    torch.manual_seed(4)
    model = GQCNN("gqcnn-cpu-of-cr48-fp")
    model.set_normalization(0.5, 0.02, [0.5, 0.0, 0.03, 0.03, 2e-3], [0.05, 0.3, 0.02, 0.01, 1e-3])
    path = tmp_path / "fp"
    save_model(path, model)
    obs = create_test_observation(rng=np.random.default_rng(5))
    planner = GQCNNPlanner(weights=str(path), neighbour_px=0)
    check_planner(planner, obs)
    model, card = load_planner_model(str(path))
    assert card["input"]["pose_inputs"][-1] == "footprint_rms_m"
    # Planarity-centroid's candidates: faces and edges alike (the random network's own plan
    # climbs to an edge, where every footprint is unsupported).
    grasps = obs.to_frame(PlanarityCentroidPlanner().plan(obs, rng=0).candidates, "camera")
    _, qualities = planner.rank(obs, grasps)
    cloud = compute_object_cloud(obs)
    rms = compute_footprint_input(cloud.points, grasps.points, grasps.approaches)
    assert np.all(rms <= FOOTPRINT_RMS_CAP_M)
    assert np.any(rms < 1e-3) and np.any(rms == FOOTPRINT_RMS_CAP_M)
    distance = np.linalg.norm(grasps.points - cloud.centroid, axis=1)
    thumbs = planner.thumbnails(obs, grasps)
    camera = grasps

    def predict(footprint):
        columns = [
            compute_pose_features(camera),
            distance[:, None],
            np.full((len(camera), 1), cloud.radius),
            footprint[:, None],
        ]
        poses = np.round(np.concatenate(columns, axis=1), POSE_DECIMALS).astype(np.float32)
        x = torch.from_numpy(thumbs).unsqueeze(1)
        return model.predict(x, torch.from_numpy(poses)).double().numpy()

    assert np.allclose(predict(rms), qualities, atol=1e-5)
    assert not np.allclose(predict(rms), predict(rms + 3e-3), atol=1e-4)
