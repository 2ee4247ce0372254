"""addon/core/frames.py: the up-axis rotations into the models' frame and back."""
import sys

import numpy as np
import pytest
from conftest import ROOT

sys.path.insert(0, str(ROOT))
from addon.core import frames  # noqa: E402


@pytest.mark.parametrize("up", frames.UP_AXES)
def test_up_axis_rotations(up):
    R = frames.rotation(up)
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    axis = np.zeros(3)
    axis["XYZ".index(up[-1])] = -1.0 if up.startswith("-") else 1.0
    assert np.allclose(frames.to_model(axis[None], up), [[0, 0, 1]])
    p = np.random.default_rng(0).normal(size=(5, 3))
    assert np.allclose(frames.to_local(frames.to_model(p, up), up), p)
    with pytest.raises(ValueError, match="up axis must be one of"):
        frames.rotation("W")
