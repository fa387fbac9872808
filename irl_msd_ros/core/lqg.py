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

Problem (``irl-msd-math.md`` section 2): dynamics ``s' = A s + B a + b + eps``, a
quadratic reward ``r_t = -z'M_t z`` with ``z = [s; a; 1]``, values
``V_t(s) = -s'P_t s + s'p_t + v_t``.  The backward pass computes the gains
``K_t = -Q_aa^{-1} Q_sa'``, ``k_t = Q_aa^{-1} q_a / 2``; the hard controller is
``a = K_t s + k_t``, the soft (maximum causal entropy) policy at temperature ``alpha``
is ``N(K_t s + k_t, (alpha / 2) Q_aa^{-1})``.

Implementation: the recursion runs in homogeneous coordinates ``x = [s; 1]`` with the
action first, ``z = [a; s; 1]``, so one step is a handful of small matrix products (Python
call overhead, not arithmetic, dominates at these sizes: math section 6).  Everything
that is not sequential (noise covariances, log-determinants, constants, closed-loop
matrices) is computed for all steps at once after the loop.
"""

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from irl_msd_ros.core.types import (
    FloatArray, GaussianSequence, LinearGaussianDynamics, LinearGaussianPolicy,
    QuadraticReward, symmetrize)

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


def _homogeneous_transition(dynamics: LinearGaussianDynamics) -> FloatArray:
    """``G`` with ``[s'; 1] = G [a; s; 1]`` (noise aside), shape ``(n+1, m+n+1)``."""
    n, m = dynamics.n_state, dynamics.n_action
    G = np.zeros((n + 1, m + n + 1))
    G[:n, :m] = dynamics.B
    G[:n, m:m + n] = dynamics.A
    G[:n, -1] = dynamics.b
    G[n, -1] = 1.0
    return G


def _action_first(reward: QuadraticReward) -> FloatArray:
    """Reorder ``M_t`` from ``[s; a; 1]`` to ``[a; s; 1]``, steps ``1..T-1``."""
    n, m = reward.n_state, reward.n_action
    order = np.r_[n:n + m, 0:n, n + m]
    return reward.M[:-1][:, order[:, None], order[None, :]]   # one gather, not two


def _check_compatible(dynamics: LinearGaussianDynamics, reward: QuadraticReward) -> None:
    if reward.n_state != dynamics.n_state or reward.n_action != dynamics.n_action:
        raise ValueError(
            f'reward has n={reward.n_state}, m={reward.n_action}; dynamics have '
            f'n={dynamics.n_state}, m={dynamics.n_action}')


def backward_pass(dynamics: LinearGaussianDynamics, reward: QuadraticReward, *,
                  alpha: float | None = None) -> BackwardPassResult:
    """
    Run the LQG backward pass (math section 2).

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
    n, m, T = dynamics.n_state, dynamics.n_action, reward.horizon
    G = _homogeneous_transition(dynamics)
    GT = G.T.copy()
    Mz = _action_first(reward)
    # W_t is the value in homogeneous form: V_t(s) = -[s;1]' W_t [s;1] (noise constants
    # are added after the loop: they do not change the gains).
    W = np.empty((T, n + 1, n + 1))
    W[-1] = reward.M[-1][np.r_[0:n, n + m]][:, np.r_[0:n, n + m]]
    solution = np.empty((T - 1, m, n + 1))
    chol = np.empty((T - 1, m, m))
    dposv = lapack.dposv
    for t in range(T - 2, -1, -1):
        Q = Mz[t] + GT @ (W[t + 1] @ G)
        # dposv reads one triangle of Q_aa (so Q_aa is symmetric by construction), solves
        # Q_aa X = Q_ax by Cholesky and reports a Q_aa that is not positive definite.
        c, x, info = dposv(Q[:m, :m], Q[:m, m:], lower=1)
        if info != 0:
            raise ValueError(f'Q_aa is not positive definite at step {t + 1}: the reward '
                             'is not concave in the action')
        solution[t] = x
        chol[t] = c
        Wt = Q[m:, m:] - Q[:m, m:].T @ x
        # symmetrised every step: with ill-conditioned targets an unsymmetrised
        # recursion loses all accuracy within tens of steps (math section 6)
        np.add(Wt, Wt.T, out=W[t])
        W[t] *= 0.5
    gains = -solution
    chol = np.tril(chol)  # dposv leaves the other triangle of its input in place
    Q_aa = chol @ np.swapaxes(chol, 1, 2)
    P = W[:, :n, :n]
    p = -2.0 * W[:, :n, n]
    # Constants: the expectation of V_{t+1} over the noise adds -tr(P_{t+1} Sigma_dyn);
    # the soft pass adds alpha/2 log|2 pi Sigma_pi| (app. C).
    step_constant = -np.einsum('tij,ji->t', P[1:], dynamics.noise)
    if alpha is None:
        cov = np.zeros((T - 1, m, m))
    else:
        cov = symmetrize(0.5 * alpha * np.linalg.inv(Q_aa))
        # log|Sigma_pi| = m log(alpha / 2) - log|Q_aa|, with log|Q_aa| from the factor
        logdet_qaa = 2.0 * np.log(np.einsum('tii->ti', chol)).sum(axis=1)
        step_constant = step_constant + 0.5 * alpha * (
            m * (LOG_2PI + np.log(0.5 * alpha)) - logdet_qaa)
    v = -W[:, n, n].copy()
    v[:-1] += np.cumsum(step_constant[::-1])[::-1]
    policy = LinearGaussianPolicy(gains[:, :, :n], gains[:, :, n], cov)
    return BackwardPassResult(policy, P, p, v, Q_aa)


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
    Sigma_dyn`` with ``Acl = A + B K_t`` (math section 2).

    :param dynamics: the system.
    :param policy: ``T - 1`` steps.
    :param initial_mean: ``m_1``, shape ``(n,)``.
    :param initial_cov: ``S_1``, shape ``(n, n)``.
    :return: marginals for ``t = 1..T``.
    """
    if policy.K.shape[1:] != (dynamics.n_action, dynamics.n_state):
        raise ValueError(f'policy gains have shape {policy.K.shape[1:]}, dynamics need '
                         f'{(dynamics.n_action, dynamics.n_state)}')
    T = policy.horizon
    A, B = dynamics.A, dynamics.B
    # broadcast matmuls, not einsum: a three-operand einsum is not optimised by default
    # and was most of the forward pass's time at long horizons
    closed_loop = A + B @ policy.K
    offset = policy.k @ B.T + dynamics.b
    noise = B @ policy.cov @ B.T + dynamics.noise
    closed_loop_T = np.swapaxes(closed_loop, 1, 2).copy()
    mean = np.empty((T, dynamics.n_state))
    cov = np.empty((T, dynamics.n_state, dynamics.n_state))
    mean[0] = initial_mean
    cov[0] = initial_cov
    matmul, add = np.matmul, np.add
    for t in range(T - 1):
        add(closed_loop[t] @ mean[t], offset[t], out=mean[t + 1])
        add(matmul(closed_loop[t], cov[t]) @ closed_loop_T[t], noise[t], out=cov[t + 1])
    # Rounding leaves A S A' asymmetric at the 1e-16 relative level; that asymmetric part
    # propagates through the same linear map as S itself, so it stays at that relative
    # level: symmetrise once, batched, instead of twice per step.
    return GaussianSequence(mean, symmetrize(cov))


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

    ``E[-z'Mz] = -tr(M E[zz'])`` (math section 2).

    :return: shape ``(T,)``; sum it for the expected return.
    """
    if reward.horizon != marginals.horizon or reward.n_state != marginals.dim:
        raise ValueError(f'reward (T={reward.horizon}, n={reward.n_state}) does not match '
                         f'the marginals (T={marginals.horizon}, n={marginals.dim})')
    return -np.einsum('tij,tji->t', reward.M, second_moments(marginals, policy))


def expected_return(dynamics: LinearGaussianDynamics, reward: QuadraticReward,
                    policy: LinearGaussianPolicy, initial_mean: FloatArray,
                    initial_cov: FloatArray) -> float:
    """Expected total reward of ``policy`` under ``reward`` (closed form)."""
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
