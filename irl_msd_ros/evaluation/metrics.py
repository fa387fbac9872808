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
"""
Scores of one inference on a task with a known true reward.

- ``gap``: ``(J_expert - J) / |J_expert|`` with ``J`` the expected true return of the hard
  controller of the learned reward (0 = as good as the expert, 0.1 = 10% worse).
- ``oracle_gap``: the same for the controller of the *true* weights with the goals put at
  the demonstrated means: an estimate of what the sampling error of the demonstrated
  means alone costs, which no method that locates goals from the demonstrations avoids.
- ``goal_error``: the largest ``|g_learned - g| / |g|`` over the via points whose goal the
  expert's own mean reaches within 5%; the others are *weight-scored*: they count only
  in the critical-step recall.  ``mean_error`` is the same for the demonstrated mean
  itself: the sampling error no goal read from the demonstrations escapes.
- critical steps: true positives, detections and via points, for precision and recall.
  A detection finds a via point within half a reading interval of it
  (:func:`step_tolerance`: the same step at 10 Hz, 5 steps = 50 ms at 100 Hz), each
  detection finding one via point at most (:func:`matched_steps`).
- ``sparsity``: the share of the total task-space weight trace at the via-point steps;
  NaN where there is no weight or where that total is rounding (below
  :data:`ROUNDING_TRACE` times the largest state weight), as when MSD-ACL with full
  matching puts every weight on ``x + dt v``: the share would be a ratio of rounding
  errors.
- ``goal_ratio``: the largest finite goal norm over all steps divided by the largest true
  goal norm (the "no goal larger than 100x" check).
"""

import dataclasses
from dataclasses import asdict, dataclass

from irl_msd_ros.core.containers import symmetrize
from irl_msd_ros.core.expert import Expert
from irl_msd_ros.core.extraction import Goals, reading_stride, SCHUR_ROUNDOFF
from irl_msd_ros.core.lqg import hard_backward_pass
from irl_msd_ros.core.results import hard_controller_scores, relative_gap, SolverResult
from irl_msd_ros.core.task import Task
import numpy as np

REACHED = 0.05
"""A via point is goal-scored when the expert's mean misses its goal by less than this."""

ROUNDING_TRACE = SCHUR_ROUNDOFF
"""A total task-space weight trace below this times the largest eigenvalue of the state
cost over all steps is rounding of the velocity maximisation: the extraction's floor on
one step's weight (:data:`~irl_msd_ros.core.extraction.SCHUR_ROUNDOFF`, 1e-9), applied to
the whole trace."""


@dataclass(frozen=True)
class Score:
    """The scores of one solve (module docstring)."""

    gap: float
    oracle_gap: float
    goal_error: float
    """NaN when no via point is goal-scored."""
    mean_error: float
    true_positives: int
    detections: int
    via_points: int
    sparsity: float
    goal_ratio: float
    iterations: int
    wall_time: float
    status: str
    finite: bool
    """Whether the learned reward and its controller are finite."""

    def as_dict(self) -> dict:
        """JSON-ready."""
        return asdict(self)


def goal_scored_steps(task: Task, expert: Expert) -> list[int]:
    """1-based via-point steps whose goal the expert's mean reaches within 5%."""
    steps = []
    for via in task.via_points:
        mean = task.task_positions(expert.marginals.mean[via.step - 1])
        if np.linalg.norm(mean - via.goal) <= REACHED * np.linalg.norm(via.goal):
            steps.append(via.step)
    return steps


def oracle_gap(task: Task, expert: Expert, demonstrated_mean: np.ndarray) -> float:
    """Gap of the true-weight controller aiming at the demonstrated means (module doc)."""
    vias = tuple(dataclasses.replace(via, goal=task.task_positions(
        demonstrated_mean[via.step - 1])) for via in task.via_points)
    aimed = dataclasses.replace(task, via_points=vias)
    dynamics = task.dynamics()
    policy = hard_backward_pass(dynamics, aimed.true_reward()).policy
    value = hard_controller_scores(dynamics, policy, [task.true_reward()], task.initial_mean,
                                   task.initial_cov)[0]
    return relative_gap(value, expert.expected_reward)


