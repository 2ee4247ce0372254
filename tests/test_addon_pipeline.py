"""addon/core/pipeline.py: the Generate pipeline (W, M, offsets) in the mesh's local frame."""
import sys

import numpy as np
import pytest
from conftest import DATA, ROOT

sys.path.insert(0, str(ROOT))
from addon.core import pipeline  # noqa: E402


def test_pipeline_offsets_in_local_frame(tmp_path):
    import metahandles

    m = metahandles.load_mesh(DATA / "meshes" / "clean" / "spot.obj")
    V, F = m["vertices"] * 2.0, m["faces"]
    model = metahandles.init_model(seed=1)
    res = pipeline.meta_handles(model, pipeline.analyze(V, F, up="Y"))
    assert res.offsets.shape == (15, len(V), 3)
    # W C0 = V holds in the local frame too, so the control points are where the mesh is
    assert np.abs(res.control_local - V[res.control_vertices]).max() < 0.1
    with pytest.raises(ValueError, match="fewer than the 50 control points"):
        grid = np.array([(x, y, 0.0) for y in range(4) for x in range(4)])
        quads = [(i, i + 1, i + 5, i + 4) for i in range(11) if i % 4 != 3]
        pipeline.analyze(grid, [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
