"""The mesh's frame: the networks expect Z up, symmetric in X, front towards -Y. A rotation R
(model = R @ local) takes the mesh's local coordinates there; offsets come back through its
transpose, so shape keys stay in the mesh's own coordinates.

In Blender the mesh is first seen in its world orientation (the rotation part of the object's
matrix: an OBJ imported with its 90 degree object rotation is upright), then Up and Front (world
axes) are given or AUTO: a model with a shape prior judges the 24 axis-aligned frames; without
one, AUTO keeps the world orientation (and the front that the given up axis implies)."""
import numpy as np

UP_AXES = ("Z", "Y", "X", "-Z", "-Y", "-X")
AUTO = "AUTO"
AXIS_CHOICES = (AUTO,) + UP_AXES

# Rows map local (x, y, z) to the model frame; each is a proper rotation taking `up` to +Z and
# keeping X (the mirror axis) where the up axis allows it.
_ROTATIONS = {
    "Z": ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    "Y": ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
    "-Y": ((1, 0, 0), (0, 0, 1), (0, -1, 0)),
    "-Z": ((1, 0, 0), (0, -1, 0), (0, 0, -1)),
    "X": ((0, 0, -1), (0, 1, 0), (1, 0, 0)),
    "-X": ((0, 0, 1), (0, 1, 0), (-1, 0, 0)),
}


def rotation(up) -> np.ndarray:
    """3x3 rotation R with model = R @ local: for an up axis name, or a rotation given as is."""
    if not isinstance(up, str):
        r = np.asarray(up, dtype=np.float64)
        if r.shape != (3, 3):
            raise ValueError(f"a frame rotation is 3x3, not {r.shape}")
        return r
    if up not in _ROTATIONS:
        raise ValueError(f"up axis must be one of {', '.join(UP_AXES)}, not {up!r}")
    return np.array(_ROTATIONS[up], dtype=np.float64)


def to_model(points: np.ndarray, up) -> np.ndarray:
    return np.asarray(points, dtype=np.float64) @ rotation(up).T


def to_local(vectors: np.ndarray, up) -> np.ndarray:
    """Directions (or positions) from the model frame back to the local frame (R is orthogonal)."""
    return np.asarray(vectors, dtype=np.float64) @ rotation(up)


def world_rotation(matrix) -> np.ndarray:
    """The rotation part of an object's 3x3 (or 4x4) world matrix, without its scale."""
    m = np.asarray(matrix, dtype=np.float64)[:3, :3]
    u, _, vt = np.linalg.svd(m)
    r = u @ vt
    if np.linalg.det(r) < 0:  # a mirrored object: keep a proper rotation
        r = u @ np.diag([1.0, 1.0, -1.0]) @ vt
    # An axis-aligned turn (90 degree steps) is made exact: the same mesh turned by quarter turns
    # then gives the very same model-frame coordinates, hence the same control points.
    rounded = np.round(r)
    if np.abs(r - rounded).max() < 1e-6 and (np.abs(rounded).sum(axis=0) == 1).all():
        return rounded
    return r


def _axis(name: str) -> str:
    return name.lower()


def choose(positions, triangles, world, up=AUTO, front=AUTO, model=None):
    """(R, frame) for a mesh: R with model = R @ local, and what was used: a dict with up, front
    (world axes), how ("given", "prior", "world"), description, and looks_like_category (None
    when the model cannot judge)."""
    import metahandles

    w = world_rotation(world)
    judged = model is not None and model.has_shape_prior
    if judged or front != AUTO:
        world_positions = np.asarray(positions, dtype=np.float64) @ w.T
        d = metahandles.detect_frame(world_positions, triangles, up=_axis(up), front=_axis(front),
                                     model=model if judged else None)
        frame = dict(up=d["up"], front=d["front"], how=d["method"], looks_like_category=d["looks_like_category"],
                     category_score=d["category_score"])
        r = np.asarray(d["rotation"], dtype=np.float64)
    else:
        r = rotation("Z" if up == AUTO else up)
        front_axis = [f"{'-' if v < 0 else ''}{'xyz'[i]}" for i, v in enumerate(-r[1]) if v != 0][0]
        up_axis = "z" if up == AUTO else _axis(up)
        frame = dict(up=up_axis, front=front_axis, how="world" if up == AUTO else "given",
                     looks_like_category=None, category_score=None)
    how = {"prior": "auto, the model's judgment", "given": "given", "world": "world orientation",
           "heuristics": "auto, by symmetry"}[frame["how"]]
    frame["description"] = f"up {frame['up'].upper()}, front {frame['front'].upper()} ({how})"
    return r @ w, frame
