#!/usr/bin/env python3
"""Writes the glTF fixtures beside this script: two_nodes.gltf (+ its external buffer
two_nodes.bin) and two_nodes.glb, the same scene in both forms.

The scene: one quad mesh (4 vertices, 2 triangles, uint16 indices) instanced by two nodes.
Node 0 translates it by (2, 0, 0). Node 1 rotates 90 degrees about +z and has a child,
node 2, which scales by 2 and then translates by (0, 0, 1). So node 2's instance is
p -> Rz90(2 p + (0, 0, 1)). rust/core/tests/mesh_files.rs checks exactly this.

Run: python3 make_fixtures.py (standard library only).
"""
import json
import math
import pathlib
import struct

HERE = pathlib.Path(__file__).resolve().parent

positions = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
indices = [0, 1, 2, 0, 2, 3]
binary = b"".join(struct.pack("<3f", *p) for p in positions)  # 48 bytes
binary += struct.pack("<6H", *indices)  # 12 bytes, total 60: a multiple of 4

s = math.sqrt(0.5)
document = {
    "asset": {"version": "2.0", "generator": "metahandles tests/data/meshes/gltf/make_fixtures.py"},
    "buffers": [{"byteLength": len(binary)}],
    "bufferViews": [
        {"buffer": 0, "byteOffset": 0, "byteLength": 48, "target": 34962},
        {"buffer": 0, "byteOffset": 48, "byteLength": 12, "target": 34963},
    ],
    "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
         "min": [0, 0, 0], "max": [1, 1, 0]},
        {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"},
    ],
    "meshes": [{"name": "quad", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
    "nodes": [
        {"name": "moved", "mesh": 0, "translation": [2, 0, 0]},
        {"name": "turned", "rotation": [0, 0, s, s], "children": [2]},
        {"name": "scaled", "mesh": 0, "translation": [0, 0, 1], "scale": [2, 2, 2]},
    ],
    "scenes": [{"nodes": [0, 1]}],
    "scene": 0,
}

# .gltf with an external buffer file.
external = json.loads(json.dumps(document))
external["buffers"][0]["uri"] = "two_nodes.bin"
(HERE / "two_nodes.gltf").write_text(json.dumps(external, indent=1) + "\n")
(HERE / "two_nodes.bin").write_bytes(binary)

# .glb: header, JSON chunk (space-padded), BIN chunk.
text = json.dumps(document).encode()
text += b" " * (-len(text) % 4)
glb = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text) + 8 + len(binary))
glb += struct.pack("<I4s", len(text), b"JSON") + text
glb += struct.pack("<I4s", len(binary), b"BIN\0") + binary
(HERE / "two_nodes.glb").write_bytes(glb)
