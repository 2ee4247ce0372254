"""The public math of a mesh's meta-handles, free of bpy: set values by name, clamp them to the
ranges, deform, draw random variants from a seed. ``blender.api.rig(obj)`` builds one from an
object; scripts can also build one from arrays."""
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

Key = int | str

# Hard limits: the plausible (soft) range widened by its own width on both sides, so sliders can
# exaggerate up to 3x the predicted range; always including 0, the undeformed mesh.
EXAGGERATION = 1.0


def hard_limits(lo: float, hi: float) -> tuple[float, float]:
    span = hi - lo
    return min(lo - EXAGGERATION * span, 0.0), max(hi + EXAGGERATION * span, 0.0)


@dataclass
class MetaHandles:
    names: list[str]  # human names ("legs length")
    props: list[str]  # object custom property (and shape key) names
    indices: list[int]  # model handle indices (consistent across shapes of a category)
    ranges: np.ndarray  # (k, 2) soft range [L, R]
    basis: np.ndarray  # (n, 3) undeformed positions V
    offsets: np.ndarray  # (k, n, 3) D_i = W M_i, per unit coefficient
    limits: np.ndarray = field(init=False)  # (k, 2) hard range

    def __post_init__(self):
        self.ranges = np.asarray(self.ranges, dtype=np.float64).reshape(-1, 2)
        self.basis = np.asarray(self.basis, dtype=np.float64)
        self.offsets = np.asarray(self.offsets, dtype=np.float64)
        k = len(self.ranges)
        if not (len(self.names) == len(self.props) == len(self.indices) == k == len(self.offsets)):
            raise ValueError("names, properties, indices, ranges and offsets must have one entry per handle")
        if self.offsets.shape[1:] != self.basis.shape:
            raise ValueError(f"offsets {self.offsets.shape} do not match the basis {self.basis.shape}")
        self.limits = np.array([hard_limits(lo, hi) for lo, hi in self.ranges]).reshape(-1, 2)

    def __len__(self):
        return len(self.names)

    def position(self, key: Key) -> int:
        """Handle position from a human name, a property name, or a model index (int)."""
        if isinstance(key, (int, np.integer)):
            if key in self.indices:
                return self.indices.index(int(key))
            raise KeyError(f"no meta-handle with model index {key} (have {self.indices})")
        for table in (self.props, self.names):
            if key in table:
                return table.index(key)
        raise KeyError(f"no meta-handle named {key!r}; names: {', '.join(self.names)}")

    def values(self, mapping: Mapping[Key, float] | None = None, *, base: Sequence[float] | None = None) -> np.ndarray:
        """A full value vector: `base` (default all 0) with the given handles set."""
        out = np.zeros(len(self)) if base is None else np.array(base, dtype=np.float64)
        for key, v in (mapping or {}).items():
            out[self.position(key)] = float(v)
        return out

    def clamp(self, values: Iterable[float], *, soft: bool = False) -> np.ndarray:
        """Values clipped to the hard limits (or the plausible range with soft=True)."""
        lim = self.ranges if soft else self.limits
        return np.clip(np.asarray(values, dtype=np.float64), lim[:, 0], lim[:, 1])

    def deform(self, values: Iterable[float]) -> np.ndarray:
        """V + sum_i a_i D_i."""
        a = np.asarray(values, dtype=np.float64)
        if a.shape != (len(self),):
            raise ValueError(f"expected {len(self)} values, got shape {a.shape}")
        return self.basis + np.tensordot(a, self.offsets, axes=1)

    def random_values(self, seed: int, count: int = 1) -> np.ndarray:
        """(count, k) values uniform in the plausible ranges; the same seed gives the same rows,
        and row j does not depend on count."""
        rng = np.random.Generator(np.random.PCG64(int(seed)))
        u = rng.random((int(count), len(self)))
        return self.ranges[:, 0] + u * (self.ranges[:, 1] - self.ranges[:, 0])

    def variants(self, seed: int, count: int) -> Iterable[tuple[np.ndarray, np.ndarray]]:
        """(values, positions) of `count` random variants."""
        for a in self.random_values(seed, count):
            yield a, self.deform(a)
