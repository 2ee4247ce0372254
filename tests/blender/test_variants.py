"""Variants: objects in a grid collection, or files (GLB, OBJ) without touching the scene;
reproducible with the seed."""
import json

import bpy
import numpy as np
import pytest

from . import mhtest
from .test_animation import rigged_chair
from .test_generate import tol


def rig_of(obj):
    from bl_ext.mh_test_repo.metahandles.blender import api

    return api.rig(obj)


def test_variant_objects_in_a_grid(ext, model_file):
    obj, ref = rigged_chair(model_file)
    assert bpy.ops.metahandles.variants(count=5, seed=9, mode="OBJECTS") == {"FINISHED"}
    coll = bpy.data.collections["chair variants (seed 9)"]
    objs = sorted(coll.objects, key=lambda o: json.loads(o["metahandles_variant"])["index"])
    assert len(objs) == 5
    assert len({tuple(np.round(o.location, 6)) for o in objs} | {tuple(obj.location)}) == 6
    rows = rig_of(obj).random_values(9, 5)
    props = mhtest.handle_props(obj)
    for o, row in zip(objs, rows):
        assert o.data.shape_keys is None
        a = np.zeros(len(ref.ranges))
        a[[i for i, _ in props]] = row
        assert np.abs(mhtest.positions(o.data) - ref.deform(a)).max() < tol(ref.V)
        for (i, _), v in zip(props, row):
            lo, hi = ref.ranges[i]
            assert lo <= v <= hi
    assert not np.allclose(mhtest.positions(objs[0].data), mhtest.positions(objs[1].data))
    # the same seed again: the same shapes
    assert bpy.ops.metahandles.variants(count=5, seed=9, mode="OBJECTS") == {"FINISHED"}
    again = sorted(bpy.data.collections["chair variants (seed 9).001"].objects,
                   key=lambda o: json.loads(o["metahandles_variant"])["index"])
    for a, b in zip(objs, again):
        assert np.array_equal(mhtest.positions(a.data), mhtest.positions(b.data))


@pytest.mark.parametrize("fmt", ["GLB", "OBJ"])
def test_variant_files_leave_the_scene_alone(ext, model_file, tmp_path, fmt):
    import metahandles

    obj, ref = rigged_chair(model_file)
    before = mhtest.snapshot()
    out = tmp_path / "v"
    assert bpy.ops.metahandles.variants(count=3, seed=2, mode="FILES", format=fmt, directory=str(out)) == {"FINISHED"}
    assert mhtest.snapshot() == before
    files = sorted(out.glob("chair_*." + fmt.lower()))
    assert [f.name for f in files] == [f"chair_{j}.{fmt.lower()}" for j in range(3)]
    table = json.loads((out / "chair_values.json").read_text())
    assert table["seed"] == 2 and len(table["variants"]) == 3
    rows = rig_of(obj).random_values(2, 3)
    props = mhtest.handle_props(obj)
    for f, row in zip(files, rows):
        a = np.zeros(len(ref.ranges))
        a[[i for i, _ in props]] = row
        want = ref.deform(a)
        m = metahandles.load_mesh(f)  # re-read with the native readers (welds, normalizes)
        back = m["vertices"] * m["scale"] + np.array(m["center"])
        assert np.abs(back[m["vertex_map"]] - want).max() < tol(ref.V)
        assert len(m["faces"]) == len(mhtest.triangles(obj.data))
    # reproducible: the same seed writes the same bytes
    out2 = tmp_path / "w"
    bpy.ops.metahandles.variants(count=3, seed=2, mode="FILES", format=fmt, directory=str(out2))
    assert [f.read_bytes() for f in files] == [f.read_bytes() for f in sorted(out2.glob("chair_*." + fmt.lower()))]
