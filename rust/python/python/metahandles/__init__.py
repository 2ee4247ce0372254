"""metahandles: learned meta-handles for meshes.

The native core (Rust) computes control points and biharmonic coordinates on a volumetric
embedding of any mesh. Arrays in, arrays out (numpy, float64 / int64); the GIL is released while
the core works. Errors are ``MeshError`` (a mesh or mesh file that cannot be used),
``SolveError`` (weights that cannot be determined), ``ModelError`` (a model file
that cannot be used, or whose outputs overflow), ``ValueError`` (bad arguments, counts past
their limits, special files), ``MemoryError`` (a job larger than the machine's free memory,
refused before it starts) and ``OSError`` (files; a failed write leaves the old file), each
with a message that says what to do. ``load_model`` (a shipped model by name,
``shipped_models()``, or a file) / ``init_model`` give a ``Model`` whose ``predict_handles``
runs the networks and whose ``fit`` optimizes a source towards a target.
``detect_frame`` tells a mesh's up and front axes (by a model's shape prior when given one) and
whether it looks like the model's category; ``frame_rotation`` is the rotation of a given frame.
``pull`` finds slider values of a rig (basis, offsets per slider, ranges) that bring chosen
vertices to target positions (``drag_start`` finds the floor contacts once per drag).
"""

from ._native import (
    DEFAULT_RESOLUTION,
    MeshError,
    MetahandlesError,
    Model,
    ModelError,
    SolveError,
    __version__,
    biharmonic_coordinates,
    compute_weights,
    control_points,
    detect_frame,
    drag_start,
    floor_rows,
    frame_rotation,
    global_handles,
    import_checkpoint,
    init_model,
    load_mesh,
    load_model,
    model_metadata,
    prepare_mesh,
    pull,
    read_tet_mesh,
    rigid_part_offsets,
    sample_surface,
    shipped_models,
    write_tet_mesh,
)

__all__ = [
    "DEFAULT_RESOLUTION",
    "MeshError",
    "MetahandlesError",
    "Model",
    "ModelError",
    "SolveError",
    "__version__",
    "biharmonic_coordinates",
    "compute_weights",
    "control_points",
    "detect_frame",
    "drag_start",
    "floor_rows",
    "frame_rotation",
    "import_checkpoint",
    "global_handles",
    "init_model",
    "load_mesh",
    "load_model",
    "model_metadata",
    "prepare_mesh",
    "pull",
    "read_tet_mesh",
    "rigid_part_offsets",
    "sample_surface",
    "shipped_models",
    "write_tet_mesh",
]
