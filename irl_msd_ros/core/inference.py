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
Inference on a task: demonstrations -> targets -> a solver -> goals and critical steps.

The command line, the inference node and the evaluation suite all go through
:func:`targets_from_states`, :func:`solve` and :func:`summarize`, with one
:class:`~irl_msd_ros.core.options.SolverConfig`; that is what makes ``irl-msd infer`` and
the live node give the same answer on the same data.
"""

from typing import Callable

from irl_msd_ros.core.containers import FloatArray, GaussianSequence, QuadraticReward
from irl_msd_ros.core.extraction import extract_goals, GOAL_READ_WEIGHT, Goals, reading_stride
from irl_msd_ros.core.irl_msd import irl_msd
from irl_msd_ros.core.maxent_irl import maxent_irl
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.results import SolverResult
from irl_msd_ros.core.targets import estimate_targets, reachable_targets
from irl_msd_ros.core.task import Task
import numpy as np


def targets_from_states(states: FloatArray, config: SolverConfig) -> GaussianSequence:
    """Per-step Gaussians of demonstrations ``(N, T, n)`` with the configured estimator."""
    return estimate_targets(states, covariance=config.covariance)


def solve(task: Task, targets: GaussianSequence, config: SolverConfig, *,
          warm_start=None, true_reward: QuadraticReward | None = None,
          callback: Callable[[int, dict], None] | None = None) -> SolverResult:
    """
    Learn a reward from ``targets`` on ``task``'s dynamics with the configured method.

    Every method gets the reachable targets of
    :func:`~irl_msd_ros.core.targets.reachable_targets`; MaxCausalEnt-IRL uses the task's
    action cost (the thesis assumes it known).

    :raises ValueError: on inconsistent inputs.
    """
    dynamics = task.dynamics()
    # the critical steps are read from the demonstrated spread, as in summarize(): the
    # raise to the dynamics noise would flatten the funnels of early via points
    spread_cov = targets.cov
    targets = reachable_targets(targets, dynamics)
    if config.method == 'maxcausalent':
        return maxent_irl(dynamics, task.initial_mean, task.initial_cov,
                          targets, np.diag(task.action_cost),
                          config, projection=task.projection, true_reward=true_reward,
                          callback=callback)
    return irl_msd(dynamics, task.initial_mean, task.initial_cov, targets, config,
                   projection=task.projection, warm_start=warm_start,
                   true_reward=true_reward, callback=callback, spread_cov=spread_cov)


def summarize(task: Task, targets: GaussianSequence, result: SolverResult,
              config: SolverConfig) -> Goals:
    """
    Goals, task-space weights and critical steps of ``result`` (``docs/math.md`` 8-9).

    Weights are read where some action reaches the positions and, when the solve matched
    the covariance on a support (``support = 'critical'``), on that support and its
    shoulder only (:data:`~irl_msd_ros.core.extraction.GOAL_READ_WEIGHT`): the small
    weight elsewhere only keeps missed via points controlled, and read as a goal it would
    be the mean-tracking term amplified by ``1 / off_support_weight``.
    """
    read = task.reachable_positions
    weights = result.extras.get('support_weights')
    if weights is not None:
        read = read & (np.asarray(weights) >= GOAL_READ_WEIGHT)
    return extract_goals(result.state_cost, result.state_linear, task.projection,
                         targets.mean, targets.cov,
                         threshold=config.goal_threshold, reachable=read,
                         reach=config.goal_reach, stride=reading_stride(task.dt),
                         shape=result.extras.get('demonstrated_shape'))
