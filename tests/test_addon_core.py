"""The add-on's bpy-free core (addon/core), in the plain venv: frames, handle names, the rig math
and the variant files (re-read with the native readers)."""
import json
import sys

import numpy as np
import pytest
from conftest import DATA, ROOT

sys.path.insert(0, str(ROOT))
from addon.core import export, frames, models, pipeline  # noqa: E402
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


@pytest.mark.parametrize("fmt", export.FORMATS)
def test_variant_files_reread(tmp_path, fmt):
    import metahandles

    m = metahandles.load_mesh(DATA / "meshes" / "clean" / "suzanne.obj")
    V = m["vertices"]
    tris = m["faces"]
    r = MetaHandles(["a"], ["MH00 a"], [0], [[-0.1, 0.1]], V, np.random.default_rng(2).normal(size=(1,) + V.shape) * 0.01)
    paths = export.write_variants(r, 3, 2, tmp_path, fmt, [list(t) for t in tris], tris)
    for p, (_values, pos) in zip(paths, r.variants(3, 2)):
        back = metahandles.load_mesh(p)
        got = back["vertices"] * back["scale"] + np.array(back["center"])
        assert np.abs(got[back["vertex_map"]] - pos).max() < 1e-6
    meta = json.loads((tmp_path / "variant_values.json").read_text())
    assert meta["seed"] == 3 and list(meta["variants"][0]["values"]) == ["a"]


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
