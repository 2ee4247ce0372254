"""Bad input: each a clear message, and the scene exactly as it was."""
import json
import re

import bmesh
import bpy
import numpy as np
import pytest

from . import mhtest
from .test_animation import expected, rigged_chair
from .test_generate import generate, tol

ALL = ["generate", "randomize", "reset", "keyframe", "copy_to_selected", "fit_target", "variants", "apply", "remove",
       "rename", "preset_save", "preset_load", "preset_remove", "preset_import"]


def fails(op, match, **kw):
    bpy.context.view_layer.update()
    before = mhtest.snapshot()
    with pytest.raises(RuntimeError, match=match):
        getattr(bpy.ops.metahandles, op)(**kw)
    bpy.context.view_layer.update()
    assert mhtest.snapshot() == before, op


@pytest.mark.parametrize("op", ALL)
def test_no_active_object(ext, op):
    mhtest.chair()
    bpy.context.view_layer.objects.active = None
    fails(op, "no active object")


@pytest.mark.parametrize("op", ALL)
def test_not_a_mesh(ext, op):
    cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    bpy.context.scene.collection.objects.link(cam)
    mhtest.activate(cam)
    fails(op, "'cam' is a camera, not a mesh")


def test_empty_mesh(ext, model_file):
    mhtest.activate(mhtest.link("empty", bpy.data.meshes.new("empty")))
    fails("generate", "'empty' has an empty mesh", model=str(model_file))


def test_fewer_vertices_than_control_points(ext, model_file):
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=1.0)
    me = bpy.data.meshes.new("cube")
    bm.to_mesh(me)
    mhtest.activate(mhtest.link("cube", me))
    fails("generate", "'cube' has 8 vertices, fewer than the 50 control points", model=str(model_file))


def test_control_points_the_model_does_not_take(ext, model_file):
    mhtest.activate(mhtest.chair())
    fails("generate", "this model works with 50 control points", model=str(model_file), control_points=20)


def test_no_meta_handles_yet(ext):
    mhtest.activate(mhtest.chair())
    for op in ALL[1:]:
        fails(op, "'chair' has no meta-handles")


def test_foreign_shape_keys(ext, model_file):
    obj = mhtest.chair()
    obj.shape_key_add(name="Basis")
    obj.shape_key_add(name="Smile")
    mhtest.activate(obj)
    fails("generate", "already has shape keys of its own", model=str(model_file))


@pytest.mark.parametrize("content", ["garbage", "truncated", "missing"])
def test_corrupt_model_file(ext, model_file, tmp_path, content):
    path = tmp_path / "bad.safetensors"
    if content == "garbage":
        path.write_bytes(np.random.default_rng(0).bytes(5000))
    elif content == "truncated":
        path.write_bytes(model_file.read_bytes()[:100000])
    mhtest.activate(mhtest.chair())
    match = "model file not found" if content == "missing" else "bad.safetensors: not a usable metahandles model"
    fails("generate", match, model=str(path))


def add_vertex(obj):
    bm = bmesh.new()
    bm.from_mesh(obj.data)
    bm.verts.new((0.0, 0.0, 2.0))
    bm.to_mesh(obj.data)
    bm.free()
    obj.data.update()


def move_in_edit_mode(obj):
    mhtest.activate(obj)
    bpy.ops.object.mode_set(mode="EDIT")
    bm = bmesh.from_edit_mesh(obj.data)
    bm.verts.ensure_lookup_table()
    bm.verts[0].co.z += 0.05
    bmesh.update_edit_mesh(obj.data)
    bpy.context.view_layer.update()
    bpy.ops.object.mode_set(mode="OBJECT")


