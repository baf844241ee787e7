"""Aggregate trial records into the paper's tables and figures.

Writes, into a run folder:

``results.json``
    every metric of :func:`evaluation.metrics.compute_metrics` per protocol x planner x object
    class (with curves), per protocol x planner overall and per object, failure reasons, errors,
    and the paper's numbers for comparison.
``report.md``
    tables laid out like the paper's Table III (novel objects: AP and success rate per class),
    Table II (known-best: AP, success rate) and Table IV (known-random: AP, accuracy, rank
    correlation), each with the paper's number in parentheses where it exists.
``<protocol>_success_attempt.png``, ``<protocol>_precision_recall.png``
    success-attempt-rate curves (Figs. 6, 7) and precision-recall curves (Fig. 8), one panel per
    object class, one line per planner.
``bin_picks_over_time.png``
    the bin protocol's successful picks against robot time, one line per planner; its table
    (success rate, cleared fraction, picks per hour: :func:`evaluation.metrics.compute_bin_metrics`)
    heads ``report.md``'s bin section.

Every trial counts in every metric. A trial in which something raised (``planner_error``,
``setup_error``, ``judge_error``) is a failure like a dropped object, and is also listed with its
exception under ``errors``; ``report.md`` counts outcomes by reason per planner and class.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from evaluation.config import DEFAULT_CYCLE_TIME_S
from evaluation.metrics import compute_bin_metrics, compute_metrics
from suctionkit.objects.classes import IMPOSSIBLE, OBJECT_CLASSES, UNCLASSIFIED

log = logging.getLogger(__name__)

CLASS_ORDER = (*OBJECT_CLASSES, IMPOSSIBLE, UNCLASSIFIED)

# The paper's numbers (Mahler et al. 2018). AP and success rate in percent.
PAPER_TABLE_III = {  # novel objects, image-based policies: class -> (AP, success rate)
    "Planarity": {"basic": (81, 74), "typical": (69, 67), "adversarial": (48, 47)},
    "Centroid": {"basic": (89, 92), "typical": (80, 78), "adversarial": (47, 38)},
    "Planarity-Centroid": {"basic": (98, 94), "typical": (94, 86), "adversarial": (64, 62)},
    "GQ-CNN (ADV)": {"basic": (83, 77), "typical": (75, 67), "adversarial": (86, 81)},
    "GQ-CNN (DN3)": {"basic": (99, 98), "typical": (97, 82), "adversarial": (61, 58)},
}
PAPER_TABLE_II = {  # known model, best precomputed grasp, Adversarial: (AP, success rate)
    # Appendix Table II; the main text (Sec. VII-C) gives RWR 99 % AP.
    "PC3D": (88, 80),
    "SS": (89, 84),
    "WR": (93, 80),
    "RWR": (100, 92),
}
PAPER_TABLE_IV = {  # known model, random reachable grasps: (AP %, accuracy %, Spearman)
    "PC3D": (71, 68, 0.36),
    "SS": (75, 74, 0.49),
    "WR": (78, 77, 0.52),
    "RWR": (80, 75, 0.62),
}
_PAPER_NAMES = {
    "planarity": "Planarity",
    "centroid": "Centroid",
    "planarity_centroid": "Planarity-Centroid",
    "pc3d": "PC3D",
    "spring_stretch": "SS",
    "wrench_resistance": "WR",
    "robust_wrench_resistance": "RWR",
}


def paper_row_name(planner: str) -> str | None:
    """The paper's name of a registered planner, or None when the paper has no such row.

    GQ-CNN planners map to "GQ-CNN (ADV)" when their name mentions ``adv``, else "GQ-CNN (DN3)".
    """
    if planner in _PAPER_NAMES:
        return _PAPER_NAMES[planner]
    if "gqcnn" in planner:
        return "GQ-CNN (ADV)" if "adv" in planner else "GQ-CNN (DN3)"
    return None


def _paper_numbers(protocol: str, planner: str, object_class: str | None) -> dict:
    row = paper_row_name(planner)
    if protocol == "novel" and row in PAPER_TABLE_III:
        ap, sr = PAPER_TABLE_III[row].get(object_class, (None, None))
        return {} if ap is None else {"ap": ap, "success_rate": sr}
    if object_class != "adversarial":
        return {}
    if protocol == "known-best" and row in PAPER_TABLE_II:
        ap, sr = PAPER_TABLE_II[row]
        return {"ap": ap, "success_rate": sr}
    if protocol == "known-random" and row in PAPER_TABLE_IV:
        ap, acc, rho = PAPER_TABLE_IV[row]
        return {"ap": ap, "accuracy": acc, "spearman": rho}
    return {}


def _ordered_classes(classes) -> list[str]:
    known = [c for c in CLASS_ORDER if c in classes]
    return known + sorted(set(classes) - set(known))


def _group_arrays(records: list[dict]) -> tuple[np.ndarray, ...]:
    q = np.array([np.nan if r["quality"] is None else r["quality"] for r in records], float)
    s = np.array([bool(r["success"]) for r in records], bool)
    attempted = np.array([r["grasp"] is not None for r in records], bool)
    t = np.array(
        [np.nan if r["planning_time_s"] is None else r["planning_time_s"] for r in records], float
    )
    return q, s, attempted, t


def _metrics(records: list[dict], threshold: float, curves: bool = True) -> dict:
    q, s, attempted, t = _group_arrays(records)
    m = compute_metrics(q, s, attempted, t, threshold)
    reasons: dict[str, int] = {}
    for r in records:
        reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
    m["reasons"] = dict(sorted(reasons.items()))
    if not curves:
        m.pop("success_attempt")
        m.pop("precision_recall")
    return m


def compute_results(records: list[dict], config: dict | None = None) -> dict:
    """Every metric per protocol, planner and object class (and per object), JSON-ready.

    Parameters
    ----------
    records : list of dict
        Trial records (``evaluation.runner``).
    config : dict, optional
        The run's ``EvaluationConfig.to_dict()``; stored alongside and its
        ``accuracy_threshold`` used.
    """
    config = dict(config or {})
    threshold = float(config.get("accuracy_threshold", 0.5))
    out: dict = {"config": config, "protocols": {}}
    for protocol in dict.fromkeys(r["protocol"] for r in records):
        rows = [r for r in records if r["protocol"] == protocol]
        errors = [r for r in rows if r.get("error")]
        good = rows  # failures of every kind count, errors included
        planners = list(dict.fromkeys(r["planner"] for r in rows))
        classes = _ordered_classes({r["class"] for r in rows})
        by_class, overall, by_object = {}, {}, {}
        for p in planners:
            mine = [r for r in good if r["planner"] == p]
            by_class[p] = {}
            for c in classes:
                group = [r for r in mine if r["class"] == c]
                if group:
                    by_class[p][c] = _metrics(group, threshold)
                    by_class[p][c]["paper"] = _paper_numbers(protocol, p, c)
            overall[p] = _metrics(mine, threshold)
            if protocol == "bin":
                cycle = float(config.get("cycle_time_s", DEFAULT_CYCLE_TIME_S))
                overall[p].update(compute_bin_metrics(mine, cycle))
            by_object[p] = {}
            for name in dict.fromkeys(r["object"] for r in mine):
                group = [r for r in mine if r["object"] == name]
                by_object[p][name] = _metrics(group, threshold, curves=False)
                by_object[p][name]["class"] = group[0]["class"]
        out["protocols"][protocol] = {
            "planners": planners,
            "model_known": {
                p: any(r.get("model_known", False) for r in rows if r["planner"] == p)
                for p in planners
            },
            "classes": classes,
            "trials": len(rows),
            "by_class": by_class,
            "overall": overall,
            "by_object": by_object,
            "errors": [
                {k: r[k] for k in ("object", "planner", "trial", "phase", "error")} for r in errors
            ],
        }
    return out


# ----------------------------------------------------------------------------- text tables
def _pct(value) -> str:
    return "-" if value is None else f"{100 * value:.0f}"


def _paper(paper: dict, key: str, scale: float = 1.0, fmt: str = "{:.0f}") -> str:
    value = paper.get(key)
    return "" if value is None else f" ({fmt.format(value * scale)})"


def _success_cell(m: dict) -> str:
    sr = m["success_rate"]
    if sr["rate"] is None:
        return "-"
    return f"{_pct(sr['rate'])} [{_pct(sr['ci_low'])}-{_pct(sr['ci_high'])}]"


def _time_cell(m: dict) -> str:
    mean = m["planning_time_s"]["mean"]
    return "-" if mean is None else f"{mean:.3g}"


def format_results_table(results: dict, protocol: str = "novel") -> str:
    """A plain-text table: one row per planner and class with AP, success rate [95 % CI],
    trials and mean planning time. (For the terminal; ``report.md`` has the paper layout.)"""
    block = results["protocols"].get(protocol)
    if block is None:
        return f"(no {protocol} trials)"
    header = ("planner", "class", "AP %", "success % [95% CI]", "trials", "plan s")
    rows = []
    for p in block["planners"]:
        for c, m in block["by_class"][p].items():
            rows.append((p, c, _pct(m["ap"]), _success_cell(m), str(m["trials"]), _time_cell(m)))
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(str(x).ljust(w) for x, w in zip(row, widths)) for row in rows]
    return "\n".join(lines)


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _novel_section(block: dict) -> str:
    classes = block["classes"]
    header = ["Planner"]
    for c in classes:
        header += [f"{c.capitalize()} AP (%)", f"{c.capitalize()} Success (%) [95% CI]"]
    header += ["Trials", "Plan time (s)"]
    rows = []
    known = block.get("model_known", {})
    for p in block["planners"]:
        row = [p + (" \u2020" if known.get(p) else "")]
        for c in classes:
            m = block["by_class"][p].get(c)
            if m is None:
                row += ["-", "-"]
                continue
            row += [
                _pct(m["ap"]) + _paper(m["paper"], "ap"),
                _success_cell(m) + _paper(m["paper"], "success_rate"),
            ]
        overall = block["overall"][p]
        row += [str(overall["trials"]), _time_cell(overall)]
        rows.append(row)
    return (
        "## Novel objects (paper Table III, Fig. 7)\n\n"
        "Plan one grasp from a noisy depth image of the object in a random resting pose.\n\n"
        + _md_table(header, rows)
        + (
            "\n\n\u2020 known-model planner: given the object's mesh and true pose besides the "
            "image, so not a point-cloud policy like the paper's Table III rows."
            if any(known.get(p) for p in block["planners"])
            else ""
        )
    )


def _known_rows(block: dict):
    """``(planner, class label, metrics)`` per planner and class, plus "all" over several
    classes. The paper's known-model numbers are for its Adversarial objects, so they appear on
    the adversarial row only."""
    for p in block["planners"]:
        classes = list(block["by_class"][p])
        for c in classes:
            yield p, c, block["by_class"][p][c]
        if len(classes) > 1:
            yield p, "all", {**block["overall"][p], "paper": {}}


def _known_best_section(block: dict) -> str:
    rows = [
        [
            p,
            c,
            _pct(m["ap"]) + _paper(m["paper"], "ap"),
            _success_cell(m) + _paper(m["paper"], "success_rate"),
            str(m["trials"]),
            _time_cell(m),
        ]
        for p, c, m in _known_rows(block)
    ]
    header = ["Metric", "Class", "AP (%)", "Success Rate (%) [95% CI]", "Trials", "Scoring (s)"]
    return (
        "## Known objects, best precomputed grasp (paper Table II, Fig. 6)\n\n"
        "The object in a known stable pose; execute the grasp of the precomputed set with the "
        "highest metric value. The paper's numbers are for its Adversarial objects.\n\n"
        + _md_table(header, rows)
    )


def _known_random_section(block: dict) -> str:
    rows = []
    for p, c, m in _known_rows(block):
        rho = "-" if m["spearman"] is None else f"{m['spearman']:.2f}"
        rows.append(
            [
                p,
                c,
                _pct(m["ap"]) + _paper(m["paper"], "ap"),
                _pct(m["accuracy"]) + _paper(m["paper"], "accuracy"),
                rho + _paper(m["paper"], "spearman", fmt="{:.2f}"),
                str(m["trials"]),
                _pct(m["success_rate"]["rate"]),
            ]
        )
    header = ["Metric", "Class", "AP (%)", "Accuracy (%)", "Rank Correlation", "Trials",
              "Successes (%)"]  # fmt: skip
    threshold = next(iter(block["overall"].values()), {}).get("accuracy_threshold", 0.5)
    return (
        "## Known objects, random reachable grasps (paper Table IV, Fig. 8)\n\n"
        "Execute grasps drawn uniformly from the reachable precomputed set; each metric's score "
        f"of the same grasps is judged against the outcomes (accuracy: quality > {threshold}). "
        "The paper's numbers are for its Adversarial objects.\n\n" + _md_table(header, rows)
    )


REASON_ORDER = (
    "success",
    "no_grasp",
    "unreachable",
    "collision",
    "no_seal",
    "not_lifted",
    "dropped_lifting",
    "dropped_transport",
    "planner_error",
    "setup_error",
    "judge_error",
)
"""Columns of the outcomes table: the judge's reasons in trial order, then the errors."""


