"""Never a wrong deformation: when a mesh with meta-handles is edited (vertex count or Basis no
longer what Generate saw), its handle keys are muted until the user generates again or removes
them. Checked fully when a file loads and when an object leaves Edit or Sculpt Mode; on other
geometry updates (slider drags) only the vertex count is compared, which costs nothing.
Operators always check fully (api.record)."""
import bpy
from bpy.app.handlers import persistent

from . import rigging, store

_EDITING_MODES = {"EDIT", "SCULPT"}
_editing = set()  # names of objects seen in an editing mode


def check(obj, full=True):
    if obj.type != "MESH" or not store.has(obj):
        return
    rec = store.read(obj)
    if full:
        bad = rigging.problem(obj, rec) is not None
    else:
        bad = len(obj.data.vertices) != rec["vertex_count"]
    if bad:
        rigging.mute(obj, rec, True)


@persistent
def on_load(_):
    _editing.clear()
    for obj in bpy.data.objects:
        check(obj)


@persistent
def on_depsgraph(scene, depsgraph):
    meshes = {u.id.original for u in depsgraph.updates if isinstance(u.id, bpy.types.Mesh) and u.is_updated_geometry}
    if not meshes:
        return
    for obj in scene.objects:
        if obj.type != "MESH" or obj.data not in meshes:
            continue
        if obj.mode in _EDITING_MODES:
            _editing.add(obj.name)
        elif obj.name in _editing:
            _editing.discard(obj.name)
            check(obj)
        else:
            check(obj, full=False)


def register():
    bpy.app.handlers.load_post.append(on_load)
    bpy.app.handlers.depsgraph_update_post.append(on_depsgraph)


def unregister():
    for lst, fn in ((bpy.app.handlers.load_post, on_load), (bpy.app.handlers.depsgraph_update_post, on_depsgraph)):
        if fn in lst:
            lst.remove(fn)
