"""Arrays out of a Blender mesh (foreach_get: no per-vertex Python loops)."""
import numpy as np


def triangles(mesh) -> np.ndarray:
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
