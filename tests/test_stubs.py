"""The .pyi stub and the native module name the same things."""
import ast
import pathlib

import metahandles
from metahandles import _native

STUB = pathlib.Path(metahandles.__file__).with_name("_native.pyi")


def stub_names():
    tree = ast.parse(STUB.read_text())
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def test_stub_matches_module():
    typing_only = {"FloatArray", "IntArray"}
    stub = stub_names()
    runtime = {n for n in dir(_native) if not n.startswith("_") or n == "__version__"}
    declared = {n for n in stub if not n.endswith(("Report", "Mesh", "Sample", "Weights")) or n in runtime}
    assert declared - typing_only <= runtime, declared - typing_only - runtime
    assert runtime <= stub, runtime - stub


def test_package_reexports_everything():
    public = {n for n in dir(_native) if not n.startswith("_")}
    assert public <= set(metahandles.__all__)


def typed_dict_keys(name):
    tree = ast.parse(STUB.read_text())
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == name)
    return {n.target.id for n in cls.body if isinstance(n, ast.AnnAssign)}


def test_report_dicts_hold_the_stubs_keys_as_ints(data):
    spot = metahandles.load_mesh(data / "meshes" / "clean" / "spot.obj")
    w = metahandles.compute_weights(spot["vertices"], spot["faces"], count=12, points=200, resolution=12)
    for report, name in [(spot["report"], "PrepareReport"), (w["lattice"], "LatticeReport")]:
        assert set(report) == typed_dict_keys(name), name
        assert all(type(v) is int and v >= 0 for v in report.values()), report
