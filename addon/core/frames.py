"""The up-axis option: the networks expect Z up (symmetric in X). A rotation takes the mesh's
local frame into that frame; offsets come back through its transpose, so shape keys stay in the
mesh's own coordinates."""
import numpy as np

UP_AXES = ("Z", "Y", "X", "-Z", "-Y", "-X")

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


def rotation(up: str) -> np.ndarray:
    """3x3 rotation R with model = R @ local."""
    if up not in _ROTATIONS:
        raise ValueError(f"up axis must be one of {', '.join(UP_AXES)}, not {up!r}")
    return np.array(_ROTATIONS[up], dtype=np.float64)


def to_model(points: np.ndarray, up: str) -> np.ndarray:
    return np.asarray(points, dtype=np.float64) @ rotation(up).T


def to_local(vectors: np.ndarray, up: str) -> np.ndarray:
    """Directions (or positions) from the model frame back to the local frame (R is orthogonal)."""
    return np.asarray(vectors, dtype=np.float64) @ rotation(up)
