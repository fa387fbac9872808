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

Problem (``irl-msd-math.md`` section 4, thesis ch. 3): the reward is
``r_t(s, a) = -s'R_t s + s'r_t - a'H a`` with the action cost ``H`` known.  Per step the
state reward is parametrised by a goal and a Cholesky factor, ``R_t = L_t L_t'`` and
``r_t = 2 L_t L_t' g_t`` (the raw ``(L, r)`` form is badly scaled, math section 6).  The
dual, minimised by gradient descent, is

    G(theta) = E_{mu_1}[V_1] - E_q[sum_t (-s'R_t s + s'r_t)]

(the soft value at temperature 1 is the expected model reward plus the causal entropy),
which equals the negative expected log-likelihood of the expert's actions minus the
expert's expected action cost.  Its gradient is ``dG/dR_t = E_q[ss'] - E_p[ss']``,
``dG/dr_t = E_p[s] - E_q[s]``, taken to ``(L, g)`` by the chain rule.

Step 1 has no features: ``p_1 = mu_1`` is fixed, and with sampled statistics they make
the dual unbounded.  With ``ignore_velocities`` the features are the positions only.
With ``basis > 0`` the parameters live on normalised Gaussian bumps in time (thesis sec.
3.2.2): ``R_t = sum_i phi_i(t) L_i L_i'``, ``r_t = sum_i phi_i(t) 2 L_i L_i' g_i``.

Step size (thesis sec. 3.2.4): after an accepted step (``G`` decreased) it is multiplied
by 1.01; a rejected step is withdrawn and the step size halved.

Limitation (measured, math section 6): with sampled statistics a covariance smaller than
``Sigma_dyn`` cannot be reached by any policy and the dual is unbounded below; the
solver then reports status ``'unbounded'`` or keeps shrinking its step.
"""

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from irl_msd_ros.core.lqg import (
    expected_rewards, expected_value, soft_backward_pass, state_marginals)
from irl_msd_ros.core.types import (
    as_float_array, FloatArray, GaussianSequence, LinearGaussianDynamics,
    LinearGaussianPolicy, QuadraticReward)


@dataclass(frozen=True)
class MaxEntOptions:
    """Options of :func:`maxent_irl`."""

    ignore_velocities: bool = False
    basis: int = 0
    """Number of RBF bumps in time; 0 = independent parameters per step."""
    basis_width: float | None = None
    """Standard deviation of each bump in steps (default: the spacing of the centres)."""
    initial_weight: float = 1.0
    """``L = sqrt(initial_weight) I`` at the start."""
    learning_rate: float = 1e-4
    growth: float = 1.01
    shrink: float = 0.5
    max_iterations: int = 10000
    tolerance: float = 1e-10
    """Stop when an accepted step changes ``G`` by less than this, relatively."""

    def __post_init__(self):
        for name in ('initial_weight', 'learning_rate', 'growth', 'shrink', 'tolerance'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not np.isfinite(value) or value <= 0:
                raise ValueError(f'{name} must be a positive number, got {value!r}')
        if self.growth < 1.0 or self.shrink >= 1.0:
            raise ValueError('growth must be >= 1 and shrink < 1')
        if int(self.basis) != self.basis or self.basis < 0:
            raise ValueError(f'basis must be a non-negative integer, got {self.basis!r}')
        if int(self.max_iterations) != self.max_iterations or self.max_iterations < 0:
            raise ValueError('max_iterations must be a non-negative integer')


@dataclass(frozen=True)
class MaxEntResult:
    """Result of :func:`maxent_irl`."""

    reward: QuadraticReward
    state_cost: FloatArray
    """``R_t``, shape ``(T, n, n)``."""
    state_linear: FloatArray
    """``r_t``, shape ``(T, n)``."""
    L: FloatArray
    """Cholesky factors, shape ``(B, k, k)``."""
    g: FloatArray
    """Goals on the kept dimensions, shape ``(B, k)``."""
    policy: LinearGaussianPolicy
    marginals: GaussianSequence
    iterations: int
    converged: bool
    status: str
    history: dict = field(default_factory=dict)
    """Per iteration (accepted or not): ``dual``, ``step_size``, ``accepted`` and, with a
    true reward, ``expected_true_reward`` of the hard controller."""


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
    """

    def __init__(self, dynamics: LinearGaussianDynamics, initial_mean, initial_cov,
                 targets: GaussianSequence, action_cost, options: MaxEntOptions):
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
        self.keep = np.arange(n // 2) if options.ignore_velocities else np.arange(n)
        self.phi = time_basis(T, int(options.basis), options.basis_width)
        keep = self.keep
        self.mean_q = targets.mean[:, keep]
        self.second_q = targets.cov[:, keep][:, :, keep] + \
            self.mean_q[:, :, None] * self.mean_q[:, None, :]
        self.n, self.m, self.T = n, m, T

    def initial_parameters(self, weight: float) -> tuple[FloatArray, FloatArray]:
        """``L = sqrt(weight) I`` and goals at the basis-weighted target means."""
        B, k = self.phi.shape[1], self.keep.size
        L = np.broadcast_to(np.sqrt(weight) * np.eye(k), (B, k, k)).copy()
        g = (self.phi.T @ self.mean_q)
        return L, g

    def reward_terms(self, L: FloatArray, g: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(R_t, r_t)`` on the kept dimensions, shapes ``(T, k, k)`` and ``(T, k)``."""
        Rb = L @ np.swapaxes(L, 1, 2)
        rb = 2.0 * np.einsum('bij,bj->bi', Rb, g)
        return np.einsum('tb,bij->tij', self.phi, Rb), self.phi @ rb

    def reward(self, R: FloatArray, r: FloatArray) -> QuadraticReward:
        """Embed ``(R, r)`` and the known action cost in a :class:`QuadraticReward`."""
        T, n = self.T, self.n
        R_full = np.zeros((T, n, n))
        R_full[np.ix_(np.arange(T), self.keep, self.keep)] = R
        r_full = np.zeros((T, n))
        r_full[:, self.keep] = r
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
            keep = self.keep
            mean_p = marginals.mean[:, keep]
            second_p = marginals.cov[:, keep][:, :, keep] + \
                mean_p[:, :, None] * mean_p[:, None, :]
            grad_R = self.phi.T @ (self.second_q - second_p).reshape(self.T, -1)
            grad_R = grad_R.reshape((-1,) + self.second_q.shape[1:])
            grad_r = self.phi.T @ (mean_p - self.mean_q)
            # chain rule through R = L L', r = 2 L L' g
            outer = grad_r[:, :, None] * g[:, None, :]
            ev.grad_L = np.tril(2.0 * (grad_R + outer + np.swapaxes(outer, 1, 2)) @ L)
            ev.grad_g = 2.0 * np.einsum('bij,bj->bi', L @ np.swapaxes(L, 1, 2), grad_r)
        return ev


def maxent_irl(dynamics: LinearGaussianDynamics, initial_mean, initial_cov,
               targets: GaussianSequence, action_cost,
               options: MaxEntOptions = MaxEntOptions(), *,
               true_reward: QuadraticReward | None = None,
               callback: Callable[[int, dict], None] | None = None) -> MaxEntResult:
    """
    Run MaxCausalEnt-IRL (module docstring).

    :param action_cost: the known ``H``, shape ``(m, m)`` or ``(T-1, m, m)``.
    :param true_reward: when known, each iterate is scored on it (history).
    :param callback: ``callback(iteration, record)`` after each iteration.
    :return: :class:`MaxEntResult`.
    """
    problem = MaxEntProblem(dynamics, initial_mean, initial_cov, targets, action_cost,
                            options)
    L, g = problem.initial_parameters(options.initial_weight)
    current = problem.evaluate(L, g)
    if not np.isfinite(current.dual):
        raise ValueError('the initial reward cannot be evaluated')
    rate = options.learning_rate
    history = {'dual': [current.dual], 'step_size': [rate], 'accepted': [True]}
    if true_reward is not None:
        history['expected_true_reward'] = [_score(problem, current, true_reward)]
    status = 'max_iterations'
    iterations = 0
    for iteration in range(1, options.max_iterations + 1):
        iterations = iteration
        L_try = L - rate * current.grad_L
        g_try = g - rate * current.grad_g
        trial = problem.evaluate(L_try, g_try)
        accepted = trial.dual < current.dual
        if accepted:
            change = current.dual - trial.dual
            L, g, current = L_try, g_try, trial
            rate *= options.growth
        else:
            rate *= options.shrink
        history['dual'].append(current.dual)
        history['step_size'].append(rate)
        history['accepted'].append(bool(accepted))
        record = {'dual': current.dual, 'step_size': rate, 'accepted': accepted}
        if true_reward is not None:
            if accepted or not history['expected_true_reward']:
                score = _score(problem, current, true_reward)
            else:
                score = history['expected_true_reward'][-1]
            history['expected_true_reward'].append(score)
            record['expected_true_reward'] = score
        if callback is not None:
            callback(iteration, record)
        if current.dual < -1e15:
            status = 'unbounded'
            break
        if accepted and change <= options.tolerance * max(abs(current.dual), 1.0):
            status = 'converged'
            break
        if rate < 1e-300:
            status = 'stalled'
            break
    T, n = problem.T, problem.n
    R_full = np.zeros((T, n, n))
    R_full[np.ix_(np.arange(T), problem.keep, problem.keep)] = current.R
    r_full = np.zeros((T, n))
    r_full[:, problem.keep] = current.r
    return MaxEntResult(current.reward, R_full, r_full, L, g, current.policy,
                        current.marginals, iterations, status == 'converged', status, history)


def _score(problem: MaxEntProblem, ev: _Evaluation, true_reward: QuadraticReward) -> float:
    hard = ev.policy.deterministic()
    marginals = state_marginals(problem.dynamics, hard, problem.initial_mean,
                                problem.initial_cov)
    return float(expected_rewards(true_reward, marginals, hard).sum())
