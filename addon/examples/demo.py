"""The main job, headless: meta-handles on the sample chair, a contact sheet (every meta-handle
at the low end of its plausible range, 0 and the high end, rendered with Workbench) and a .blend.

    python addon/examples/demo.py --zip dist/metahandles-0.1.0-linux-x64.zip --out out/demo
    blender -b -P addon/examples/demo.py -- --out out/demo      (extension already installed)

Uses the shipped chair model (addon/models/chair.safetensors) unless --model names another file;
--mesh takes an OBJ instead of the built-in sample chair (a multi-part chair of boxes, Z up)."""
import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import extension  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
CHAIR_MODEL = os.path.normpath(os.path.join(HERE, "..", "models", "chair.safetensors"))
TILE = 192


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default="out/demo")
    p.add_argument("--model", default=CHAIR_MODEL)
    p.add_argument("--mesh", help="an OBJ file instead of the sample chair")
    p.add_argument("--up", default="Z", help="the mesh's up axis")
    p.add_argument("--zip", help="install this extension zip first (plain Python with the bpy module)")
    args = p.parse_args(extension.script_args())
    if not os.path.isfile(args.model):
        sys.exit(f"error: the model file {args.model} is missing (the trained chair model ships there; "
                 "or pass --model FILE)")
    if args.zip:
        extension.isolate_user_folder()
    import bpy

    extension.load(args.zip)
    os.makedirs(args.out, exist_ok=True)
    bpy.ops.wm.read_homefile(use_empty=True)
    obj = import_obj(bpy, args.mesh) if args.mesh else sample_chair(bpy)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    t0 = time.perf_counter()
    bpy.ops.metahandles.generate(model=os.path.abspath(args.model), up_axis=args.up)
    rec = json.loads(obj["_metahandles"]["record"])
    print(f"generated {len(rec['handles'])} meta-handles on '{obj.name}' ({len(obj.data.vertices)} vertices) "
          f"in {time.perf_counter() - t0:.2f} s")
    sheet = contact_sheet(bpy, obj, rec, args.out)
    blend = os.path.abspath(os.path.join(args.out, f"{obj.name}.blend"))
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    print(f"contact sheet: {sheet}\nblend file: {blend}")


def sample_chair(bpy):
    import bmesh
    from mathutils import Matrix

    bm = bmesh.new()
    leg, back = 0.45, 0.5
    parts = [((0, 0, leg), (0.5, 0.5, 0.06)), ((0, 0.23, leg + back / 2), (0.5, 0.04, back))]
    parts += [((sx * 0.21, sy * 0.21, leg / 2), (0.05, 0.05, leg)) for sx in (-1, 1) for sy in (-1, 1)]
    for (x, y, z), (w, d, h) in parts:
        bmesh.ops.create_cube(bm, size=1.0, matrix=Matrix.Translation((x, y, z)) @ Matrix.Diagonal((w, d, h, 1)))
    bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=4, use_grid_fill=True)
    me = bpy.data.meshes.new("chair")
    bm.to_mesh(me)
    bm.free()
    obj = bpy.data.objects.new("chair", me)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def import_obj(bpy, path):
    before = set(bpy.data.objects)
    bpy.ops.wm.obj_import(filepath=os.path.abspath(path), forward_axis="Y", up_axis="Z",
                          use_split_objects=False, use_split_groups=False)
    return (set(bpy.data.objects) - before).pop()


def setup_render(bpy, obj):
    import numpy as np
    from mathutils import Vector

    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x = scene.render.resolution_y = TILE
    scene.render.image_settings.file_format = "PNG"
    scene.display.shading.light = "STUDIO"
    scene.display.shading.color_type = "SINGLE"
    scene.display.shading.show_object_outline = True
    co = np.array([v.co for v in obj.data.vertices])
    lo, hi = co.min(axis=0), co.max(axis=0)
    center, size = Vector((lo + hi) / 2), float(np.linalg.norm(hi - lo))
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(cam)
    direction = Vector((1.0, -1.6, 0.8)).normalized()
    cam.location = center + direction * size * 1.6
    cam.rotation_euler = (-direction).to_track_quat("-Z", "Y").to_euler()
    cam.data.lens = 50
    scene.camera = cam
    label = bpy.data.objects.new("label", bpy.data.curves.new("label", "FONT"))
    scene.collection.objects.link(label)
    label.parent = cam  # placed in camera space: bottom left of the frame, in front of the chair
    d = size
    label.location = (-0.35 * d, -0.35 * d, -d)
    label.data.size = 0.04 * d
    return cam, label


def contact_sheet(bpy, obj, rec, out):
    """Rows: meta-handles; columns: L, 0, R. One PNG."""
    import numpy as np

    cam, label = setup_render(bpy, obj)
    tmp = os.path.join(out, "tile.png")
    rows = []
    for h in rec["handles"]:
        tiles = []
        for value in (h["soft"][0], 0.0, h["soft"][1]):
            for g in rec["handles"]:
                obj[g["prop"]] = 0.0
            obj[h["prop"]] = value
            obj.update_tag()
            label.data.body = f"{h['name']} = {value:.3g}"
            bpy.context.scene.render.filepath = tmp
            bpy.ops.render.render(write_still=True)
            img = bpy.data.images.load(tmp, check_existing=False)
            tiles.append(np.array(img.pixels[:], dtype=np.float32).reshape(TILE, TILE, 4))
            bpy.data.images.remove(img)
        rows.append(np.concatenate(tiles, axis=1))
    os.remove(tmp)
    for g in rec["handles"]:
        obj[g["prop"]] = 0.0
    pixels = np.concatenate(rows[::-1], axis=0)  # Blender images start at the bottom row
    sheet = bpy.data.images.new("contact_sheet", pixels.shape[1], pixels.shape[0], alpha=True)
    sheet.pixels.foreach_set(pixels.ravel())
    path = os.path.abspath(os.path.join(out, "contact_sheet.png"))
    sheet.filepath_raw = path
    sheet.file_format = "PNG"
    sheet.save()
    bpy.data.images.remove(sheet)
    bpy.data.objects.remove(label)
    return path


if __name__ == "__main__":
    main()
