"""What a rig becomes: variants (objects or files), the deformation baked into a mesh, or the
rig removed."""
import json
import math

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from .. import api, rigging, store
from ..rigging import UserError
from .base import RELATIVE_OK, Operator, mesh_object


class METAHANDLES_OT_variants(Operator):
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


class METAHANDLES_OT_apply(Operator):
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


class METAHANDLES_OT_remove(Operator):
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


classes = (METAHANDLES_OT_variants, METAHANDLES_OT_apply, METAHANDLES_OT_remove,)
