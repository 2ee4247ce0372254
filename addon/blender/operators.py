"""The operators (``bpy.ops.metahandles.*``), acting on the active object. Each one checks and
computes everything first and writes Blender data only once nothing can fail any more: a failing
operator reports why and changes nothing. All of them support undo."""
import json
import math
from pathlib import Path

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from ..core import frames, models, pipeline
from . import animation, api, meshdata, rigging, store
from .rigging import UserError

UP_ITEMS = [(a, a, f"The mesh's {a} axis points up") for a in frames.UP_AXES]


def _errors():
    import metahandles

    return (UserError, metahandles.MetahandlesError, ValueError, OSError, KeyError)


class _Operator(bpy.types.Operator):
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            message = self.run(context)
        except _errors() as e:
            self.report({"ERROR"}, _text(e))
            return {"CANCELLED"}
        if message:
            self.report({"INFO"}, message)
        return {"FINISHED"}


def _text(e) -> str:
    return e.args[0] if isinstance(e, KeyError) and e.args else str(e)


def mesh_object(obj):
    if obj is None:
        raise UserError("no active object: select a mesh object")
    if obj.type != "MESH":
        raise UserError(f"'{obj.name}' is a {obj.type.lower()}, not a mesh: meta-handles need a mesh")
    if obj.mode == "EDIT":
        obj.update_from_editmode()
    if len(obj.data.vertices) == 0 or len(obj.data.polygons) == 0:
        raise UserError(f"'{obj.name}' has an empty mesh (no faces)")
    return obj


def model_path(choice: str) -> Path:
    if choice == "":
        found = models.bundled()
        if not found:
            raise UserError(f"no bundled model in {models.MODELS_DIR}: choose a model file")
        return found[0][1]
    for cat, path in models.bundled():
        if choice == cat:
            return path
    path = Path(bpy.path.abspath(choice))
    if not path.is_file():
        raise UserError(f"model file not found: {path}")
    return path


def source_positions(obj) -> np.ndarray:
    """The undeformed mesh: its Basis when it has shape keys."""
    key = obj.data.shape_keys
    if key is not None and rigging.BASIS in key.key_blocks:
        return store.key_positions(key.key_blocks[rigging.BASIS])
    return store.positions(obj.data)


class _Progress:
    def __init__(self, wm):
        self.wm = wm
        wm.progress_begin(0, 100)

    def __call__(self, fraction, what):
        self.wm.progress_update(int(100 * fraction))

    def end(self):
        self.wm.progress_end()


class METAHANDLES_OT_generate(_Operator):
    """Compute meta-handles for the active mesh: a Basis, one shape key and one slider per
    meta-handle. Generating again replaces them"""

    bl_idname = "metahandles.generate"
    bl_label = "Generate"
    model: StringProperty(name="Model", description="A bundled model's category (chair) or a model file path; empty: the first bundled model")
    control_points: IntProperty(name="Control points", default=50, min=4, max=1000,
                                description="Control points placed automatically (the model's own count)")
    use_selected: BoolProperty(name="Selected vertices", default=False, description="Control points at the vertices selected in Edit Mode")
    resolution: IntProperty(name="Resolution", default=0, min=0, max=256, description="Lattice resolution (0: default)")
    up_axis: EnumProperty(name="Up", items=UP_ITEMS, default="Z", description="The mesh's up axis (models expect Z)")
    seed: IntProperty(name="Seed", default=0, min=0, description="Seed of the surface sample")

    def run(self, context):
        obj = mesh_object(context.active_object)
        mesh = obj.data
        if mesh.shape_keys is not None and not store.has(obj):
            raise UserError(f"'{obj.name}' already has shape keys of its own: apply or remove them first")
        control = meshdata.selected_vertices(mesh) if self.use_selected else None
        if control is not None and len(control) == 0:
            raise UserError("no vertices selected: select control vertices in Edit Mode, or turn off Selected vertices")
        count = len(control) if control is not None else self.control_points
        if len(mesh.vertices) < count:
            raise UserError(f"'{obj.name}' has {len(mesh.vertices)} vertices, fewer than the {count} control points")
        path = model_path(self.model)
        model = models.MODELS.load(path)
        progress = _Progress(context.window_manager)
        try:
            analysis = pipeline.analyze(source_positions(obj), meshdata.triangles(mesh), up=self.up_axis,
                                        count=count, control_vertices=control, resolution=self.resolution or None,
                                        points=int(model.metadata["points"]), seed=self.seed,
                                        mirror_pairs=getattr(model, "mirror_pairs", False), progress=progress)
            result = pipeline.meta_handles(model, analysis, progress)
            if obj.mode != "OBJECT":
                bpy.ops.object.mode_set(mode="OBJECT")
            rec = {"model_path": str(path), "category": str(model.metadata.get("category", "")),
                   "up_axis": self.up_axis, "resolution": self.resolution, "seed": self.seed,
                   "control_vertices": result.control_vertices.tolist(), "last_seed": None}
            rigging.install(obj, result, rec)
        finally:
            progress.end()
        return f"{len(result.handles)} meta-handles on '{obj.name}' ({path.name})"


