"""What every operator shares: the base class that reports errors and changes nothing when it
fails, the checks of the active object, which model a choice names, the progress bar."""
import os
import time
import traceback
from pathlib import Path

import bpy
import numpy as np

from ...core import models, pipeline
from .. import api, meshdata, rigging, store
from ..rigging import UserError

# Paths that may start with `//` (resolved by api.absolute); 5.0 warns unless told so, 4.2 has no
# such option for operator properties.
RELATIVE_OK = {"PATH_SUPPORTS_BLEND_RELATIVE"} if bpy.app.version >= (4, 5, 0) else set()


def errors():
    import metahandles

    return (UserError, metahandles.MetahandlesError, ValueError, OSError, LookupError, MemoryError)


class Operator(bpy.types.Operator):
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            message = self.run(context)
        except errors() as e:
            self.report({"ERROR"}, _text(e))
            return {"CANCELLED"}
        except Exception as e:  # a bug of ours: reported, never a raw traceback in the artist's face
            traceback.print_exc()
            self.report({"ERROR"}, f"unexpected {type(e).__name__} in {self.bl_label}: {e} (details in the console)")
            return {"CANCELLED"}
        if message:
            self.report({"INFO"}, message)
        return {"FINISHED"}


def _text(e) -> str:
    return e.args[0] if isinstance(e, KeyError) and e.args else str(e)


def keyed_note(keyed, frame) -> str:
    """What the report adds when animated sliders were keyed (a frame change keeps the values)."""
    if not keyed:
        return ""
    return f"; keyed {len(keyed)} animated slider{'s' if len(keyed) != 1 else ''} at frame {frame}"


def mesh_object(obj):
    if obj is None:
        raise UserError("no active object: select a mesh object")
    if obj.type != "MESH":
        raise UserError(f"'{obj.name}' is a {obj.type.lower()}, not a mesh: meta-handles need a mesh")
    if obj.mode == "EDIT":
        obj.update_from_editmode()
    if len(obj.data.vertices) == 0 or len(obj.data.polygons) == 0:
        raise UserError(f"'{obj.name}' has an empty mesh (no faces)")
    return obj


def _looks_like_path(choice: str) -> bool:
    return "/" in choice or "\\" in choice or choice.endswith(".safetensors")


def model_path(choice: str) -> Path:
    """A shipped model by name (empty: the first), or a model file."""
    if choice == "":
        found = models.bundled()
        if not found:
            raise UserError(f"no bundled model in {models.MODELS_DIR}: choose a model file")
        return found[0][1]
    if not _looks_like_path(choice):
        return models.by_name(choice)
    path = api.absolute(choice, "model file")
    if not path.is_file():
        raise UserError(f"model file not found: {path} (available models: {models.available()})")
    return path


def model_reference(path: Path) -> dict:
    relative = ""
    if bpy.data.filepath:
        try:
            relative = bpy.path.relpath(str(path))
        except ValueError:  # another drive
            relative = ""
    return models.reference(path, relative=relative if relative.startswith("//") else "")


def blend_dir() -> str:
    return os.path.dirname(bpy.data.filepath) if bpy.data.filepath else ""


def source_positions(obj) -> np.ndarray:
    """The undeformed mesh: its Basis when it has shape keys."""
    key = obj.data.shape_keys
    if key is not None and rigging.BASIS in key.key_blocks:
        return store.key_positions(key.key_blocks[rigging.BASIS])
    return store.positions(obj.data)


def selection_problem(mesh, needed: int) -> str | None:
    """"select 50 vertices (12 selected)" until exactly the model's count is selected."""
    n = meshdata.selected_count(mesh)
    return None if n == needed else f"select {needed} vertices ({n} selected)"


class Progress:
    """The window manager's progress bar, and a console line per stage with its time."""

    def __init__(self, wm, name):
        self.wm, self.name = wm, name
        self.t0 = self.t = time.perf_counter()
        wm.progress_begin(0, 100)

    def __call__(self, fraction, what):
        now = time.perf_counter()
        print(f"Meta-Handles: {self.name}: {what} ({100 * fraction:.0f}%, {now - self.t0:.2f} s)", flush=True)
        self.t = now
        self.wm.progress_update(int(100 * fraction))

    def end(self, done=""):
        if done:
            print(f"Meta-Handles: {self.name}: {done} in {time.perf_counter() - self.t0:.2f} s", flush=True)
        self.wm.progress_end()


def handles_named(rec, key: str) -> list[dict]:
    if key == "":
        return rec["handles"]
    for h in rec["handles"]:
        if key in (h["name"], h["prop"]) or key == str(h["index"]):
            return [h]
    raise UserError(f"no meta-handle named {key!r}; names: {', '.join(h['name'] for h in rec['handles'])}")


def category_warning(obj, frame, model) -> str:
    """A warning when the model judges the mesh not of its category, else ""."""
    if frame["looks_like_category"] is not False:
        return ""
    category = model.metadata.get("category", "its category")
    return (f"'{obj.name}' does not look like a {category} (category score {frame['category_score']:.2f}): "
            f"its meta-handles may make little sense; use a model of its category")


def analysis_of(obj, rec, model):
    up = rec.get("rotation", rec["up_axis"])  # records from before frames were chosen: the up axis
    return pipeline.analyze(source_positions(obj), meshdata.triangles(obj.data), up=up,
                            control_vertices=rec["control_vertices"], resolution=rec["resolution"] or None,
                            points=int(model.metadata["points"]), seed=rec["seed"])
