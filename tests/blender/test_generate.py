"""Generate on real meshes: shape keys, sliders, simple-expression drivers, and evaluated
positions equal to V + sum_i a_i W M_i computed independently."""
import json

import bpy
import numpy as np
import pytest

from . import mhtest
from .mhtest import MESHES


def tol(V):
    """float32 shape key coordinates: a few ulps at the mesh's size."""
    return 2e-6 * max(1.0, float(np.abs(V).max()))


def generate(obj, model_file, **kw):
    mhtest.activate(obj)
    assert bpy.ops.metahandles.generate(model=str(model_file), **kw) == {"FINISHED"}


def check_rig(obj, ref, rng):
    key = obj.data.shape_keys
    props = mhtest.handle_props(obj)
    assert [kb.name for kb in key.key_blocks] == ["Basis"] + [p for _, p in props]
    for d in key.animation_data.drivers:
        assert d.driver.type == "SCRIPTED" and d.driver.is_simple_expression, d.driver.expression
    assert len(key.animation_data.drivers) == len(props)
    coeffs = np.zeros(len(ref.ranges))
    for i, prop in props:
        lo, hi = ref.ranges[i]
        ui = obj.id_properties_ui(prop).as_dict()
        assert ui["soft_min"] == pytest.approx(lo) and ui["soft_max"] == pytest.approx(hi)
        assert ui["min"] < lo and ui["max"] > hi and "plausible range" in ui["description"]
        coeffs[i] = rng.uniform(ui["min"], ui["max"])
    TOL = tol(ref.V)
    assert np.abs(mhtest.evaluated(obj) - ref.V).max() < TOL  # all zero: undeformed
    mhtest.set_props(obj, {p: coeffs[i] for i, p in props})
    got = mhtest.evaluated(obj)
    want = ref.deform(coeffs)
    assert np.abs(want - ref.V).max() > 100 * TOL  # the deformation is visible at this tolerance
    assert np.abs(got - want).max() < TOL


@pytest.mark.parametrize("make", ["chair", "suzanne", "teapot"])
def test_generate_matches_the_model(ext, model_file, make):
    obj = mhtest.chair() if make == "chair" else mhtest.import_obj(MESHES / "clean" / f"{make}.obj")
    V = mhtest.positions(obj.data)
    generate(obj, model_file)
    ref = mhtest.Reference(model_file, V, mhtest.triangles(obj.data))
    assert len(mhtest.handle_props(obj)) == 15
    check_rig(obj, ref, np.random.default_rng(1))


def test_up_axis_keeps_shape_keys_in_local_frame(ext, model_file):
    up_z = mhtest.chair("z")
    generate(up_z, model_file)
    up_y = mhtest.chair("y")
    V = mhtest.positions(up_y.data)
    up_y.data.vertices.foreach_set("co", (V @ mhtest.ROT["Y"]).ravel())  # the same chair, Y up
    up_y.data.update()
    generate(up_y, model_file, up_axis="Y")
    ref = mhtest.Reference(model_file, mhtest.positions(up_y.data), mhtest.triangles(up_y.data), up="Y")
    check_rig(up_y, ref, np.random.default_rng(2))
    # Same offsets as the Z-up chair, rotated: the model saw the same shape.
    kz, ky = up_z.data.shape_keys.key_blocks, up_y.data.shape_keys.key_blocks
    for a, b in zip(kz[1:], ky[1:]):
        dz = mhtest.positions_of(a) - mhtest.positions_of(kz[0])
        dy = mhtest.positions_of(b) - mhtest.positions_of(ky[0])
        assert np.abs(dz @ mhtest.ROT["Y"] - dy).max() < 1e-5


def test_handle_names_and_unused(ext, tmp_path):
    import metahandles

    names = [f"part {i}" for i in range(15)]
    names[3] = "unused"
    names[5] = 'back "tall" \\ wide'
    path = tmp_path / "named.safetensors"
    metahandles.init_model(seed=3).save(path, metadata={"handle_names": json.dumps(names)})
    obj = mhtest.chair()
    V = mhtest.positions(obj.data)
    generate(obj, path)
    props = mhtest.handle_props(obj)
    assert [i for i, _ in props] == [i for i in range(15) if i != 3]
    assert props[0][1] == "MH00 part 0" and "MH03 unused" not in obj.keys()
    assert props[4][1] == "MH05 back 'tall' / wide"
    assert [kb.name for kb in obj.data.shape_keys.key_blocks][1:3] == ["MH00 part 0", "MH01 part 1"]
    desc = obj.id_properties_ui("MH05 back 'tall' / wide").as_dict()["description"]
    assert desc.startswith('Meta-handle 5 (back "tall" \\ wide): plausible range [')
    check_rig(obj, mhtest.Reference(path, V, mhtest.triangles(obj.data)), np.random.default_rng(6))


