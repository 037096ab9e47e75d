#!/usr/bin/env python3
"""What splitting a bake into region parts costs: the CPU seconds of the parts' processes
against one process baking the whole map, medians of several rounds.

  /usr/bin/python3 bench/region_overhead.py SCENE [--dsm build/apps/dsm] [--resolution 512]
      [--regions 4] [--rounds 3] [--threads 2]

Each round bakes the whole map once and then its parts, cut tile-aligned (as dsm farm cuts
them) and cut off the tile grid (every cut 7 pixels past a tile edge), each part a process of
its own, and checks that the stitched parts are byte for byte the whole map. It prints, per
split, the parts' total CPU against the whole's, for whole processes and for the bake stage
alone (`dsm bake --json`'s cpu_seconds): the bake stage repeats only the filter's margins at
the cuts; a process also repeats loading the scene and building its BVH.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def bake(dsm, scene, out, resolution, threads, region=None):
    args = [dsm, "bake", scene, "-o", out, "--resolution", str(resolution), str(resolution), "--json",
            "--threads", str(threads)]
    if region:
        args += ["--region"] + [str(v) for v in region]
    before = os.times()
    run = subprocess.run(args, capture_output=True, text=True)
    after = os.times()
    if run.returncode != 0:
        sys.exit("dsm bake failed: " + run.stderr)
    summary = json.loads(run.stdout)
    process = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    return process, summary["cpu_seconds"]["bake"]


def cuts(resolution, parts, tile, aligned):
    """Columns x rows of about equal rectangles, cut on tile edges or 7 pixels past them."""
    cols = 1
    while cols * cols < parts:
        cols += 1
    while parts % cols:
        cols -= 1
    rows = parts // cols

    def edges(n):
        out = [0]
        for k in range(1, n):
            e = round(resolution * k / n / tile) * tile
            out.append(e if aligned else min(resolution - 1, e + 7))
        return out + [resolution]

    xs, ys = edges(cols), edges(rows)
    return [(xs[i], ys[j], xs[i + 1], ys[j + 1]) for j in range(rows) for i in range(cols)]


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("--dsm", default=os.path.join(here, "..", "build", "apps", "dsm"))
    parser.add_argument("--resolution", type=int, default=512)
    parser.add_argument("--regions", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--tile", type=int, default=32, help="the scene's tile size")
    a = parser.parse_args()
    with tempfile.TemporaryDirectory() as work:
        whole_path = os.path.join(work, "whole.dtex")
        ratios = {"tile-aligned": ([], []), "off the tile grid": ([], [])}
        for _ in range(a.rounds):
            whole = bake(a.dsm, a.scene, whole_path, a.resolution, a.threads)
            for name, aligned in (("tile-aligned", True), ("off the tile grid", False)):
                process = stage = 0.0
                paths = []
                for k, region in enumerate(cuts(a.resolution, a.regions, a.tile, aligned)):
                    paths.append(os.path.join(work, "part%d.dtex" % k))
                    p, s = bake(a.dsm, a.scene, paths[-1], a.resolution, a.threads, region)
                    process += p
                    stage += s
                os.makedirs(os.path.join(work, "stitched"), exist_ok=True)
                stitched = os.path.join(work, "stitched", "whole.dtex")
                subprocess.run([a.dsm, "stitch", *paths, "-o", stitched, "-q"], check=True)
                with open(stitched, "rb") as f, open(whole_path, "rb") as g:
                    if f.read() != g.read():
                        sys.exit("the stitched map differs from the whole bake (%s)" % name)
                ratios[name][0].append(process / whole[0])
                ratios[name][1].append(stage / whole[1])
            print("round: whole map %.2f s CPU (bake stage %.2f s)" % whole, flush=True)
        print("%d regions at %d^2, medians of %d rounds, parts' CPU / whole map's CPU:" %
              (a.regions, a.resolution, a.rounds))
        for name, (process, stage) in ratios.items():
            print("  %-18s whole processes %.3f   bake stage %.3f" %
                  (name, statistics.median(process), statistics.median(stage)))


if __name__ == "__main__":
    main()
