"""The operators (``bpy.ops.metahandles.*``), acting on the active object. Each one checks and
computes everything first and writes Blender data only once nothing can fail any more: a failing
operator reports why and changes nothing. All of them support undo. Operators that only set values
(Reset, Randomize, presets) do no work in proportion to the mesh beyond one comparison of the
Basis with the mesh, and key the sliders that are animated, so a frame change keeps the result."""
import json
import math
import os
import time
import traceback
from pathlib import Path

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from ..core import frames, models, pipeline
from . import animation, api, meshdata, rigging, store
from .properties import UP_ITEMS, GenerateOptions
from .rigging import UserError

# Paths that may start with `//` (resolved by api.absolute); 5.0 warns unless told so, 4.2 has no
# such option for operator properties.
RELATIVE_OK = {"PATH_SUPPORTS_BLEND_RELATIVE"} if bpy.app.version >= (4, 5, 0) else set()


def _errors():
    import metahandles

    return (UserError, metahandles.MetahandlesError, ValueError, OSError, LookupError, MemoryError)


class _Operator(bpy.types.Operator):
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            message = self.run(context)
        except _errors() as e:
            self.report({"ERROR"}, _text(e))
            return {"CANCELLED"}
        except Exception as e:  # a bug of ours: reported, never a raw traceback in the artist's face
            traceback.print_exc()
            self.report({"ERROR"}, f"unexpected {type(e).__name__} in {self.bl_label}: {e} (details in the console)")
            return {"CANCELLED"}
        if message:
            self.report({"INFO"}, message)
        return {"FINISHED"}


def _text(e) -> str:
    return e.args[0] if isinstance(e, KeyError) and e.args else str(e)


def keyed_note(keyed, frame) -> str:
    """What the report adds when animated sliders were keyed (a frame change keeps the values)."""
    if not keyed:
        return ""
    return f"; keyed {len(keyed)} animated slider{'s' if len(keyed) != 1 else ''} at frame {frame}"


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


def _looks_like_path(choice: str) -> bool:
    return "/" in choice or "\\" in choice or choice.endswith(".safetensors")


def model_path(choice: str) -> Path:
    """A shipped model by name (empty: the first), or a model file."""
    if choice == "":
        found = models.bundled()
        if not found:
            raise UserError(f"no bundled model in {models.MODELS_DIR}: choose a model file")
        return found[0][1]
    if not _looks_like_path(choice):
        return models.by_name(choice)
    path = api.absolute(choice, "model file")
    if not path.is_file():
        raise UserError(f"model file not found: {path} (available models: {models.available()})")
    return path


def model_reference(path: Path) -> dict:
    relative = ""
    if bpy.data.filepath:
        try:
            relative = bpy.path.relpath(str(path))
        except ValueError:  # another drive
            relative = ""
    return models.reference(path, relative=relative if relative.startswith("//") else "")


def blend_dir() -> str:
    return os.path.dirname(bpy.data.filepath) if bpy.data.filepath else ""


def source_positions(obj) -> np.ndarray:
    """The undeformed mesh: its Basis when it has shape keys."""
    key = obj.data.shape_keys
    if key is not None and rigging.BASIS in key.key_blocks:
        return store.key_positions(key.key_blocks[rigging.BASIS])
    return store.positions(obj.data)


def selection_problem(mesh, needed: int) -> str | None:
    """"select 50 vertices (12 selected)" until exactly the model's count is selected."""
    n = meshdata.selected_count(mesh)
    return None if n == needed else f"select {needed} vertices ({n} selected)"


class Progress:
    """The window manager's progress bar, and a console line per stage with its time."""

    def __init__(self, wm, name):
        self.wm, self.name = wm, name
        self.t0 = self.t = time.perf_counter()
        wm.progress_begin(0, 100)

    def __call__(self, fraction, what):
        now = time.perf_counter()
        print(f"Meta-Handles: {self.name}: {what} ({100 * fraction:.0f}%, {now - self.t0:.2f} s)", flush=True)
        self.t = now
        self.wm.progress_update(int(100 * fraction))

    def end(self, done=""):
        if done:
            print(f"Meta-Handles: {self.name}: {done} in {time.perf_counter() - self.t0:.2f} s", flush=True)
        self.wm.progress_end()


class METAHANDLES_OT_generate(GenerateOptions, _Operator):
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
        warning = _category_warning(obj, frame, model)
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


class METAHANDLES_OT_reset(_Operator):
    """Set the meta-handles (or one) of the active object to 0, the undeformed mesh; a slider that
    holds something else than a number is made a slider again"""

    bl_idname = "metahandles.reset"
    bl_label = "Reset"
    handle: StringProperty(name="Handle", description="Handle name or property name; empty: all")

    def run(self, context):
        obj = context.active_object
        rec = api.record(obj, check="quick", values=False)
        hs = _handle(rec, self.handle)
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


