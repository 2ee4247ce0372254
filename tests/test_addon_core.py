"""The add-on's bpy-free core (addon/core), in the plain venv: frames, handle names, the rig math,
atomic files, model files found by name, path and hash."""
import hashlib
import json
import struct
import sys

import numpy as np
import pytest

from conftest import DATA, ROOT

sys.path.insert(0, str(ROOT))
from addon.core import files, frames, models, pipeline  # noqa: E402
from addon.core.rig import MetaHandles, hard_limits  # noqa: E402


@pytest.mark.parametrize("up", frames.UP_AXES)
def test_up_axis_rotations(up):
    R = frames.rotation(up)
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    axis = np.zeros(3)
    axis["XYZ".index(up[-1])] = -1.0 if up.startswith("-") else 1.0
    assert np.allclose(frames.to_model(axis[None], up), [[0, 0, 1]])
    p = np.random.default_rng(0).normal(size=(5, 3))
    assert np.allclose(frames.to_local(frames.to_model(p, up), up), p)
    with pytest.raises(ValueError, match="up axis must be one of"):
        frames.rotation("W")


def test_handle_names():
    assert models.handle_names({}, 2) == ["handle 0", "handle 1"]
    assert models.handle_names({"handle_names": '["legs", " "]'}, 2) == ["legs", "handle 1"]
    with pytest.raises(ValueError, match="list of 3 strings"):
        models.handle_names({"handle_names": '["a"]'}, 3)
    with pytest.raises(ValueError, match="not JSON"):
        models.handle_names({"handle_names": "[a"}, 1)
    used = models.used_handles({"handle_names": json.dumps(["a", "unused", "c"])}, [[-1, 1], [-1, 1], [0, 0]], 3)
    assert [(h.index, h.prop) for h in used] == [(0, "MH00 a")]
    assert models.property_name(7, 'seat "front" \\ edge') == "MH07 seat 'front' / edge"
    assert len(models.property_name(1, "x" * 100)) == 63


def small_rig():
    rng = np.random.default_rng(1)
    return MetaHandles(["legs", "back"], ["MH00 legs", "MH02 back"], [0, 2], [[-0.5, 1.0], [-0.2, 0.2]],
                       rng.normal(size=(10, 3)), rng.normal(size=(2, 10, 3)))


def test_rig_values_clamp_deform():
    r = small_rig()
    assert hard_limits(-0.5, 1.0) == (-2.0, 2.5)
    a = r.values({"back": 0.1, 0: 0.3})
    assert a.tolist() == [0.3, 0.1] and r.values({"MH02 back": 1}).tolist() == [0.0, 1.0]
    with pytest.raises(KeyError, match="no meta-handle named 'seat'"):
        r.values({"seat": 1})
    assert np.allclose(r.clamp([5, -5]), [2.5, -0.6], rtol=0, atol=1e-15)
    assert r.clamp([5, -5], soft=True).tolist() == [1.0, -0.2]
    assert np.allclose(r.deform(a), r.basis + 0.3 * r.offsets[0] + 0.1 * r.offsets[1])
    with pytest.raises(ValueError, match="expected 2 values"):
        r.deform([1.0])


def test_random_values_reproducible_and_in_range():
    r = small_rig()
    a, b = r.random_values(7, 50), r.random_values(7, 10)
    assert np.array_equal(a[:10], b) and not np.array_equal(a, r.random_values(8, 50))
    assert (a >= r.ranges[:, 0]).all() and (a <= r.ranges[:, 1]).all()


def test_atomic_text_write_keeps_the_old_file_on_failure(tmp_path):
    path = tmp_path / "values.json"
    files.write_text(path, "old")
    with pytest.raises(TypeError):
        files.write_text(path, 3)  # fails mid-write
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["values.json"]
    files.write_text(path, "new")
    assert path.read_text() == "new"


def test_staging_moves_whole_files_or_none(tmp_path):
    with files.Staging(tmp_path) as st:
        (st.path / "a.obj").write_text("a")
        (st.path / "a.mtl").write_text("m")
        assert st.commit() == [tmp_path / "a.mtl", tmp_path / "a.obj"]
        (st.path / "b.obj").write_text("half")  # never committed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mtl", "a.obj"]


def model_dir(tmp_path):
    d = tmp_path / "models"
    d.mkdir()
    header = json.dumps({"__metadata__": {"control_points": "50", "category": "chair"}}).encode()
    for name, tail in (("chair", b"1"), ("table", b"2")):
        (d / f"{name}.safetensors").write_bytes(struct.pack("<Q", len(header)) + header + tail)
    return d


def test_model_header_and_control_points(tmp_path):
    d = model_dir(tmp_path)
    assert models.header(d / "chair.safetensors")["category"] == "chair"
    assert models.control_point_count(d / "chair.safetensors") == 50
    (tmp_path / "bad").write_bytes(struct.pack("<Q", 10**12) + b"{}")
    with pytest.raises(ValueError, match="not a model file"):
        models.header(tmp_path / "bad")


def test_model_references_are_portable(tmp_path):
    d = model_dir(tmp_path)
    chair = d / "chair.safetensors"
    ref = models.reference(chair, d)
    assert ref == {"name": "chair", "path": "", "relative": "", "sha256": hashlib.sha256(chair.read_bytes()).hexdigest()}
    assert models.locate(ref, models_dir=d) == chair
    # a user's file: by path, then relative to the .blend, then beside it
    mine = tmp_path / "blend" / "mine.safetensors"
    mine.parent.mkdir()
    mine.write_bytes(b"mine")
    ref = models.reference(mine, d, relative="//mine.safetensors")
    assert ref["path"] == str(mine) and ref["name"] == ""
    moved = tmp_path / "elsewhere"
    mine.parent.rename(moved)
    assert models.locate(ref, str(moved), d) == moved / "mine.safetensors"
    with pytest.raises(LookupError, match="is not on this machine; available models: chair, table"):
        models.locate(ref, str(tmp_path), d)
    (moved / "mine.safetensors").write_bytes(b"other")
    with pytest.raises(LookupError, match="has changed"):
        models.locate(ref, str(moved), d)
    # a shipped model renamed: found by its hash
    renamed = dict(models.reference(chair, d), name="old name")
    assert models.locate(renamed, models_dir=d) == chair
    with pytest.raises(LookupError, match="no model named 'sofa'; available models: chair, table"):
        models.by_name("sofa", d)


def test_pipeline_offsets_in_local_frame(tmp_path):
    import metahandles

    m = metahandles.load_mesh(DATA / "meshes" / "clean" / "spot.obj")
    V, F = m["vertices"] * 2.0, m["faces"]
    model = metahandles.init_model(seed=1)
    res = pipeline.meta_handles(model, pipeline.analyze(V, F, up="Y"))
    assert res.offsets.shape == (15, len(V), 3)
    # W C0 = V holds in the local frame too, so the control points are where the mesh is
    assert np.abs(res.control_local - V[res.control_vertices]).max() < 0.1
    with pytest.raises(ValueError, match="fewer than the 50 control points"):
        grid = np.array([(x, y, 0.0) for y in range(4) for x in range(4)])
        quads = [(i, i + 1, i + 5, i + 4) for i in range(11) if i % 4 != 3]
        pipeline.analyze(grid, [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