def test_generate_again_replaces_cleanly(ext, model_file):
    obj = mhtest.chair()
    V = mhtest.positions(obj.data)
    generate(obj, model_file)
    first = {p: obj[p] for _, p in mhtest.handle_props(obj)}
    mhtest.set_props(obj, {p: 0.3 for p in first})
    generate(obj, model_file, seed=5)
    assert len(obj.data.shape_keys.key_blocks) == 16 and len(obj.data.shape_keys.animation_data.drivers) == 15
    assert all(obj[p] == 0.0 for p in first)
    assert np.abs(mhtest.evaluated(obj) - V).max() < 1e-6  # Basis is the original mesh
    ref = mhtest.Reference(model_file, V, mhtest.triangles(obj.data), seed=5)
    check_rig(obj, ref, np.random.default_rng(3))


def test_selected_vertices_as_control_points(ext, model_file):
    obj = mhtest.chair()
    V = mhtest.positions(obj.data)
    chosen = np.random.default_rng(0).choice(len(V), 50, replace=False)
    sel = np.zeros(len(V), dtype=bool)
    sel[chosen] = True
    obj.data.vertices.foreach_set("select", sel)
    generate(obj, model_file, use_selected=True)
    rec = json.loads(obj["_metahandles"]["record"])
    assert sorted(rec["control_vertices"]) == sorted(chosen.tolist())
    ref = mhtest.Reference(model_file, V, mhtest.triangles(obj.data), control_vertices=np.sort(chosen))
    check_rig(obj, ref, np.random.default_rng(4))


def test_selected_in_edit_mode(ext, model_file):
    import bmesh

    obj = mhtest.chair()
    V = mhtest.positions(obj.data)
    mhtest.activate(obj)
    bpy.ops.object.mode_set(mode="EDIT")
    bm = bmesh.from_edit_mesh(obj.data)
    chosen = np.arange(0, 336, 6)[:50]
    for v in bm.verts:
        v.select = v.index in set(chosen.tolist())
    bmesh.update_edit_mesh(obj.data)
    assert bpy.ops.metahandles.generate(model=str(model_file), use_selected=True) == {"FINISHED"}
    assert obj.mode == "OBJECT"
    rec = json.loads(obj["_metahandles"]["record"])
    assert sorted(rec["control_vertices"]) == chosen.tolist()
    ref = mhtest.Reference(model_file, V, mhtest.triangles(obj.data), control_vertices=chosen)
    check_rig(obj, ref, np.random.default_rng(5))


def test_generate_shows_progress(ext, model_file, capfd):
    obj = mhtest.chair()
    mhtest.activate(obj)
    capfd.readouterr()
    generate(obj, model_file)
    lines = [ln for ln in capfd.readouterr().out.splitlines() if ln.startswith("Meta-Handles: Generate 'chair'")]
    stages = [ln.split(": ")[2].split(" (")[0] for ln in lines]
    assert stages[:-1] == ["preparing the mesh", "computing biharmonic coordinates", "predicting meta-handles",
                           "building the offsets", "writing shape keys and sliders"]
    assert lines[0].startswith("Meta-Handles: Generate 'chair' (336 vertices): preparing the mesh (5%, ")
    assert stages[-1].startswith("done in ") and lines[-1].endswith(" s")


def _parts(n, faces):
    """Edge-connected parts of a mesh: a list of vertex index arrays."""
    parent = np.arange(n)

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b, c in faces:
        for u, v in ((a, b), (b, c)):
            ru, rv = find(u), find(v)
            if ru != rv:
                parent[ru] = rv
    roots = np.array([find(i) for i in range(n)])
    return [np.flatnonzero(roots == r) for r in np.unique(roots)]


