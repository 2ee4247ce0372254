"""Meta-Handles: learned deformation sliders for meshes (DeepMetaHandles, CVPR 2021) as shape
keys driven by object custom properties. No bpy import at module level, so ``core`` stays
importable (and testable) without Blender."""


def _modules():
    from .blender import operators, overlay, panels, properties, pull, watch

    return properties, operators, pull, panels, overlay, watch


def register():
    import bpy

    properties, operators, pull, panels, overlay, watch = _modules()
    for cls in properties.classes + operators.classes + pull.classes + panels.classes:
        bpy.utils.register_class(cls)
    properties.register()
    pull.register()
    overlay.register()
    watch.register()


def unregister():
    import bpy

    properties, operators, pull, panels, overlay, watch = _modules()
    watch.unregister()
    overlay.unregister()
    pull.unregister()
    properties.unregister()
    for cls in reversed(properties.classes + operators.classes + pull.classes + panels.classes):
        bpy.utils.unregister_class(cls)
