"""Orientation from Python: frame rotations, and detect_frame on real held-out furniture
(tests/data/meshes/furniture, stored Y up) written into all 24 axis-aligned frames, judged by the
shipped models' shape priors; the category check; heuristics without a prior; bad arguments."""
import itertools

import numpy as np
import pytest
from conftest import DATA, ROOT

import metahandles as mh

AXES = ("x", "-x", "y", "-y", "z", "-z")
FRAMES = [(u, f) for u, f in itertools.product(AXES, AXES) if u[-1] != f[-1]]
Y_UP = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=np.float64)


def furniture(name):
    m = mh.load_mesh(DATA / "meshes" / "furniture" / f"{name}.obj")
    return m["vertices"], m["faces"]


@pytest.fixture(scope="module")
def models():
    return {c: mh.load_model(ROOT / "addon" / "models" / f"{c}.safetensors") for c in ("chair", "table")}


def test_frame_rotations_are_the_24_proper_ones():
    assert len(FRAMES) == 24
    np.testing.assert_array_equal(mh.frame_rotation("y", "z"), Y_UP)
    np.testing.assert_array_equal(mh.frame_rotation("z", "-y"), np.eye(3))
    seen = set()
    for up, front in FRAMES:
        r = mh.frame_rotation(up, front)
        assert np.linalg.det(r) == pytest.approx(1.0)
        sign = -1.0 if up.startswith("-") else 1.0
        np.testing.assert_array_equal(r @ (sign * np.eye(3)["xyz".index(up[-1])]), [0, 0, 1])
        seen.add(r.tobytes())
    assert len(seen) == 24


def test_a_real_chair_is_found_back_in_every_frame(models):
    v, f = furniture("chair-teck-scopia")
    upright = v @ Y_UP.T
    assert models["chair"].has_shape_prior
    for up, front in FRAMES:
        r = mh.frame_rotation(up, front)
        file_vertices = upright @ r  # model = r @ file, so file = r.T @ model
        d = mh.detect_frame(file_vertices, f, model=models["chair"])
        assert (d["up"], d["front"]) == (up, front), d["description"]
        assert d["method"] == "prior" and d["looks_like_category"] is True
        np.testing.assert_allclose(file_vertices @ d["rotation"].T, upright, atol=1e-12)


def test_real_tables_get_their_up_axis_in_every_frame(models):
    # Tables are symmetric front to back: only the up axis (and the shape) is unique.
    for name in ("table-bar-scopia", "table-technical-redsymbzone"):
        v, f = furniture(name)
        upright = v @ Y_UP.T
        for up, front in FRAMES:
            file_vertices = upright @ mh.frame_rotation(up, front)
            d = mh.detect_frame(file_vertices, f, model=models["table"])
            assert d["up"] == up, (name, up, front, d["description"])
            assert d["category"] == "table"


def test_the_category_check_and_heuristics_without_a_prior(models):
    chair, table = furniture("chair-teck-scopia"), furniture("table-technical-redsymbzone")
    assert mh.detect_frame(*chair, model=models["table"])["looks_like_category"] is False
    assert mh.detect_frame(*table, model=models["chair"])["looks_like_category"] is False
    assert mh.detect_frame(*table, model=models["table"])["looks_like_category"] is True
    d = mh.detect_frame(*chair)
    assert d["method"] == "heuristics" and d["looks_like_category"] is None and d["category"] is None
    untrained = mh.init_model(seed=0, control_points=8, handles=2, points=64)
    assert not untrained.has_shape_prior
    assert mh.detect_frame(*chair, model=untrained)["method"] == "heuristics"
    given = mh.detect_frame(*chair, up="y", front="z")
    assert given["method"] == "given" and (given["up"], given["front"]) == ("y", "z")


def test_bad_frames_are_clear_errors():
    v, f = furniture("chair-teck-scopia")
    with pytest.raises(ValueError, match="not an axis"):
        mh.detect_frame(v, f, up="w")
    with pytest.raises(ValueError, match="one axis"):
        mh.frame_rotation("y", "-y")
    with pytest.raises(ValueError, match="auto"):
        mh.frame_rotation("auto", "z")
    with pytest.raises(ValueError, match="refer to vertex"):
        mh.detect_frame(v, f + len(v))
    with pytest.raises(mh.MeshError):
        mh.detect_frame(v, np.zeros((0, 3), dtype=np.int64))