@pytest.mark.parametrize("edit", ["vertex added", "moved in edit mode", "basis moved by a script"])
def test_edited_mesh_after_generate(ext, model_file, edit):
    obj, ref = rigged_chair(model_file)
    mhtest.set_props(obj, {p: 0.001 for _, p in mhtest.handle_props(obj)})
    if edit == "vertex added":
        add_vertex(obj)
        match = "'chair' has 337 vertices but its meta-handles were made for 336"
    elif edit == "moved in edit mode":
        move_in_edit_mode(obj)
        match = "the Basis of 'chair' was edited"
    else:
        kb = obj.data.shape_keys.key_blocks["Basis"]
        kb.data[0].co.z += 0.05
        obj.data.update()
        match = "the Basis of 'chair' was edited"
    bpy.context.view_layer.update()
    if edit != "basis moved by a script":  # caught as the edit happens (a script's: by the operators)
        # never a wrong deformation: the handle keys are muted, the mesh shows its Basis
        basis = mhtest.positions_of(obj.data.shape_keys.key_blocks["Basis"])
        assert all(kb.mute for kb in obj.data.shape_keys.key_blocks[1:])
        assert np.abs(mhtest.evaluated(obj) - basis).max() < tol(ref.V)
    target = mhtest.chair("target")
    bpy.context.scene.metahandles.fit_target = target
    mhtest.activate(obj)
    for op in ["randomize", "reset", "keyframe", "fit_target", "variants", "apply"]:
        fails(op, match)
    other, _ = rigged_chair(model_file, "other")
    mhtest.activate(other, obj)
    fails("copy_to_selected", match)
    # offered ways out: Remove, or Generate again
    mhtest.activate(obj)
    assert bpy.ops.metahandles.generate(model=str(model_file)) == {"FINISHED"}
    assert bpy.ops.metahandles.randomize(seed=0) == {"FINISHED"}


def test_copy_and_fit_need_other_objects(ext, model_file):
    obj, _ = rigged_chair(model_file)
    plain = mhtest.chair("plain")
    mhtest.activate(obj)
    fails("copy_to_selected", "select the objects to copy to")
    mhtest.activate(obj, plain)
    fails("copy_to_selected", "'plain' has no meta-handles")
    mhtest.activate(obj)
    fails("fit_target", "no target")
    fails("fit_target", "another object than the source", target="chair")
    fails("keyframe", "no meta-handle named 'nope'", handle="nope")


def damage(obj, how):
    if how == "not JSON":
        obj["_metahandles"]["record"] = '{"handles": [1, 2'
    elif how == "an int":
        obj["_metahandles"] = 7
    elif how == "no handle table":
        obj["_metahandles"]["record"] = json.dumps({"format": 2})
    elif how == "arrays cut short":
        obj["_metahandles"]["handle_vectors"] = [0.0, 1.0]


DAMAGE = ["not JSON", "an int", "no handle table", "arrays cut short"]


@pytest.mark.parametrize("how", DAMAGE)
def test_remove_works_with_an_unreadable_record(ext, model_file, how):
    obj = mhtest.chair()
    V = mhtest.positions(obj.data)
    obj["own"] = 1.0  # a property of the user's: kept
    generate(obj, model_file)
    mhtest.set_props(obj, {p: 0.001 for _, p in mhtest.handle_props(obj)})
    assert bpy.ops.metahandles.keyframe() == {"FINISHED"}
    damage(obj, how)
    assert bpy.ops.metahandles.remove() == {"FINISHED"}
    assert obj.data.shape_keys is None and set(obj.keys()) == {"own"}
    assert np.array_equal(mhtest.positions(obj.data), V)
    assert mhtest.animated(obj) == {}


def test_remove_keeps_shape_keys_added_after_generate(ext, model_file):
    obj = mhtest.chair()
    V = mhtest.positions(obj.data)
    generate(obj, model_file)
    smile = obj.shape_key_add(name="Smile", from_mix=False)
    damage(obj, "an int")
    assert bpy.ops.metahandles.remove() == {"FINISHED"}
    assert [kb.name for kb in obj.data.shape_keys.key_blocks] == ["Basis", "Smile"] and smile.name == "Smile"
    assert not obj.data.shape_keys.animation_data or not obj.data.shape_keys.animation_data.drivers
    assert np.array_equal(mhtest.positions(obj.data), V) and set(obj.keys()) == set()


