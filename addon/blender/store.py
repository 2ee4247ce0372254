"""What Generate leaves on an object, kept in the .blend: a hidden object property
``_metahandles`` (a group: a JSON record plus the arrays the overlay draws). Read back by name,
never kept as a bpy reference (undo and file loads invalidate those). A record that is not what
Generate wrote (hand-edited, replaced, cut short) is a ``BadRecord`` naming what is wrong, never
a raw TypeError deep in an operator."""
import json
import zlib

import numpy as np

from ..core import frames

KEY = "_metahandles"
FORMAT = 2  # 2: the model by name/path + sha256 ("model"), presets; 1 had "model_path"


class BadRecord(ValueError):
    """The record cannot be used: operators report this; Remove still works (by names)."""


def positions(mesh) -> np.ndarray:
    """The mesh's vertex positions (through the position attribute: 10x faster than vertices)."""
    return positions32(mesh).reshape(-1, 3).astype(np.float64)


def set_positions(mesh, points):
    """Write the vertex positions (the position attribute's fast path); the caller updates."""
    flat = np.ascontiguousarray(points, dtype=np.float32).ravel()
    if mesh.is_editmode:
        mesh.vertices.foreach_set("co", flat)
    else:
        mesh.attributes["position"].data.foreach_set("vector", flat)


def key_positions(key_block) -> np.ndarray:
    """A shape key's coordinates, through ``points`` (100x faster than ``data`` at 2M vertices)."""
    co = np.empty(len(key_block.points) * 3, dtype=np.float32)
    key_block.points.foreach_get("co", co)
    return co.reshape(-1, 3).astype(np.float64)


def key_positions32(key_block) -> np.ndarray:
    co = np.empty(len(key_block.points) * 3, dtype=np.float32)
    key_block.points.foreach_get("co", co)
    return co


def positions32(mesh) -> np.ndarray:
    """Flat float32 positions, through the position attribute (10x faster than vertices), which
    Edit Mode does not have (there the vertices were synced by update_from_editmode)."""
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    if mesh.is_editmode:
        mesh.vertices.foreach_get("co", co)
    else:
        mesh.attributes["position"].data.foreach_get("vector", co)
    return co


def position_checksum(mesh) -> int:
    """checksum() of the mesh's own positions. Outside Edit Mode they equal the Basis, except after
    a script writes the key's data directly."""
    return zlib.crc32(positions32(mesh).tobytes())


def checksum(points: np.ndarray) -> int:
    """crc32 of the float32 coordinates: any edit of the Basis changes it."""
    return zlib.crc32(np.ascontiguousarray(points, dtype=np.float32).tobytes())


def has(obj) -> bool:
    return obj is not None and KEY in obj.keys()


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x)


def _pair(x) -> bool:
    return isinstance(x, list) and len(x) == 2 and all(map(_number, x))


def _check_handle(h) -> str | None:
    if not isinstance(h, dict):
        return "a handle entry is not a table"
    if not (isinstance(h.get("index"), int) and isinstance(h.get("name"), str) and isinstance(h.get("prop"), str)):
        return "a handle entry has no index, name or property"
    if not (_pair(h.get("soft")) and _pair(h.get("hard")) and _number(h.get("unit")) and h["unit"] > 0):
        return f"handle {h['prop']!r} has no usable range"
    return None


