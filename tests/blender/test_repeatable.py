"""Repeatable: the same mesh, settings and model give identical sliders and shape keys in
separate processes, whatever their thread count (a stand-in for another machine)."""
import json
import os
import subprocess
import sys

import bpy
import pytest

from . import mhtest
from .conftest import _zip_path


def elsewhere(model_file, mesh, threads):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    env.pop("BLENDER_USER_RESOURCES", None)  # a fresh user folder and install of its own
    r = subprocess.run([sys.executable, str(mhtest.ROOT / "tests" / "blender" / "generate_elsewhere.py"),
                        str(_zip_path()), str(model_file), mesh], capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    (line,) = [ln for ln in r.stdout.splitlines() if ln.startswith("DIGEST ")]
    return json.loads(line[len("DIGEST "):])


@pytest.mark.parametrize("mesh", ["chair", "suzanne"])
def test_two_processes_give_identical_rigs(ext, model_file, mesh):
    a = elsewhere(model_file, mesh, threads=1)
    b = elsewhere(model_file, mesh, threads=2)
    assert len(a["keys"]) == 16 and len(a["sliders"]) == 15
    assert a == b
    obj = mhtest.chair() if mesh == "chair" else mhtest.import_obj(mhtest.MESHES / "clean" / f"{mesh}.obj", mesh)
    mhtest.activate(obj)
    assert bpy.ops.metahandles.generate(model=str(model_file)) == {"FINISHED"}
    assert mhtest.digest(obj) == a  # and this process too
