"""The public CLI `metahandles weights`: its .npz layout, options and errors."""
import subprocess

import numpy as np
import pytest
from conftest import CLI, DATA

KEYS = {
    "vertices": np.float64,
    "faces": np.int64,
    "control_points": np.int64,
    "control_positions": np.float64,
    "weights": np.float64,
    "points": np.float64,
    "point_weights": np.float64,
}


def run(*args):
    return subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True)


def test_weights_file_layout(tmp_path):
    out = tmp_path / "w.npz"
    r = run("weights", DATA / "meshes/clean/cow.obj", "-o", out, "--control-points", "30", "--points", "2048")
    assert r.returncode == 0, r.stderr
    d = np.load(out)
    for k, dtype in KEYS.items():
        assert d[k].dtype == dtype, k
    n = len(d["vertices"])
    assert d["weights"].shape == (n, 30) and d["point_weights"].shape == (2048, 30)
    assert d["control_positions"].shape == (30, 3) and d["points"].shape == (2048, 3)
    assert np.abs(d["weights"] @ d["control_positions"] - d["vertices"]).max() < 1e-8
    # file vertices map back to the normalized ones
    assert d["file_vertex_map"].max() < n


def test_same_input_same_file(tmp_path):
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    for out in (a, b):
        assert run("weights", DATA / "meshes/clean/suzanne.obj", "-o", out, "--resolution", "20").returncode == 0
    da, db = np.load(a), np.load(b)
    for k in KEYS:
        np.testing.assert_array_equal(da[k], db[k])


def test_tet_and_surface_methods(tmp_path):
    out = tmp_path / "t.npz"
    r = run("weights", DATA / "tets/knight_surface.obj", "--method", "tet", "--tet", DATA / "tets/knight.mesh", "-o", out)
    assert r.returncode == 0, r.stderr
    d = np.load(out)
    assert np.abs(d["weights"] @ d["control_positions"] - d["vertices"]).max() < 1e-8
    r = run("weights", DATA / "meshes/clean/bunny.off", "--method", "surface", "-o", out)
    assert r.returncode == 0, r.stderr
    d = np.load(out)
    assert np.abs(d["weights"].sum(1) - 1).max() < 1e-9


@pytest.mark.parametrize(
    "args, message",
    [
        (["weights", DATA / "meshes/bad/invalid.off", "-o", "x.npz"], "invalid.off"),
        (["weights", DATA / "meshes/clean/cow.obj", "-o", "x.npz", "--method", "tet"], "--tet"),
        (["weights", DATA / "meshes/clean/cow.obj", "-o", "x.npz", "--control-points", "100000"], "control points"),
        (["weights", DATA / "tets/knight_surface.obj", "-o", "x.npz", "--method", "tet", "--tet", DATA / "tets/spot.mesh"], "tet vertex"),
    ],
)
def test_errors_exit_nonzero_with_a_message(tmp_path, args, message):
    r = subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 1
    assert message in r.stderr and "panicked" not in r.stderr
    assert not (tmp_path / "x.npz").exists()
