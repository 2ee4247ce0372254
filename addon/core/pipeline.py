"""Generate, as plain arrays: mesh in its local frame -> model frame (up axis) -> normalized,
welded mesh -> control points and biharmonic coordinates W -> meta-handles M and ranges ->
per-vertex offsets D_i = W M_i, brought back to the local frame and to the caller's vertex order.
The deformation is then positions = V + sum_i a_i D_i, exactly the model's."""
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import frames
from .models import HandleInfo, property_name, used_handles

Progress = Callable[[float, str], None]

# The largest lattice resolution the extension offers. Nodes grow with the cube of the resolution
# and the solve's memory faster still: on a sphere-like mesh (spot) 64 peaks at 0.5 GB in 30 s on
# a 2-core machine, 128 asks for over 20 GB. What does not fit is refused by the core with a
# message, which the operator reports.
MAX_RESOLUTION = 64


def _quiet(fraction: float, what: str) -> None:
    pass


@dataclass
class Analysis:
    """A mesh made ready for the networks (all in the normalized model frame)."""

    up: str
    vertex_map: np.ndarray  # (n,) caller vertex -> welded row
    center: np.ndarray  # (3,) model frame
    scale: float
    weights: dict  # compute_weights' result
    mesh_vertices: np.ndarray | None = None  # (n_welded, 3) normalized, the rows of weights["weights"]
    mesh_faces: np.ndarray | None = None  # (f, 3) into mesh_vertices


@dataclass
class Result:
    handles: list[HandleInfo]
    ranges: np.ndarray  # (k, 2) soft range [L, R] of each used handle
    welded_offsets: np.ndarray  # (w, k, 3) D_i in the local frame, per welded vertex
    vertex_map: np.ndarray  # (n,) caller vertex -> welded row
    control_vertices: np.ndarray  # (c,) caller vertex indices of the control points
    control_local: np.ndarray  # (c, 3) C0 in the local frame
    handle_vectors: np.ndarray  # (k, c, 3) M_i in the local frame (per unit coefficient)

    def offset(self, i: int) -> np.ndarray:
        """(n, 3) D_i in the caller's vertex order (one handle at a time: 2M vertices x 15
        handles would be 720 MB at once)."""
        return self.offset_into(i, np.empty((len(self.vertex_map), 3)))

    def offset_into(self, i: int, out: np.ndarray) -> np.ndarray:
        """offset(i) written into `out` ((n, 3) float64), for callers that reuse one buffer: at
        millions of vertices every fresh array costs its page faults."""
        welded = self.welded_offsets[:, i]
        if len(welded) == len(self.vertex_map):  # nothing was welded: the map is the identity
            np.copyto(out, welded)
        else:
            np.take(welded, self.vertex_map, axis=0, out=out, mode="clip")  # indices are in range
        return out

    @property
    def offsets(self) -> np.ndarray:
        """(k, n, 3) every D_i, in the caller's vertex order."""
        return self.welded_offsets[self.vertex_map].transpose(1, 0, 2)


def _check(positions, triangles):
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    triangles = np.ascontiguousarray(triangles, dtype=np.int64)
    if positions.ndim != 2 or positions.shape[1] != 3 or len(positions) == 0:
        raise ValueError("the mesh has no vertices")
    if triangles.ndim != 2 or triangles.shape[1] != 3 or len(triangles) == 0:
        raise ValueError("the mesh has no faces")
    return positions, triangles


def analyze(positions, triangles, *, up="Z", count=50, control_vertices=None, resolution=None,
            points=4096, seed=0, mirror_pairs=False, progress: Progress = _quiet) -> Analysis:
    """Weld, normalize and compute W. `control_vertices` (caller indices) replaces automatic
    placement of `count` points; `mirror_pairs` places them in mirror pairs about X = 0, as a
    model with mirror-symmetric handles wants (its `mirror_pairs`)."""
    import metahandles

    positions, triangles = _check(positions, triangles)
    progress(0.05, "preparing the mesh")
    prep = metahandles.prepare_mesh(frames.to_model(positions, up), triangles)
    vmap = np.asarray(prep["vertex_map"], dtype=np.int64)
    n_welded = len(prep["vertices"])
    if control_vertices is not None:
        rows = vmap[np.asarray(control_vertices, dtype=np.int64)]
        uniq = list(dict.fromkeys(rows.tolist()))  # welded duplicates count once, order kept
        if len(uniq) != len(rows):
            raise ValueError("two selected control vertices are at the same position")
        control = np.array(uniq, dtype=np.int64)
    else:
        if count > n_welded:
            raise ValueError(f"the mesh has {n_welded} distinct vertices, fewer than the {count} control points asked for")
        control = None
    progress(0.15, "computing biharmonic coordinates")
    kwargs = dict(points=points, seed=seed)
    if resolution:
        kwargs["resolution"] = resolution
    if control is not None:
        kwargs["control_points"] = control
    else:
        kwargs["count"] = count
        if mirror_pairs:
            kwargs["mirror_pairs"] = True
    w = metahandles.compute_weights(prep["vertices"], prep["faces"], **kwargs)
    return Analysis(up, vmap, np.asarray(prep["center"], dtype=np.float64), float(prep["scale"]), w,
                    np.asarray(prep["vertices"], dtype=np.float64), np.asarray(prep["faces"], dtype=np.int64))


