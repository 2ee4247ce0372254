"""Controls that fit the model: the panel offers the control-point counts the model works with,
"Selected vertices" says how many to select before anything runs, an unknown model name lists
the models there are."""
import json

import bpy
import numpy as np
import pytest

from . import mhtest
from .test_bad_input import fails
from .test_panel import draw


def use_model_file(path):
    s = bpy.context.scene.metahandles
    s.model = "FILE"
    s.model_file = str(path)
    return s


@pytest.mark.parametrize("count", [50, 30])
def test_the_panel_offers_the_models_count(ext, tmp_path, count):
    from bl_ext.mh_test_repo.metahandles.blender import properties

    import metahandles

    path = tmp_path / f"c{count}.safetensors"
    metahandles.init_model(seed=3, control_points=count).save(path)
    s = use_model_file(path)
    items = properties.control_point_items(s, bpy.context)
    assert [i[0] for i in items] == [str(count)]
    assert properties.control_points(s) == count
    obj = mhtest.chair()
    mhtest.activate(obj)
    assert ("prop", "control_points", None) in draw()
    assert bpy.ops.metahandles.generate(model=str(path), control_points=properties.control_points(s)) == {"FINISHED"}
    assert len(json.loads(obj["_metahandles"]["record"])["control_vertices"]) == count


def test_the_shipped_models_count(ext):
    from bl_ext.mh_test_repo.metahandles.blender import properties

    s = bpy.context.scene.metahandles
    s.model = "chair"
    assert [i[0] for i in properties.control_point_items(s, bpy.context)] == ["50"]


def test_selected_vertices_say_how_many_before_running(ext, model_file):
    obj = mhtest.chair()
    sel = np.zeros(len(obj.data.vertices), dtype=bool)
    sel[:12] = True
    obj.data.vertices.foreach_set("select", sel)
    mhtest.activate(obj)
    s = use_model_file(model_file)
    s.use_selected = True
    assert ("label", "select 50 vertices (12 selected)") in draw()
    fails("generate", r"select 50 vertices \(12 selected\): the model works with exactly 50 control points",
          model=str(model_file), use_selected=True)
    bpy.ops.object.mode_set(mode="EDIT")  # counted from the edit mesh too
    bpy.ops.mesh.select_all(action="SELECT")
    assert ("label", f"select 50 vertices ({len(obj.data.vertices)} selected)") in draw()
    bpy.ops.object.mode_set(mode="OBJECT")
    obj.data.vertices.foreach_set("select", np.arange(len(sel)) < 50)
    assert not [e for e in draw() if e[0] == "label" and e[1].startswith("select 50")]
    assert bpy.ops.metahandles.generate(model=str(model_file), use_selected=True) == {"FINISHED"}


def test_an_unknown_model_lists_the_available_ones(ext):
    mhtest.activate(mhtest.chair())
    fails("generate", r"no model named 'sofa'; available models: chair, table \(or pick a model file\)", model="sofa")
    fails("generate", r"model file not found: .*sofa.safetensors \(available models: chair, table\)",
          model="/nowhere/sofa.safetensors")
