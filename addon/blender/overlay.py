"""Viewport overlay: the control points of the active object and the arrows of its active
meta-handle (each control point's offset at the top of the plausible range). gpu drawing does
not exist in background mode, so nothing is registered there."""
import bpy
import numpy as np

from . import rigging, store

_handle = None


def _draw():
    import gpu
    from gpu_extras.batch import batch_for_shader

    obj = bpy.context.active_object
    if obj is None or obj.type != "MESH" or not store.has(obj):
        return
    rec = store.read(obj)
    if rigging.problem(obj, rec, full=False):
        return
    m = np.array(obj.matrix_world)
    to_world = lambda p: p @ m[:3, :3].T + m[:3, 3]
    c0 = rec["control_local"]
    shader = gpu.shader.from_builtin("UNIFORM_COLOR")
    gpu.state.point_size_set(6.0)
    gpu.state.depth_test_set("NONE")
    shader.bind()
    shader.uniform_float("color", (1.0, 0.6, 0.1, 1.0))
    batch_for_shader(shader, "POINTS", {"pos": to_world(c0).tolist()}).draw(shader)
    i = bpy.context.scene.metahandles.active_handle
    if i < len(rec["handles"]):
        tip = c0 + rec["handles"][i]["soft"][1] * rec["handle_vectors"][i]
        lines = np.stack([to_world(c0), to_world(tip)], axis=1).reshape(-1, 3)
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
