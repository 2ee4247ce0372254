"""A small script API over objects with meta-handles (the math itself is bpy-free, in
core.rig.MetaHandles):

    from bl_ext.user_default.metahandles import api
    rig = api.rig(obj)                       # MetaHandles: names, ranges, deform, random_values
    api.set_values(obj, {"legs length": 0.3})  # clamped to the hard limits by default
    api.values(obj)                          # {"legs length": 0.3, ...}
    api.export_variants(obj, seed=7, count=100, directory="out", fmt="GLB")
    api.pull(obj, {120: (0.1, 0.3, 0.9)}, pinned=[7])  # vertex 120 towards a world position

Setting values keys the sliders that are animated at the current frame (otherwise the next frame
change would put the old values back). Everything here reads Blender data by name, so it is safe
across undo and file loads."""
from pathlib import Path

import bpy
import numpy as np

from ..core import frames, pulling
from ..core.rig import MetaHandles
from . import animation, exporters, rigging, store


def record(obj, *, check="full", values=True) -> dict:
    """The stored record, after checking that it still fits the mesh (UserError otherwise).
    `check`: see rigging.problem; `values`: also that every slider holds a number."""
    if obj is None:
        raise rigging.UserError("no active object: select a mesh object")
    if obj.type != "MESH":
        raise rigging.UserError(f"'{obj.name}' is a {obj.type.lower()}, not a mesh")
    if not store.has(obj):
        raise rigging.UserError(f"'{obj.name}' has no meta-handles: Generate them first")
    rec = store.read(obj)
    why = rigging.problem(obj, rec, check=check) or (rigging.bad_value(obj, rec) if values else None)
    if why:
        raise rigging.UserError(why)
    return rec


def rig(obj, rec=None) -> MetaHandles:
    """The meta-handles of `obj` as arrays: offsets read back from its shape keys."""
    rec = rec or record(obj)
    kb = obj.data.shape_keys.key_blocks
    basis = store.key_positions(kb[rigging.BASIS])
    hs = rec["handles"]
    offsets = np.stack([(store.key_positions(kb[h["prop"]]) - basis) / h["unit"] for h in hs])
    return MetaHandles([h["name"] for h in hs], [h["prop"] for h in hs], [h["index"] for h in hs],
                       np.array([h["soft"] for h in hs]), basis, offsets)


def values(obj) -> dict[str, float]:
    rec = record(obj, check="quick")
    return {h["name"]: float(obj[h["prop"]]) for h in rec["handles"]}


def value_vector(obj, rec=None) -> np.ndarray:
    rec = rec or record(obj, check="quick")
    return np.array([float(obj[h["prop"]]) for h in rec["handles"]])


def clamped(rec, vector) -> np.ndarray:
    hard = np.array([h["hard"] for h in rec["handles"]], dtype=np.float64).reshape(-1, 2)
    return np.clip(np.asarray(vector, dtype=np.float64), hard[:, 0], hard[:, 1])


def set_vector(obj, vector, *, clamp=True, rec=None, key=True) -> list[str]:
    """Set every handle (in record order), clamped to the hard limits unless clamp=False. The
    animated ones are keyed at the current frame (unless key=False); returns their property
    names."""
    rec = rec or record(obj, check="quick")
    vector = clamped(rec, vector) if clamp else np.asarray(vector, dtype=np.float64)
    if vector.shape != (len(rec["handles"]),):
        raise ValueError(f"expected {len(rec['handles'])} values, got shape {vector.shape}")
    props = [h["prop"] for h in rec["handles"]]
    for prop, v in zip(props, vector):
        obj[prop] = float(v)
    obj.update_tag()
    return key_animated(obj, props) if key else []


def set_values(obj, mapping, *, clamp=True) -> list[str]:
    """Set handles by human name, property name or model index; the others keep their value."""
    rec = record(obj, check="quick")
    vector = value_vector(obj, rec)
    for key, v in mapping.items():
        vector[position(rec, key)] = float(v)
    return set_vector(obj, vector, clamp=clamp, rec=rec)


