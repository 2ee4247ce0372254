"""addon/core/presets.py: presets from a Variants values file, matched through the file's
handle table (renamed sliders still match) or by name, bad files refused with a reason."""
import sys

import pytest
from conftest import ROOT

sys.path.insert(0, str(ROOT))
from addon.core.presets import values_presets  # noqa: E402

REC = {"handles": [{"index": 0, "name": "seat higher", "prop": "MH01 seat higher"},
                   {"index": 3, "name": "wider", "prop": "MH04 wider"}]}


def test_variants_become_presets_by_the_files_handle_table_and_by_name():
    doc = {"handles": [{"name": "old name", "index": 0}],
           "variants": [{"file": "dir/chair_0.glb", "values": {"old name": 0.1, "wider": -0.2, "gone": 1.0}},
                        {"values": {"MH04 wider": 0.3, "seat higher": float("nan")}}]}
    assert values_presets(doc, REC, "v.json") == {"chair_0": {"0": 0.1, "3": -0.2}, "variant 1": {"3": 0.3}}


@pytest.mark.parametrize("doc, why", [
    ([], "not a Variants values file"),
    ({"variants": [3]}, "variant 0 has no values"),
    ({"variants": [{"values": {"legs": 0.1}}]}, "no value in v.json names a meta-handle"),
])
def test_files_that_are_not_values_files_say_why(doc, why):
    with pytest.raises(ValueError, match=why):
        values_presets(doc, REC, "v.json")
