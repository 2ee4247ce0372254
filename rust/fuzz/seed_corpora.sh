#!/bin/sh
# Seeds corpus/<target>/ from the project's test meshes (files up to 72 KiB: larger ones
# slow libFuzzer down without adding coverage) plus a few small hand-made inputs. fuzz_mesh's
# inputs start with one byte that picks the format: its index in Format::ALL (obj 0, off 1,
# ply 2, stl 3, gltf 4, glb 5).
set -eu
cd "$(dirname "$0")"
meshes=../../tests/data/meshes
mkdir -p corpus/fuzz_mesh
seed() { # format index, files...
    index=$1
    shift
    for file in "$@"; do
        if [ -f "$file" ] && [ "$(wc -c < "$file")" -le 73728 ]; then
            { printf "\\$(printf %03o "$index")"; cat "$file"; } > "corpus/fuzz_mesh/$index-$(basename "$file")"
        fi
    done
}
seed 0 "$meshes"/*/*.obj
seed 1 "$meshes"/*/*.off
seed 2 "$meshes"/*/*.ply
seed 3 "$meshes"/*/*.stl
seed 5 "$meshes"/gltf/*.glb "$meshes"/gltf/*.gltf
# The .gltf fixture with its buffer embedded as a data URI (from bytes, external files
# cannot be read).
python3 - "$meshes/gltf" corpus/fuzz_mesh/4-two_nodes_embedded.gltf <<'PY'
import base64, json, pathlib, sys
folder, out = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
document = json.loads((folder / "two_nodes.gltf").read_text())
data = base64.b64encode((folder / "two_nodes.bin").read_bytes()).decode()
document["buffers"][0]["uri"] = "data:application/octet-stream;base64," + data
out.write_bytes(bytes([4]) + json.dumps(document).encode())
PY
mkdir -p corpus/fuzz_medit
printf 'MeshVersionFormatted 1\nDimension 3\nVertices\n4\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\nTetrahedra\n1\n1 2 3 4 0\nEnd\n' \
    > corpus/fuzz_medit/one_tet.mesh
printf 'MeshVersionFormatted 2\nDimension\n3\nVertices 5\n0 0 0 1 1 0 0 1 0 1 0 1 0 0 1 1 1 1 1 1\nEdges\n1\n1 2 0\nTriangles\n1\n1 2 3 0\nTetrahedra\n2\n1 2 3 4 0\n2 3 4 5 0\nCorners 1 1\nEnd\n' \
    > corpus/fuzz_medit/sections.mesh
