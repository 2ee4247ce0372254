"""Model files: the ones shipped in ``models/`` (one ``<category>.safetensors`` each) or any file
the user picks. Handle names come from the model's metadata key ``handle_names`` (a JSON list of
m strings); a handle named "unused" has an empty range and gets no slider."""
import json
import os
from dataclasses import dataclass
from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
UNUSED = "unused"


def bundled(models_dir: Path = MODELS_DIR) -> list[tuple[str, Path]]:
    """(category, path) of every shipped model, sorted by category."""
    if not models_dir.is_dir():
        return []
    return sorted((p.stem, p) for p in models_dir.glob("*.safetensors"))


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


def used_handles(metadata: dict, ranges, count: int) -> list[HandleInfo]:
    """The handles that get a slider: named anything but "unused", with a non-empty range."""
    names = handle_names(metadata, count)
    out = []
    for i, name in enumerate(names):
        lo, hi = float(ranges[i][0]), float(ranges[i][1])
        if name.lower() == UNUSED or not hi > lo:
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