def _reasons_section(results: dict) -> str:
    parts = ["## Outcomes by reason\n"]
    for protocol, block in results["protocols"].items():
        seen = {k for p in block["planners"] for m in block["by_class"][p].values()
                for k in m["reasons"]}  # fmt: skip
        reasons = [k for k in REASON_ORDER if k in seen] + sorted(seen - set(REASON_ORDER))
        rows = [
            [p, c, str(m["trials"]), *(str(m["reasons"].get(k, 0)) for k in reasons)]
            for p in block["planners"]
            for c, m in block["by_class"][p].items()
        ]
        parts.append(
            f"### {protocol}\n\n" + _md_table(["Planner", "Class", "Trials", *reasons], rows)
        )
        if block["errors"]:
            parts.append(
                f"{len(block['errors'])} trial(s) raised an error; each counts as a failure in "
                "every metric: "
                + "; ".join(
                    f"{e['object']} / {e['planner']} / trial {e['trial']}: {e['error']}"
                    for e in block["errors"][:10]
                )
            )
    return "\n\n".join(parts)


def _per_object_section(results: dict) -> str:
    """Successes per object and planner ("k/n"), in a collapsed block per protocol."""
    parts = ["## Per object\n"]
    for protocol, block in results["protocols"].items():
        names = list(dict.fromkeys(o for p in block["planners"] for o in block["by_object"][p]))
        rows = []
        for name in names:
            cls = next(
                block["by_object"][p][name]["class"]
                for p in block["planners"]
                if name in block["by_object"][p]
            )
            cells = []
            for p in block["planners"]:
                m = block["by_object"][p].get(name)
                sr = None if m is None else m["success_rate"]
                cells.append("-" if sr is None else f"{sr['successes']}/{sr['trials']}")
            rows.append([name, cls, *cells])
        table = _md_table(["Object", "Class", *block["planners"]], rows)
        parts.append(
            f"<details><summary>{protocol}: successes / trials</summary>\n\n{table}\n\n</details>"
        )
    return "\n\n".join(parts)


