"""tests/tools/blend_to_obj.py: .blend files to OBJ files for `metahandles dataset folder`."""
import importlib.util

import bpy
import numpy as np

from .conftest import ROOT


def _tool():
    spec = importlib.util.spec_from_file_location("blend_to_obj", ROOT / "tests" / "tools" / "blend_to_obj.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _read_obj(path):
    vertices, faces = [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            vertices.append([float(x) for x in line.split()[1:]])
        elif line.startswith("f "):
            faces.append([int(i) - 1 for i in line.split()[1:]])
    return np.array(vertices), faces


def _save_long_table(path):
    """A 'table' longer along Y: a moved, scaled top and a leg with a modifier."""
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(5.0, 2.0, 1.0))
    top = bpy.context.object
    top.scale = (0.5, 2.0, 0.05)
    bpy.ops.mesh.primitive_cube_add(size=0.1, location=(5.0, 2.0, 0.5))
    leg = bpy.context.object
    leg.modifiers.new("subdivide", "SUBSURF").levels = 1
    bpy.ops.object.camera_add()  # not a mesh: left out
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return top, leg


def test_every_mesh_in_world_coordinates_with_modifiers(tmp_path):
    src, out = tmp_path / "src", tmp_path / "out"
    src.mkdir()
    _save_long_table(src / "long.blend")
    _tool().main([str(src), str(out)])
    v, faces = _read_obj(out / "long.obj")
    # The top's 8 corners and the subdivided leg's 26 vertices (24 faces after one level).
    assert len(v) == 8 + 26 and len(faces) == 6 + 24
    top = v[:8]
    np.testing.assert_allclose(top.min(0), [4.75, 1.0, 0.975], atol=1e-6)
    np.testing.assert_allclose(top.max(0), [5.25, 3.0, 1.025], atol=1e-6)
    assert all(max(f) < len(v) for f in faces)


def test_long_side_turned_to_x_and_matching_files_only(tmp_path):
    src, out = tmp_path / "src", tmp_path / "out"
    src.mkdir()
    _save_long_table(src / "table_long.blend")
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.mesh.primitive_cube_add()
    bpy.ops.wm.save_as_mainfile(filepath=str(src / "lamp.blend"))
    _tool().main([str(src), str(out), "--long-side-x", "--match", "table"])
    assert sorted(p.name for p in out.iterdir()) == ["table_long.obj"]
    v, _ = _read_obj(out / "table_long.obj")
    extent = v.max(0) - v.min(0)
    np.testing.assert_allclose(extent[:2], [2.0, 0.5], atol=1e-6)
    # A quarter turn about Z: (x, y) -> (y, -x).
    np.testing.assert_allclose(v[:8].min(0), [1.0, -5.25, 0.975], atol=1e-6)
