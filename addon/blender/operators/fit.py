"""Fit to Target: the sliders that bring the active object closest to another mesh."""
import bpy
from bpy.props import BoolProperty, EnumProperty, StringProperty

from ...core import frames, models, pipeline
from .. import animation, api, meshdata, store
from ..properties import UP_ITEMS
from ..rigging import UserError
from .base import Operator, analysis_of, blend_dir, category_warning, keyed_note, mesh_object, source_positions


class METAHANDLES_OT_fit_target(Operator):
    """Set the sliders so the active object matches a target mesh (DeformNet)"""

    bl_idname = "metahandles.fit_target"
    bl_label = "Fit to Target"
    target: StringProperty(name="Target", description="Target object name; empty: the panel's target")
    target_up_axis: EnumProperty(name="Target up", items=[("SAME", "Same", "As the source's Up and Front")] + UP_ITEMS,
                                 description="The target's up axis in world coordinates")
    keyframe: BoolProperty(name="Keyframe", default=False, description="Keyframe the fitted values at the current frame")

    def run(self, context):
        obj = context.active_object
        rec = api.record(obj)
        name = self.target or (context.scene.metahandles.fit_target.name if context.scene.metahandles.fit_target else "")
        target = bpy.data.objects.get(name) if name else None
        if target is None:
            raise UserError("no target: pick a target mesh object")
        if target == obj:
            raise UserError("the target must be another object than the source")
        mesh_object(target)
        model = models.MODELS.load(models.locate(rec["model"], blend_dir()))
        same = self.target_up_axis == "SAME"
        up = rec["up_axis"] if same else self.target_up_axis
        front = rec.get("front_axis", frames.AUTO) if same else frames.AUTO
        if up not in frames.AXIS_CHOICES:
            raise UserError(f"unknown up axis {up!r}")
        tpos = store.positions(target.data)
        if target.data.shape_keys is not None:
            tpos = source_positions(target)
        ttris = meshdata.triangles(target.data)
        rotation, target_frame = frames.choose(tpos, ttris, target.matrix_world, up, front, model)
        points = pipeline.target_points(tpos, ttris, up=rotation, points=int(model.metadata["points"]), seed=rec["seed"])
        infos = [models.HandleInfo(h["index"], h["name"], h["prop"]) for h in rec["handles"]]
        coeffs, distances = pipeline.fit(model, analysis_of(obj, rec, model), infos, points)
        frame = context.scene.frame_current
        keyed = api.set_vector(obj, coeffs, rec=rec)
        if self.keyframe:
            for h in rec["handles"]:
                obj.keyframe_insert(animation.prop_path(h["prop"]), frame=frame, group=animation.GROUP)
        warning = category_warning(target, target_frame, model)
        if warning:
            self.report({"WARNING"}, warning)
        how = f": distance {distances[0]:.3g} \u2192 {distances[1]:.3g}" if distances else ""
        note = f"; keyed at frame {frame}" if self.keyframe else keyed_note(keyed, frame)
        return f"fitted '{obj.name}' to '{target.name}'{how}; target frame {target_frame['description']}{note}"


classes = (METAHANDLES_OT_fit_target,)
