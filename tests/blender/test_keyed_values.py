"""Nothing silently lost: when sliders are animated, Randomize, Reset, Fit, preset loading and
Copy to Selected key the new values at the current frame and say so, so a frame change keeps them."""
import bpy
import numpy as np
import pytest

from . import mhtest
from .test_animation import expected, rigged_chair
from .test_generate import tol


def values(obj):
    return {i: obj[p] for i, p in mhtest.handle_props(obj)}


def animate_two(obj):
    """Sliders 0 (keys at 1 and 10) and 1 (a key at 1) animated; the scene at frame 5."""
    scene = bpy.context.scene
    (_, p), (_, q) = mhtest.handle_props(obj)[:2]
    for frame, v in ((1, 0.001), (10, 0.002)):
        scene.frame_set(frame)
        obj[p] = v
        obj.keyframe_insert(f'["{p}"]', frame=frame)
    obj[q] = -0.001
    obj.keyframe_insert(f'["{q}"]', frame=1)
    scene.frame_set(5)
    return p, q


def prepare(op, obj, model_file):
    """Arguments of `op`, after whatever it needs (a preset, a target)."""
    if op == "preset_load":
        mhtest.activate(obj)
        assert bpy.ops.metahandles.randomize(seed=11) == {"FINISHED"}
        assert bpy.ops.metahandles.preset_save(name="wide") == {"FINISHED"}
        assert bpy.ops.metahandles.reset() == {"FINISHED"}
        return {"name": "wide"}
    if op == "fit_target":
        mhtest.chair("target", leg=0.7, back=0.3)
        return {"target": "target"}
    return {"seed": 3} if op == "randomize" else {}


@pytest.mark.parametrize("op", ["randomize", "reset", "preset_load", "fit_target"])
def test_new_values_survive_a_frame_change(ext, model_file, capfd, op):
    obj, ref = rigged_chair(model_file)
    kw = prepare(op, obj, model_file)
    p, q = animate_two(obj)
    before = values(obj)
    mhtest.activate(obj)
    msg = mhtest.report(capfd, op, **kw)
    assert msg.endswith("; keyed 2 animated sliders at frame 5"), msg
    new = values(obj)
    assert new[0] != before[0] and new[1] != before[1]
    bpy.context.scene.frame_set(6)
    bpy.context.scene.frame_set(5)
    got = values(obj)  # the animated ones too: keyed at 5 (F-curves hold float32)
    assert list(got.values()) == pytest.approx(list(new.values()), rel=1e-6, abs=1e-12)
    assert np.abs(mhtest.evaluated(obj) - expected(ref, new)).max() < tol(ref.V)
    anim = mhtest.animated(obj)
    assert set(anim) == {f'["{p}"]', f'["{q}"]'}  # only the animated sliders got keys
    assert [f for f, _ in anim[f'["{p}"]']] == [1.0, 5.0, 10.0] and [f for f, _ in anim[f'["{q}"]']] == [1.0, 5.0]
    assert anim[f'["{p}"]'][1][1] == pytest.approx(new[0], rel=1e-6)


def test_without_animation_nothing_is_keyed(ext, model_file, capfd):
    obj, _ = rigged_chair(model_file)
    assert mhtest.report(capfd, "randomize", seed=3) == "randomized with seed 3"
    assert mhtest.report(capfd, "reset") == "reset every meta-handle"
    assert mhtest.animated(obj) == {}


def test_copy_values_keys_the_targets_animated_sliders(ext, model_file, capfd):
    src, _ = rigged_chair(model_file, "src")
    dst, _ = rigged_chair(model_file, "dst", leg=0.6)
    p, _ = animate_two(dst)
    mhtest.activate(src)
    assert bpy.ops.metahandles.randomize(seed=5) == {"FINISHED"}
    mhtest.activate(src, dst)
    msg = mhtest.report(capfd, "copy_to_selected", mode="VALUES")
    assert msg == "copied values to 1 object(s); keyed 2 animated sliders at frame 5"
    bpy.context.scene.frame_set(6)
    bpy.context.scene.frame_set(5)
    assert dst[p] == pytest.approx(src[mhtest.handle_props(src)[0][1]], rel=1e-6)
