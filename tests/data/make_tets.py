"""Make the tet meshes the parity tests run libigl on (fTetWild through pip `pytetwild`).

    python tests/data/make_tets.py   # needs numpy, libigl, trimesh, pytetwild, pyvista

For each source mesh it writes tets/<name>.mesh (MEDIT, tets oriented so that libigl's signed
volume is positive) and tets/<name>_surface.obj, the tet mesh's boundary surface, whose vertices
are tet vertices (what the authors' pipeline feeds the `tet` method: fTetWild's __sf.obj).
Source meshes are normalized (bounding-box centre, unit sphere) before tetrahedralization.
"""
import pathlib

import igl
import numpy as np
import pytetwild
import trimesh

HERE = pathlib.Path(__file__).parent
SOURCES = {  # name: (file, fTetWild edge length factor)
    "spot": ("meshes/clean/spot.obj", 0.08),
    "fertility": ("meshes/clean/fertility.off", 0.06),
    "knight": ("meshes/clean/decimated-knight.off", 0.07),
    "blobby_3cc": ("meshes/hard/blobby_3cc.off", 0.07),
}


def orient_positive(V, T):
    a, b, c, d = (V[T[:, i]] for i in range(4))
    vol = -np.einsum("ij,ij->i", a - d, np.cross(b - d, c - d)) / 6.0
    T = T.copy()
    neg = vol < 0
    T[neg, 0], T[neg, 1] = T[neg, 1].copy(), T[neg, 0].copy()
    return T


def write_medit(path, V, T):
    with open(path, "w") as f:
        f.write("MeshVersionFormatted 1\nDimension 3\n")
        f.write(f"Vertices\n{len(V)}\n")
        for p in V:
            f.write(f"{p[0]:.17g} {p[1]:.17g} {p[2]:.17g} 0\n")
        f.write(f"Tetrahedra\n{len(T)}\n")
        for t in T + 1:
            f.write(f"{t[0]} {t[1]} {t[2]} {t[3]} 0\n")
        f.write("End\n")


def main():
    for name, (src, edge) in SOURCES.items():
        m = trimesh.load(HERE / src, force="mesh", process=False)
        V = np.asarray(m.vertices, float)
        lo, hi = V.min(0), V.max(0)
        V = V - (lo + hi) / 2
        V /= np.linalg.norm(V, axis=1).max()
        TV, TT = pytetwild.tetrahedralize(V, np.asarray(m.faces, np.int32), edge_length_fac=edge, quiet=True)
        TV = np.asarray(TV, float)
        TT = orient_positive(TV, np.asarray(TT, np.int64))
        write_medit(HERE / "tets" / f"{name}.mesh", TV, TT)
        BF = igl.boundary_facets(TT)
        BF = BF[0] if isinstance(BF, tuple) else BF
        used = np.unique(BF)
        remap = -np.ones(len(TV), np.int64)
        remap[used] = np.arange(len(used))
        with open(HERE / "tets" / f"{name}_surface.obj", "w") as f:
            f.write(f"# boundary of tets/{name}.mesh (fTetWild of {src}, edge_length_fac={edge})\n")
            for p in TV[used]:
                f.write(f"v {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}\n")
            for t in remap[BF] + 1:
                f.write(f"f {t[0]} {t[1]} {t[2]}\n")
        print(f"{name}: {len(TV)} tet vertices, {len(TT)} tets, {len(used)} surface vertices")


if __name__ == "__main__":
    main()
