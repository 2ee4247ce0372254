#!/bin/sh
# Seeds corpus/<target>/ from the project's test meshes (files up to 72 KiB: larger ones
# slow libFuzzer down without adding coverage) plus a few small hand-made inputs.
set -eu
cd "$(dirname "$0")"
meshes=../../tests/data/meshes
seed() { # target, files...
    target=$1
    shift
    mkdir -p "corpus/$target"
    for file in "$@"; do
        if [ -f "$file" ] && [ "$(wc -c < "$file")" -le 73728 ]; then
            cp "$file" "corpus/$target/"
        fi
    done
}
seed fuzz_obj "$meshes"/*/*.obj
seed fuzz_off "$meshes"/*/*.off
seed fuzz_ply "$meshes"/*/*.ply
seed fuzz_stl "$meshes"/*/*.stl
seed fuzz_gltf "$meshes"/gltf/*.glb "$meshes"/gltf/*.gltf
# The .gltf fixture with its buffer embedded as a data URI (from bytes, external files
# cannot be read).
python3 - "$meshes/gltf" corpus/fuzz_gltf/two_nodes_embedded.gltf <<'PY'
import base64, json, pathlib, sys
folder, out = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
document = json.loads((folder / "two_nodes.gltf").read_text())
data = base64.b64encode((folder / "two_nodes.bin").read_bytes()).decode()
document["buffers"][0]["uri"] = "data:application/octet-stream;base64," + data
out.write_text(json.dumps(document))
PY
mkdir -p corpus/fuzz_medit
printf 'MeshVersionFormatted 1\nDimension 3\nVertices\n4\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\nTetrahedra\n1\n1 2 3 4 0\nEnd\n' \
    > corpus/fuzz_medit/one_tet.mesh
printf 'MeshVersionFormatted 2\nDimension\n3\nVertices 5\n0 0 0 1 1 0 0 1 0 1 0 1 0 0 1 1 1 1 1 1\nEdges\n1\n1 2 0\nTriangles\n1\n1 2 3 0\nTetrahedra\n2\n1 2 3 4 0\n2 3 4 5 0\nCorners 1 1\nEnd\n' \
    > corpus/fuzz_medit/sections.mesh