def position(rec, key) -> int:
    """Where a handle is in the record, from its name, its property name or its model index."""
    hs = rec["handles"]
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
        for j, h in enumerate(hs):
            if h["index"] == key:
                return j
        raise KeyError(f"no meta-handle with model index {key} (have {[h['index'] for h in hs]})")
    for field in ("prop", "name"):
        for j, h in enumerate(hs):
            if h[field] == key:
                return j
    raise KeyError(f"no meta-handle named {key!r}; names: {', '.join(h['name'] for h in hs)}")


def key_animated(obj, props, frame=None) -> list[str]:
    """Key those of `props` that already have an F-curve, at `frame` (default: the current one)."""
    animated = {fc.data_path for fc in animation.fcurves(obj)}
    keyed = [p for p in props if animation.prop_path(p) in animated]
    frame = bpy.context.scene.frame_current if frame is None else frame
    for p in keyed:
        obj.keyframe_insert(animation.prop_path(p), frame=frame, group=animation.GROUP)
    return keyed


class Pulled(dict):
    """pull's result: {property name: value} of every slider (property names are unique; human
    names need not be: a model's "wider" and the size slider "wider"), plus what the report says."""

    past_soft: list[str]  # the property names of the sliders past their plausible range
    keyed: list[str]  # the property names of the animated sliders keyed at the current frame
    distances: dict[int, float]  # each target vertex's distance to its target afterwards (world units)


def pull_rig(obj, rec=None) -> pulling.PullRig:
    """The rig of `obj` ready to pull from its current values (reads every shape key once)."""
    rec = rec or record(obj)
    up = frames.rotation(rec.get("rotation", rec["up_axis"] if rec["up_axis"] != frames.AUTO else "Z"))[2]
    r = rig(obj, rec)
    return pulling.PullRig(r.basis, r.offsets, r.ranges, value_vector(obj, rec), np.array(obj.matrix_world), up)


def pull(obj, targets, *, pinned=(), key=True) -> Pulled:
    """Set the sliders (learned and size) to the values within their hard limits that bring the
    vertices of `targets` ({vertex index: world position}) closest to their positions, near the
    current values, inside the plausible ranges unless the targets need more, with the `pinned`
    vertices held where they are and the floor contacts on the floor. Animated sliders are keyed
    at the current frame (unless key=False). Nothing changes when an argument is bad."""
    rec = record(obj)
    targets = {int(v): p for v, p in dict(targets).items()}
    if not targets:
        raise ValueError("pull: give at least one vertex index and its world position")
    pr = pull_rig(obj, rec)
    pins = [int(v) for v in pinned if int(v) not in targets]
    n = len(pr.basis)
    bad = [v for v in list(targets) + pins if not 0 <= v < n]
    if bad:
        raise ValueError(f"pull: '{obj.name}' has {n} vertices, no vertex {bad[0]}")
    held = dict(zip(pins, pr.world_positions(pr.values, pins))) if pins else {}
    result = pr.solve({**targets, **held}, {v: pulling.PIN_WEIGHT for v in held})
    keyed = set_vector(obj, result["values"], rec=rec, key=key)
    out = Pulled((h["prop"], float(v)) for h, v in zip(rec["handles"], result["values"]))
    out.past_soft = [h["prop"] for h, past in zip(rec["handles"], result["past_soft"]) if past]
    out.keyed = keyed
    out.distances = {v: float(d) for v, d in zip(targets, result["distances"])}
    return out


def absolute(path, what: str) -> Path:
    """A path the user gave, with `//` (the .blend's folder) resolved; an error when the .blend
    has no folder yet (Blender would silently use the working directory)."""
    path = str(path)
    if path.startswith("//") and not bpy.data.filepath:
        raise rigging.UserError(f"the {what} {path!r} is relative to the .blend file, which is not saved yet: save "
                                "the file first, or pick a folder")
    return Path(bpy.path.abspath(path))


def export_variants(obj, *, seed, count, directory, fmt="GLB", progress=None):
    """Write `count` random variants of `obj` as files through Blender's own glTF 2.0 / OBJ
    exporters, plus `<name>_values.json` (nothing in the scene changes)."""
    rec = record(obj)
    directory = absolute(directory, "variants folder")
    return exporters.write_variants(obj, rig(obj, rec), seed, count, directory, fmt, progress=progress)
