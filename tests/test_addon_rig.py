"""addon/core/rig.py: values by name, clamping to the ranges, deformation, seeded variants."""
import sys

import numpy as np
import pytest
from conftest import ROOT

sys.path.insert(0, str(ROOT))
from addon.core.rig import MetaHandles, hard_limits  # noqa: E402


def small_rig():
    rng = np.random.default_rng(1)
    return MetaHandles(["legs", "back"], ["MH00 legs", "MH02 back"], [0, 2], [[-0.5, 1.0], [-0.2, 0.2]],
                       rng.normal(size=(10, 3)), rng.normal(size=(2, 10, 3)))


def test_rig_values_clamp_deform():
    r = small_rig()
    assert hard_limits(-0.5, 1.0) == (-2.0, 2.5)
    a = r.values({"back": 0.1, 0: 0.3})
    assert a.tolist() == [0.3, 0.1] and r.values({"MH02 back": 1}).tolist() == [0.0, 1.0]
    with pytest.raises(KeyError, match="no meta-handle named 'seat'"):
        r.values({"seat": 1})
    assert np.allclose(r.clamp([5, -5]), [2.5, -0.6], rtol=0, atol=1e-15)
    assert r.clamp([5, -5], soft=True).tolist() == [1.0, -0.2]
    assert np.allclose(r.deform(a), r.basis + 0.3 * r.offsets[0] + 0.1 * r.offsets[1])
    with pytest.raises(ValueError, match="expected 2 values"):
        r.deform([1.0])


def test_random_values_reproducible_and_in_range():
    r = small_rig()
    a, b = r.random_values(7, 50), r.random_values(7, 10)
    assert np.array_equal(a[:10], b) and not np.array_equal(a, r.random_values(8, 50))
    assert (a >= r.ranges[:, 0]).all() and (a <= r.ranges[:, 1]).all()
