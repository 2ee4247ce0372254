"""Keyframes drive the sliders, the sliders drive the shape keys: positions between two keys,
after save + reload with Python auto-run off, and animation copied from one chair to another."""
import bpy
import numpy as np

from . import mhtest
from .test_generate import generate, tol


def rigged_chair(model_file, name="chair", **kw):
    obj = mhtest.chair(name, **kw)
    V = mhtest.positions(obj.data)
    generate(obj, model_file)
    return obj, mhtest.Reference(model_file, V, mhtest.triangles(obj.data))


def hard(obj, prop):
    ui = obj.id_properties_ui(prop).as_dict()
    return ui["min"], ui["max"]


def key_two_frames(obj):
    """All handles keyed at frames 1 and 11 (to each end of the hard range); values at 6."""
    props = mhtest.handle_props(obj)
    mid = {}
    for frame, end in ((1, 0), (11, 1)):
        bpy.context.scene.frame_set(frame)
        mhtest.set_props(obj, {p: hard(obj, p)[end] for _, p in props})
        mhtest.activate(obj)
        assert bpy.ops.metahandles.keyframe(handle="") == {"FINISHED"}
    for i, p in props:
        mid[i] = sum(hard(obj, p)) / 2  # two auto-clamped Bezier keys: half-way at mid-frame
    return mid


def expected(ref, values):
    a = np.zeros(len(ref.ranges))
    for i, v in values.items():
        a[i] = v
    return ref.deform(a)


def test_keyframes_interpolate_positions(ext, model_file):
    obj, ref = rigged_chair(model_file)
    mid = key_two_frames(obj)
    bpy.context.scene.frame_set(6)
    assert np.abs(mhtest.evaluated(obj) - expected(ref, mid)).max() < tol(ref.V)
    bpy.context.scene.frame_set(11)
    end = {i: hard(obj, p)[1] for i, p in mhtest.handle_props(obj)}
    assert np.abs(mhtest.evaluated(obj) - expected(ref, end)).max() < tol(ref.V)


def test_keyframe_one_handle(ext, model_file):
    obj, ref = rigged_chair(model_file)
    (i, prop), (j, other) = mhtest.handle_props(obj)[2:4]
    mhtest.activate(obj)
    obj[prop] = 0.001
    assert bpy.ops.metahandles.keyframe(handle=prop, frame=4) == {"FINISHED"}
    from bl_ext.mh_test_repo.metahandles.blender import animation

    paths = [fc.data_path for fc in animation.fcurves(obj)]
    assert paths == [f'["{prop}"]']
    fc = animation.fcurves(obj)[0]
    assert [tuple(k.co) for k in fc.keyframe_points] == [(4.0, np.float32(0.001))]


def test_save_reload_with_autorun_off(ext, model_file, tmp_path):
    obj, ref = rigged_chair(model_file)
    mid = key_two_frames(obj)
    path = tmp_path / "chair.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.context.preferences.filepaths.use_scripts_auto_execute = False
    bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False, use_scripts=False)
    assert not bpy.app.autoexec_fail
    obj = bpy.data.objects["chair"]
    for d in obj.data.shape_keys.animation_data.drivers:
        assert d.driver.is_simple_expression and d.driver.is_valid
    bpy.context.scene.frame_set(6)
    assert np.abs(mhtest.evaluated(obj) - expected(ref, mid)).max() < tol(ref.V)
    # the sliders still drive the keys by hand, and the operators still work on the loaded data
    bpy.context.scene.frame_set(1)
    obj.animation_data_clear()
    i, p = mhtest.handle_props(obj)[5]
    mhtest.set_props(obj, {q: 0.0 for _, q in mhtest.handle_props(obj)} | {p: hard(obj, p)[1]})
    assert np.abs(mhtest.evaluated(obj) - expected(ref, {i: hard(obj, p)[1]})).max() < tol(ref.V)
    mhtest.activate(obj)
    assert bpy.ops.metahandles.reset() == {"FINISHED"}
    assert np.abs(mhtest.evaluated(obj) - ref.V).max() < tol(ref.V)


def test_copy_animation_between_chairs(ext, model_file):
    src, sref = rigged_chair(model_file, "src")
    dst, dref = rigged_chair(model_file, "dst", leg=0.6, back=0.4)
    mid = key_two_frames(src)
    mhtest.activate(src, dst)
    assert bpy.ops.metahandles.copy_to_selected(mode="ANIMATION") == {"FINISHED"}
    bpy.context.scene.frame_set(6)
    for (i, sp), (j, dp) in zip(mhtest.handle_props(src), mhtest.handle_props(dst)):
        assert i == j and abs(dst[dp] - src[sp]) < 1e-7
    got = {i: dst[p] for i, p in mhtest.handle_props(dst)}
    assert np.allclose(list(got.values()), [mid[i] for i in got], rtol=1e-5, atol=1e-9)
    assert np.abs(mhtest.evaluated(dst) - expected(dref, got)).max() < tol(dref.V)


def test_copy_values(ext, model_file):
    src, _ = rigged_chair(model_file, "src")
    dst, dref = rigged_chair(model_file, "dst", leg=0.6)
    mhtest.activate(src)
    assert bpy.ops.metahandles.randomize(seed=11) == {"FINISHED"}
    mhtest.activate(src, dst)
    assert bpy.ops.metahandles.copy_to_selected(mode="VALUES") == {"FINISHED"}
    vals = {i: src[p] for i, p in mhtest.handle_props(src)}
    assert [dst[p] for _, p in mhtest.handle_props(dst)] == list(vals.values())
    assert np.abs(mhtest.evaluated(dst) - expected(dref, vals)).max() < tol(dref.V)
