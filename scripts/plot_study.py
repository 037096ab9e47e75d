#!/usr/bin/env python3
"""Draws a `dsm study` result: map error (p99) against bake time and against file size,
the Pareto front of error against time drawn as a line and its points labelled with their
knobs (the others unlabelled, so that the labels stay readable); a run measured below the
reference's own error, which the study cannot resolve, drawn hollow.

Usage: plot_study.py STUDY.json OUT.png [DPI]
Exit status: 0 drawn, 2 bad arguments or input, 3 matplotlib missing."""
import json
import sys


def label(run, has_volumes):
    text = "%dx%d e%g" % (run["samples"], run["samples"], run["epsilon"])
    if run.get("min_samples"):
        text = "%d-%s" % (run["min_samples"], text)
    if has_volumes:
        text += " h%g" % run["volume_step"]
    return text


def main(argv):
    if len(argv) not in (3, 4):
        print("usage: plot_study.py STUDY.json OUT.png [DPI]", file=sys.stderr)
        return 2
    try:
        dpi = int(argv[3]) if len(argv) == 4 else 110
    except ValueError:
        print("plot_study.py: DPI must be a whole number, got %r" % argv[3], file=sys.stderr)
        return 2
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("plot_study.py: matplotlib is not installed (Debian: apt-get install python3-matplotlib)",
              file=sys.stderr)
        return 3
    try:
        with open(argv[1]) as f:
            study = json.load(f)
        runs = study["runs"]
        pareto = study["pareto"]
    except (OSError, ValueError, KeyError) as e:
        print("plot_study.py: cannot read %s: %s" % (argv[1], e), file=sys.stderr)
        return 2
    has_volumes = any(r.get("volume_step") is not None for r in runs)
    # A given reference (--reference MAP) has no measured error: no line for it then.
    self_error = study["reference"].get("self_error") or {}
    ref_err = max([v["p99"] for v in self_error.values()] or [0.0])
    positive = [e for e in [r["map_error"]["p99"] for r in runs] + [ref_err] if e > 0]
    # An error of 0 (at the reference's own resolution) still has to sit on a log axis.
    floor = (min(positive) if positive else 1e-6) / 2
    err = [max(r["map_error"]["p99"], floor) for r in runs]
    knobs = sorted(set(r["knob"] for r in runs))
    colours = {k: "C%d" % i for i, k in enumerate(knobs)}

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5), constrained_layout=True)
    for ax, key, xlabel in ((axes[0], "bake_seconds", "bake time (s)"),
                            (axes[1], "file_bytes", "file size (MiB)")):
        scale = 1.0 / 1048576.0 if key == "file_bytes" else 1.0
        xs = [r[key] * scale for r in runs]
        for knob in knobs:
            idx = [i for i, r in enumerate(runs) if r["knob"] == knob and not r.get("below_reference_error")]
            ax.scatter([xs[i] for i in idx], [err[i] for i in idx], c=colours[knob], label=knob, s=28, zorder=3)
            hollow = [i for i, r in enumerate(runs) if r["knob"] == knob and r.get("below_reference_error")]
            if hollow:
                ax.scatter([xs[i] for i in hollow], [err[i] for i in hollow], facecolors="none",
                           edgecolors=colours[knob], s=28, zorder=3)
        # Labels on the front only, alternately above and below its line.
        for k, i in enumerate(sorted(pareto, key=lambda i: xs[i])):
            ax.annotate(label(runs[i], has_volumes), (xs[i], err[i]), fontsize=7,
                        xytext=(4, 5 if k % 2 == 0 else -11), textcoords="offset points")
        if key == "bake_seconds" and pareto:
            front = sorted(pareto, key=lambda i: xs[i])
            ax.plot([xs[i] for i in front], [err[i] for i in front], "k-", lw=1, zorder=2, label="Pareto front")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("map error, p99 of |V - V_reference|")
        ax.grid(True, which="both", alpha=0.3)
    if self_error:
        for ax in axes:
            ax.axhline(max(ref_err, floor), color="grey", ls="--", lw=0.8,
                       label="reference's own error (hollow: below it, not resolved)")
    axes[0].legend(fontsize=8)
    fig.suptitle("dsm study: %s (%d x %d, %s filter width %g)" % (
        study["scene"], study["base"]["resolution"][0], study["base"]["resolution"][1],
        study["base"]["filter"]["type"], study["base"]["filter"]["width"]), fontsize=10)
    try:
        fig.savefig(argv[2], dpi=dpi)
    except OSError as e:
        print("plot_study.py: cannot write %s: %s" % (argv[2], e), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
