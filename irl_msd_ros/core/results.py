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
What every solver returns: :class:`SolverResult`, its history, scoring and embedding.

Both IRL-MSD (:mod:`irl_msd`) and MaxCausalEnt-IRL (:mod:`maxent_irl`) learn a quadratic
reward whose state part is ``-s'R_t s + s'r_t`` on the matched dimensions; the result
embeds it in the full state and keeps a per-iterate history.
"""

from dataclasses import dataclass, field

from irl_msd_ros.core.containers import (
    FloatArray, GaussianSequence, LinearGaussianDynamics, LinearGaussianPolicy, QuadraticReward,
    symmetrize)
from irl_msd_ros.core.lqg import expected_rewards, state_marginals

STATUSES = ('converged', 'max_iterations', 'diverged', 'unbounded', 'stalled')


@dataclass(frozen=True)
class SolverResult:
    """Result of a solver (``docs/math.md`` sections 5-7)."""

    method: str
    reward: QuadraticReward
    """The learned reward (for IRL-MSD with the action terms of ``alpha log q0``)."""
    state_cost: FloatArray
    """The state weight embedded in the full state, shape ``(T, n, n)``: the state reward
    after maximising out the action is ``-s'S_t s + s'l_t``."""
    state_linear: FloatArray
    """``l_t``, shape ``(T, n)``."""
    policy: LinearGaussianPolicy
    """Soft policy of the learned reward (temperature ``alpha``; 1 for MaxCausalEnt)."""
    marginals: GaussianSequence
    """State distribution ``p_t`` of that policy."""
    iterations: int
    converged: bool
    status: str
    """One of :data:`STATUSES`."""
    history: dict = field(default_factory=dict)
    """Per recorded iterate: lists keyed by quantity (solver docstrings list them)."""
    warm_start: object | None = None
    """What a later solve on similar data can start from (``None`` after a failure)."""
    extras: dict = field(default_factory=dict)
    """Method-specific arrays (MaxCausalEnt-IRL: its factors ``L`` and goals ``g``)."""

    @property
    def state(self):
        """Alias of :attr:`warm_start`."""
        return self.warm_start

    @property
    def convergence(self) -> str:
        """
        Say how the solve ended, for logs and diagnostics.

        ``converged``; ``converged at the map's rounding level 4.7e-06`` when MSD-REG
        stopped there, above its tolerance (``extras['rounding_level']``,
        ``docs/math.md`` section 6); or ``not converged (<status>)``.
        """
        if not self.converged:
            return f'not converged ({self.status})'
        level = self.extras.get('rounding_level')
        return 'converged' if level is None else \
            f"converged at the map's rounding level {level:.2g}"


def embed(cost: FloatArray, linear: FloatArray,
          D: FloatArray) -> tuple[FloatArray, FloatArray]:
    """
    Write ``-(Ds)'C(Ds) + (Ds)'l`` in the full state.

    :return: ``(D'C D, D'l)``, shapes ``(T, n, n)`` and ``(T, n)``.
    """
    return symmetrize(D.T @ cost @ D), linear @ D


def hard_controller_scores(dynamics: LinearGaussianDynamics, policy: LinearGaussianPolicy,
                           rewards: list[QuadraticReward], initial_mean: FloatArray,
                           initial_cov: FloatArray) -> list[float]:
    """
    Return the expected return of the hard controller with ``policy``'s gains under each reward.

    The hard controller of a learned reward is the deterministic policy with the same
    gains as its soft policy (``docs/math.md`` section 2), so no backward pass is needed.
    """
    hard = policy.deterministic()
    marginals = state_marginals(dynamics, hard, initial_mean, initial_cov)
    return [float(expected_rewards(reward, marginals, hard).sum()) for reward in rewards]


def relative_gap(value: float, expert: float) -> float:
    """``(expert - value) / |expert|``: how much worse than the expert (0 = as good)."""
    return (expert - value) / abs(expert)
