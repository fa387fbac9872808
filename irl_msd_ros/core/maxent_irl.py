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
MaxCausalEnt-IRL for LQG systems, the thesis' gradient-based baseline.

Problem (``docs/math.md`` section 7, thesis ch. 3): the reward is
``r_t(s, a) = -s'R_t s + s'r_t - a'H a`` with the action cost ``H`` known.  Per step the
state reward is parametrised by a goal and a Cholesky factor, ``R_t = L_t L_t'`` and
``r_t = 2 L_t L_t' g_t`` (the raw ``(L, r)`` form is badly scaled).  The dual, minimised by
gradient descent, is

    G(theta) = E_{mu_1}[V_1] - E_q[sum_t (-s'R_t s + s'r_t)]

(the soft value at temperature 1 is the expected model reward plus the causal entropy),
which equals the negative expected log-likelihood of the expert's actions minus the
expert's expected action cost.  Its gradient is ``dG/dR_t = E_q[ss'] - E_p[ss']``,
``dG/dr_t = E_p[s] - E_q[s]``, taken to ``(L, g)`` by the chain rule.

Features no policy can influence are dropped: all of step 1 (``p_1 = mu_1`` is fixed) and,
at step 2, the state directions the first action cannot reach (outside the range of
``B``: the positions of the double integrator).  With sampled statistics such a feature's
empirical value differs from the model's by sampling error alone, and the dual is then
unbounded.  The features are those of the matched coordinates ``D s`` (``matching``).
With ``basis > 0`` the parameters live on normalised Gaussian bumps in time (thesis sec.
3.2.2): ``R_t = sum_i phi_i(t) L_i L_i'``, ``r_t = sum_i phi_i(t) 2 L_i L_i' g_i``.

Step size (thesis sec. 3.2.4): after an accepted step (``G`` decreased) it is multiplied
by 1.01; a rejected step is withdrawn and the step size halved.

From samples: a covariance smaller than the per-step noise ``Sigma_dyn`` cannot be
reached by any policy, and a sample covariance below it makes the dual unbounded below.
:func:`~irl_msd_ros.core.inference.solve` therefore passes the targets through
:func:`~irl_msd_ros.core.targets.reachable_targets` (every method gets them), and the
features no policy influences are dropped; a solve that still runs away reports status
``'unbounded'``.
"""

from dataclasses import dataclass
from typing import Callable

from irl_msd_ros.core.containers import (
    as_float_array, FloatArray, GaussianSequence, LinearGaussianDynamics, LinearGaussianPolicy,
    QuadraticReward)
from irl_msd_ros.core.lqg import expected_value, soft_backward_pass, state_marginals
from irl_msd_ros.core.matching import influenced_coordinates, matching_matrix
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.results import embed, hard_controller_scores, SolverResult
import numpy as np


INITIAL_WEIGHT = 1.0
"""``L = sqrt(INITIAL_WEIGHT) I`` at the start (goals at the target means)."""
GROWTH = 1.01
SHRINK = 0.5
"""Step-size factors after an accepted / a rejected step (thesis sec. 3.2.4)."""
UNBOUNDED = -1e15
"""A dual below this is reported as unbounded."""


def time_basis(horizon: int, count: int, width: float | None = None) -> FloatArray:
    """
    Feature weights ``phi[t, i]`` over steps, shape ``(T, B)``; row 0 (step 1) is zero.

    ``count = 0`` gives one independent parameter set per step ``2..T``; otherwise
    ``count`` normalised Gaussian bumps with equally spaced centres on ``[2, T]``, each
    summing to 1 over the steps.
    """
    if count == 0:
        phi = np.zeros((horizon, horizon - 1))
        phi[1:] = np.eye(horizon - 1)
        return phi
    steps = np.arange(1, horizon + 1, dtype=np.float64)
    centres = np.linspace(2.0, float(horizon), count)
    spacing = (horizon - 2.0) / max(count - 1, 1)
    sigma = width if width is not None else max(spacing, 0.5)
    phi = np.exp(-0.5 * ((steps[:, None] - centres[None, :]) / sigma) ** 2)
    phi[0] = 0.0
    return phi / phi.sum(axis=0, keepdims=True)


@dataclass
class _Evaluation:
    dual: float
    grad_L: FloatArray | None = None
    grad_g: FloatArray | None = None
    reward: QuadraticReward | None = None
    policy: LinearGaussianPolicy | None = None
    marginals: GaussianSequence | None = None
    R: FloatArray | None = None
    r: FloatArray | None = None


class MaxEntProblem:
    """
    The dual of MaxCausalEnt-IRL and its gradient, for one set of expert statistics.

    :param dynamics: the system.
    :param initial_mean: ``m_1``; :param initial_cov: ``S_1``.
    :param targets: expert state statistics ``q_t``.
    :param action_cost: known ``H``, shape ``(m, m)`` or ``(T-1, m, m)``.
    :param config: ``matching`` and ``basis`` are read.
    :param projection: the task-space map ``P`` (for the ``'task'`` matching).
    """

    def __init__(self, dynamics: LinearGaussianDynamics, initial_mean, initial_cov,
                 targets: GaussianSequence, action_cost, config: SolverConfig,
                 projection: FloatArray | None = None):
        n, m = dynamics.n_state, dynamics.n_action
        T = targets.horizon
        if targets.dim != n:
            raise ValueError(f'targets have dimension {targets.dim}, the state has {n}')
        self.dynamics = dynamics
        self.initial_mean = as_float_array(initial_mean, 'initial_mean', (n,))
        self.initial_cov = as_float_array(initial_cov, 'initial_cov', (n, n))
        H = np.asarray(action_cost, dtype=np.float64)
        if H.shape == (m, m):
            H = np.broadcast_to(H, (T - 1, m, m))
        self.H = as_float_array(H, 'action_cost', (T - 1, m, m))
        self.D = matching_matrix(config.matching, n, projection)
        self.phi = time_basis(T, int(config.basis))
        self.mask = influenced_coordinates(dynamics, T, self.D)     # (T, k)
        matched = targets.project(self.D)
        self.mean_q = matched.mean
        self.second_q = matched.cov + self.mean_q[:, :, None] * self.mean_q[:, None, :]
        self.n, self.m, self.T = n, m, T

    def initial_parameters(self, weight: float = INITIAL_WEIGHT) -> tuple[FloatArray, FloatArray]:
        """``L = sqrt(weight) I`` and goals at the basis-weighted target means."""
        B, k = self.phi.shape[1], self.D.shape[0]
        L = np.broadcast_to(np.sqrt(weight) * np.eye(k), (B, k, k)).copy()
        g = (self.phi.T @ self.mean_q)
        return L, g

    def reward_terms(self, L: FloatArray, g: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(R_t, r_t)`` on the kept dimensions, shapes ``(T, k, k)`` and ``(T, k)``."""
        Rb = L @ np.swapaxes(L, 1, 2)
        rb = 2.0 * np.einsum('bij,bj->bi', Rb, g)
        mask = self.mask
        R = np.einsum('tb,bij->tij', self.phi, Rb) * mask[:, :, None] * mask[:, None, :]
        return R, (self.phi @ rb) * mask

    def reward(self, R: FloatArray, r: FloatArray) -> QuadraticReward:
        """Embed ``(R, r)`` and the known action cost in a :class:`QuadraticReward`."""
        R_full, r_full = embed(R, r, self.D)
        return QuadraticReward.from_terms(R_full, r_full, self.H)

    def evaluate(self, L: FloatArray, g: FloatArray, *, gradient: bool = True) -> _Evaluation:
        """Dual and (optionally) its gradient at ``(L, g)``; ``dual = inf`` if infeasible."""
        R, r = self.reward_terms(L, g)
        try:
            reward = self.reward(R, r)
            backward = soft_backward_pass(self.dynamics, reward, 1.0)
        except ValueError:
            return _Evaluation(np.inf)
        value = expected_value(backward, self.initial_mean, self.initial_cov)
        expert = float(-np.einsum('tij,tji->', R, self.second_q) +
                       np.einsum('ti,ti->', r, self.mean_q))
        dual = value - expert
        if not np.isfinite(dual):
            return _Evaluation(np.inf)
        marginals = state_marginals(self.dynamics, backward.policy, self.initial_mean,
                                    self.initial_cov)
        ev = _Evaluation(dual, reward=reward, policy=backward.policy, marginals=marginals,
                         R=R, r=r)
        if gradient:
            matched = marginals.project(self.D)
            mean_p = matched.mean
            second_p = matched.cov + mean_p[:, :, None] * mean_p[:, None, :]
            mask = self.mask
            weight = mask[:, :, None] * mask[:, None, :]
            grad_R = self.phi.T @ ((self.second_q - second_p) * weight).reshape(self.T, -1)
            grad_R = grad_R.reshape((-1,) + self.second_q.shape[1:])
            grad_r = self.phi.T @ ((mean_p - self.mean_q) * mask)
            # chain rule through R = L L', r = 2 L L' g
            outer = grad_r[:, :, None] * g[:, None, :]
            ev.grad_L = np.tril(2.0 * (grad_R + outer + np.swapaxes(outer, 1, 2)) @ L)
            ev.grad_g = 2.0 * np.einsum('bij,bj->bi', L @ np.swapaxes(L, 1, 2), grad_r)
        return ev


def maxent_irl(dynamics: LinearGaussianDynamics, initial_mean, initial_cov,
               targets: GaussianSequence, action_cost,
               config: SolverConfig = SolverConfig(method='maxcausalent'), *,
               projection: FloatArray | None = None,
               true_reward: QuadraticReward | None = None,
               callback: Callable[[int, dict], None] | None = None) -> SolverResult:
    """
    Run MaxCausalEnt-IRL (module docstring).

    :param action_cost: the known ``H``, shape ``(m, m)`` or ``(T-1, m, m)``.
    :param config: ``matching``, ``basis``, ``learning_rate``, ``max_iterations`` and
        ``tolerance`` are read.
    :param projection: the task-space map ``P`` (for the ``'task'`` matching).
    :param true_reward: when known, each iterate is scored on it (history).
    :param callback: ``callback(iteration, record)`` after each iteration.
    :return: a :class:`~irl_msd_ros.core.results.SolverResult`; ``history`` has, per
        iteration (accepted or not), ``dual``, ``step_size``, ``accepted``, ``residual``
        (relative change of the reward) and, with a true reward,
        ``expected_true_reward`` of the hard controller; ``extras`` holds ``L`` and ``g``.
    """
    problem = MaxEntProblem(dynamics, initial_mean, initial_cov, targets, action_cost,
                            config, projection)
    L, g = problem.initial_parameters(INITIAL_WEIGHT)
    current = problem.evaluate(L, g)
    if not np.isfinite(current.dual):
        raise ValueError('the initial reward cannot be evaluated')
    rate = float(config.learning_rate)
    history = {'dual': [current.dual], 'step_size': [rate], 'accepted': [True],
               'residual': [np.nan]}
    if true_reward is not None:
        history['expected_true_reward'] = [_score(problem, current, true_reward)]
    status = 'max_iterations'
    iterations = 0
    for iteration in range(1, config.iteration_limit + 1):
        iterations = iteration
        L_try = L - rate * current.grad_L
        g_try = g - rate * current.grad_g
        trial = problem.evaluate(L_try, g_try)
        accepted = trial.dual < current.dual
        change = 0.0
        if accepted:
            change = _reward_change(trial, current)
            L, g, current = L_try, g_try, trial
            rate *= GROWTH
        else:
            rate *= SHRINK
        history['dual'].append(current.dual)
        history['step_size'].append(rate)
        history['accepted'].append(bool(accepted))
        history['residual'].append(change)
        record = {'dual': current.dual, 'step_size': rate, 'accepted': accepted}
        if true_reward is not None:
            score = _score(problem, current, true_reward) if accepted else \
                history['expected_true_reward'][-1]
            history['expected_true_reward'].append(score)
            record['expected_true_reward'] = score
        if callback is not None:
            callback(iteration, record)
        if current.dual < UNBOUNDED:
            status = 'unbounded'
            break
        if accepted and change < config.tolerance:
            status = 'converged'
            break
        if rate < 1e-300:
            status = 'stalled'
            break
    state_cost, state_linear = embed(current.R, current.r, problem.D)
    return SolverResult('maxcausalent', current.reward, state_cost, state_linear,
                        current.policy, current.marginals, iterations,
                        status == 'converged', status, history, None,
                        {'L': L, 'g': g})


def _reward_change(new: _Evaluation, old: _Evaluation) -> float:
    """Relative change of the learned state terms ``(R, r)`` between two iterates."""
    scale = np.linalg.norm(new.R) + np.linalg.norm(new.r)
    change = np.linalg.norm(new.R - old.R) + np.linalg.norm(new.r - old.r)
    return float(change / scale) if scale > 0 else float(change > 0)


def _score(problem: MaxEntProblem, ev: _Evaluation, true_reward: QuadraticReward) -> float:
    return hard_controller_scores(problem.dynamics, ev.policy, [true_reward],
                                  problem.initial_mean, problem.initial_cov)[0]
