"""Score a GQ-CNN checkpoint on a tensor dataset: overall, per object class and per object.

What the gqcnn project's analysis tool reports, for a shipped or trained checkpoint and a
dataset of ours or in the authors' layout: accuracy (at p = 0.5), average precision, the
positive rate and the accuracy of always predicting "fails" (the floor any classifier must
beat), a precision-recall curve and a calibration (reliability) plot. :func:`analyze_model`
computes them; :func:`save_analysis` writes ``analysis.json``, ``pr.png`` and
``calibration.png``.

Examples
--------
>>> from suctionkit.learn.analysis import analyze_model, save_analysis   # doctest: +SKIP
>>> result = analyze_model("fixtures/models/gqcnn-dn3", "data/dexnet3")  # doctest: +SKIP
>>> result["overall"]["ap"]                                               # doctest: +SKIP
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np

from suctionkit.errors import ConfigError
from suctionkit.learn.checkpoint import load_model
from suctionkit.learn.training import (
    DEFAULT_THRESHOLD,
    check_pose_fields,
    dataset_setting,
    evaluate,
)

log = logging.getLogger(__name__)

ANALYSIS_SPLITS = ("all", "image_wise", "object_wise")
"""``all``: every datapoint; ``image_wise`` / ``object_wise``: the val part of that split."""
CALIBRATION_BINS = 10
"""Equal-width bins of the predicted probability in the reliability plot."""
OBJECT_LABEL_FIELD = "obj_labels"
OBJECTS_FILE = "objects.json"
"""The generator's object table (label, name, class); the authors' datasets have none."""
UNKNOWN_CLASS = "unknown"
_ROW_KEYS = ("probabilities", "labels", "classes")


def select_analysis_indices(ds, split: str) -> np.ndarray:
    """Sorted datapoint indices of ``split`` (see :data:`ANALYSIS_SPLITS`)."""
    if split not in ANALYSIS_SPLITS:
        raise ConfigError(f"split={split!r} is unknown; use one of {ANALYSIS_SPLITS}")
    if split == "all":
        return np.arange(ds.num_datapoints, dtype=np.int64)
    return np.sort(ds.split(split)[1])


def read_object_table(ds) -> dict[int, dict]:
    """``{label: {"name", "class"}}`` from the dataset's ``objects.json`` (empty without one)."""
    path = Path(ds.root) / OBJECTS_FILE
    if not path.is_file():
        return {}
    try:
        rows = json.loads(path.read_text()).get("objects", [])
    except (json.JSONDecodeError, AttributeError) as exc:
        raise ConfigError(f"{path} is not an object table ({exc})") from exc
    return {
        int(r["label"]): {"name": str(r.get("name", r["label"])), "class": r.get("class") or ""}
        for r in rows
        if "label" in r
    }


def compute_binary_metrics(probabilities: np.ndarray, labels: np.ndarray) -> dict:
    """Accuracy, AP, positive rate and always-negative accuracy of one group of datapoints.

    Parameters
    ----------
    probabilities : (N,) float
        Predicted probability of success.
    labels : (N,) int
        0 or 1.

    Returns
    -------
    dict
        ``count``, ``positives``, ``accuracy``, ``ap`` (None when the group has one class
        only), ``positive_rate``, ``always_negative_accuracy``, ``mean_probability``.
    """
    from sklearn.metrics import average_precision_score

    p = np.asarray(probabilities, dtype=np.float64)
    y = np.asarray(labels, dtype=np.int64)
    n = len(y)
    if n == 0:
        return {"count": 0}
    positives = int(y.sum())
    return {
        "count": n,
        "positives": positives,
        "accuracy": float(np.mean((p > 0.5) == (y == 1))),
        "ap": float(average_precision_score(y, p)) if 0 < positives < n else None,
        "positive_rate": positives / n,
        "always_negative_accuracy": 1.0 - positives / n,
        "mean_probability": float(p.mean()),
    }


def compute_calibration(probabilities, labels, bins: int = CALIBRATION_BINS) -> dict:
    """Reliability table: per bin of predicted probability, its mean and the success rate.

    Returns
    -------
    dict
        ``edges`` (bins + 1,), ``count``, ``mean_probability`` and ``positive_rate`` per bin
        (None for an empty bin), and ``ece``, the expected calibration error (the
        count-weighted mean gap between the two).
    """
    p = np.asarray(probabilities, dtype=np.float64)
    y = np.asarray(labels, dtype=np.float64)
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.digitize(p, edges[1:-1]), 0, bins - 1)
    count, mean_p, rate = [], [], []
    gap = 0.0
    for b in range(bins):
        inside = which == b
        k = int(inside.sum())
        count.append(k)
        mean_p.append(float(p[inside].mean()) if k else None)
        rate.append(float(y[inside].mean()) if k else None)
        if k:
            gap += k * abs(mean_p[-1] - rate[-1])
    return {
        "edges": edges.round(6).tolist(),
        "count": count,
        "mean_probability": mean_p,
        "positive_rate": rate,
        "ece": gap / len(p) if len(p) else None,
    }


