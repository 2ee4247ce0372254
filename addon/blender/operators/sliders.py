"""Setting the sliders: reset, randomize, keyframe, copy to other objects, rename."""
import numpy as np
from bpy.props import EnumProperty, IntProperty, StringProperty

from ...core import models
from .. import animation, api, rigging, store
from ..rigging import UserError
from .base import Operator, handles_named, keyed_note


class METAHANDLES_OT_reset(Operator):
    """Set the meta-handles (or one) of the active object to 0, the undeformed mesh; a slider that
    holds something else than a number is made a slider again"""

    bl_idname = "metahandles.reset"
    bl_label = "Reset"
    handle: StringProperty(name="Handle", description="Handle name or property name; empty: all")

    def run(self, context):
        obj = context.active_object
        rec = api.record(obj, check="quick", values=False)
        hs = handles_named(rec, self.handle)
        why = rigging.bad_value(obj, {"handles": [h for h in rec["handles"] if h not in hs]})
        if why:
            raise UserError(why)
        for h in hs:
            if rigging.bad_value(obj, {"handles": [h]}):
                obj[h["prop"]] = 0.0
                rigging.slider(obj, h)
        vector = np.array([0.0 if h in hs else float(obj[h["prop"]]) for h in rec["handles"]])
        keyed = api.set_vector(obj, vector, rec=rec)
        what = "every meta-handle" if len(hs) == len(rec["handles"]) else f"'{hs[0]['name']}'"
        return f"reset {what}{keyed_note(keyed, context.scene.frame_current)}"


class METAHANDLES_OT_randomize(Operator):
    """Random values within the plausible ranges. The seed is shown and reusable"""

    bl_idname = "metahandles.randomize"
    bl_label = "Randomize"
    seed: IntProperty(name="Seed", default=-1, min=-1, description="-1: the panel's seed, which then advances by one")

    def run(self, context):
        from ...core.rig import random_values

        obj = context.active_object
        rec = api.record(obj, check="quick")
        settings = context.scene.metahandles
        seed = self.seed if self.seed >= 0 else settings.seed
        keyed = api.set_vector(obj, random_values([h["soft"] for h in rec["handles"]], seed)[0], rec=rec)
        store.update(obj, last_seed=seed)
        if self.seed < 0:
            settings.seed = seed + 1
        return f"randomized with seed {seed}{keyed_note(keyed, context.scene.frame_current)}"


class METAHANDLES_OT_keyframe(Operator):
    """Keyframe one meta-handle (or all) at the current frame"""

    bl_idname = "metahandles.keyframe"
    bl_label = "Keyframe"
    handle: StringProperty(name="Handle", description="Handle name or property name; empty: all")
    frame: IntProperty(name="Frame", default=-1, description="-1: the current frame")

    def run(self, context):
        obj = context.active_object
        rec = api.record(obj, check="quick")
        hs = handles_named(rec, self.handle)
        frame = context.scene.frame_current if self.frame < 0 else self.frame
        for h in hs:
            obj.keyframe_insert(animation.prop_path(h["prop"]), frame=frame, group=animation.GROUP)
        return f"keyframed {len(hs)} meta-handle(s) at frame {frame}"


class METAHANDLES_OT_copy_to_selected(Operator):
    """Copy the meta-handle values (or their animation) of the active object to the other selected
    objects with meta-handles; handles are matched by model index"""

    bl_idname = "metahandles.copy_to_selected"
    bl_label = "Copy to Selected"
    mode: EnumProperty(name="Copy", description="What to copy", items=[("VALUES", "Values", "The current values (clamped to each target's limits)"),
                                           ("ANIMATION", "Animation", "The keyframes (replacing the targets' own)")])

    def run(self, context):
        src = context.active_object
        srec = api.record(src, check="quick")
        targets = [o for o in context.selected_objects if o != src]
        if not targets:
            raise UserError("select the objects to copy to, and make the source active")
        trecs = [(t, api.record(t, check="quick")) for t in targets]  # all checked before anything changes
        keyed = []
        for t, trec in trecs:
            by_index = {h["index"]: j for j, h in enumerate(trec["handles"])}
            pairs = [(h, trec["handles"][by_index[h["index"]]]) for h in srec["handles"] if h["index"] in by_index]
            if self.mode == "VALUES":
                vector = api.value_vector(t, trec)
                for sh, th in pairs:
                    vector[by_index[th["index"]]] = float(src[sh["prop"]])
                keyed += api.set_vector(t, vector, rec=trec)
            else:
                _copy_animation(src, t, pairs)
        return f"copied {self.mode.lower()} to {len(targets)} object(s){keyed_note(keyed, context.scene.frame_current)}"


def _copy_animation(src, dst, pairs):
    curves = {fc.data_path: fc for fc in animation.fcurves(src)}
    for sh, th in pairs:
        fc = curves.get(animation.prop_path(sh["prop"]))
        path = animation.prop_path(th["prop"])
        for old in animation.fcurves(dst):
            if old.data_path == path:
                animation.remove_fcurve(dst, old)
        if fc is None:
            continue
        for kp in fc.keyframe_points:
            dst[th["prop"]] = kp.co[1]
            dst.keyframe_insert(path, frame=kp.co[0], group=animation.GROUP)
        new = next(c for c in animation.fcurves(dst) if c.data_path == path)
        for a, b in zip(fc.keyframe_points, new.keyframe_points):
            for attr in ("interpolation", "easing", "handle_left_type", "handle_right_type"):
                setattr(b, attr, getattr(a, attr))
            b.co, b.handle_left, b.handle_right = a.co, a.handle_left, a.handle_right
        new.extrapolation = fc.extrapolation
        new.update()


class METAHANDLES_OT_rename(Operator):
    """Give a meta-handle a display name of your own; its slider and shape key follow
    ("MHii name"), keeping their value, keyframes and driver"""

    bl_idname = "metahandles.rename"
    bl_label = "Rename"
    handle: StringProperty(name="Handle", description="Handle name or property name")
    name: StringProperty(name="Name", description="The new display name")

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self)

    def run(self, context):
        obj = context.active_object
        rec = api.record(obj, check="quick")
        if not self.handle:
            raise UserError("say which meta-handle to rename")
        (h,) = handles_named(rec, self.handle)
        name = self.name.strip()
        if not name:
            raise UserError("the new name is empty")
        prop = models.property_name(h["index"], name)
        if prop != h["prop"] and (prop in obj.keys() or prop in obj.data.shape_keys.key_blocks):
            raise UserError(f"'{obj.name}' already has a property or shape key named {prop!r}")
        old = h["prop"]
        rigging.rename(obj, h, name, prop)
        store.update(obj, handles=[dict(x, name=name, prop=prop) if x["prop"] == old else x for x in rec["handles"]])
        return f"renamed '{old}' to '{prop}'"


classes = (METAHANDLES_OT_reset, METAHANDLES_OT_randomize, METAHANDLES_OT_keyframe, METAHANDLES_OT_copy_to_selected, METAHANDLES_OT_rename,)
