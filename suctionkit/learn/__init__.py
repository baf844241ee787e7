"""GQ-CNN in PyTorch: networks, checkpoints, augmentation and training (the ``learn`` extra).

Public API
----------
- :class:`GQCNN`, :data:`ARCHITECTURES`, :data:`DEFAULT_ARCHITECTURE`, :func:`get_architecture`,
  :func:`fully_convolutional`, :func:`fuse_for_inference` (:mod:`suctionkit.learn.networks`);
- :func:`save_model`, :func:`load_model`, :func:`load_card`, :class:`ModelCardError`
  (:mod:`suctionkit.learn.checkpoint`): safetensors weights with a JSON model card, never pickle;
- :func:`add_depth_noise`, :func:`symmetrize` (:mod:`suctionkit.learn.augment`);
- :class:`TrainConfig`, :func:`train`, :func:`evaluate` (:mod:`suctionkit.learn.training`);
- :data:`SHIPPED_MODELS`, :func:`shipped_model_path`: the weights in ``fixtures/models``.

Importing this package needs torch; without it an ImportError names the ``learn`` extra.

Examples
--------
>>> from suctionkit.learn import load_model, shipped_model_path   # doctest: +SKIP
>>> model, card = load_model(shipped_model_path("gqcnn-dn3"))      # doctest: +SKIP
>>> card["metrics"]["val_accuracy"]                                # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

from suctionkit.errors import ConfigError, require

require("torch", "learn")
require("safetensors", "learn")

from suctionkit.learn.augment import add_depth_noise, symmetrize  # noqa: E402
from suctionkit.learn.checkpoint import (  # noqa: E402
    ModelCardError,
    load_card,
    load_model,
    save_model,
)
from suctionkit.learn.networks import (  # noqa: E402
    ARCHITECTURES,
    DEFAULT_ARCHITECTURE,
    GQCNN,
    ArchitectureSpec,
    fully_convolutional,
    fuse_for_inference,
    get_architecture,
)
from suctionkit.learn.training import TrainConfig, evaluate, train  # noqa: E402

MODELS_DIR = Path(__file__).resolve().parents[2] / "fixtures" / "models"
"""Where the shipped checkpoints live (``fixtures/models``)."""
SHIPPED_MODELS = (
    "gqcnn-dn3",
    "gqcnn-adv",
    "gqcnn-dn3-image",
    "gqcnn-dn3-centroid",
    "gqcnn-dn3-centroid-soft",
    "gqcnn-dn3-centroid-lateral",
    "gqcnn-dn3-centroid-physical",
    "gqcnn-dn3-cr48",
    "gqcnn-dn3-cr48-seed1",
    "gqcnn-dn3-cr48-sealcal",
    "gqcnn-dn3-cr48-sealcal-seed1",
    "gqcnn-heap",
)
"""``gqcnn-dn3``: trained on the ``dexnet3`` preset (training objects); ``gqcnn-adv``: on
adversarial-like generated objects only (the paper's ablation); ``gqcnn-dn3-image``: on the
``dexnet3-image`` preset (the same objects, grasps drawn from the images as the policy draws
them); ``gqcnn-dn3-centroid``: architecture ``gqcnn-cpu-of-c`` (with the distance to the visible
centroid as a pose input) on the same preset; ``gqcnn-dn3-centroid-soft``: the same with the
robustness target; ``gqcnn-dn3-centroid-lateral``: the same again on the labels of the second
calibration (docs/calibration.md); ``gqcnn-dn3-centroid-physical``: the same on the labels of the
shipped contact model (the two-start calibration); ``gqcnn-dn3-cr48`` (``gqcnn``'s): architecture
``gqcnn-cpu-of-cr48`` (32 px thumbnails of 48 px crops, the centroid distance and the visible
radius as pose inputs) on lateral's labels, the preset cut at 48 px; ``gqcnn-dn3-cr48-seed1``:
the same training command with ``--seed 1`` (``gqcnn``'s default until round 13 was the mean of
the two); ``gqcnn-dn3-cr48-sealcal`` and ``gqcnn-dn3-cr48-sealcal-seed1`` (``gqcnn``'s default,
their mean): the same architecture with weight averaging, on the shipped contact model's labels
(each object's own mass) where the seal-fitted cup (``docs/results/seal_cup_round13.json``) seals
too; ``gqcnn-heap``:
``gqcnn-dn3`` fine-tuned on ``dexnet4-heap``."""


def shipped_model_path(name: str) -> Path:
    """Path stem of a shipped checkpoint (``fixtures/models/<name>``)."""
    if name not in SHIPPED_MODELS:
        raise ConfigError(f"no shipped GQ-CNN {name!r}; shipped: {SHIPPED_MODELS}")
    return MODELS_DIR / name


__all__ = [
    "ARCHITECTURES",
    "DEFAULT_ARCHITECTURE",
    "GQCNN",
    "MODELS_DIR",
    "SHIPPED_MODELS",
    "ArchitectureSpec",
    "ModelCardError",
    "TrainConfig",
    "add_depth_noise",
    "evaluate",
    "fully_convolutional",
    "fuse_for_inference",
    "get_architecture",
    "load_card",
    "load_model",
    "save_model",
    "shipped_model_path",
    "symmetrize",
    "train",
]
