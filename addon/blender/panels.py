"""The Meta-Handles tab of the 3D View sidebar."""
import bpy

from . import meshdata, properties, rigging, store


class METAHANDLES_PT_main(bpy.types.Panel):
    bl_label = "Meta-Handles"
    bl_idname = "METAHANDLES_PT_main"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Meta-Handles"

    def draw(self, context):
        layout = self.layout
        s = context.scene.metahandles
        obj = context.active_object
        col = layout.column()
        col.prop(s, "model")
        if s.model == properties.FILE:
            col.prop(s, "model_file", text="")
        _props(col.row(), s, "up_axis", "front_axis")
        _props(col.row(), s, "control_points", ("use_selected", "Selected"))
        col.prop(s, "resolution")
        _props(col.row(), s, ("rigid_parts", "Rigid parts"), ("global_handles", "Size sliders"))
        ready = True
        if s.use_selected and obj is not None and obj.type == "MESH":
            needed = properties.control_points(s)
            count = meshdata.selected_count(obj.data)
            if needed and count != needed:
                col.label(text=f"select {needed} vertices ({count} selected)", icon="ERROR")
                ready = False
        _generate_button(col, s, enabled=ready)
        if obj is None or obj.type != "MESH" or not (store.has(obj) or rigging.rig_names(obj)):
            col.label(text="Select a mesh and Generate", icon="INFO")
            return
        try:
            rec = store.read(obj)
            why = rigging.problem(obj, rec, check="mesh")  # every redraw: the cheap check
        except store.BadRecord as e:
            why = str(e)
        if why:
            box = layout.box()
            for j, line in enumerate(_wrap(why)):
                box.label(text=line, icon="ERROR" if j == 0 else "BLANK1")
            row = box.row()
            _generate_button(row, s, text="Generate Again", enabled=ready)
            row.operator("metahandles.remove")
            return
        self._sliders(layout, obj, rec, s)
        self._presets(layout, rec, s)
        self._actions(layout, obj, rec, s)

    def _sliders(self, layout, obj, rec, s):
        box = layout.box()
        box.label(text=f"{len(rec['handles'])} meta-handles ({rec['category'] or 'model'})")
        if rec.get("frame"):
            box.label(text=f"Frame: {rec['frame']}", icon="ORIENTATION_GLOBAL")
        if rec.get("category_warning"):
            for j, line in enumerate(_wrap(rec["category_warning"])):
                box.label(text=line, icon="ERROR" if j == 0 else "BLANK1")
        for h in rec["handles"]:
            row = box.row(align=True)
            row.prop(obj, f'["{h["prop"]}"]', text=h["name"], slider=True)
            row.operator("metahandles.reset", text="", icon="LOOP_BACK").handle = h["prop"]
            rename = row.operator("metahandles.rename", text="", icon="GREASEPENCIL")
            rename.handle, rename.name = h["prop"], h["name"]
            row.operator("metahandles.keyframe", text="", icon="KEY_HLT").handle = h["prop"]
        box.prop(s, "active_handle", text="Overlay handle")

    def _presets(self, layout, rec, s):
        box = layout.box()
        box.label(text="Presets")
        for name in sorted(rec.get("presets", {})):
            row = box.row(align=True)
            row.operator("metahandles.preset_load", text=name).name = name
            row.operator("metahandles.preset_remove", text="", icon="X").name = name
        row = box.row(align=True)
        row.prop(s, "preset_name", text="")
        row.operator("metahandles.preset_save", text="Save", icon="ADD").name = s.preset_name
        row = box.row(align=True)
        row.prop(s, "preset_file", text="")
        row.operator("metahandles.preset_import", text="Import", icon="IMPORT").filepath = s.preset_file

    def _actions(self, layout, obj, rec, s):
        col = layout.column(align=True)
        row = col.row(align=True)
        row.operator("metahandles.reset", icon="LOOP_BACK").handle = ""
        row.operator("metahandles.keyframe", text="Keyframe All", icon="KEYINGSET").handle = ""
        row = col.row(align=True)
        row.operator("metahandles.randomize", icon="SHADERFX").seed = -1
        row.prop(s, "seed")
        col.operator("metahandles.pull", icon="VIEW_PAN")
        if rec.get("last_seed") is not None:
            col.label(text=f"Last randomized with seed {rec['last_seed']}")
        row = col.row(align=True)
        row.operator("metahandles.copy_to_selected").mode = s.copy_mode
        row.prop(s, "copy_mode", text="")
        box = layout.box()
        box.prop(s, "fit_target")
        box.prop(s, "fit_up_axis")
        row = box.row()
        row.prop(s, "fit_keyframe")
        op = row.operator("metahandles.fit_target")
        op.target, op.keyframe = (s.fit_target.name if s.fit_target else ""), s.fit_keyframe
        op.target_up_axis = s.fit_up_axis
        box = layout.box()
        _props(box.row(), s, "variants_count", "variants_seed")
        box.prop(s, "variants_mode", expand=True)
        if s.variants_mode == "FILES":
            box.prop(s, "variants_format")
            box.prop(s, "variants_dir")
        op = box.operator("metahandles.variants")
        op.count, op.seed, op.mode = s.variants_count, s.variants_seed, s.variants_mode
        op.format, op.directory = s.variants_format, s.variants_dir
        row = layout.row(align=True)
        row.operator("metahandles.apply").copy = s.apply_copy
        row.prop(s, "apply_copy", text="Copy")
        row.operator("metahandles.remove", icon="X")


def _props(row, owner, *props):
    """Draw properties side by side in `row`; a prop is a name or (name, label)."""
    for prop in props:
        name, label = (prop, {}) if isinstance(prop, str) else (prop[0], {"text": prop[1]})
        row.prop(owner, name, **label)
    return row


def _generate_button(layout, s, text="Generate", enabled=True):
    row = layout.row()
    row.enabled = enabled
    op = row.operator("metahandles.generate", text=text, icon="MOD_SIMPLEDEFORM")
    op.model, op.control_points, op.use_selected = properties.model_choice(s), properties.control_points(s), s.use_selected
    op.resolution, op.up_axis, op.front_axis = s.resolution, s.up_axis, s.front_axis
    op.rigid_parts, op.global_handles = s.rigid_parts, s.global_handles


def _wrap(text, width=38):
    words, lines, line = text.split(), [], ""
    for w in words:
        if line and len(line) + len(w) + 1 > width:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}".strip()
    return lines + [line] if line else lines


classes = (METAHANDLES_PT_main,)
