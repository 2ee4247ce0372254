"""addon/core/models.py: handle names from a model's metadata, the handles a rig uses, property names."""
import json
import sys

import pytest
from conftest import ROOT

sys.path.insert(0, str(ROOT))
from addon.core import models  # noqa: E402


def test_handle_names():
    assert models.handle_names({}, 2) == ["handle 0", "handle 1"]
    assert models.handle_names({"handle_names": '["legs", " "]'}, 2) == ["legs", "handle 1"]
    with pytest.raises(ValueError, match="list of 3 strings"):
        models.handle_names({"handle_names": '["a"]'}, 3)
    with pytest.raises(ValueError, match="not JSON"):
        models.handle_names({"handle_names": "[a"}, 1)
    used = models.used_handles({"handle_names": json.dumps(["a", "unused", "c"])}, [[-1, 1], [-1, 1], [0, 0]], 3)
    assert [(h.index, h.prop) for h in used] == [(0, "MH00 a")]
    assert models.property_name(7, 'seat "front" \\ edge') == "MH07 seat 'front' / edge"
    assert len(models.property_name(1, "x" * 100)) == 63
