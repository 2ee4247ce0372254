"""The script API (blender.api over core.rig): values by name, clamping, variants as files."""
import numpy as np
import pytest

from . import mhtest
from .test_animation import expected, rigged_chair
from .test_generate import tol


@pytest.fixture
def api(ext):
    from bl_ext.mh_test_repo.metahandles.blender import api

    return api


def test_values_by_name_clamped(api, model_file):
    obj, ref = rigged_chair(model_file)
    r = api.rig(obj)
    assert r.names[:2] == ["handle 0", "handle 1"] and r.indices == list(range(15))
    assert np.allclose(r.ranges, ref.ranges)
    api.set_values(obj, {"handle 1": 1e3, "MH02 handle 2": -0.001, 4: 0.0005})
    got = api.values(obj)
    assert got["handle 1"] == pytest.approx(r.limits[1, 1])  # clamped to the hard limit
    assert got["handle 2"] == pytest.approx(-0.001) and got["handle 4"] == pytest.approx(0.0005)
    assert got["handle 0"] == 0.0
    a = np.array(list(got.values()))
    assert np.abs(mhtest.evaluated(obj) - expected(ref, dict(enumerate(a)))).max() < tol(ref.V)
    # the rig's own deform agrees with Blender's evaluation (float32 keys)
    assert np.abs(r.deform(a) - mhtest.evaluated(obj)).max() < tol(ref.V)
    api.set_values(obj, {"handle 1": 1.5 * r.limits[1, 1]}, clamp=False)
    assert api.values(obj)["handle 1"] == pytest.approx(1.5 * r.limits[1, 1])
    with pytest.raises(KeyError, match="no meta-handle named 'seat'"):
        api.set_values(obj, {"seat": 1.0})


def test_export_variants(api, model_file, tmp_path):
    obj, ref = rigged_chair(model_file)
    before = mhtest.snapshot()
    done = []
    paths = api.export_variants(obj, seed=4, count=3, directory=tmp_path, fmt="OBJ", progress=lambda i, n: done.append((i, n)))
    assert done == [(1, 3), (2, 3), (3, 3)] and len(paths) == 3
    assert mhtest.snapshot() == before