def _bin_rows(block: dict) -> list[list[str]]:
    rows = []
    for p in block["planners"]:
        m = block["overall"][p]
        pph = m.get("picks_per_hour")
        rows.append([
            p, str(m["bins"]), str(m["objects"]), str(m["picks"]), _success_cell(m),
            _pct(m["cleared_fraction"]), "-" if pph is None else f"{pph:.0f}", _time_cell(m),
            ", ".join(f"{k} {v}" for k, v in m["stop_reasons"].items()),
        ])  # fmt: skip
    return rows


BIN_HEADER = ["Planner", "Bins", "Objects", "Picks", "Success % [95% CI]", "Cleared %",
              "Picks / h", "Plan s", "Bins ended by"]  # fmt: skip


def _bin_section(block: dict) -> str:
    cycle = next(iter(block["overall"].values()), {}).get("cycle_time_s", DEFAULT_CYCLE_TIME_S)
    return (
        "## Bin picking (heaps)\n\n"
        "Each planner clears its own copy of every bin, pick after pick, until the bin is "
        "empty, after a run of failed picks, or at the pick budget. Success % is over picks; "
        "cleared % is the objects picked out over the objects put in; picks per hour are "
        f"successes per hour of measured planning time plus an assumed robot cycle of {cycle:g} s "
        "per executed pick.\n\n" + _md_table(BIN_HEADER, _bin_rows(block))
    )


