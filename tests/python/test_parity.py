"""One request through every entry point: the dsm command line, Python's import dsm and C's
libdsm_c (through ctypes) must give the same bytes for the same bake and the same numbers for
the same lookup. Each case names the request once and runs it three ways; the command line is
the reference because its behaviour is the documented one (README, docs/). Run by ctest with
PYTHONPATH=build/python, DSM_EXE=the dsm binary, DSM_C_LIBRARY=libdsm_c.so."""
import ctypes
import json
import os
import pathlib
import re
import subprocess

import numpy as np
import pytest

import dsm

DSM_EXE = os.environ["DSM_EXE"]
C_LIBRARY = os.environ["DSM_C_LIBRARY"]

# Scenes small enough to bake in a fraction of a second, one per kind of map.
SLAB = {  # a smoke slab over a half-transparent ground, mip-mapped, zlib at level 9
    "light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [4, 4], "near": 1, "far": 20},
    "map": {"resolution": [40, 40], "samples": 2, "epsilon": 0.002, "mipmap": True, "compression": "zlib",
            "compression_level": 9},
    "objects": [
        {"type": "box_volume", "min": [-1.8, 1, -1.8], "max": [1.8, 2, 1.8], "density": 0.5},
        {"type": "quad", "center": [0.3, 0, 0], "normal": [0, 1, 0], "size": [2, 2], "opacity": 0.6},
    ],
}
RGB = {  # a coloured card over an opaque ground under a spot light
    "light": {"type": "spot", "from": [0, 6, 0], "to": [0, 0, 0], "up": [0, 0, 1], "fov": 40, "near": 1,
              "far": 20},
    "map": {"resolution": [32, 32], "samples": 3, "epsilon": 0.005},
    "objects": [
        {"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [8, 8]},
        {"type": "quad", "center": [0.4, 1, 0], "normal": [0, 1, 0], "size": [1, 1], "opacity": [0.2, 0.5, 0.8]},
    ],
}
POINT = {  # a point light's six faces: a sphere above a ground
    "light": {"type": "point", "from": [0, 2, 0], "near": 0.05, "far": 20},
    "map": {"resolution": [24, 24], "samples": 2, "epsilon": 0.01, "compression": "zstd"},
    "objects": [
        {"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [8, 8]},
        {"type": "sphere", "center": [0.8, 1, 0], "radius": 0.4, "opacity": 0.7},
    ],
}
SPHERE = {  # nothing but the light and the objects: max_error chooses every knob
    "light": {"type": "spot", "from": [0, 6, 0], "to": [0, 0, 0], "up": [0, 0, 1], "fov": 50, "near": 1,
              "far": 20},
    "map": {"resolution": [32, 32]},
    "objects": [
        {"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [8, 8]},
        {"type": "sphere", "center": [0, 1, 0], "radius": 0.6, "opacity": 0.7},
    ],
}

# The summary keys whose values depend on the clock or the output's name.
UNTIMED = ("seconds", "cpu_seconds", "output", "warnings")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("parity")


def write_scene(folder, name, scene):
    path = folder / (name + ".json")
    path.write_text(json.dumps(scene))
    return path


def cli_bake(scene_path, output, *flags):
    result = subprocess.run([DSM_EXE, "bake", str(scene_path), "-o", str(output), "--json", *flags],
                            capture_output=True, text=True, check=True)
    return json.loads(result.stdout)


def twin_outputs(folder, name):
    """Two outputs of the same file name (a mip-mapped map records its own name in its levels)."""
    for side in ("cli", "py"):
        (folder / side).mkdir(exist_ok=True)
    return folder / "cli" / (name + ".dtex"), folder / "py" / (name + ".dtex")


def untimed(summary):
    return {k: v for k, v in summary.items() if k not in UNTIMED}


class C:
    """libdsm_c through ctypes: the C API exactly as a C renderer calls it."""

    class Options(ctypes.Structure):
        _fields_ = [("filter", ctypes.c_int), ("width", ctypes.c_double), ("bias", ctypes.c_double),
                    ("auto_bias", ctypes.c_int), ("normal", ctypes.c_double * 3), ("footprint", ctypes.c_double)]

    def __init__(self):
        self.lib = ctypes.CDLL(C_LIBRARY)
        self.lib.dsm_last_error.restype = ctypes.c_char_p

    def check(self, status):
        assert status == 0, self.lib.dsm_last_error().decode()

    def visibility(self, path, points, image=None, normal=None, footprint=0.0, channels=1):
        handle = ctypes.c_void_p()
        self.check(self.lib.dsm_map_open(str(path).encode(), image.encode() if image else None, ctypes.c_size_t(0),
                                         ctypes.byref(handle)))
        try:
            options = C.Options()
            self.check(self.lib.dsm_map_recommended_options(handle, ctypes.byref(options)))
            options.footprint = footprint
            context = ctypes.c_void_p()
            self.check(self.lib.dsm_context_create(ctypes.byref(context)))
            out = np.zeros((len(points), channels), dtype=np.float32)
            n = (ctypes.c_double * 3)(*normal) if normal is not None else None
            for k, p in enumerate(points):
                self.check(self.lib.dsm_visibility(handle, context, ctypes.byref(options), (ctypes.c_double * 3)(*p),
                                                   n, out[k].ctypes.data_as(ctypes.POINTER(ctypes.c_float))))
            self.lib.dsm_context_destroy(context)
            return out[:, 0] if channels == 1 else out
        finally:
            self.lib.dsm_map_close(handle)


def cli_lookup(path, points, *flags):
    text = "".join("%.17g %.17g %.17g\n" % tuple(p) for p in points)
    out = subprocess.run([DSM_EXE, "lookup", str(path), "--points", "-", "--json", *flags], input=text,
                         capture_output=True, text=True, check=True).stdout
    return np.array([json.loads(line)["visibility"] for line in out.splitlines()], dtype=np.float32)


def ground_points(n, spread, seed):
    """Points on and just above the ground, where the self-shadowing bias matters."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-spread, spread, n), rng.choice([0.0, 0.001, 0.5, 1.5], n),
                            rng.uniform(-spread, spread, n)])


# --- bakes: the same bytes ------------------------------------------------------------------

@pytest.mark.parametrize("name, scene, flags, keywords", [
    ("slab", SLAB, [], {}),
    ("rgb", RGB, [], {}),
    ("point", POINT, [], {}),
    ("rgb_overrides", RGB, ["--samples", "2", "--epsilon", "0.02"], {"samples": 2, "epsilon": 0.02}),
])
def test_a_bake_is_the_same_bytes_from_the_command_line_and_python(folder, name, scene, flags, keywords):
    path = write_scene(folder, name, scene)
    cli_map, py_map = twin_outputs(folder, name)
    cli_summary = cli_bake(path, cli_map, *flags)
    py_summary = dsm.bake(path, py_map, **keywords)  # a pathlib.Path for both
    assert cli_map.read_bytes() == py_map.read_bytes()
    assert untimed(json.loads(json.dumps(py_summary))) == untimed(cli_summary)
    assert py_summary["output"] == str(py_map) and py_summary["resolution"] == tuple(cli_summary["resolution"])


def test_mip_levels_keep_the_scenes_compression_level_in_python_too(folder):
    # The levels are written by the pipeline with the scene's zlib level, from any entry point:
    # each level above the base is smaller at level 9 than at level 1.
    def level_bytes(path):
        info = json.loads(subprocess.run([DSM_EXE, "info", str(path), "--json"], capture_output=True, text=True,
                                         check=True).stdout)
        return [image["bytes"] for image in info["images"][1:]]

    for level in (1, 9):
        dsm.bake(dict(SLAB, map=dict(SLAB["map"], compression_level=level)), folder / ("level%d.dtex" % level))
    nine, one = level_bytes(folder / "level9.dtex"), level_bytes(folder / "level1.dtex")
    assert len(nine) == len(one) == 6
    assert all(a < b for a, b in zip(nine[:3], one[:3])), (nine, one)


def test_max_error_chooses_the_same_knobs_and_bytes_in_python(folder):
    path = write_scene(folder, "sphere", SPHERE)
    cli_map, py_map = twin_outputs(folder, "maxerr")
    cli_summary = cli_bake(path, cli_map, "--max-error", "0.05", "--threads", "2")
    py_summary = dsm.bake(path, py_map, max_error=0.05, threads=2)
    assert py_summary["max_error"] == cli_summary["max_error"]
    assert (py_summary["samples"], py_summary["epsilon"]) == (cli_summary["samples"], cli_summary["epsilon"])
    assert cli_map.read_bytes() == py_map.read_bytes()
    assert dsm.Map(py_map).info["metadata"]["max_error"].startswith("requested map error 0.05; ")


def test_python_logs_the_lines_the_command_line_prints(folder):
    # dsm bake's standard error, without its "dsm: " and the progress lines, is log's lines.
    path = write_scene(folder, "logged", SPHERE)
    cli = subprocess.run([DSM_EXE, "bake", str(path), "-o", str(folder / "logged-cli.dtex"), "--max-error", "0.05",
                          "--threads", "2", "--json"], capture_output=True, text=True, check=True)
    lines = []
    dsm.bake(path, folder / "logged-py.dtex", max_error=0.05, threads=2, log=lines.append)
    def untimed_line(line):
        return re.sub(r"[0-9]+\.[0-9]+ s\b", "T s", line)
    expected = [untimed_line(l[len("dsm: "):]) for l in cli.stderr.splitlines() if l.startswith("dsm: ")]
    assert [untimed_line(l) for l in lines] == expected
    assert any(l.startswith("max error 0.05: ") for l in lines)


def test_max_error_keeps_the_knobs_python_gives_as_keywords(folder):
    # As dsm bake --max-error E --samples 3 keeps 3 x 3 samples.
    path = write_scene(folder, "sphere-fixed", SPHERE)
    cli_summary = cli_bake(path, folder / "fixed-cli.dtex", "--max-error", "0.05", "--samples", "3")
    py_summary = dsm.bake(path, folder / "fixed-py.dtex", max_error=0.05, samples=3)
    assert cli_summary["samples"] == py_summary["samples"] == 3
    assert (folder / "fixed-cli.dtex").read_bytes() == (folder / "fixed-py.dtex").read_bytes()


def test_python_refuses_what_the_command_line_refuses_with_the_same_message(folder):
    path = write_scene(folder, "refused", dict(RGB, map=dict(RGB["map"], min_samples=3)))
    cli = subprocess.run([DSM_EXE, "bake", str(path), "-o", str(folder / "refused.dtex")], capture_output=True,
                         text=True)
    with pytest.raises(dsm.Error) as e:
        dsm.bake(path, folder / "refused.dtex")
    assert cli.returncode == 1 and cli.stderr.strip() == "dsm: " + str(e.value)
    with pytest.raises(dsm.ValueError, match="output refused.txt: maps are written as .dtex files"):
        dsm.bake(RGB, "refused.txt")
    with pytest.raises(dsm.ValueError, match="max_error"):
        dsm.bake(RGB, folder / "refused.dtex", max_error=0.9)
    assert not (folder / "refused.dtex").exists()


# --- lookups: the same numbers --------------------------------------------------------------

@pytest.fixture(scope="module")
def maps(folder):
    out = {}
    for name, scene in (("slab", SLAB), ("rgb", RGB), ("point", POINT)):
        out[name] = folder / (name + "-lookup.dtex")
        cli_bake(write_scene(folder, name + "-lookup", scene), out[name])
    a, b = folder / "set-a.dtex", folder / "set-b.dtex"
    cli_bake(write_scene(folder, "set-a", RGB), a)
    cli_bake(write_scene(folder, "set-b", dict(RGB, map=dict(RGB["map"], samples=1))), b)
    out["set"] = folder / "set.dtex"
    subprocess.run([DSM_EXE, "pack", str(a), str(b), "-o", str(out["set"]), "--names", "a", "b"], check=True,
                   capture_output=True)
    return out


@pytest.mark.parametrize("name, spread", [("slab", 1.9), ("point", 3.0)])
def test_lookups_at_their_defaults_agree_in_all_three(maps, name, spread):
    points = ground_points(200, spread, seed=5)
    cli = cli_lookup(maps[name], points)
    python = dsm.Map(maps[name]).visibility(points)
    c = C().visibility(maps[name], points)
    np.testing.assert_array_equal(python, cli)
    np.testing.assert_array_equal(c, cli)
    # The default is the map's own bias, not none: at the ground it differs from bias 0.
    assert not np.array_equal(dsm.Map(maps[name]).visibility(points, bias=0.0), cli)


@pytest.mark.parametrize("normal", [(0.0, 1.0, 0.0), (0.3, 1.0, -0.2)])
def test_lookups_with_a_normal_agree_in_all_three(maps, normal):
    points = ground_points(200, 1.9, seed=6)
    cli = cli_lookup(maps["slab"], points, "--normal", *map(str, normal))
    python = dsm.Map(maps["slab"]).visibility(points, normals=np.tile(normal, (len(points), 1)))
    c = C().visibility(maps["slab"], points, normal=normal)
    np.testing.assert_array_equal(python, cli)
    np.testing.assert_array_equal(c, cli)
    assert not np.array_equal(cli, cli_lookup(maps["slab"], points))  # the normal changes the bias


def test_rgb_lookups_agree_in_all_three(maps):
    points = ground_points(150, 2.5, seed=7)
    cli = cli_lookup(maps["rgb"], points)
    assert cli.shape == (150, 3)
    np.testing.assert_array_equal(dsm.Map(maps["rgb"]).visibility(points), cli)
    np.testing.assert_array_equal(C().visibility(maps["rgb"], points, channels=3), cli)


@pytest.mark.parametrize("image", ["a", "b", "1"])
def test_image_set_lookups_agree_in_all_three(maps, image):
    points = ground_points(120, 2.5, seed=8)
    cli = cli_lookup(maps["set"], points, "--image", image)
    np.testing.assert_array_equal(dsm.Map(maps["set"], image=image).visibility(points), cli)
    np.testing.assert_array_equal(C().visibility(maps["set"], points, image=image, channels=3), cli)


@pytest.mark.parametrize("footprint", [0.05, 0.3, 2.0])
def test_mip_footprint_lookups_agree_in_all_three(maps, footprint):
    points = ground_points(150, 1.9, seed=9)
    cli = cli_lookup(maps["slab"], points, "--footprint", str(footprint))
    np.testing.assert_array_equal(dsm.Map(maps["slab"]).visibility(points, footprint=footprint), cli)
    np.testing.assert_array_equal(C().visibility(maps["slab"], points, footprint=footprint), cli)


def test_paths_may_be_os_pathlike(maps):
    m = dsm.Map(pathlib.Path(maps["slab"]))
    assert m.width == 40
    assert dsm.Map(os.fsencode(str(maps["slab"]))).width == 40


def test_a_point_lights_pixels_and_slices_are_read_by_face(maps):
    # The whole cube has no one pixel grid: refused, naming the way, as the command line does.
    cube = dsm.Map(maps["point"])
    with pytest.raises(dsm.ValueError, match=r"^pixel: .* is a point light's six cube faces: open one face with "
                                             r"dsm.Map\(path, image='\+x'\) \(or -x, \+y, -y, \+z, -z\)$"):
        cube.pixel(3, 4)
    with pytest.raises(dsm.ValueError, match=r"^slice: "):
        cube.slice(1.0)
    face = dsm.Map(maps["point"], image="-y")
    depths, values = face.pixel(12, 12)
    cli = json.loads(subprocess.run([DSM_EXE, "dump", str(maps["point"]), "--image", "-y", "--pixel", "12", "12",
                                     "--json"], capture_output=True, text=True, check=True).stdout)
    assert [n["z"] for n in cli["nodes"]] == depths.tolist()
    assert face.slice(1.0).shape == (24, 24)
