"""Shared by the example scripts: reach the installed Meta-Handles extension, from Blender
(`blender -b file.blend -P script.py -- ARGS`) or from PyPI bpy (`python script.py ARGS`), where
`--zip` installs the built extension into a throwaway user folder first."""
import importlib
import os
import sys
import tempfile


def script_args() -> list[str]:
    """Arguments after `--` under Blender, or all of them under plain Python."""
    return sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]


def isolate_user_folder():
    """Before bpy is imported: a temporary user folder, so an install touches nothing of yours."""
    os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="metahandles_user_"))


def load(zip_path=None):
    """The extension's Python package (bl_ext.<repo>.metahandles), installing `zip_path` if given."""
    import bpy

    if zip_path:
        repo = "metahandles_examples"
        repos = bpy.context.preferences.extensions.repos
        if repo not in [r.module for r in repos]:
            directory = os.path.join(tempfile.mkdtemp(prefix="metahandles_repo_"), repo)
            repos.new(name=repo, module=repo, custom_directory=directory, source="USER")
        bpy.ops.extensions.package_install_files(filepath=os.path.abspath(zip_path), repo=repo, enable_on_install=True)
    for addon in bpy.context.preferences.addons:
        if addon.module.startswith("bl_ext.") and addon.module.endswith(".metahandles"):
            return importlib.import_module(addon.module)
    sys.exit("the Meta-Handles extension is not enabled: install it in Blender, or pass --zip dist/metahandles-<version>-linux-x64.zip")
