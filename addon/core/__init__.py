"""The add-on's math, free of bpy: importable and testable in plain Python (numpy and the native
``metahandles`` module only). The bpy layer (``..blender``) reads and writes Blender data and
calls into here."""
