"""Model files: the ones shipped in ``models/`` (one ``<category>.safetensors`` each) or any file
the user picks. Handle names come from the model's metadata key ``handle_names`` (a JSON list of
m strings); a handle named "unused" has an empty range and gets no slider.

A rig records its model portably (``reference``): a shipped model by name, a user's file by path
(absolute and relative to the .blend), both with the sha256 of the file, so a .blend opened on
another machine finds the same model in that machine's extension folder (``locate``)."""
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"


def bundled(models_dir: Path = MODELS_DIR) -> list[tuple[str, Path]]:
    """(category, path) of every shipped model, sorted by category."""
    if not models_dir.is_dir():
        return []
    return sorted((p.stem, p) for p in models_dir.glob("*.safetensors"))


def available(models_dir: Path = MODELS_DIR) -> str:
    names = [cat for cat, _ in bundled(models_dir)]
    return ", ".join(names) if names else f"none (no model in {models_dir})"


def by_name(name: str, models_dir: Path = MODELS_DIR) -> Path:
    """The shipped model of category `name`; an unknown name lists the ones there are."""
    for cat, path in bundled(models_dir):
        if cat == name:
            return path
    raise LookupError(f"no model named {name!r}; available models: {available(models_dir)} (or pick a model file)")


def control_point_count(path) -> int:
    """The number of control points a model works with (its networks take exactly that many),
    from its header alone (cheap enough for the panel), checked as loading it checks it."""
    import metahandles

    try:
        return int(metahandles.model_metadata(path)["control_points"])
    except metahandles.ModelError as e:
        raise ValueError(str(e)) from None


_hashes = {}


def sha256(path) -> str:
    """sha256 of a file, remembered by (path, size, mtime)."""
    st = os.stat(path)
    key = (str(Path(path).resolve()), st.st_size, st.st_mtime_ns)
    if key not in _hashes:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        _hashes[key] = h.hexdigest()
    return _hashes[key]


def reference(path, models_dir: Path = MODELS_DIR, relative: str = "") -> dict:
    """What a rig records of its model: `name` for a shipped one, `path` (and `relative`, the
    path from the .blend's folder, when there is one) for a user's file, and always `sha256`."""
    path = Path(path)
    shipped = {p.resolve(): cat for cat, p in bundled(models_dir)}
    name = shipped.get(path.resolve(), "")
    return {"name": name, "path": "" if name else str(path), "relative": "" if name else relative,
            "sha256": sha256(path)}


def describe(ref: dict) -> str:
    what = f"shipped model {ref['name']!r}" if ref.get("name") else f"model file {ref.get('path') or '?'}"
    return f"{what} (sha256 {ref.get('sha256', '')[:12] or 'unknown'})"


def locate(ref: dict, blend_dir: str = "", models_dir: Path = MODELS_DIR) -> Path:
    """The model file a rig was made with, wherever this machine keeps it: a shipped model by name
    (or, renamed, by hash), a user's file at its path, relative to the .blend, or by file name
    beside the .blend; the file must have the recorded sha256. LookupError says what is there."""
    want = ref.get("sha256", "")
    primary = []
    if ref.get("name"):
        primary += [p for cat, p in bundled(models_dir) if cat == ref["name"]]
    if ref.get("path"):
        primary.append(Path(ref["path"]))
        if blend_dir:
            if ref.get("relative", "").startswith("//"):
                primary.append(Path(blend_dir) / ref["relative"][2:])
            primary.append(Path(blend_dir) / Path(ref["path"]).name)
    changed = []
    for p in dict.fromkeys(primary):
        if p.is_file():
            if not want or sha256(p) == want:
                return p
            changed.append(p)
    for _, p in bundled(models_dir):  # the same file shipped under another name
        if want and sha256(p) == want:
            return p
    if changed:
        raise LookupError(f"the {describe(ref)} these meta-handles were made with has changed: {changed[0]} now "
                          f"has sha256 {sha256(changed[0])[:12]}. Generate again to use it; available models: "
                          f"{available(models_dir)}")
    raise LookupError(f"the {describe(ref)} these meta-handles were made with is not on this machine; available "
                      f"models: {available(models_dir)}. The sliders still drive the mesh; to Fit, install that "
                      f"model (or put the file beside the .blend) or Generate again with an available one")


@dataclass(frozen=True)
class HandleInfo:
    index: int  # the model's handle index: the same meaning on every shape of the category
    name: str  # the human name ("legs length") or "handle 3"
    prop: str  # the object custom property (and the shape key) of this handle


def handle_names(metadata: dict, count: int) -> list[str]:
    """The model's names for its `count` handles, or generic ones where it has none."""
    raw = metadata.get("handle_names")
    if raw is None or raw == "":
        return [f"handle {i}" for i in range(count)]
    try:
        names = json.loads(raw)
    except json.JSONDecodeError as e:
        raise ValueError(f"model metadata handle_names is not JSON: {e}") from None
    if not isinstance(names, list) or len(names) != count or not all(isinstance(n, str) for n in names):
        raise ValueError(f"model metadata handle_names must be a JSON list of {count} strings")
    return [n.strip() or f"handle {i}" for i, n in enumerate(names)]


MAX_NAME = 63  # Blender's limit for property and shape key names


def property_name(index: int, name: str) -> str:
    """The index keeps names unique and sorted, and says which model handle it is. Quotes and
    backslashes would break the driver's data path `["..."]`, so they are replaced."""
    clean = name.replace('"', "'").replace("\\", "/")
    return f"MH{index:02d} {clean}"[:MAX_NAME]


def used_handles(metadata: dict, sliders, ranges) -> list[HandleInfo]:
    """The handles that get a slider: those the model gives one (`Model.sliders`: the core's rule,
    every handle not named "unused") whose range is not empty."""
    names = handle_names(metadata, len(sliders))
    out = []
    for i, name in enumerate(names):
        lo, hi = float(ranges[i][0]), float(ranges[i][1])
        if not sliders[i] or not hi > lo:
            continue
        out.append(HandleInfo(i, name, property_name(i, name)))
    return out


class ModelCache:
    """Loaded models by (path, size, mtime): a file replaced on disk is read again."""

    def __init__(self):
        self._models = {}

    def load(self, path):
        import metahandles

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"model file not found: {path}")
        st = os.stat(path)
        key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
        if key not in self._models:
            self._models = {key: metahandles.load_model(path)}  # keep one: models are large
        return self._models[key]


MODELS = ModelCache()