class METAHANDLES_OT_reset(_Operator):
    """Set every meta-handle of the active object to 0 (the undeformed mesh)"""

    bl_idname = "metahandles.reset"
    bl_label = "Reset"

    def run(self, context):
        obj = context.active_object
        r = api.rig(obj)
        api.set_vector(obj, np.zeros(len(r)))


class METAHANDLES_OT_randomize(_Operator):
    """Random values within the plausible ranges. The seed is shown and reusable"""

    bl_idname = "metahandles.randomize"
    bl_label = "Randomize"
    seed: IntProperty(name="Seed", default=-1, min=-1, description="-1: the panel's seed, which then advances by one")

    def run(self, context):
        obj = context.active_object
        r = api.rig(obj)
        settings = context.scene.metahandles
        seed = self.seed if self.seed >= 0 else settings.seed
        api.set_vector(obj, r.random_values(seed)[0])
        store.update(obj, last_seed=seed)
        if self.seed < 0:
            settings.seed = seed + 1
        return f"randomized with seed {seed}"


def _handle(rec, key: str) -> list[dict]:
    if key == "":
        return rec["handles"]
    for h in rec["handles"]:
        if key in (h["name"], h["prop"]) or key == str(h["index"]):
            return [h]
    raise UserError(f"no meta-handle named {key!r}; names: {', '.join(h['name'] for h in rec['handles'])}")


class METAHANDLES_OT_keyframe(_Operator):
    """Keyframe one meta-handle (or all) at the current frame"""

    bl_idname = "metahandles.keyframe"
    bl_label = "Keyframe"
    handle: StringProperty(name="Handle", description="Handle name or property name; empty: all")
    frame: IntProperty(name="Frame", default=-1, description="-1: the current frame")

    def run(self, context):
        obj = context.active_object
        rec = api.record(obj)
        hs = _handle(rec, self.handle)
        frame = context.scene.frame_current if self.frame < 0 else self.frame
        for h in hs:
            obj.keyframe_insert(animation.prop_path(h["prop"]), frame=frame, group="Meta-Handles")
        return f"keyframed {len(hs)} meta-handle(s) at frame {frame}"


class METAHANDLES_OT_copy_to_selected(_Operator):
    """Copy the meta-handle values (or their animation) of the active object to the other selected
    objects with meta-handles; handles are matched by model index"""

    bl_idname = "metahandles.copy_to_selected"
    bl_label = "Copy to Selected"
    mode: EnumProperty(name="Copy", description="What to copy", items=[("VALUES", "Values", "The current values (clamped to each target's limits)"),
                                           ("ANIMATION", "Animation", "The keyframes (replacing the targets' own)")])

    def run(self, context):
        src = context.active_object
        srec = api.record(src)
        targets = [o for o in context.selected_objects if o != src]
        if not targets:
            raise UserError("select the objects to copy to, and make the source active")
        trecs = [(t, api.record(t)) for t in targets]  # all checked before anything changes
        for t, trec in trecs:
            by_index = {h["index"]: h for h in trec["handles"]}
            pairs = [(h, by_index[h["index"]]) for h in srec["handles"] if h["index"] in by_index]
            if self.mode == "VALUES":
                for sh, th in pairs:
                    lo, hi = th["hard"]
                    t[th["prop"]] = min(max(float(src[sh["prop"]]), lo), hi)
                t.update_tag()
            else:
                _copy_animation(src, t, pairs)
        return f"copied {self.mode.lower()} to {len(targets)} object(s)"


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
            dst.keyframe_insert(path, frame=kp.co[0], group="Meta-Handles")
        new = next(c for c in animation.fcurves(dst) if c.data_path == path)
        for a, b in zip(fc.keyframe_points, new.keyframe_points):
            for attr in ("interpolation", "easing", "handle_left_type", "handle_right_type"):
                setattr(b, attr, getattr(a, attr))
            b.co, b.handle_left, b.handle_right = a.co, a.handle_left, a.handle_right
        new.extrapolation = fc.extrapolation
        new.update()


def _analysis(obj, rec, model):
    return pipeline.analyze(source_positions(obj), meshdata.triangles(obj.data), up=rec["up_axis"],
                            control_vertices=rec["control_vertices"], resolution=rec["resolution"] or None,
                            points=int(model.metadata["points"]), seed=rec["seed"])


class METAHANDLES_OT_fit_target(_Operator):
    """Set the sliders so the active object matches a target mesh (DeformNet)"""

    bl_idname = "metahandles.fit_target"
    bl_label = "Fit to Target"
    target: StringProperty(name="Target", description="Target object name; empty: the panel's target")
    target_up_axis: EnumProperty(name="Target up", items=[("SAME", "Same", "As the source")] + UP_ITEMS,
                                 description="The target's up axis in its local frame")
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
        model = models.MODELS.load(rec["model_path"])
        up = rec["up_axis"] if self.target_up_axis == "SAME" else self.target_up_axis
        tpos = store.positions(target.data)
        if target.data.shape_keys is not None:
            tpos = source_positions(target)
        points = pipeline.target_points(tpos, meshdata.triangles(target.data), up=up,
                                        points=int(model.metadata["points"]), seed=rec["seed"])
        infos = [models.HandleInfo(h["index"], h["name"], h["prop"]) for h in rec["handles"]]
        coeffs = pipeline.fit(model, _analysis(obj, rec, model), infos, points)
        api.set_vector(obj, coeffs)
        if self.keyframe:
            for h in rec["handles"]:
                obj.keyframe_insert(animation.prop_path(h["prop"]), frame=context.scene.frame_current, group="Meta-Handles")
        return f"fitted '{obj.name}' to '{target.name}'"