def _check(rec) -> str | None:
    """What is wrong with a decoded record, or None."""
    if not isinstance(rec, dict):
        return f"it holds {type(rec).__name__}, not a table"
    hs = rec.get("handles")
    if not isinstance(hs, list) or not hs:
        return "it has no handle table"
    for h in hs:
        why = _check_handle(h)
        if why:
            return why
    if len({h["prop"] for h in hs}) != len(hs):
        return "two handles share a property"
    for k in ("vertex_count", "checksum", "seed"):
        if not isinstance(rec.get(k), int):
            return f"{k!r} is missing or not a whole number"
    if rec.get("up_axis") not in frames.AXIS_CHOICES:
        return "'up_axis' is missing or unknown"
    if rec.get("front_axis", frames.AUTO) not in frames.AXIS_CHOICES:
        return "'front_axis' is unknown"
    if "rotation" in rec and not _is_rotation(rec["rotation"]):
        return "'rotation' is not a 3x3 rotation"
    cv = rec.get("control_vertices")
    if not isinstance(cv, list) or not all(isinstance(i, int) and i >= 0 for i in cv):
        return "'control_vertices' is not a list of vertex indices"
    if not isinstance(rec.get("model"), dict):
        return "it does not say which model made it"
    if not isinstance(rec.get("presets", {}), dict):
        return "'presets' is not a table"
    return None


def _is_rotation(value) -> bool:
    try:
        r = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    return r.shape == (3, 3) and bool(np.allclose(r @ r.T, np.eye(3), atol=1e-6))


def _upgrade(rec):
    """Records of format 1 named the model by absolute path only."""
    if isinstance(rec, dict) and "model" not in rec and isinstance(rec.get("model_path"), str):
        from pathlib import Path

        p = Path(rec.pop("model_path"))
        shipped = p.parent.name == "models" and p.parent.parent.name == "metahandles"
        rec["model"] = {"name": p.stem if shipped else "", "path": "" if shipped else str(p), "relative": "",
                        "sha256": ""}
    if isinstance(rec, dict):
        rec.setdefault("presets", {})
        rec.setdefault("resolution", 0)
    return rec


def _raw(obj) -> dict:
    group = obj[KEY]
    try:
        text = group["record"]
    except (KeyError, TypeError, IndexError):
        raise BadRecord(f"it is a {type(group).__name__}, not the group Generate writes") from None
    if not isinstance(text, str):
        raise BadRecord("its 'record' is not text")
    try:
        rec = _upgrade(json.loads(text))
    except ValueError as e:
        raise BadRecord(f"its 'record' is not JSON ({e})") from None
    why = _check(rec)
    if why:
        raise BadRecord(why)
    return rec


def _fail(obj, e) -> BadRecord:
    return BadRecord(f"the meta-handles record of '{obj.name}' is unreadable: {e}. Remove them (the sliders, "
                     "shape keys and drivers go, the mesh is kept) and Generate again")


def read(obj) -> dict:
    try:
        rec = _raw(obj)
        group = obj[KEY]
        k = len(rec["handles"])
        rec["control_local"] = np.array(group["control_local"], dtype=np.float64).reshape(-1, 3)
        rec["handle_vectors"] = np.array(group["handle_vectors"], dtype=np.float64).reshape(k, -1, 3)
        if rec["handle_vectors"].shape[1] != len(rec["control_local"]):
            raise BadRecord("its control points and handle vectors do not agree")
    except BadRecord as e:
        raise _fail(obj, e) from None
    except (KeyError, TypeError, ValueError) as e:
        raise _fail(obj, f"its arrays are damaged ({e})") from None
    return rec


def write(obj, rec: dict, control_local, handle_vectors):
    small = {k: v for k, v in rec.items() if k not in ("control_local", "handle_vectors")}
    small["format"] = FORMAT
    obj[KEY] = {
        "record": json.dumps(small),
        "control_local": np.asarray(control_local, dtype=np.float64).ravel().tolist(),
        "handle_vectors": np.asarray(handle_vectors, dtype=np.float64).ravel().tolist(),
    }


def update(obj, **fields):
    """Change fields of the JSON record (seed shown by Randomize, presets, names, ...)."""
    try:
        rec = _raw(obj)
    except BadRecord as e:
        raise _fail(obj, e) from None
    rec.update(fields)
    rec["format"] = FORMAT
    obj[KEY]["record"] = json.dumps(rec)


def clear(obj):
    if KEY in obj.keys():
        del obj[KEY]
