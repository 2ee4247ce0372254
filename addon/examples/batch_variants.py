"""Write N random variants of an object with meta-handles as mesh files (the scene is not touched).

    blender -b chair.blend -P batch_variants.py -- --n 100 --seed 7 --out dir
    python batch_variants.py --blend chair.blend --n 100 --seed 7 --out dir [--zip metahandles.zip]

The object is --object NAME, else the active object, else the first one with meta-handles.
`dir/<object>_values.json` records the seed and every variant's values."""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import extension  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=int, default=100, help="number of variants")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--format", choices=["GLB", "OBJ"], default="GLB")
    p.add_argument("--object", help="object name (default: active, or first with meta-handles)")
    p.add_argument("--blend", help="open this .blend first (plain Python with the bpy module)")
    p.add_argument("--zip", help="install this extension zip first (plain Python with the bpy module)")
    args = p.parse_args(extension.script_args())
    if args.zip:
        extension.isolate_user_folder()
    import bpy

    ext = extension.load(args.zip)
    if args.blend:
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend), load_ui=False)
    obj = pick(bpy, ext, args.object)
    t0 = time.perf_counter()

    def progress(done, total):
        print(f"\rvariant {done}/{total}", end="" if done < total else "\n", flush=True)

    try:
        paths = ext.blender.api.export_variants(obj, seed=args.seed, count=args.n, directory=args.out,
                                                fmt=args.format, progress=progress)
    except ext.blender.rigging.UserError as e:
        sys.exit(f"error: {e}")
    print(f"wrote {len(paths)} {args.format} variants of '{obj.name}' (seed {args.seed}) to {args.out} "
          f"in {time.perf_counter() - t0:.2f} s")


def pick(bpy, ext, name):
    if name:
        obj = bpy.data.objects.get(name)
        if obj is None:
            sys.exit(f"error: no object named {name!r}")
        return obj
    has = ext.blender.store.has
    active = bpy.context.view_layer.objects.active
    if active is not None and has(active):
        return active
    for obj in bpy.data.objects:
        if has(obj):
            return obj
    sys.exit("error: no object with meta-handles in this file: Generate them first")


if __name__ == "__main__":
    main()
