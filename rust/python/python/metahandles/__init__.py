"""metahandles: learned meta-handles for meshes.

The native core (Rust) computes control points and biharmonic coordinates on a volumetric
embedding of any mesh. Arrays in, arrays out (numpy, float64 / int64); the GIL is released while
the core works. Errors are ``MeshError`` (a mesh or mesh file that cannot be used),
``SolveError`` (weights that cannot be determined), ``ModelError`` (a model file
that cannot be used), ``ValueError`` (bad arguments) and
``OSError`` (files), each with a message that says what to do. ``load_model`` /
``init_model`` give a ``Model`` whose ``predict_handles`` and ``fit`` run the networks.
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
    import_checkpoint,
    init_model,
    load_mesh,
    load_model,
    prepare_mesh,
    read_tet_mesh,
    rigid_part_offsets,
    sample_surface,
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
    "import_checkpoint",
    "init_model",
    "load_mesh",
    "load_model",
    "prepare_mesh",
    "read_tet_mesh",
    "rigid_part_offsets",
    "sample_surface",
    "write_tet_mesh",
]
