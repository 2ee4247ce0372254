"""Parity with libigl itself (pip `libigl`): our biharmonic coordinates equal
igl.biharmonic_coordinates on the same tet meshes and handles.

The tet meshes are fTetWild's of real meshes (tests/data/make_tets.py); the surface given to the
`tet` method is each tet mesh's boundary, whose vertices are tet vertices (the authors' setup).
"""
import igl
import numpy as np
import pytest

import metahandles as mh

TETS = ["spot", "fertility", "knight", "blobby_3cc"]


def boundary_vertices(T):
    bf = igl.boundary_facets(T)
    bf = bf[0] if isinstance(bf, tuple) else bf
    return np.unique(bf)


@pytest.mark.parametrize("name", TETS)
def test_raw_coordinates_equal_libigl(data, name):
    V, T = mh.read_tet_mesh(data / "tets" / f"{name}.mesh")
    handles = np.random.default_rng(1).choice(boundary_vertices(T), 50, replace=False)
    ours = mh.biharmonic_coordinates(V, T, handles)
    theirs = igl.biharmonic_coordinates(V, T, [[int(h)] for h in handles], 2)
    assert theirs.shape == ours.shape == (len(V), 50)
    assert np.abs(ours - theirs).max() < 1e-8


def nearest(points, queries, chunk=512):
    return np.concatenate(
        [np.linalg.norm(queries[i : i + chunk, None] - points[None], axis=2).argmin(1) for i in range(0, len(queries), chunk)]
    )


@pytest.mark.parametrize("name", TETS)
def test_tet_method_equals_libigl_on_the_surface(data, name):
    surface = mh.load_mesh(data / "tets" / f"{name}_surface.obj")
    TV, T = mh.read_tet_mesh(data / "tets" / f"{name}.mesh")
    center, scale = np.asarray(surface["center"]), surface["scale"]
    TVn = (TV - center) / scale
    w = mh.compute_weights(surface["vertices"], surface["faces"], method="tet", tet_vertices=TVn, tets=T)
    # the tet vertex of every surface vertex, and the handles as libigl sees them
    idx = nearest(TVn, surface["vertices"])
    assert np.linalg.norm(TVn[idx] - surface["vertices"], axis=1).max() < 1e-9
    handles = idx[w["control_points"]]
    theirs = igl.biharmonic_coordinates(TVn, T, [[int(h)] for h in handles], 2)[idx]
    assert np.abs(w["weights"] - theirs).max() < 1e-8
    np.testing.assert_allclose(w["control_positions"], TVn[handles], atol=1e-15)


def test_triangle_coordinates_equal_libigl(data):
    m = mh.load_mesh(data / "meshes" / "clean" / "spot.obj")
    V, F = m["vertices"], m["faces"]
    handles = mh.control_points(V, F, 30)
    ours = mh.biharmonic_coordinates(V, F, handles)
    theirs = igl.biharmonic_coordinates(V, F, [[int(h)] for h in handles], 2)
    assert np.abs(ours - theirs).max() < 1e-8
