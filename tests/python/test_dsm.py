"""import dsm from Python: lookups against the C++ command line's on the same points, shapes
and dtypes, bad arrays, bakes from a dict, exceptions with the command line's messages, and
Ctrl-C. Run by ctest (PYTHONPATH=build/python, DSM_EXE=the dsm binary)."""
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import dsm

DSM_EXE = os.environ["DSM_EXE"]

# A slab of extinction 0.5 between y = 1 and 2 over a half-transparent ground, lit from
# above, and the same with a coloured ground (an RGB map).
SCENE = {
    "light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [4, 4], "near": 1, "far": 20},
    "map": {"resolution": [48, 48], "samples": 2, "epsilon": 0.002},
    "objects": [
        {"type": "box_volume", "min": [-3, 1, -3], "max": [3, 2, 3], "density": 0.5},
        {"type": "quad", "center": [0.3, 0, 0], "normal": [0, 1, 0], "size": [2, 2], "opacity": 0.6},
    ],
}


def coloured():
    scene = json.loads(json.dumps(SCENE))
    scene["objects"][1]["opacity"] = [0.2, 0.5, 0.8]
    return scene


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("dsm")


@pytest.fixture(scope="module")
def grey_map(folder):
    scene = folder / "grey.json"
    scene.write_text(json.dumps(SCENE))
    out = folder / "grey.dtex"
    subprocess.run([DSM_EXE, "bake", str(scene), "-o", str(out), "-q"], check=True)
    return out


@pytest.fixture(scope="module")
def rgb_map(folder):
    out = folder / "rgb.dtex"
    dsm.bake(coloured(), str(out))
    return out


def random_points(n, seed=3):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-2.5, 2.5, n), rng.uniform(-0.5, 2.5, n), rng.uniform(-2.5, 2.5, n)])


def cli_lookup(path, points, extra=()):
    """The C++ results: dsm lookup on the same points, one JSON object a line."""
    text = "".join("%.17g %.17g %.17g\n" % tuple(p) for p in points)
    out = subprocess.run([DSM_EXE, "lookup", str(path), "--points", "-", "--json", *extra], input=text,
                         capture_output=True, text=True, check=True).stdout
    return np.array([json.loads(line)["visibility"] for line in out.splitlines()], dtype=np.float32)


def test_lookups_equal_the_command_lines_on_the_same_points(grey_map):
    m = dsm.Map(str(grey_map))
    points = random_points(300)
    for filter_, width in (("triangle", 2.0), ("box", 1.0), ("gaussian", 3.0)):
        ours = m.visibility(points, filter=filter_, width=width, bias=0.0)
        theirs = cli_lookup(grey_map, points, ["--filter", filter_, "--width", str(width), "--bias", "0"])
        assert ours.dtype == np.float32 and ours.shape == (300,)
        np.testing.assert_array_equal(ours, theirs)
    # The map's own bias per point, as dsm lookup's default.
    np.testing.assert_array_equal(m.visibility(points, auto_bias=True), cli_lookup(grey_map, points))


def test_values_match_the_analytic_slab(grey_map):
    m = dsm.Map(str(grey_map))
    # Points in space, not on a surface: no self-shadowing bias.
    under_slab = m.visibility([[-1.5, 0.5, 1.2]], bias=0.0)[0]  # beside the ground quad
    under_both = m.visibility([[0.3, -0.3, 0.1]], bias=0.0)[0]
    assert abs(under_slab - math.exp(-0.5)) < 0.002 + 1e-4
    assert abs(under_both - 0.4 * math.exp(-0.5)) < 0.002 + 1e-4
    assert m.visibility([[0, 3, 0]], bias=0.0)[0] == 1.0


def test_shapes_dtypes_and_bad_arrays(grey_map, rgb_map):
    m = dsm.Map(str(grey_map))
    points = random_points(1000)
    reference = m.visibility(points)
    # float32 input, a non-contiguous view, a Fortran-ordered copy, a list: the same values.
    np.testing.assert_array_equal(m.visibility(points.astype(np.float32)),
                                  m.visibility(points.astype(np.float32).astype(np.float64)))
    np.testing.assert_array_equal(m.visibility(points[::2]), reference[::2])
    np.testing.assert_array_equal(m.visibility(np.asfortranarray(points)), reference)
    np.testing.assert_array_equal(m.visibility(points[:3].tolist()), reference[:3])
    assert m.visibility(np.zeros((0, 3))).shape == (0,)
    # NaN and infinite points are errors naming the first such row, as dsm lookup's are.
    bad = points[:4].copy()
    bad[2, 2] = np.inf
    with pytest.raises(ValueError, match="^points: row 2 is not finite$"):
        m.visibility(bad)
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="^points: row 1 is not finite$"):
        m.visibility(bad)
    for shape in ((10, 2), (3,), (2, 3, 3)):
        with pytest.raises(ValueError, match="expected an \\(N, 3\\) array"):
            m.visibility(np.zeros(shape))
    with pytest.raises(dsm.ValueError, match="gaussian"):
        m.visibility(points, filter="sinc")
    with pytest.raises(ValueError):
        m.visibility(points, bias=float("nan"))
    # RGB maps give (N, 3); thread counts do not change a value.
    c = dsm.Map(str(rgb_map))
    rgb = c.visibility(points, threads=1)
    assert rgb.shape == (1000, 3) and rgb.dtype == np.float32
    np.testing.assert_array_equal(rgb, c.visibility(points, threads=3))
    under = c.visibility([[0.3, -0.3, 0.1]], bias=0.0)[0]
    np.testing.assert_allclose(under, np.array([0.8, 0.5, 0.2]) * math.exp(-0.5), atol=0.003)


