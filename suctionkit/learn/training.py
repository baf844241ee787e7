"""Training a GQ-CNN on a tensor dataset (ours or the authors' layout), streamed file by file.

Defaults follow the authors' GQCNN-3.0 training: SGD with momentum 0.9, learning rate 0.01
decayed by 0.95 every half epoch (staircase), L2 weight decay 5e-4 on the weights (not biases or
batch-norm parameters), batch 64, softmax cross-entropy on the binary label
``seal & (robust_suction_wrench_resistance > threshold)``, online depth noise and per-row
symmetries (:mod:`suctionkit.learn.augment`), image and per-dimension pose normalisation computed
from the training split and stored in the model card.

Noise
-----
One noise model per path, the evaluation sensor's: a dataset generated without noise (the
``dexnet3`` preset, the authors' datasets) gets the evaluation sensor's noise online
(``noise="auto"``, carried into thumbnail pixels); a dataset whose images already carry it (the
``dexnet3-image`` preset draws its grasps from noisy images) gets none, and asking for more is
refused unless ``force_noise``. The model card's ``training.noise`` records both.

Splits
------
``image_wise`` / ``object_wise``: the dataset's split of that name (train on its train indices,
validate on its val indices). ``both`` (the default) reports both figures from one run: train on
the datapoints that are in the train part of *both* splits; the image-wise figure is measured on
image-wise val datapoints of training objects (unseen images of seen objects) and the object-wise
figure on the object-wise val datapoints (unseen objects).

Outputs in ``out_dir``: ``model.safetensors`` + ``model.json`` (the last epoch's), ``metrics.csv``
and ``metrics.json`` (one row per epoch), ``curves.png`` (loss and accuracy), ``pr.png``
(precision-recall of the last epoch), and ``state/`` (weights, optimizer state and epoch for
``resume``, stamped with the epoch; ``state/state.json`` is written last and names them, so a
run stopped while saving resumes from the last epoch whose state is whole). A resumed run
continues from the last finished epoch and gives the same weights as an uninterrupted one.

Weight averaging
----------------
``ema_decay`` keeps an exponential moving average of the weights and batch-norm statistics
(:class:`torch.optim.swa_utils.AveragedModel`, updated after every step). The exported model,
its validation figures and its card are then the average's; ``state/`` holds both the raw
weights the optimizer goes on from and the average, so a resumed run still matches an
uninterrupted one.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from suctionkit.config import ConfigMixin
from suctionkit.errors import ConfigError
from suctionkit.learn.augment import (
    TRAINING_NOISE,
    add_depth_noise,
    create_thumbnail_noise,
    symmetrize,
)
from suctionkit.learn.checkpoint import create_card, load_model, save_model
from suctionkit.learn.networks import DEFAULT_ARCHITECTURE, GQCNN, get_architecture

log = logging.getLogger(__name__)

IMAGE_FIELD = "depth_ims_tf_table"
POSE_FIELD = "hand_poses"
QUALITY_FIELD = "robust_suction_wrench_resistance"
SEAL_FIELD = "seal"
POSE_COLUMNS = (2, 4)
"""``hand_poses`` columns of the suction pose input: gripper depth and approach angle (the
authors' ``read_pose_data`` for ``GripperMode.SUCTION``). An architecture's further pose inputs
(``ArchitectureSpec.pose_inputs`` after these two) are dataset fields of the same name."""
DEFAULT_THRESHOLD = 0.2
"""Label threshold when the dataset's ``config.json`` has no ``label_threshold`` (the authors'
GQCNN-3.0 configuration)."""
SPLITS = ("image_wise", "object_wise", "both")
TARGETS = ("binary", "robustness")
"""``TrainConfig.target`` values."""
STATS_FILES = 20
"""Training files read to compute the normalisation statistics (the authors use a sample too)."""


@dataclass(frozen=True)
class TrainConfig(ConfigMixin):
    """Settings of a training run (all stored in the model card)."""

    architecture: str = DEFAULT_ARCHITECTURE
    """Built-in architecture name (:data:`suctionkit.learn.networks.ARCHITECTURES`)."""
    epochs: int = 10
    """Passes over the training datapoints."""
    batch_size: int = 64
    """Authors' value."""
    learning_rate: float = 0.01
    """Initial learning rate (authors' value)."""
    momentum: float = 0.9
    """SGD momentum (authors' value)."""
    decay_rate: float = 0.95
    """Learning-rate factor per decay step (authors' value)."""
    decay_step_epochs: float = 0.5
    """Epochs per decay step (authors' ``decay_step_multiplier``)."""
    weight_decay: float = 5e-4
    """L2 regularisation of weights (authors' value)."""
    threshold: float | None = None
    """Label threshold on robust wrench resistance; None reads the dataset's
    ``label_threshold`` (else :data:`DEFAULT_THRESHOLD`)."""
    target: str = "binary"
    """What the softmax is fitted to: ``"binary"`` (the authors': cross-entropy on the
    thresholded label) or ``"robustness"`` (ours: cross-entropy against the label's sample mean,
    ``seal * clip(robust_suction_wrench_resistance, 0, 1)``, so that among grasps above the
    threshold the network still ranks the more robust ones higher; accuracy and AP are still
    measured on the binary label at ``threshold``)."""
    split: str = "both"
    """``image_wise``, ``object_wise`` or ``both`` (see the module docstring)."""
    noise: str = "auto"
    """Online depth noise (:data:`suctionkit.learn.augment.TRAINING_NOISE`): ``"auto"`` adds
    the evaluation sensor's noise to a noise-free dataset and none to a dataset whose images
    already carry noise; ``"none"``; ``"paper"``; or a sensor preset."""
    force_noise: bool = False
    """Allow online noise on a dataset whose images already carry noise (noise twice)."""
    symmetrize: bool = True
    """Online per-row flips with the angle transformed."""
    max_train_datapoints: int | None = None
    """Train on a random subset of this many training datapoints (ablations)."""
    max_val_datapoints: int | None = None
    """Validate on a random subset of this many datapoints per split."""
    files_in_buffer: int = 8
    """Files shuffled together (memory stays at about this many files)."""
    seed: int = 0
    num_threads: int | None = None
    """Torch threads; None uses the CPUs this process may run on."""
    ema_decay: float | None = None
    """Export an exponential moving average of the weights and batch-norm statistics, updated
    after every step with this decay, instead of the last step's weights (None, the authors'):
    ``w_ema <- decay * w_ema + (1 - decay) * w``. 0.9998 averages over about 5,000 steps, under
    an epoch of the ``dexnet3-image`` preset (6,500 steps of 64). Not a tuned default: a run asks
    for it (round 10's ``gqcnn-dn3-cr48-ema`` candidate, docs/results/validation_round10.json)."""
    init_weights: str | None = None
    """Start from this checkpoint's weights (a path, or the name of a shipped model such as
    ``"gqcnn-dn3"``) instead of a random initialisation: fine-tuning. Its architecture must be
    ``architecture``; the normalisation is recomputed from the training data as for a fresh
    run. Recorded in the model card with the checkpoint's SHA-256."""

    def __post_init__(self) -> None:
        get_architecture(self.architecture)
        positive = {
            "epochs": self.epochs,
            "batch_size": self.batch_size,
            "files_in_buffer": self.files_in_buffer,
        }
        for name, value in positive.items():
            if int(value) != value or value < 1:
                raise ConfigError(f"TrainConfig.{name}={value!r} must be a positive integer")
        if not (self.learning_rate > 0 and 0 <= self.momentum < 1 and 0 < self.decay_rate <= 1):
            raise ConfigError(
                f"TrainConfig: learning_rate={self.learning_rate!r} must be > 0, "
                f"momentum={self.momentum!r} in [0, 1), decay_rate={self.decay_rate!r} in (0, 1]"
            )
        if self.threshold is not None and not 0 <= self.threshold < 1:
            raise ConfigError(f"TrainConfig.threshold={self.threshold!r} must be in [0, 1)")
        if self.target not in TARGETS:
            raise ConfigError(f"TrainConfig.target={self.target!r}: use one of {TARGETS}")
        if self.split not in SPLITS:
            raise ConfigError(f"TrainConfig.split={self.split!r}: use one of {SPLITS}")
        if isinstance(self.noise, bool) or self.noise not in TRAINING_NOISE:
            raise ConfigError(
                f"TrainConfig.noise={self.noise!r}: use one of {', '.join(TRAINING_NOISE)} "
                "(a boolean is no longer accepted: 'auto' replaces True, 'none' False)"
            )
        if self.ema_decay is not None and not 0 <= self.ema_decay < 1:
            raise ConfigError(
                f"TrainConfig.ema_decay={self.ema_decay!r} must be in [0, 1) (or None: no average)"
            )


