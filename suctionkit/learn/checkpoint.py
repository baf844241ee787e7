"""GQ-CNN checkpoints: ``NAME.safetensors`` (weights and normalisation buffers) with a JSON model
card ``NAME.json`` beside it. Nothing is ever unpickled.

The card holds everything needed to use the weights and to know where they came from::

    {
      "format": "suctionkit-gqcnn", "format_version": 1,
      "architecture": "gqcnn-cpu", "architecture_spec": {...},
      "input": {"size_px": 32, "crop_px": 96, "pose_inputs": [...]},
      "normalization": {"image_mean": ..., "image_std": ..., "pose_mean": [..], "pose_std": [..]},
      "camera": {...}, "cup": {...}, "label": {"rule": ..., "threshold": ...},
      "training": {"command": ..., "seed": ..., "dataset": ..., "preset": ...,
                   "dataset_card": ..., ...},
      "metrics": {"val_accuracy": {"image_wise": ..., "object_wise": ...},
                  "val_ap": {"image_wise": ..., "object_wise": ...}},
      "weights_sha256": "..."
    }

A card whose architecture, spec or input size does not match the code, or whose weights do not
match the card (names, shapes, checksum), is refused with a :class:`ModelCardError`.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

from suctionkit.errors import ConfigError
from suctionkit.learn.networks import (
    GQCNN,
    ArchitectureSpec,
    get_architecture,
)

log = logging.getLogger(__name__)

FORMAT = "suctionkit-gqcnn"
FORMAT_VERSION = 1


class ModelCardError(ConfigError):
    """A checkpoint whose model card does not match the code or its weights."""


def checkpoint_paths(path: str | os.PathLike) -> tuple[Path, Path]:
    """``(weights, card)`` paths of a checkpoint given either file or the common stem."""
    p = Path(path)
    if p.suffix in (".safetensors", ".json"):
        p = p.with_suffix("")
    return p.with_name(p.name + ".safetensors"), p.with_name(p.name + ".json")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def create_card(model: GQCNN, **sections) -> dict:
    """A model card for ``model``: architecture, input, normalisation, plus ``sections``
    (``camera``, ``cup``, ``label``, ``training``, ``metrics``, ...)."""
    spec = model.spec
    card = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "architecture": spec.name,
        "architecture_spec": spec.to_dict(),
        "input": {
            "size_px": spec.input_px,
            "crop_px": spec.crop_px,
            "channels": 1,
            "image": "depth thumbnail in metres, approach projection down the middle column",
            "pose_inputs": list(spec.pose_inputs),
        },
        "normalization": {
            "image_mean": float(model.image_mean),
            "image_std": float(model.image_std),
            "pose_mean": [float(v) for v in model.pose_mean],
            "pose_std": [float(v) for v in model.pose_std],
        },
    }
    card.update(sections)
    return card


def save_model(path: str | os.PathLike, model: GQCNN, card: dict | None = None) -> Path:
    """Write ``model`` as ``path.safetensors`` + ``path.json``; returns the weights path.

    Both files are written to temporary names first and renamed, so an interrupted save never
    leaves a half-written checkpoint (nor replaces a good one).
    """
    from safetensors.torch import save_file

    weights, card_path = checkpoint_paths(path)
    weights.parent.mkdir(parents=True, exist_ok=True)
    card = dict(card) if card is not None else create_card(model)
    fresh = create_card(model)
    for key in ("format", "format_version", "architecture", "architecture_spec", "input"):
        card[key] = fresh[key]
    card["normalization"] = fresh["normalization"]
    state = {k: v.detach().contiguous().cpu() for k, v in model.state_dict().items()}
    metadata = {
        "format": FORMAT,
        "architecture": model.spec.name,
        "input_px": str(model.spec.input_px),
    }
    tmp_w = weights.with_name(weights.name + ".tmp")
    tmp_c = card_path.with_name(card_path.name + ".tmp")
    save_file(state, str(tmp_w), metadata=metadata)
    os.chmod(tmp_w, 0o644)  # safetensors creates it owner-only
    card["weights_sha256"] = _sha256(tmp_w)
    tmp_c.write_text(json.dumps(card, indent=2, sort_keys=False) + "\n")
    os.replace(tmp_w, weights)
    os.replace(tmp_c, card_path)
    return weights


def load_card(path: str | os.PathLike) -> dict:
    """The model card of a checkpoint (``.json``, ``.safetensors`` or the stem)."""
    _, card_path = checkpoint_paths(path)
    if not card_path.is_file():
        raise ModelCardError(
            f"model card {card_path} does not exist (a checkpoint is a "
            "NAME.safetensors with NAME.json beside it)"
        )
    try:
        card = json.loads(card_path.read_text())
    except json.JSONDecodeError as exc:
        raise ModelCardError(f"model card {card_path} is not valid JSON: {exc}") from exc
    if not isinstance(card, dict) or card.get("format") != FORMAT:
        raise ModelCardError(
            f"{card_path} is not a suctionkit GQ-CNN model card (format "
            f"{card.get('format') if isinstance(card, dict) else None!r}, expected {FORMAT!r})"
        )
    return card


def check_card(card: dict, where: str = "model card") -> ArchitectureSpec:
    """The code's architecture for ``card``, after checking that the card matches it.

    Raises
    ------
    ModelCardError
        Unknown format version or architecture, or a spec / input size that differs from the
        code's.
    """
    if card.get("format_version") != FORMAT_VERSION:
        raise ModelCardError(
            f"{where}: format_version {card.get('format_version')!r} is not supported "
            f"(this code reads {FORMAT_VERSION})"
        )
    name = card.get("architecture")
    try:
        spec = get_architecture(name)
    except ConfigError as exc:
        raise ModelCardError(f"{where}: {exc}") from exc
    if card.get("architecture_spec") != spec.to_dict():
        theirs = card.get("architecture_spec") or {}
        diff = sorted(
            k for k in set(theirs) | set(spec.to_dict()) if theirs.get(k) != spec.to_dict().get(k)
        )
        raise ModelCardError(
            f"{where}: architecture {name!r} in the card differs from the code's in {diff}; the "
            "weights were trained for another version of this architecture"
        )
    size = (card.get("input") or {}).get("size_px")
    crop = (card.get("input") or {}).get("crop_px")
    if size != spec.input_px or crop != spec.crop_px:
        raise ModelCardError(
            f"{where}: input {size} px from a {crop} px crop does not match architecture "
            f"{name!r} ({spec.input_px} px from {spec.crop_px} px)"
        )
    return spec


def load_model(path: str | os.PathLike, check_sha: bool = True) -> tuple[GQCNN, dict]:
    """Load a checkpoint: ``(model in eval mode, card)``.

    Parameters
    ----------
    path : path
        ``NAME.safetensors``, ``NAME.json`` or ``NAME``.
    check_sha : bool
        Compare the weights file with the card's ``weights_sha256``.

    Raises
    ------
    ModelCardError
        Missing files, a card that does not match the code, or weights that do not match the
        card.
    """
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    weights, card_path = checkpoint_paths(path)
    card = load_card(card_path)
    spec = check_card(card, str(card_path))
    if not weights.is_file():
        raise ModelCardError(f"weights {weights} for model card {card_path} do not exist")
    if check_sha and card.get("weights_sha256") not in (None, _sha256(weights)):
        raise ModelCardError(
            f"weights {weights} do not match the checksum in {card_path} (weights_sha256); "
            "the two files belong to different checkpoints"
        )
    try:
        state = load_file(str(weights))
    except SafetensorError as exc:
        raise ModelCardError(
            f"weights {weights} are not a readable safetensors file: {exc}"
        ) from exc
    model = GQCNN(spec)
    expected = {k: tuple(v.shape) for k, v in model.state_dict().items()}
    got = {k: tuple(v.shape) for k, v in state.items()}
    if expected != got:
        missing = sorted(set(expected) - set(got))
        extra = sorted(set(got) - set(expected))
        shapes = sorted(k for k in set(expected) & set(got) if expected[k] != got[k])
        raise ModelCardError(
            f"weights {weights} do not fit architecture {spec.name!r}: missing {missing}, "
            f"unexpected {extra}, wrong shapes {shapes}"
        )
    model.load_state_dict(state)
    norm = card.get("normalization") or {}
    stored = [float(model.image_mean), float(model.image_std)]
    if norm and [norm.get("image_mean"), norm.get("image_std")] != stored:
        raise ModelCardError(
            f"{card_path}: normalisation {norm} differs from the weights' buffers {stored}"
        )
    return model.eval(), card
