"""The Pull tool (``metahandles.pull``, a modal operator of the 3D View in Object Mode): click a
point of the mesh and drag it; the sliders follow as the mouse moves. Shift+click pins a point
(it holds where it is while another is dragged; Shift+click it again to free it). Release or
Enter keeps the values (one undo step; animated sliders keyed at the current frame); right-click
or Esc puts back the values from before. The header says which sliders moved most.

``PullTool`` is the state machine, driven by plain events (type, value, shift) and world-space
rays, so headless tests run it without a mouse; the operator only turns mouse positions into
rays and shows the header."""
import traceback

import bpy
import numpy as np

from ..core.pulling import PIN_WEIGHT, moved_most
from . import api
from .rigging import UserError


def _errors():
    """What the tool reports as the artist's problem (a bad record, a vertex not there, ...)."""
    import metahandles

    return (UserError, metahandles.MetahandlesError, ValueError, OSError, LookupError, MemoryError)


RUNNING, FINISHED, CANCELLED, PASS = {"RUNNING_MODAL"}, {"FINISHED"}, {"CANCELLED"}, {"PASS_THROUGH"}
CONFIRM_KEYS = {"RET", "NUMPAD_ENTER"}
CANCEL_KEYS = {"ESC", "RIGHTMOUSE"}


class PullTool:
    """One use of the Pull tool on `obj`, from its current values: pins, at most one drag, then
    finish (keep) or cancel (restore)."""

    def __init__(self, obj):
        if obj is not None and obj.type == "MESH" and obj.mode != "OBJECT":
            raise UserError("Pull works in Object Mode: leave Edit Mode first")
        self.rec = api.record(obj)
        self.name = obj.name
        self.before = api.value_vector(obj, self.rec)
        self.rig = api.pull_rig(obj, self.rec)
        self.names = [h["name"] for h in self.rec["handles"]]
        self.pins: dict[int, np.ndarray] = {}
        self.dragged = None  # (vertex, a point of the drag plane, its normal), world space
        self.values = self.before.copy()
        self.past_soft: list[str] = []
        self.keyed: list[str] = []

    def obj(self):
        return bpy.data.objects[self.name]  # by name: safe across undo steps

    def pick(self, origin, direction):
        """The vertex nearest to where the ray first meets the deformed mesh, or None."""
        obj = self.obj()
        inverse = obj.matrix_world.inverted()
        o = inverse @ _vector(origin)
        d = (inverse.to_3x3() @ _vector(direction)).normalized()
        hit, location, _, face = obj.ray_cast(o, d, depsgraph=bpy.context.evaluated_depsgraph_get())
        if not hit:
            return None
        corners = list(obj.data.polygons[face].vertices)
        at = np.array(obj.matrix_world @ location)
        world = self.rig.world_positions(self.values, corners)
        return corners[int(np.argmin(np.linalg.norm(world - at, axis=1)))]

    def handle(self, kind: str, value: str, shift: bool = False, ray=None):
        """One event: `kind` and `value` as Blender names them (LEFTMOUSE/PRESS, MOUSEMOVE, ESC,
        ...), `ray` (origin, direction) in world space under the mouse. Returns the modal
        operator's answer."""
        if kind in CANCEL_KEYS and value == "PRESS":
            self.cancel()
            return CANCELLED
        if kind in CONFIRM_KEYS and value == "PRESS":
            self.finish()
            return FINISHED
        if kind == "LEFTMOUSE" and value == "PRESS" and ray is not None:
            vertex = self.pick(*ray)
            if vertex is None:
                return RUNNING  # a click beside the mesh does nothing (and does not select)
            if shift:
                self.toggle_pin(vertex)
            else:
                point = self.rig.world_positions(self.values, [vertex])[0]
                self.dragged = (vertex, point, np.asarray(ray[1], dtype=np.float64))
            return RUNNING
        if kind == "MOUSEMOVE" and self.dragged is not None and ray is not None:
            self.drag_to(*ray)
            return RUNNING
        if kind == "LEFTMOUSE" and value == "RELEASE" and self.dragged is not None:
            self.finish()
            return FINISHED
        return PASS  # navigation and the rest

    def toggle_pin(self, vertex: int):
        if vertex in self.pins:
            del self.pins[vertex]
        else:
            self.pins[vertex] = self.rig.world_positions(self.values, [vertex])[0]

    def drag_to(self, origin, direction):
        """Move the dragged vertex to where the ray meets the plane through its grab point facing
        the view, and set the sliders (not keyed until the drag is kept)."""
        vertex, point, normal = self.dragged
        o, d = np.asarray(origin, dtype=np.float64), np.asarray(direction, dtype=np.float64)
        along = float(d @ normal)
        if abs(along) < 1e-12:
            return  # a ray parallel to the plane: the mouse left the view's plane of drag
        target = o + d * (float((point - o) @ normal) / along)
        targets = {v: p for v, p in self.pins.items() if v != vertex}
        targets[vertex] = target
        result = self.rig.solve(targets, {v: PIN_WEIGHT for v in targets if v != vertex})
        self.values = np.asarray(result["values"], dtype=np.float64)
        self.past_soft = [n for n, past in zip(self.names, result["past_soft"]) if past]
        api.set_vector(self.obj(), self.values, rec=self.rec, key=False)

    def finish(self):
        self.keyed = api.set_vector(self.obj(), self.values, rec=self.rec)

    def cancel(self):
        api.set_vector(self.obj(), self.before, rec=self.rec, key=False)
        self.values = self.before.copy()

    def status(self) -> str:
        """The header: what to do, and the sliders that moved most."""
        pins = f"{len(self.pins)} pinned" if self.pins else "Shift+click pins a point"
        text = f"Pull: drag a point of the mesh ({pins}); Enter or release keeps, Esc or right-click cancels"
        moved = moved_most(self.names, self.before, self.values, self.rig.ranges)
        if moved:
            text += " | moved most: " + ", ".join(f"{n} {c:+.3g}" for n, c in moved)
        if self.past_soft:
            text += " | past the plausible range: " + ", ".join(self.past_soft)
        return text

    def report(self) -> str:
        moved = moved_most(self.names, self.before, self.values, self.rig.ranges)
        text = "pulled: " + (", ".join(f"{n} {c:+.3g}" for n, c in moved) if moved else "no slider moved")
        if self.past_soft:
            text += f"; past the plausible range: {', '.join(self.past_soft)}"
        if self.keyed:
            text += (f"; keyed {len(self.keyed)} animated slider{'s' if len(self.keyed) != 1 else ''} at frame "
                     f"{bpy.context.scene.frame_current}")
        return text


