"""Arrays out of a Blender mesh (foreach_get: no per-vertex Python loops)."""
import numpy as np

from . import store


def triangles(mesh) -> np.ndarray:
    """Blender's own triangulation (the mesh's loop triangles), as vertex indices. Reading loop
    triangles through RNA costs 2-3 s at 2M vertices, so meshes of triangles and quads are split
    here the way Blender splits them (quads along 0-2, or along 1-3 where that would fold),
    from the corner and position arrays; meshes with n-gons go through the loop triangles."""
    n = len(mesh.polygons)
    starts = np.empty(n, dtype=np.int64)
    mesh.polygons.foreach_get("loop_start", starts)
    sizes = np.diff(starts, append=len(mesh.loops))  # polygons' corners are consecutive
    if n == 0 or sizes.max() > 4 or sizes.min() < 3:
        return _loop_triangles(mesh)
    corner = _corner_verts(mesh)
    co = store.positions32(mesh).reshape(-1, 3)
    first = np.cumsum(sizes - 2) - (sizes - 2)  # each polygon's first triangle
    out = np.empty((int((sizes - 2).sum()), 3), dtype=np.int64)
    tri = sizes == 3
    s = starts[tri]
    out[first[tri]] = np.stack([corner[s], corner[s + 1], corner[s + 2]], axis=1)
    quad = ~tri
    s = starts[quad]
    v0, v1, v2, v3 = corner[s], corner[s + 1], corner[s + 2], corner[s + 3]
    flip = _quad_flip(co[v0], co[v1], co[v2], co[v3])
    out[first[quad]] = np.stack([v0, v1, np.where(flip, v3, v2)], axis=1)
    out[first[quad] + 1] = np.stack([np.where(flip, v1, v0), v2, v3], axis=1)
    return out


def _quad_flip(p1, p2, p3, p4) -> np.ndarray:
    """Blender's is_quad_flip_v3_first_third_fast, in float32 like Blender: splitting along 0-2
    would fold the two triangles over each other."""
    d12, d13, d14 = p2 - p1, p3 - p1, p4 - p1

    def cross(a, b):
        return (a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])

    (a0, a1, a2), (b0, b1, b2) = cross(d12, d13), cross(d14, d13)
    return (a0 * b0 + a1 * b1 + a2 * b2) > np.float32(0.0)


def _corner_verts(mesh) -> np.ndarray:
    out = np.empty(len(mesh.loops), dtype=np.int32)
    attr = mesh.attributes.get(".corner_vert")
    if attr is not None:
        attr.data.foreach_get("value", out)
    else:
        mesh.loops.foreach_get("vertex_index", out)
    return out.astype(np.int64)


def _loop_triangles(mesh) -> np.ndarray:
    mesh.calc_loop_triangles()
    tri = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int64)
    mesh.loop_triangles.foreach_get("vertices", tri)
    return tri.reshape(-1, 3)


def selected_vertices(mesh) -> np.ndarray:
    sel = np.zeros(len(mesh.vertices), dtype=bool)
    mesh.vertices.foreach_get("select", sel)
    return np.flatnonzero(sel)



def selected_count(mesh) -> int:
    """Selected vertices, in Edit Mode too (where the mesh's own flags are stale)."""
    if mesh.is_editmode:
        return mesh.total_vert_sel
    sel = np.zeros(len(mesh.vertices), dtype=bool)
    mesh.vertices.foreach_get("select", sel)
    return int(sel.sum())
