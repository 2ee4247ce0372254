"""Feet on the floor, in the mesh Blender shows: with the shipped models (their handles keep the
floor contacts by construction), every slider at either end of its plausible range, the size
sliders, and Randomize's variants leave a chair's feet on the floor plane and sink nothing
below it (tests/floor.rs shows the same networks without the layout lifting and sinking feet)."""
import bpy
import numpy as np

from . import mhtest
from .test_generate import generate


def floor_moves(obj, V):
    """How far the evaluated mesh's floor contacts left the floor plane, and how far anything
    sank below it, in shares of the height."""
    got = mhtest.evaluated(obj)
    z = V[:, 2]
    height = np.ptp(z)
    rows = np.flatnonzero(z <= z.min() + 0.01 * height)
    return np.abs(got[rows, 2] - z[rows]).max() / height, max(0.0, z.min() - got[:, 2].min()) / height


def slider_ends(obj):
    props = [p for _, p in mhtest.handle_props(obj)]
    for p in props:
        ui = obj.id_properties_ui(p).as_dict()
        for end in (ui["soft_min"], ui["soft_max"]):
            yield p, {q: (end if q == p else 0.0) for q in props}


def test_slider_ends_size_sliders_and_variants_keep_the_feet_on_the_floor(ext):
    obj = mhtest.chair()
    V = mhtest.positions(obj.data)
    generate(obj, "chair", global_handles=True)
    import metahandles

    assert metahandles.load_model("chair").keeps_floor
    assert len(mhtest.handle_props(obj)) == sum(metahandles.load_model("chair").sliders) + 3  # + size sliders
    for p, values in slider_ends(obj):
        mhtest.set_props(obj, values)
        drift, sink = floor_moves(obj, V)
        assert drift < 1e-4 and sink < 0.01, (p, drift, sink)
    for seed in range(6):
        mhtest.activate(obj)
        assert bpy.ops.metahandles.randomize(seed=seed) == {"FINISHED"}
        drift, sink = floor_moves(obj, V)
        assert drift < 1e-4 and sink < 0.01, (seed, drift, sink)

