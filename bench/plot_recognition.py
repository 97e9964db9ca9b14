#!/usr/bin/python3
"""Plots the figures of bench_recognition's JSON: the confusion matrix
(Fig. 4.4), the noise curve (Fig. 4.5) and the per-stage scene results.

Usage: /usr/bin/python3 bench/plot_recognition.py docs/bench/recognition.json docs/images/
Needs Debian's python3-matplotlib.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def confusion(data, title, path):
    classes = data["classes"]
    m = data["confusion"]
    rows = [[v / max(1, sum(r)) for v in r] for r in m]
    fig, ax = plt.subplots(figsize=(8, 7))
    im = ax.imshow(rows, cmap="viridis", vmin=0, vmax=1)
    ax.set_xticks(range(len(classes)))
    ax.set_yticks(range(len(classes)))
    ax.set_xticklabels(classes, rotation=90, fontsize=8)
    ax.set_yticklabels(classes, fontsize=8)
    ax.set_xlabel("predicted class")
    ax.set_ylabel("actual class")
    ax.set_title(f"{title}: class accuracy {data['accuracy']:.3f} ({data['queries']} queries)")
    fig.colorbar(im, ax=ax, fraction=0.046)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# Fig. 4.5 of the dissertation, read off its data labels (approximate).
DISSERTATION_FIG_4_5 = {0.05: 0.99, 0.1: 0.99, 0.5: 0.82, 1.0: 0.46, 5.0: 0.06}


def noise(points, path, without=None):
    s = [p["sigma_cm"] for p in points]
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.plot(s, [p["template_views_accuracy"] for p in points], "o-", label="template views")
    ax.plot(s, [p["held_out_accuracy"] for p in points], "s-", label="held-out views")
    if without:
        ax.plot([p["sigma_cm"] for p in without], [p["held_out_accuracy"] for p in without], "s--", color="gray",
                label="held-out, without range denoising")
    ax.plot(list(DISSERTATION_FIG_4_5), list(DISSERTATION_FIG_4_5.values()), "x:", color="black",
            label="dissertation Fig. 4.5 (approx.)")
    ax.set_xscale("log")
    ax.set_xlabel("Gaussian noise along the ray, sigma [cm]")
    ax.set_ylabel("class accuracy")
    ax.set_ylim(0, 1.02)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("VP-Tree class accuracy against depth noise")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


STAGES = [("vp_tree", "VP-Tree"), ("+grouping", "+ grouping"), ("+icp", "+ ICP"),
          ("+verification", "+ verification\n(full pipeline)")]


def scene_stages(scenes, path):
    """Precision, recall and ADD(-S) per stage, and the full pipeline's time by stage."""
    stages = [(key, label) for key, label in STAGES if key in scenes]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [3, 2]})
    metrics = [("precision", "precision"), ("recall", "recall"), ("add_under_10pct_of_diameter", "ADD(-S) < 10 %")]
    width = 0.26
    for i, (metric, label) in enumerate(metrics):
        xs = [j + (i - 1) * width for j in range(len(stages))]
        values = [scenes[key][metric] for key, _ in stages]
        bars = ax.bar(xs, values, width, label=label)
        for bar, v in zip(bars, values):
            ax.text(bar.get_x() + bar.get_width() / 2, v + 0.01, f"{v:.2f}", ha="center", fontsize=7)
    ax.axhline(0.9, color="gray", linestyle=":", linewidth=1)
    ax.axhline(0.8, color="gray", linestyle=":", linewidth=1)
    ax.set_xticks(range(len(stages)))
    ax.set_xticklabels([label for _, label in stages], fontsize=8)
    ax.set_ylim(0, 1.08)
    ax.set_title(f"{scenes['scenes']} cluttered scenes: what each stage adds (targets 0.9 / 0.8 dotted)", fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
    full = scenes.get("+verification")
    if full:
        times = full["mean_stage_ms"]
        names = sorted(times, key=lambda k: times[k])
        bx.barh(names, [times[k] for k in names], color="tab:gray")
        for y, k in enumerate(names):
            bx.text(times[k] + 3, y, f"{times[k]:.0f}", va="center", fontsize=8)
        bx.set_xlabel("thread-ms per scene (2 threads)")
        bx.set_title(f"full pipeline: {full['median_scene_ms']:.0f} ms median per scene", fontsize=9)
        bx.set_xlim(0, max(times.values()) * 1.2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    data = json.load(open(sys.argv[1]))
    out = sys.argv[2] if len(sys.argv) > 2 else "."
    os.makedirs(out, exist_ok=True)
    if "confusion" in data:
        confusion(data["confusion"]["held_out_views"], "held-out views", os.path.join(out, "confusion_held_out.png"))
        confusion(data["confusion"]["template_views"], "template views", os.path.join(out, "confusion_templates.png"))
    if "noise" in data:
        noise(data["noise"], os.path.join(out, "noise_curve.png"), data.get("noise_without_range_denoise"))
    if "scenes" in data:
        scene_stages(data["scenes"], os.path.join(out, "scene_stages.png"))


if __name__ == "__main__":
    main()
