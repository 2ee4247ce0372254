"""Never a wrong deformation: when a mesh with meta-handles is edited (vertex count or positions
no longer what Generate saw), its handle keys are muted until the user generates again or removes
them. A full check when a file loads; on each geometry update (leaving Edit Mode, sculpting, slider
drags) the cheap one: vertex count and a crc32 of the positions, about 2 ms at 100k vertices.
Operators check again (api.record)."""
import bpy
from bpy.app.handlers import persistent

from . import rigging, store


def check(obj, full=True):
    if obj.type != "MESH" or obj.mode == "EDIT" or not store.has(obj):
        return
    try:
        rec = store.read(obj)
    except store.BadRecord:
        return  # the operators and the panel say so; the drivers go on as they are
    if rigging.problem(obj, rec, check="full" if full else "mesh"):
        rigging.mute(obj, rec, True)


@persistent
def on_load(_):
    for obj in bpy.data.objects:
        check(obj)


@persistent
def on_depsgraph(scene, depsgraph):
    meshes = {u.id.original for u in depsgraph.updates if isinstance(u.id, bpy.types.Mesh) and u.is_updated_geometry}
    if not meshes:
        return
    for obj in scene.objects:
        if obj.type == "MESH" and obj.data in meshes:
            check(obj, full=False)


def register():
    bpy.app.handlers.load_post.append(on_load)
    bpy.app.handlers.depsgraph_update_post.append(on_depsgraph)


def unregister():
    for lst, fn in ((bpy.app.handlers.load_post, on_load), (bpy.app.handlers.depsgraph_update_post, on_depsgraph)):
        if fn in lst:
            lst.remove(fn)
