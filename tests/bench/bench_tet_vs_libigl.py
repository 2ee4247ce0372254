"""Benchmark: the `tet` method (whole `metahandles weights` process) against libigl's
biharmonic_coordinates call alone, on the same tet meshes and handles, in one run.

    python tests/bench/bench_tet_vs_libigl.py [CACHE_DIR]   # needs numpy, libigl, tetgen

Tet meshes are TetGen's (pip `tetgen`, quality switches pq1.5a<volume>) of real meshes, sized to
about 3k, 15k and 50k tet vertices, cached in CACHE_DIR (default target/bench-data). TetGen keeps
the input surface's vertices first and in order, so the surface mesh itself is what
`--method tet` gets. Both sides are timed best of 3. Prints a markdown table.
"""
import pathlib
import subprocess
import sys
import time

import igl
import numpy as np
import tetgen

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "metahandles"
MESHES = ROOT / "tests" / "data" / "meshes" / "clean"
REPEAT = 3  # both sides: best of 3
CASES = [  # (source mesh, TetGen max tet volume in the unit sphere)
    ("decimated-knight.off", 5e-5),
    ("fertility.off", 3e-5),
    ("fertility.off", 2.5e-6),
]


def read_off(path):
    rows = [line.split("#")[0].split() for line in open(path)]
    rows = [r for r in rows if r]
    start = 1 if rows[0][0].upper() == "OFF" and len(rows[0]) == 1 else 0
    nv, nf = int(rows[start][0]), int(rows[start][1])
    V = np.array([[float(x) for x in r[:3]] for r in rows[start + 1 : start + 1 + nv]])
    F = np.array([[int(x) for x in r[1:4]] for r in rows[start + 1 + nv : start + 1 + nv + nf]])
    return V, F


def orient_positive(V, T):
    a, b, c, d = (V[T[:, i]] for i in range(4))
    negative = np.einsum("ij,ij->i", a - d, np.cross(b - d, c - d)) > 0  # libigl's volume < 0
    T = T.copy()
    T[negative, 0], T[negative, 1] = T[negative, 1].copy(), T[negative, 0].copy()
    return T


def tet_case(cache, source, volume):
    stem = cache / f"{pathlib.Path(source).stem}_a{volume:g}"
    # (not with_suffix: it would cut "a2.5e-06" at its dot)
    mesh, surface = pathlib.Path(f"{stem}.mesh"), pathlib.Path(f"{stem}_surface.obj")
    if not mesh.exists():
        V, F = read_off(MESHES / source)
        V = V - (V.min(0) + V.max(0)) / 2
        V /= np.linalg.norm(V, axis=1).max()
        TV, TT = tetgen.TetGen(V, F).tetrahedralize(switches=f"pq1.5a{volume:g}Q")[:2]
        TT = orient_positive(TV, np.asarray(TT, np.int64))
        with open(mesh, "w") as f:
            f.write(f"MeshVersionFormatted 1\nDimension 3\nVertices\n{len(TV)}\n")
            f.writelines(f"{p[0]:.17g} {p[1]:.17g} {p[2]:.17g} 0\n" for p in TV)
            f.write(f"Tetrahedra\n{len(TT)}\n")
            f.writelines(f"{t[0]} {t[1]} {t[2]} {t[3]} 0\n" for t in TT + 1)
            f.write("End\n")
        with open(surface, "w") as f:
            f.writelines(f"v {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}\n" for p in V)
            f.writelines(f"f {t[0]} {t[1]} {t[2]}\n" for t in F + 1)
    return mesh, surface


def read_medit(path):
    lines = open(path).read().split("\n")
    i = lines.index("Vertices")
    n = int(lines[i + 1])
    V = np.array([[float(x) for x in line.split()[:3]] for line in lines[i + 2 : i + 2 + n]])
    j = lines.index("Tetrahedra")
    m = int(lines[j + 1])
    T = np.array([[int(x) for x in line.split()[:4]] for line in lines[j + 2 : j + 2 + m]]) - 1
    return V, T


def best_of(n, run):
    """The fastest of n runs, in seconds: the least disturbed by other work on the machine."""
    times = []
    for _ in range(n):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def main(cache):
    cache = pathlib.Path(cache)
    cache.mkdir(parents=True, exist_ok=True)
    print("| mesh | tet vertices | tets | libigl s (call) | metahandles s (whole process) | speed-up | max abs diff |")
    print("|---|---|---|---|---|---|---|")
    for source, volume in CASES:
        mesh, surface = tet_case(cache, source, volume)
        TV, TT = read_medit(mesh)
        out = cache / "out.npz"
        command = [CLI, "weights", surface, "--method", "tet", "--tet", mesh, "-o", out]
        ours = best_of(REPEAT, lambda command=command: subprocess.run(command, check=True, capture_output=True))
        d = np.load(out)
        # the surface vertices are tet vertices 0..n-1, so the control points are libigl's handles
        handles = [[int(h)] for h in d["control_points"]]
        scale, center = float(d["normalization_scale"]), d["normalization_center"]
        assert np.abs(TV[d["control_points"]] - (d["control_positions"] * scale + center)).max() < 1e-9
        theirs = best_of(REPEAT, lambda TV=TV, TT=TT, handles=handles: igl.biharmonic_coordinates(TV, TT, handles, 2))
        W = igl.biharmonic_coordinates(TV, TT, handles, 2)
        diff = np.abs(W[: len(d["weights"])] - d["weights"]).max()
        print(f"| {source} | {len(TV)} | {len(TT)} | {theirs:.3f} | {ours:.3f} | {theirs / ours:.1f}x | {diff:.1e} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else ROOT / "target" / "bench-data")
