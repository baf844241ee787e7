"""How repeatable is the dataset's label at each number of robust samples J?

For grasps on validation objects (generated with seed 2: training families, never the test
set), robust wrench resistance is computed twice with independent random streams at each J. A
label that is mostly binomial noise disagrees with itself: the table gives the binary label's
agreement between the two draws (``seal and RWR > threshold``) over all grasps and over the
grasps that either draw labels positive (the rare class, where label noise hurts training), the
standard deviation of the RWR difference, and the CPU time per grasp, so J can be chosen as a
cost-accuracy trade. The labels are the shipped contact model's (``ContactModel()``: its cup,
perturbations and target mass)::

    python scripts/label_repeatability.py --json docs/results/label_repeatability.json
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from suctionkit.contact.model import ContactModel  # noqa: E402
from suctionkit.contact.robust import compute_robustness  # noqa: E402
from suctionkit.contact.sampling import sample_surface_grasps  # noqa: E402
from suctionkit.dataset.generate import LABEL_THRESHOLD  # noqa: E402
from suctionkit.objects.writing import generate_objects  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", default="10,25,50,100", help="values of J")
    parser.add_argument("--objects", type=int, default=12, help="validation objects (seed 2)")
    parser.add_argument("--grasps", type=int, default=250, help="grasps per object")
    parser.add_argument("--threshold", type=float, default=LABEL_THRESHOLD)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    values = [int(v) for v in args.samples.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        _, objects = generate_objects(Path(tmp), seed=2, count=args.objects)
    rows = []
    model = ContactModel()  # the shipped (calibrated) contact model; J is varied below
    for j in values:
        agree, diffs, ambiguous, seconds, n, either = 0, [], 0, 0.0, 0, 0
        for k, obj in enumerate(objects.values()):
            grasps = sample_surface_grasps(obj, args.grasps, np.random.default_rng(k))
            pose = obj.stable_poses[0]
            labels, q = [], []
            for stream in (0, 1):
                t0 = time.process_time()
                result = compute_robustness(
                    obj, grasps, model.cup, j, np.random.default_rng([k, j, stream]),
                    model.perturbations, pose, mass_kg=model.target_mass_kg(obj),
                )  # fmt: skip
                seconds += time.process_time() - t0
                sealed = result.nominal_sealed & result.valid
                q.append(np.where(sealed, result.quality, 0.0))
                labels.append(sealed & (result.quality > args.threshold))
            agree += int(np.sum(labels[0] == labels[1]))
            either += int(np.sum(labels[0] | labels[1]))
            diffs.append(q[0] - q[1])
            ambiguous += int(np.sum(labels[0] != labels[1]))
            n += len(grasps)
        diff = np.concatenate(diffs)
        rows.append({
            "num_robust_samples": j, "grasps": n, "label_agreement": agree / n,
            "label_flips": ambiguous, "positive_in_either": either,
            "positive_agreement": 1.0 - ambiguous / max(either, 1),
            "rwr_difference_std": float(diff.std()),
            "ms_per_grasp": 1e3 * seconds / (2 * n),
        })  # fmt: skip
        r = rows[-1]
        print(
            f"J={j:<4d} grasps {n:6d}  label agreement {100 * r['label_agreement']:6.2f} %  "
            f"flips {ambiguous:5d} of {either:5d} positive in either "
            f"({100 * r['positive_agreement']:5.1f} % agree)  "
            f"std(RWR1 - RWR2) {r['rwr_difference_std']:.3f}  "
            f"{r['ms_per_grasp']:.3f} ms/grasp",
            flush=True,
        )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        command = "python scripts/label_repeatability.py " + " ".join(
            sys.argv[1:] if argv is None else argv
        )
        payload = {"command": command, "threshold": args.threshold, "rows": rows}
        args.json.write_text(json.dumps(payload, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
