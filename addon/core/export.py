"""Mesh files for variants, written without bpy (so exports never touch the scene): Wavefront
OBJ (polygons kept) and binary glTF 2.0 (.glb, triangles)."""
import json
import struct
from pathlib import Path

import numpy as np

FORMATS = ("GLB", "OBJ")
SUFFIX = {"GLB": ".glb", "OBJ": ".obj"}


def write_obj(path, positions, polygons, name="variant"):
    """`polygons`: a list of vertex index sequences (0-based)."""
    lines = [f"o {name}\n"]
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in np.asarray(positions, dtype=np.float64)]
    lines += ["f " + " ".join(str(int(i) + 1) for i in poly) + "\n" for poly in polygons]
    Path(path).write_text("".join(lines))


def write_glb(path, positions, triangles, name="variant"):
    pos = np.ascontiguousarray(positions, dtype=np.float32)
    tri = np.ascontiguousarray(triangles, dtype=np.uint32).reshape(-1)
    pos_bytes, idx_bytes = pos.tobytes(), tri.tobytes()
    binary = pos_bytes + idx_bytes
    binary += b"\0" * (-len(binary) % 4)
    doc = {
        "asset": {"version": "2.0", "generator": "metahandles"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": name}],
        "meshes": [{"name": name, "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
        "buffers": [{"byteLength": len(binary)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(pos_bytes), "target": 34962},
            {"buffer": 0, "byteOffset": len(pos_bytes), "byteLength": len(idx_bytes), "target": 34963},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3",
             "min": pos.min(axis=0).tolist(), "max": pos.max(axis=0).tolist()},
            {"bufferView": 1, "componentType": 5125, "count": int(tri.size), "type": "SCALAR"},
        ],
    }
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    total = 12 + 8 + len(js) + 8 + len(binary)
    with open(path, "wb") as f:
        f.write(struct.pack("<4sII", b"glTF", 2, total))
        f.write(struct.pack("<I4s", len(js), b"JSON") + js)
        f.write(struct.pack("<I4s", len(binary), b"BIN\0") + binary)


def write(path, fmt, positions, polygons, triangles, name="variant"):
    if fmt == "OBJ":
        write_obj(path, positions, polygons, name)
    elif fmt == "GLB":
        write_glb(path, positions, triangles, name)
    else:
        raise ValueError(f"export format must be one of {', '.join(FORMATS)}, not {fmt!r}")


def write_variants(rig, seed, count, directory, fmt, polygons, triangles, stem="variant", progress=None):
    """Files `<stem>_<j>.<ext>` for `count` variants plus `<stem>_values.json` (the values of
    each, by handle name, and the seed to make them again). Returns the mesh file paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths, table = [], []
    digits = len(str(max(count - 1, 0)))
    for j, (values, positions) in enumerate(rig.variants(seed, count)):
        p = directory / f"{stem}_{j:0{digits}d}{SUFFIX[fmt]}"
        write(p, fmt, positions, polygons, triangles, name=p.stem)
        paths.append(p)
        table.append({"file": p.name, "values": dict(zip(rig.names, map(float, values)))})
        if progress:
            progress(j + 1, count)
    (directory / f"{stem}_values.json").write_text(json.dumps({"seed": seed, "variants": table}, indent=1))
    return paths
