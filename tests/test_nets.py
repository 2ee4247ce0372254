"""The networks from Python: model files (round trip, bad files), meta-handles, fitting."""
import numpy as np
import pytest

import metahandles as mh

C, M, P = 12, 4, 256


@pytest.fixture(scope="module")
def model():
    return mh.init_model(seed=3, control_points=C, handles=M, points=P, category="test")


@pytest.fixture(scope="module")
def shape():
    """A prepared shape from the real pipeline (a box): points, W_pc, C0."""
    verts = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * 0.5
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    prepared = mh.prepare_mesh(verts, faces)
    return mh.compute_weights(prepared["vertices"], prepared["faces"], count=8, points=P, resolution=12)


def inputs(c=C, p=P, seed=1):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-0.5, 0.5, size=(p, 3))
    w = rng.uniform(size=(p, c))
    w /= w.sum(axis=1, keepdims=True)
    return pts, w, pts[rng.choice(p, c, replace=False)]


def test_handles_and_ranges(model):
    pts, w, c0 = inputs()
    out = model.predict_handles(pts, w, c0)
    assert out["handles"].shape == (M, C, 3) and out["handles"].dtype == np.float64
    assert out["ranges"].shape == (M, 2)
    np.testing.assert_allclose(np.linalg.norm(out["handles"].reshape(M, -1), axis=1), 1.0, atol=1e-5)
    again = model.predict_handles(pts, w, c0)
    assert np.array_equal(out["handles"], again["handles"])  # eval mode is deterministic


def test_predict_fit(model):
    pts, w, c0 = inputs()
    target, _, _ = inputs(seed=2)
    f = model.predict_fit(pts, w, c0, target)
    assert f["coefficients"].shape == (M,)
    lo, hi = np.minimum(*f["ranges"].T), np.maximum(*f["ranges"].T)
    assert np.all(f["coefficients"] >= lo - 1e-6) and np.all(f["coefficients"] <= hi + 1e-6)
    assert np.array_equal(f["global_coefficients"], np.zeros(3))
    offsets = np.einsum("j,jkd->kd", f["coefficients"], f["handles"])
    np.testing.assert_allclose(f["deformed_controls"], c0 + offsets, atol=1e-12)
    np.testing.assert_allclose(f["deformed_points"], pts + w @ offsets, atol=1e-12)


def test_fit_optimizes_with_learned_and_global_handles(model):
    pts, w, c0 = inputs()
    target, _, _ = inputs(seed=2)
    f = model.fit(pts, w, c0, target)
    assert f["coefficients"].shape == (M,) and f["global_coefficients"].shape == (3,)
    assert 0 <= f["distance_after"] <= f["distance_before"]
    g = mh.global_handles(pts, c0)
    assert g["names"] == ["wider", "deeper", "taller"] and g["handles"].shape == (3, C, 3)
    offsets = np.einsum("j,jkd->kd", f["coefficients"], f["handles"]) + np.einsum(
        "j,jkd->kd", f["global_coefficients"], g["handles"]
    )
    np.testing.assert_allclose(f["deformed_controls"], c0 + offsets, atol=1e-9)
    np.testing.assert_allclose(f["deformed_points"], pts + w @ offsets, atol=1e-9)
    # a self-fit (the same samples) stays put
    same = model.fit(pts, w, c0, pts)
    assert np.abs(same["coefficients"]).max() < 1e-3 and np.abs(same["global_coefficients"]).max() < 1e-3


def test_shipped_models_by_name():
    assert mh.shipped_models() == ["chair", "table"]
    chair = mh.load_model("chair")
    assert chair.metadata["category"] == "chair" and chair.metadata["handles"] == 12
    with pytest.raises(OSError, match="chair, table"):
        mh.load_model("sofa")


def test_wrong_inputs_are_value_errors(model):
    pts, w, c0 = inputs(c=C - 1)
    with pytest.raises(ValueError, match="control points"):
        model.predict_handles(pts, w, c0)
    pts, w, c0 = inputs()
    with pytest.raises(ValueError):
        model.predict_handles(pts[:-1], w, c0)
    pts[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        model.predict_handles(pts, w, c0)


def test_save_load_round_trip(model, tmp_path):
    path = tmp_path / "m.safetensors"
    model.save(path, {"training_command": "metahandles train x", "note": "kept"})
    back = mh.load_model(path)
    md = back.metadata
    assert md["category"] == "test" and md["handles"] == M and md["control_points"] == C
    assert md["training_command"] == "metahandles train x" and md["note"] == "kept"
    assert md["format"] == "metahandles-model" and md["format_version"] == 1
    pts, w, c0 = inputs()
    a, b = model.predict_handles(pts, w, c0), back.predict_handles(pts, w, c0)
    assert np.array_equal(a["handles"], b["handles"]) and np.array_equal(a["ranges"], b["ranges"])
    with pytest.raises(ValueError, match="set by the model"):
        model.save(path, {"handles": "3"})


def test_with_real_weights(model, shape):
    m8 = mh.init_model(seed=1, control_points=8, handles=3, points=P)
    out = m8.predict_handles(shape["points"], shape["point_weights"], shape["control_positions"])
    assert out["handles"].shape == (3, 8, 3)


def test_bad_model_files_raise_model_error(model, tmp_path):
    good = tmp_path / "good.safetensors"
    model.save(good)
    data = good.read_bytes()
    cases = {
        "truncated.safetensors": data[: len(data) // 2],
        "header-only.safetensors": data[:9],
        "empty.safetensors": b"",
        "random.safetensors": np.random.default_rng(0).bytes(4096),
    }
    npz = tmp_path / "weights.npz"
    np.savez(npz, handles=np.zeros((3, 4)))
    cases["renamed-npz.safetensors"] = npz.read_bytes()
    for name, content in cases.items():
        p = tmp_path / name
        p.write_bytes(content)
        with pytest.raises(mh.ModelError, match="not a usable metahandles model"):
            mh.load_model(p)
    # wrong shapes: a model with other layer sizes renamed as this one is caught by shape checks
    other = tmp_path / "other.safetensors"
    mh.init_model(handles=M + 1, control_points=C).save(other)
    text = other.read_bytes()
    # point its metadata at M handles: the tensors no longer fit
    patched = text.replace(b'"handles":"%d"' % (M + 1), b'"handles":"%d"' % M)
    assert patched != text
    p = tmp_path / "wrong-shapes.safetensors"
    p.write_bytes(patched)
    with pytest.raises(mh.ModelError, match="shape"):
        mh.load_model(p)
    with pytest.raises(OSError):
        mh.load_model(tmp_path / "absent.safetensors")
    with pytest.raises(OSError):
        mh.import_checkpoint(tmp_path / "absent.pth")
    with pytest.raises(mh.ModelError):
        mh.import_checkpoint(good)


def test_import_authors_checkpoint(data):
    """A checkpoint in the authors' layout (DataParallel names, Conv1d kernels (out, in, 1), T-net
    tensors, num_batches_tracked), written by torch.save (tests/data/models/make_checkpoint.py)
    from init_model(seed=7, control_points=12, handles=4): importing it gives that model exactly.
    If init_model's initialization changes, regenerate the file with that script."""
    reference = mh.init_model(seed=7, control_points=C, handles=M)
    imported = mh.import_checkpoint(data / "models" / "authors_layout.pth", control_points=C)
    pts, w, c0 = inputs()
    a, b = reference.predict_handles(pts, w, c0), imported.predict_handles(pts, w, c0)
    assert np.array_equal(a["handles"], b["handles"])