@dataclass
class EvalResult:
    """Validation of one split: loss, accuracy, average precision, and the raw scores."""

    loss: float
    accuracy: float
    ap: float
    count: int
    positive_rate: float
    probabilities: np.ndarray = field(repr=False)
    labels: np.ndarray = field(repr=False)


def dataset_setting(config: dict, key: str, default=None):
    """``config[key]``, else the shallowest nested dict's ``key`` (configs differ in nesting:
    ours keep the generation settings under ``generation.config``, the preset under ``card``)."""
    level = [config]
    while level:
        for d in level:
            if key in d:
                return d[key]
        level = [v for d in level for v in d.values() if isinstance(v, dict)]
    return default


def resolve_training_noise(noise: str, dataset_noise: str | None, force: bool = False) -> str:
    """The online noise a run applies: ``noise`` with ``"auto"`` resolved against the dataset.

    One noise model per path: a dataset whose images were generated with noise
    (``dataset_noise``, its ``config.json`` ``noise``, not ``"none"``) gets no more online,
    unless ``force``; a noise-free one (``"none"``, or None for the authors' datasets, which
    carry none) gets the evaluation sensor's model under ``"auto"``.

    Parameters
    ----------
    noise : str
        :attr:`TrainConfig.noise`.
    dataset_noise : str or None
        The noise already in the dataset's images.
    force : bool
        :attr:`TrainConfig.force_noise`.

    Returns
    -------
    str
        ``"none"``, ``"paper"`` or a sensor preset.

    Raises
    ------
    ConfigError
        Online noise asked for on a dataset that already has noise, without ``force``.
    """
    from suctionkit.sensor import DEFAULT_DEPTH_NOISE_PRESET

    noisy = dataset_noise not in (None, "none")
    if noise == "auto":
        return "none" if noisy else DEFAULT_DEPTH_NOISE_PRESET
    if noise != "none" and noisy and not force:
        raise ConfigError(
            f"TrainConfig.noise={noise!r}: the dataset's images already carry {dataset_noise!r} "
            "noise (its config.json); adding more would apply noise twice. Use noise='auto' or "
            "'none', or force_noise=True (--force-noise) if that is what you want"
        )
    return noise