def _vector(v):
    from mathutils import Vector

    return Vector(tuple(float(x) for x in v))


def mouse_ray(context, event):
    """The world-space ray under the mouse in the 3D View's region, or None outside it."""
    from bpy_extras import view3d_utils

    region, rv3d = context.region, context.region_data
    if region is None or rv3d is None:
        return None
    coord = (event.mouse_region_x, event.mouse_region_y)
    origin = view3d_utils.region_2d_to_origin_3d(region, rv3d, coord)
    direction = view3d_utils.region_2d_to_vector_3d(region, rv3d, coord)
    return np.array(origin), np.array(direction)


class METAHANDLES_OT_pull(bpy.types.Operator):
    """Drag a point of the mesh and the sliders follow, inside their plausible ranges where they
    can (Shift+click pins a point; Enter or release keeps, Esc or right-click cancels)"""

    bl_idname = "metahandles.pull"
    bl_label = "Pull"
    bl_options = {"REGISTER", "UNDO", "BLOCKING"}

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        area = context.area
        return obj is not None and obj.type == "MESH" and obj.mode == "OBJECT" and area is not None \
            and area.type == "VIEW_3D"

    def invoke(self, context, event):
        try:
            self.tool = PullTool(context.active_object)
        except _errors() as e:
            self.report({"ERROR"}, str(e))
            return CANCELLED
        context.window_manager.modal_handler_add(self)
        context.area.header_text_set(self.tool.status())
        return RUNNING

    def modal(self, context, event):
        try:
            answer = self.tool.handle(event.type, event.value, event.shift, mouse_ray(context, event))
        except _errors() as e:
            self.tool.cancel()
            self.report({"ERROR"}, str(e))
            answer = CANCELLED
        except Exception as e:  # a bug of ours: the values go back, the artist gets a message
            traceback.print_exc()
            self.tool.cancel()
            self.report({"ERROR"}, f"unexpected {type(e).__name__} in Pull: {e} (details in the console)")
            answer = CANCELLED
        if answer in (FINISHED, CANCELLED):
            context.area.header_text_set(None)
            if answer == FINISHED:
                self.report({"INFO"}, self.tool.report())
        else:
            context.area.header_text_set(self.tool.status())
        return answer


classes = (METAHANDLES_OT_pull,)
_keymaps = []


def register():
    """The shortcut, Shift+Alt+P in Object Mode (no keymap in background mode)."""
    kc = bpy.context.window_manager.keyconfigs.addon
    if kc is None:
        return
    km = kc.keymaps.new(name="Object Mode", space_type="EMPTY")
    _keymaps.append((km, km.keymap_items.new(METAHANDLES_OT_pull.bl_idname, "P", "PRESS", shift=True, alt=True)))


def unregister():
    for km, kmi in _keymaps:
        km.keymap_items.remove(kmi)
    _keymaps.clear()
