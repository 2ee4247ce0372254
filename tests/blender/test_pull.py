"""Pull in Blender: api.pull moves the sliders (learned and size) so a vertex reaches a world
position, inside the hard limits, with pins held, the floor kept and animated sliders keyed; the
Pull tool's state machine, driven by synthetic events and rays, keeps or restores the values."""
import bpy
import numpy as np
import pytest
from mathutils import Matrix

from . import mhtest
from .test_generate import generate

SHIPPED_CHAIR = mhtest.ROOT / "addon" / "models" / "chair.safetensors"


@pytest.fixture
def chair(ext):
    """The test chair rigged by the shipped chair model with size sliders, then moved, turned
    about Z and scaled in the world."""
    obj = mhtest.chair()
    generate(obj, SHIPPED_CHAIR, global_handles=True, up_axis="Z", front_axis="-Y")
    obj.matrix_world = Matrix.Translation((1.0, -2.0, 0.5)) @ Matrix.Rotation(0.6, 4, "Z") @ Matrix.Scale(1.5, 4)
    bpy.context.view_layer.update()
    return obj


def world(obj, local):
    m = np.array(obj.matrix_world)
    return np.asarray(local) @ m[:3, :3].T + m[:3, 3]


def world_positions(obj):
    return world(obj, mhtest.evaluated(obj))


def diagonal(points):
    return float(np.linalg.norm(np.ptp(points, axis=0)))


def hard_limits(obj, rec):
    return np.array([h["hard"] for h in rec["handles"]])


def floor_keeping(pr, now, seed):
    """Values in the plausible ranges, away from `now`, that leave the floor contacts' mean
    height where it is (a seeded change projected off what moves it): reachable with the floor
    kept."""
    rng = np.random.default_rng(seed)
    lifts = pr.offsets[:, pr.start["floor_vertices"], 2].T
    width = pr.ranges[:, 1] - pr.ranges[:, 0]
    # in units of each range's width, so no slider's share of the change dwarfs the others'
    change = rng.uniform(-1, 1, len(width))
    if len(lifts):
        mean = lifts.mean(axis=0) * width  # how each slider moves the floor's mean height
        change -= mean * (mean @ change) / (mean @ mean)
    change *= width
    for scale in 0.5 ** np.arange(12):
        truth = now + scale * change
        if np.all((pr.ranges[:, 0] <= truth) & (truth <= pr.ranges[:, 1])):
            return truth
    raise AssertionError("no change keeps the floor")


def middle_setting(ext, obj, seed):
    """A random setting of every slider, in the middle half of its plausible range."""
    rig = ext.blender.api.rig(obj)
    u = np.random.default_rng(seed).random(len(rig))
    now = rig.ranges[:, 0] + (0.25 + 0.5 * u) * (rig.ranges[:, 1] - rig.ranges[:, 0])
    ext.blender.api.set_vector(obj, now)
    return now


@pytest.mark.parametrize("seed", [0, 1])
def test_a_reachable_position_is_recovered_within_one_percent_of_the_diagonal(ext, chair, seed):
    api = ext.blender.api
    rec = api.record(chair)
    assert len(rec["handles"]) > 3 and rec["handles"][-1]["name"] == "taller"  # learned + size sliders
    now = middle_setting(ext, chair, seed)
    pr = api.pull_rig(chair)
    truth = floor_keeping(pr, now, seed)
    rig = api.rig(chair)
    top = int(np.argmax(rig.deform(truth)[:, 2]))  # the top of the back
    target = world(chair, rig.deform(truth)[top])
    before = world_positions(chair)
    size = diagonal(before)
    assert np.linalg.norm(target - before[top]) > 0.02 * size, "a real move"
    out = api.pull(chair, {top: target})
    after = world_positions(chair)
    assert np.linalg.norm(after[top] - target) < 0.01 * size
    assert out.distances[top] == pytest.approx(np.linalg.norm(after[top] - target), rel=1e-3, abs=1e-6)
    values = api.value_vector(chair)
    assert list(out) == [h["prop"] for h in rec["handles"]]
    assert list(out.values()) == pytest.approx(list(values), abs=1e-12)
    lim = hard_limits(chair, rec)
    assert np.all((lim[:, 0] <= values) & (values <= lim[:, 1]))
    assert out.past_soft == []
    # the feet stay on the floor: the lowest point, and the mean height of the bottom 1 %
    feet = before[:, 2] <= before[:, 2].min() + 0.01 * np.ptp(before[:, 2])
    assert abs(after[:, 2].min() - before[:, 2].min()) < 1e-3 * size
    assert abs(after[feet, 2].mean() - before[feet, 2].mean()) < 1e-3 * size


