#!/usr/bin/env python3
"""Lookups per second from Python (dsm.Map.visibility on a NumPy array) against the C++ loop
on the same map, points, options and threads (libdsm_c's dsm_visibility_array, called through
ctypes in this process), medians of several runs, and their ratio.

  PYTHONPATH=build/python /usr/bin/python3 bench/python_lookup_rate.py MAP [--points N] [--threads T]
      [--libdsm-c build/capi/libdsm_c.so] [--runs R]

Both sides pay the same per-point work (the filtered lookup); Python adds the array's
conversion and the GIL's release, so the ratio is what the binding costs.
"""
import argparse
import ctypes
import os
import statistics
import time

import numpy as np

import dsm


class Options(ctypes.Structure):
    _fields_ = [("filter", ctypes.c_int), ("width", ctypes.c_double), ("bias", ctypes.c_double),
                ("auto_bias", ctypes.c_int), ("normal", ctypes.c_double * 3), ("footprint", ctypes.c_double)]


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("map")
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--threads", type=int, default=0)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--box", type=float, nargs=6, metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                        help="points uniformly in this world box (default: over the map's window and "
                             "its middle pixel's depths; a point light's cube map needs --box)")
    parser.add_argument("--libdsm-c", default=os.path.join(here, "..", "build", "capi", "libdsm_c.so"))
    args = parser.parse_args()

    lib = ctypes.CDLL(args.libdsm_c)
    lib.dsm_map_open.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_void_p)]
    lib.dsm_visibility_array.argtypes = [ctypes.c_void_p, ctypes.POINTER(Options), ctypes.c_size_t,
                                         ctypes.POINTER(ctypes.c_double), ctypes.c_int, ctypes.c_int,
                                         ctypes.POINTER(ctypes.c_float)]
    lib.dsm_last_error.restype = ctypes.c_char_p
    handle = ctypes.c_void_p()
    if lib.dsm_map_open(args.map.encode(), None, 0, ctypes.byref(handle)) != 0:
        raise SystemExit(lib.dsm_last_error().decode())

    m = dsm.Map(args.map)
    info = m.info
    # Points spread over the map's own depth range and window: world points from raster
    # positions through the inverse of the map's matrices.
    rng = np.random.default_rng(1)
    n = args.points
    if args.box:
        lo, hi = np.array(args.box[:3]), np.array(args.box[3:])
        points = np.ascontiguousarray(lo + rng.uniform(0, 1, (n, 3)) * (hi - lo))
    elif info["cube_map"]:
        raise SystemExit("a point light's cube map: give the points' world box with --box")
    else:
        points = window_points(m, info, rng, n)
    run_bench(lib, handle, m, info, points, args)


def window_points(m, info, rng, n):
    to_world = np.linalg.inv(info["light_to_raster"] @ info["world_to_light"])
    depths = [d for d in (m.pixel(info["width"] // 2, info["height"] // 2)[0])] or [1.0]
    z = rng.uniform(min(depths), max(depths) + 1e-3, n)
    x = rng.uniform(0, info["width"], n)
    y = rng.uniform(0, info["height"], n)
    # Raster (x, y) at light depth z: for an orthographic map hw = 1, for a perspective one hw = z.
    persp = info["light_to_raster"][3, 2] != 0
    w = z if persp else np.ones(n)
    h = np.column_stack([x * w, y * w, np.zeros(n), w])
    cam_guess = (to_world @ h.T).T
    points = cam_guess[:, :3] / cam_guess[:, 3:4]
    if not persp:  # put them at depth z along the light's axis
        axis = np.linalg.inv(info["world_to_light"])[:3, 2]
        cam = (info["world_to_light"] @ np.column_stack([points, np.ones(n)]).T).T
        points = points + np.outer(z - cam[:, 2], axis)
    return np.ascontiguousarray(points)


def run_bench(lib, handle, m, info, points, args):
    n = len(points)
    options = Options(1, 2.0, 0.0, 0, (0.0, 0.0, 0.0), 0.0)  # a width-2 tent, no bias
    out = np.empty(n * max(1, info["channels"]), dtype=np.float32)
    p_ptr = points.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    o_ptr = out.ctypes.data_as(ctypes.POINTER(ctypes.c_float))

    def cxx():
        lib.dsm_visibility_array(handle, ctypes.byref(options), n, p_ptr, 0, args.threads, o_ptr)

    def python():
        return m.visibility(points, filter="triangle", width=2.0, bias=0.0, threads=args.threads)

    cxx(), python()  # warm the tile caches
    rates = {"C++": [], "Python": []}
    for _ in range(args.runs):
        for name, run in (("C++", cxx), ("Python", python)):
            start = time.perf_counter()
            run()
            rates[name].append(n / (time.perf_counter() - start))
    if not np.array_equal(python(), out[:n]):
        raise SystemExit("the two sides disagree")
    c, p = statistics.median(rates["C++"]), statistics.median(rates["Python"])
    print(f"mean V {float(out[:n].mean()):.3f}, {float((out[:n] < 1).mean()) * 100:.0f}% of the points in some shadow")
    print(f"{n} points, threads {args.threads or os.cpu_count()}, medians of {args.runs} runs: "
          f"C++ {c / 1e6:.2f} M lookups/s, Python {p / 1e6:.2f} M lookups/s, ratio {p / c:.3f}")


if __name__ == "__main__":
    main()
