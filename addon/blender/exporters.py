"""Variants as files through Blender's own exporters: glTF 2.0 (.glb, converted to glTF's Y up)
and Wavefront OBJ (Y up, with its .mtl), with normals, UV maps, materials and the object's name.
Each variant is a temporary copy of the object (its modifiers, materials and transform, without
shape keys or animation) in a temporary scene, so the user's scene, selection and settings are
never touched; the copy and the scene are gone afterwards, and the object's and mesh's own
names, lent to the copy while it is exported, are back."""
import json
from pathlib import Path

import bpy

from ..core import files
from . import store

FORMATS = ("GLB", "OBJ")
SUFFIX = {"GLB": ".glb", "OBJ": ".obj"}


def _export(fmt, filepath):
    if fmt == "GLB":
        bpy.ops.export_scene.gltf(filepath=str(filepath), export_format="GLB", use_active_scene=True,
                                  use_selection=False, export_yup=True, export_apply=True, export_normals=True,
                                  export_texcoords=True, export_materials="EXPORT", export_animations=False,
                                  export_morph=False, export_extras=False, export_cameras=False,
                                  export_lights=False)
    else:
        bpy.ops.wm.obj_export(filepath=str(filepath), export_selected_objects=False, apply_modifiers=True,
                              export_normals=True, export_uv=True, export_materials=True,
                              export_animation=False, forward_axis="NEGATIVE_Z", up_axis="Y")


class _Stage:
    """The temporary scene with the object's stand-in."""

    def __init__(self, obj):
        self.obj, self.name = obj, obj.name

    def __enter__(self):
        self.scene = bpy.data.scenes.new("metahandles export")
        world = self.obj.matrix_world.copy()
        self.copy = self.obj.copy()  # modifiers and material slots come along
        # the undeformed mesh without its shape keys (a copied mesh's Key would be left behind)
        self.copy.data = bpy.data.meshes.new_from_object(self.obj, preserve_all_data_layers=True)
        self.copy.animation_data_clear()
        for k in list(self.copy.keys()):
            del self.copy[k]
        self.copy.parent = None
        self.copy.constraints.clear()
        self.copy.matrix_world = world
        self.scene.collection.objects.link(self.copy)
        self.scene.frame_current = bpy.context.scene.frame_current
        self.mesh_name = self.obj.data.name
        self.obj.name = self.name + " (exporting)"
        self.copy.name = self.name  # the object's and the mesh's own names in the file
        self.obj.data.name = self.mesh_name + " (exporting)"
        self.copy.data.name = self.mesh_name
        return self

    def set_positions(self, positions):
        mesh = self.copy.data
        store.set_positions(mesh, positions)
        mesh.update()

    def export(self, fmt, filepath):
        with bpy.context.temp_override(scene=self.scene, view_layer=self.scene.view_layers[0]):
            _export(fmt, filepath)

    def __exit__(self, *exc):
        mesh = self.copy.data
        bpy.data.objects.remove(self.copy)
        bpy.data.meshes.remove(mesh)
        bpy.data.scenes.remove(self.scene)
        self.obj.name = self.name
        self.obj.data.name = self.mesh_name


def write_variants(obj, rig, seed, count, directory, fmt, *, progress=None) -> list[Path]:
    """Files `<name>_<j>.<ext>` of `count` variants and `<name>_values.json` (seed, the handles'
    indices and names, and each variant's values by name: what presets load back)."""
    if fmt not in FORMATS:
        raise ValueError(f"export format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    stem = obj.name.replace(" ", "_")
    digits = len(str(max(count - 1, 0)))
    paths, table = [], []
    with _Stage(obj) as stage, files.Staging(directory) as staging:
        for j, (values, positions) in enumerate(rig.variants(seed, count)):
            name = f"{stem}_{j:0{digits}d}"
            stage.set_positions(positions)
            stage.export(fmt, staging.path / f"{name}{SUFFIX[fmt]}")
            staging.commit()
            paths.append(directory / f"{name}{SUFFIX[fmt]}")
            table.append({"file": paths[-1].name, "values": dict(zip(rig.names, map(float, values)))})
            if progress:
                progress(j + 1, count)
    doc = {"seed": seed, "handles": [{"index": i, "name": n} for i, n in zip(rig.indices, rig.names)],
           "variants": table}
    files.write_text(directory / f"{stem}_values.json", json.dumps(doc, indent=1))
    return paths
