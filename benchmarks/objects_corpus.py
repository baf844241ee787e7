"""Every mesh of every URDF in ``pybullet_data`` through ``load_object``: how many load closed,
which repairs they needed, and why the rest are refused (per repair mode).

Run::

    python benchmarks/objects_corpus.py [--repair strict auto remesh hull]

Prints a table and writes ``benchmarks/results/objects_corpus.json``. Stable poses are not
computed (they do not affect whether a mesh loads).
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import time
from collections import Counter
from pathlib import Path

from suctionkit.errors import MeshError
from suctionkit.mesh import load_object
from suctionkit.objects.pybullet import list_urdf_meshes, load_pybullet_objects
from suctionkit.repair import REPAIR_MODES

RESULTS = Path(__file__).resolve().parent / "results" / "objects_corpus.json"


def _kind(step: str) -> str:
    """A repair step without its numbers ("merged 12 duplicate vertices" -> "merged N ...")."""
    step = re.sub(r"\d+x\d+x\d+", "NxNxN", step)  # remesh grid sizes
    step = re.sub(r"[+-]\d+(\.\d+)? %", "N %", step)  # volume changes, either sign
    return re.sub(r"(?<![a-z])\d+(\.\d+)?(e-?\d+)?(?![a-z])", "N", step)


def _cause(message: str) -> str:
    text = message.split(": ", 1)[-1]
    if "no such mesh file" in text:
        return "file missing"
    if "NaN or infinite" in text:
        return "NaN or infinite vertices"
    if "units across" in text or "m across" in text:
        return "wrong units (too large or too small in metres)"
    if "not a closed volume" in text:
        return "not closed after repair: " + re.sub(r"\d+", "N", text.split(": ", 1)[-1])[:90]
    return re.sub(r"\d+", "N", text)[:100]


def run_meshes(repair: str) -> dict:
    rows = list_urdf_meshes()
    closed, repaired, refused = 0, 0, Counter()
    repairs, other = Counter(), []
    start = time.perf_counter()
    for path, scale, _urdf in rows:
        try:
            obj = load_object(path, scale=scale, repair=repair, compute_poses=False)
        except MeshError as exc:
            refused[_cause(str(exc))] += 1
            continue
        except Exception as exc:  # noqa: BLE001 - the corpus test forbids these; count them
            other.append(f"{path}: {type(exc).__name__}: {exc}")
            continue
        closed += 1
        repaired += bool(obj.repairs)
        repairs.update({_kind(s) for s in obj.repairs})
    return {
        "meshes": len(rows),
        "closed": closed,
        "repaired": repaired,
        "refused": sum(refused.values()),
        "refused_by_cause": dict(refused.most_common()),
        "repairs": dict(repairs.most_common()),
        "other_errors": other,
        "seconds": round(time.perf_counter() - start, 1),
    }


def run_objects(repair: str) -> dict:
    objects = load_pybullet_objects(repair=repair)
    refused = {}
    for spec in objects:
        try:
            spec.load()
        except MeshError as exc:
            refused[spec.name] = str(exc)
    return {"objects": len(objects), "loaded": len(objects) - len(refused), "refused": refused}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repair", nargs="+", choices=REPAIR_MODES, default=list(REPAIR_MODES))
    args = parser.parse_args()
    results = {"machine": platform.platform(), "modes": {}}
    print(f"{'repair':8} {'meshes':>6} {'closed':>6} {'repaired':>8} {'refused':>7} {'s':>5}")
    for mode in args.repair:
        r = run_meshes(mode)
        r["pybullet_objects"] = run_objects(mode)
        results["modes"][mode] = r
        print(
            f"{mode:8} {r['meshes']:6d} {r['closed']:6d} {r['repaired']:8d} {r['refused']:7d} "
            f"{r['seconds']:5.0f}"
        )
    for mode, r in results["modes"].items():
        print(f"\n{mode}: repairs of the meshes that load closed")
        for step, n in r["repairs"].items():
            print(f"  {n:5d}  {step}")
        print(f"{mode}: refused")
        for cause, n in r["refused_by_cause"].items():
            print(f"  {n:5d}  {cause}")
        objs = r["pybullet_objects"]
        print(f"{mode}: pybullet objects (URDFs) loaded {objs['loaded']} of {objs['objects']}")
        for name, reason in objs["refused"].items():
            print(f"  refused {name}: {reason[-160:]}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    import pybullet_data

    text = json.dumps(results, indent=1).replace(pybullet_data.getDataPath(), "<pybullet_data>")
    RESULTS.write_text(text + "\n")
    print(f"\nwrote {RESULTS}")


if __name__ == "__main__":
    main()
