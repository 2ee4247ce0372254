"""Run by test_repeatable in a process of its own (its own user folder and extension install):
Generate on a test mesh and print mhtest.digest of the result as JSON.

    python generate_elsewhere.py ZIP MODEL MESH(chair|suzanne)"""
import json
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parents[1] / "addon" / "examples")]
import extension  # noqa: E402

extension.isolate_user_folder()
import bpy  # noqa: E402

extension.load(sys.argv[1])
import mhtest  # noqa: E402

bpy.ops.wm.read_homefile(use_empty=True)
name = sys.argv[3]
obj = mhtest.chair() if name == "chair" else mhtest.import_obj(mhtest.MESHES / "clean" / f"{name}.obj", name)
mhtest.activate(obj)
assert bpy.ops.metahandles.generate(model=sys.argv[2]) == {"FINISHED"}
print("DIGEST " + json.dumps(mhtest.digest(obj)))
