"""Viewport overlay: the control points of the active object and the arrows of its active
meta-handle (each control point's offset at the top of the plausible range). gpu drawing does
not exist in background mode, so nothing is registered there; what is drawn (`geometry`) is
plain arrays, testable anywhere."""
import bpy
import numpy as np

from . import rigging, store

_handle = None


def geometry(obj, active: int):
    """World-space control points (c, 3) and arrow segments (2c, 3) of handle `active`, or None
    when the object has no meta-handles that fit its mesh."""
    if obj is None or obj.type != "MESH" or not store.has(obj):
        return None
    try:
        rec = store.read(obj)
    except store.BadRecord:
        return None
    if rigging.problem(obj, rec, check="mesh"):
        return None
    m = np.array(obj.matrix_world)

    def to_world(p):
        return p @ m[:3, :3].T + m[:3, 3]

    c0 = rec["control_local"]
    lines = np.zeros((0, 3))
    if 0 <= active < len(rec["handles"]):
        tip = c0 + rec["handles"][active]["soft"][1] * rec["handle_vectors"][active]
        lines = np.stack([to_world(c0), to_world(tip)], axis=1).reshape(-1, 3)
    return to_world(c0), lines


def _draw():
    import gpu
    from gpu_extras.batch import batch_for_shader

    context = bpy.context
    geo = geometry(context.active_object, context.scene.metahandles.active_handle)
    if geo is None:
        return
    points, lines = geo
    shader = gpu.shader.from_builtin("UNIFORM_COLOR")
    gpu.state.point_size_set(6.0)
    gpu.state.depth_test_set("NONE")
    shader.bind()
    shader.uniform_float("color", (1.0, 0.6, 0.1, 1.0))
    batch_for_shader(shader, "POINTS", {"pos": points.tolist()}).draw(shader)
    if len(lines):
        shader.uniform_float("color", (0.2, 0.8, 1.0, 1.0))
        batch_for_shader(shader, "LINES", {"pos": lines.tolist()}).draw(shader)
    gpu.state.point_size_set(1.0)


def register():
    global _handle
    if bpy.app.background:
        return
    _handle = bpy.types.SpaceView3D.draw_handler_add(_draw, (), "WINDOW", "POST_VIEW")


def unregister():
    global _handle
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, "WINDOW")
        _handle = None
