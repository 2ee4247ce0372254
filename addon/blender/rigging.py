"""Writes a Generate result into Blender data and takes it away again: a Basis shape key and one
key per used meta-handle, one object custom property per handle (soft limits = plausible range,
hard limits wider) and a simple-expression driver from the property to its key, so it runs with
Python auto-run disabled. Shape key i holds V + u_i D_i (u_i = max(|L_i|, |R_i|)) and its driver
divides by u_i: key values stay well inside Blender's [-10, 10] slider clamp."""
import numpy as np

from ..core.rig import hard_limits
from . import animation, store

SLIDER_LIMIT = 10.0  # Blender clamps slider_min/max to [-10, 10]
BASIS = "Basis"


class UserError(Exception):
    """A problem the user can act on: reported as is, nothing changed."""


def unit(lo: float, hi: float) -> float:
    u = max(abs(lo), abs(hi))
    return u if u > 0 else 1.0


def install(obj, result, rec_base: dict):
    """Replace any previous meta-handles of `obj` with `result` (a core.pipeline.Result)."""
    if store.has(obj):
        uninstall(obj)
    mesh = obj.data
    V = store.positions(mesh)
    basis = obj.shape_key_add(name=BASIS, from_mix=False)
    basis.value = 0.0
    handles = []
    for h, (lo, hi), D in zip(result.handles, result.ranges, result.offsets):
        u = unit(lo, hi)
        sk = obj.shape_key_add(name=h.prop, from_mix=False)
        sk.slider_min, sk.slider_max = -SLIDER_LIMIT, SLIDER_LIMIT
        sk.value = 0.0  # 4.5 starts new keys at 0, 5.0 at 1
        sk.relative_key = basis
        sk.data.foreach_set("co", (V + u * D).astype(np.float32).ravel())
        hmin, hmax = hard_limits(lo, hi)
        obj[h.prop] = 0.0
        obj.id_properties_ui(h.prop).update(
            min=hmin, max=hmax, soft_min=float(lo), soft_max=float(hi), default=0.0, precision=4,
            description=f"Meta-handle {h.index} ({h.name}): plausible range [{lo:.4g}, {hi:.4g}], "
                        f"exaggerate up to [{hmin:.4g}, {hmax:.4g}]",
        )
        _drive(mesh.shape_keys, obj, sk.name, h.prop, u)
        handles.append({"index": h.index, "name": h.name, "prop": h.prop, "soft": [float(lo), float(hi)],
                        "hard": [hmin, hmax], "unit": u})
    rec = dict(rec_base, handles=handles, vertex_count=len(mesh.vertices), checksum=store.checksum(V))
    store.write(obj, rec, result.control_local, result.handle_vectors)
    mesh.update()


def _drive(key, obj, key_name, prop, u):
    fc = key.driver_add(f'key_blocks["{key_name}"].value')
    for m in list(fc.modifiers):
        fc.modifiers.remove(m)
    d = fc.driver
    d.type = "SCRIPTED"
    var = d.variables.new()
    var.name = "a"
    var.type = "SINGLE_PROP"
    var.targets[0].id_type = "OBJECT"
    var.targets[0].id = obj
    var.targets[0].data_path = animation.prop_path(prop)
    d.expression = f"a*{1.0 / u!r}"
    if not d.is_simple_expression:  # would need Python auto-run: never ship that
        raise RuntimeError(f"driver expression {d.expression!r} is not a simple expression")


def uninstall(obj, *, keep_positions=None):
    """Take the meta-handles away. The mesh gets `keep_positions` (n x 3) or its Basis back."""
    rec = store.read(obj)
    mesh = obj.data
    key = mesh.shape_keys
    if keep_positions is None and key is not None and BASIS in key.key_blocks:
        keep_positions = store.key_positions(key.key_blocks[BASIS])
    if key is not None:
        obj.shape_key_clear()
    if keep_positions is not None and len(keep_positions) == len(mesh.vertices):
        mesh.vertices.foreach_set("co", np.asarray(keep_positions, dtype=np.float64).ravel())
    paths = {animation.prop_path(h["prop"]) for h in rec["handles"]}
    for fc in animation.fcurves(obj):
        if fc.data_path in paths:
            animation.remove_fcurve(obj, fc)
    for h in rec["handles"]:
        if h["prop"] in obj.keys():
            del obj[h["prop"]]
    store.clear(obj)
    mesh.update()


def problem(obj, rec, *, full=True) -> str | None:
    """Why the stored meta-handles no longer fit the object's mesh, or None when they do. `full`
    compares the Basis key itself (what operators do); otherwise the mesh positions (cheap: for
    redraws and depsgraph updates)."""
    mesh = obj.data
    key = mesh.shape_keys
    name = obj.name
    again = "Generate again, or Remove them"
    if len(mesh.vertices) != rec["vertex_count"]:
        return (f"'{name}' has {len(mesh.vertices)} vertices but its meta-handles were made for "
                f"{rec['vertex_count']}: the mesh was edited. {again}")
    if key is None or BASIS not in key.key_blocks:
        return f"'{name}' lost its Basis shape key. {again}"
    missing = [h["prop"] for h in rec["handles"] if h["prop"] not in key.key_blocks or h["prop"] not in obj.keys()]
    if missing:
        return f"'{name}' lost the shape key or property of {', '.join(missing)}. {again}"
    crc = store.checksum(store.key_positions(key.key_blocks[BASIS])) if full else store.position_checksum(mesh)
    if crc != rec["checksum"]:
        return f"the Basis of '{name}' was edited since its meta-handles were made. {again}"
    return None


def mute(obj, rec, muted: bool):
    """Mute the handle keys of a mesh they no longer fit: better no deformation than a wrong one."""
    key = obj.data.shape_keys
    if key is None:
        return
    for h in rec["handles"]:
        sk = key.key_blocks.get(h["prop"])
        if sk is not None and sk.mute != muted:
            sk.mute = muted
