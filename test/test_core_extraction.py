# Copyright 2026 The irl_msd_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.
"""Goals, weights and critical steps of a learned reward (``docs/math.md`` sections 8-9)."""

import dataclasses

from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.extraction import (
    critical_steps, CRITICAL_Z, demonstrated_extent, demonstrated_shape, DemonstratedShape,
    extract_goals, funnel_runs, funnel_steps, GOAL_REACH, goals_from_mean, kink_steps,
    merge_close_steps, NOISE_WINDOW, position_terms, READING_INTERVAL, reading_stride,
    reported_funnel_steps, RIGHT_WALL, roundoff_floors, spread_noise_levels, spread_profile,
    velocity_solve)
from irl_msd_ros.core.targets import estimate_targets
from irl_msd_ros.core.task import DEFAULT_TASK_DICT, task_from_dict
from irl_msd_ros.evaluation.tasks import generated_task, named_task, resampled
import numpy as np
import pytest


def test_velocity_maximised_weight_is_the_schur_complement():
    """max_v of -s'Ss + s'l over v leaves -x'Wx + x'w (closed form vs brute force)."""
    rng = np.random.default_rng(0)
    a = rng.standard_normal((4, 4))
    S = (a @ a.T + 0.1 * np.eye(4))[None]
    lin = rng.standard_normal((1, 4))
    W, w = position_terms(S, lin, 2)
    x = rng.standard_normal(2)
    # the maximising v solves S_vv v = (l_v - 2 S_vx x) / 2
    v = np.linalg.solve(S[0, 2:, 2:], 0.5 * lin[0, 2:] - S[0, 2:, :2] @ x)
    s = np.concatenate([x, v])
    best = -s @ S[0] @ s + s @ lin[0]
    reduced = -x @ W[0] @ x + x @ w[0]
    constant = 0.25 * lin[0, 2:] @ np.linalg.solve(S[0, 2:, 2:], lin[0, 2:])
    assert best == pytest.approx(reduced + constant, rel=1e-10)


def test_goals_above_the_threshold_are_w_inverse_w_and_below_stay_at_the_mean():
    mean = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    W = np.array([np.diag([4.0, 2.0]), np.diag([4.0, 1e-6]), np.zeros((2, 2))])
    goal = np.array([10.0, -3.0])
    w = 2.0 * np.einsum('tij,j->ti', W, goal)     # a reward -(x - g)'W(x - g)
    goals, count = goals_from_mean(W, w, mean, threshold=1e-3)
    np.testing.assert_allclose(goals[0], goal)               # invertible: W^-1 w / 2
    np.testing.assert_allclose(goals[1], [goal[0], mean[1, 1]])   # weak direction: mean
    assert np.all(np.isnan(goals[2]))                        # no weight at all: no goal
    np.testing.assert_array_equal(count, [2, 1, 0])


def test_a_goal_beyond_the_reach_stays_at_the_mean_and_is_not_determined():
    mean = np.array([[1.0, 2.0], [3.0, 4.0]])
    W = np.tile(np.diag([4.0, 2.0]), (2, 1, 1))
    goals_wanted = np.array([[1.5, 2.0 - 2.9], [3.0 + 3.1, 4.0 + 0.5]])
    w = 2.0 * np.einsum('tij,tj->ti', W, goals_wanted)
    goals, count = goals_from_mean(W, w, mean, 1e-3, reach=3.0)
    np.testing.assert_allclose(goals[0], goals_wanted[0])          # both within 3
    np.testing.assert_allclose(goals[1], [mean[1, 0], goals_wanted[1, 1]])   # 3.1 > 3
    np.testing.assert_array_equal(count, [2, 1])
    # a step whose every direction lies beyond has no goal
    goals, count = goals_from_mean(W, w, mean, 1e-3, reach=0.4)
    assert np.all(np.isnan(goals)) and np.all(count == 0)
    unlimited, _ = goals_from_mean(W, w, mean, 1e-3)
    np.testing.assert_allclose(unlimited, goals_wanted)


def test_demonstrated_extent_is_the_box_diagonal_plus_the_largest_deviation():
    t = np.linspace(0.0, 1.0, 11)[:, None]
    mean = np.hstack([3.0 * t, 4.0 * np.sin(np.pi * t)])   # x spans 3, y spans 4
    cov = np.tile(np.eye(4), (11, 1, 1)) * 1e-4
    cov[5, :2, :2] = [[0.05, 0.03], [0.03, 0.05]]           # largest eigenvalue 0.08
    assert demonstrated_extent(mean, cov) == pytest.approx(5.0 + np.sqrt(0.08), rel=1e-12)
    # demonstrations that hold still still have an extent
    assert demonstrated_extent(np.ones((4, 2)), 0.09 * np.tile(np.eye(2), (4, 1, 1))) == \
        pytest.approx(0.3)


def test_a_weak_weight_far_from_the_demonstrations_has_no_goal():
    """A push the data fix, over a weight too weak to place its centre: no 1e4 goals."""
    T, joints = 4, 2
    mean = np.linspace([0.0, 0.0], [1.0, 0.5], T)
    cov = np.tile(np.eye(4), (T, 1, 1)) * 1e-2
    S = np.zeros((T, 4, 4))
    lin = np.zeros((T, 4))
    S[:, :2, :2] = np.diag([2.0, 1.0])
    lin[:, :2] = 2.0 * np.diag([2.0, 1.0]) @ np.array([0.9, 0.4])   # near the path
    S[1, :2, :2] = np.diag([2.0, 1e-2])                  # above the threshold, but weak
    lin[1, 1] = 2.0 * 1e-2 * 2e3                         # its goal 2000 rad out
    goals = extract_goals(S, lin, np.eye(joints), mean, cov)
    extent = demonstrated_extent(mean, cov)
    assert np.abs(goals.goals_joint - mean).max() <= GOAL_REACH * extent
    np.testing.assert_allclose(goals.goals_joint[1], [0.9, mean[1, 1]])
    np.testing.assert_array_equal(goals.determined, [2, 1, 2, 2])
    np.testing.assert_allclose(np.delete(goals.goals_joint, 1, axis=0),
                               np.tile([0.9, 0.4], (T - 1, 1)))
    # the thesis' reading (no reach) places it where the ratio says
    literal = extract_goals(S, lin, np.eye(joints), mean, cov, reach=None)
    assert literal.goals_joint[1, 1] == pytest.approx(2e3)


