"""Shared paths for the Python tests. The native module is the one `make native` installed into
the venv; the CLI is the release binary `make cli` builds."""
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
CLI = ROOT / "target" / "release" / "metahandles"


@pytest.fixture
def data():
    return DATA
