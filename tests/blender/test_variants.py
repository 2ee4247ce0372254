"""Variants: objects in a grid collection, or files through Blender's own glTF 2.0 and OBJ exporters
(re-imported upright and alike, without touching the scene); reproducible with the seed."""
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


def dressed_chair(model_file):
    """A chair with what exporters must keep: a UV map, two materials, a transform."""
    obj, ref = rigged_chair(model_file)
    me = obj.data
    me.uv_layers.new(name="UVMap")
    uv = np.random.default_rng(0).random(len(me.loops) * 2)
    me.uv_layers["UVMap"].data.foreach_set("uv", uv)
    for name in ("wood", "metal"):
        me.materials.append(bpy.data.materials.new(name))
    idx = np.zeros(len(me.polygons), dtype=np.int32)
    idx[::2] = 1
    me.polygons.foreach_set("material_index", idx)
    obj.location = (1.0, -2.0, 0.5)
    obj.rotation_euler = (0.0, 0.0, 0.4)
    bpy.context.view_layer.update()
    return obj, ref


def reimport(path):
    """The file through Blender's own importer with its defaults, as one object."""
    before = set(bpy.data.objects)
    if path.suffix == ".glb":
        bpy.ops.import_scene.gltf(filepath=str(path))
    else:
        bpy.ops.wm.obj_import(filepath=str(path))
    (obj,) = [o for o in set(bpy.data.objects) - before if o.type == "MESH"]
    return obj


def world(obj, local):
    m = np.array(obj.matrix_world)
    return local @ m[:3, :3].T + m[:3, 3]


def nearest(a, b):
    """Distance from each point of a to its nearest point of b."""
    return np.sqrt(np.min(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1), axis=1))


@pytest.mark.parametrize("fmt", ["GLB", "OBJ"])
def test_variant_files_reimport_upright_and_alike(ext, model_file, tmp_path, fmt):
    obj, ref = dressed_chair(model_file)
    bpy.context.view_layer.update()
    before = mhtest.snapshot()
    out = tmp_path / "v"
    assert bpy.ops.metahandles.variants(count=3, seed=2, mode="FILES", format=fmt, directory=str(out)) == {"FINISHED"}
    assert mhtest.snapshot() == before  # the scene, names included, as it was
    ext_ = fmt.lower()
    assert sorted(f.name for f in out.glob(f"chair_*.{ext_}")) == [f"chair_{j}.{ext_}" for j in range(3)]
    assert not [f for f in out.iterdir() if f.name.startswith(".")]  # no temporary files left
    table = json.loads((out / "chair_values.json").read_text())
    assert table["seed"] == 2 and len(table["variants"]) == 3
    assert table["handles"] == [{"index": i, "name": f"handle {i}"} for i, _ in mhtest.handle_props(obj)]
    rows = rig_of(obj).random_values(2, 3)
    props = mhtest.handle_props(obj)
    size = np.abs(ref.V).max()
    for j, row in enumerate(rows):
        a = np.zeros(len(ref.ranges))
        a[[i for i, _ in props]] = row
        want = world(obj, ref.deform(a))
        back = reimport(out / f"chair_{j}.{ext_}")
        assert back.name.startswith("chair")  # the object's own name (".001" when "chair" is taken)
        got = world(back, mhtest.positions(back.data))
        # the same shape, standing as the original does (Z up in Blender after the Y-up file)
        assert nearest(got, want).max() < 1e-5 * size and nearest(want, got).max() < 1e-5 * size
        assert np.allclose(got.min(axis=0), want.min(axis=0), atol=1e-5 * size)
        me = back.data
        assert sorted(m.name.split(".")[0] for m in me.materials) == ["metal", "wood"]
        assert len(me.uv_layers) == 1 and len(me.polygons) >= len(obj.data.polygons)
        uv = np.empty(len(me.loops) * 2)
        me.uv_layers[0].data.foreach_get("uv", uv)
        assert uv.std() > 0.2  # the random UVs came along, not a default layout
        normals = np.empty(len(me.loops) * 3)
        me.corner_normals.foreach_get("vector", normals)
        assert np.allclose(np.linalg.norm(normals.reshape(-1, 3), axis=1), 1.0, atol=1e-4)
        bpy.data.objects.remove(back)
    # reproducible: the same seed writes the same bytes
    mhtest.activate(obj)
    out2 = tmp_path / "w"
    bpy.ops.metahandles.variants(count=3, seed=2, mode="FILES", format=fmt, directory=str(out2))
    assert [f.read_bytes() for f in sorted(out.glob("chair_*." + ext_))] == \
        [f.read_bytes() for f in sorted(out2.glob("chair_*." + ext_))]
    if fmt == "GLB":  # glTF's own axes: Y up (the chair's height is on Y in the file)
        import struct

        raw = (out / "chair_0.glb").read_bytes()
        (n,) = struct.unpack("<I", raw[12:16])
        doc = json.loads(raw[20:20 + n])
        acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]
        extent = np.array(acc["max"]) - np.array(acc["min"])
        assert doc["nodes"][0]["name"] == "chair"
        assert extent[1] == pytest.approx(np.ptp(ref.V[:, 2]), rel=0.2) and extent[1] > extent[2]
