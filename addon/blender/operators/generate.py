"""Generate: the rig of the active mesh (Basis, one shape key and one slider per meta-handle)."""
import bpy
from bpy.props import BoolProperty, IntProperty, StringProperty

from ...core import frames, models, pipeline
from .. import meshdata, rigging, store
from ..properties import GenerateOptions
from ..rigging import UserError
from .base import (
    Operator,
    Progress,
    category_warning,
    mesh_object,
    model_path,
    model_reference,
    selection_problem,
    source_positions,
)


class METAHANDLES_OT_generate(GenerateOptions, Operator):
    """Compute meta-handles for the active mesh: a Basis, one shape key and one slider per
    meta-handle. Generating again replaces them"""

    bl_idname = "metahandles.generate"
    bl_label = "Generate"
    model: StringProperty(name="Model", description="A shipped model's name (chair) or a model file path; empty: the first shipped model")
    control_points: IntProperty(name="Control points", default=0, min=0, max=100000,
                                description="Control points placed automatically: the model's own count (0: that count)")
    global_handles: BoolProperty(name="Size sliders", default=False,
                                 description="Three more sliders: wider, deeper and taller (feet stay on the floor)")
    seed: IntProperty(name="Seed", default=0, min=0, description="Seed of the surface sample")

    def run(self, context):
        obj = mesh_object(context.active_object)
        mesh = obj.data
        if mesh.shape_keys is not None and not store.has(obj):
            raise UserError(f"'{obj.name}' already has shape keys of its own: apply or remove them first")
        path = model_path(self.model)
        needed = models.control_point_count(path)
        if self.control_points not in (0, needed):
            raise UserError(f"this model works with {needed} control points, not {self.control_points}")
        control = None
        if self.use_selected:
            why = selection_problem(mesh, needed)
            if why:
                raise UserError(f"{why}: the model works with exactly {needed} control points")
            control = meshdata.selected_vertices(mesh)
        if len(mesh.vertices) < needed:
            raise UserError(f"'{obj.name}' has {len(mesh.vertices)} vertices, fewer than the {needed} control points")
        model = models.MODELS.load(path)
        ref = model_reference(path)
        names, presets = _kept(obj, ref)
        positions, tris = source_positions(obj), meshdata.triangles(mesh)
        rotation, frame = frames.choose(positions, tris, obj.matrix_world, self.up_axis, self.front_axis, model)
        warning = category_warning(obj, frame, model)
        progress = Progress(context.window_manager, f"Generate '{obj.name}' ({len(mesh.vertices)} vertices)")
        done = ""
        try:
            analysis = pipeline.analyze(positions, tris, up=rotation,
                                        count=needed, control_vertices=control, resolution=self.resolution or None,
                                        points=int(model.metadata["points"]), seed=self.seed,
                                        mirror_pairs=getattr(model, "mirror_pairs", False), progress=progress)
            result = pipeline.meta_handles(model, analysis, progress, rigid_parts=self.rigid_parts,
                                           global_handles=self.global_handles)
            result.handles = [models.HandleInfo(h.index, names[h.index], models.property_name(h.index, names[h.index]))
                              if h.index in names else h for h in result.handles]
            progress(0.92, "writing shape keys and sliders")
            if obj.mode != "OBJECT":
                bpy.ops.object.mode_set(mode="OBJECT")
            rec = {"model": ref, "category": str(model.metadata.get("category", "")),
                   "up_axis": self.up_axis, "front_axis": self.front_axis, "rotation": rotation.tolist(),
                   "frame": frame["description"], "category_warning": warning,
                   "resolution": self.resolution, "rigid_parts": self.rigid_parts,
                   "global_handles": self.global_handles, "seed": self.seed,
                   "control_vertices": result.control_vertices.tolist(), "last_seed": None, "presets": presets}
            rigging.install(obj, result, rec)
            done = "done"
        finally:
            progress.end(done)
        if warning:
            self.report({"WARNING"}, warning)
        return f"{len(result.handles)} meta-handles on '{obj.name}' ({path.name}), frame {frame['description']}"


def _kept(obj, ref) -> tuple[dict, dict]:
    """Display names (by model index) and presets of the rig Generate replaces, when it was made
    with the same model file: generating again after an edit keeps the artist's work."""
    if not store.has(obj):
        return {}, {}
    try:
        old = store.read(obj)
    except store.BadRecord:
        return {}, {}
    if old["model"].get("sha256") != ref["sha256"]:
        return {}, {}
    return {h["index"]: h["name"] for h in old["handles"]}, old.get("presets", {})


classes = (METAHANDLES_OT_generate,)