@pytest.mark.parametrize("how", DAMAGE)
def test_every_operator_reports_an_unreadable_record(ext, model_file, tmp_path, how):
    obj, _ = rigged_chair(model_file)
    other, _ = rigged_chair(model_file, "other")
    bpy.context.scene.metahandles.fit_target = other
    damage(obj, how)
    mhtest.activate(obj)
    args = {"variants": {"mode": "FILES", "directory": str(tmp_path)}, "preset_load": {"name": "x"},
            "preset_save": {"name": "x"}, "preset_remove": {"name": "x"}, "rename": {"handle": "handle 0", "name": "y"},
            "preset_import": {"filepath": str(tmp_path / "v.json")}}
    for op in ["randomize", "reset", "keyframe", "fit_target", "variants", "apply", "preset_save", "preset_load",
               "preset_remove", "rename", "preset_import"]:
        fails(op, "the meta-handles record of 'chair' is unreadable", **args.get(op, {}))
    mhtest.activate(other, obj)
    fails("copy_to_selected", "the meta-handles record of 'chair' is unreadable")
    mhtest.activate(obj)
    assert bpy.ops.metahandles.generate(model=str(model_file)) == {"FINISHED"}  # the other way out


def test_a_slider_that_is_not_a_number(ext, model_file):
    obj, ref = rigged_chair(model_file)
    prop = mhtest.handle_props(obj)[2][1]
    obj[prop] = "abc"
    bpy.context.scene.metahandles.fit_target = mhtest.chair("target")
    mhtest.activate(obj)
    fails("keyframe", re.escape(f"the slider 'handle 2' ({prop}) of 'chair' holds 'abc', not a number: Reset it"))
    for op in ["randomize", "fit_target", "variants", "apply", "preset_save"]:
        fails(op, "holds 'abc', not a number", **({"name": "p"} if op == "preset_save" else {}))
    fails("reset", "holds 'abc'", handle=mhtest.handle_props(obj)[3][1])  # resetting another slider
    assert bpy.ops.metahandles.reset(handle=prop) == {"FINISHED"}  # the way back: a slider again
    assert obj[prop] == 0.0
    ui = obj.id_properties_ui(prop).as_dict()
    assert ui["soft_min"] == pytest.approx(ref.ranges[2][0]) and ui["soft_max"] == pytest.approx(ref.ranges[2][1])
    mhtest.set_props(obj, {prop: float(ref.ranges[2][1])})
    assert np.abs(mhtest.evaluated(obj) - expected(ref, {2: ref.ranges[2][1]})).max() < tol(ref.V)
    assert bpy.ops.metahandles.keyframe() == {"FINISHED"}


def test_relative_folder_in_an_unsaved_file(ext, model_file, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rigged_chair(model_file)
    fails("variants", "the variants folder '//variants' is relative to the .blend file, which is not saved yet: "
                      "save the file first, or pick a folder", mode="FILES", directory="//variants")
    fails("preset_import", "the values file '//v.json' is relative to the .blend file", filepath="//v.json")
    fails("generate", "the model file '//m.safetensors' is relative to the .blend file", model="//m.safetensors")
    assert list(tmp_path.iterdir()) == []
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "scene.blend"))
    assert bpy.ops.metahandles.variants(mode="FILES", directory="//variants", count=2) == {"FINISHED"}
    assert len(list((tmp_path / "variants").glob("*.glb"))) == 2


def test_resolution_is_capped_and_core_errors_reported(ext, model_file):
    from bl_ext.mh_test_repo.metahandles.core import pipeline

    op = bpy.ops.metahandles.generate.get_rna_type().properties["resolution"]
    setting = bpy.context.scene.metahandles.bl_rna.properties["resolution"]
    assert op.hard_max == setting.hard_max == pipeline.MAX_RESOLUTION == 64
    mhtest.activate(mhtest.chair())
    fails("generate", "lattice resolution 1 is out of range", model=str(model_file), resolution=1)
