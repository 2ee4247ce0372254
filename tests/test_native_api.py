"""The native module's numpy API: dtypes in and out, shapes, errors a user can act on, and the
GIL released while the core works."""
import threading
import time

import numpy as np
import pytest

import metahandles as mh


@pytest.fixture
def spot(data):
    return mh.load_mesh(data / "meshes" / "clean" / "spot.obj")


def test_load_mesh_returns_normalized_float64_and_int64(spot):
    V, F = spot["vertices"], spot["faces"]
    assert V.dtype == np.float64 and V.shape[1] == 3
    assert F.dtype == np.int64 and F.shape[1] == 3
    assert abs(np.linalg.norm(V, axis=1).max() - 1) < 1e-12
    assert spot["vertex_map"].dtype == np.int64
    assert spot["report"]["triangles"] == len(F)


def test_prepare_mesh_accepts_float32_int32_and_polygon_lists(spot):
    V = spot["vertices"].astype(np.float32)
    a = mh.prepare_mesh(V, spot["faces"].astype(np.int32))
    b = mh.prepare_mesh(V.tolist(), spot["faces"].tolist())
    np.testing.assert_array_equal(a["vertices"], b["vertices"])
    quad = mh.prepare_mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    assert quad["faces"].shape == (2, 3)


def test_compute_weights_outputs(spot):
    w = mh.compute_weights(spot["vertices"], spot["faces"], count=20, points=1000, resolution=24)
    n = len(spot["vertices"])
    assert w["weights"].shape == (n, 20) and w["weights"].dtype == np.float64
    assert w["point_weights"].shape == (1000, 20)
    assert w["control_points"].dtype == np.int64 and len(set(w["control_points"])) == 20
    assert w["lattice"]["resolution"] == 24 and w["lattice"]["nodes"] > 0
    assert np.abs(w["weights"].sum(1) - 1).max() < 1e-9
    assert np.abs(w["weights"] @ w["control_positions"] - spot["vertices"]).max() < 1e-8


def test_given_control_points_are_kept_in_order(spot):
    chosen = np.array([5, 100, 900, 2000, 40, 1500], dtype=np.int32)
    w = mh.compute_weights(spot["vertices"], spot["faces"], control_points=chosen, resolution=16)
    np.testing.assert_array_equal(w["control_points"], chosen)


def test_same_seed_same_output(spot):
    a = mh.compute_weights(spot["vertices"], spot["faces"], resolution=16, seed=3)
    b = mh.compute_weights(spot["vertices"], spot["faces"], resolution=16, seed=3)
    c = mh.compute_weights(spot["vertices"], spot["faces"], resolution=16, seed=4)
    np.testing.assert_array_equal(a["point_weights"], b["point_weights"])
    assert not np.array_equal(a["points"], c["points"])


def test_errors_are_exceptions_with_messages(data, spot, tmp_path):
    with pytest.raises(FileNotFoundError):
        mh.load_mesh(tmp_path / "missing.obj")
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")
    with pytest.raises(mh.MeshError, match="bad.off"):
        mh.load_mesh(bad)
    with pytest.raises(mh.MeshError, match="unknown mesh format"):
        mh.load_mesh(data / "make_tets.py")
    V, F = spot["vertices"], spot["faces"]
    with pytest.raises(ValueError, match="shape"):
        mh.compute_weights(V[:, :2], F)
    with pytest.raises(ValueError, match="only"):
        mh.compute_weights(V, F + len(V))
    with pytest.raises(ValueError, match="resolution"):
        mh.compute_weights(V, F, resolution=1)
    with pytest.raises(ValueError, match="twice"):
        mh.compute_weights(V, F, control_points=[1, 2, 3, 4, 1])
    with pytest.raises(ValueError, match="unknown method"):
        mh.compute_weights(V, F, method="magic")
    with pytest.raises(mh.MeshError, match="no faces"):
        mh.compute_weights(V, np.zeros((0, 3), np.int64))
    assert issubclass(mh.MeshError, mh.MetahandlesError)


def test_singular_pieces_raise_solve_error():
    # two tets far apart, all handles on the first
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [5, 0, 0], [6, 0, 0], [5, 1, 0], [5, 0, 1]], float)
    T = np.array([[0, 1, 2, 3], [4, 5, 6, 7]])
    with pytest.raises(mh.SolveError, match="piece 1"):
        mh.biharmonic_coordinates(V, T, [0, 1, 2, 3])


def test_the_gil_is_released_during_work(data):
    m = mh.load_mesh(data / "meshes" / "clean" / "bunny.off")
    ticks = 0
    done = threading.Event()

    def count():
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    start = time.perf_counter()
    mh.compute_weights(m["vertices"], m["faces"], resolution=32)
    elapsed = time.perf_counter() - start
    done.set()
    t.join()
    # a thread that needs the GIL kept ticking while the core ran
    assert elapsed > 0.05 and ticks > 10, (elapsed, ticks)
