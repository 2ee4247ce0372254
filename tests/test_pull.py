"""metahandles.pull on its own: a real rig (a real chair's biharmonic coordinates times the shipped
chair's sliders, plus the three size sliders), vertices pulled to positions the sliders can reach,
pins, limits, the floor, bad input."""
import numpy as np
import pytest
from conftest import DATA

import metahandles as mh

# the furniture test meshes are Y up, front +Z; the models' frame is Z up, front -Y
Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


@pytest.fixture(scope="module")
def rig():
    """The shipped chair's sliders and the size sliders on a real chair, in the models' frame."""
    m = mh.load_mesh(DATA / "meshes" / "furniture" / "chair-teck-scopia.obj")
    vertices = m["vertices"] @ Y_UP.T
    model = mh.load_model("chair")
    w = mh.compute_weights(vertices, m["faces"], count=50, points=4096, resolution=16, mirror_pairs=True)
    floor = w["weights"][mh.floor_rows(vertices)]
    pred = model.predict_handles(w["points"], w["point_weights"], w["control_positions"], floor_weights=floor)
    sliders = np.flatnonzero(model.sliders)
    sizes = mh.global_handles(w["points"], w["control_positions"])
    handles = np.concatenate([pred["handles"][sliders], sizes["handles"]])
    ranges = np.concatenate([pred["ranges"][sliders], sizes["ranges"]])
    offsets = np.einsum("nc,kcd->knd", w["weights"], handles)
    return vertices, offsets, ranges


def deform(rig, values, vertices=slice(None)):
    basis, offsets, _ = rig
    return basis[vertices] + np.tensordot(values, offsets[:, vertices], axes=1)


def hard(ranges):
    width = ranges[:, 1] - ranges[:, 0]
    return np.minimum(ranges[:, 0] - width, 0.0), np.maximum(ranges[:, 1] + width, 0.0)


def floor_keeping(rig, start, now, rng):
    """Values near `now`, inside the plausible ranges, that leave the floor contacts' mean height
    as it is (a random change projected off what moves it): reachable with the floor kept."""
    _, offsets, ranges = rig
    lifts = offsets[:, start["floor_vertices"], 2].T  # (f, k)
    width = ranges[:, 1] - ranges[:, 0]
    # in units of each range's width, so no slider's share of the change dwarfs the others'
    change = rng.uniform(-1, 1, len(width))
    if len(lifts):
        mean = lifts.mean(axis=0) * width  # how each slider moves the floor's mean height
        change -= mean * (mean @ change) / (mean @ mean)
    change *= width
    for scale in 0.8 ** np.arange(30):  # as large as stays in the plausible ranges
        truth = now + scale * change
        if np.all((ranges[:, 0] <= truth) & (truth <= ranges[:, 1])):
            return truth
    raise AssertionError("no change found that keeps the floor")


def random_setting(ranges, seed):
    """Seeded values in the middle half of each plausible range (room to move either way)."""
    rng = np.random.default_rng(seed)
    return ranges[:, 0] + (0.25 + 0.5 * rng.random(len(ranges))) * (ranges[:, 1] - ranges[:, 0]), rng


def test_a_reachable_target_is_recovered_within_one_percent_of_the_diagonal(rig):
    basis, offsets, ranges = rig
    for seed in range(3):
        now, rng = random_setting(ranges, seed)
        start = mh.drag_start(basis, offsets, ranges, now)
        assert start["diagonal"] == pytest.approx(np.linalg.norm(np.ptp(deform(rig, now), axis=0)))
        truth = floor_keeping(rig, start, now, rng)
        # the point that moves most, as an artist grabs the part to move
        vertex = int(np.argmax(np.linalg.norm(deform(rig, truth) - deform(rig, now), axis=1)))
        target = deform(rig, truth, [vertex])
        assert np.linalg.norm(target - deform(rig, now, [vertex])) > 0.02 * start["diagonal"], "a real move"
        out = mh.pull(basis, offsets, ranges, now, [vertex], target)
        got = deform(rig, out["values"], [vertex])
        assert np.linalg.norm(got - target) < 0.01 * start["diagonal"]
        assert out["distances"][0] == pytest.approx(np.linalg.norm(got - target))
        lo, hi = hard(ranges)
        assert np.all((lo <= out["values"]) & (out["values"] <= hi))
        assert not out["past_soft"].any()
        # the floor stayed: the contacts' mean height and the lowest point within 0.1 % of the diagonal
        heights = deform(rig, out["values"], start["floor_vertices"])[:, 2]
        assert abs(heights.mean() - start["floor_heights"].mean()) < 1e-3 * start["diagonal"]
        lowest = deform(rig, out["values"])[:, 2].min() - deform(rig, now)[:, 2].min()
        assert abs(lowest) < 1e-3 * start["diagonal"]


