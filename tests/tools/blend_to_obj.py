"""Turn .blend files into OBJ files that `metahandles dataset folder --frame z-up` imports.

Each .blend becomes one OBJ: every mesh object of its scene, modifiers applied, in world
coordinates (Blender's frame is the datasets': Z up, front towards -Y). With --long-side-x a
shape whose footprint is longer along Y than along X is turned a quarter about Z, so that tables
and desks face -Y with their long side, as the Sweet Home 3D and procedural tables do.

Run it with the `bpy` package from PyPI (no Blender install needed):

    python tests/tools/blend_to_obj.py SRC_DIR OUT_DIR [--long-side-x] [--match Table --match Desk]
"""

import argparse
import sys
from pathlib import Path

import bpy


def scene_mesh(path):
    """Vertices and polygons of every mesh object of the .blend at `path`, in world coordinates."""
    bpy.ops.wm.open_mainfile(filepath=str(path))
    depsgraph = bpy.context.evaluated_depsgraph_get()
    vertices, polygons = [], []
    for ob in bpy.context.scene.objects:
        if ob.type != "MESH":
            continue
        evaluated = ob.evaluated_get(depsgraph)
        mesh = evaluated.to_mesh()
        base = len(vertices)
        vertices += [tuple(ob.matrix_world @ v.co) for v in mesh.vertices]
        polygons += [[base + i for i in p.vertices] for p in mesh.polygons]
        evaluated.to_mesh_clear()
    return vertices, polygons


def long_side_along_x(vertices):
    """The vertices turned +90 degrees about Z when the footprint is longer along Y."""
    xs, ys = [v[0] for v in vertices], [v[1] for v in vertices]
    if max(ys) - min(ys) <= max(xs) - min(xs):
        return vertices, False
    return [(y, -x, z) for x, y, z in vertices], True


def write_obj(path, vertices, polygons, comment):
    with open(path, "w") as out:
        out.write(f"# {comment}\n")
        out.writelines(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in vertices)
        out.writelines("f " + " ".join(str(i + 1) for i in p) + "\n" for p in polygons)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("src", type=Path, help="folder of .blend files")
    parser.add_argument("out", type=Path, help="folder for the OBJ files")
    parser.add_argument("--long-side-x", action="store_true", help="turn shapes longer along Y a quarter about Z")
    parser.add_argument("--match", action="append", default=[], help="keep only files whose name contains this")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    blends = sorted(p for p in args.src.glob("*.blend") if not args.match or any(m in p.name for m in args.match))
    if not blends:
        sys.exit(f"no .blend files in {args.src}" + (f" matching {args.match}" if args.match else ""))
    for blend in blends:
        vertices, polygons = scene_mesh(blend)
        if not polygons:
            print(f"{blend.name}: no mesh, skipped")
            continue
        turned = False
        if args.long_side_x:
            vertices, turned = long_side_along_x(vertices)
        write_obj(args.out / (blend.stem + ".obj"), vertices, polygons, f"from {blend.name}")
        print(f"{blend.name}: {len(vertices)} vertices, {len(polygons)} polygons" + (", turned" if turned else ""))


if __name__ == "__main__":
    main(sys.argv[1:])
