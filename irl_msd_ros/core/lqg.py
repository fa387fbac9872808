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
Finite-horizon LQG: hard and soft backward passes, forward pass, expected rewards.

Problem (``docs/math.md`` section 2): dynamics ``s' = A s + B a + b + eps``, a quadratic
reward ``r_t = -z'M_t z`` with ``z = [s; a; 1]``, values ``V_t(s) = -s'P_t s + s'p_t + v_t``.
The backward pass computes the gains ``K_t = -Q_aa^{-1} Q_sa'``, ``k_t = Q_aa^{-1} q_a / 2``;
the hard controller is ``a = K_t s + k_t``, the soft (maximum causal entropy) policy at
temperature ``alpha`` is ``N(K_t s + k_t, (alpha / 2) Q_aa^{-1})``.

The sequential recursions run in the compiled kernels of :mod:`kernels` (in homogeneous
coordinates ``[s; 1]`` with the action first, ``z = [a; s; 1]``); everything that is not
sequential (noise constants, log-determinants) is batched over steps here.
"""

from dataclasses import dataclass

from irl_msd_ros.core import kernels
from irl_msd_ros.core.containers import (
    FloatArray, GaussianSequence, LinearGaussianDynamics, LinearGaussianPolicy, QuadraticReward)
import numpy as np

LOG_2PI = float(np.log(2.0 * np.pi))


@dataclass(frozen=True)
class BackwardPassResult:
    """Output of a backward pass."""

    policy: LinearGaussianPolicy
    """Gains and (for the soft pass) action noise, ``T - 1`` steps."""
    P: FloatArray
    """Value matrices, shape ``(T, n, n)``."""
    p: FloatArray
    """Linear value terms, shape ``(T, n)``."""
    v: FloatArray
    """Value constants, shape ``(T,)``."""
    Q_aa: FloatArray
    """Action curvature of ``Q_t``, shape ``(T-1, m, m)``."""


def homogeneous_transition(dynamics: LinearGaussianDynamics) -> FloatArray:
    """``G`` with ``[s'; 1] = G [a; s; 1]`` (noise aside), shape ``(n+1, m+n+1)``."""
    n, m = dynamics.n_state, dynamics.n_action
    G = np.zeros((n + 1, m + n + 1))
    G[:n, :m] = dynamics.B
    G[:n, m:m + n] = dynamics.A
    G[:n, -1] = dynamics.b
    G[n, -1] = 1.0
    return G


def action_first(M: FloatArray, n_state: int) -> FloatArray:
    """Reorder reward matrices ``(T, n+m+1, n+m+1)`` from ``[s; a; 1]`` to ``[a; s; 1]``."""
    size = M.shape[1]
    order = np.r_[n_state:size - 1, 0:n_state, size - 1]
    return np.ascontiguousarray(M[:, order[:, None], order[None, :]])


def _check_compatible(dynamics: LinearGaussianDynamics, reward: QuadraticReward) -> None:
    if reward.n_state != dynamics.n_state or reward.n_action != dynamics.n_action:
        raise ValueError(
            f'reward has n={reward.n_state}, m={reward.n_action}; dynamics have '
            f'n={dynamics.n_state}, m={dynamics.n_action}')


def value_constants(W: FloatArray, logdet_qaa: FloatArray, noise: FloatArray, m: int,
                    alpha: float | None) -> FloatArray:
    """
    ``v_t`` of the value function from the homogeneous ``W`` of :func:`kernels.riccati`.

    The expectation of ``V_{t+1}`` over the noise adds ``-tr(P_{t+1} Sigma_dyn)``; the soft
    pass adds ``alpha/2 log|2 pi Sigma_pi|`` (thesis app. C).
    """
    n = W.shape[1] - 1
    step_constant = -np.einsum('tij,ji->t', W[1:, :n, :n], noise)
    if alpha is not None:
        step_constant = step_constant + 0.5 * alpha * (
            m * (LOG_2PI + np.log(0.5 * alpha)) - logdet_qaa)
    v = -W[:, n, n].copy()
    v[:-1] += np.cumsum(step_constant[::-1])[::-1]
    return v


def backward_pass(dynamics: LinearGaussianDynamics, reward: QuadraticReward, *,
                  alpha: float | None = None) -> BackwardPassResult:
    """
    Run the LQG backward pass (``docs/math.md`` section 2).

    :param dynamics: the system.
    :param reward: the reward to maximise, horizon ``T``.
    :param alpha: temperature of the soft (maximum causal entropy) pass; ``None`` for the
        hard (optimal deterministic) controller.  Both give the same gains; only the
        action noise and the value constants differ.
    :return: gains, action noise, and the value function.
    :raises ValueError: on mismatched sizes or when ``Q_aa`` is not positive definite
        (the reward is not concave in the action).
    """
    _check_compatible(dynamics, reward)
    if alpha is not None and not (np.isfinite(alpha) and alpha > 0.0):
        raise ValueError(f'alpha must be positive and finite, got {alpha}')
    n, m = dynamics.n_state, dynamics.n_action
    solution, chol, policy_cov, logdet, W, bad = kernels.riccati(
        action_first(reward.M, n), np.zeros((reward.horizon, 0, 0)),
        np.zeros((reward.horizon, 0)), np.zeros((0, n)), homogeneous_transition(dynamics), m,
        1.0 if alpha is None else float(alpha), alpha is not None)
    if bad >= 0:
        raise ValueError(f'Q_aa is not positive definite at step {bad + 1}: the reward '
                         'is not concave in the action')
    gains = -solution
    Q_aa = chol @ np.swapaxes(chol, 1, 2)
    policy = LinearGaussianPolicy(gains[:, :, :n], gains[:, :, n], policy_cov)
    v = value_constants(W, logdet, dynamics.noise, m, alpha)
    return BackwardPassResult(policy, W[:, :n, :n], -2.0 * W[:, :n, n], v, Q_aa)


def hard_backward_pass(dynamics: LinearGaussianDynamics,
                       reward: QuadraticReward) -> BackwardPassResult:
    """Optimal deterministic controller of ``reward`` (see :func:`backward_pass`)."""
    return backward_pass(dynamics, reward, alpha=None)


def soft_backward_pass(dynamics: LinearGaussianDynamics, reward: QuadraticReward,
                       alpha: float = 1.0) -> BackwardPassResult:
    """Maximum causal entropy policy of ``reward`` at temperature ``alpha``."""
    return backward_pass(dynamics, reward, alpha=alpha)


def state_marginals(dynamics: LinearGaussianDynamics, policy: LinearGaussianPolicy,
                    initial_mean: FloatArray, initial_cov: FloatArray) -> GaussianSequence:
    """
    Forward pass: the Gaussian state distribution of each step under ``policy``.

    ``m_{t+1} = Acl m_t + B k_t + b``, ``S_{t+1} = Acl S_t Acl' + B Sigma_pi B' +
    Sigma_dyn`` with ``Acl = A + B K_t`` (``docs/math.md`` section 2).

    :param dynamics: the system.
    :param policy: ``T - 1`` steps.
    :param initial_mean: ``m_1``, shape ``(n,)``.
    :param initial_cov: ``S_1``, shape ``(n, n)``.
    :return: marginals for ``t = 1..T``.
    """
    if policy.K.shape[1:] != (dynamics.n_action, dynamics.n_state):
        raise ValueError(f'policy gains have shape {policy.K.shape[1:]}, dynamics need '
                         f'{(dynamics.n_action, dynamics.n_state)}')
    mean, cov, _ = kernels.propagate(dynamics.A, dynamics.B, dynamics.b, dynamics.noise,
                                     policy.K, policy.k, policy.cov,
                                     np.asarray(initial_mean, dtype=np.float64),
                                     np.asarray(initial_cov, dtype=np.float64))
    return GaussianSequence(mean, cov)


def second_moments(marginals: GaussianSequence, policy: LinearGaussianPolicy) -> FloatArray:
    """
    ``E[z z']`` for ``z = [s; a; 1]`` at every step, shape ``(T, n+m+1, n+m+1)``.

    The last step has no action: its action block is zero.
    """
    T, n = marginals.mean.shape
    m = policy.K.shape[1]
    mean, cov = marginals.mean, marginals.cov
    K, k = policy.K, policy.k
    action_mean = np.einsum('tij,tj->ti', K, mean[:-1]) + k
    E = np.zeros((T, n + m + 1, n + m + 1))
    z_mean = np.zeros((T, n + m + 1))
    z_mean[:, :n] = mean
    z_mean[:-1, n:-1] = action_mean
    z_mean[:, -1] = 1.0
    E[:, :n, :n] = cov
    cross = cov[:-1] @ np.swapaxes(K, 1, 2)
    E[:-1, :n, n:-1] = cross
    E[:-1, n:-1, :n] = np.swapaxes(cross, 1, 2)
    E[:-1, n:-1, n:-1] = K @ cross + policy.cov
    E += z_mean[:, :, None] * z_mean[:, None, :]
    return E


def expected_rewards(reward: QuadraticReward, marginals: GaussianSequence,
                     policy: LinearGaussianPolicy) -> FloatArray:
    """
    Closed-form expected reward per step of a linear policy under Gaussian states.

    ``E[-z'Mz] = -tr(M E[zz'])`` (``docs/math.md`` section 2).

    :return: shape ``(T,)``; sum it for the expected return.
    """
    if reward.horizon != marginals.horizon or reward.n_state != marginals.dim:
        raise ValueError(f'reward (T={reward.horizon}, n={reward.n_state}) does not match '
                         f'the marginals (T={marginals.horizon}, n={marginals.dim})')
    return -np.einsum('tij,tji->t', reward.M, second_moments(marginals, policy))


def expected_return(dynamics: LinearGaussianDynamics, reward: QuadraticReward,
                    policy: LinearGaussianPolicy, initial_mean: FloatArray,
                    initial_cov: FloatArray) -> float:
    """Return the expected total reward of ``policy`` under ``reward`` (closed form)."""
    marginals = state_marginals(dynamics, policy, initial_mean, initial_cov)
    return float(expected_rewards(reward, marginals, policy).sum())


def policy_entropies(policy: LinearGaussianPolicy) -> FloatArray:
    """Differential entropy ``1/2 log|2 pi e Sigma_pi|`` per step, shape ``(T-1,)``."""
    m = policy.cov.shape[1]
    return 0.5 * (m * (LOG_2PI + 1.0) + np.linalg.slogdet(policy.cov)[1])


def expected_value(result: BackwardPassResult, mean: FloatArray, cov: FloatArray,
                   step: int = 1) -> float:
    """``E[V_t(s)]`` for ``s ~ N(mean, cov)`` at 1-based ``step``."""
    i = step - 1
    P, p, v = result.P[i], result.p[i], result.v[i]
    return float(-mean @ P @ mean - np.trace(P @ cov) + p @ mean + v)
