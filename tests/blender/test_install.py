"""The built zip installs into a repository, enables, and brings the native module with it."""
import pathlib

import addon_utils
import bpy

from .conftest import EXT_MODULE

OPERATORS = ["generate", "randomize", "reset", "keyframe", "copy_to_selected", "fit_target", "variants", "apply", "remove",
             "rename", "preset_save", "preset_load", "preset_remove", "preset_import"]


def test_extension_enabled_with_every_operator(ext):
    assert EXT_MODULE in {a.module for a in bpy.context.preferences.addons}
    assert addon_utils.check(EXT_MODULE)[1]  # loaded
    for name in OPERATORS:
        assert hasattr(bpy.ops.metahandles, name), name
        assert getattr(bpy.ops.metahandles, name).get_rna_type().bl_rna.identifier  # registered
    assert hasattr(bpy.types, "METAHANDLES_PT_main")
    assert bpy.types.METAHANDLES_PT_main.bl_category == "Meta-Handles"


def test_native_module_comes_from_the_bundled_wheel(ext):
    import metahandles

    assert "extensions" in pathlib.Path(metahandles.__file__).parts
    assert metahandles.__version__ == "0.1.0"


def test_operators_have_undo_and_descriptions(ext):
    from bl_ext.mh_test_repo.metahandles.blender import operators  # noqa

    for cls in operators.classes:
        assert {"REGISTER", "UNDO"} <= cls.bl_options, cls.bl_idname
        assert cls.__doc__ and cls.__doc__.strip(), cls.bl_idname
        mod, name = cls.bl_idname.split(".")
        for prop in getattr(getattr(bpy.ops, mod), name).get_rna_type().properties:
            if prop.identifier != "rna_type":
                assert prop.description, f"{cls.bl_idname}.{prop.identifier} has no description"


def test_no_overlay_in_background(ext):
    from bl_ext.mh_test_repo.metahandles.blender import overlay

    assert bpy.app.background and overlay._handle is None
