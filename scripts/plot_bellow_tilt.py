"""Plot the bellow's tilt and the lip's peel load over a trial, for ``docs/judge.md``.

Three scenes, judged by the default judge without execution noise:

- a 0.45 kg box (8 x 6 x 5 cm) held 6 mm off its centre of mass (it swings under the cup and
  is held);
- a 0.6 kg box (16 x 6 x 5 cm) held 60 mm off it (the bellow reaches its stop and the lip
  peels);
- a 0.2 kg post 12 cm tall held at its top (it swings in transport).

    python scripts/plot_bellow_tilt.py --plot docs/judge_bellow_tilt.png \\
        --json docs/results/judge_bellow_tilt.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from evaluation.sim import PHASES, JudgeConfig, simulate_trial  # noqa: E402
from suctionkit.geometry import make_transform  # noqa: E402
from suctionkit.grasp import SuctionGrasps  # noqa: E402
from suctionkit.mesh import create_box  # noqa: E402

SCENES = (
    ("0.45 kg box, cup 6 mm off the centre of mass", (0.08, 0.06, 0.05), 0.45, 0.006),
    ("0.6 kg box, cup 60 mm off the centre of mass", (0.16, 0.06, 0.05), 0.6, 0.06),
    ("0.2 kg post 12 cm tall, cup on top", (0.04, 0.04, 0.12), 0.2, 0.0),
)


def run_scene(extents, mass_kg, offset_m, config: JudgeConfig):
    box = create_box(extents, mass_kg=mass_kg)
    T = make_transform(translation=[0.0, 0.0, extents[2] / 2])
    grasp = SuctionGrasps.from_arrays([[offset_m, 0.0, extents[2]]], [[0.0, 0.0, -1.0]], "world")
    return simulate_trial(box, T, grasp, config, record_trace=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", type=Path, required=True)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    config = JudgeConfig()
    fig, axes = plt.subplots(2, len(SCENES), figsize=(14, 6), sharex="col")
    results = []
    for col, (title, extents, mass, offset) in enumerate(SCENES):
        outcome, trace = run_scene(extents, mass, offset, config)
        t = trace.time_s
        ax_tilt, ax_load = axes[0, col], axes[1, col]
        ax_tilt.plot(t, trace.tilt_deg, color="tab:blue")
        ax_tilt.axhline(config.tool.bellow_max_tilt_deg, color="k", ls=":", lw=1)
        ax_tilt.text(t[0], config.tool.bellow_max_tilt_deg + 0.5, "hard stop", fontsize=7)
        labels = ("pull", "peel", "shear", "twist")
        for j, lab in enumerate(labels):
            u = np.where(trace.judged, trace.utilisation[:, j], np.nan)
            ax_load.plot(t, u, label=lab)
        ax_load.axhline(1.0, color="k", ls=":", lw=1)
        for ax in (ax_tilt, ax_load):
            for phase in (4, 5):  # shade transport and hold
                steps = np.nonzero(trace.phase == phase)[0]
                if steps.size:
                    ax.axvspan(t[steps[0]], t[steps[-1]], color="0.92", zorder=0)
            ax.grid(alpha=0.3)
        ax_tilt.set_title(f"{title}\n{outcome.reason}" + (
            f" ({outcome.failure_mode})" if outcome.failure_mode else ""), fontsize=9)  # fmt: skip
        ax_tilt.set_ylabel("bellow tilt (deg)")
        ax_load.set_ylabel("load / limit")
        ax_load.set_xlabel("time since attaching (s); grey: transport, hold")
        ax_load.set_ylim(0, 1.3)
        results.append({
            "scene": title, "extents_m": extents, "mass_kg": mass, "offset_m": offset,
            "outcome": outcome.to_dict(), "max_tilt_deg": float(trace.tilt_deg.max()),
            "end_phase": PHASES[int(trace.phase[-1])],
        })  # fmt: skip
    axes[1, 0].legend(fontsize=8)
    fig.suptitle("The compliant bellow: tilt and lip loads over a trial (default judge)")
    fig.tight_layout()
    args.plot.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.plot, dpi=110)
    plt.close(fig)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        command = "python scripts/plot_bellow_tilt.py " + " ".join(
            sys.argv[1:] if argv is None else argv
        )
        args.json.write_text(json.dumps({"command": command, "scenes": results}, indent=1) + "\n")
    for r in results:
        o = r["outcome"]
        print(f"{r['scene']}: {o['reason']} {o['failure_mode']} max tilt {r['max_tilt_deg']:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