def test_pinned_vertices_stay_while_another_is_dragged(ext, chair):
    api = ext.blender.api
    before = world_positions(chair)
    size = diagonal(before)
    top = int(np.argmax(before[:, 2]))
    local = mhtest.positions(chair.data)
    # the seat's front corners: the size sliders alone would lift them with the back
    pins = [int(np.argmin(np.linalg.norm(local - corner, axis=1))) for corner in ([-0.25, -0.25, 0.48],
                                                                                [0.25, -0.25, 0.48])]
    target = before[top] + [0.0, 0.0, 0.1 * size]
    free = api.pull(chair, {top: target}, key=False)
    unpinned = world_positions(chair)[pins]
    api.set_vector(chair, np.zeros(len(free)))
    out = api.pull(chair, {top: target}, pinned=pins)
    after = world_positions(chair)
    assert after[top, 2] - before[top, 2] > 0.02 * size, "the dragged vertex went up"
    held = np.linalg.norm(after[pins] - before[pins], axis=1).max()
    assert held < 0.005 * size
    assert held < 0.5 * np.linalg.norm(unpinned - before[pins], axis=1).max(), "pinning made a difference"
    assert set(out.distances) == {top}


def test_past_the_plausible_range_only_when_the_target_needs_it(ext, chair):
    api = ext.blender.api
    rec = api.record(chair)
    before = world_positions(chair)
    top = int(np.argmax(before[:, 2]))
    out = api.pull(chair, {top: before[top] + [0.0, 0.0, 5.0 * diagonal(before)]})
    values = api.value_vector(chair)
    lim = hard_limits(chair, rec)
    assert np.all((lim[:, 0] <= values) & (values <= lim[:, 1]))
    soft = np.array([h["soft"] for h in rec["handles"]])
    past = [h["prop"] for h, v, (lo, hi) in zip(rec["handles"], values, soft) if v < lo or v > hi]
    assert past and out.past_soft == past


def test_animated_sliders_are_keyed_at_the_current_frame(ext, chair):
    api = ext.blender.api
    scene = bpy.context.scene
    rec = api.record(chair)
    p, q = rec["handles"][0]["prop"], rec["handles"][-2]["prop"]  # a learned one and "taller"
    for prop in (p, q):
        chair.keyframe_insert(f'["{prop}"]', frame=1)
    scene.frame_set(5)
    before = world_positions(chair)
    top = int(np.argmax(before[:, 2]))
    out = api.pull(chair, {top: before[top] + [0.0, 0.0, 0.05 * diagonal(before)]})
    assert sorted(out.keyed) == sorted([p, q])
    anim = mhtest.animated(chair)
    assert set(anim) == {f'["{p}"]', f'["{q}"]'}
    assert [f for f, _ in anim[f'["{q}"]']] == [1.0, 5.0]
    assert anim[f'["{q}"]'][1][1] == pytest.approx(chair[q], rel=1e-6)
    pulled = api.value_vector(chair)
    scene.frame_set(6)
    scene.frame_set(5)
    assert api.value_vector(chair) == pytest.approx(pulled, rel=1e-6, abs=1e-9)
    api.pull(chair, {top: before[top]}, key=False)
    assert [f for f, _ in mhtest.animated(chair)[f'["{q}"]']] == [1.0, 5.0]
    assert mhtest.animated(chair)[f'["{q}"]'][1][1] == pytest.approx(pulled[-2], rel=1e-6)


def test_bad_targets_are_refused_and_change_nothing(ext, chair):
    api = ext.blender.api
    snap = mhtest.snapshot()
    n = len(chair.data.vertices)
    with pytest.raises(ValueError, match=f"no vertex {n}"):
        api.pull(chair, {n: (0.0, 0.0, 1.0)})
    with pytest.raises(ValueError, match="finite"):
        api.pull(chair, {0: (float("nan"), 0.0, 0.0)})
    with pytest.raises(ValueError, match="at least one"):
        api.pull(chair, {})
    assert mhtest.snapshot() == snap


def local_ray(chair, origin, direction):
    """A ray given in the chair's own coordinates, in the world."""
    m = np.array(chair.matrix_world)
    return world(chair, origin), m[:3, :3] @ np.asarray(direction, dtype=np.float64)