def test_keep_parts_rigid_moves_each_part_by_an_affine_map(ext, model_file):
    import metahandles

    obj = mhtest.chair()  # seat, four legs, back: six separate boxes
    V, T = mhtest.positions(obj.data), mhtest.triangles(obj.data)
    generate(obj, model_file, rigid_parts=True)
    assert json.loads(obj["_metahandles"]["record"])["rigid_parts"] is True
    # what the sliders should do, straight from the native module: each welded part's free
    # field W M a replaced by its least-squares affine fit (numpy's lstsq, not the add-on's code)
    prep = metahandles.prepare_mesh(V, T)
    vmap = np.asarray(prep["vertex_map"])
    w = metahandles.compute_weights(prep["vertices"], prep["faces"], points=4096, seed=0, count=50)
    pred = metahandles.load_model(model_file).predict_handles(w["points"], w["point_weights"], w["control_positions"])
    D = np.einsum("nc,kcd->knd", w["weights"], pred["handles"]) * prep["scale"]  # welded, local units
    parts = _parts(len(prep["vertices"]), np.asarray(prep["faces"]))
    assert len(parts) == 6
    rest = np.asarray(prep["vertices"]) * prep["scale"] + prep["center"]
    props = mhtest.handle_props(obj)
    rng = np.random.default_rng(4)
    a = np.zeros(len(pred["ranges"]))
    for i, prop in props:  # anywhere within the hard limits: an untrained model's ranges are narrow
        ui = obj.id_properties_ui(prop).as_dict()
        a[i] = rng.choice([ui["min"], ui["max"]])
    free = np.tensordot(a, D, axes=1)
    want = np.empty_like(free)
    for p in parts:
        x = np.hstack([rest[p], np.ones((len(p), 1))])
        coef, *_ = np.linalg.lstsq(x, free[p], rcond=None)
        want[p] = x @ coef
    mhtest.set_props(obj, {p: a[i] for i, p in props})
    got = mhtest.evaluated(obj) - V
    TOL = tol(V)
    assert np.abs(free[vmap] - want[vmap]).max() > 10 * TOL  # the free field bends parts: rigid differs
    assert np.abs(got - want[vmap]).max() < TOL


def test_size_sliders_are_exact_affine_maps_and_fit_sets_them(ext, model_file, capfd):
    import metahandles

    obj = mhtest.chair()
    V = mhtest.positions(obj.data)
    generate(obj, model_file, global_handles=True)
    props = mhtest.handle_props(obj)
    assert [p for _, p in props][-3:] == ["MH15 wider", "MH16 deeper", "MH17 taller"]
    assert len(props) == 18 and json.loads(obj["_metahandles"]["record"])["global_handles"] is True
    # the weights reproduce affine maps: "wider" at 0.2 stretches x by 1.2 about the middle of the
    # surface samples, exactly (to float32 shape keys), and moves nothing else
    prep = metahandles.prepare_mesh(V, mhtest.triangles(obj.data))
    w = metahandles.compute_weights(prep["vertices"], prep["faces"], points=4096, seed=0, count=50)
    samples = np.asarray(w["points"]) * prep["scale"] + prep["center"]
    cx = 0.5 * (samples[:, 0].min() + samples[:, 0].max())
    mhtest.set_props(obj, {"MH15 wider": 0.2})
    want = V.copy()
    want[:, 0] = cx + 1.2 * (V[:, 0] - cx)
    assert np.abs(mhtest.evaluated(obj) - want).max() < tol(V)
    mhtest.set_props(obj, {"MH15 wider": 0.0})
    # a target 30 % wider and 20 % shallower: Fit finds it with the size sliders (the target is
    # normalized into the unit sphere on its own, so only the proportions are sure)
    target = mhtest.chair("target")
    TV = mhtest.positions(target.data) * [1.3, 0.8, 1.0]
    target.data.vertices.foreach_set("co", TV.astype(np.float32).ravel())
    target.data.update()
    mhtest.activate(obj)
    msg = mhtest.report(capfd, "fit_target", target="target")
    before, after = (float(x) for x in msg.split("distance ")[1].split(";")[0].split(" \u2192 "))
    assert after < 0.5 * before, msg
    assert obj["MH15 wider"] - obj["MH16 deeper"] > 0.25, (obj["MH15 wider"], obj["MH16 deeper"])
