"""The sidebar panel's draw code, run against a layout that records what it is asked to show and
checks every property and operator argument against Blender's RNA (no UI exists headless)."""
import shutil

import bpy
import numpy as np

from . import mhtest
from .test_animation import rigged_chair
from .test_bad_input import move_in_edit_mode


class Layout:
    def __init__(self, log):
        self.log = log

    def column(self, **kw):
        return Layout(self.log)

    row = box = column

    def label(self, text="", icon="NONE"):
        self.log.append(("label", text))

    def prop(self, data, attr, **kw):
        if attr.startswith('["'):
            assert attr[2:-2] in data.keys(), attr
        else:
            assert attr in data.bl_rna.properties, attr
        self.log.append(("prop", attr, kw.get("text")))

    def operator(self, idname, **kw):
        mod, name = idname.split(".")
        props = getattr(getattr(bpy.ops, mod), name).get_rna_type().properties
        self.log.append(("operator", idname, kw.get("text")))
        return OperatorArgs(props)


class OperatorArgs:
    def __init__(self, props):
        object.__setattr__(self, "props", props)

    def __setattr__(self, name, value):
        assert name in self.props, name


def draw():
    panel_cls = bpy.types.METAHANDLES_PT_main
    log = []

    class Panel:
        layout = Layout(log)
        draw = panel_cls.draw
        _sliders = panel_cls._sliders
        _presets = panel_cls._presets
        _actions = panel_cls._actions

    Panel().draw(bpy.context)
    return log


def test_panel_before_generate(ext):
    mhtest.activate(mhtest.chair())
    log = draw()
    assert ("operator", "metahandles.generate", "Generate") in log
    assert ("label", "Select a mesh and Generate") in log


def test_panel_shows_sliders_and_tools(ext, model_file):
    obj, _ = rigged_chair(model_file)
    bpy.ops.metahandles.randomize(seed=5)
    log = draw()
    sliders = [e for e in log if e[0] == "prop" and e[1].startswith('["MH')]
    assert [s[1] for s in sliders] == [f'["{p}"]' for _, p in mhtest.handle_props(obj)]
    assert sliders[0][2] == "handle 0"
    ops = {e[1] for e in log if e[0] == "operator"}
    assert ops == {f"metahandles.{n}" for n in ["generate", "reset", "randomize", "keyframe", "copy_to_selected",
                                                 "fit_target", "variants", "apply", "remove", "rename", "pull",
                                                 "preset_save", "preset_import"]}  # no presets yet: none to load
    k = len(sliders)
    per_slider = [e[1] for e in log if e[0] == "operator" and e[2] == ""]
    assert per_slider.count("metahandles.reset") == per_slider.count("metahandles.rename") == k
    assert ("label", "Last randomized with seed 5") in log


def test_panel_warns_about_an_edited_mesh(ext, model_file):
    obj, _ = rigged_chair(model_file)
    move_in_edit_mode(obj)
    log = draw()
    text = " ".join(e[1] for e in log if e[0] == "label")
    assert "the Basis of 'chair' was edited since its meta-handles were made. Generate again, or Remove them" in text
    assert ("operator", "metahandles.remove", None) in log
    assert ("operator", "metahandles.generate", "Generate Again") in log
    assert not [e for e in log if e[0] == "prop" and e[1].startswith('["MH')]


def test_bundled_models_are_found(ext, model_file):
    from bl_ext.mh_test_repo.metahandles.blender import properties
    from bl_ext.mh_test_repo.metahandles.core import models

    shipped = models.MODELS_DIR / "testcat.safetensors"
    shutil.copy(model_file, shipped)
    try:
        items = [i[0] for i in properties.model_items(None, bpy.context)]
        assert "testcat" in items and items[-1] == properties.FILE
        obj = mhtest.chair()
        mhtest.activate(obj)
        assert bpy.ops.metahandles.generate(model="testcat") == {"FINISHED"}
        assert len(mhtest.handle_props(obj)) == 15
    finally:
        shipped.unlink()


def test_overlay_geometry(ext, model_file):
    from bl_ext.mh_test_repo.metahandles.blender import overlay

    obj, ref = rigged_chair(model_file)
    obj.location = (1.0, 2.0, 3.0)
    obj.rotation_euler = (0.0, 0.0, 0.5)
    bpy.context.view_layer.update()
    points, lines = overlay.geometry(obj, 2)
    M = np.array(obj.matrix_world)
    C0 = ref.weights["control_positions"]  # normalized frame; back to local through the mesh's bbox
    import metahandles

    prep = metahandles.prepare_mesh(ref.V, mhtest.triangles(obj.data))
    local = C0 * prep["scale"] + np.array(prep["center"])
    assert np.abs(points - (local @ M[:3, :3].T + M[:3, 3])).max() < 1e-9
    # arrows: from each control point along handle 2 (soft max R times M_2, in world units)
    R = ref.ranges[2][1]
    lo = np.array(lines[0::2]), np.array(lines[1::2])
    assert np.abs(lo[0] - points).max() < 1e-12
    arrows = (lo[1] - lo[0]) @ M[:3, :3]  # back to local: rotation only
    model = metahandles.load_model(model_file)
    w = ref.weights
    M2 = model.predict_handles(w["points"], w["point_weights"], w["control_positions"])["handles"][2]
    assert np.abs(arrows - R * M2 * prep["scale"]).max() < 1e-9
    assert overlay.geometry(obj, 99)[1].shape == (0, 3)
    move_in_edit_mode(obj)
    assert overlay.geometry(obj, 2) is None