def compute_labels(quality: np.ndarray, seal: np.ndarray | None, threshold: float) -> np.ndarray:
    """The binary label ``seal & (quality > threshold)`` as int64 (0/1). The authors' datasets
    have no ``seal`` field (their label is ``quality > threshold``): pass None."""
    label = np.asarray(quality) > threshold
    if seal is not None:
        label &= np.asarray(seal) > 0
    return label.astype(np.int64)


def compute_soft_targets(quality: np.ndarray, seal: np.ndarray | None) -> np.ndarray:
    """The ``robustness`` target: ``seal * clip(quality, 0, 1)`` as float32, the sample mean of
    the label's Bernoulli draws (0 where the cup does not seal)."""
    t = np.clip(np.nan_to_num(np.asarray(quality, dtype=np.float64)), 0.0, 1.0)
    if seal is not None:
        t = t * (np.asarray(seal) > 0)
    return t.astype(np.float32)


def soft_cross_entropy(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Mean cross-entropy of the two-class softmax against a success probability per row
    (torch's cross-entropy with class-probability targets)."""
    return F.cross_entropy(logits, torch.stack([1 - targets, targets], dim=1))


def _extra_pose_fields(spec) -> list[str]:
    return list(spec.pose_inputs[len(POSE_COLUMNS) :])


def _label_fields(ds, spec) -> list[str]:
    fields = [IMAGE_FIELD, POSE_FIELD, QUALITY_FIELD] + _extra_pose_fields(spec)
    return fields + [SEAL_FIELD] if SEAL_FIELD in ds.fields else fields


def check_pose_fields(ds, spec) -> None:
    """Refuse a dataset that lacks a field the architecture's pose stream reads."""
    missing = [f for f in _extra_pose_fields(spec) if f not in ds.fields]
    if missing:
        raise ConfigError(
            f"architecture {spec.name!r} reads the pose input(s) {missing}, which the dataset "
            f"{ds.root} does not have (regenerate it with this version of suctionkit, or choose "
            "an architecture without them)"
        )


def check_thumbnail_size(ds, spec) -> None:
    """Refuse a dataset whose thumbnails were cut at another scale than the architecture's:
    the planners cut ``spec.crop_px`` px crops down to ``spec.input_px`` px, so a network
    trained on other thumbnails would see its objects at the wrong size."""
    crop = int(dataset_setting(ds.config, "crop_px", 96))
    out = int(dataset_setting(ds.config, "out_px", 32))
    if (crop, out) != (spec.crop_px, spec.input_px):
        raise ConfigError(
            f"dataset {ds.root} has {out} px thumbnails of {crop} px crops, but architecture "
            f"{spec.name!r} reads {spec.input_px} px thumbnails of {spec.crop_px} px crops "
            "(choose the architecture made for the dataset's crop, or regenerate the dataset "
            f"with --crop-px {spec.crop_px})"
        )


def select_indices(ds, split: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Training indices and validation indices by split name (see the module docstring)."""
    if split == "both":
        img_train, img_val = ds.split("image_wise")
        obj_train, obj_val = ds.split("object_wise")
        train = np.intersect1d(img_train, obj_train)
        return train, {
            "image_wise": np.intersect1d(img_val, obj_train),
            "object_wise": np.sort(obj_val),
        }
    train, val = ds.split(split)
    return np.sort(train), {split: np.sort(val)}


def _batch_tensors(batch: dict, spec) -> tuple[torch.Tensor, torch.Tensor]:
    images = torch.from_numpy(np.ascontiguousarray(batch[IMAGE_FIELD], dtype=np.float32))
    if images.dim() == 4:  # (N, H, W, 1) -> (N, 1, H, W)
        images = images.permute(0, 3, 1, 2).contiguous()
    else:
        images = images.unsqueeze(1)
    columns = [batch[POSE_FIELD][:, list(POSE_COLUMNS)]]
    columns += [np.reshape(batch[f], (-1, 1)) for f in _extra_pose_fields(spec)]
    poses = np.concatenate(columns, axis=1) if len(columns) > 1 else columns[0]
    poses = torch.from_numpy(np.ascontiguousarray(poses, dtype=np.float32))
    return images, poses


def compute_normalization(ds, indices: np.ndarray, spec, symmetric: bool, seed: int) -> dict:
    """Image mean/std (scalars) and pose mean/std (K,) over up to :data:`STATS_FILES` files.

    With ``symmetric`` (training with flips) the angle's mean is 0 and its scale the RMS, since
    flips make the angle's distribution symmetric. Missing pixels (0) are excluded.
    """
    files, _ = ds.locate(indices)
    chosen = np.unique(files)
    rng = np.random.default_rng(seed)
    if len(chosen) > STATS_FILES:
        chosen = np.sort(rng.choice(chosen, STATS_FILES, replace=False))
    chosen_set = set(int(f) for f in chosen)
    keep = np.isin(files, list(chosen_set))
    sums = np.zeros(2)
    count = 0
    pose_rows = []
    fields = [IMAGE_FIELD, POSE_FIELD] + _extra_pose_fields(spec)
    for batch in ds.iter_batches(indices[keep], fields, batch_size=4096):
        images, poses = _batch_tensors(batch, spec)
        valid = images > 0
        if spec.depth_mode == "subtract":
            images = images - poses[:, 0].view(-1, 1, 1, 1)
        x = images[valid].double()
        sums += [float(x.sum()), float((x * x).sum())]
        count += x.numel()
        pose_rows.append(poses.double().numpy())
    if count == 0:
        raise ConfigError("the training datapoints have no valid depth pixels")
    mean = sums[0] / count
    std = math.sqrt(max(sums[1] / count - mean * mean, 1e-12))
    poses = np.concatenate(pose_rows)
    pose_mean = poses.mean(axis=0)
    pose_std = np.maximum(poses.std(axis=0), 1e-6)
    if symmetric:
        pose_mean[1] = 0.0
        pose_std[1] = max(float(np.sqrt(np.mean(poses[:, 1] ** 2))), 1e-6)
    return {
        "image_mean": float(mean),
        "image_std": float(std),
        "pose_mean": [float(v) for v in pose_mean],
        "pose_std": [float(v) for v in pose_std],
    }


def evaluate(
    model: GQCNN,
    ds,
    indices: np.ndarray,
    threshold: float,
    batch_size: int = 1024,
) -> EvalResult:
    """Loss, accuracy (at p = 0.5) and average precision of ``model`` on ``indices``."""
    from sklearn.metrics import average_precision_score

    model.eval()
    probs, labels, losses = [], [], []
    fields = _label_fields(ds, model.spec)
    with torch.inference_mode():
        for batch in ds.iter_batches(indices, fields, batch_size=batch_size):
            images, poses = _batch_tensors(batch, model.spec)
            y = torch.from_numpy(
                compute_labels(batch[QUALITY_FIELD], batch.get(SEAL_FIELD), threshold)
            )
            logits = model(images, poses)
            losses.append(float(F.cross_entropy(logits, y, reduction="sum")))
            probs.append(torch.softmax(logits, dim=1)[:, 1].numpy())
            labels.append(y.numpy())
    p = np.concatenate(probs) if probs else np.zeros(0)
    y = np.concatenate(labels) if labels else np.zeros(0, dtype=np.int64)
    n = len(y)
    if n == 0:
        return EvalResult(float("nan"), float("nan"), float("nan"), 0, float("nan"), p, y)
    ap = float(average_precision_score(y, p)) if 0 < y.sum() < n else float("nan")
    acc = float(np.mean((p > 0.5) == (y == 1)))
    return EvalResult(sum(losses) / n, acc, ap, n, float(y.mean()), p, y)


def _decay_groups(model: GQCNN, weight_decay: float) -> list[dict]:
    decay, no_decay = [], []
    for name, p in model.named_parameters():
        is_weight = name.endswith("weight") and p.dim() > 1
        (decay if is_weight else no_decay).append(p)
    return [
        {"params": decay, "weight_decay": weight_decay},
        {"params": no_decay, "weight_decay": 0.0},
    ]


def _learning_rate(config: TrainConfig, step: int, steps_per_epoch: int) -> float:
    decay_steps = max(1, int(round(config.decay_step_epochs * steps_per_epoch)))
    return config.learning_rate * config.decay_rate ** (step // decay_steps)


STATE_FILES = ("weights", "optimizer", "average")
"""The tensor files of ``state/``: the raw weights the optimizer goes on from, the optimizer's
buffers, and (with ``ema_decay``) the average that is exported."""


def _save_state(
    out: Path, optimizer, epoch: int, step: int, history: list, fingerprint: dict, model,
    average=None,
):  # fmt: skip
    """Write ``state/`` after ``epoch``: tensor files stamped with the epoch, then
    ``state.json`` naming them (the commit point: an interrupted save leaves the previous
    epoch's state whole), then remove the files of earlier epochs.

    ``model`` is the network the optimizer trains; ``average`` its exported average, if any.
    """
    from safetensors.torch import save_file

    folder = out / "state"
    folder.mkdir(parents=True, exist_ok=True)
    optimizer_tensors = {}
    for i, (_, s) in enumerate(sorted(optimizer.state_dict()["state"].items())):
        for key, value in s.items():
            if torch.is_tensor(value):
                optimizer_tensors[f"{i}.{key}"] = value.contiguous()
    tensors = {"weights": model.state_dict(), "optimizer": optimizer_tensors}
    if average is not None:
        tensors["average"] = average.state_dict()
    files = {}
    for name, values in tensors.items():
        files[name] = f"{name}.e{epoch}.safetensors"
        tmp = folder / f"{files[name]}.tmp"
        save_file({k: v.contiguous() for k, v in values.items()}, str(tmp))
        os.replace(tmp, folder / files[name])
    info = {
        "epoch": epoch, "step": step, "history": history, "fingerprint": fingerprint,
        "files": files,
    }  # fmt: skip
    tmp = folder / "state.json.tmp"
    tmp.write_text(json.dumps(info, indent=1))
    os.replace(tmp, folder / "state.json")
    for path in folder.glob("*.safetensors"):
        if path.name not in files.values():
            path.unlink()  # earlier epochs' files, or the unstamped ones of older runs


def _load_state(out: Path, model, optimizer, fingerprint: dict):
    """Restore ``model`` and ``optimizer`` from ``state/``; returns ``state.json`` with
    ``"average"`` (the exported average's state dict, for ``ema_decay``), or None."""
    from safetensors.torch import load_file

    folder = out / "state"
    info_path = folder / "state.json"
    if not info_path.is_file():
        return None
    info = json.loads(info_path.read_text())
    stored = info.get("fingerprint") or {}
    stored.get("config", {}).pop("num_threads", None)  # runs saved before threads were left out
    if stored != fingerprint:
        raise ConfigError(
            f"{out} holds a run with other settings ({info_path}); resume needs the same "
            "dataset and training settings, or use a fresh --out folder"
        )
    files = info.get("files")
    if files is not None:
        missing = [f for f in files.values() if not (folder / f).is_file()]
        if missing:
            raise ConfigError(
                f"{info_path} names {missing}, which are not in {folder}: the state is "
                "incomplete; use a fresh --out folder"
            )
        weights = load_file(str(folder / files["weights"]))
        average = load_file(str(folder / files["average"])) if "average" in files else None
        tensors = load_file(str(folder / files["optimizer"]))
    else:
        # A run saved before the state was stamped: its weights are model/'s (or, for an
        # average, state/weights.safetensors), written before state.json, so they must be of
        # the same epoch.
        trained, card = load_model(out / "model")
        if card.get("metrics", {}).get("epochs") != info["epoch"]:
            raise ConfigError(
                f"{out}/model is of epoch {card.get('metrics', {}).get('epochs')} but "
                f"{info_path} of epoch {info['epoch']}: the run was stopped while saving; "
                "use a fresh --out folder"
            )
        average = trained.state_dict()
        raw_path = folder / "weights.safetensors"
        weights = load_file(str(raw_path)) if raw_path.is_file() else average
        tensors = load_file(str(folder / "optimizer.safetensors"))
    model.load_state_dict(weights)
    info["average"] = average
    state = optimizer.state_dict()
    params = [p for g in state["param_groups"] for p in g["params"]]
    state["state"] = {
        pid: {k.split(".", 1)[1]: v for k, v in tensors.items() if k.split(".")[0] == str(i)}
        for i, pid in enumerate(sorted(params))
        if any(k.split(".")[0] == str(i) for k in tensors)
    }
    optimizer.load_state_dict(state)
    return info


def _write_metrics(out: Path, history: list[dict]) -> None:
    (out / "metrics.json").write_text(json.dumps(history, indent=1))
    keys = list(history[0])
    with open(out / "metrics.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(history)


def _plot(
    out: Path, history: list[dict], results: dict[str, EvalResult], target: str = "binary"
) -> None:
    """``curves.png`` and ``pr.png``. With the robustness target the training loss is against
    soft targets (it includes their entropy), the validation loss against the binary label: the
    legend says so, since the two curves then measure different things."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.metrics import precision_recall_curve

    epochs = [h["epoch"] for h in history]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    colour = {"train": "C0", "image_wise": "C1", "object_wise": "C2"}  # the same in both panels
    train_label = "train" if target == "binary" else "train (robustness target)"
    axes[0].plot(
        epochs, [h["train_loss"] for h in history], "o--", color=colour["train"], label=train_label
    )
    for name in results:
        c = colour.get(name)
        axes[0].plot(
            epochs, [h[f"{name}_val_loss"] for h in history], "o-", color=c, label=f"val {name}"
        )
        axes[1].plot(
            epochs, [h[f"{name}_val_accuracy"] for h in history], "o-", color=c, label=f"val {name}"
        )
    axes[1].plot(
        epochs, [h["train_accuracy"] for h in history], "o--", color=colour["train"], label="train"
    )
    axes[0].set(xlabel="epoch", ylabel="cross-entropy", title="loss")
    axes[1].set(xlabel="epoch", ylabel="accuracy", title="accuracy")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "curves.png", dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5, 4))
    for name, r in results.items():
        if 0 < r.labels.sum() < len(r.labels):
            prec, rec, _ = precision_recall_curve(r.labels, r.probabilities)
            ax.plot(rec, prec, label=f"{name} (AP {r.ap:.3f})")
    ax.set(xlabel="recall", ylabel="precision", title="validation precision-recall")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "pr.png", dpi=100)
    plt.close(fig)


def _read_card(ds) -> str | None:
    path = ds.card_path
    return None if path is None else Path(path).read_text()


def train(
    dataset: str | os.PathLike,
    out_dir: str | os.PathLike,
    config: TrainConfig | None = None,
    command: str | None = None,
    resume: bool = True,
    progress: bool = False,
) -> dict:
    """Train a GQ-CNN and write its checkpoint, metrics and plots to ``out_dir``.

    Parameters
    ----------
    dataset : path
        Tensor dataset folder with ``image_wise`` and ``object_wise`` splits (one of them for
        ``split`` other than ``both``).
    out_dir : path
        Created if missing. An existing run with the same settings is resumed from its last
        finished epoch (``resume``); one with other settings is an error.
    config : TrainConfig
    command : str, optional
        The command line, recorded in the model card.
    resume : bool
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    dict
        The model card written beside the weights.
    """
    from tqdm import tqdm

    from suctionkit.dataset import open_dataset

    config = TrainConfig() if config is None else config
    out = Path(out_dir)
    ds = open_dataset(dataset)
    missing = [f for f in (IMAGE_FIELD, POSE_FIELD, QUALITY_FIELD) if f not in ds.fields]
    if missing:
        raise ConfigError(f"dataset {dataset} lacks the field(s) {missing}; it has {ds.fields}")
    threshold = config.threshold
    if threshold is None:
        threshold = float(dataset_setting(ds.config, "label_threshold", DEFAULT_THRESHOLD))
    dataset_noise = dataset_setting(ds.config, "noise")
    online_noise = resolve_training_noise(config.noise, dataset_noise, config.force_noise)
    noise_model = create_thumbnail_noise(
        online_noise,
        int(dataset_setting(ds.config, "crop_px", 96)),
        int(dataset_setting(ds.config, "out_px", 32)),
    )
    log.info("noise: %s in the dataset's images, %s online", dataset_noise, online_noise)
    threads = config.num_threads or len(os.sched_getaffinity(0))
    torch.set_num_threads(threads)

    train_idx, val_sets = select_indices(ds, config.split)
    rng = np.random.default_rng(config.seed)
    if config.max_train_datapoints and len(train_idx) > config.max_train_datapoints:
        train_idx = np.sort(rng.choice(train_idx, config.max_train_datapoints, replace=False))
    if config.max_val_datapoints:
        val_sets = {
            k: np.sort(rng.choice(v, config.max_val_datapoints, replace=False))
            if len(v) > config.max_val_datapoints
            else v
            for k, v in val_sets.items()
        }
    if len(train_idx) == 0:
        raise ConfigError(f"dataset {dataset}: split {config.split!r} has no training datapoints")
    spec = get_architecture(config.architecture)
    check_pose_fields(ds, spec)
    check_thumbnail_size(ds, spec)
    torch.manual_seed(config.seed)
    model = GQCNN(spec)
    init = None
    if config.init_weights is not None:
        init = load_init_weights(model, config.init_weights)
        log.info("fine-tuning from %s", init["path"])
    norm = compute_normalization(ds, train_idx, spec, config.symmetrize, config.seed)
    model.set_normalization(**norm)
    optimizer = torch.optim.SGD(
        _decay_groups(model, config.weight_decay),
        lr=config.learning_rate,
        momentum=config.momentum,
    )
    fingerprint = {
        # Everything but the epoch count (a finished run can be extended) and the thread count
        # (a run can be resumed on another machine; its sums may then round differently); an
        # unset ema_decay is left out so that runs from before it existed still resume.
        "config": {
            k: v
            for k, v in config.to_dict().items()
            if k not in ("epochs", "num_threads") and not (k == "ema_decay" and v is None)
        },
        "dataset": str(Path(dataset).resolve()),
        "num_datapoints": ds.num_datapoints,
        "threshold": threshold,
    }
    out.mkdir(parents=True, exist_ok=True)
    start_epoch, step, history = 0, 0, []
    info = _load_state(out, model, optimizer, fingerprint) if resume else None
    if info is not None:
        start_epoch, step, history = info["epoch"], info["step"], info["history"]
        log.info("resuming %s after epoch %d", out, start_epoch)
    ema = None
    if config.ema_decay is not None:
        from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

        ema = AveragedModel(
            model, multi_avg_fn=get_ema_multi_avg_fn(config.ema_decay), use_buffers=True
        )
        if info is not None:
            ema.module.load_state_dict(info["average"])
            ema.n_averaged.fill_(step)
    exported = model if ema is None else ema.module
    steps_per_epoch = math.ceil(len(train_idx) / config.batch_size)
    fields = _label_fields(ds, model.spec)
    results: dict[str, EvalResult] = {}
    for epoch in range(start_epoch, config.epochs):
        model.train()
        gen = torch.Generator().manual_seed(config.seed * 1_000_003 + epoch)
        t0 = time.perf_counter()
        loss_sum, correct, seen = 0.0, 0, 0
        batches = ds.iter_batches(
            train_idx,
            fields,
            batch_size=config.batch_size,
            shuffle=True,
            seed=[config.seed, epoch],
            files_in_buffer=config.files_in_buffer,
        )
        bar = tqdm(
            batches,
            total=steps_per_epoch,
            desc=f"epoch {epoch + 1}/{config.epochs}",
            disable=not progress,
            unit="batch",
        )
        for batch in bar:
            images, poses = _batch_tensors(batch, model.spec)
            y = torch.from_numpy(
                compute_labels(batch[QUALITY_FIELD], batch.get(SEAL_FIELD), threshold)
            )
            if noise_model is not None:
                images, poses = add_depth_noise(images, poses, gen, noise_model)
            if config.symmetrize:
                images, poses = symmetrize(images, poses, gen)
            lr = _learning_rate(config, step, steps_per_epoch)
            for group in optimizer.param_groups:
                group["lr"] = lr
            logits = model(images, poses)
            if config.target == "robustness":
                t = compute_soft_targets(batch[QUALITY_FIELD], batch.get(SEAL_FIELD))
                loss = soft_cross_entropy(logits, torch.from_numpy(t))
            else:
                loss = F.cross_entropy(logits, y)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            if ema is not None:
                ema.update_parameters(model)
            step += 1
            n = len(y)
            loss_sum += float(loss.detach()) * n
            correct += int((logits.argmax(1) == y).sum())
            seen += n
            if progress and step % 50 == 0:
                bar.set_postfix(loss=f"{loss_sum / seen:.4f}", acc=f"{correct / seen:.3f}")
        train_s = time.perf_counter() - t0
        results = {k: evaluate(exported, ds, v, threshold) for k, v in val_sets.items()}
        row = {
            "epoch": epoch + 1,
            "step": step,
            "lr": lr,
            "train_loss": loss_sum / max(seen, 1),
            "train_accuracy": correct / max(seen, 1),
            "train_samples_per_s": seen / train_s,
            "epoch_s": time.perf_counter() - t0,
        }
        for k, r in results.items():
            row[f"{k}_val_loss"] = r.loss
            row[f"{k}_val_accuracy"] = r.accuracy
            row[f"{k}_val_ap"] = r.ap
        history.append(row)
        log.info("epoch %d: %s", epoch + 1, {k: round(v, 4) for k, v in row.items()})
        noise_record = {
            "dataset": dataset_noise or "none",
            "online": online_noise,
            "online_model": None if noise_model is None else noise_model.to_dict(),
        }
        card = _make_card(
            exported, ds, dataset, config, threshold, command, history, results, train_idx,
            val_sets, noise_record, init,
        )  # fmt: skip
        save_model(out / "model", exported, card)
        average = None if ema is None else ema.module
        _save_state(out, optimizer, epoch + 1, step, history, fingerprint, model, average)
        _write_metrics(out, history)
        if epoch + 1 == config.epochs:
            _plot(out, history, results, config.target)
    return json.loads((out / "model.json").read_text())


def _default_cup() -> dict:
    from suctionkit.cup import SuctionCup

    return {"source": "suctionkit.cup.SuctionCup() defaults", **SuctionCup().to_dict()}


def resolve_init_weights(name_or_path: str) -> Path:
    """The checkpoint stem of ``TrainConfig.init_weights``: a shipped model's name or a path."""
    from suctionkit.learn import SHIPPED_MODELS, shipped_model_path
    from suctionkit.learn.checkpoint import checkpoint_paths

    if name_or_path in SHIPPED_MODELS:
        return shipped_model_path(name_or_path)
    weights, card = checkpoint_paths(name_or_path)
    if not (weights.is_file() and card.is_file()):
        raise ConfigError(
            f"TrainConfig.init_weights={name_or_path!r}: neither a shipped model "
            f"({', '.join(SHIPPED_MODELS)}) nor a checkpoint ({weights.name} with {card.name})"
        )
    return weights.with_suffix("")


def load_init_weights(model: GQCNN, name_or_path: str) -> dict:
    """Copy a checkpoint's weights into ``model`` (fine-tuning); returns the card's record of
    them. The architectures must match."""
    from suctionkit.learn.checkpoint import _sha256, checkpoint_paths

    stem = resolve_init_weights(name_or_path)
    source, _ = load_model(stem)
    if source.spec.name != model.spec.name:
        raise ConfigError(
            f"TrainConfig.init_weights={name_or_path!r} is a {source.spec.name!r} network; "
            f"this run trains {model.spec.name!r} (pass --architecture {source.spec.name})"
        )
    model.load_state_dict(source.state_dict())
    weights, _ = checkpoint_paths(stem)
    return {"name": str(name_or_path), "path": str(stem), "sha256": _sha256(weights)}


def _make_card(
    model, ds, dataset, config, threshold, command, history, results, train_idx, val_sets,
    noise_record=None, init=None,
) -> dict:  # fmt: skip
    last = history[-1]
    cfg = ds.config
    metrics = {
        "val_accuracy": {k: r.accuracy for k, r in results.items()},
        "val_ap": {k: r.ap for k, r in results.items()},
        "val_loss": {k: r.loss for k, r in results.items()},
        "val_count": {k: r.count for k, r in results.items()},
        "val_positive_rate": {k: r.positive_rate for k, r in results.items()},
        "train_loss": last["train_loss"],
        "train_accuracy": last["train_accuracy"],
        "epochs": last["epoch"],
    }
    camera = {
        k: dataset_setting(cfg, k)
        for k in ("camera", "camera_radius_m", "camera_polar_rad", "max_approach_angle_deg")
        if dataset_setting(cfg, k) is not None
    }
    return create_card(
        model,
        camera=camera,
        cup=dataset_setting(cfg, "cup", None) or _default_cup(),
        label={
            "rule": "seal and robust_suction_wrench_resistance > threshold",
            "threshold": threshold,
            # What the loss was fitted to (TrainConfig.target); metrics use the binary rule.
            "target": config.target,
        },
        training={
            "command": command,
            "seed": config.seed,
            # Everything but the epoch count: a finished run can be extended.
            "config": {k: v for k, v in config.to_dict().items() if k != "epochs"},
            "dataset": str(dataset),
            "preset": dataset_setting(cfg, "preset"),
            # Where depth noise was applied: in the dataset's images, online, or (never) both.
            "noise": noise_record,
            # Fine-tuning: the checkpoint the weights started from (None: random).
            "init_weights": None if init is None else {k: init[k] for k in ("name", "sha256")},
            "dataset_num_datapoints": ds.num_datapoints,
            "train_datapoints": int(len(train_idx)),
            "val_datapoints": {k: int(len(v)) for k, v in val_sets.items()},
            "dataset_config": cfg,
            "dataset_card": _read_card(ds),
            "torch": torch.__version__,
            "threads": torch.get_num_threads(),
            "wall_s": float(sum(h["epoch_s"] for h in history)),
        },
        metrics=metrics,
    )
