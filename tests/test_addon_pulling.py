"""addon/core/pulling.py: a rig carried into the world for the pull solve (turned so the model's
up is +Z, where the floor is kept), world positions back, and the sliders that moved most."""
import sys

import numpy as np
from conftest import ROOT

sys.path.insert(0, str(ROOT))
from addon.core.pulling import PullRig, moved_most, turn_to_z  # noqa: E402


def test_turn_to_z_is_a_rotation_taking_up_to_z():
    for up in ([0, 0, 1], [0, 1, 0], [0, 0, -1], [1.0, -2.0, 0.5]):
        q = turn_to_z(up)
        np.testing.assert_allclose(q @ q.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(q) > 0
        np.testing.assert_allclose(q @ (np.asarray(up) / np.linalg.norm(up)), [0, 0, 1], atol=1e-12)
    np.testing.assert_array_equal(turn_to_z([0, 0, 1]), np.eye(3))


def tower():
    """A column of 3 x 3 x 5 points standing along its own +Y (Y up, as an OBJ is), with a stretch
    along that up, a sideways bend and a lift."""
    g = np.stack(np.meshgrid(np.arange(3.0), np.arange(5.0), np.arange(3.0), indexing="ij"), -1).reshape(-1, 3)
    offsets = np.zeros((3, len(g), 3))
    offsets[0, :, 1] = g[:, 1]  # taller about its floor y = 0
    offsets[1, :, 0] = 0.1 * g[:, 1] ** 2  # bends sideways, more at the top
    offsets[2, :, 1] = 1.0  # lifts everything, the floor too
    return g, offsets, np.array([[-0.2, 0.2], [-0.5, 0.5], [-0.1, 0.1]])


def test_the_floor_is_the_models_floor_in_the_world_and_targets_are_world_positions():
    basis, offsets, ranges = tower()
    # the object turned about its up (Y), moved and scaled: the floor is its y = 0 layer, not the
    # world's lowest z
    c, s = np.cos(0.5), np.sin(0.5)
    world = np.eye(4)
    world[:3, :3] = 2.0 * np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    world[:3, 3] = [5.0, 1.0, -3.0]
    now = [0.0, 0.0, 0.0]
    pr = PullRig(basis, offsets, ranges, now, world, up_local=[0, 1, 0])
    assert set(pr.start["floor_vertices"].tolist()) == {i for i, p in enumerate(basis) if p[1] == 0.0}
    top = int(np.argmax(basis[:, 1] + basis[:, 0] + basis[:, 2]))
    here = pr.world_positions(now, [top])[0]
    np.testing.assert_allclose(here, world[:3, :3] @ basis[top] + world[:3, 3])
    truth = np.array([0.1, -0.3, 0.0])  # reachable with the floor kept
    target = pr.world_positions(truth, [top])[0]
    out = pr.solve({top: target})
    np.testing.assert_allclose(pr.world_positions(out["values"], [top])[0], target, atol=0.01)
    np.testing.assert_allclose(out["values"], truth, atol=0.01)
    assert abs(out["values"][2]) < 1e-4  # the lift would raise the floor: it stays (within 0.05 % of its range)


def test_moved_most_measures_in_range_widths():
    names = ["a", "b", "c"]
    ranges = [[-1, 1], [-0.1, 0.1], [0, 4]]
    got = moved_most(names, [0, 0, 0], [0.5, 0.1, 0.0], ranges, count=3)
    assert got == [("b", 0.1), ("a", 0.5)]  # b moved half its width, a a quarter; c not at all
