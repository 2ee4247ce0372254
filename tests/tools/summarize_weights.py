"""Print what a weights file (`metahandles weights ... -o X.npz`) holds and how exact it is.

    python tests/tools/summarize_weights.py X.npz
"""
import sys

import numpy as np


def main(path):
    d = np.load(path)
    W, V, C0 = d["weights"], d["vertices"], d["control_positions"]
    for k in ("vertices", "faces", "control_points", "control_positions", "weights", "points", "point_weights"):
        print(f"{k:18s} {str(d[k].shape):14s} {d[k].dtype}")
    print(f"partition of unity  max |W 1 - 1|  = {np.abs(W.sum(1) - 1).max():.2e}")
    print(f"linear precision    max |W C0 - V| = {np.abs(W @ C0 - V).max():.2e}")
    print(f"weights range       [{W.min():.3f}, {W.max():.3f}]")


if __name__ == "__main__":
    main(sys.argv[1])
