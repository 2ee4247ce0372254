"""Keeping parts rigid (rigid_part_offsets) and mirror-paired control points from Python."""
import numpy as np
import pytest

import metahandles as mh


def box(center, size):
    """A closed box: 8 corners, 12 triangles."""
    c, s = np.asarray(center, float), np.asarray(size, float) / 2
    v = np.array([[x, y, z] for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)], float) * s + c
    quads = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    f = np.array([t for q in quads for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])])
    return v, f


def two_legs():
    """Two separate leg-like boxes, mirror images of each other about X = 0."""
    (v1, f1), (v2, f2) = box([-0.5, 0, 0], [0.1, 0.1, 1.0]), box([0.5, 0, 0], [0.1, 0.1, 1.0])
    return np.vstack([v1, v2]), np.vstack([f1, f2 + len(v1)])


def test_bent_parts_come_out_affine_and_the_projection_is_linear():
    v, f = two_legs()
    bend = np.zeros((2, len(v), 3))
    # not affine on a box's corners (z^2 or an odd function of z would be: z is only +-0.5)
    bend[0, :, 0] = 0.3 * v[:, 1] * v[:, 2]  # twists each leg about z
    bend[1, :, 1] = 3.0 * v[:, 0] * v[:, 2]  # shears by x times z
    out = mh.rigid_part_offsets(v, f, bend)
    assert out.shape == bend.shape and out.dtype == np.float64
    for part in (slice(0, 8), slice(8, 16)):
        x = np.hstack([v[part], np.ones((8, 1))])
        for k in range(2):
            # each part's projected field is exactly affine in its positions
            coef, *_ = np.linalg.lstsq(x, out[k, part], rcond=None)
            np.testing.assert_allclose(x @ coef, out[k, part], atol=1e-12)
    assert np.abs(out - bend).max() > 1e-3  # a bend is not affine: it changed
    mix = mh.rigid_part_offsets(v, f, (0.7 * bend[0] - 1.3 * bend[1])[None])
    np.testing.assert_allclose(mix[0], 0.7 * out[0] - 1.3 * out[1], atol=1e-12)
    affine = np.zeros((1, len(v), 3))
    affine[0] = v @ np.array([[0.1, 0, 0], [0, 0.2, 0], [0.05, 0, -0.1]]) + [0.0, 0.3, 0.0]
    np.testing.assert_allclose(mh.rigid_part_offsets(v, f, affine), affine, atol=1e-12)


def test_bad_offsets_are_refused():
    v, f = two_legs()
    with pytest.raises(ValueError):
        mh.rigid_part_offsets(v, f, np.zeros((1, len(v) - 1, 3)))
    bad = np.zeros((1, len(v), 3))
    bad[0, 0, 0] = np.nan
    with pytest.raises(ValueError):
        mh.rigid_part_offsets(v, f, bad)


def test_mirror_pairs_place_control_points_in_mirror_images():
    v, f = two_legs()
    # refine a little so that there are enough vertices to choose from
    prepared = mh.prepare_mesh(v, f)
    w = mh.compute_weights(prepared["vertices"], prepared["faces"], count=8, points=256, resolution=12,
                           mirror_pairs=True)
    c = np.asarray(prepared["vertices"])[w["control_points"]]
    mirrored = c * [-1, 1, 1]
    nearest = np.linalg.norm(mirrored[:, None] - c[None], axis=2).min(axis=1)
    np.testing.assert_allclose(nearest, 0.0, atol=1e-12)
