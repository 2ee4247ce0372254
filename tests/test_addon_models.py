"""addon/core/models.py: handle names from a model's metadata, the handles a rig uses, property names,
control point counts from a model's header, and records that find a model by name, path and sha256."""
import hashlib
import json
import struct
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
    used = models.used_handles({"handle_names": json.dumps(["a", "unused", "c"])}, [True, False, True],
                               [[-1, 1], [-1, 1], [0, 0]])
    assert [(h.index, h.prop) for h in used] == [(0, "MH00 a")]
    assert models.property_name(7, 'seat "front" \\ edge') == "MH07 seat 'front' / edge"
    assert len(models.property_name(1, "x" * 100)) == 63


def model_dir(tmp_path):
    d = tmp_path / "models"
    d.mkdir()
    header = json.dumps({"__metadata__": {"control_points": "50", "category": "chair"}}).encode()
    for name, tail in (("chair", b"1"), ("table", b"2")):
        (d / f"{name}.safetensors").write_bytes(struct.pack("<Q", len(header)) + header + tail)
    return d


def test_control_points_from_the_header_alone(tmp_path):
    import metahandles

    path = tmp_path / "small.safetensors"
    metahandles.init_model(seed=1, control_points=12, handles=3, points=256).save(path)
    assert models.control_point_count(path) == 12
    # the header is all that is read: the same header before a truncated body still counts
    data = path.read_bytes()
    (n,) = struct.unpack("<Q", data[:8])
    (tmp_path / "cut.safetensors").write_bytes(data[: 8 + n + 100])
    assert models.control_point_count(tmp_path / "cut.safetensors") == 12
    assert metahandles.model_metadata("chair")["control_points"] == 50
    (tmp_path / "bad").write_bytes(struct.pack("<Q", 10**12) + b"{}")
    with pytest.raises(ValueError, match="not a safetensors file"):
        models.control_point_count(tmp_path / "bad")
    with pytest.raises(ValueError, match="without metahandles metadata"):
        models.control_point_count(model_dir(tmp_path) / "chair.safetensors")


def test_model_references_are_portable(tmp_path):
    d = model_dir(tmp_path)
    chair = d / "chair.safetensors"
    ref = models.reference(chair, d)
    assert ref == {"name": "chair", "path": "", "relative": "", "sha256": hashlib.sha256(chair.read_bytes()).hexdigest()}
    assert models.locate(ref, models_dir=d) == chair
    # a user's file: by path, then relative to the .blend, then beside it
    mine = tmp_path / "blend" / "mine.safetensors"
    mine.parent.mkdir()
    mine.write_bytes(b"mine")
    ref = models.reference(mine, d, relative="//mine.safetensors")
    assert ref["path"] == str(mine) and ref["name"] == ""
    moved = tmp_path / "elsewhere"
    mine.parent.rename(moved)
    assert models.locate(ref, str(moved), d) == moved / "mine.safetensors"
    with pytest.raises(LookupError, match="is not on this machine; available models: chair, table"):
        models.locate(ref, str(tmp_path), d)
    (moved / "mine.safetensors").write_bytes(b"other")
    with pytest.raises(LookupError, match="has changed"):
        models.locate(ref, str(moved), d)
    # a shipped model renamed: found by its hash
    renamed = dict(models.reference(chair, d), name="old name")
    assert models.locate(renamed, models_dir=d) == chair
    with pytest.raises(LookupError, match="no model named 'sofa'; available models: chair, table"):
        models.by_name("sofa", d)