class METAHANDLES_OT_randomize(_Operator):
    """Random values within the plausible ranges. The seed is shown and reusable"""

    bl_idname = "metahandles.randomize"
    bl_label = "Randomize"
    seed: IntProperty(name="Seed", default=-1, min=-1, description="-1: the panel's seed, which then advances by one")

    def run(self, context):
        from ..core.rig import random_values

        obj = context.active_object
        rec = api.record(obj, check="quick")
        settings = context.scene.metahandles
        seed = self.seed if self.seed >= 0 else settings.seed
        keyed = api.set_vector(obj, random_values([h["soft"] for h in rec["handles"]], seed)[0], rec=rec)
        store.update(obj, last_seed=seed)
        if self.seed < 0:
            settings.seed = seed + 1
        return f"randomized with seed {seed}{keyed_note(keyed, context.scene.frame_current)}"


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
        rec = api.record(obj, check="quick")
        hs = _handle(rec, self.handle)
        frame = context.scene.frame_current if self.frame < 0 else self.frame
        for h in hs:
            obj.keyframe_insert(animation.prop_path(h["prop"]), frame=frame, group=animation.GROUP)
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


def _category_warning(obj, frame, model) -> str:
    """A warning when the model judges the mesh not of its category, else ""."""
    if frame["looks_like_category"] is not False:
        return ""
    category = model.metadata.get("category", "its category")
    return (f"'{obj.name}' does not look like a {category} (category score {frame['category_score']:.2f}): "
            f"its meta-handles may make little sense; use a model of its category")


def _analysis(obj, rec, model):
    up = rec.get("rotation", rec["up_axis"])  # records from before frames were chosen: the up axis
    return pipeline.analyze(source_positions(obj), meshdata.triangles(obj.data), up=up,
                            control_vertices=rec["control_vertices"], resolution=rec["resolution"] or None,
                            points=int(model.metadata["points"]), seed=rec["seed"])


class METAHANDLES_OT_fit_target(_Operator):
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
        coeffs, distances = pipeline.fit(model, _analysis(obj, rec, model), infos, points)
        frame = context.scene.frame_current
        keyed = api.set_vector(obj, coeffs, rec=rec)
        if self.keyframe:
            for h in rec["handles"]:
                obj.keyframe_insert(animation.prop_path(h["prop"]), frame=frame, group=animation.GROUP)
        warning = _category_warning(target, target_frame, model)
        if warning:
            self.report({"WARNING"}, warning)
        how = f": distance {distances[0]:.3g} \u2192 {distances[1]:.3g}" if distances else ""
        note = f"; keyed at frame {frame}" if self.keyframe else keyed_note(keyed, frame)
        return f"fitted '{obj.name}' to '{target.name}'{how}; target frame {target_frame['description']}{note}"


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
    directory: StringProperty(name="Folder", subtype="DIR_PATH", default="//variants", options=RELATIVE_OK,
                              description="Folder of the files (// is the .blend's folder)")

    def run(self, context):
        obj = context.active_object
        r = api.rig(obj)
        if self.mode == "FILES":
            directory = api.absolute(self.directory, "variants folder")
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
        store.set_positions(me, positions)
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
        store.set_positions(me, positions)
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
        if not store.has(obj) and not rigging.rig_names(obj):
            raise UserError(f"'{obj.name}' has no meta-handles to remove")
        rigging.uninstall(obj)
        return f"removed the meta-handles of '{obj.name}'"


class METAHANDLES_OT_rename(_Operator):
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
        (h,) = _handle(rec, self.handle)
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


def _presets(rec) -> dict:
    return rec.get("presets", {})


class _NamedPreset:
    """The preset operators that act on an existing preset: its name, and the object's presets
    that must hold it. A mixin, as `GenerateOptions` is, so Blender registers `name` on each."""

    name: StringProperty(name="Name", description="Preset name")

    def presets_of(self, context, values=True) -> tuple:
        """The active object, its record and its presets; refuses a name not among them."""
        obj = context.active_object
        rec = api.record(obj, check="quick", values=values)
        presets = _presets(rec)
        if self.name not in presets:
            have = ", ".join(sorted(presets)) or "none yet"
            raise UserError(f"no preset named {self.name!r} on '{obj.name}'; presets: {have}")
        return obj, rec, presets


def _preset_vector(obj, rec, values: dict) -> tuple[np.ndarray, int]:
    """Preset values (by model index) over the current ones; how many handles it sets."""
    vector = api.value_vector(obj, rec)
    hit = 0
    for j, h in enumerate(rec["handles"]):
        v = values.get(str(h["index"]))
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            vector[j] = v
            hit += 1
    return vector, hit


