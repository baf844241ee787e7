"""GQ-CNN networks, checkpoints, augmentation and training (suctionkit.learn), on tiny data."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("safetensors")

from suctionkit.errors import ConfigError  # noqa: E402
from suctionkit.learn import (  # noqa: E402
    ARCHITECTURES,
    GQCNN,
    ModelCardError,
    TrainConfig,
    add_depth_noise,
    fully_convolutional,
    fuse_for_inference,
    load_card,
    load_model,
    save_model,
    symmetrize,
    train,
)
from suctionkit.learn.networks import count_macs, count_parameters, get_architecture  # noqa: E402

# Small batches: one thread is faster, and two threads stall on a loaded 2-core machine.
torch.set_num_threads(1)


def make_tiny_dataset(root, n=600, seed=0, per_file=100, noise=None, crop_px=96):
    """Planar thumbnails; a depth step through the grasp column makes a bad grasp.

    Written with suctionkit.dataset.write_dataset in the authors' layout, with image-wise and
    object-wise splits.
    """
    from suctionkit.dataset import write_dataset

    rng = np.random.default_rng(seed)
    r = np.arange(32) - 15.5
    R, C = np.meshgrid(r, r, indexing="ij")
    depth = rng.uniform(0.5, 0.7, n)
    tilt = rng.uniform(-3e-4, 3e-4, n)
    edge = rng.random(n) < 0.5
    offset = rng.uniform(-4, 4, n)
    ims = depth[:, None, None] + tilt[:, None, None] * R
    ims = ims + np.where(edge[:, None, None] & (C[None] > offset[:, None, None]), 0.02, 0.0)
    poses = np.zeros((n, 7), np.float32)
    poses[:, 2] = depth
    poses[:, 4] = rng.uniform(0, 0.5, n)
    rwr = np.where(edge, rng.uniform(0, 0.15, n), rng.uniform(0.3, 0.8, n)).astype(np.float32)
    obj = (np.arange(n) // 20).astype(np.int32)
    img = (np.arange(n) // 5).astype(np.int32)
    arrays = {
        "depth_ims_tf_table": ims.astype(np.float32)[..., None],
        "hand_poses": poses,
        "robust_suction_wrench_resistance": rwr,
        "seal": (~edge).astype(np.uint8),
        "obj_labels": obj,
        "pose_labels": obj,
        "image_labels": img,
    }
    images = np.unique(img)
    val_images = rng.choice(images, len(images) // 5, replace=False)
    objects = np.unique(obj)
    val_objects = rng.choice(objects, len(objects) // 5, replace=False)
    iv = np.isin(img, val_images)
    ov = np.isin(obj, val_objects)
    splits = {
        "image_wise": (np.flatnonzero(~iv), np.flatnonzero(iv)),
        "object_wise": (np.flatnonzero(~ov), np.flatnonzero(ov)),
    }
    config = {"label_threshold": 0.2, "preset": "tiny-test"}
    if noise is not None:  # as our generator records it
        config["generation"] = {"config": {"noise": noise, "crop_px": crop_px, "out_px": 32}}
    write_dataset(root, arrays, config, datapoints_per_file=per_file, splits=splits)
    (root / "README.md").write_text("# tiny test dataset\n")
    return root


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    return make_tiny_dataset(tmp_path_factory.mktemp("tiny") / "ds")


def _batch(n=8, seed=0, num_pose_inputs=2):
    g = torch.Generator().manual_seed(seed)
    images = 0.6 + 0.01 * torch.rand((n, 1, 32, 32), generator=g)
    columns = [0.6 + 0.01 * torch.rand(n, generator=g), torch.rand(n, generator=g)]
    columns += [0.05 * torch.rand(n, generator=g) for _ in range(num_pose_inputs - 2)]
    return images, torch.stack(columns, 1)


@pytest.mark.parametrize("name", sorted(ARCHITECTURES))
def test_every_architecture_maps_a_batch_to_two_logits(name):
    model = GQCNN(name).eval()
    images, poses = _batch(num_pose_inputs=model.spec.num_pose_inputs)
    logits = model(images, poses)
    assert logits.shape == (8, 2) and logits.dtype == torch.float32
    assert torch.equal(model(images[:, 0], poses), logits)  # (N, 32, 32) accepted too
    p = model.predict(images, poses)
    assert p.shape == (8,) and bool(((p >= 0) & (p <= 1)).all())
    with pytest.raises(ValueError, match="thumbnails"):
        model(torch.zeros(2, 1, 16, 16), torch.zeros(2, 2))


def test_paper_architecture_has_the_papers_size():
    model = GQCNN("gqcnn-3.0")
    assert 5.5e6 < count_parameters(model) < 5.7e6  # "5.6 M parameters"
    assert any(isinstance(m, torch.nn.LocalResponseNorm) for m in model.modules())
    cheap = count_macs(ARCHITECTURES["gqcnn-cpu"])
    assert count_macs(ARCHITECTURES["gqcnn-3.0"]) > 50 * cheap


def test_unknown_architecture_suggests_the_closest():
    with pytest.raises(ConfigError, match="did you mean 'gqcnn-cpu'"):
        GQCNN("gqcnn-cpv")


def test_batch_norm_folding_keeps_the_outputs():
    torch.manual_seed(0)
    model = GQCNN("gqcnn-cpu")
    model.train()
    for _ in range(3):  # give the running statistics non-trivial values
        model(*_batch(32, seed=1))
    model.eval()
    fused = fuse_for_inference(model)
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fused.modules())
    images, poses = _batch(16, seed=2)
    assert torch.allclose(fused(images, poses), model(images, poses), atol=1e-5)


@pytest.mark.parametrize("kernel", [2, 3])
def test_slice_max_pool_is_max_pool_exactly(kernel):
    from suctionkit.learn.networks import SliceMaxPool2d

    gen = torch.Generator().manual_seed(kernel)
    x = torch.randn((3, 4, 13, 10), generator=gen)
    x[0, 1, 2, 3] = float("nan")
    x[1, 2, 4, 5] = float("inf")
    x[2, :, :6, :6] = 0.25  # ties, as on a flat table
    got, want = SliceMaxPool2d(kernel)(x), torch.nn.MaxPool2d(kernel, kernel)(x)
    assert got.shape == want.shape == (3, 4, 13 // kernel, 10 // kernel)
    assert torch.equal(torch.isnan(got), torch.isnan(want))
    assert torch.equal(torch.nan_to_num(got), torch.nan_to_num(want))


def test_the_inference_copy_pools_by_slices_with_the_same_outputs():
    from suctionkit.learn.networks import SliceMaxPool2d

    torch.manual_seed(0)
    model = GQCNN("gqcnn-cpu-of-cr48").eval()
    fused = fuse_for_inference(model)
    plain = fuse_for_inference(model, slice_pool=False)
    assert any(isinstance(m, SliceMaxPool2d) for m in fused.modules())
    assert not any(isinstance(m, torch.nn.MaxPool2d) for m in fused.modules())
    assert any(isinstance(m, torch.nn.MaxPool2d) for m in plain.modules())
    assert any(isinstance(m, torch.nn.MaxPool2d) for m in model.modules())  # training keeps it
    images, poses = _batch(16, seed=3, num_pose_inputs=model.spec.num_pose_inputs)
    assert torch.equal(fused(images, poses), plain(images, poses))


def test_fully_convolutional_form_scores_every_window_like_the_thumbnail_network():
    torch.manual_seed(0)
    model = GQCNN("gqcnn-cpu").eval()
    model.set_normalization(0.6, 0.02, [0.6, 0.0], [0.05, 0.3])
    fc = fully_convolutional(model)
    image = 0.6 + 0.02 * torch.rand((1, 1, 48, 44))
    feats = fc.dense_features(image)
    s = fc.stride
    assert feats.shape[2:] == ((48 - 32) // s + 1, (44 - 32) // s + 1)
    pose = torch.tensor([[0.61, 0.2]])
    for i, j in [(0, 0), (2, 1), (feats.shape[2] - 1, feats.shape[3] - 1)]:
        window = image[:, :, i * s : i * s + 32, j * s : j * s + 32]
        expected = model.predict(window, pose)
        got = fc.head(feats[:, :, i, j], pose)
        assert torch.allclose(got, expected, atol=1e-5)


def test_fully_convolutional_form_refuses_same_padding():
    with pytest.raises(ConfigError, match="valid"):
        fully_convolutional(GQCNN("gqcnn-3.0"))


def test_overfits_a_tiny_batch_to_100_percent():
    torch.manual_seed(0)
    model = GQCNN("gqcnn-cpu")
    images, poses = _batch(32, seed=3)
    labels = torch.arange(32) % 2
    images = images + 0.01 * labels.view(-1, 1, 1, 1) * torch.linspace(0, 1, 32).view(1, 1, 1, 32)
    model.set_normalization(0.605, 0.005, [0.605, 0.5], [0.003, 0.3])
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    for _ in range(150):
        loss = torch.nn.functional.cross_entropy(model(images, poses), labels)
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    assert bool((model(images, poses).argmax(1) == labels).all())


def test_checkpoint_round_trip_is_bit_exact(tmp_path):
    torch.manual_seed(0)
    model = GQCNN("gqcnn-cpu")
    model.set_normalization(0.61, 0.03, [0.6, 0.01], [0.05, 0.3])
    model.train()
    model(*_batch(16))  # non-default batch-norm statistics
    model.eval()
    path = save_model(tmp_path / "m", model, {"metrics": {"val_accuracy": {"image_wise": 0.5}}})
    assert path.name == "m.safetensors" and (tmp_path / "m.json").is_file()
    loaded, card = load_model(tmp_path / "m.json")
    for (k, a), (k2, b) in zip(model.state_dict().items(), loaded.state_dict().items()):
        assert k == k2 and torch.equal(a, b), k
    images, poses = _batch(8)
    assert torch.equal(loaded(images, poses), model(images, poses))
    assert card["metrics"]["val_accuracy"]["image_wise"] == 0.5
    assert card["normalization"]["image_std"] == pytest.approx(0.03)
    assert card["architecture"] == "gqcnn-cpu" and card["input"]["size_px"] == 32


def _saved(tmp_path, name="gqcnn-cpu"):
    model = GQCNN(name)
    save_model(tmp_path / "m", model)
    return tmp_path / "m.json"


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda c: c.update(architecture="gqcnn-nope"), "unknown GQ-CNN architecture"),
        (lambda c: c["architecture_spec"].update(image_fc=64), "differs from the code"),
        (lambda c: c["input"].update(size_px=48), "does not match architecture"),
        (lambda c: c.update(format_version=99), "format_version"),
        (lambda c: c.update(weights_sha256="0" * 64), "checksum"),
    ],
)
def test_a_mismatched_card_is_refused(tmp_path, edit, message):
    card_path = _saved(tmp_path)
    card = json.loads(card_path.read_text())
    edit(card)
    card_path.write_text(json.dumps(card))
    with pytest.raises(ModelCardError, match=message):
        load_model(card_path)


def test_weights_of_another_architecture_are_refused(tmp_path):
    _saved(tmp_path, "gqcnn-cpu-wide")
    card_path = tmp_path / "m.json"
    card = json.loads(card_path.read_text())
    small = GQCNN("gqcnn-cpu")
    card["architecture"] = "gqcnn-cpu"
    card["architecture_spec"] = small.spec.to_dict()
    card.pop("weights_sha256")
    card_path.write_text(json.dumps(card))
    with pytest.raises(ModelCardError, match="do not fit architecture"):
        load_model(card_path)


def test_a_pickle_is_never_loaded(tmp_path):
    card_path = _saved(tmp_path)
    weights = tmp_path / "m.safetensors"
    weights.write_bytes(pickle.dumps(GQCNN("gqcnn-cpu").state_dict()))
    card = json.loads(card_path.read_text())
    card.pop("weights_sha256")
    card_path.write_text(json.dumps(card))
    with pytest.raises(ModelCardError, match="safetensors"):
        load_model(card_path)
    with pytest.raises(ModelCardError, match="does not exist"):
        load_card(tmp_path / "other")


def test_a_flip_changes_that_rows_angle_only():
    n = 256
    images, poses = _batch(n, seed=4)
    poses[:, 1] = torch.linspace(0.05, 0.5, n)
    g = torch.Generator().manual_seed(0)
    out, new_poses = symmetrize(images, poses, g)
    assert torch.equal(new_poses[:, 0], poses[:, 0])  # depth never changes
    negated = new_poses[:, 1] < 0
    assert torch.equal(new_poses[:, 1].abs(), poses[:, 1])
    assert 0.3 < float(negated.float().mean()) < 0.7  # per row, not per batch
    for i in range(n):
        a, b = images[i, 0], out[i, 0]
        candidates = {
            (False, False): a,
            (False, True): a.flip(1),
            (True, False): a.flip(0),
            (True, True): a.flip(0).flip(1),
        }
        matches = [k for k, v in candidates.items() if torch.equal(v, b)]
        assert matches, f"row {i} is not a flip of its input"
        # Upside-down (alone or as the 180 degree rotation) negates this row's angle.
        assert any(k[0] == bool(negated[i]) for k in matches)


def test_depth_noise_keeps_missing_pixels_and_has_the_papers_scale():
    n = 2000
    images = torch.full((n, 1, 32, 32), 0.6)
    images[:, :, :4] = 0.0  # missing rows
    poses = torch.stack([torch.full((n,), 0.6), torch.zeros(n)], 1)
    g = torch.Generator().manual_seed(0)
    out, new_poses = add_depth_noise(images, poses, g)
    assert bool((out[:, :, :4] == 0).all())
    from suctionkit.noise import DepthNoise

    only_gamma = DepthNoise(gp_enabled=False)
    scaled, p = add_depth_noise(images, poses, torch.Generator().manual_seed(1), only_gamma)
    alpha = scaled[:, 0, 10, 10] / 0.6
    assert float(alpha.mean()) == pytest.approx(1.0, abs=0.003)
    assert float(alpha.std()) == pytest.approx(np.sqrt(1000) * 0.001, rel=0.1)
    assert torch.allclose(p[:, 0], scaled[:, 0, 10, 10])  # gripper depth scaled alike
    residual = out[:, 0, 4:] - 0.6 * (out[:, 0, 4:].mean(dim=(1, 2), keepdim=True) / 0.6)
    assert 0.002 < float(residual.std()) < 0.006  # sigma 5 mm field (not std-preserving)
    assert torch.equal(new_poses[:, 1], poses[:, 1])


def test_training_writes_checkpoint_metrics_and_plots(tiny_dataset, tmp_path):
    out = tmp_path / "run"
    card = train(tiny_dataset, out, TrainConfig(epochs=2, seed=1, num_threads=1), command="test")
    for name in (
        "model.safetensors",
        "model.json",
        "metrics.csv",
        "metrics.json",
        "curves.png",
        "pr.png",
    ):
        assert (out / name).is_file(), name
    history = json.loads((out / "metrics.json").read_text())
    assert [h["epoch"] for h in history] == [1, 2]
    assert {"train_loss", "image_wise_val_accuracy", "object_wise_val_ap"} <= set(history[0])
    metrics = card["metrics"]
    assert set(metrics["val_accuracy"]) == {"image_wise", "object_wise"}
    assert all(0 <= v <= 1 for v in metrics["val_accuracy"].values())
    assert card["label"]["threshold"] == 0.2  # from the dataset's config.json
    assert card["training"]["command"] == "test" and card["training"]["seed"] == 1
    assert card["training"]["preset"] == "tiny-test"
    assert card["training"]["dataset_card"].startswith("# tiny test dataset")
    model, loaded = load_model(out / "model")
    assert loaded == card


def test_training_is_deterministic_and_resumes_to_the_same_weights(tiny_dataset, tmp_path):
    config = TrainConfig(epochs=2, seed=3, num_threads=1, threshold=0.25)
    train(tiny_dataset, tmp_path / "a", config)
    train(tiny_dataset, tmp_path / "b", config.replace(epochs=1))
    train(tiny_dataset, tmp_path / "b", config)  # resumes after epoch 1
    a, card_a = load_model(tmp_path / "a" / "model")
    b, card_b = load_model(tmp_path / "b" / "model")
    for (k, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items()):
        assert torch.equal(x, y), k
    assert card_a["metrics"] == card_b["metrics"]
    assert card_a["label"]["threshold"] == 0.25


def test_ema_at_decay_zero_is_the_last_step_and_an_ema_run_resumes_to_the_same_average(
    tiny_dataset, tmp_path
):
    config = TrainConfig(epochs=2, seed=3, num_threads=1)
    plain = train(tiny_dataset, tmp_path / "plain", config)
    zero = train(tiny_dataset, tmp_path / "zero", config.replace(ema_decay=0.0))
    a, _ = load_model(tmp_path / "plain" / "model")
    b, _ = load_model(tmp_path / "zero" / "model")
    for (k, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items()):
        assert torch.equal(x, y), k  # lerp with weight 1 is the raw weights exactly
    assert zero["metrics"]["val_ap"] == plain["metrics"]["val_ap"]

    ema = config.replace(ema_decay=0.9)
    whole = train(tiny_dataset, tmp_path / "ema", ema)
    train(tiny_dataset, tmp_path / "ema2", ema.replace(epochs=1))
    resumed = train(tiny_dataset, tmp_path / "ema2", ema)  # resumes after epoch 1
    c, _ = load_model(tmp_path / "ema" / "model")
    d, _ = load_model(tmp_path / "ema2" / "model")
    for (k, x), (_, y) in zip(c.state_dict().items(), d.state_dict().items()):
        assert torch.equal(x, y), k
    assert whole["metrics"] == resumed["metrics"]
    assert whole["training"]["config"]["ema_decay"] == 0.9
    # The average is not the last step's weights, and the raw weights are kept for resuming.
    state = json.loads((tmp_path / "ema" / "state" / "state.json").read_text())
    assert set(state["files"]) == {"weights", "optimizer", "average"}
    conv = next(k for k in a.state_dict() if k.endswith("weight"))
    assert not torch.equal(a.state_dict()[conv], c.state_dict()[conv])
    with pytest.raises(ConfigError, match="ema_decay"):
        TrainConfig(ema_decay=1.0)


def test_a_run_stopped_while_saving_resumes_to_the_same_weights(
    tiny_dataset, tmp_path, monkeypatch
):
    """Stopped after epoch 2's model/ and state tensors were written but before its
    state.json: the run resumes from epoch 1's state, not from model/ (one epoch ahead), and
    ends where an uninterrupted run ends. A run whose model/ and state.json disagree and that
    has no stamped files (saved before they existed) is refused, not resumed from model/."""
    import os

    from suctionkit.learn import training

    config = TrainConfig(epochs=2, seed=3, num_threads=1, ema_decay=0.9)
    train(tiny_dataset, tmp_path / "whole", config)
    real_replace = os.replace
    commits = []

    def stop_at_the_second_commit(src, dst):
        if str(dst).endswith("state.json"):
            commits.append(dst)
            if len(commits) == 2:
                raise KeyboardInterrupt
        real_replace(src, dst)

    monkeypatch.setattr(training.os, "replace", stop_at_the_second_commit)
    with pytest.raises(KeyboardInterrupt):
        train(tiny_dataset, tmp_path / "stopped", config)
    monkeypatch.setattr(training.os, "replace", real_replace)
    folder = tmp_path / "stopped"
    assert json.loads((folder / "state" / "state.json").read_text())["epoch"] == 1
    assert json.loads((folder / "model.json").read_text())["metrics"]["epochs"] == 2
    train(tiny_dataset, folder, config)
    a, _ = load_model(tmp_path / "whole" / "model")
    b, _ = load_model(folder / "model")
    for (k, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items()):
        assert torch.equal(x, y), k
    assert sorted(p.name for p in (folder / "state").glob("*.safetensors")) == [
        "average.e2.safetensors", "optimizer.e2.safetensors", "weights.e2.safetensors"
    ]  # fmt: skip
    state = json.loads((folder / "state" / "state.json").read_text())
    del state["files"]
    state["epoch"] = 1
    (folder / "state" / "state.json").write_text(json.dumps(state))
    with pytest.raises(ConfigError, match="stopped while saving"):
        train(tiny_dataset, folder, config.replace(epochs=3))


def test_a_run_resumes_with_another_thread_count_but_not_other_settings(tiny_dataset, tmp_path):
    config = TrainConfig(epochs=1, seed=3, num_threads=1)
    train(tiny_dataset, tmp_path / "run", config)
    card = train(tiny_dataset, tmp_path / "run", config.replace(epochs=2, num_threads=2))
    assert card["metrics"]["epochs"] == 2
    with pytest.raises(ConfigError, match="other settings"):
        train(tiny_dataset, tmp_path / "run", config.replace(epochs=3, target="robustness"))


@pytest.mark.slow
def test_training_learns_the_tiny_task(tiny_dataset, tmp_path):
    config = TrainConfig(epochs=20, seed=0, num_threads=1, split="image_wise", noise="none")
    card = train(tiny_dataset, tmp_path / "run", config)
    assert card["metrics"]["val_accuracy"]["image_wise"] > 0.9
    assert card["metrics"]["val_ap"]["image_wise"] > 0.9


def test_training_refuses_bad_input(tiny_dataset, tmp_path):
    with pytest.raises(ConfigError, match="split"):
        TrainConfig(split="random")
    with pytest.raises(ConfigError, match="threshold"):
        TrainConfig(threshold=1.5)
    with pytest.raises(ConfigError, match="architecture"):
        TrainConfig(architecture="nope")
    train(tiny_dataset, tmp_path / "run", TrainConfig(epochs=1, num_threads=1))
    with pytest.raises(ConfigError, match="other settings"):
        train(tiny_dataset, tmp_path / "run", TrainConfig(epochs=1, num_threads=1, seed=5))
    from suctionkit.dataset import write_dataset

    write_dataset(tmp_path / "bad", {"hand_poses": np.zeros((4, 7), np.float32)})
    with pytest.raises(ConfigError, match="lacks the field"):
        train(tmp_path / "bad", tmp_path / "run2", TrainConfig(epochs=1))


def test_training_refuses_thumbnails_of_another_crop(tmp_path):
    """A planner cuts ``spec.crop_px`` px crops down to 32 px; a network trained on thumbnails of
    another crop would see every object at the wrong size, so training refuses the pair."""
    fine = make_tiny_dataset(tmp_path / "fine", n=200, noise="none", crop_px=48)
    refused = r"48 px crops.*'gqcnn-cpu-of' reads 32 px thumbnails of 96"
    with pytest.raises(ConfigError, match=refused):
        train(fine, tmp_path / "run", TrainConfig(epochs=1, num_threads=1))
    pairs = (("gqcnn-cpu-of-c48", "gqcnn-cpu-of-c"), ("gqcnn-cpu-of-cr48", "gqcnn-cpu-of-cr"))
    for fine, coarse in pairs:
        assert get_architecture(fine).crop_px == 48 and get_architecture(coarse).crop_px == 96
        assert get_architecture(fine).pose_inputs == get_architecture(coarse).pose_inputs


def test_cli_train_records_the_command_and_exports(tiny_dataset, tmp_path, capsys):
    from suctionkit.cli import main

    out, export = tmp_path / "run", tmp_path / "shipped" / "m"
    argv = ["train", "--dataset", str(tiny_dataset), "--out", str(out), "--epochs", "1"]
    argv += ["--threads", "1", "--seed", "2", "--no-progress", "--export", str(export)]
    argv += ["--ema-decay", "0.5"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "image_wise: val accuracy" in printed and "object_wise" in printed
    _, card = load_model(export)
    assert card["training"]["command"].startswith("suctionkit train --dataset")
    assert "--seed 2" in card["training"]["command"] and card["training"]["seed"] == 2
    # Every option that changes the weights is in the recorded command (it reproduces them).
    assert "--ema-decay 0.5" in card["training"]["command"]
    assert card["training"]["config"]["ema_decay"] == 0.5
    assert main(["train", "--dataset", str(tmp_path / "nope"), "--out", str(out)]) == 2
    assert "is not a folder" in capsys.readouterr().err


def test_trains_on_the_authors_layout_without_a_seal_field(tmp_path):
    """The authors' Dex-Net 3.0 tensors have no ``seal`` field and their own config keys; the
    label is then ``robust_suction_wrench_resistance > threshold``."""
    from suctionkit.dataset import open_dataset, write_dataset

    ours = open_dataset(make_tiny_dataset(tmp_path / "ours", n=300))
    fields = [f for f in ours.fields if f != "seal"]
    arrays = {f: ours.load_field(f) for f in fields}
    splits = {name: ours.split(name) for name in ("image_wise", "object_wise")}
    write_dataset(tmp_path / "authors", arrays, {"dataset_dir": "x"}, 1000, splits)
    card = train(tmp_path / "authors", tmp_path / "run", TrainConfig(epochs=1, num_threads=1))
    assert card["label"]["threshold"] == 0.2  # no label_threshold in their config: default
    assert set(card["metrics"]["val_accuracy"]) == {"image_wise", "object_wise"}


def test_offset_free_network_ignores_a_constant_depth_offset_and_has_an_exact_dense_form():
    torch.manual_seed(0)
    model = GQCNN("gqcnn-cpu-of")
    model.train()
    model(*_batch(16, seed=5))
    model.eval()
    images, poses = _batch(4, seed=6)
    with torch.no_grad():
        a = model.image_features(model.normalize_images(images, poses))
        b = model.image_features(model.normalize_images(images + 0.05, poses))
        assert torch.allclose(a, b, atol=1e-5)
        fc = fully_convolutional(model)
        image = 0.6 + 0.02 * torch.rand((1, 1, 40, 40))
        window = image[:, :, 4:36, 8:40]
        expected = model.predict(window, poses[:1])
        assert torch.allclose(fc.head(fc.dense_features(image)[:, :, 1, 2], poses[:1]), expected,
                              atol=1e-5)  # fmt: skip


def test_centroid_distance_input_is_learned_and_required(tiny_dataset, tmp_path):
    """``gqcnn-cpu-of-c`` reads the ``centroid_distance_m`` field as a third pose input: on a
    task decided by that distance alone it learns what the default network cannot see; a
    dataset without the field is refused by name; flips and noise leave the distance alone."""
    from suctionkit.dataset import write_dataset

    with pytest.raises(ConfigError, match="centroid_distance_m"):
        train(tiny_dataset, tmp_path / "refused", TrainConfig(architecture="gqcnn-cpu-of-c"))
    with pytest.raises(ConfigError, match="visible_radius_m"):
        train(tiny_dataset, tmp_path / "refused-r", TrainConfig(architecture="gqcnn-cpu-of-cr"))

    rng = np.random.default_rng(3)
    n = 600
    distance = rng.uniform(0.0, 0.05, n).astype(np.float32)
    near = distance < 0.02
    poses = np.zeros((n, 7), np.float32)
    poses[:, 2] = rng.uniform(0.5, 0.7, n)
    poses[:, 4] = rng.uniform(0, 0.5, n)
    images = (poses[:, 2, None, None] + rng.normal(0, 1e-3, (n, 32, 32))).astype(np.float32)
    img = (np.arange(n) // 5).astype(np.int32)
    val = np.isin(img, rng.choice(np.unique(img), len(np.unique(img)) // 5, replace=False))
    arrays = {
        "depth_ims_tf_table": images[..., None],
        "hand_poses": poses,
        "robust_suction_wrench_resistance": np.where(near, 0.6, 0.05).astype(np.float32),
        "seal": np.ones(n, np.uint8),
        "obj_labels": img,
        "pose_labels": img,
        "image_labels": img,
        "centroid_distance_m": distance,
    }
    root = tmp_path / "ds"
    split = (np.flatnonzero(~val), np.flatnonzero(val))
    write_dataset(
        root,
        arrays,
        {"label_threshold": 0.2},
        datapoints_per_file=200,
        splits={"image_wise": split, "object_wise": split},
    )
    config = TrainConfig(
        epochs=15,
        seed=0,
        num_threads=1,
        split="image_wise",
        noise="none",
        architecture="gqcnn-cpu-of-c",
    )
    card = train(root, tmp_path / "run", config)
    assert card["input"]["pose_inputs"] == [
        "gripper_depth_m",
        "approach_angle_rad",
        "centroid_distance_m",
    ]
    assert card["metrics"]["val_ap"]["image_wise"] > 0.9
    blind = train(root, tmp_path / "blind", config.replace(architecture="gqcnn-cpu-of"))
    assert blind["metrics"]["val_ap"]["image_wise"] < 0.8

    images_t, poses_t = _batch(64, seed=2, num_pose_inputs=3)
    g = torch.Generator().manual_seed(0)
    flipped, noisy = symmetrize(images_t, poses_t, g)[1], add_depth_noise(images_t, poses_t, g)[1]
    for out_poses in (flipped, noisy):
        assert torch.equal(out_poses[:, 2], poses_t[:, 2])


def test_one_noise_model_per_path():
    """A noise-free dataset gets the evaluation sensor's noise online; a noisy one gets none,
    and more is refused unless forced."""
    from suctionkit.learn.augment import create_thumbnail_noise
    from suctionkit.learn.training import resolve_training_noise
    from suctionkit.sensor import DEFAULT_DEPTH_NOISE_PRESET, create_depth_noise

    assert resolve_training_noise("auto", "none") == DEFAULT_DEPTH_NOISE_PRESET
    assert resolve_training_noise("auto", None) == DEFAULT_DEPTH_NOISE_PRESET  # authors' data
    assert resolve_training_noise("auto", "carmine") == "none"
    assert resolve_training_noise("none", "carmine") == "none"
    assert resolve_training_noise("paper", "none") == "paper"
    with pytest.raises(ConfigError, match="already carry 'carmine' noise"):
        resolve_training_noise("paper", "carmine")
    assert resolve_training_noise("gp", "carmine", force=True) == "gp"
    # The sensor's model in thumbnail pixels: same sigma and Gamma, grid 4 image px -> 4/3.
    sensor = create_depth_noise(DEFAULT_DEPTH_NOISE_PRESET)
    thumb = create_thumbnail_noise(DEFAULT_DEPTH_NOISE_PRESET, 96, 32)
    assert thumb.gp_sigma_m == sensor.gp_sigma_m and thumb.gamma_enabled == sensor.gamma_enabled
    assert thumb.gp_rescale_factor == pytest.approx(sensor.gp_rescale_factor / 3)
    assert create_thumbnail_noise("none", 96, 32) is None
    with pytest.raises(ConfigError, match="noise=True"):
        TrainConfig(noise=True)
    with pytest.raises(ConfigError, match="unknown|use one of"):
        TrainConfig(noise="kinect")


def test_training_records_and_refuses_double_noise(tmp_path):
    noisy = make_tiny_dataset(tmp_path / "noisy", n=200, noise="carmine")
    config = TrainConfig(epochs=1, seed=0, num_threads=1, split="image_wise")
    card = train(noisy, tmp_path / "auto", config)
    assert card["training"]["noise"] == {
        "dataset": "carmine",
        "online": "none",
        "online_model": None,
    }
    with pytest.raises(ConfigError, match="noise twice"):
        train(noisy, tmp_path / "twice", TrainConfig(epochs=1, num_threads=1, noise="paper"))
    clean = make_tiny_dataset(tmp_path / "clean", n=200, noise="none")
    card = train(clean, tmp_path / "clean_run", config)
    record = card["training"]["noise"]
    assert (record["dataset"], record["online"]) == ("none", "carmine")
    assert record["online_model"]["gp_sigma_m"] == 0.002
    # The online noise is really applied: the same run without it trains other weights.
    quiet = train(
        clean,
        tmp_path / "quiet",
        TrainConfig(epochs=1, seed=0, num_threads=1, split="image_wise", noise="none"),
    )
    assert quiet["metrics"]["train_loss"] != card["metrics"]["train_loss"]


def test_cli_analyze_prints_ap_and_writes_json_and_plots(tiny_dataset, tmp_path, capsys):
    from suctionkit.cli import main

    run = tmp_path / "run"
    train(tiny_dataset, run, TrainConfig(epochs=2, seed=1, num_threads=1))
    (tiny_dataset / "objects.json").write_text(
        json.dumps(
            {
                "objects": [
                    {"label": i, "name": f"thing{i}", "class": ("basic", "typical")[i % 2]}
                    for i in range(30)
                ]
            }
        )
    )
    out = tmp_path / "analysis"
    argv = ["analyze", "--weights", str(run / "model"), "--dataset", str(tiny_dataset)]
    assert main(argv + ["--split", "object_wise", "--out", str(out), "--threads", "1"]) == 0
    printed = capsys.readouterr().out
    assert "AP 0." in printed and "class basic" in printed and "class typical" in printed
    result = json.loads((out / "analysis.json").read_text())
    assert (out / "pr.png").stat().st_size > 0 and (out / "calibration.png").stat().st_size > 0
    overall = result["overall"]
    _, val = open_dataset_split(tiny_dataset, "object_wise")
    assert overall["count"] == len(val)
    assert overall["always_negative_accuracy"] == pytest.approx(1 - overall["positive_rate"])
    assert result["threshold"] == 0.2 and result["threshold_source"] == "model card"
    assert sum(m["count"] for m in result["per_class"].values()) == len(val)
    assert sum(m["count"] for m in result["per_object"].values()) == len(val)
    assert all(name.startswith("thing") for name in result["per_object"])
    assert sum(overall["calibration"]["count"]) == len(val)
    # The same figures as the training run's own object-wise validation.
    card = load_card(run / "model")
    assert overall["accuracy"] == pytest.approx(card["metrics"]["val_accuracy"]["object_wise"])
    assert overall["ap"] == pytest.approx(card["metrics"]["val_ap"]["object_wise"])
    assert main(argv[:-1] + [str(tmp_path / "nope")]) == 2
    assert "is not a folder" in capsys.readouterr().err


def open_dataset_split(root, name):
    from suctionkit.dataset import open_dataset

    return open_dataset(root).split(name)


def test_analyze_reads_the_authors_layout_without_objects_or_seal(tmp_path):
    from suctionkit.dataset import open_dataset, write_dataset
    from suctionkit.learn.analysis import analyze_model, compute_calibration, save_analysis

    ours = open_dataset(make_tiny_dataset(tmp_path / "ours", n=300))
    arrays = {f: ours.load_field(f) for f in ours.fields if f != "seal"}
    splits = {name: ours.split(name) for name in ("image_wise", "object_wise")}
    write_dataset(tmp_path / "authors", arrays, {"dataset_dir": "x"}, 1000, splits)
    run = tmp_path / "run"
    train(tmp_path / "ours", run, TrainConfig(epochs=1, num_threads=1))
    result = analyze_model(run / "model.safetensors", tmp_path / "authors", threshold=0.3)
    assert result["overall"]["count"] == 300 and result["threshold_source"] == "option"
    assert "no seal field" in result["label_rule"]
    assert set(result["per_class"]) == {"unknown"} and "object_0" in result["per_object"]
    labels = (arrays["robust_suction_wrench_resistance"] > 0.3).astype(int)
    assert result["overall"]["positive_rate"] == pytest.approx(labels.mean())
    assert save_analysis(result, tmp_path / "a")[0].name == "analysis.json"
    cal = compute_calibration(np.array([0.05, 0.15, 0.95, 0.95]), np.array([0, 1, 1, 1]))
    assert cal["count"][:2] == [1, 1] and cal["count"][-1] == 2
    assert cal["ece"] == pytest.approx((0.05 + 0.85 + 2 * 0.05) / 4)
    with pytest.raises(ConfigError, match="no split 'nope'|unknown"):
        analyze_model(run / "model", tmp_path / "authors", split="nope")


def test_soft_targets_are_the_labels_sample_mean_and_zero_without_seal():
    from suctionkit.learn.training import compute_soft_targets

    q = np.array([0.5, 1.3, -0.1, np.nan, 0.9], np.float32)
    seal = np.array([1, 1, 1, 1, 0], np.uint8)
    np.testing.assert_allclose(compute_soft_targets(q, seal), [0.5, 1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(compute_soft_targets(q[:3], None), [0.5, 1.0, 0.0])


def test_soft_cross_entropy_is_the_binary_loss_on_binary_targets():
    import torch.nn.functional as F

    from suctionkit.learn.training import soft_cross_entropy

    logits = torch.randn(50, 2, generator=torch.Generator().manual_seed(0))
    y = torch.arange(50) % 2
    soft = soft_cross_entropy(logits, y.float())
    assert torch.allclose(soft, F.cross_entropy(logits, y), atol=1e-6)
    # A half-way target is best met by equal logits: its gradient there is zero.
    z = torch.zeros(1, 2, requires_grad=True)
    soft_cross_entropy(z, torch.tensor([0.5])).backward()
    assert torch.allclose(z.grad, torch.zeros(1, 2), atol=1e-7)


@pytest.mark.slow
def test_robustness_target_ranks_positives_by_robustness(tmp_path):
    """Where the gripper depth sets how robust a sealed grasp is, the robustness target learns
    the order among positives, which the binary label cannot see."""
    from suctionkit.dataset import open_dataset

    root = make_tiny_dataset(tmp_path / "ds", n=1000)
    ds = open_dataset(root)
    rank = {}
    for name in ("binary", "robustness"):
        config = TrainConfig(
            epochs=6,
            seed=0,
            num_threads=1,
            split="image_wise",
            noise="none",
            target=name,
            symmetrize=False,
        )
        card = train(_ranked_copy(ds, tmp_path / "ranked"), tmp_path / name, config)
        assert card["label"]["target"] == name
        rank[name] = _positive_rank_correlation(tmp_path / name / "model", tmp_path / "ranked")
    assert rank["robustness"] > 0.6
    assert rank["robustness"] > rank["binary"] + 0.2


def _ranked_copy(ds, root):
    """The tiny dataset with each sealed grasp's robustness rising with its gripper depth
    (0.3 at 0.5 m to 1.0 at 0.7 m)."""
    from suctionkit.dataset import write_dataset

    if (root / "config.json").exists():
        return root
    fields = list(ds.fields)
    arrays = {
        f: np.concatenate(
            [b[f] for b in ds.iter_batches(np.arange(ds.num_datapoints), fields, batch_size=10_000)]
        )
        for f in fields
    }
    depth = arrays["hand_poses"][:, 2]
    sealed = arrays["seal"] > 0
    arrays["robust_suction_wrench_resistance"] = np.where(
        sealed, 0.3 + 0.7 * (depth - 0.5) / 0.2, arrays["robust_suction_wrench_resistance"]
    ).astype(np.float32)
    splits = {k: ds.split(k) for k in ("image_wise", "object_wise")}
    write_dataset(root, arrays, {"label_threshold": 0.2}, datapoints_per_file=100, splits=splits)
    (root / "README.md").write_text("# ranked tiny dataset\n")
    return root


def _positive_rank_correlation(model_path, root):
    from scipy.stats import spearmanr

    from suctionkit.dataset import open_dataset
    from suctionkit.learn import load_model

    ds = open_dataset(root)
    _, val = ds.split("image_wise")
    batch = next(ds.iter_batches(val, list(ds.fields), batch_size=len(val)))
    model, _ = load_model(model_path)
    sealed = batch["seal"] > 0
    images = torch.from_numpy(batch["depth_ims_tf_table"][sealed]).permute(0, 3, 1, 2)
    poses = torch.from_numpy(batch["hand_poses"][sealed][:, [2, 4]])
    q = model.predict(images, poses).numpy()
    return spearmanr(q, batch["robust_suction_wrench_resistance"][sealed]).statistic


def test_init_weights_fine_tunes_from_a_checkpoint(tiny_dataset, tmp_path, capsys):
    from suctionkit.cli import main
    from suctionkit.learn.checkpoint import _sha256

    base = TrainConfig(epochs=1, seed=4, num_threads=1)
    train(tiny_dataset, tmp_path / "start", base)
    start, _ = load_model(tmp_path / "start" / "model")
    config = base.replace(init_weights=str(tmp_path / "start" / "model"))
    tuned = train(tiny_dataset, tmp_path / "tuned", config)
    tuned_model, _ = load_model(tmp_path / "tuned" / "model")
    record = tuned["training"]["init_weights"]
    assert record["sha256"] == _sha256(tmp_path / "start" / "model.safetensors")

    def distance(a, b):
        return sum(
            float((a.state_dict()[k] - b.state_dict()[k]).abs().sum())
            for k in a.state_dict()
            if k.endswith("weight")
        )

    # One epoch from the checkpoint moves its weights, but far less than a random start is
    # from them.
    assert 0 < distance(tuned_model, start) < 0.5 * distance(GQCNN(start.spec), start)
    # A mismatched architecture and a missing checkpoint are refused, naming the input.
    with pytest.raises(ConfigError, match="gqcnn-cpu-of"):
        train(
            tiny_dataset,
            tmp_path / "x",
            TrainConfig(
                architecture="gqcnn-3.0", epochs=1, init_weights=str(tmp_path / "start" / "model")
            ),
        )
    with pytest.raises(ConfigError, match="nope"):
        train(tiny_dataset, tmp_path / "y", base.replace(init_weights=str(tmp_path / "nope")))
    # The CLI takes the checkpoint's architecture and records the option.
    argv = ["train", "--dataset", str(tiny_dataset), "--out", str(tmp_path / "cli"), "--epochs",
            "1", "--threads", "1", "--no-progress", "--init-weights",
            str(tmp_path / "start" / "model")]  # fmt: skip
    assert main(argv) == 0
    _, card = load_model(tmp_path / "cli" / "model")
    assert "--init-weights" in card["training"]["command"]
    assert card["architecture"] == start.spec.name
    capsys.readouterr()
