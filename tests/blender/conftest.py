"""Headless Blender (PyPI bpy) with the built extension installed in a throwaway repository."""
import atexit
import os
import pathlib
import re
import shutil
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[2]
_USER = tempfile.mkdtemp(prefix="mh_blender_user_")
os.environ["BLENDER_USER_RESOURCES"] = _USER  # before bpy: keeps the real user folders untouched


def _remove_user_folder():
    # The installed extension (its wheel unpacked, about 150 MB) goes when the session ends.
    shutil.rmtree(_USER, ignore_errors=True)


atexit.register(_remove_user_folder)

import pytest  # noqa: E402

try:
    import bpy  # noqa: E402
except ModuleNotFoundError:
    # A plain venv (`pytest tests` in .venv): these tests belong to the bpy venvs, where
    # `make test-blender` always runs them; here they are not collected rather than all failing.
    bpy = None
    collect_ignore_glob = ["test_*.py"]

REPO = "mh_test_repo"


def _zip_path() -> pathlib.Path:
    manifest = (ROOT / "addon" / "blender_manifest.toml").read_text()
    version = re.search(r'^version = "(.*)"', manifest, re.M).group(1)
    zipf = ROOT / "dist" / f"metahandles-{version}-linux-x64.zip"
    if not zipf.is_file():
        raise RuntimeError(f"{zipf} is missing: run `make extension` first")
    return zipf


def _install():
    repo_dir = pathlib.Path(_USER) / "test_repo"
    repo_dir.mkdir()
    bpy.context.preferences.extensions.repos.new(name=REPO, module=REPO, custom_directory=str(repo_dir), source="USER")
    bpy.ops.extensions.package_install_files(filepath=str(_zip_path()), repo=REPO, enable_on_install=True)


if bpy is not None:
    _install()
EXT_MODULE = f"bl_ext.{REPO}.metahandles"


@pytest.fixture(autouse=True)
def empty_scene():
    bpy.ops.wm.read_homefile(use_empty=True)
    yield
    bpy.ops.wm.read_homefile(use_empty=True)


@pytest.fixture(scope="session")
def ext():
    import importlib

    return importlib.import_module(EXT_MODULE)


@pytest.fixture(scope="session")
def model_file(tmp_path_factory):
    """An untrained model (PyTorch default init, seeded): real networks, no training needed."""
    import metahandles

    path = tmp_path_factory.mktemp("models") / "untrained.safetensors"
    metahandles.init_model(seed=3).save(path)
    return path


def _leave(status):
    _remove_user_folder()  # os._exit skips the atexit handler registered above
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


def pytest_sessionfinish(session, exitstatus):
    # PyPI bpy 4.2 crashes at process exit once the glTF exporter or importer has run: its C++
    # static destructors free those add-on classes after Python is gone (SIGSEGV in
    # bpy_class_free; a plain glTF export of a cube does it too). The results are final here.
    if bpy is not None and bpy.app.version < (4, 3, 0):
        atexit.register(_leave, int(exitstatus))
