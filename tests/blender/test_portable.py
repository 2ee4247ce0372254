"""Portable records: a .blend names its model by shipped name or by path, with the file's sha256,
never by this machine's extension folder; opened elsewhere every operator works, and a model that
cannot be found is a message listing the ones there are while the sliders go on driving the mesh."""
import hashlib
import json
import shutil

import bpy
import numpy as np
import pytest

from . import mhtest
from .test_animation import expected
from .test_generate import tol

OPS = ["randomize", "reset", "keyframe", "fit_target", "variants", "apply"]


@pytest.fixture
def shipped(ext, model_file):
    """The untrained model shipped as category "testcat" for the length of a test."""
    from bl_ext.mh_test_repo.metahandles.core import models

    path = models.MODELS_DIR / "testcat.safetensors"
    shutil.copy(model_file, path)
    yield path
    path.unlink()


def record(obj):
    return json.loads(obj["_metahandles"]["record"])


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def generate(obj, model):
    mhtest.activate(obj)
    assert bpy.ops.metahandles.generate(model=str(model)) == {"FINISHED"}


def every_operator_works(obj, tmp_path):
    """Each operator on `obj` (the scene has a "target" mesh)."""
    mhtest.activate(obj)
    assert bpy.ops.metahandles.randomize(seed=1) == {"FINISHED"}
    assert bpy.ops.metahandles.keyframe() == {"FINISHED"}
    assert bpy.ops.metahandles.fit_target(target="target") == {"FINISHED"}
    assert bpy.ops.metahandles.preset_save(name="p") == {"FINISHED"}
    assert bpy.ops.metahandles.reset() == {"FINISHED"}
    assert bpy.ops.metahandles.preset_load(name="p") == {"FINISHED"}
    assert bpy.ops.metahandles.variants(count=2, mode="FILES", directory=str(tmp_path / "v")) == {"FINISHED"}
    assert bpy.ops.metahandles.variants(count=2) == {"FINISHED"}
    assert bpy.ops.metahandles.apply(copy=True) == {"FINISHED"}
    assert bpy.ops.metahandles.remove() == {"FINISHED"}


def test_a_shipped_model_is_recorded_by_name_and_hash(ext, shipped, tmp_path):
    from bl_ext.mh_test_repo.metahandles.core import models

    obj = mhtest.chair()
    generate(obj, "testcat")
    assert record(obj)["model"] == {"name": "testcat", "path": "", "relative": "", "sha256": sha(shipped)}
    assert str(models.MODELS_DIR) not in obj["_metahandles"]["record"]


def test_an_old_record_with_another_machines_path_works(ext, shipped, tmp_path):
    """Format 1 stored the absolute path inside the extension folder of whoever generated."""
    obj = mhtest.chair()
    mhtest.chair("target", leg=0.7)
    generate(obj, "testcat")
    rec = record(obj)
    del rec["model"], rec["presets"]
    rec["format"] = 1
    rec["model_path"] = "/home/someone/.config/blender/4.5/extensions/user_default/metahandles/models/testcat.safetensors"
    obj["_metahandles"]["record"] = json.dumps(rec)
    path = tmp_path / "old.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False)
    every_operator_works(bpy.data.objects["chair"], tmp_path)


def test_a_users_model_travels_with_the_blend(ext, model_file, tmp_path):
    """Model beside the .blend, both moved to another folder (another machine): found again."""
    a = tmp_path / "a"
    a.mkdir()
    mine = a / "mine.safetensors"
    shutil.copy(model_file, mine)
    bpy.ops.wm.save_as_mainfile(filepath=str(a / "scene.blend"))
    obj = mhtest.chair()
    mhtest.chair("target", leg=0.7)
    generate(obj, mine)
    assert record(obj)["model"] == {"name": "", "path": str(mine), "relative": "//mine.safetensors", "sha256": sha(mine)}
    bpy.ops.wm.save_mainfile()
    b = tmp_path / "b"
    shutil.copytree(a, b)
    shutil.rmtree(a)
    bpy.ops.wm.open_mainfile(filepath=str(b / "scene.blend"), load_ui=False)
    every_operator_works(bpy.data.objects["chair"], tmp_path)


def test_a_missing_model_is_named_and_the_sliders_still_work(ext, model_file, tmp_path):
    import metahandles

    mine = tmp_path / "mine.safetensors"
    shutil.copy(model_file, mine)
    obj = mhtest.chair()
    V = mhtest.positions(obj.data)
    mhtest.chair("target", leg=0.7)
    generate(obj, mine)
    ref = mhtest.Reference(mine, V, mhtest.triangles(obj.data))
    mine.unlink()
    mhtest.activate(obj)
    with pytest.raises(RuntimeError, match=r"the model file .*mine.safetensors \(sha256 [0-9a-f]{12}\) these meta-handles "
                                           r"were made with is not on this machine; available models: chair, table\. "
                                           r"The sliders still drive the mesh"):
        bpy.ops.metahandles.fit_target(target="target")
    i, p = mhtest.handle_props(obj)[4]
    hi = obj.id_properties_ui(p).as_dict()["soft_max"]
    mhtest.set_props(obj, {p: hi})
    assert np.abs(mhtest.evaluated(obj) - expected(ref, {i: hi})).max() < tol(V)
    for op in ["randomize", "reset", "keyframe"]:
        assert getattr(bpy.ops.metahandles, op)() == {"FINISHED"}
    # a different file at that path is not taken for the model
    metahandles.init_model(seed=9).save(mine)
    with pytest.raises(RuntimeError, match="these meta-handles were made with has changed"):
        bpy.ops.metahandles.fit_target(target="target")