def step_tolerance(task: Task) -> int:
    """
    Return how many steps off a via point a critical step may lie and still find it.

    Half a reading interval (:func:`~irl_msd_ros.core.extraction.reading_stride` // 2):
    0 at 10 Hz, the suite's rate, where the score asks for the via point's own step
    (every time within 50 ms of it rounds to that step); 5 steps (50 ms) at 100 Hz.  The
    rule resolves events half an interval apart at any rate
    (``extraction.merge_close_steps``); the exact step at 100 Hz would ask for ten times
    the timing it asks for at 10 Hz.
    """
    return reading_stride(task.dt) // 2


def matched_steps(found, via_steps, tolerance: int = 0) -> int:
    """
    Return how many via points lie within ``tolerance`` steps of a step of ``found``.

    Each found step finds one via point at most: in time order each via point takes the
    earliest unused step within reach, which is a largest matching when every via point
    reaches equally far.  ``tolerance = 0``: ``len(set(found) & set(via_steps))``.
    """
    steps = sorted(set(found))
    used = [False] * len(steps)
    matched = 0
    for via in sorted(set(via_steps)):
        for index, step in enumerate(steps):
            if not used[index] and abs(step - via) <= tolerance:
                used[index] = True
                matched += 1
                break
    return matched


def weight_sparsity(weight_trace: np.ndarray, via_steps: list[int],
                    state_cost: np.ndarray) -> float:
    """
    Return the share of ``sum_t |tr R^TS_t|`` at the via points (module docstring), or NaN.

    :param weight_trace: ``(T,)``; :param via_steps: 1-based; :param state_cost: the learned
        ``R_t``, ``(T, n, n)``, whose largest eigenvalue sets the rounding level.
    """
    weights = np.abs(np.asarray(weight_trace, dtype=np.float64))
    total = float(weights.sum())
    scale = float(np.abs(np.linalg.eigvalsh(symmetrize(state_cost))).max(initial=0.0))
    if not total > ROUNDING_TRACE * scale:
        return np.nan
    return float(weights[[s - 1 for s in via_steps]].sum() / total)


def score(task: Task, expert: Expert, result: SolverResult, goals: Goals | None,
          demonstrated_mean: np.ndarray, wall_time: float, oracle: float) -> Score:
    """Score one solve (module docstring); a failed solve scores ``inf``/NaN."""
    vias = [via.step for via in task.via_points]
    if result.reward is None or goals is None:
        return Score(np.inf, oracle, np.nan, np.nan, 0, 0, len(vias), np.nan, np.nan,
                     result.iterations, wall_time, result.status, False)
    try:
        value = hard_controller_scores(task.dynamics(), result.policy, [task.true_reward()],
                                       task.initial_mean, task.initial_cov)[0]
    except ValueError:
        value = -np.inf
    gap = relative_gap(value, expert.expected_reward) if np.isfinite(value) else np.inf
    by_step = {via.step: via.goal for via in task.via_points}
    scored = goal_scored_steps(task, expert)
    errors = [np.linalg.norm(goals.goals_task[step - 1] - by_step[step]) /
              np.linalg.norm(by_step[step]) for step in scored]
    errors = [np.inf if not np.isfinite(e) else e for e in errors]
    mean_errors = [np.linalg.norm(task.task_positions(demonstrated_mean[step - 1]) -
                                  by_step[step]) / np.linalg.norm(by_step[step])
                   for step in scored]
    detected = set(goals.critical_steps)
    sparsity = weight_sparsity(goals.weight_trace, vias, result.state_cost)
    norms = np.linalg.norm(goals.goals_task, axis=1)
    largest_true = max(np.linalg.norm(via.goal) for via in task.via_points)
    finite_norms = norms[np.isfinite(norms)]
    ratio = float(finite_norms.max() / largest_true) if finite_norms.size else 0.0
    finite = bool(np.all(np.isfinite(result.reward.M)) and np.isfinite(value))
    return Score(float(gap), float(oracle), float(max(errors)) if errors else np.nan,
                 float(max(mean_errors)) if mean_errors else np.nan,
                 matched_steps(detected, vias, step_tolerance(task)), len(detected),
                 len(vias), sparsity, ratio,
                 int(result.iterations), float(wall_time), result.status, finite)
