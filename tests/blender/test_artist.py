"""Artist controls: a reset per slider, named presets kept in the .blend (also loaded from the
values file Variants writes), display names for sliders (shape keys follow), Fit's distances."""
import json

import bpy
import numpy as np
import pytest

from . import mhtest
from .test_animation import expected, rigged_chair
from .test_bad_input import fails
from .test_generate import tol
from .test_panel import draw


def values(obj):
    return {i: obj[p] for i, p in mhtest.handle_props(obj)}


def test_reset_one_slider(ext, model_file, capfd):
    obj, ref = rigged_chair(model_file)
    props = mhtest.handle_props(obj)
    mhtest.set_props(obj, {p: 0.001 for _, p in props})
    assert mhtest.report(capfd, "reset", handle=props[3][1]) == "reset 'handle 3'"
    want = {i: (0.0 if i == props[3][0] else 0.001) for i, _ in props}
    assert values(obj) == want
    assert np.abs(mhtest.evaluated(obj) - expected(ref, want)).max() < tol(ref.V)
    assert mhtest.report(capfd, "reset", handle="handle 5") == "reset 'handle 5'"
    fails("reset", "no meta-handle named 'seat'", handle="seat")


def test_presets_are_kept_in_the_blend(ext, model_file, tmp_path, capfd):
    obj, ref = rigged_chair(model_file)
    mhtest.activate(obj)
    assert bpy.ops.metahandles.randomize(seed=1) == {"FINISHED"}
    tall = values(obj)
    assert mhtest.report(capfd, "preset_save", name="tall") == "saved preset 'tall' (15 sliders)"
    assert bpy.ops.metahandles.randomize(seed=2) == {"FINISHED"}
    assert bpy.ops.metahandles.preset_save(name="low") == {"FINISHED"}
    path = tmp_path / "p.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False)
    obj = bpy.data.objects["chair"]
    mhtest.activate(obj)
    log = draw()
    assert ("operator", "metahandles.preset_load", "low") in log and ("operator", "metahandles.preset_load", "tall") in log
    assert mhtest.report(capfd, "preset_load", name="tall") == "loaded preset 'tall' (15 sliders)"
    assert values(obj) == tall
    assert np.abs(mhtest.evaluated(obj) - expected(ref, tall)).max() < tol(ref.V)
    assert bpy.ops.metahandles.preset_remove(name="tall") == {"FINISHED"}
    fails("preset_load", "no preset named 'tall' on 'chair'; presets: low", name="tall")
    fails("preset_save", "give the preset a name", name="  ")


def test_presets_from_a_variants_values_file(ext, model_file, tmp_path, capfd):
    obj, ref = rigged_chair(model_file)
    mhtest.activate(obj)
    assert bpy.ops.metahandles.variants(count=3, seed=4, mode="FILES", format="OBJ", directory=str(tmp_path)) == {"FINISHED"}
    # renamed after the export: the file's handle table still matches its names to the sliders
    assert bpy.ops.metahandles.rename(handle="handle 1", name="seat higher") == {"FINISHED"}
    msg = mhtest.report(capfd, "preset_import", filepath=str(tmp_path / "chair_values.json"))
    assert msg == "imported 3 presets from chair_values.json"
    assert bpy.ops.metahandles.preset_load(name="chair_1") == {"FINISHED"}
    from bl_ext.mh_test_repo.metahandles.core.rig import random_values

    rec = json.loads(obj["_metahandles"]["record"])
    row = random_values([h["soft"] for h in rec["handles"]], 4, 3)[1]
    assert list(values(obj).values()) == pytest.approx(row.tolist(), rel=1e-12)
    bad = tmp_path / "bad.json"
    bad.write_text('{"variants": [{"file": "x.obj", "values": {"seat": 1.0}}]}')
    fails("preset_import", "no value in bad.json names a meta-handle of this object", filepath=str(bad))
    bad.write_text("[1, 2")
    fails("preset_import", "bad.json is not JSON", filepath=str(bad))
    fails("preset_import", "values file not found", filepath=str(tmp_path / "none.json"))


def test_display_names_rename_slider_and_shape_key(ext, model_file, tmp_path, capfd):
    obj, ref = rigged_chair(model_file)
    mhtest.activate(obj)
    obj["MH02 handle 2"] = 0.001
    assert bpy.ops.metahandles.keyframe(handle="handle 2", frame=3) == {"FINISHED"}
    msg = mhtest.report(capfd, "rename", handle="handle 2", name="seat wider")
    assert msg == "renamed 'MH02 handle 2' to 'MH02 seat wider'"
    key = obj.data.shape_keys
    assert "MH02 handle 2" not in obj.keys() and "MH02 handle 2" not in key.key_blocks
    assert obj["MH02 seat wider"] == pytest.approx(0.001) and "MH02 seat wider" in key.key_blocks
    ui = obj.id_properties_ui("MH02 seat wider").as_dict()
    assert ui["soft_min"] == pytest.approx(ref.ranges[2][0]) and "(seat wider)" in ui["description"]
    assert mhtest.animated(obj) == {'["MH02 seat wider"]': [(3.0, pytest.approx(0.001))]}
    rec = json.loads(obj["_metahandles"]["record"])
    assert (rec["handles"][2]["name"], rec["handles"][2]["prop"]) == ("seat wider", "MH02 seat wider")
    assert [e[2] for e in draw() if e[0] == "prop" and e[1].startswith('["MH')][2] == "seat wider"
    # the renamed slider still drives its key, after a save and reload with auto-run off
    path = tmp_path / "r.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False, use_scripts=False)
    obj = bpy.data.objects["chair"]
    obj.animation_data_clear()
    for d in obj.data.shape_keys.animation_data.drivers:
        assert d.driver.is_valid and d.driver.is_simple_expression
    hi = float(ref.ranges[2][1])
    mhtest.set_props(obj, {"MH02 seat wider": hi})
    assert np.abs(mhtest.evaluated(obj) - expected(ref, {2: hi})).max() < tol(ref.V)
    mhtest.activate(obj)
    obj["MH02 taken"] = 1.0  # a property of the user's with that name
    fails("rename", "already has a property or shape key named 'MH02 taken'", handle="MH02 seat wider", name="taken")
    fails("rename", "the new name is empty", handle="seat wider", name=" ")


def test_fit_reports_how_well_it_did(ext, model_file, capfd):
    import metahandles

    obj, ref = rigged_chair(model_file)
    target = mhtest.chair("target", leg=0.7, back=0.3)
    prep = metahandles.prepare_mesh(mhtest.positions(target.data), mhtest.triangles(target.data))
    tp = metahandles.sample_surface(prep["vertices"], prep["faces"], 4096, seed=0)["points"]
    w = ref.weights
    out = ref.model.fit(w["points"], w["point_weights"], w["control_positions"], tp)
    mhtest.activate(obj)
    msg = mhtest.report(capfd, "fit_target", target="target")
    # an untrained model has no shape prior: the upright target is taken as it stands
    frame = "; target frame up Z, front -Y (world orientation)"
    if "distance_before" in out:  # the core says how close the fit came: so does the report
        before, after = float(out["distance_before"]), float(out["distance_after"])
        assert msg == f"fitted 'chair' to 'target': distance {before:.3g} \u2192 {after:.3g}{frame}"
    else:
        assert msg == f"fitted 'chair' to 'target'{frame}"
