"""Tet meshes for the tet-method benchmark (fTetWild via pip `pytetwild`), cached.

    python tests/bench/make_bench_tets.py OUT_DIR

Writes OUT_DIR/fertility_<k>k.mesh and OUT_DIR/fertility_<k>k_surface.obj (the boundary surface,
whose vertices are tet vertices) at about 3k, 15k and 50k tet vertices. fTetWild takes minutes
at the largest size, hence the cache: existing files are kept.
"""
import pathlib, sys
import numpy as np, igl, trimesh, pytetwild

sys.path.insert(0, str(pathlib.Path(__file__).parents[1] / "data"))
from make_tets import orient_positive, write_medit  # noqa: E402

SOURCE = pathlib.Path(__file__).parents[1] / "data/meshes/clean/fertility.off"
SIZES = {3: 0.077, 15: 0.044, 50: 0.0295}  # thousand tet vertices: fTetWild edge length factor


def main(out):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    m = trimesh.load(SOURCE, force="mesh", process=False)
    V = np.asarray(m.vertices, float)
    V = V - (V.min(0) + V.max(0)) / 2
    V /= np.linalg.norm(V, axis=1).max()
    for k, edge in SIZES.items():
        name = out / f"fertility_{k}k"
        if name.with_suffix(".mesh").exists():
            continue
        TV, TT = pytetwild.tetrahedralize(V, np.asarray(m.faces, np.int32), edge_length_fac=edge, quiet=True)
        TV = np.asarray(TV, float)
        TT = orient_positive(TV, np.asarray(TT, np.int64))
        write_medit(name.with_suffix(".mesh"), TV, TT)
        BF = igl.boundary_facets(TT)
        BF = BF[0] if isinstance(BF, tuple) else BF
        used = np.unique(BF)
        remap = -np.ones(len(TV), np.int64)
        remap[used] = np.arange(len(used))
        with open(f"{name}_surface.obj", "w") as f:
            for p in TV[used]:
                f.write(f"v {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}\n")
            for t in remap[BF] + 1:
                f.write(f"f {t[0]} {t[1]} {t[2]}\n")
        print(f"{name}: {len(TV)} tet vertices, {len(TT)} tets", flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
