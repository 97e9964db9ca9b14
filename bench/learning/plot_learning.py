#!/usr/bin/env python3
"""Draws the episodes of bench_learning's JSON as a PNG, like Figure 6.3 of the
dissertation: per episode (one row each: learned, then heuristic)
  1. the world: clutter (dark), floor (light), the hidden H (red), the agent's start (cyan);
  2. the belief half way: cells some candidate pose covers (green), other covered
     cells (red), uncovered cells (blue), the found part of the target (yellow), agent (cyan);
  3. the same at the end (converged: the green cells are the estimated pose).
Only the standard library (zlib) is used, so no matplotlib is needed.

usage: plot_learning.py RESULTS.json OUT.png [--cell PIXELS]
"""
import argparse
import json
import struct
import zlib

DARK, LIGHT, RED, GREEN, BLUE, CYAN, YELLOW, WHITE, GRID = (
    (60, 60, 70), (225, 225, 215), (205, 50, 45), (60, 175, 75), (110, 150, 215),
    (0, 215, 230), (240, 200, 40), (255, 255, 255), (150, 150, 150))
COVERED, EMPTY, TARGET = 0, 1, 2  # learning::CellState


def write_png(path, pixels):
    height, width = len(pixels), len(pixels[0])
    raw = b"".join(b"\x00" + bytes(c for px in row for c in px) for row in pixels)

    def chunk(tag, data):
        body = tag + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 9)))
        f.write(chunk(b"IEND", b""))


def world_panel(ep):
    w, h = ep["width"], ep["height"]
    cells = ep["steps"][0]["cells"] if ep["steps"] else ep["final"]["cells"]
    truth = set(ep["truth"])
    colours = [DARK if c == COVERED else LIGHT for c in cells]
    for i in truth:
        colours[i] = RED
    sx, sy = ep["start"]
    colours[sy * w + sx] = CYAN
    return colours


def belief_panel(ep, cells, candidate_cells, agent):
    w = ep["width"]
    cand = set(candidate_cells)
    colours = []
    for i, c in enumerate(cells):
        if c == TARGET:
            colours.append(YELLOW)
        elif c == EMPTY:
            colours.append(BLUE)
        else:
            colours.append(GREEN if i in cand else RED)
    colours[agent[1] * w + agent[0]] = CYAN
    return colours


def panels(ep):
    out = [world_panel(ep)]
    steps = ep["steps"]
    if steps:
        mid = steps[len(steps) // 2]
        out.append(belief_panel(ep, mid["cells"], mid["candidate_cells"], mid["agent"]))
    fin = ep["final"]
    # At convergence the candidate set is the true footprint (or what is left of it).
    out.append(belief_panel(ep, fin["cells"], ep["truth"] if ep["success"] else [], fin["agent"]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("out")
    ap.add_argument("--cell", type=int, default=10, help="pixels per grid cell")
    args = ap.parse_args()
    with open(args.results) as f:
        results = json.load(f)
    episodes = results.get("episodes", [])
    if not episodes:
        raise SystemExit("plot_learning: no episodes in %s (run the bench without --no-held-out)" % args.results)
    w, h, s, gap = episodes[0]["width"], episodes[0]["height"], args.cell, args.cell
    rows = [panels(ep) for ep in episodes]
    ncols = max(len(r) for r in rows)
    width = ncols * w * s + (ncols + 1) * gap
    height = len(rows) * h * s + (len(rows) + 1) * gap
    img = [[WHITE] * width for _ in range(height)]
    for r, row in enumerate(rows):
        for c, colours in enumerate(row):
            x0, y0 = gap + c * (w * s + gap), gap + r * (h * s + gap)
            for i, col in enumerate(colours):
                cx, cy = i % w, h - 1 - i // w  # y grows upward in the grid
                for py in range(s):
                    line = img[y0 + cy * s + py]
                    for px in range(s):
                        edge = px == 0 or py == 0
                        line[x0 + cx * s + px] = GRID if edge else col
    write_png(args.out, img)
    for ep in episodes:
        print("%s: pose %s, %d actions, %s" % (ep["policy"], ep["truth_pose"], ep["actions"],
                                                "converged" if ep["success"] else "not converged"))
    print("wrote", args.out)


if __name__ == "__main__":
    main()
