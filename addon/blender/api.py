"""A small script API over objects with meta-handles (the math itself is bpy-free, in
core.rig.MetaHandles):

    from bl_ext.user_default.metahandles import api
    rig = api.rig(obj)                       # MetaHandles: names, ranges, deform, random_values
    api.set_values(obj, {"legs length": 0.3})  # clamped to the hard limits by default
    api.values(obj)                          # {"legs length": 0.3, ...}
    api.export_variants(obj, seed=7, count=100, directory="out", fmt="GLB")

Everything here reads Blender data by name, so it is safe across undo and file loads."""
import numpy as np

from ..core import export
from ..core.rig import MetaHandles
from . import meshdata, rigging, store


def record(obj) -> dict:
    """The stored record, after checking that it still fits the mesh (UserError otherwise)."""
    if obj is None:
        raise rigging.UserError("no active object: select a mesh object")
    if obj.type != "MESH":
        raise rigging.UserError(f"'{obj.name}' is a {obj.type.lower()}, not a mesh")
    if not store.has(obj):
        raise rigging.UserError(f"'{obj.name}' has no meta-handles: Generate them first")
    rec = store.read(obj)
    why = rigging.problem(obj, rec)
    if why:
        raise rigging.UserError(why)
    return rec


def rig(obj) -> MetaHandles:
    """The meta-handles of `obj` as arrays: offsets read back from its shape keys."""
    rec = record(obj)
    kb = obj.data.shape_keys.key_blocks
    basis = store.key_positions(kb[rigging.BASIS])
    hs = rec["handles"]
    offsets = np.stack([(store.key_positions(kb[h["prop"]]) - basis) / h["unit"] for h in hs]) if hs else np.zeros((0,) + basis.shape)
    return MetaHandles([h["name"] for h in hs], [h["prop"] for h in hs], [h["index"] for h in hs],
                       np.array([h["soft"] for h in hs]), basis, offsets)


def values(obj) -> dict[str, float]:
    rec = record(obj)
    return {h["name"]: float(obj[h["prop"]]) for h in rec["handles"]}


def value_vector(obj) -> np.ndarray:
    rec = record(obj)
    return np.array([float(obj[h["prop"]]) for h in rec["handles"]])


def set_vector(obj, vector, *, clamp=True):
    """Set every handle (in record order), clamped to the hard limits unless clamp=False."""
    r = rig(obj)
    vector = r.clamp(vector) if clamp else np.asarray(vector, dtype=np.float64)
    for prop, v in zip(r.props, vector):
        obj[prop] = float(v)
    obj.update_tag()


def set_values(obj, mapping, *, clamp=True):
    """Set handles by human name, property name or model index; the others keep their value."""
    r = rig(obj)
    set_vector(obj, r.values(mapping, base=value_vector(obj)), clamp=clamp)


def export_variants(obj, *, seed, count, directory, fmt="GLB", progress=None):
    """Write `count` random variants of `obj` as files (nothing in the scene changes)."""
    r = rig(obj)
    mesh = obj.data
    return export.write_variants(r, seed, count, directory, fmt, meshdata.polygons(mesh),
                                 meshdata.triangles(mesh), stem=obj.name.replace(" ", "_"), progress=progress)
