"""The arm's hand tile models for MaxEnt IRL (goalbayes/irl/arm_mdp.py)."""

from __future__ import annotations

import numpy as np
import pytest

from goalbayes.irl import maxent_irl
from goalbayes.irl.arm_mdp import HAND_MODELS, HandTiles, hand_mdp, hand_states


def _successor(mdp, s, a):
    row = mdp.transitions.getrow(s * mdp.num_actions + a)
    assert row.nnz == 1 and row.data[0] == 1.0  # deterministic
    return int(row.indices[0])


@pytest.mark.parametrize("model", HAND_MODELS)
def test_the_wall_runs_through_the_last_column(model):
    t = HandTiles(model, wall_x=0.4, tile=0.01)
    assert t.x_centres()[-1] == pytest.approx(0.4) and t.wall_column == t.nx - 1
    assert t.x_centres()[0] == pytest.approx(0.0)
    mdp = hand_mdp(t)
    assert mdp.num_states == t.nx * t.ny * t.nv == len(t.centres())


def test_reach_x_blocks_the_move_past_the_wall():
    t = HandTiles("reach_x", wall_x=0.4, tile=0.01)
    mdp = hand_mdp(t)
    wall = t.wall_column
    assert [_successor(mdp, wall, a) for a in range(3)] == [wall - 1, wall, wall]
    assert [_successor(mdp, 5, a) for a in range(3)] == [4, 5, 6]
    # with free space past the wall (the control), the move goes on
    free = hand_mdp(HandTiles("reach_x", wall_x=0.4, tile=0.01, beyond=3))
    assert _successor(free, wall, 2) == wall + 1


def test_reach_xv_contact_is_inelastic():
    t = HandTiles("reach_xv", wall_x=0.4, tile=0.01, max_speed=3)
    mdp = hand_mdp(t)
    c = t.max_speed
    s = (t.wall_column - 1) * t.nv + (c + 2)  # one column before the wall, moving +2
    i, k = divmod(_successor(mdp, s, 1), t.nv)  # keep the speed: would cross the wall
    assert (i, k) == (t.wall_column, c)  # stopped on the wall, velocity 0
    i, k = divmod(_successor(mdp, 10 * t.nv + c, 2), t.nv)  # accelerate from rest
    assert (i, k) == (11, c + 1)


def test_hand_states():
    hand = np.array([[0.0, 0.25], [0.101, 0.25], [0.43, 0.3], [0.2, 0.01]])
    t = HandTiles("reach_x", wall_x=0.4, tile=0.01)
    np.testing.assert_array_equal(hand_states(t, hand), [0, 10, 40, 20])
    xy = HandTiles("hand_xy", wall_x=0.4, tile=0.01)
    np.testing.assert_array_equal(hand_states(xy, hand[:2]), [25, 10 * xy.ny + 25])
    xv = HandTiles("reach_xv", wall_x=0.4, tile=0.01, every=2, max_speed=3)
    path = np.stack([np.arange(6) * 0.01 + 0.1, np.full(6, 0.25)], axis=1)
    np.testing.assert_array_equal(hand_states(xv, path), [10 * 7 + 3, 12 * 7 + 5, 14 * 7 + 5])


def test_maxent_explains_part_of_the_dwell_at_the_wall_by_the_wall():
    """One out-and-back path (16 states) that dwells 4 steps at the wall (column 5): the
    wall's reward above a middle column's is smaller when the model ends at the wall
    (blocked moves stay there) than when it has free space past it. Measured (l2 = 1e-3):
    0.48 with the wall, 1.08 without; the reward is compared within each model because it
    is identified only up to a constant."""
    path = [0] * 4 + [1, 2, 3, 4] + [5] * 4 + [4, 3, 2, 1]
    lift = {}
    for beyond in (0, 3):
        mdp = hand_mdp(HandTiles("reach_x", wall_x=0.05, tile=0.01, beyond=beyond))
        visits = np.bincount(path, minlength=mdp.num_states).astype(float)
        starts = np.eye(mdp.num_states)[0]
        r = maxent_irl(mdp, starts, visits, horizon=len(path), l2=1e-3).reward
        lift[beyond] = r[5] - r[2]
    assert 0 < lift[0] < 0.6 < 1.0 < lift[3]
