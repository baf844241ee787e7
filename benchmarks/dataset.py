"""Dataset generation: datapoints per second end to end, and peak memory against dataset size.

Each size runs ``suctionkit.dataset.generate_dataset`` in a fresh process on generated training
objects (seed 11, never test objects), with the ``dexnet3`` preset's per-object settings and 2
local workers (100 grasps per object, and the paper's 250). Reported per run: datapoints, wall
time (object loading, labels, rendering, thumbnails, shard writes and packing included),
datapoints/s, datapoints per CPU-second (driver and workers; what two idle cores would give is
twice that, since the work is embarrassingly parallel) and the peak resident memory of the driver
and of the largest worker.

    python benchmarks/dataset.py [--objects 12 48 96] [--grasps 100 250] [--workers 2]

Prints a table and writes ``benchmarks/results/dataset.json``.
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
config = PRESETS["dexnet3"].config.replace(grasps_per_object=int(sys.argv[5]))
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
    "datapoints": summary.num_datapoints, "seconds": seconds,
    "positive_fraction": summary.positive_fraction,
    "driver_peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
}))
"""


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
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "dataset.json"))
    args = parser.parse_args(argv)

    from suctionkit.objects import generate_objects

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        objects = Path(tmp) / "objects"
        generate_objects(objects, seed=11, count=max(args.objects))
        for g, n in [(g, n) for g in args.grasps for n in args.objects]:
            out = Path(tmp) / f"out_{g}_{n}"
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
                ],
                capture_output=True,
                text=True,
                check=True,
            )
            row = json.loads(proc.stdout.strip().splitlines()[-1])
            row["datapoints_per_s"] = row["datapoints"] / row["seconds"]
            row["datapoints_per_cpu_s"] = row["datapoints"] / row["cpu_seconds"]
            row["disk_mb"] = sum(f.stat().st_size for f in out.rglob("*") if f.is_file()) / 2**20
            rows.append(row)

    print(
        f"{'grasps':>7} {'objects':>8} {'datapoints':>11} {'seconds':>8} {'dp/s':>8} "
        f"{'dp/CPU-s':>9} {'driver MB':>10} {'worker MB':>10} {'disk MB':>8} {'positive':>9}"
    )
    for r in rows:
        print(
            f"{r['grasps_per_object']:>7} {r['objects']:>8} {r['datapoints']:>11,} "
            f"{r['seconds']:>8.1f} {r['datapoints_per_s']:>8,.0f} "
            f"{r['datapoints_per_cpu_s']:>9,.0f} {r['driver_peak_mb']:>10.0f} "
            f"{r['worker_peak_mb']:>10.0f} {r['disk_mb']:>8.1f} {r['positive_fraction']:>9.3f}"
        )
    result = {
        "benchmark": "dataset",
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_average": os.getloadavg(),
        },
        "workers": args.workers,
        "rows": rows,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
