"""addon/core/files.py: files written whole or not at all."""
import sys

import pytest
from conftest import ROOT

sys.path.insert(0, str(ROOT))
from addon.core import files  # noqa: E402


def test_atomic_text_write_keeps_the_old_file_on_failure(tmp_path):
    path = tmp_path / "values.json"
    files.write_text(path, "old")
    with pytest.raises(TypeError):
        files.write_text(path, 3)  # fails mid-write
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["values.json"]
    files.write_text(path, "new")
    assert path.read_text() == "new"


def test_staging_moves_whole_files_or_none(tmp_path):
    with files.Staging(tmp_path) as st:
        (st.path / "a.obj").write_text("a")
        (st.path / "a.mtl").write_text("m")
        assert st.commit() == [tmp_path / "a.mtl", tmp_path / "a.obj"]
        (st.path / "b.obj").write_text("half")  # never committed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mtl", "a.obj"]