def test_extract_goals_in_task_space_and_unreachable_steps():
    T, joints = 5, 2
    projection = np.array([[1.0, 1.0], [0.0, 2.0], [1.0, -1.0]])
    goal_joint = np.array([0.5, -1.0])
    S = np.zeros((T, 4, 4))
    lin = np.zeros((T, 4))
    S[:, :2, :2] = np.diag([3.0, 5.0])
    lin[:, :2] = 2.0 * np.diag([3.0, 5.0]) @ goal_joint
    mean = np.zeros((T, joints))
    cov = np.tile(np.eye(4), (T, 1, 1))
    reachable = np.array([False, False, True, True, True])
    goals = extract_goals(S, lin, projection, mean, cov, reachable=reachable)
    np.testing.assert_allclose(goals.goals_task[2:], np.tile(projection @ goal_joint, (3, 1)))
    assert np.all(np.isnan(goals.goals_task[:2])) and np.all(goals.weights_task[:2] == 0)
    # R^TS = P^+' W P^+ maps back to W on the row space of P
    np.testing.assert_allclose(projection.T @ goals.weights_task[3] @ projection,
                               np.diag([3.0, 5.0]), atol=1e-12)


def _rewards_on_the_predicted_position(rng, T: int, joints: int, *, dt: float = 0.1,
                                       scaled: bool = False):
    """
    Return ``S`` ``(T, 2N, 2N)``, ``l`` and ``c`` of ``-scale (c'(x + dt v) - b)^2`` per step.

    ``c`` is a random direction; nothing of such a reward is left once ``v`` is free.
    """
    S = np.zeros((T, 2 * joints, 2 * joints))
    lin = np.zeros((T, 2 * joints))
    directions = []
    for t in range(T):
        c = rng.standard_normal(joints)
        u = np.concatenate([c, dt * c])
        scale = 10.0 ** rng.uniform(-3, 3) if scaled else 1.0
        S[t] = scale * np.outer(u, u)
        lin[t] = 2.0 * scale * rng.uniform(1, 20) * u
        directions.append(c)
    return S, lin, directions


def test_a_weight_that_cancels_in_the_schur_complement_has_no_goal():
    """A reward on ``x + dt v`` only has ``W = 0``: its rounding must not become goals."""
    rng = np.random.default_rng(3)
    T, joints = 6, 2
    S, lin, _ = _rewards_on_the_predicted_position(rng, T, joints, scaled=True)
    W, _ = position_terms(S, lin, joints)
    assert 0 < np.abs(W).max() < 1e-12 * np.abs(S).max()     # rounding, not zero
    mean = rng.standard_normal((T, joints))
    projection = np.eye(joints)
    goals = extract_goals(S, lin, projection, mean, np.tile(np.eye(4), (T, 1, 1)))
    assert np.all(np.isnan(goals.goals_task)) and np.all(goals.determined == 0)
    # without the floor the relative threshold keeps the rounding directions, and the
    # goals move off the mean by a ratio of two rounding errors
    unfloored, count = goals_from_mean(*position_terms(S, lin, joints), mean, 1e-3)
    kept = count > 0
    assert kept.any() and np.all(np.abs(unfloored[kept] - mean[kept]).max(axis=1) > 1e-3)
    # a step with a real weight beside them is still read, exactly (the demonstrations
    # go near its goal, as they do near a via point)
    mean[2] = [9.0, -2.0]
    S[2] = 0.0
    S[2, :2, :2] = np.diag([4.0, 2.0])
    lin[2] = 0.0
    lin[2, :2] = 2.0 * np.diag([4.0, 2.0]) @ np.array([10.0, -3.0])
    goals = extract_goals(S, lin, projection, mean, np.tile(np.eye(4), (T, 1, 1)))
    np.testing.assert_allclose(goals.goals_task[2], [10.0, -3.0])
    assert np.all(np.isnan(np.delete(goals.goals_task, 2, axis=0)))


def test_rounding_of_an_ill_conditioned_velocity_solve_has_no_goal():
    """Cancellation through ``cond(S_vv) = 1e9``: rounding can exceed ``1e-9 |S_t|`` there."""
    rng = np.random.default_rng(7)
    T, joints, dt = 8, 2, 0.1
    S, lin, directions = _rewards_on_the_predicted_position(rng, T, joints, dt=dt)
    for t, c in enumerate(directions):
        # W = 0 exactly; a sliver of velocity weight across c makes S_vv invertible with
        # cond(S_vv) = 1e9 (as MSD-ACL with full matching learns on the suite)
        across = np.array([-c[1], c[0]]) / np.linalg.norm(c)
        S[t, 2:, 2:] += 1e-9 * dt ** 2 * (c @ c) * np.outer(across, across)
    mean = np.zeros((T, joints))
    W, w = position_terms(S, lin, joints)
    largest = np.linalg.eigvalsh(W).max(axis=1)
    assert np.all(largest < roundoff_floors(S, joints))
    goals = extract_goals(S, lin, np.eye(joints), mean, np.tile(np.eye(4), (T, 1, 1)))
    assert np.all(np.isnan(goals.goals_task))
    # the solve's floor bounds any order of the product: with pinv's, S_xv (S_vv^+ S_vx),
    # the rounding exceeds the subtraction's floor, which alone would read goals off it
    pinv = np.linalg.pinv(S[:, 2:, 2:], rcond=1e-12, hermitian=True)
    W_pinv = S[:, :2, :2] - S[:, :2, 2:] @ pinv @ S[:, 2:, :2]
    w_pinv = lin[:, :2] - np.einsum('tij,tj->ti', S[:, :2, 2:] @ pinv, lin[:, 2:])
    largest_pinv = np.linalg.eigvalsh(0.5 * (W_pinv + np.swapaxes(W_pinv, 1, 2))).max(axis=1)
    assert np.any(largest_pinv > roundoff_floors(S))
    assert np.all(largest_pinv < roundoff_floors(S, joints))
    assert goals_from_mean(W_pinv, w_pinv, mean, 1e-3, roundoff_floors(S))[1].sum() > 0
    assert goals_from_mean(W_pinv, w_pinv, mean, 1e-3, roundoff_floors(S, joints))[1].sum() == 0


