#!/usr/bin/env python3
"""What `dsm bake --max-error E` costs against the plain bake of the knobs it chose, as whole
processes: for each scene and E, the median wall time of RUNS `--max-error` bakes that
measure (the choice kept beside the output by the run before is removed first), of RUNS
reruns that read that kept choice, and of RUNS plain bakes with the chosen samples, volume
step(s) and epsilon, and the ratios (issue 31's targets: at most 2 and 1.1). Also checks that
every run chose the same knobs and wrote the same bytes (the choice is by counted work, never
by a clock).

Usage: max_error_cost.py [--dsm DSM] [--runs N] [--resolution W] [--threads T]
                         --errors E1,E2,... SCENE.json [SCENE.json ...]
Prints one table row per scene and error; exit status 1 if a run's choice or bytes differ."""
import argparse
import glob
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time


def run(command):
    start = time.monotonic()
    done = subprocess.run(command, capture_output=True, text=True)
    seconds = time.monotonic() - start
    if done.returncode != 0:
        sys.exit("max_error_cost.py: %s failed (%d): %s" % (" ".join(command), done.returncode, done.stderr))
    return seconds, json.loads(done.stdout.splitlines()[-1])


def digest(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+")
    parser.add_argument("--dsm", default=os.path.join(os.path.dirname(__file__), "..", "build", "apps", "dsm"))
    parser.add_argument("--errors", default="0.05,0.02,0.01")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--resolution", type=int, default=0, help="W: a W x W map (default: the scene's)")
    parser.add_argument("--threads", type=int, default=0)
    a = parser.parse_args()
    common = ["--threads", str(a.threads), "--json"]
    if a.resolution:
        common += ["--resolution", str(a.resolution), str(a.resolution)]
    same = True
    print("| scene | E | chose | achieved p99 (pilot) | --max-error run | rerun (kept choice) | plain bake | ratio | rerun ratio |")
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, "map.dtex")
        for scene in a.scenes:
            for e in a.errors.split(","):
                times, reruns, choices, digests = [], [], set(), set()
                for _ in range(a.runs):
                    for kept in glob.glob(os.path.join(folder, ".dsm-max-error-*.json")):
                        os.remove(kept)
                    seconds, summary = run([a.dsm, "bake", scene, "-o", out, "--max-error", e] + common)
                    times.append(seconds)
                    steps = summary.get("volume_steps") or summary.get("volume_step")
                    choices.add(json.dumps([summary["samples"], summary["epsilon"], steps]))
                    digests.add(digest(out))
                for _ in range(a.runs):
                    seconds, again = run([a.dsm, "bake", scene, "-o", out, "--max-error", e] + common)
                    reruns.append(seconds)
                    if not again["max_error"].get("cached"):
                        sys.exit("max_error_cost.py: the rerun did not read the kept choice")
                    digests.add(digest(out))
                if len(choices) > 1 or len(digests) > 1:
                    same = False
                n, eps, steps = json.loads(sorted(choices)[0])
                plain = ["--samples", str(n), "--epsilon", repr(eps)]
                if isinstance(steps, list):
                    plain += ["--step", repr(min(steps))]  # the finest; the scene keeps its ratios
                elif steps is not None:
                    plain += ["--step", repr(steps)]
                plainTimes = [run([a.dsm, "bake", scene, "-o", out] + plain + common)[0] for _ in range(a.runs)]
                chose = "%dx%d, eps %.3g%s" % (n, n, eps, "" if steps is None else ", step %s" % steps)
                whole, rerun = statistics.median(times), statistics.median(reruns)
                base = statistics.median(plainTimes)
                print("| %s | %s | %s%s | %.4g | %.2f s | %.2f s | %.2f s | %.2f | %.2f |" % (
                    os.path.basename(scene), e, chose, "" if len(choices) == 1 else " (CHOICES DIFFER)",
                    summary["max_error"]["achieved_p99"], whole, rerun, base, whole / base, rerun / base))
                sys.stdout.flush()
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
