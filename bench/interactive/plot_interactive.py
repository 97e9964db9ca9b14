#!/usr/bin/env python3
"""Fig. 6.10 from bench_interactive's JSON: the position (cm) and orientation
(deg) error of the target's pose estimate after each push, per policy: the
median over the runs (solid) and the mean (dashed).

usage: /usr/bin/python3 bench/interactive/plot_interactive.py RESULTS.json OUT.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    results = json.load(open(sys.argv[1]))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for name, data in results["policies"].items():
        rows = data["per_push"]
        k = [r["push"] for r in rows]
        for ax, key, unit in ((axes[0], "position_cm", "cm"), (axes[1], "orientation_deg", "deg")):
            median = [r[key + "_median"] for r in rows]
            mean = [r[key + "_mean"] for r in rows]
            line, = ax.plot(k, median, marker="o", label=name + " (median)")
            ax.plot(k, mean, linestyle="--", color=line.get_color(), alpha=0.6, label=name + " (mean)")
    axes[0].set_ylabel("position error [cm]")
    axes[1].set_ylabel("orientation error [deg]")
    for ax in axes:
        ax.set_xlabel("pushes")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Impact wrench in clutter: pose error per push over %d runs" % results["runs"])
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)
    print("wrote", sys.argv[2])


if __name__ == "__main__":
    main()
