"""Orientation in Blender: Generate and Fit see the mesh in its world orientation (an OBJ
imported with Blender's default settings, Y up with a 90 degree object rotation, is upright),
Up and Front default to Auto and the shipped models' shape priors find the frame; the record and
the panel say which frame was used; a table model on a chair warns."""
import json

import bpy
import numpy as np
from mathutils import Matrix

from . import mhtest
from .mhtest import MESHES, ROOT

CHAIR_OBJ = MESHES / "furniture" / "chair-teck-scopia.obj"  # Y up, front +Z, as stored
SHIPPED = ROOT / "addon" / "models"
# The file's Y up, front +Z into the models' Z up, front -Y (written out here, not the add-on's).
Y_UP = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)


def imported_with_defaults():
    before = set(bpy.data.objects)
    bpy.ops.wm.obj_import(filepath=str(CHAIR_OBJ))
    (obj,) = set(bpy.data.objects) - before
    return obj


def record(obj):
    return json.loads(obj["_metahandles"]["record"])


def generate(obj, model, **kw):
    mhtest.activate(obj)
    return bpy.ops.metahandles.generate(model=str(SHIPPED / f"{model}.safetensors"), **kw)


def test_up_and_front_default_to_auto(ext):
    s = bpy.context.scene.metahandles
    assert (s.up_axis, s.front_axis) == ("AUTO", "AUTO")


def test_an_obj_imported_with_defaults_counts_as_upright(ext):
    obj = imported_with_defaults()
    world = np.array(obj.matrix_world)[:3, :3]
    local = mhtest.positions(obj.data)
    assert generate(obj, "chair") == {"FINISHED"}
    rec = record(obj)
    # The whole turn from local coordinates into the models' frame is the file's Y-up turn.
    np.testing.assert_allclose(rec["rotation"], Y_UP, atol=1e-9)
    assert rec["frame"].startswith("up Z, front -Y (auto"), rec["frame"]
    assert rec["category_warning"] == ""
    # World positions of the upright chair: Z up (the object's rotation did the turn).
    world_positions = local @ world.T
    assert np.ptp(world_positions[:, 2]) > np.ptp(world_positions[:, 1])


def test_any_axis_aligned_object_rotation_gives_the_same_handles(ext):
    ref = imported_with_defaults()
    assert generate(ref, "chair") == {"FINISHED"}
    ref_keys = [mhtest.positions_of(kb) for kb in ref.data.shape_keys.key_blocks]
    for turn in (Matrix.Rotation(np.pi, 4, "Z"), Matrix.Rotation(-np.pi / 2, 4, "X"), Matrix.Rotation(np.pi / 2, 4, "Y")):
        obj = imported_with_defaults()
        obj.matrix_world = turn @ obj.matrix_world
        bpy.context.view_layer.update()
        assert generate(obj, "chair") == {"FINISHED"}
        np.testing.assert_allclose(record(obj)["rotation"], Y_UP, atol=1e-9)
        keys = [mhtest.positions_of(kb) for kb in obj.data.shape_keys.key_blocks]
        assert len(keys) == len(ref_keys)
        # Shape keys stay in the mesh's own (local) coordinates, the same as the upright object's.
        for a, b in zip(keys, ref_keys):
            assert np.abs(a - b).max() < 1e-5


def test_given_axes_are_world_axes(ext):
    obj = imported_with_defaults()
    assert generate(obj, "chair", up_axis="Z", front_axis="-Y") == {"FINISHED"}
    rec = record(obj)
    np.testing.assert_allclose(rec["rotation"], Y_UP, atol=1e-9)
    assert rec["frame"] == "up Z, front -Y (given)"


def test_a_table_model_on_a_chair_warns_and_the_panel_says_so(ext):
    obj = imported_with_defaults()
    assert generate(obj, "table") == {"FINISHED"}
    rec = record(obj)
    assert "does not look like a table" in rec["category_warning"]
    assert rec["frame"].startswith("up Z, front")
    # The chair model on the same chair: no warning.
    chair = imported_with_defaults()
    assert generate(chair, "chair") == {"FINISHED"}
    assert record(chair)["category_warning"] == ""
