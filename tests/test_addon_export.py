"""addon/core/export.py: variant files, re-read with the native readers."""
import json
import sys

import numpy as np
import pytest
from conftest import DATA, ROOT

sys.path.insert(0, str(ROOT))
from addon.core import export  # noqa: E402
from addon.core.rig import MetaHandles  # noqa: E402


@pytest.mark.parametrize("fmt", export.FORMATS)
def test_variant_files_reread(tmp_path, fmt):
    import metahandles

    m = metahandles.load_mesh(DATA / "meshes" / "clean" / "suzanne.obj")
    V = m["vertices"]
    tris = m["faces"]
    r = MetaHandles(["a"], ["MH00 a"], [0], [[-0.1, 0.1]], V, np.random.default_rng(2).normal(size=(1,) + V.shape) * 0.01)
    paths = export.write_variants(r, 3, 2, tmp_path, fmt, [list(t) for t in tris], tris)
    for p, (_values, pos) in zip(paths, r.variants(3, 2)):
        back = metahandles.load_mesh(p)
        got = back["vertices"] * back["scale"] + np.array(back["center"])
        assert np.abs(got[back["vertex_map"]] - pos).max() < 1e-6
    meta = json.loads((tmp_path / "variant_values.json").read_text())
    assert meta["seed"] == 3 and list(meta["variants"][0]["values"]) == ["a"]
