"""Dataset generation: datapoints per second end to end, and peak memory against dataset size.

Each size runs ``suctionkit.dataset.generate_dataset`` in a fresh process on generated training
objects (seed 11, never test objects), with the ``dexnet3`` preset's per-object settings and 2
local workers (100 grasps per object, and the paper's 250). Reported per run: datapoints, wall
time (object loading, labels, rendering, thumbnails, shard writes and packing included),
datapoints/s, datapoints per CPU-second (driver and workers; what two idle cores would give is
twice that, since the work is embarrassingly parallel) and the peak resident memory of the driver
and of the largest worker.

    python benchmarks/dataset.py [--objects 12 48 96] [--grasps 100 250] [--workers 2]

``--preset dexnet3-image --variants plain seal footprint seal+footprint`` instead measures what
the two opt-in label options cost, side by side in one run on the same objects: ``seal`` adds
the round-13 fitted cup as a second seal (``--seal-contact-model
docs/results/seal_cup_round13.json``), ``footprint`` stores ``footprint_rms_m``
(``--footprint-input``). Compare them by datapoints per CPU-second, which load on the machine
moves less than wall time; the table gives each variant's ratio to the first.

Prints a table and writes ``benchmarks/results/dataset.json`` (``--out`` for another file).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, resource, sys, time
from pathlib import Path
from suctionkit.dataset import generate_dataset
from suctionkit.dataset.presets import PRESETS
from suctionkit.objects import load_object_folder
objects, out, workers = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
specs = list(load_object_folder(objects))[: int(sys.argv[4])]
config = PRESETS[sys.argv[6]].config.replace(grasps_per_object=int(sys.argv[5]))
variant = sys.argv[7].split("+")
if "seal" in variant:
    from suctionkit.contact.model import load_contact_model
    seal = load_contact_model(sys.argv[8]).to_dict()
    config = config.replace(seal_contact_model=seal)
if "footprint" in variant:
    config = config.replace(footprint_input=True)
start = time.perf_counter()
summary = generate_dataset(specs, out, config, workers=workers)
seconds = time.perf_counter() - start
entries = [json.loads(line) for line in (out / "manifest.jsonl").read_text().splitlines()]
own = resource.getrusage(resource.RUSAGE_SELF)
cpu = sum(e.get("cpu_seconds", 0.0) for e in entries) + own.ru_utime + own.ru_stime
print(json.dumps({
    "cpu_seconds": cpu,
    "worker_peak_mb": max(e.get("worker_peak_mb", 0.0) for e in entries),
    "objects": len(specs), "grasps_per_object": config.grasps_per_object,
    "datapoints": summary.num_datapoints, "seconds": seconds, "variant": sys.argv[7],
    "positive_fraction": summary.positive_fraction,
    "driver_peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
}))
"""


VARIANTS = ("plain", "seal", "footprint", "seal+footprint")
SEAL_CUP = Path(__file__).resolve().parents[1] / "docs" / "results" / "seal_cup_round13.json"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, nargs="+", default=[12, 48, 96])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--grasps",
        type=int,
        nargs="+",
        default=[100, 250],
        help="grasps per object: the dexnet3 preset's 100 and the paper's 250",
    )
    parser.add_argument("--preset", default="dexnet3", help="the preset's per-object config")
    parser.add_argument(
        "--variants",
        nargs="+",
        default=["plain"],
        choices=VARIANTS,
        help="label options measured side by side (plain: the preset as it is)",
    )
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "dataset.json"))
    args = parser.parse_args(argv)

    from suctionkit.objects import generate_objects

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        objects = Path(tmp) / "objects"
        generate_objects(objects, seed=11, count=max(args.objects))
        runs = [(g, n, v) for g in args.grasps for n in args.objects for v in args.variants]
        for i, (g, n, v) in enumerate(runs):
            out = Path(tmp) / f"out_{i}"
            proc = subprocess.run(
                [
                    sys.executable,
                    "-c",
                    CHILD,
                    str(objects),
                    str(out),
                    str(args.workers),
                    str(n),
                    str(g),
                    args.preset,
                    v,
                    str(SEAL_CUP),
                ],
                capture_output=True,
                text=True,
            )
            if proc.returncode:
                sys.exit(f"benchmark run {v} ({g} grasps, {n} objects) failed:\n{proc.stderr}")
            row = json.loads(proc.stdout.strip().splitlines()[-1])
            row["datapoints_per_s"] = row["datapoints"] / row["seconds"]
            row["datapoints_per_cpu_s"] = row["datapoints"] / row["cpu_seconds"]
            row["disk_mb"] = sum(f.stat().st_size for f in out.rglob("*") if f.is_file()) / 2**20
            same = [r for r in rows if (r["grasps_per_object"], r["objects"]) == (g, n)]
            first = same[0] if same else None
            row["cpu_ratio_to_first"] = (
                row["datapoints_per_cpu_s"] / first["datapoints_per_cpu_s"] if first else 1.0
            )
            rows.append(row)

    print(
        f"{'variant':>15} {'grasps':>7} {'objects':>8} {'datapoints':>11} {'seconds':>8} "
        f"{'dp/s':>8} {'dp/CPU-s':>9} {'driver MB':>10} {'worker MB':>10} {'disk MB':>8} "
        f"{'positive':>9} {'ratio':>6}"
    )
    for r in rows:
        print(
            f"{r['variant']:>15} {r['grasps_per_object']:>7} {r['objects']:>8} "
            f"{r['datapoints']:>11,} "
            f"{r['seconds']:>8.1f} {r['datapoints_per_s']:>8,.0f} "
            f"{r['datapoints_per_cpu_s']:>9,.0f} {r['driver_peak_mb']:>10.0f} "
            f"{r['worker_peak_mb']:>10.0f} {r['disk_mb']:>8.1f} {r['positive_fraction']:>9.3f} "
            f"{r['cpu_ratio_to_first']:>6.2f}"
        )
    result = {
        "benchmark": "dataset",
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_average": os.getloadavg(),
        },
        "command": " ".join(
            ["python", "benchmarks/dataset.py", *(argv if argv is not None else sys.argv[1:])]
        ),
        "preset": args.preset,
        "workers": args.workers,
        "rows": rows,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
