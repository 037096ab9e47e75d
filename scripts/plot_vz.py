#!/usr/bin/env python3
"""Draws one deep shadow map pixel's visibility V(z), as `dsm plot` writes it out, like
RenderMan's dsview: V against light depth, one line per channel, the nodes marked, read as the
map's interpretation says (linear between nodes, or a staircase), constant before the first
node and after the last.

Usage: plot_vz.py PIXEL.json OUT.png
PIXEL.json: {"title", "interpretation": "continuous" | "discrete", "channels",
             "depths": [...], "values": [[per node, per channel]...],
             optional "point": {"depth", "visibility": [...]}}
Exit status: 0 drawn, 2 bad arguments or input, 3 matplotlib missing."""
import json
import sys


def main(argv):
    if len(argv) != 3:
        print("usage: plot_vz.py PIXEL.json OUT.png", file=sys.stderr)
        return 2
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("plot_vz.py: matplotlib is not installed (Debian: apt-get install python3-matplotlib)",
              file=sys.stderr)
        return 3
    try:
        with open(argv[1]) as f:
            pixel = json.load(f)
        depths = [float(z) for z in pixel["depths"]]
        values = pixel["values"]
        channels = int(pixel["channels"])
        discrete = pixel["interpretation"] == "discrete"
    except (OSError, ValueError, KeyError, TypeError) as e:
        print("plot_vz.py: cannot read %s: %s" % (argv[1], e), file=sys.stderr)
        return 2

    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    names = ["V"] if channels == 1 else ["R", "G", "B"]
    colours = ["k"] if channels == 1 else ["tab:red", "tab:green", "tab:blue"]
    point = pixel.get("point")
    if depths:
        span = max(depths[-1] - depths[0], 1e-6 * max(abs(depths[-1]), 1.0), 1e-12)
        lo, hi = depths[0] - 0.05 * span, depths[-1] + 0.05 * span
        if point is not None:
            lo, hi = min(lo, point["depth"] - 0.05 * span), max(hi, point["depth"] + 0.05 * span)
        for c in range(channels):
            v = [float(node[c]) for node in values]
            # Constant before the first node and after the last (docs/CORE.md).
            xs, ys = [lo] + depths + [hi], [v[0]] + v + [v[-1]]
            ax.plot(xs, ys, color=colours[c], label=names[c], linewidth=1.4,
                    drawstyle="steps-post" if discrete else "default")
            ax.plot(depths, v, "o", color=colours[c], markersize=3)
        ax.set_xlim(lo, hi)
    else:
        ax.axhline(1.0, color="k", linewidth=1.4, label="V (no nodes: fully lit)")
    if point is not None:
        ax.axvline(point["depth"], color="0.5", linestyle="--", linewidth=1)
        for c, v in enumerate(point["visibility"]):
            ax.plot([point["depth"]], [v], "x", color=colours[c], markersize=9,
                    label="the point" if c == 0 else None)
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel("light depth")
    ax.set_ylabel("visibility V(z)")
    ax.set_title(pixel.get("title", ""), fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize=9)
    try:
        fig.savefig(argv[2], dpi=100)
    except (OSError, ValueError) as e:
        print("plot_vz.py: cannot write %s: %s" % (argv[2], e), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
