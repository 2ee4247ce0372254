"""The thin bpy layer: Blender data in and out (store, rigging, check), the operators, the
sidebar panel, the scene settings, the viewport overlay and a script API. The math is in ..core."""
