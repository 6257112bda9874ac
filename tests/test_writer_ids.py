"""The writer's id checks of an instancer's frame (outputs/usd/vt.py): one sort of the ids and
one search of the hidden ones give what the old two searches and sorts gave, and the Points
twin of a pool takes the instancer's live mask instead of finding it again."""

import numpy as np
import pytest

from burnbake.outputs.usd.points import pool_points
from burnbake.outputs.usd.vt import _hidden_mask, _id_order, _members


def _old_visible(ids, hidden):
    """The writer's formulation before: a membership check, then ~isin by a second search."""
    if not _members(np.sort(ids), hidden).all():
        return None
    return ~_members(np.sort(hidden), ids)


def test_one_search_gives_the_old_membership_check_and_visible_mask():
    rng = np.random.default_rng(7)
    cases = [(np.arange(0), np.arange(0)), (np.arange(5), np.arange(0)),
             (np.arange(0), np.array([3])), (np.array([9, 2, 7]), np.array([7, 7, 2]))]
    for _ in range(300):
        n = int(rng.integers(1, 60))
        ids = rng.choice(10 * n, size=n, replace=False).astype(np.int64)
        hidden = rng.choice(ids, size=int(rng.integers(0, n + 1)))  # repeats allowed
        if rng.random() < 0.3:  # a hidden value that names no instance
            hidden = np.append(hidden, 10 * n + int(rng.integers(0, 5)))
        cases.append((ids, rng.permutation(hidden)))
    refused = 0
    for ids, hidden in cases:
        order = _id_order(ids)
        assert order is not None
        np.testing.assert_array_equal(order[1], np.sort(ids))
        got, want = _hidden_mask(*order, hidden), _old_visible(ids, hidden)
        if want is None:
            assert got is None, (ids, hidden)
            refused += 1
        else:
            np.testing.assert_array_equal(got, want)
    assert 0 < refused < len(cases)


def test_repeated_ids_are_refused():
    assert _id_order(np.array([4, 1, 4], np.int64)) is None
    assert _id_order(np.array([4, 1, 3], np.int64)) is not None


@pytest.mark.parametrize("given", [True, False])
def test_a_pools_points_take_the_instancers_live_mask(given):
    rng = np.random.default_rng(3)
    n = 40
    ids = rng.permutation(1000)[:n].astype(np.int64)
    hidden = ids[rng.random(n) < 0.4]
    d = dict(ids=ids, invisible_ids=hidden, positions=rng.random((n, 3), np.float32),
             velocities=rng.random((n, 3), np.float32), scales=rng.random(n, np.float32))
    primvars = {"displayColor": rng.random((n, 3), np.float32)}
    live = _hidden_mask(*_id_order(ids), hidden) if given else None
    out = pool_points(d, primvars, live=live)
    keep = ~np.isin(ids, hidden)
    np.testing.assert_array_equal(out["ids"], ids[keep])
    np.testing.assert_array_equal(out["positions"], d["positions"][keep])
    np.testing.assert_array_equal(out["primvars"]["displayColor"], primvars["displayColor"][keep])
