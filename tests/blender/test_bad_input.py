"""Bad input: each a clear message, and the scene exactly as it was."""
import bmesh
import bpy
import numpy as np
import pytest

from . import mhtest
from .test_animation import rigged_chair
from .test_generate import tol

ALL = ["generate", "randomize", "reset", "keyframe", "copy_to_selected", "fit_target", "variants", "apply", "remove"]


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