def back_ray(chair):
    """A level ray from the chair's own +X side through the middle of its back, as it is now."""
    basis = mhtest.positions(chair.data)
    back = (basis[:, 1] > 0.2) & (basis[:, 2] > 0.6)  # the back board's vertices
    middle = mhtest.evaluated(chair)[back].mean(axis=0)
    return local_ray(chair, middle + [3.0, 0.0, 0.0], [-1.0, 0.0, 0.0])


def raised(ray, lift):
    """The same ray, `lift` higher in the world: the mouse moved up."""
    return ray[0] + [0.0, 0.0, lift], ray[1]


def test_the_tool_cancels_back_to_everything_as_it_was(ext, chair):
    tool_type = ext.blender.pull.PullTool
    middle_setting(ext, chair, 3)
    bpy.context.view_layer.update()
    snap = mhtest.snapshot()
    tool = tool_type(chair)
    before = ext.blender.api.value_vector(chair)
    grab = back_ray(chair)
    assert tool.handle("LEFTMOUSE", "PRESS", ray=grab) == {"RUNNING_MODAL"}
    assert tool.dragged is not None
    assert tool.handle("MOUSEMOVE", "NOTHING", ray=raised(grab, 0.1)) == {"RUNNING_MODAL"}
    moved = ext.blender.api.value_vector(chair)
    assert np.abs(moved - before).max() > 1e-3, "the sliders followed the mouse"
    assert "moved most: " in tool.status()
    assert tool.handle("ESC", "PRESS") == {"CANCELLED"}
    bpy.context.view_layer.update()
    assert mhtest.snapshot() == snap
    tool = tool_type(chair)
    tool.handle("LEFTMOUSE", "PRESS", ray=grab)
    tool.handle("MOUSEMOVE", "NOTHING", ray=raised(grab, 0.1))
    assert tool.handle("RIGHTMOUSE", "PRESS") == {"CANCELLED"}
    bpy.context.view_layer.update()
    assert mhtest.snapshot() == snap


def test_the_tool_keeps_the_drag_on_release_with_pins_held(ext, chair):
    api = ext.blender.api
    rec = api.record(chair)
    prop = rec["handles"][0]["prop"]
    chair.keyframe_insert(f'["{prop}"]', frame=1)
    bpy.context.scene.frame_set(3)
    tool = ext.blender.pull.PullTool(chair)
    before = world_positions(chair)
    size = diagonal(before)
    # a click beside the chair does nothing; Shift+click on a front leg pins it
    assert tool.handle("LEFTMOUSE", "PRESS", ray=local_ray(chair, [3.0, 0.0, 5.0], [1.0, 0.0, 0.0])) \
        == {"RUNNING_MODAL"}
    assert tool.dragged is None and tool.pins == {}
    foot = local_ray(chair, [-3.0, -0.21, 0.1], [1.0, 0.0, 0.0])
    assert tool.handle("LEFTMOUSE", "PRESS", shift=True, ray=foot) == {"RUNNING_MODAL"}
    (pin,) = tool.pins
    assert "1 pinned" in tool.status()
    assert tool.handle("WHEELUPMOUSE", "PRESS") == {"PASS_THROUGH"}  # navigation goes on
    grab = back_ray(chair)
    tool.handle("LEFTMOUSE", "PRESS", ray=grab)
    grabbed = tool.dragged[0]
    tool.handle("MOUSEMOVE", "NOTHING", ray=raised(grab, 0.1 * size))
    assert tool.handle("LEFTMOUSE", "RELEASE") == {"FINISHED"}
    after = world_positions(chair)
    assert after[grabbed, 2] - before[grabbed, 2] > 0.02 * size
    assert np.linalg.norm(after[pin] - before[pin]) < 0.005 * size
    assert tool.keyed == [prop]
    assert [f for f, _ in mhtest.animated(chair)[f'["{prop}"]']] == [1.0, 3.0]
    assert tool.report().startswith("pulled: ") and "keyed 1 animated slider at frame 3" in tool.report()


def test_the_operator_is_registered_and_needs_a_3d_view(ext, chair):
    assert hasattr(bpy.types, "METAHANDLES_OT_pull")
    mhtest.activate(chair)
    assert not bpy.ops.metahandles.pull.poll()  # headless: no 3D View to drag in
