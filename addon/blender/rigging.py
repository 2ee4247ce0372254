"""Writes a Generate result into Blender data and takes it away again: a Basis shape key and one
key per used meta-handle, one object custom property per handle (soft limits = plausible range,
hard limits wider) and a simple-expression driver from the property to its key, so it runs with
Python auto-run disabled. Shape key i holds V + u_i D_i (u_i = max(|L_i|, |R_i|)) and its driver
divides by u_i: key values stay well inside Blender's [-10, 10] slider clamp."""
import re

import numpy as np

from ..core.rig import hard_limits
from . import animation, store

SLIDER_LIMIT = 10.0  # Blender clamps slider_min/max to [-10, 10]
BASIS = "Basis"
PROP_NAME = re.compile(r"^MH\d{2,} ")  # models.property_name's form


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
    V32 = V.astype(np.float32)
    # One buffer of each kind for every key (fresh arrays of 2M vertices cost more in page
    # faults than the arithmetic); the values are (V + u D) rounded to float32 as ever.
    shifted, co = np.empty_like(V), np.empty(V.shape, dtype=np.float32)
    for j, (h, (lo, hi)) in enumerate(zip(result.handles, result.ranges)):
        u = unit(lo, hi)
        sk = obj.shape_key_add(name=h.prop, from_mix=False)
        sk.slider_min, sk.slider_max = -SLIDER_LIMIT, SLIDER_LIMIT
        sk.value = 0.0  # 4.5 starts new keys at 0, 5.0 at 1
        sk.relative_key = basis
        result.offset_into(j, shifted)
        np.multiply(shifted, u, out=shifted)
        np.add(V, shifted, out=shifted)
        np.copyto(co, shifted, casting="same_kind")
        sk.points.foreach_set("co", co.ravel())  # points: 100x faster than data at 2M vertices
        hmin, hmax = hard_limits(lo, hi)
        entry = {"index": h.index, "name": h.name, "prop": h.prop, "soft": [float(lo), float(hi)],
                 "hard": [hmin, hmax], "unit": u}
        obj[h.prop] = 0.0
        slider(obj, entry)
        _drive(mesh.shape_keys, obj, sk.name, h.prop, u)
        handles.append(entry)
    rec = dict(rec_base, handles=handles, vertex_count=len(mesh.vertices), checksum=store.checksum(V32))
    store.write(obj, rec, result.control_local, result.handle_vectors)
    mesh.update()


def slider(obj, h: dict):
    """The slider's limits and tooltip from its record entry (Generate, rename, repair)."""
    (lo, hi), (hmin, hmax) = h["soft"], h["hard"]
    obj.id_properties_ui(h["prop"]).update(
        min=hmin, max=hmax, soft_min=float(lo), soft_max=float(hi), default=0.0, precision=4,
        description=f"Meta-handle {h['index']} ({h['name']}): plausible range [{lo:.4g}, {hi:.4g}], "
                    f"exaggerate up to [{hmin:.4g}, {hmax:.4g}]",
    )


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


def rename(obj, h: dict, name: str, prop: str):
    """Move handle `h` to the display name `name` and property/shape key name `prop`: the value,
    the slider's limits, its keyframes and the driver come along."""
    old = h["prop"]
    key = obj.data.shape_keys
    new = dict(h, name=name, prop=prop)
    value = obj[old]
    if prop != old:
        obj[prop] = value
    slider(obj, new)
    if prop == old:
        return
    for fc in animation.fcurves(obj):
        if fc.data_path == animation.prop_path(old):
            fc.data_path = animation.prop_path(prop)
    key.key_blocks[old].name = prop  # Blender renames the driver's path with it
    fc = key.animation_data.drivers.find(f'key_blocks["{prop}"].value')
    if fc is not None:
        for var in fc.driver.variables:
            if var.targets[0].data_path == animation.prop_path(old):
                var.targets[0].data_path = animation.prop_path(prop)
    del obj[old]


def rig_names(obj) -> set[str]:
    """Names of the rig's sliders and shape keys found by their form ``MHii name``: how Remove
    finds them when the record cannot be read."""
    names = {k for k in obj.keys() if PROP_NAME.match(k)}
    key = obj.data.shape_keys if obj.type == "MESH" else None
    if key is not None:
        names |= {kb.name for kb in key.key_blocks if PROP_NAME.match(kb.name)}
    return names


def uninstall(obj, *, keep_positions=None):
    """Take the meta-handles away: their shape keys and drivers, sliders and the sliders'
    animation, and the record. The mesh gets `keep_positions` (n x 3) or its Basis back. Shape
    keys that are not the rig's (added after Generate) stay, on the Basis. Works from the names
    alone when the record is unreadable."""
    try:
        names = {h["prop"] for h in store.read(obj)["handles"]} | rig_names(obj)
    except store.BadRecord:
        names = rig_names(obj)
    mesh = obj.data
    key = mesh.shape_keys
    if key is not None:
        ours = [kb for kb in key.key_blocks if kb.name in names]
        others = [kb for kb in key.key_blocks if kb.name not in names and kb.name != BASIS]
        if keep_positions is None and BASIS in key.key_blocks and not others:
            keep_positions = store.key_positions(key.key_blocks[BASIS])
        for kb in ours:
            if key.animation_data is not None:
                key.driver_remove(f'key_blocks["{kb.name}"].value')
        if others:
            for kb in ours:
                obj.shape_key_remove(kb)
            keep_positions = None  # the other keys keep the Basis as their reference
        else:
            obj.shape_key_clear()
    if keep_positions is not None and len(keep_positions) == len(mesh.vertices):
        store.set_positions(mesh, keep_positions)
    paths = {animation.prop_path(n) for n in names}
    for fc in animation.fcurves(obj):
        if fc.data_path in paths:
            animation.remove_fcurve(obj, fc)
    for n in names:
        if n in obj.keys():
            del obj[n]
    store.clear(obj)
    mesh.update()


def problem(obj, rec, *, check="full") -> str | None:
    """Why the stored meta-handles no longer fit the object's mesh, or None when they do.
    `check`: "full" compares the Basis key with its recorded checksum (operators that compute from
    the geometry); "mesh" the mesh positions' checksum (redraws, depsgraph updates); "quick" (the
    operators that only set values, fast at any size) compares the Basis with the mesh positions,
    equal outside Edit Mode unless a script wrote one of them, and does the full check only when
    they differ or the keys were muted because the mesh was edited."""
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
    basis = key.key_blocks[BASIS]
    if check == "quick":
        muted = any(key.key_blocks[h["prop"]].mute for h in rec["handles"])
        if not muted and np.array_equal(store.key_positions32(basis), store.positions32(mesh)):
            return None
        check = "full"
    crc = store.checksum(store.key_positions32(basis)) if check == "full" else store.position_checksum(mesh)
    if crc != rec["checksum"]:
        return f"the Basis of '{name}' was edited since its meta-handles were made. {again}"
    return None


def bad_value(obj, rec) -> str | None:
    """A slider holding something else than a number (a script or a hand edit), or None."""
    for h in rec["handles"]:
        v = obj[h["prop"]]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            shown = repr(v) if isinstance(v, (str, int, float)) else type(v).__name__
            return (f"the slider '{h['name']}' ({h['prop']}) of '{obj.name}' holds {shown}, not a number: "
                    "Reset it (the reset button beside it, or Reset) to set it back to 0")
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
