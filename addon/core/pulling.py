"""Pull, free of bpy: slider values that bring vertices of a rig to positions in the world, by
the native solve (``metahandles.pull``).

The rig's offsets are in the mesh's own coordinates; the artist drags in the world, and the
floor is the model frame's floor (its up, seen in the world). So ``PullRig`` carries the rig
once into a frame that is the world turned so that this up is +Z: distances there are the
world's, and the native solve keeps the floor contacts at their height along Z."""
from collections.abc import Mapping

import numpy as np

UP = np.array([0.0, 0.0, 1.0])
# A pinned vertex weighs this many dragged ones: it holds where it is, and the dragged vertex
# gets as close as the pins let it.
PIN_WEIGHT = 10.0


def turn_to_z(up) -> np.ndarray:
    """A rotation Q with Q @ up = +Z (the identity when up is +Z already)."""
    z = np.asarray(up, dtype=np.float64)
    z = z / np.linalg.norm(z)
    if np.allclose(z, UP, atol=1e-12):
        return np.eye(3)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]  # the axis least along up
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z])


class PullRig:
    """A rig ready to pull: basis (n, 3) and offsets (k, n, 3) in local coordinates, soft ranges
    (k, 2), the values the pull starts from and stays near (k,), the object's 4x4 world matrix
    and the model frame's up in local coordinates. Reads the whole rig once (the floor
    contacts); each solve reads only the pulled vertices."""

    def __init__(self, basis, offsets, ranges, values, world, up_local):
        import metahandles

        world = np.asarray(world, dtype=np.float64)
        linear, shift = world[:3, :3], world[:3, 3]
        up = linear @ np.asarray(up_local, dtype=np.float64)
        if not np.isfinite(up).all() or np.linalg.norm(up) < 1e-12:
            raise ValueError("the object's transform flattens its up axis: give it a scale other than 0")
        self.turn = turn_to_z(up)
        to_frame = self.turn @ linear
        self.basis = np.ascontiguousarray(np.asarray(basis, dtype=np.float64) @ to_frame.T + self.turn @ shift)
        self.offsets = np.ascontiguousarray(np.asarray(offsets, dtype=np.float64) @ to_frame.T)
        self.ranges = np.ascontiguousarray(ranges, dtype=np.float64).reshape(-1, 2)
        self.values = np.array(values, dtype=np.float64)
        self.start = metahandles.drag_start(self.basis, self.offsets, self.ranges, self.values)

    def world_positions(self, values, vertices) -> np.ndarray:
        """(t, 3) world positions of `vertices` at `values`."""
        v = np.asarray(vertices, dtype=np.int64)
        p = self.basis[v] + np.tensordot(np.asarray(values, dtype=np.float64), self.offsets[:, v], axes=1)
        return p @ self.turn  # back from the frame: Q^T p, row-wise

    def solve(self, targets: Mapping[int, object], weights=None) -> dict:
        """metahandles.pull's dict for `targets` {vertex: world position}, from the values the
        rig was made with; `weights` {vertex: weight} (default 1)."""
        import metahandles

        vertices = np.array(list(targets), dtype=np.int64)
        world = np.array([np.asarray(targets[v], dtype=np.float64).reshape(3) for v in targets]).reshape(-1, 3)
        w = None if weights is None else np.array([float(weights.get(v, 1.0)) for v in targets])
        return metahandles.pull(self.basis, self.offsets, self.ranges, self.values, vertices, world @ self.turn.T, w,
                                start=self.start)


def moved_most(names, before, after, ranges, count=3) -> list[tuple[str, float]]:
    """The `count` sliders that moved most, as (name, change), measured in their range's width."""
    before, after = np.asarray(before, dtype=np.float64), np.asarray(after, dtype=np.float64)
    ranges = np.asarray(ranges, dtype=np.float64).reshape(-1, 2)
    width = np.maximum(ranges[:, 1] - ranges[:, 0], 1e-12)
    change = after - before
    order = np.argsort(-np.abs(change) / width, kind="stable")
    return [(names[j], float(change[j])) for j in order[:count] if change[j] != 0.0]