def format_bin_table(results: dict) -> str:
    """A plain-text table of the bin protocol: one row per planner."""
    block = results["protocols"].get("bin")
    if block is None:
        return "(no bin picks)"
    rows = _bin_rows(block)
    widths = [max(len(str(x)) for x in col) for col in zip(BIN_HEADER, *rows)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(BIN_HEADER, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(str(x).ljust(w) for x, w in zip(row, widths)) for row in rows]
    return "\n".join(lines)


SECTIONS = {
    "bin": _bin_section,
    "novel": _novel_section,
    "known-best": _known_best_section,
    "known-random": _known_random_section,
}


def format_report_markdown(results: dict, figures: dict[str, list[str]] | None = None) -> str:
    """``report.md`` text; ``figures`` maps a protocol to its PNG file names."""
    config = results.get("config", {})
    lines = [
        "# suctionkit evaluation",
        "",
        f"Object sets: {', '.join(config.get('object_sets', [])) or '-'}; "
        f"trials: {config.get('trials', '-')}; seed: {config.get('seed', '-')}"
        + (f"; max objects per set: {config['max_objects']}" if config.get("max_objects") else ""),
        "",
        "Numbers in parentheses are the paper's (Mahler et al., Dex-Net 3.0, physical trials on "
        "an ABB YuMi); ours come from the simulated judge. Success rates carry a Wilson 95 % "
        "interval. A trial in which the planner returned no grasp is a failure with quality 0 "
        "in AP, precision-recall, accuracy and rank correlation, and is not attempted in the "
        "success-attempt curves.",
    ]
    for protocol, block in results["protocols"].items():
        lines += ["", SECTIONS[protocol](block)]
        for name in (figures or {}).get(protocol, []):
            lines += ["", f"![{name}]({name})"]
    lines += ["", _reasons_section(results), "", _per_object_section(results), ""]
    skipped = config.get("skipped_objects") or []
    if skipped:
        lines += ["## Skipped object files", ""]
        lines += [f"- `{file}`: {reason}" for file, reason in skipped]
        lines += [""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- figures
def _plot_curves(block: dict, kind: str, title: str, path: Path) -> None:
    """One panel per class, one line per planner (same colour in every panel), one legend
    below the panels; precision-recall panels list each planner's AP in that class."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    classes, planner_names = block["classes"], block["planners"]
    fig, axes = plt.subplots(
        1, len(classes), figsize=(max(4.2 * len(classes), 8.0), 4.4), squeeze=False, sharey=True
    )
    colours = plt.get_cmap("tab10")
    handles = {}
    for ax, c in zip(axes[0], classes):
        ap_lines, trials = [], 0
        for i, p in enumerate(planner_names):
            m = block["by_class"][p].get(c)
            if m is None:
                continue
            trials = max(trials, m["trials"])
            # Past ten planners the colours repeat: the next ten are dashed.
            style = {"color": colours(i % 10), "lw": 1.5, "ls": ("-", "--", ":")[i // 10 % 3]}
            if kind == "success_attempt":
                curve = m["success_attempt"]
                x = np.array(curve["attempt_rate"], float)
                y = np.array([np.nan if v is None else v for v in curve["success_rate"]], float)
                keep = np.isfinite(y)
                (line,) = ax.plot(x[keep], y[keep], marker="o", ms=2.5, **style)
            else:
                curve = m["precision_recall"]
                (line,) = ax.step(curve["recall"], curve["precision"], where="post", **style)
                ap_lines.append(f"{p}: {_pct(m['ap'])}")
            handles[p] = line
        if ap_lines:
            ax.text(
                0.03, 0.03, "AP (%)\n" + "\n".join(ap_lines), transform=ax.transAxes,
                fontsize=6.5, va="bottom", bbox={"fc": "white", "alpha": 0.75, "lw": 0},
            )  # fmt: skip
        ax.set_title(f"{c} ({trials} trials per planner)", fontsize=10)
        ax.set_xlabel("attempt rate" if kind == "success_attempt" else "recall")
        ax.set_xlim(-0.02, 1.02)
        ax.set_ylim(-0.02, 1.05)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success rate" if kind == "success_attempt" else "precision")
    fig.suptitle(title)
    fig.legend(
        [handles[p] for p in planner_names if p in handles],
        [p for p in planner_names if p in handles],
        loc="lower center", ncol=min(len(handles), 4), fontsize=8, frameon=False,
    )  # fmt: skip
    rows = -(-len(handles) // 4)
    fig.tight_layout(rect=(0, 0.05 + 0.045 * rows, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_picks_over_time(block: dict, path: Path) -> None:
    """Cumulative successful picks against robot time (planning plus cycle), one line per
    planner, its bins one after another."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for p in block["planners"]:
        curve = block["overall"][p]["picks_over_time"]
        t = np.concatenate([[0.0], np.asarray(curve["time_s"], float)]) / 60.0
        s = np.concatenate([[0], np.asarray(curve["successes"], float)])
        ax.step(t, s, where="post", label=p)
    ax.set_xlabel("robot time (min): planning + cycle per executed pick")
    ax.set_ylabel("successful picks")
    ax.set_title("bin picking: picks over time")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(results: dict, out_dir: str | Path) -> dict[str, list[str]]:
    """Write the PNGs of every protocol; returns ``{protocol: [file names]}``."""
    out = Path(out_dir)
    names: dict[str, list[str]] = {}
    titles = {
        "novel": "novel objects",
        "known-best": "known objects, best precomputed grasp",
        "known-random": "known objects, random reachable grasps",
    }
    for protocol, block in results["protocols"].items():
        names[protocol] = []
        if protocol == "bin":
            _plot_picks_over_time(block, out / "bin_picks_over_time.png")
            names[protocol].append("bin_picks_over_time.png")
            continue
        for kind, what in (
            ("success_attempt", "success rate vs attempt rate"),
            ("precision_recall", "precision-recall"),
        ):
            name = f"{protocol}_{kind}.png"
            _plot_curves(block, kind, f"{what}: {titles.get(protocol, protocol)}", out / name)
            names[protocol].append(name)
    return names


def write_report(records: list[dict], out_dir: str | Path, config: dict | None = None) -> dict:
    """Write ``results.json``, ``report.md`` and the PNGs into ``out_dir``; return the results."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = compute_results(records, config)
    (out / "results.json").write_text(json.dumps(results, indent=1, allow_nan=False) + "\n")
    figures = write_figures(results, out)
    (out / "report.md").write_text(format_report_markdown(results, figures))
    log.info("report written to %s", out)
    return results
