"""Reset, Randomize (seeded, reusable), Fit to Target, Apply (in place or to a copy), Remove."""
import json

import bpy
import numpy as np
import pytest

from . import mhtest
from .test_animation import expected, rigged_chair
from .test_generate import tol


def values(obj):
    return {i: obj[p] for i, p in mhtest.handle_props(obj)}


def test_randomize_is_seeded_within_ranges_and_reset(ext, model_file):
    obj, ref = rigged_chair(model_file)
    s = bpy.context.scene.metahandles
    s.seed = 7
    assert bpy.ops.metahandles.randomize() == {"FINISHED"}
    first = values(obj)
    assert s.seed == 8 and json.loads(obj["_metahandles"]["record"])["last_seed"] == 7
    for i, p in mhtest.handle_props(obj):
        lo, hi = ref.ranges[i]
        assert lo <= obj[p] <= hi
    assert len(set(first.values())) == len(first)
    assert np.abs(mhtest.evaluated(obj) - expected(ref, first)).max() < tol(ref.V)
    assert bpy.ops.metahandles.randomize() == {"FINISHED"}  # seed 8: different
    assert values(obj) != first
    assert bpy.ops.metahandles.randomize(seed=7) == {"FINISHED"}  # the shown seed, reused
    assert values(obj) == first
    assert bpy.ops.metahandles.reset() == {"FINISHED"}
    assert all(v == 0.0 for v in values(obj).values())
    assert np.abs(mhtest.evaluated(obj) - ref.V).max() < tol(ref.V)


def test_fit_target_sets_deformnet_coefficients(ext, model_file):
    import metahandles

    obj, ref = rigged_chair(model_file)
    target = mhtest.chair("target", leg=0.7, back=0.3)
    TV, TT = mhtest.positions(target.data), mhtest.triangles(target.data)
    bpy.context.scene.metahandles.fit_target = target
    mhtest.activate(obj)
    assert bpy.ops.metahandles.fit_target(keyframe=True) == {"FINISHED"}
    # DeformNet on the target's own normalized surface sample, computed here
    prep = metahandles.prepare_mesh(TV, TT)
    tp = metahandles.sample_surface(prep["vertices"], prep["faces"], 4096, seed=0)["points"]
    w = ref.weights
    coeffs = ref.model.fit(w["points"], w["point_weights"], w["control_positions"], tp)["coefficients"]
    got = values(obj)
    for i, p in mhtest.handle_props(obj):
        lo, hi = obj.id_properties_ui(p).as_dict()["min"], obj.id_properties_ui(p).as_dict()["max"]
        assert abs(got[i] - min(max(coeffs[i], lo), hi)) < 1e-6 * max(1, abs(coeffs[i]))
    assert np.abs(mhtest.evaluated(obj) - expected(ref, got)).max() < tol(ref.V)
    from bl_ext.mh_test_repo.metahandles.blender import animation

    assert len(animation.fcurves(obj)) == len(got)  # keyframed


def test_fit_target_moves_only_sliders_and_shows_the_whole_fit(ext, model_file, tmp_path):
    import metahandles

    names = [f"part {i}" for i in range(15)]
    unused = [3, 8]
    for i in unused:
        names[i] = "unused"
    named = tmp_path / "named.safetensors"
    metahandles.init_model(seed=3).save(named, metadata={"handle_names": json.dumps(names)})
    obj, ref = rigged_chair(named)
    target = mhtest.chair("target", leg=0.7, back=0.3)
    prep = metahandles.prepare_mesh(mhtest.positions(target.data), mhtest.triangles(target.data))
    tp = metahandles.sample_surface(prep["vertices"], prep["faces"], 4096, seed=0)["points"]
    w = ref.weights
    # the same network without names moves those handles too
    free = mhtest.Reference(model_file, ref.V, mhtest.triangles(obj.data)).model
    assert all(abs(free.fit(w["points"], w["point_weights"], w["control_positions"], tp)["coefficients"][i]) > 1e-4 for i in unused)
    coeffs = ref.model.fit(w["points"], w["point_weights"], w["control_positions"], tp)["coefficients"]
    assert [coeffs[i] for i in unused] == [0.0, 0.0]
    bpy.context.scene.metahandles.fit_target = target
    mhtest.activate(obj)
    assert bpy.ops.metahandles.fit_target() == {"FINISHED"}
    # what the artist sees is the whole fit the core found
    whole = {i: float(a) for i, a in enumerate(coeffs)}
    assert np.abs(mhtest.evaluated(obj) - expected(ref, whole)).max() < tol(ref.V)