def test_velocity_solve_is_the_pseudo_inverse_and_its_condition_number():
    """One eigendecomposition of S_vv: pinv's gain and the kept eigenvalues' condition."""
    rng = np.random.default_rng(3)
    X = rng.standard_normal((5, 6, 6))
    S = X @ np.swapaxes(X, 1, 2)
    Q = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    S[1, 3:, 3:] = (Q * np.array([2.0, 1e-14, 0.0])) @ Q.T     # singular: one kept of three
    S[2, 3:, :] = S[2, :, 3:] = 0.0                              # no velocity weight at all
    gain, condition = velocity_solve(S, 3)
    for t in range(5):
        Svv = S[t, 3:, 3:]
        expected = S[t, :3, 3:] @ np.linalg.pinv(Svv, rcond=1e-12, hermitian=True)
        np.testing.assert_allclose(gain[t], expected, rtol=1e-10,
                                   atol=1e-12 * max(np.abs(expected).max(), 1.0))
        values = np.abs(np.linalg.eigvalsh(Svv))
        kept = values[values > 1e-12 * values.max()] if values.max() > 0 else values[:0]
        assert condition[t] == pytest.approx(kept.max() / kept.min() if kept.size else 0.0,
                                             rel=1e-10)
    assert condition[1] == pytest.approx(1.0) and condition[2] == 0.0


def test_a_position_weight_beside_an_ill_conditioned_velocity_weight_is_kept():
    """No coupling (``S_xv = 0``): nothing rounds, whatever ``cond(S_vv)`` is."""
    T, joints = 3, 2
    goal = np.array([0.4, -1.5])
    S = np.zeros((T, 4, 4))
    lin = np.zeros((T, 4))
    S[:, :2, :2] = np.diag([2e-6, 1e-6])                    # tiny against S_vv
    S[:, 2:, 2:] = np.diag([1.0, 1e-11])                   # cond(S_vv) = 1e11
    lin[:, :2] = 2.0 * np.diag([2e-6, 1e-6]) @ goal
    np.testing.assert_array_equal(roundoff_floors(S, joints), roundoff_floors(S))
    goals = extract_goals(S, lin, np.eye(joints), np.zeros((T, joints)),
                          np.tile(np.eye(4), (T, 1, 1)))
    np.testing.assert_allclose(goals.goals_task, np.tile(goal, (T, 1)), rtol=1e-12)


def test_funnel_steps_of_the_default_task_with_known_statistics(task, expert):
    profile = spread_profile(expert.marginals.cov, task.projection)
    assert funnel_steps(profile) == (25, 50)


def test_adjacent_via_points_form_a_plateau():
    task = task_from_dict({
        **DEFAULT_TASK_DICT, 'horizon': 60,
        'via_points': [{'step': 30, 'goal': [5, 0, 2], 'weight': 1e4},
                       {'step': 31, 'goal': [5.5, 0, 2], 'weight': 1e4},
                       {'step': 60, 'goal': [0, 4, 1], 'weight': 1e4}]})
    expert = make_expert(task)
    found = funnel_steps(spread_profile(expert.marginals.cov, task.projection))
    assert {30, 31, 60} <= set(found)


def test_three_adjacent_via_points_form_a_flat_run():
    task = task_from_dict({
        **DEFAULT_TASK_DICT, 'horizon': 60,
        'via_points': [{'step': 30, 'goal': [5, 0, 2], 'weight': 1e4},
                       {'step': 31, 'goal': [5.2, 0, 2], 'weight': 1e4},
                       {'step': 32, 'goal': [5.4, 0, 2], 'weight': 1e4},
                       {'step': 60, 'goal': [0, 4, 1], 'weight': 1e4}]})
    expert = make_expert(task)
    profile = spread_profile(expert.marginals.cov, task.projection)
    assert {30, 31, 32, 60} <= set(funnel_steps(profile))
    # a run of two cannot hold it: the pair rule alone misses the middle of the funnel
    assert not {30, 31, 32} <= set(funnel_steps(profile, longest=2))


def test_a_flat_run_must_be_flat_and_below_both_sides():
    noise = 0.01 * np.sin(np.arange(20) * 1.7)       # a noise level for the threshold
    v = np.linspace(0.0, 3.0, 20) + noise
    v[9:12] = -2.0 + noise[9:12]                      # a flat run of three at steps 10-12
    assert set(funnel_steps(v)) == {10, 11, 12}
    v[10] = -1.0                                      # no longer flat: the middle sticks up
    assert not {10, 11, 12} <= set(funnel_steps(v))


def test_funnel_steps_from_samples_ignore_the_first_two_steps(task, expert):
    demos = sample_demonstrations(expert, 50, seed=3)
    targets = estimate_targets(demos.states)
    found = funnel_steps(spread_profile(targets.cov, task.projection))
    assert set(found) == {25, 50}
    assert funnel_steps(np.array([0.0, -5.0, 1.0, 2.0, 3.0])) == ()


