"""Benchmark of the Blender extension (not a test): Generate on chairs of about 5k, 20k and 100k
vertices, and frame evaluation with 15 driven, keyframed shape keys at 100k vertices.

    .venv-bpy45/bin/python tests/bench/bench_blender.py [--zip dist/metahandles-0.1.0-linux-x64.zip]

Uses an untrained model (inference costs the same as a trained one's)."""
import argparse
import os
import pathlib
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "blender"))
sys.path.insert(0, str(ROOT / "addon" / "examples"))
import extension  # noqa: E402

# subdivision cuts of the six boxes of the test chair -> about 5k, 20k, 100k vertices
SIZES = {"5k": 11, "20k": 23, "100k": 52}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--zip", default=str(ROOT / "dist" / "metahandles-0.1.0-linux-x64.zip"))
    p.add_argument("--frames", type=int, default=100)
    args = p.parse_args()
    extension.isolate_user_folder()
    import bpy
    import numpy as np

    ext = extension.load(args.zip)
    import mhtest

    import metahandles

    model = pathlib.Path(tempfile.mkdtemp()) / "untrained.safetensors"
    metahandles.init_model(seed=0).save(model)
    pipeline, meshdata = ext.core.pipeline, ext.blender.meshdata
    print(f"bpy {bpy.app.version_string}, {os.cpu_count()} cores")
    print("| mesh | vertices | Generate (operator) | weld + W alone (native) | handles alone (network) |")
    print("|---|---|---|---|---|")
    cases = [(f"box chair {label}", lambda c=cuts, name=label: mhtest.chair(f"chair{name}", cuts=c)) for label, cuts in SIZES.items()]
    cases += [(f"fertility x{4 ** k}", lambda k=k: real_mesh(bpy, metahandles, "fertility.off", k)) for k in range(3)]
    for label, make in cases:
        bpy.ops.wm.read_homefile(use_empty=True)
        obj = make()
        mhtest.activate(obj)
        V, T = mhtest.positions(obj.data), meshdata.triangles(obj.data)
        t0 = time.perf_counter()
        bpy.ops.metahandles.generate(model=str(model))
        t_op = time.perf_counter() - t0
        t0 = time.perf_counter()
        an = pipeline.analyze(V, T)
        t_w = time.perf_counter() - t0
        m = ext.core.models.MODELS.load(model)
        t0 = time.perf_counter()
        w = an.weights
        m.predict_handles(w["points"], w["point_weights"], w["control_positions"])
        t_h = time.perf_counter() - t0
        print(f"| {label} | {len(V)} | {t_op:.2f} s | {t_w:.2f} s | {t_h:.2f} s |")
    # frame evaluation: the 100k chair
    bpy.ops.wm.read_homefile(use_empty=True)
    obj = mhtest.chair("chair100k", cuts=SIZES["100k"])
    mhtest.activate(obj)
    bpy.ops.metahandles.generate(model=str(model))
    V = mhtest.positions(obj.data)  # all 15 sliders keyframed at both ends of the range
    props = [p for _, p in mhtest.handle_props(obj)]
    scene = bpy.context.scene
    for f, end in ((1, "min"), (args.frames, "max")):
        scene.frame_set(f)
        for p in props:
            obj[p] = obj.id_properties_ui(p).as_dict()[end]
            obj.keyframe_insert(f'["{p}"]', frame=f)
    print(f"\nframe evaluation, {len(V)} vertices, {len(props)} driven + keyframed shape keys:")
    for with_mesh in (False, True):
        times = []
        dg = bpy.context.evaluated_depsgraph_get()
        for f in range(1, args.frames + 1):
            t0 = time.perf_counter()
            scene.frame_set(f)
            if with_mesh:
                ev = obj.evaluated_get(dg)
                ev.to_mesh()
                ev.to_mesh_clear()
            times.append(time.perf_counter() - t0)
        what = "frame_set + to_mesh" if with_mesh else "frame_set"
        print(f"  {what}: median {1000 * np.median(times):.1f} ms/frame, max {1000 * max(times):.1f} ms")


def real_mesh(bpy, metahandles, name, subdivisions):
    """A real mesh of tests/data/meshes/clean, each subdivision splitting every triangle in 4."""
    import bmesh

    m = metahandles.load_mesh(ROOT / "tests" / "data" / "meshes" / "clean" / name)
    me = bpy.data.meshes.new(name)
    me.from_pydata((m["vertices"] * m["scale"] + m["center"]).tolist(), [], m["faces"].tolist())
    bm = bmesh.new()
    bm.from_mesh(me)
    for _ in range(subdivisions):
        bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=1, use_grid_fill=True)
        bmesh.ops.triangulate(bm, faces=bm.faces[:])
    bm.to_mesh(me)
    bm.free()
    import mhtest

    obj = mhtest.link(name, me)
    return obj


if __name__ == "__main__":
    main()