class METAHANDLES_OT_variants(_Operator):
    """Random variants from a seed: new objects in a collection laid out in a grid, or mesh files
    written without touching the scene"""

    bl_idname = "metahandles.variants"
    bl_label = "Variants"
    count: IntProperty(name="Count", default=9, min=1, max=10000, description="Number of variants")
    seed: IntProperty(name="Seed", default=0, min=0, description="The same seed gives the same variants")
    mode: EnumProperty(name="Output", description="Objects in the scene or files", items=[("OBJECTS", "Objects", "New objects in their own collection, in a grid"),
                                             ("FILES", "Files", "Mesh files; the scene is not touched")])
    format: EnumProperty(name="Format", description="File format of Files output", items=[("GLB", "glTF (.glb)", "Binary glTF 2.0"), ("OBJ", "OBJ", "Wavefront OBJ")])
    directory: StringProperty(name="Folder", subtype="DIR_PATH", default="//variants",
                              description="Folder of the files (// is the .blend's folder)")

    def run(self, context):
        obj = context.active_object
        r = api.rig(obj)
        if self.mode == "FILES":
            directory = Path(bpy.path.abspath(self.directory))
            paths = api.export_variants(obj, seed=self.seed, count=self.count, directory=directory, fmt=self.format)
            return f"wrote {len(paths)} {self.format} files to {directory}"
        return _variant_objects(context, obj, r, self.seed, self.count)


def _variant_objects(context, obj, r, seed, count):
    coll = bpy.data.collections.new(f"{obj.name} variants (seed {seed})")
    context.scene.collection.children.link(coll)
    cols = math.ceil(math.sqrt(count))
    world = np.array(obj.matrix_world)
    size = (r.basis.max(axis=0) - r.basis.min(axis=0)) * np.linalg.norm(world[:3, :3], axis=0)
    step = 1.3 * float(max(size.max(), 1e-6))
    for j, (values, positions) in enumerate(r.variants(seed, count)):
        me = obj.data.copy()
        me.name = f"{obj.name} variant {j}"
        o = bpy.data.objects.new(me.name, me)
        coll.objects.link(o)
        o.shape_key_clear()
        me.vertices.foreach_set("co", positions.ravel())
        me.update()
        o.matrix_world = obj.matrix_world
        o.location = obj.matrix_world.translation + type(obj.location)(((j % cols + 1) * step, -(j // cols) * step, 0.0))
        o["metahandles_variant"] = json.dumps({"seed": seed, "index": j, "values": dict(zip(r.names, map(float, values)))})
    return f"{count} variants in collection '{coll.name}'"


class METAHANDLES_OT_apply(_Operator):
    """Bake the current deformation into the mesh (or a copy) and remove the meta-handles"""

    bl_idname = "metahandles.apply"
    bl_label = "Apply"
    copy: BoolProperty(name="To a copy", default=False, description="Bake into a new object; keep this one as it is")

    def run(self, context):
        obj = context.active_object
        r = api.rig(obj)
        positions = r.deform(api.value_vector(obj))
        if not self.copy:
            rigging.uninstall(obj, keep_positions=positions)
            return f"applied the meta-handles of '{obj.name}'"
        me = obj.data.copy()
        o = bpy.data.objects.new(f"{obj.name} applied", me)
        for c in obj.users_collection:
            c.objects.link(o)
        o.matrix_world = obj.matrix_world
        o.shape_key_clear()
        me.vertices.foreach_set("co", positions.ravel())
        me.update()
        return f"baked '{obj.name}' into '{o.name}'"


class METAHANDLES_OT_remove(_Operator):
    """Remove the meta-handles (shape keys, sliders, drivers, their animation) and leave the mesh as
    it was before Generate"""

    bl_idname = "metahandles.remove"
    bl_label = "Remove"

    def run(self, context):
        obj = context.active_object
        if obj is None or obj.type != "MESH":
            mesh_object(obj)
        if not store.has(obj):
            raise UserError(f"'{obj.name}' has no meta-handles to remove")
        rigging.uninstall(obj)
        return f"removed the meta-handles of '{obj.name}'"


classes = (METAHANDLES_OT_generate, METAHANDLES_OT_reset, METAHANDLES_OT_randomize, METAHANDLES_OT_keyframe,
           METAHANDLES_OT_copy_to_selected, METAHANDLES_OT_fit_target, METAHANDLES_OT_variants,
           METAHANDLES_OT_apply, METAHANDLES_OT_remove)
