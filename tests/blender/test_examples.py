"""The headless examples as a user runs them (`python script.py ...` with the bpy module): the
demo's contact sheet and .blend, then the batch script on that .blend."""
import json
import struct
import subprocess
import sys

import bpy
import pytest

from . import mhtest
from .conftest import ROOT, _zip_path

EXAMPLES = ROOT / "addon" / "examples"


def run(script, *args):
    return subprocess.run([sys.executable, str(EXAMPLES / script), *map(str, args)], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)


@pytest.fixture(scope="module")
def demo(tmp_path_factory, model_file):
    out = tmp_path_factory.mktemp("demo")
    r = run("demo.py", "--zip", _zip_path(), "--out", out, "--model", model_file)
    assert r.returncode == 0, r.stderr[-2000:]
    return out, r.stdout


def test_demo_writes_contact_sheet_and_blend(ext, demo):
    out, stdout = demo
    assert "generated 15 meta-handles on 'chair'" in stdout
    png = (out / "contact_sheet.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert struct.unpack(">II", png[16:24]) == (3 * 192, 15 * 192)  # 3 values x 15 handles
    bpy.ops.wm.open_mainfile(filepath=str(out / "chair.blend"), load_ui=False, use_scripts=False)
    obj = bpy.data.objects["chair"]
    assert len(mhtest.handle_props(obj)) == 15 and all(obj[p] == 0.0 for _, p in mhtest.handle_props(obj))


def test_demo_names_the_missing_model(tmp_path):
    r = run("demo.py", "--out", tmp_path, "--model", tmp_path / "chair.safetensors")
    assert r.returncode != 0 and f"the model file {tmp_path / 'chair.safetensors'} is missing" in r.stderr


def test_batch_variants_from_a_blend(ext, demo, tmp_path):
    out, _ = demo
    r = run("batch_variants.py", "--blend", out / "chair.blend", "--n", 5, "--seed", 7, "--out", tmp_path / "v",
            "--zip", _zip_path(), "--format", "OBJ")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "variant 5/5" in r.stdout and "wrote 5 OBJ variants of 'chair' (seed 7)" in r.stdout
    assert sorted(p.name for p in (tmp_path / "v").glob("*.obj")) == [f"chair_{j}.obj" for j in range(5)]
    assert json.loads((tmp_path / "v" / "chair_values.json").read_text())["seed"] == 7
