"""Helpers of the Blender tests: test meshes as Blender objects, evaluated positions, an
independent computation of V + sum_i a_i W M_i, and a snapshot of the scene's data."""
import json
import pathlib
import zlib

import bmesh
import bpy
import numpy as np
from mathutils import Matrix

ROOT = pathlib.Path(__file__).resolve().parents[2]
MESHES = ROOT / "tests" / "data" / "meshes"

# Up axis -> rotation R with model = R @ local, written out again here (not taken from the add-on).
ROT = {"Z": np.eye(3), "Y": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)}


def link(name, mesh):
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def activate(obj, *others):
    for o in bpy.context.scene.objects:
        o.select_set(False)
    for o in (obj,) + others:
        o.select_set(True)
    bpy.context.view_layer.objects.active = obj


def chair(name="chair", leg=0.45, back=0.5, cuts=2):
    """A multi-part chair of boxes (seat, four legs, back), Z up, symmetric in X."""
    bm = bmesh.new()
    parts = [((0, 0, leg), (0.5, 0.5, 0.06))]
    parts += [((sx * 0.21, sy * 0.21, leg / 2), (0.05, 0.05, leg)) for sx in (-1, 1) for sy in (-1, 1)]
    parts += [((0, 0.23, leg + back / 2), (0.5, 0.04, back))]
    for (x, y, z), (w, d, h) in parts:
        m = np.diag([w, d, h, 1.0])
        m[:3, 3] = (x, y, z)
        bmesh.ops.create_cube(bm, size=1.0, matrix=Matrix(m.tolist()))
    bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=cuts, use_grid_fill=True)
    me = bpy.data.meshes.new(name)
    bm.to_mesh(me)
    bm.free()
    return link(name, me)


def import_obj(path, name=None):
    """An OBJ as one object, coordinates as in the file."""
    before = set(bpy.data.objects)
    bpy.ops.wm.obj_import(filepath=str(path), forward_axis="Y", up_axis="Z", use_split_objects=False,
                          use_split_groups=False)
    (obj,) = set(bpy.data.objects) - before
    if name:
        obj.name = name
    return obj


def positions(mesh):
    co = np.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def triangles(mesh):
    mesh.calc_loop_triangles()
    t = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int64)
    mesh.loop_triangles.foreach_get("vertices", t)
    return t.reshape(-1, 3)


def evaluated(obj):
    """Deformed positions as Blender evaluates them (drivers, shape keys), local frame."""
    dg = bpy.context.evaluated_depsgraph_get()
    dg.update()
    ev = obj.evaluated_get(dg)
    me = ev.to_mesh()
    try:
        return positions(me)
    finally:
        ev.to_mesh_clear()


class Reference:
    """W and M of a mesh straight from the native module: offsets D_i = W M_i in local units."""

    def __init__(self, model_path, V, tris, up="Z", control_vertices=None, count=50, seed=0):
        import metahandles

        R = ROT[up]
        prep = metahandles.prepare_mesh(V @ R.T, tris)
        vmap = prep["vertex_map"]
        kw = dict(points=4096, seed=seed, count=count)
        if control_vertices is not None:
            kw["control_points"] = np.asarray(vmap)[np.asarray(control_vertices)]
        w = metahandles.compute_weights(prep["vertices"], prep["faces"], **kw)
        self.model = metahandles.load_model(model_path)
        self.weights = w
        pred = self.model.predict_handles(w["points"], w["point_weights"], w["control_positions"])
        self.ranges = pred["ranges"]
        W = w["weights"][vmap]  # per Blender vertex
        # normalized offsets -> model-frame units (scale) -> local frame (R^T)
        self.D = np.einsum("nc,kcd->knd", W, pred["handles"]) * prep["scale"] @ R
        self.V = V

    def deform(self, coeffs):
        return self.V + np.tensordot(np.asarray(coeffs), self.D, axes=1)


def handle_props(obj):
    rec = json.loads(obj["_metahandles"]["record"])
    return [(h["index"], h["prop"]) for h in rec["handles"]]


def set_props(obj, values: dict):
    for k, v in values.items():
        obj[k] = v
    obj.update_tag()


def _crc(coll, attr, n, dtype=np.float32, width=3):
    a = np.empty(n * width, dtype=dtype)
    coll.foreach_get(attr, a)
    return zlib.crc32(a.tobytes())


def _props(id_data):
    out = {}
    for k in id_data.keys():
        v = id_data[k]
        if hasattr(v, "to_dict"):
            v = v.to_dict()
        elif hasattr(v, "to_list"):
            v = v.to_list()
        out[k] = repr(v)
        try:
            out[k + "/ui"] = repr(id_data.id_properties_ui(k).as_dict())
        except TypeError:
            pass
    return out


def snapshot():
    """Objects, meshes, shape keys, drivers, actions and collections, as comparable values."""
    snap = {"collections": sorted(c.name for c in bpy.data.collections)}
    for o in bpy.data.objects:
        snap["ob:" + o.name] = (o.type, [list(r) for r in o.matrix_world], _props(o), o.data.name if o.data else None)
        ad = o.animation_data
        snap["anim:" + o.name] = ad.action.name if ad and ad.action else None
    for me in bpy.data.meshes:
        snap["me:" + me.name] = (len(me.vertices), len(me.polygons), _crc(me.vertices, "co", len(me.vertices)), _props(me))
    for key in bpy.data.shape_keys:
        blocks = [(kb.name, kb.value, kb.mute, kb.slider_min, kb.slider_max, _crc(kb.data, "co", len(kb.data)))
                  for kb in key.key_blocks]
        drivers = [(d.data_path, d.driver.expression) for d in (key.animation_data.drivers if key.animation_data else [])]
        snap["key:" + key.name] = (key.user.name, blocks, drivers)
    for act in bpy.data.actions:
        snap["act:" + act.name] = act.users
    snap["files"] = None
    return snap


def positions_of(key_block):
    co = np.empty(len(key_block.data) * 3, dtype=np.float32)
    key_block.data.foreach_get("co", co)
    return co.reshape(-1, 3).astype(np.float64)


def report(capfd, op, **kw):
    """Run bpy.ops.metahandles.<op>(**kw), which must finish; the INFO report it printed (in
    background mode Blender prints reports to stdout)."""
    capfd.readouterr()
    assert getattr(bpy.ops.metahandles, op)(**kw) == {"FINISHED"}, op
    out = capfd.readouterr().out
    lines = [ln[len("Info: "):] for ln in out.splitlines() if ln.startswith("Info: ")]
    return lines[-1] if lines else ""


def animated(obj):
    """data_path -> [(frame, value)] of the object's F-curves."""
    from bl_ext.mh_test_repo.metahandles.blender import animation

    return {fc.data_path: [tuple(map(float, k.co)) for k in fc.keyframe_points] for fc in animation.fcurves(obj)}


def digest(obj) -> dict:
    """What Generate made, as comparable values: each slider's value and limits, each shape key's
    coordinates (sha256 of the float32 bytes), the record."""
    import hashlib

    key = obj.data.shape_keys
    out = {"record": json.loads(obj["_metahandles"]["record"]), "keys": {}, "sliders": {}}
    for kb in key.key_blocks:
        co = np.empty(len(kb.data) * 3, dtype=np.float32)
        kb.data.foreach_get("co", co)
        out["keys"][kb.name] = hashlib.sha256(co.tobytes()).hexdigest()
    for _, p in handle_props(obj):
        out["sliders"][p] = [obj[p], obj.id_properties_ui(p).as_dict()]
    return out