def meta_handles(model, analysis: Analysis, progress: Progress = _quiet, *, rigid_parts: bool = False,
                 global_handles: bool = False) -> Result:
    """`rigid_parts`: each connected part of the (welded) mesh moves by an affine map of itself
    (metahandles.rigid_part_offsets); the offsets stay linear in the sliders. `global_handles`:
    three more sliders after the learned ones (wider, deeper, taller: exact affine maps,
    `metahandles.global_handles`), numbered on from the model's handles, as Fit uses them."""
    import metahandles

    w = analysis.weights
    progress(0.6, "predicting meta-handles")
    pred = model.predict_handles(w["points"], w["point_weights"], w["control_positions"], **_floor(analysis))
    handles = used_handles(model.metadata, model.sliders, pred["ranges"])
    if not handles:
        raise ValueError("the model gives no usable meta-handle for this mesh (all ranges empty)")
    idx = [h.index for h in handles]
    M = np.asarray(pred["handles"], dtype=np.float64)[idx]  # (k, c, 3), normalized frame
    ranges = np.asarray(pred["ranges"], dtype=np.float64)[idx]
    if global_handles:
        g = metahandles.global_handles(w["points"], w["control_positions"])
        first = len(pred["ranges"])
        handles = handles + [HandleInfo(first + j, n, property_name(first + j, n)) for j, n in enumerate(g["names"])]
        M = np.concatenate([M, np.asarray(g["handles"], dtype=np.float64)])
        ranges = np.concatenate([ranges, np.asarray(g["ranges"], dtype=np.float64)])
    progress(0.85, "building the offsets")
    W = np.asarray(w["weights"], dtype=np.float64)  # (welded, c): duplicates share their offsets
    # Normalized offsets times scale are model-frame offsets; rotate back to local.
    M_local = frames.to_local(M * analysis.scale, analysis.up)
    k, c, _ = M_local.shape
    welded = (W @ M_local.transpose(1, 0, 2).reshape(c, 3 * k)).reshape(-1, k, 3)  # BLAS
    if rigid_parts:
        if analysis.mesh_vertices is None or analysis.mesh_faces is None:
            raise ValueError("keeping parts rigid needs the analysis' welded mesh (made by analyze)")
        # The projection onto each part's affine maps commutes with the rotation to local.
        welded = metahandles.rigid_part_offsets(analysis.mesh_vertices, analysis.mesh_faces,
                                                welded.transpose(1, 0, 2)).transpose(1, 0, 2)
    c0 = np.asarray(w["control_positions"], dtype=np.float64) * analysis.scale + analysis.center
    inverse = _first_caller_vertex(analysis.vertex_map)
    return Result(
        handles=handles,
        ranges=ranges,
        welded_offsets=welded,
        vertex_map=analysis.vertex_map,
        control_vertices=inverse[np.asarray(w["control_points"], dtype=np.int64)],
        control_local=frames.to_local(c0, analysis.up),
        handle_vectors=M_local,
    )


def _floor(analysis: Analysis) -> dict:
    """The weight rows of the mesh's floor contacts, for a model whose handles keep them on the
    floor (exactly, at the mesh's own vertices); nothing for other models."""
    import metahandles

    if analysis.mesh_vertices is None:
        return {}
    rows = metahandles.floor_rows(analysis.mesh_vertices)
    return {"floor_weights": np.asarray(analysis.weights["weights"], dtype=np.float64)[rows]}


def _first_caller_vertex(vertex_map: np.ndarray) -> np.ndarray:
    """welded row -> one caller vertex at that position"""
    inv = np.full(vertex_map.max() + 1, -1, dtype=np.int64)
    order = np.arange(len(vertex_map))[::-1]
    inv[vertex_map[order]] = order
    return inv


def target_points(positions, triangles, *, up="Z", points=4096, seed=0) -> np.ndarray:
    """A target mesh's surface sample in its own normalized model frame (what DeformNet expects)."""
    import metahandles

    positions, triangles = _check(positions, triangles)
    prep = metahandles.prepare_mesh(frames.to_model(positions, up), triangles)
    return metahandles.sample_surface(prep["vertices"], prep["faces"], points, seed=seed)["points"]


def fit(model, analysis: Analysis, handles: list[HandleInfo], target: np.ndarray):
    """The fitted coefficients of the used handles (the learned ones, then the global ones,
    numbered as `meta_handles` numbers them), bringing the analyzed source closest to `target`,
    and (before, after): the source's distance to the target undeformed and fitted, when the
    model reports it (None otherwise). A rig without global sliders gets the learned values of
    a fit that also moved the global handles."""
    w = analysis.weights
    out = model.fit(w["points"], w["point_weights"], w["control_positions"], target, **_floor(analysis))
    coeffs = np.asarray(out["coefficients"], dtype=np.float64)
    if "global_coefficients" in out:
        coeffs = np.concatenate([coeffs, np.asarray(out["global_coefficients"], dtype=np.float64)])
    distances = None
    if "distance_before" in out and "distance_after" in out:
        distances = (float(out["distance_before"]), float(out["distance_after"]))
    return coeffs[[h.index for h in handles]], distances
