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
The demonstrator: the optimal (time-varying LQR) controller of a task's true reward.

It provides the exact per-step state Gaussians ("known statistics", thesis sec. 5.1)
and seeded demonstrations ("samples", sec. 5.2).
"""

from dataclasses import dataclass

from irl_msd_ros.core.containers import (
    FloatArray, GaussianSequence, LinearGaussianDynamics, LinearGaussianPolicy)
from irl_msd_ros.core.lqg import expected_rewards, hard_backward_pass, state_marginals
from irl_msd_ros.core.task import Task
import numpy as np


@dataclass(frozen=True)
class Demonstrations:
    """A batch of ``N`` demonstrations of ``T`` steps."""

    states: FloatArray
    """Shape ``(N, T, n)``: positions then velocities."""
    actions: FloatArray
    """Shape ``(N, T-1, m)``: the action applied at each step but the last."""


@dataclass(frozen=True)
class Expert:
    """The demonstrator of a task."""

    task: Task
    policy: LinearGaussianPolicy
    """Deterministic controller (zero action noise)."""
    marginals: GaussianSequence
    """Exact state distribution per step."""
    expected_reward: float
    """Expected true return (closed form)."""


def make_expert(task: Task) -> Expert:
    """Solve the task's LQR problem and its exact state statistics."""
    dynamics = task.dynamics()
    reward = task.true_reward()
    policy = hard_backward_pass(dynamics, reward).policy
    marginals = state_marginals(dynamics, policy, task.initial_mean, task.initial_cov)
    value = float(expected_rewards(reward, marginals, policy).sum())
    return Expert(task, policy, marginals, value)


def simulate(dynamics: LinearGaussianDynamics, policy: LinearGaussianPolicy,
             initial_mean: FloatArray, initial_cov: FloatArray, count: int,
             rng: np.random.Generator) -> Demonstrations:
    """
    Roll out ``count`` trajectories of a linear Gaussian policy.

    The random numbers are drawn per demonstration in a fixed order (initial state,
    then per step: action noise, dynamics noise), so demonstration ``i`` of a run with
    a given generator does not depend on ``count``.

    :param rng: the source of randomness (``np.random.default_rng(seed)``).
    :return: states ``(count, T, n)`` and actions ``(count, T-1, m)``.
    """
    if count < 0:
        raise ValueError(f'count must be non-negative, got {count}')
    T = policy.horizon
    n, m = dynamics.n_state, dynamics.n_action
    noise_chol = psd_factor(dynamics.noise)
    policy_chol = np.stack([psd_factor(c) for c in policy.cov]) if T > 1 else None
    init_chol = psd_factor(initial_cov)
    states = np.empty((count, T, n))
    actions = np.empty((count, T - 1, m))
    for i in range(count):
        s = initial_mean + init_chol @ rng.standard_normal(n)
        states[i, 0] = s
        for t in range(T - 1):
            a = policy.K[t] @ s + policy.k[t] + policy_chol[t] @ rng.standard_normal(m)
            s = dynamics.A @ s + dynamics.B @ a + dynamics.b + \
                noise_chol @ rng.standard_normal(n)
            actions[i, t] = a
            states[i, t + 1] = s
    return Demonstrations(states, actions)


def sample_demonstrations(expert: Expert, count: int, seed: int) -> Demonstrations:
    """``count`` demonstrations of the expert, reproducible from ``seed``."""
    task = expert.task
    return simulate(task.dynamics(), expert.policy, task.initial_mean, task.initial_cov,
                    count, np.random.default_rng(seed))


def psd_factor(cov: FloatArray) -> FloatArray:
    """Return a factor ``L`` with ``L L' = cov`` that also works for singular PSD matrices."""
    eigenvalues, vectors = np.linalg.eigh(0.5 * (cov + cov.T))
    return vectors * np.sqrt(np.clip(eigenvalues, 0.0, None))
