"""Scene settings the sidebar panel edits and hands to the operators (``scene.metahandles``)."""
import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, PointerProperty, StringProperty

from ..core import frames, models
from ..core.pipeline import MAX_RESOLUTION

FILE = "FILE"
_items_cache = []  # Blender needs the enum item strings to outlive the callback


def model_items(self, context):
    _items_cache[:] = [(cat, cat.capitalize(), f"Bundled model {path.name}") for cat, path in models.bundled()]
    _items_cache.append((FILE, "File...", "A model file (.safetensors) of your own"))
    return _items_cache


def model_choice(settings) -> str:
    """What the operators' `model` property takes: a bundled category or a file path."""
    return bpy.path.abspath(settings.model_file) if settings.model == FILE else settings.model


def _chosen_model(settings):
    if settings.model == FILE:
        return bpy.path.abspath(settings.model_file) if settings.model_file else None
    for cat, path in models.bundled():
        if cat == settings.model:
            return path
    return None


_counts_cache = []


def control_point_items(self, context):
    """The control-point counts the chosen model works with (its networks take exactly one)."""
    path = _chosen_model(self)
    try:
        n = models.control_point_count(path) if path else 0
    except (OSError, ValueError):
        n = 0
    if n:
        _counts_cache[:] = [(str(n), str(n), f"The model works with {n} control points")]
    else:
        _counts_cache[:] = [("0", "Model's", "The chosen model's own count (its file cannot be read yet)")]
    return _counts_cache


def control_points(settings) -> int:
    """What the operators' `control_points` takes (0: the model's count)."""
    value = settings.control_points
    return int(value) if value.isdigit() else 0


UP_ITEMS = [(frames.AUTO, "Auto", "Found from the mesh in its world orientation (the model's judgment)")] + [
    (a, a, f"The mesh's world {a} axis points up") for a in frames.UP_AXES]
FRONT_ITEMS = [(frames.AUTO, "Auto", "Found from the mesh in its world orientation (the model's judgment)")] + [
    (a, a, f"The mesh's front faces world {a}") for a in frames.UP_AXES]


class GenerateOptions:
    """The Generate options the panel's settings and the operator share. A mixin of annotations
    only: Blender registers a base class's properties on each class that derives from it."""

    use_selected: BoolProperty(name="Selected vertices", default=False,
                               description="Control points at the vertices selected in Edit Mode (exactly the model's count)")
    resolution: IntProperty(name="Resolution", default=0, min=0, max=MAX_RESOLUTION,
                            description="Embedding lattice cells along the longest side (0: the default)")
    up_axis: EnumProperty(name="Up", items=UP_ITEMS, default=frames.AUTO,
                          description="The mesh's up axis in world coordinates (the models expect Z up); Auto: found")
    front_axis: EnumProperty(name="Front", items=FRONT_ITEMS, default=frames.AUTO,
                             description="The axis the mesh's front faces, in world coordinates (the models: -Y); "
                                         "Auto: found")
    rigid_parts: BoolProperty(name="Keep parts rigid", default=False,
                              description="Each connected part (a leg, a rail, a seat) moves by an affine map of "
                                          "itself, so straight parts stay straight")


class MetaHandlesSettings(GenerateOptions, bpy.types.PropertyGroup):
    model: EnumProperty(name="Model", description="Model of the object's category", items=model_items)
    model_file: StringProperty(name="Model file", subtype="FILE_PATH", description="A .safetensors model file")
    control_points: EnumProperty(name="Control points", items=control_point_items,
                                 description="Number of control points: the counts the chosen model works with")
    global_handles: BoolProperty(name="Size sliders", default=True,
                                 description="Three more sliders after the model's: wider, deeper and taller "
                                             "(the feet stay on the floor); Fit sets them too")
    seed: IntProperty(name="Seed", default=0, min=0, description="Seed of the next Randomize (then advanced)")
    active_handle: IntProperty(name="Active meta-handle", default=0, min=0,
                               description="Meta-handle whose arrows the viewport overlay shows")
    variants_count: IntProperty(name="Count", default=9, min=1, max=10000)
    variants_seed: IntProperty(name="Seed", default=0, min=0)
    variants_mode: EnumProperty(name="Output", items=[
        ("OBJECTS", "Objects", "New objects in their own collection, in a grid"),
        ("FILES", "Files", "Mesh files in a folder; the scene is not touched")])
    variants_format: EnumProperty(name="Format", items=[("GLB", "glTF (.glb)", "Binary glTF 2.0"), ("OBJ", "OBJ", "Wavefront OBJ")])
    variants_dir: StringProperty(name="Folder", subtype="DIR_PATH", default="//variants")
    fit_target: PointerProperty(name="Target", type=bpy.types.Object,
                                poll=lambda self, ob: ob.type == "MESH",
                                description="Mesh the sliders should make the object look like")
    fit_up_axis: EnumProperty(name="Target up", items=[("SAME", "Same", "As the source's Up and Front")] + UP_ITEMS,
                              description="The target's up axis in world coordinates")
    fit_keyframe: BoolProperty(name="Keyframe", default=False, description="Keyframe the fitted values")
    copy_mode: EnumProperty(name="Copy", items=[
        ("VALUES", "Values", "Current slider values"), ("ANIMATION", "Animation", "Slider keyframes")])
    preset_name: StringProperty(name="Preset name", default="Preset", description="Name of the preset Save stores")
    preset_file: StringProperty(name="Values file", subtype="FILE_PATH",
                                description="A <name>_values.json that Variants wrote: each variant becomes a preset")
    apply_copy: BoolProperty(name="To a copy", default=False,
                             description="Bake into a new object and leave this one as it is")


classes = (MetaHandlesSettings,)


def register():
    bpy.types.Scene.metahandles = PointerProperty(type=MetaHandlesSettings)


def unregister():
    del bpy.types.Scene.metahandles
