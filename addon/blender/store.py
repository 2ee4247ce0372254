"""What Generate leaves on an object, kept in the .blend: a hidden object property
``_metahandles`` (a group: a JSON record plus the arrays the overlay draws). Read back by name,
never kept as a bpy reference (undo and file loads invalidate those)."""
import json
import zlib

import numpy as np

KEY = "_metahandles"
FORMAT = 1


def positions(mesh) -> np.ndarray:
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
    mesh.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def key_positions(key_block) -> np.ndarray:
    co = np.empty(len(key_block.data) * 3, dtype=np.float32)
    key_block.data.foreach_get("co", co)
    return co.reshape(-1, 3).astype(np.float64)


def position_checksum(mesh) -> int:
    """checksum() of the mesh's own positions, through the position attribute's fast path (the
    Basis key's data has none: 10-20x slower at 100k vertices). Outside Edit Mode they equal the
    Basis, except after a script writes the key's data directly."""
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.attributes["position"].data.foreach_get("vector", co)
    return zlib.crc32(co.tobytes())


def checksum(points: np.ndarray) -> int:
    """crc32 of the float32 coordinates: any edit of the Basis changes it."""
    return zlib.crc32(np.ascontiguousarray(points, dtype=np.float32).tobytes())


def has(obj) -> bool:
    return obj is not None and KEY in obj.keys()


def read(obj) -> dict:
    group = obj[KEY]
    rec = json.loads(group["record"])
    rec["control_local"] = np.array(group["control_local"], dtype=np.float64).reshape(-1, 3)
    rec["handle_vectors"] = np.array(group["handle_vectors"], dtype=np.float64).reshape(len(rec["handles"]), -1, 3)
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
    """Change fields of the JSON record (seed shown by Randomize, ...)."""
    group = obj[KEY]
    rec = json.loads(group["record"])
    rec.update(fields)
    group["record"] = json.dumps(rec)


def clear(obj):
    if KEY in obj.keys():
        del obj[KEY]