def test_info_pixel_slice_and_raster(grey_map):
    m = dsm.Map(str(grey_map))
    info = m.info
    assert (info["width"], info["height"], info["channels"]) == (48, 48, 1)
    assert info["interpretation"] == "continuous" and info["encoding"] == "float32"
    assert info["world_to_light"].shape == (4, 4) and info["light_to_raster"].shape == (4, 4)
    assert "bake" in info["metadata"] and info["nodes"] > 0
    depths, values = m.pixel(24, 24)
    assert depths.dtype == np.float32 and depths.shape == values.shape and len(depths) > 1
    assert np.all(np.diff(depths) >= 0) and values[-1] < 0.5
    s = m.slice(12.0)  # below the ground, in light depth
    assert s.shape == (48, 48)
    assert s[24, 24] == pytest.approx(values[-1], abs=1e-6)
    assert m.raster(24.5, 24.5, 12.0, filter="box", width=1.0) == pytest.approx(values[-1], abs=1e-6)
    with pytest.raises(dsm.ValueError, match="outside"):
        m.pixel(48, 0)


def test_bake_from_a_dict_with_overrides_and_progress(folder):
    calls = []
    out = folder / "dict.dtex"
    summary = dsm.bake(SCENE, str(out), progress=lambda done, total, seconds: calls.append((done, total)),
                       samples=1, resolution=[16, 16], epsilon=0.01)
    assert summary["resolution"] == (16, 16) and summary["samples"] == 1 and summary["epsilon"] == pytest.approx(0.01)
    assert summary["file_bytes"] == os.path.getsize(out)
    assert calls and calls[-1][0] == calls[-1][1]
    m = dsm.Map(str(out))
    assert m.width == 16 and m.info["metadata"]["scene"] == "scene dict"
    assert abs(m.visibility([[-1.5, 0.5, 1.2]])[0] - math.exp(-0.5)) < 0.011


def test_exceptions_carry_the_command_lines_messages(folder, grey_map):
    bad_scene = dict(SCENE, map={"resolution": [16, 16], "epsilon": 2})
    path = folder / "bad.json"
    path.write_text(json.dumps(bad_scene))
    cli = subprocess.run([DSM_EXE, "bake", str(path), "-o", str(folder / "bad.dtex")], capture_output=True, text=True)
    assert cli.returncode != 0
    with pytest.raises(dsm.SceneError) as e:
        dsm.bake(str(path), str(folder / "bad.dtex"))
    assert cli.stderr.strip() == "dsm: " + str(e.value)
    assert not (folder / "bad.dtex").exists()
    not_a_map = folder / "text.dtex"
    not_a_map.write_text("not a map")
    with pytest.raises(dsm.FormatError):
        dsm.Map(str(not_a_map))
    with pytest.raises(dsm.IoError) as missing:
        dsm.Map(str(folder / "missing.dtex"))
    assert isinstance(missing.value, OSError) and isinstance(missing.value, dsm.Error)
    assert "missing.dtex" in str(missing.value)
    with pytest.raises(dsm.ValueError):
        dsm.Map(str(grey_map), image="7")
    assert issubclass(dsm.FormatError, dsm.Error) and issubclass(dsm.ValueError, ValueError)


def test_ctrl_c_stops_a_bake_and_leaves_no_file(folder):
    out = folder / "interrupted.dtex"
    big = dict(SCENE, map={"resolution": [640, 640], "samples": 6})
    code = ("import dsm, json, sys\n"
            "try:\n"
            "    dsm.bake(json.loads(sys.argv[1]), sys.argv[2])\n"
            "except KeyboardInterrupt:\n"
            "    print('interrupted')\n")
    child = subprocess.Popen([sys.executable, "-c", code, json.dumps(big), str(out)], stdout=subprocess.PIPE,
                             text=True, env=os.environ)
    # Wait for the bake's temporary file, then Ctrl-C.
    deadline = time.time() + 30
    while time.time() < deadline and not any(p.name.startswith("interrupted.dtex.partial") for p in folder.iterdir()):
        time.sleep(0.01)
    time.sleep(0.2)
    start = time.time()
    child.send_signal(signal.SIGINT)
    stdout, _ = child.communicate(timeout=30)
    assert stdout.strip() == "interrupted"
    assert time.time() - start < 3.0
    assert not out.exists()
    assert not [p for p in folder.iterdir() if p.name.startswith("interrupted.dtex")]


def test_bad_normals_biases_and_widths_are_refused_with_their_names(grey_map):
    m = dsm.Map(grey_map)
    points = random_points(4)
    with pytest.raises(ValueError, match=r"normals: expected an \(N, 3\) array, one normal per point, got shape "
                                         r"\(3, 3\) for 4 points"):
        m.visibility(points, normals=np.ones((3, 3)))
    with pytest.raises(ValueError, match="normals: row 2 is not finite"):
        m.visibility(points, normals=np.array([[0, 1, 0], [0, 1, 0], [0, np.nan, 0], [0, 1, 0]]))
    with pytest.raises(dsm.ValueError, match=r"^bias is -1; expected a finite depth >= 0$"):
        m.visibility(points, bias=-1.0)
    with pytest.raises(dsm.ValueError, match=r"^width is 0; expected a finite width > 0 in pixels$"):
        m.visibility(points, width=0.0)
    # A zero normal is a surface at 45 degrees, as no normal is (C's convention).
    np.testing.assert_array_equal(m.visibility(points, normals=np.zeros((4, 3))), m.visibility(points))