def test_pinned_vertices_hold_and_the_same_input_gives_the_same_values(rig):
    basis, offsets, ranges = rig
    now, _ = random_setting(ranges, 7)
    top = int(np.argmax(basis[:, 2]))
    pins = [int(np.argmin(basis[:, 0])), int(np.argmax(basis[:, 0]))]
    here = deform(rig, now, [top] + pins)
    targets = here.copy()
    targets[0] += [0.0, 0.05, 0.1]
    weights = np.array([1.0, 1.0, 1.0])
    out = mh.pull(basis, offsets, ranges, now, [top] + pins, targets, weights)
    moved = deform(rig, out["values"], [top] + pins)
    diagonal = mh.drag_start(basis, offsets, ranges, now)["diagonal"]
    assert np.linalg.norm(moved[0] - here[0]) > 0.02 * diagonal, "the dragged vertex moved"
    free = mh.pull(basis, offsets, ranges, now, [top], targets[:1])
    unpinned = deform(rig, free["values"], pins)
    # the pins hold much better than without them
    held = np.linalg.norm(moved[1:] - here[1:], axis=1).max()
    assert held < 0.01 * diagonal and held < 0.5 * np.linalg.norm(unpinned - here[1:], axis=1).max()
    again = mh.pull(basis, offsets, ranges, now, [top] + pins, targets, weights)
    np.testing.assert_array_equal(again["values"], out["values"])
    # drag_start's dict gives what pull finds by itself
    start = mh.drag_start(basis, offsets, ranges, now)
    reused = mh.pull(basis, offsets, ranges, now, [top] + pins, targets, weights, start=start)
    np.testing.assert_array_equal(reused["values"], out["values"])


def test_an_unreachable_target_stays_in_the_hard_limits_and_says_what_went_past(rig):
    basis, offsets, ranges = rig
    now = np.zeros(len(ranges))
    top = int(np.argmax(basis[:, 2]))
    far = deform(rig, now, [top]) + [0.0, 0.0, 10.0]  # 10 units up: 5 diagonals
    out = mh.pull(basis, offsets, ranges, now, [top], far)
    lo, hi = hard(ranges)
    assert np.all((lo <= out["values"]) & (out["values"] <= hi))
    assert out["past_soft"].any()
    past = (out["values"] < ranges[:, 0]) | (out["values"] > ranges[:, 1])
    np.testing.assert_array_equal(out["past_soft"], past)
    assert deform(rig, out["values"], [top])[0, 2] > deform(rig, now, [top])[0, 2]


def test_bad_input_is_a_value_error_naming_it(rig):
    basis, offsets, ranges = rig
    now = np.zeros(len(ranges))
    n = len(basis)
    with pytest.raises(ValueError, match=f"vertex {n} of a rig of {n} vertices"):
        mh.pull(basis, offsets, ranges, now, [n], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="one target per vertex"):
        mh.pull(basis, offsets, ranges, now, [0, 1], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="finite position"):
        mh.pull(basis, offsets, ranges, now, [0], [[np.nan, 0.0, 0.0]])
    with pytest.raises(ValueError, match="current values"):
        mh.pull(basis, offsets, ranges, now[:-1], [0], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="do not fit"):
        mh.pull(basis, offsets[:, :-1], ranges, now, [0], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="weights must be"):
        mh.pull(basis, offsets, ranges, now, [0], [[0.0, 0.0, 0.0]], [1.0, 2.0])
    with pytest.raises(ValueError, match="negative index"):
        mh.pull(basis, offsets, ranges, now, [-1], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="drag_start"):
        mh.pull(basis, offsets, ranges, now, [0], [[0.0, 0.0, 0.0]], start={"diagonal": 1.0})
