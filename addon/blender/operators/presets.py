"""Named presets of slider values, kept in the .blend, also read from a Variants values file
(parsed by `core.presets`)."""
import json
import math

import numpy as np
from bpy.props import StringProperty

from ...core.presets import MAX_VALUES_FILE, values_presets
from .. import api, store
from ..rigging import UserError
from .base import RELATIVE_OK, Operator, keyed_note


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


class METAHANDLES_OT_preset_save(Operator):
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


class METAHANDLES_OT_preset_load(_NamedPreset, Operator):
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


class METAHANDLES_OT_preset_remove(_NamedPreset, Operator):
    """Delete a stored preset"""

    bl_idname = "metahandles.preset_remove"
    bl_label = "Remove Preset"

    def run(self, context):
        obj, _, presets = self.presets_of(context, values=False)
        presets = dict(presets)
        del presets[self.name]
        store.update(obj, presets=presets)
        return f"removed preset '{self.name}'"


class METAHANDLES_OT_preset_import(Operator):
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


classes = (METAHANDLES_OT_preset_save, METAHANDLES_OT_preset_load, METAHANDLES_OT_preset_remove, METAHANDLES_OT_preset_import,)