def analyze_model(
    weights,
    dataset,
    split: str = "all",
    threshold: float | None = None,
    batch_size: int = 1024,
) -> dict:
    """Score a checkpoint on a dataset, overall, per object class and per object.

    Parameters
    ----------
    weights : path
        Checkpoint ``NAME.safetensors``, ``NAME.json`` or ``NAME``.
    dataset : path
        Tensor dataset folder (ours or the authors' layout).
    split : {"all", "image_wise", "object_wise"}
        Which datapoints (see :data:`ANALYSIS_SPLITS`).
    threshold : float, optional
        Label: seal (where the dataset has the field) and robust wrench resistance > this.
        Default: the threshold the checkpoint was trained on (its card's ``label``), else the
        dataset's ``label_threshold``, else :data:`~suctionkit.learn.training.DEFAULT_THRESHOLD`.
    batch_size : int

    Returns
    -------
    dict
        ``weights``, ``dataset``, ``split``, ``threshold`` and ``threshold_source``,
        ``overall`` (see :func:`compute_binary_metrics`) with ``calibration``, ``per_class``
        and ``per_object`` (each a dict of metrics), and per datapoint ``probabilities``,
        ``labels`` and ``classes`` for the plots (numpy arrays; :func:`save_analysis` leaves
        them out of the JSON).

    Raises
    ------
    ConfigError
        Unknown split, a split the dataset lacks, no datapoints, or a dataset without a pose
        field the architecture reads.
    """
    from suctionkit.dataset import open_dataset
    from suctionkit.dataset.layout import DatasetError

    model, card = load_model(weights)
    try:
        ds = open_dataset(dataset)
        indices = select_analysis_indices(ds, split)
    except DatasetError as exc:
        raise ConfigError(str(exc)) from exc
    if len(indices) == 0:
        raise ConfigError(f"{dataset}: split {split!r} holds no datapoints")
    check_pose_fields(ds, model.spec)
    if threshold is not None:
        source = "option"
    elif (card.get("label") or {}).get("threshold") is not None:
        threshold, source = float(card["label"]["threshold"]), "model card"
    elif dataset_setting(ds.config, "label_threshold") is not None:
        threshold, source = float(dataset_setting(ds.config, "label_threshold")), "dataset"
    else:
        threshold, source = DEFAULT_THRESHOLD, "default"
    result = evaluate(model, ds, indices, float(threshold), batch_size=batch_size)
    p, y = result.probabilities, result.labels
    overall = compute_binary_metrics(p, y)
    overall["loss"] = result.loss
    overall["calibration"] = compute_calibration(p, y)
    per_class, per_object = {}, {}
    classes = np.full(len(y), UNKNOWN_CLASS, dtype=object)
    if OBJECT_LABEL_FIELD in ds.fields:
        # evaluate() streams sorted indices in order, so row i is datapoint indices[i].
        objects = ds.load_field(OBJECT_LABEL_FIELD)[indices].astype(np.int64)
        table = read_object_table(ds)
        classes = np.array(
            [table.get(int(o), {}).get("class") or UNKNOWN_CLASS for o in objects], dtype=object
        )
        for name in sorted(set(classes)):
            per_class[name] = compute_binary_metrics(p[classes == name], y[classes == name])
        for label in np.unique(objects):
            rows = objects == label
            entry = table.get(int(label), {})
            per_object[entry.get("name", f"object_{int(label)}")] = {
                "label": int(label),
                "class": entry.get("class") or UNKNOWN_CLASS,
                **compute_binary_metrics(p[rows], y[rows]),
            }
    else:
        log.warning("%s has no %s field: no per-object figures", dataset, OBJECT_LABEL_FIELD)
    return {
        "weights": str(weights),
        "architecture": model.spec.name,
        "dataset": str(dataset),
        "split": split,
        "threshold": float(threshold),
        "threshold_source": source,
        "label_rule": (
            "seal and robust_suction_wrench_resistance > threshold"
            if "seal" in ds.fields
            else "robust_suction_wrench_resistance > threshold (the dataset has no seal field)"
        ),
        "overall": overall,
        "per_class": per_class,
        "per_object": per_object,
        "probabilities": p,
        "labels": y,
        "classes": classes,
    }


def _json_safe(value):
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    return value


def save_analysis(result: dict, out_dir) -> list[Path]:
    """Write ``analysis.json``, ``pr.png`` and ``calibration.png`` into ``out_dir``.

    Returns
    -------
    list of Path
        The files written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.metrics import precision_recall_curve

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    p, y = result["probabilities"], result["labels"]
    summary = {k: v for k, v in result.items() if k not in _ROW_KEYS}
    paths = [out / "analysis.json", out / "pr.png", out / "calibration.png"]
    paths[0].write_text(json.dumps(_json_safe(summary), indent=1) + "\n")
    overall = result["overall"]

    fig, ax = plt.subplots(figsize=(5, 4))
    if overall.get("ap") is not None:
        prec, rec, _ = precision_recall_curve(y, p)
        ax.plot(rec, prec, label=f"all (AP {overall['ap']:.3f})")
    for name, m in result["per_class"].items():
        rows = result["classes"] == name
        if len(result["per_class"]) > 1 and m.get("ap") is not None:
            prec, rec, _ = precision_recall_curve(y[rows], p[rows])
            ax.plot(rec, prec, "--", label=f"{name} (AP {m['ap']:.3f})")
    ax.axhline(overall["positive_rate"], color="grey", lw=0.8, label="chance (positive rate)")
    ax.set(
        xlabel="recall",
        ylabel="precision",
        xlim=(0, 1),
        ylim=(0, 1.02),
        title=f"precision-recall, {result['split']}",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(paths[1], dpi=100)
    plt.close(fig)

    cal = overall["calibration"]
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.plot([0, 1], [0, 1], color="grey", lw=0.8, label="perfectly calibrated")
    xs = [m for m in cal["mean_probability"] if m is not None]
    ys = [r for r in cal["positive_rate"] if r is not None]
    ax.plot(xs, ys, "o-", label=f"GQ-CNN (ECE {cal['ece']:.3f})")
    ax.set(
        xlabel="predicted probability of success",
        ylabel="observed success rate",
        xlim=(0, 1),
        ylim=(0, 1),
        title=f"calibration, {result['split']}",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(paths[2], dpi=100)
    plt.close(fig)
    return paths
