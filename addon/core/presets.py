"""Presets from a Variants values file (``<name>_values.json``): plain data in, plain data out,
free of bpy."""
import math
from pathlib import Path

# A values file Variants writes is far smaller; anything larger is not one.
MAX_VALUES_FILE = 64 << 20


def values_presets(doc, rec, what) -> dict:
    """Presets (by model index) from a Variants values file: the file's handle table maps its
    names to model indices (so sliders renamed since still match); without one, names are
    matched against the display and property names."""
    if not isinstance(doc, dict) or not isinstance(doc.get("variants"), list):
        raise ValueError(f"{what} is not a Variants values file (no list of variants)")
    index_of = {h["name"]: h["index"] for h in rec["handles"]} | {h["prop"]: h["index"] for h in rec["handles"]}
    table = doc.get("handles")
    if isinstance(table, list):
        for e in table:
            if isinstance(e, dict) and isinstance(e.get("name"), str) and isinstance(e.get("index"), int):
                index_of[e["name"]] = e["index"]
    ours = {h["index"] for h in rec["handles"]}
    out = {}
    for j, v in enumerate(doc["variants"]):
        if not isinstance(v, dict) or not isinstance(v.get("values"), dict):
            raise ValueError(f"{what}: variant {j} has no values")
        name = Path(str(v.get("file") or f"variant {j}")).stem
        values = {str(index_of[k]): float(x) for k, x in v["values"].items()
                  if k in index_of and index_of[k] in ours and isinstance(x, (int, float)) and not isinstance(x, bool)
                  and math.isfinite(x)}
        if values:
            out[name] = values
    if not out:
        raise ValueError(f"no value in {what} names a meta-handle of this object (its names: "
                        f"{', '.join(h['name'] for h in rec['handles'])})")
    return out