def test_apply_bakes_and_removes(ext, model_file):
    obj, ref = rigged_chair(model_file)
    assert bpy.ops.metahandles.randomize(seed=3) == {"FINISHED"}
    want = expected(ref, values(obj))
    assert bpy.ops.metahandles.apply() == {"FINISHED"}
    assert obj.data.shape_keys is None and "_metahandles" not in obj.keys()
    assert not [k for k in obj.keys() if k.startswith("MH")]
    assert np.abs(mhtest.positions(obj.data) - want).max() < tol(ref.V)


def test_apply_to_copy_keeps_the_original(ext, model_file):
    obj, ref = rigged_chair(model_file)
    assert bpy.ops.metahandles.randomize(seed=4) == {"FINISHED"}
    before = mhtest.snapshot()
    want = expected(ref, values(obj))
    assert bpy.ops.metahandles.apply(copy=True) == {"FINISHED"}
    copy = bpy.data.objects["chair applied"]
    assert copy.data.shape_keys is None and "_metahandles" not in copy.keys()
    assert np.abs(mhtest.positions(copy.data) - want).max() < tol(ref.V)
    after = mhtest.snapshot()
    assert {k: v for k, v in after.items() if k in before} == before


def test_remove_restores_the_mesh(ext, model_file):
    obj = mhtest.chair()
    bpy.context.view_layer.update()
    before = mhtest.snapshot()
    V = mhtest.positions(obj.data)
    mhtest.activate(obj)
    assert bpy.ops.metahandles.generate(model=str(model_file)) == {"FINISHED"}
    assert bpy.ops.metahandles.randomize(seed=1) == {"FINISHED"}
    assert bpy.ops.metahandles.keyframe() == {"FINISHED"}
    assert bpy.ops.metahandles.remove() == {"FINISHED"}
    assert obj.data.shape_keys is None and set(obj.keys()) == set()
    assert np.array_equal(mhtest.positions(obj.data), V)
    from bl_ext.mh_test_repo.metahandles.blender import animation

    assert animation.fcurves(obj) == []
    after = mhtest.snapshot()
    after = {k: v for k, v in after.items() if not k.startswith(("act:", "anim:", "key:"))}
    assert after == {k: v for k, v in before.items() if not k.startswith(("act:", "anim:"))}


@pytest.mark.parametrize("name", ["suzanne", "teapot"])
def test_every_operator_on_real_meshes(ext, model_file, tmp_path, name):
    """A multi-part mesh and an open, non-manifold one, through every operator."""
    obj = mhtest.import_obj(mhtest.MESHES / "clean" / f"{name}.obj", name)
    other = mhtest.import_obj(mhtest.MESHES / "clean" / "spot.obj", "spot")
    V = mhtest.positions(obj.data)
    mhtest.activate(other)
    assert bpy.ops.metahandles.generate(model=str(model_file)) == {"FINISHED"}
    mhtest.activate(obj)
    assert bpy.ops.metahandles.generate(model=str(model_file)) == {"FINISHED"}
    ref = mhtest.Reference(model_file, V, mhtest.triangles(obj.data))
    T = tol(V)
    assert bpy.ops.metahandles.randomize(seed=2) == {"FINISHED"}
    assert np.abs(mhtest.evaluated(obj) - expected(ref, values(obj))).max() < T
    assert bpy.ops.metahandles.keyframe(frame=1) == {"FINISHED"}
    mhtest.activate(obj, other)
    assert bpy.ops.metahandles.copy_to_selected(mode="VALUES") == {"FINISHED"}
    assert [other[p] for _, p in mhtest.handle_props(other)] == list(values(obj).values())
    mhtest.activate(obj)
    assert bpy.ops.metahandles.fit_target(target="spot") == {"FINISHED"}
    assert np.abs(mhtest.evaluated(obj) - expected(ref, values(obj))).max() < T
    assert bpy.ops.metahandles.variants(count=2, seed=1, mode="FILES", format="GLB", directory=str(tmp_path)) == {"FINISHED"}
    assert len(list(tmp_path.glob("*.glb"))) == 2
    assert bpy.ops.metahandles.variants(count=2, seed=1) == {"FINISHED"}
    assert bpy.ops.metahandles.reset() == {"FINISHED"}
    assert np.abs(mhtest.evaluated(obj) - V).max() < T
    assert bpy.ops.metahandles.randomize(seed=3) == {"FINISHED"}
    want = expected(ref, values(obj))
    assert bpy.ops.metahandles.apply(copy=True) == {"FINISHED"}
    assert np.abs(mhtest.positions(bpy.data.objects[f"{name} applied"].data) - want).max() < T
    assert bpy.ops.metahandles.remove() == {"FINISHED"}
    assert np.array_equal(mhtest.positions(obj.data), V) and obj.data.shape_keys is None