class METAHANDLES_OT_preset_save(_Operator):
    """Store the current slider values under a name, in the .blend"""

    bl_idname = "metahandles.preset_save"
    bl_label = "Save Preset"
    name: StringProperty(name="Name", description="Preset name (an existing one is replaced)")

    def run(self, context):
        obj = context.active_object
        rec = api.record(obj, check="quick")
        name = self.name.strip()
        if not name:
            raise UserError("give the preset a name")
        presets = dict(_presets(rec))
        presets[name] = {str(h["index"]): float(obj[h["prop"]]) for h in rec["handles"]}
        store.update(obj, presets=presets)
        return f"saved preset '{name}' ({len(rec['handles'])} sliders)"


class METAHANDLES_OT_preset_load(_NamedPreset, _Operator):
    """Set the sliders to a stored preset"""

    bl_idname = "metahandles.preset_load"
    bl_label = "Load Preset"

    def run(self, context):
        obj, rec, presets = self.presets_of(context)
        values = presets[self.name]
        if not isinstance(values, dict):
            raise UserError(f"preset {self.name!r} is damaged (not a table of values): remove it")
        vector, hit = _preset_vector(obj, rec, values)
        keyed = api.set_vector(obj, vector, rec=rec)
        return f"loaded preset '{self.name}' ({hit} sliders){keyed_note(keyed, context.scene.frame_current)}"


class METAHANDLES_OT_preset_remove(_NamedPreset, _Operator):
    """Delete a stored preset"""

    bl_idname = "metahandles.preset_remove"
    bl_label = "Remove Preset"

    def run(self, context):
        obj, _, presets = self.presets_of(context, values=False)
        presets = dict(presets)
        del presets[self.name]
        store.update(obj, presets=presets)
        return f"removed preset '{self.name}'"


MAX_VALUES_FILE = 64 << 20


class METAHANDLES_OT_preset_import(_Operator):
    """Add the variants of a Variants values file (<name>_values.json) as presets, one per
    variant, named after its file"""

    bl_idname = "metahandles.preset_import"
    bl_label = "Import Presets"
    filepath: StringProperty(name="File", subtype="FILE_PATH", options=RELATIVE_OK,
                             description="A <name>_values.json that Variants wrote")

    def run(self, context):
        obj = context.active_object
        rec = api.record(obj, check="quick", values=False)
        path = api.absolute(self.filepath, "values file")
        if not path.is_file():
            raise UserError(f"values file not found: {path}")
        if path.stat().st_size > MAX_VALUES_FILE:
            raise UserError(f"{path} is {path.stat().st_size >> 20} MB: not a values file Variants writes")
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError) as e:
            raise UserError(f"{path.name} is not JSON: {e}") from None
        imported = values_presets(doc, rec, path.name)
        presets = dict(_presets(rec))
        presets.update(imported)
        store.update(obj, presets=presets)
        return f"imported {len(imported)} presets from {path.name}"


def values_presets(doc, rec, what) -> dict:
    """Presets (by model index) from a Variants values file: the file's handle table maps its
    names to model indices (so sliders renamed since still match); without one, names are
    matched against the display and property names."""
    if not isinstance(doc, dict) or not isinstance(doc.get("variants"), list):
        raise UserError(f"{what} is not a Variants values file (no list of variants)")
    index_of = {h["name"]: h["index"] for h in rec["handles"]} | {h["prop"]: h["index"] for h in rec["handles"]}
    table = doc.get("handles")
    if isinstance(table, list):
        for e in table:
            if isinstance(e, dict) and isinstance(e.get("name"), str) and isinstance(e.get("index"), int):
                index_of[e["name"]] = e["index"]
    ours = {h["index"] for h in rec["handles"]}
    out = {}
    for j, v in enumerate(doc["variants"]):
        if not isinstance(v, dict) or not isinstance(v.get("values"), dict):
            raise UserError(f"{what}: variant {j} has no values")
        name = Path(str(v.get("file") or f"variant {j}")).stem
        values = {str(index_of[k]): float(x) for k, x in v["values"].items()
                  if k in index_of and index_of[k] in ours and isinstance(x, (int, float)) and not isinstance(x, bool)
                  and math.isfinite(x)}
        if values:
            out[name] = values
    if not out:
        raise UserError(f"no value in {what} names a meta-handle of this object (its names: "
                        f"{', '.join(h['name'] for h in rec['handles'])})")
    return out


classes = (METAHANDLES_OT_generate, METAHANDLES_OT_reset, METAHANDLES_OT_randomize, METAHANDLES_OT_keyframe,
           METAHANDLES_OT_copy_to_selected, METAHANDLES_OT_fit_target, METAHANDLES_OT_variants,
           METAHANDLES_OT_apply, METAHANDLES_OT_remove, METAHANDLES_OT_rename, METAHANDLES_OT_preset_save,
           METAHANDLES_OT_preset_load, METAHANDLES_OT_preset_remove, METAHANDLES_OT_preset_import)
