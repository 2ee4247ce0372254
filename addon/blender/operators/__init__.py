"""The operators (``bpy.ops.metahandles.*``), acting on the active object, one module per topic.
Each one checks and computes everything first and writes Blender data only once nothing can fail
any more: a failing operator reports why and changes nothing (`base.Operator`). All of them
support undo. Operators that only set values (Reset, Randomize, presets) do no work in proportion
to the mesh beyond one comparison of the Basis with the mesh, and key the sliders that are
animated, so a frame change keeps the result."""
from . import fit, generate, output, presets, sliders

classes = generate.classes + sliders.classes + fit.classes + output.classes + presets.classes