def _noise_level_by_definition(v, step, k, window):
    """``spread_noise_levels``' docstring at one 1-based step, window by window (plain)."""
    T = len(v)
    second = [v[i + k] - 2.0 * v[i] + v[i - k] for i in range(1 + k, T - k)]  # 0-based centres
    floor = 1e-12 * max(np.abs(v[1:]).max(), 1.0)
    level = max(1.4826 * np.median(np.abs(np.array(second) - np.median(second))), floor)
    if k == 1 or window == 0:
        return level

    size = len(second)

    def mirrored(i):                    # d c b a | a b c d | d c b a, repeated as needed
        i %= 2 * size
        return i if i < size else 2 * size - 1 - i

    def around(values, j):              # the window of `window k` steps either side
        return [values[mirrored(i)] for i in range(j - window * k, j + window * k + 1)]
    deviations = [abs(second[j] - np.median(around(second, j))) for j in range(size)]
    j = min(max(step - 1 - (1 + k), 0), size - 1)          # the nearest centre
    return max(level, 1.4826 * np.median(around(deviations, j)))


def _funnel_steps_by_definition(v, z, longest=4, flat_z=None, wall=4, stride=1,
                                noise_window=NOISE_WINDOW, right_wall=RIGHT_WALL):
    """Apply the rule of ``funnel_runs``' docstring, run by run (slow, plain)."""
    T, k = len(v), stride
    if T < max(4, 2 * k + 2) or not np.all(np.isfinite(v[1:])):
        return ()
    half = max(k // 2, 1)
    reach = right_wall * k if k > 1 else 1
    padded = np.concatenate([v, np.full(reach, np.inf)])    # +inf past the last step
    found = set()
    for first in range(2 * k + 1, T + 1):               # 1-based steps
        level = _noise_level_by_definition(v, first, k, noise_window)
        threshold = z * level
        tolerance = threshold if flat_z is None else flat_z * level
        for length in range(1, min(longest, T - first + 1) + 1):
            run = v[first - 1:first - 1 + length]
            if length > 1 and run.max() - run.min() >= tolerance:
                break
            after = first + length - 1                  # 0-based index of the step after
            # the left wall: the highest of the `wall k` steps before the run, from step 2;
            # the right wall: the highest of the `right_wall k` steps after it (k = 1: one)
            wall_top = v[max(first - 1 - wall * k, 1):first - 1].max()
            right = padded[after:after + reach].max()
            # below every step within half an interval either side (k = 1: the neighbours)
            left_low = v[first - 1 - half:first - 1].min()
            right_low = padded[after:after + half].min()
            if wall_top - run[0] > threshold and right - run[-1] > threshold and \
                    min(left_low, right_low) > run.max():
                found.update(range(first, first + length))
                break
    return tuple(sorted(found))


def test_funnel_steps_follow_their_definition_on_random_profiles():
    rng = np.random.default_rng(5)
    nonempty = strided = 0
    for _ in range(600):
        T = int(rng.integers(2, 90))
        v = np.cumsum(rng.normal(size=T)) * rng.choice([0.01, 1.0, 10.0])
        for _ in range(int(rng.integers(0, 4))):           # funnels, some of them flat runs
            t = int(rng.integers(0, T))
            v[t:t + int(rng.integers(1, 6))] -= rng.uniform(0.0, 20.0)
        z = float(rng.choice([1.0, 2.5]))
        flat_z = [None, 1.0, 5.0][int(rng.integers(0, 3))]
        wall = int(rng.choice([1, 2, 4]))
        stride = int(rng.choice([1, 1, 2, 3, 10]))
        # the neighbourhood's noise level and the right wall, and the rule without them
        noise_window, right_wall = [(NOISE_WINDOW, RIGHT_WALL), (0, 1), (2, 3)][
            int(rng.integers(0, 3))]
        expected = _funnel_steps_by_definition(v, z, flat_z=flat_z, wall=wall, stride=stride,
                                               noise_window=noise_window,
                                               right_wall=right_wall)
        assert funnel_steps(v, z=z, flat_z=flat_z, wall=wall, stride=stride,
                            noise_window=noise_window, right_wall=right_wall) == expected
        nonempty += bool(expected)
        strided += bool(expected) and stride > 1
    assert nonempty > 200 and strided > 60


def test_a_funnel_whose_spread_narrows_over_several_steps_has_its_left_wall_there():
    """The demonstrator narrows the spread gradually and widens it at once (FUNNEL_WALL)."""
    noise = 0.05 * np.sin(np.arange(40) * 1.7)
    v = np.linspace(0.0, 4.0, 40) + noise
    second = np.diff(v[1:], 2)
    level = 1.4826 * np.median(np.abs(second - np.median(second)))
    # steps 17-20 descend by 1.5 noise levels each, step 21 rises by 10 levels
    v[16:20] = v[15] - 1.5 * level * np.arange(1, 5)
    v[20] = v[19] + 10 * level
    v[21:] = v[20] + np.linspace(0.1, 1.0, 19) + noise[21:]
    assert funnel_runs(v, wall=1) == ()              # no single step descends 2.5 levels
    # over the four steps before it the run descends by 4.5 levels, over two by 3; steps
    # 19 and 20 lie within the flatness tolerance: a run, reported by its last step
    assert funnel_runs(v) == ((19, 20),)
    assert funnel_runs(v, wall=2) == ((19, 20),)
    assert reported_funnel_steps(funnel_runs(v), np.zeros(41)) == (20,)


def test_the_flatness_tolerance_decides_whether_an_uneven_pair_is_one_run():
    noise = 0.01 * np.sin(np.arange(20) * 1.7)
    v = np.linspace(0.0, 3.0, 20) + noise
    second = np.diff(v[1:], 2)
    level = 1.4826 * np.median(np.abs(second - np.median(second)))
    v[9:11] = -2.0, -2.0 + 1.5 * level        # a pair at steps 10-11, 1.5 levels apart
    assert set(funnel_steps(v)) == {10, 11}                 # flat within 2.5 levels
    assert not {10, 11} & set(funnel_steps(v, flat_z=1.0))  # a step, not a run, at 1.0
    assert set(funnel_steps(v, flat_z=1.0, z=1.0)) == {10}  # (alone it is 1.5 deep)
    # the depth threshold does not move with it: a shallow pair stays undetected
    v[9:11] = v[8] - 0.5 * level, v[8] - 0.5 * level
    assert not {10, 11} & set(funnel_steps(v, flat_z=100.0))


def _adjacent_task():
    return task_from_dict({
        **DEFAULT_TASK_DICT, 'horizon': 60,
        'via_points': [{'step': 20, 'goal': [3, 1, 2], 'weight': 1e2},
                       {'step': 30, 'goal': [5, 0, 2], 'weight': 1e4},
                       {'step': 31, 'goal': [5.5, 0, 2], 'weight': 1e4},
                       {'step': 60, 'goal': [0, 4, 1], 'weight': 1e4}]})


def test_the_fourth_difference_of_the_mean_path_is_the_bend_of_the_mean_acceleration():
    """kappa_s = dt^2 (a_{s-2} - 2 a_{s-1} + a_s), zero except at via points (math.md 9)."""
    task = _adjacent_task()
    expert = make_expert(task)
    x = expert.marginals.mean[:, :task.joints]
    policy = expert.policy
    actions = np.einsum('tij,tj->ti', policy.K, expert.marginals.mean[:-1]) + policy.k
    kappa = x[:-4] - 4.0 * x[1:-3] + 6.0 * x[2:-2] - 4.0 * x[3:-1] + x[4:]   # s = 3..T-2
    bend = task.dt ** 2 * (actions[:-2] - 2.0 * actions[1:-1] + actions[2:])  # a_{s-2..s}
    np.testing.assert_allclose(kappa, bend[:kappa.shape[0]], rtol=0,
                               atol=1e-9 * np.abs(bend).max())
    size = np.linalg.norm(kappa, axis=1)
    bent = set(np.flatnonzero(size > 1e-6 * size.max()) + 3)
    assert bent == {20, 30, 31}     # 60 = T lies beyond the fourth difference's reach


def test_kink_steps_of_known_statistics_are_the_via_points_before_the_last_two_steps(
        task, expert):
    assert kink_steps(expert.marginals.mean, task.projection) == (25,)   # 50 = T
    adjacent = _adjacent_task()
    assert kink_steps(make_expert(adjacent).marginals.mean, adjacent.projection) == \
        (20, 30, 31)


def _bent_path(rng, T, d, bends, noise):
    """Positions whose acceleration is linear, its slope turned by 0.3 at ``bends`` (1-based)."""
    slope = rng.standard_normal(d)
    a = np.zeros((T, d))
    a[0] = rng.standard_normal(d)
    for t in range(1, T):
        if t + 1 in bends:          # a_{s-1} (0-based s - 2) is where the slope changes
            turn = rng.standard_normal(d)
            slope = slope + 3.0 * turn / np.linalg.norm(turn)
        a[t] = a[t - 1] + 0.1 * slope
    x = np.zeros((T, d))
    for t in range(T - 2):
        x[t + 2] = 2.0 * x[t + 1] - x[t] + a[t]
    return x + noise * rng.standard_normal((T, d))


def test_kink_steps_find_bends_above_the_sampling_noise_and_nothing_in_noise_alone():
    rng = np.random.default_rng(7)
    projection = np.array([[1.0, 0.5, 0.0], [0.0, 1.0, -0.3], [0.2, 0.0, 1.0]])
    bends = {12, 13, 40}        # each bend 0.3, the noise of kappa 0.008 per direction
    for _ in range(20):
        path = _bent_path(rng, 80, 3, bends, noise=1e-3)
        assert set(kink_steps(path, projection)) == bends
    alarms = sum(len(kink_steps(_bent_path(rng, 80, 3, set(), noise=1e-3), projection))
                 for _ in range(200))
    assert alarms == 0
    # the same noise at a lower threshold does make false alarms: the test can fail
    assert sum(len(kink_steps(_bent_path(rng, 80, 3, set(), noise=1e-3), projection,
                              z=2.5)) for _ in range(200)) > 0


def test_kink_steps_are_invariant_to_the_projection_of_one_row_space():
    rng = np.random.default_rng(3)
    path = _bent_path(rng, 60, 3, {25, 26}, noise=1e-3)
    P = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    rank_deficient = np.vstack([P, P[0] + 2.0 * P[1]])          # the same row space
    assert kink_steps(path, P) == kink_steps(path, rank_deficient) == (25, 26)
    velocities = np.vstack([np.diff(path, axis=0), path[-1:] - path[-2:-1]])   # dt = 1
    assert kink_steps(np.hstack([path, velocities]), P) == (25, 26)


def test_mean_velocities_show_bends_that_the_positions_own_noise_hides():
    """``u_{s+1} - 3 u_s + 3 u_{s-1} - u_{s-2} = kappa_s / dt`` without the positions' noise."""
    rng = np.random.default_rng(5)
    projection = np.eye(3)
    clean = _bent_path(rng, 80, 3, {20, 50}, noise=0.0)
    velocities = np.vstack([np.diff(clean, axis=0), np.zeros((1, 3))])   # dt = 1
    velocities += 1e-3 * rng.standard_normal(velocities.shape)
    positions = clean + 0.05 * rng.standard_normal(clean.shape)          # kappa noise 0.4
    assert not {20, 50} & set(kink_steps(positions, projection))
    assert set(kink_steps(np.hstack([positions, velocities]), projection)) == {20, 50}


def test_kink_steps_without_enough_steps_or_finite_values_are_empty():
    projection = np.eye(2)
    assert kink_steps(np.zeros((4, 2)), projection) == ()
    path = np.cumsum(np.ones((30, 2)), axis=0)
    path[5, 1] = np.nan
    assert kink_steps(path, projection) == ()
    assert kink_steps(np.zeros((30, 2)), projection) == ()      # no motion, no bend


def test_critical_steps_join_funnels_and_bends(task, expert):
    mean, cov = expert.marginals.mean, expert.marginals.cov
    assert critical_steps(mean, cov, task.projection) == (25, 50)
    # gen-11 of the suite: two pairs of adjacent via points, 35-36 and 67-68; with these
    # 20 demonstrations sampling noise breaks up the first pair's funnel where its left
    # wall is the step before alone, and the bends find it; the four steps before it make
    # it a funnel again (FUNNEL_WALL)
    suite_task = generated_task(11)
    projection = suite_task.task.projection
    demos = sample_demonstrations(make_expert(suite_task.task), 20, seed=2)
    targets = estimate_targets(demos.states)
    profile = spread_profile(targets.cov, projection)
    bends = set(kink_steps(targets.mean, projection))
    found = critical_steps(targets.mean, targets.cov, projection)
    assert not {35, 36} & set(funnel_steps(profile, wall=1)) and bends == {35, 36, 67, 68}
    assert funnel_runs(profile) == ((35, 36), (67, 68))
    assert set(found) == bends == {35, 36, 67, 68}
    T, n = targets.mean.shape
    assert found == extract_goals(np.zeros((T, n, n)), np.zeros((T, n)), projection,
                                  targets.mean, targets.cov).critical_steps


def test_a_flat_funnel_run_reports_its_last_step_and_its_bending_steps():
    from irl_msd_ros.core.extraction import (
        funnel_runs, kink_levels, reported_funnel_steps, RUN_BEND_Z)
    rng = np.random.default_rng(0)
    profile = 10.0 + 0.01 * rng.standard_normal(60)
    profile[20:] += 0.5 * np.arange(40)          # the spread widens after the funnel
    profile[:18] += 0.5 * np.arange(18, 0, -1)   # and narrows before it
    profile[18:20] = 1.0                         # a flat bottom at steps 19-20
    assert funnel_runs(profile) == ((19, 20),)
    assert funnel_steps(profile) == (19, 20)                 # the support takes the run
    flat = np.zeros(61)
    assert reported_funnel_steps(funnel_runs(profile), flat) == (20,)
    bent = flat.copy()
    bent[19] = RUN_BEND_Z + 0.1                  # both steps bend: adjacent via points
    assert reported_funnel_steps(funnel_runs(profile), bent) == (19, 20)
    bent[19] = RUN_BEND_Z - 0.1
    assert reported_funnel_steps(funnel_runs(profile), bent) == (20,)
    # kink_levels is what kink_steps thresholds, one entry per 1-based step
    suite_task = generated_task(11)
    mean = make_expert(suite_task.task).marginals.mean
    levels = kink_levels(mean, suite_task.task.projection)
    assert levels.shape == (mean.shape[0] + 1,) and not levels[:3].any()
    assert not levels[-2:].any()
    assert kink_steps(mean, suite_task.task.projection) == tuple(
        int(s) for s in np.flatnonzero(levels > 6.0))
    assert not kink_levels(mean[:4], suite_task.task.projection).any()   # < 5 steps


def test_a_funnel_that_ends_just_before_a_bend_is_that_bend_seen_early():
    from irl_msd_ros.core.extraction import BEND_REACH, KINK_Z, RUN_BEND_Z
    runs = ((19, 20),)
    levels = np.zeros(61)
    assert reported_funnel_steps(runs, levels) == (20,)
    # the reach alone: the next step's own rule (next_z) is the test below
    alone = {'next_z': np.inf}
    for after in range(1, BEND_REACH + 1):          # a bend 1..BEND_REACH steps after
        bent = levels.copy()
        bent[20 + after] = KINK_Z + 0.1
        assert reported_funnel_steps(runs, bent, **alone) == ()
        assert reported_funnel_steps(runs, bent, reach=0, **alone) == (20,)
        bent[20] = RUN_BEND_Z + 0.1                 # the step bends itself: kept
        assert reported_funnel_steps(runs, bent, **alone) == (20,)
        bent[20], bent[20 + after] = 0.0, KINK_Z - 0.1    # not a bend kink_steps reports
        assert reported_funnel_steps(runs, bent, **alone) == (20,)
    farther = levels.copy()
    farther[21 + BEND_REACH] = KINK_Z + 0.1
    assert reported_funnel_steps(runs, farther) == (20,)
    before = levels.copy()
    before[19] = before[18] = KINK_Z + 0.1          # a bend before the run's end drops nothing
    assert reported_funnel_steps(runs, before) == (19, 20)
    # gen-02 of the suite, via points 42, 43 (adjacent) and 105, 20 demonstrations of seed
    # 12: the pair's spread is lowest at 41, one step before the bends that find it
    suite_task = generated_task(2)
    projection = suite_task.task.projection
    targets = estimate_targets(sample_demonstrations(make_expert(suite_task.task), 20,
                                                     seed=12).states)
    shape = demonstrated_shape(targets.mean, targets.cov, projection)
    assert shape.runs == ((41,), (43,), (105,)) and shape.bends == (42, 43)
    assert 41 in reported_funnel_steps(shape.runs, shape.levels, reach=0, next_z=np.inf)
    assert critical_steps(targets.mean, targets.cov, projection) == (42, 43, 105)


def test_a_funnel_a_step_early_is_the_bending_step_after_it():
    from irl_msd_ros.core.extraction import KINK_Z, RUN_BEND_Z
    from irl_msd_ros.core.inference import targets_from_states
    from irl_msd_ros.core.options import SolverConfig
    from irl_msd_ros.evaluation.suite import demonstration_seed
    runs = ((19, 20), (40,))
    levels = np.zeros(61)
    assert reported_funnel_steps(runs, levels) == (20, 40)
    levels[21] = RUN_BEND_Z + 0.1                   # the step after the first run bends
    assert reported_funnel_steps(runs, levels) == (21, 40)
    assert reported_funnel_steps(runs, levels, next_z=np.inf) == (20, 40)
    assert reported_funnel_steps(runs, levels, next_z=KINK_Z) == (20, 40)
    levels[20] = RUN_BEND_Z + 0.1                   # and the last step bends itself: both
    assert reported_funnel_steps(runs, levels) == (20, 21, 40)
    ends = np.zeros(41)                             # a run at the last step has no step after
    assert reported_funnel_steps(((40,),), ends) == (40,)
    # gen-00 of the suite (via points 58, 68, 69), 20 demonstrations of its seed 4: the
    # spread is lowest at 57, one step before the via point, where the path bends by 4.3
    suite_task = generated_task(0)
    projection = suite_task.task.projection
    states = sample_demonstrations(make_expert(suite_task.task), 50,
                                   demonstration_seed(suite_task.name, 4)).states[:20]
    targets = targets_from_states(states, SolverConfig())
    shape = demonstrated_shape(targets.mean, targets.cov, projection)
    assert (57,) in shape.runs and RUN_BEND_Z < shape.levels[58] < KINK_Z
    assert 57 in reported_funnel_steps(shape.runs, shape.levels, next_z=np.inf)
    found = critical_steps(targets.mean, targets.cov, projection)
    assert 58 in found and 57 not in found


def test_a_shallow_funnel_that_bends_is_critical():
    from irl_msd_ros.core.extraction import (
        bending_funnel_steps, CRITICAL_Z, kink_levels, RUN_BEND_Z, SUPPORT_Z)
    runs = ((9, 10), (30,))
    levels = np.zeros(41)
    assert bending_funnel_steps(runs, levels) == ()
    levels[10] = levels[30] = RUN_BEND_Z + 0.1
    levels[20] = 100.0                                 # not in a run: kink_steps' business
    assert bending_funnel_steps(runs, levels) == (10, 30)
    assert bending_funnel_steps(runs, levels, z=RUN_BEND_Z + 0.2) == ()
    # gen-104 (outside the suite; via points at 9 and 17 of 23, the one at 9 100x the
    # other), 20 demonstrations of seed 3: the funnel at 8-9 is found at SUPPORT_Z, not at
    # CRITICAL_Z, and no step bends by KINK_Z, but step 9 bends by more than RUN_BEND_Z
    suite_task = generated_task(104)
    projection = suite_task.task.projection
    targets = estimate_targets(sample_demonstrations(make_expert(suite_task.task), 20,
                                                     seed=3).states)
    shape = demonstrated_shape(targets.mean, targets.cov, projection)
    assert shape.runs == () and shape.bends == ()
    assert shape.support_runs[0] == (8, 9)
    assert shape.support_funnels == funnel_steps(shape.profile, z=SUPPORT_Z)
    assert shape.runs == funnel_runs(shape.profile, z=CRITICAL_Z)
    levels = kink_levels(targets.mean, projection)
    assert levels[9] > RUN_BEND_Z >= levels[8]
    assert critical_steps(targets.mean, targets.cov, projection) == (9,)


def test_a_demonstrated_shape_is_read_only_for_the_arrays_it_came_from():
    suite_task = generated_task(11)
    projection = suite_task.task.projection
    expert = make_expert(suite_task.task)
    targets = estimate_targets(sample_demonstrations(expert, 20, seed=2).states)
    shape = demonstrated_shape(targets.mean, targets.cov, projection)
    np.testing.assert_array_equal(shape.profile, spread_profile(targets.cov, projection))
    assert shape.bends == kink_steps(targets.mean, projection)
    found = critical_steps(targets.mean, targets.cov, projection)
    assert critical_steps(targets.mean, targets.cov, projection, shape=shape) == found
    # equal copies fit too; other demonstrations' shape is not used for these
    assert shape.fits(targets.mean.copy(), targets.cov.copy(), projection.copy())
    other = estimate_targets(sample_demonstrations(expert, 5, seed=10).states)
    other_shape = demonstrated_shape(other.mean, other.cov, projection)
    assert not other_shape.fits(targets.mean, targets.cov, projection)
    assert critical_steps(other.mean, other.cov, projection) != found
    assert critical_steps(targets.mean, targets.cov, projection, shape=other_shape) == found


def test_reading_stride_counts_the_steps_of_a_tenth_of_a_second():
    assert READING_INTERVAL == 0.1
    assert [reading_stride(dt) for dt in (None, 0.2, 0.1, 0.07, 0.05, 0.02, 0.01, 0.001)] \
        == [1, 1, 1, 1, 2, 5, 10, 100]


@pytest.mark.parametrize('name', ['builtin', 'gen-00', 'gen-02', 'gen-11'])
def test_critical_steps_of_known_statistics_are_the_via_points_at_any_rate(name):
    # gen-00, gen-02 and gen-11 hold adjacent via points (5 and 10 steps apart at 50 and
    # 100 Hz), which the bends at lag k blurred together and the merge must keep apart
    for dt in (0.05, 0.02, 0.01):
        task = resampled(named_task(name).task, dt)
        marginals = make_expert(task).marginals
        found = critical_steps(marginals.mean, marginals.cov, task.projection,
                               stride=reading_stride(dt))
        assert found == tuple(via.step for via in task.via_points), dt


def test_at_100_hz_the_rule_reads_intervals_where_single_steps_report_noise():
    task = named_task('builtin-100hz').task
    expert = make_expert(task)
    vias = {via.step for via in task.via_points}
    assert vias == {241, 491}
    hits = found = single_hits = single_found = 0
    for seed in range(10):
        targets = estimate_targets(sample_demonstrations(expert, 20, seed=seed).states)
        steps = set(critical_steps(targets.mean, targets.cov, task.projection, stride=10))
        hits, found = hits + len(steps & vias), found + len(steps)
        single = set(critical_steps(targets.mean, targets.cov, task.projection))
        single_hits, single_found = single_hits + len(single & vias), single_found + len(single)
    # measured: 20 of 20 via points on their own steps, 20 steps found; in single steps
    # the noise of the spread makes up the most
    assert hits >= 18 and found - hits <= 2
    assert single_found - single_hits > 3 * (found - hits) + 10


def test_steps_within_half_an_interval_are_one_event_at_the_least_spread():
    profile = np.zeros(60)
    profile[40] = -3.0                                  # step 41 holds the least spread
    levels = np.zeros(61)
    levels[[39, 11, 15]] = (9.0, 7.0, 8.0)
    shape = DemonstratedShape(None, None, None, profile, levels, ((41,),), ((40, 41),), 10)
    # a bend two steps early and the funnel: one via point, at the funnel's least spread
    assert merge_close_steps({39, 41}, shape) == (41,)
    assert merge_close_steps({39, 40}, shape) == (40,)  # the run steps in its span only
    # bends alone: the strongest; a group spans half an interval (5 steps) from its first
    assert merge_close_steps({11, 15}, shape) == (15,)
    assert merge_close_steps({5, 11}, shape) == (5, 11)
    assert merge_close_steps({11, 41}, shape) == (11, 41)
    assert merge_close_steps({10, 15, 20}, shape) == (15, 20)
    assert merge_close_steps(set(), shape) == ()
    # at one step per interval nothing is merged
    single = dataclasses.replace(shape, stride=1)
    assert merge_close_steps({39, 40, 41}, single) == (39, 40, 41)


def test_the_noise_level_at_a_faster_rate_is_the_neighbourhoods_where_that_is_larger():
    rng = np.random.default_rng(3)
    T, k = 600, 10
    # a spread that grows, with wiggles 50x larger over its first 200 steps than after
    v = np.log1p(np.arange(T, dtype=float)) + rng.normal(size=T) * np.where(
        np.arange(T) < 200, 0.5, 0.01)
    second = v[1 + 2 * k:] - 2.0 * v[1 + k:T - k] + v[1:T - 2 * k]
    level = 1.4826 * np.median(np.abs(second - np.median(second)))
    # one step per interval, or no window: the global level everywhere
    np.testing.assert_array_equal(spread_noise_levels(v, 1), np.full(T, max(
        1.4826 * np.median(np.abs(np.diff(v[1:], 2) - np.median(np.diff(v[1:], 2)))),
        1e-12 * np.abs(v[1:]).max())))
    np.testing.assert_array_equal(spread_noise_levels(v, k, window=0), np.full(T, level))
    levels = spread_noise_levels(v, k)
    assert levels.shape == (T,) and np.all(levels >= level)
    # the noisy stretch's own level, many times the global one; the quiet one's the global
    assert np.all(levels[:150] > 20 * level)
    assert np.all(levels[350:] == level)
    # by the definition, at a few steps
    for step in (1, 2, 40, 199, 300, 599, 600):
        assert levels[step - 1] == pytest.approx(
            _noise_level_by_definition(v, step, k, NOISE_WINDOW), rel=1e-12)


def test_at_100_hz_the_neighbourhoods_noise_keeps_the_first_seconds_wiggles_out():
    # gen-10 at 100 Hz: one via point at 561 of 1131, after a long stretch whose sampled
    # spread wiggles in its first second far more than on the stretch after the via point
    task = resampled(named_task('gen-10').task, 0.01)
    expert = make_expert(task)
    (via,) = [v.step for v in task.via_points]
    counts = {}
    for seed in range(10):
        targets = estimate_targets(sample_demonstrations(expert, 20, seed=seed).states)
        profile = spread_profile(targets.cov, task.projection)
        for rule, options in (('global', {'noise_window': 0, 'right_wall': 1}), ('local', {})):
            steps = [run[-1] for run in funnel_runs(profile, stride=10, **options)]
            hits, false = counts.get(rule, (0, 0))
            counts[rule] = (hits + any(abs(s - via) <= 5 for s in steps),
                            false + sum(abs(s - via) > 5 for s in steps))
    # measured: the via point in all 10 sets with both, 13 false funnels against 2
    assert counts['local'][0] == counts['global'][0] == 10
    assert counts['local'][1] <= 3 and counts['global'][1] >= 10


def test_at_a_faster_rate_the_right_wall_spans_three_intervals():
    k = 10
    t = np.arange(200)
    wiggle = 0.1 * np.sin(1.7 * t)
    v = np.linspace(0.0, 3.0, 200) + wiggle
    v[100] = v[99] - 3.0                        # a funnel at step 101, deep on its left
    v[101:] = v[100] + 0.03 * np.arange(1, 100) + wiggle[101:]   # and widening slowly
    threshold = CRITICAL_Z * spread_noise_levels(v, k, window=0)[100]
    rises = [v[101:101 + n * k].max() - v[100] for n in (1, 2, 3)]
    # within one and two intervals it widens by less than the threshold, within three more
    assert rises[0] < rises[1] < threshold < rises[2]
    assert funnel_runs(v, stride=k, noise_window=0, right_wall=1) == ()
    assert funnel_runs(v, stride=k, noise_window=0, right_wall=2) == ()
    assert funnel_runs(v, stride=k, noise_window=0) == ((101,),) == funnel_runs(v, stride=k)
    assert RIGHT_WALL == 3
