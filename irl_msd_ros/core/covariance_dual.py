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
The covariance part of MSD-REG and its concave dual in the state cost (docs/math.md 5).

With the mean part solved exactly (:class:`~irl_msd_ros.core.irl_msd.SplitMsd`), MSD-REG
minimises over the feedback gains and the policy noise

    J_cov = sum_{t>=2} f_t(D Sigma_t D')
            + alpha/2 sum_{t<T} [(tr Sigma_pi + tr K Sigma K') / sigma0^2 - log|Sigma_pi|],
    f_t(Sigma~) = 1/2 [tr(Sigma_q~^{-1} Sigma~) - log|Sigma~|].

Writing each ``f_t`` through its convex conjugate, ``f_t^*(S) = -1/2 log|Sigma_q~^{-1} - 2S| -
k/2``, and exchanging min and max (the program is convex in ``(Sigma, K Sigma, ...)``,
``benchmarks/convex_covariance.py``) gives ``J_cov = max_S g(S)`` with the concave

    g(S) = phi(S) + sum_{t>=2} [1/2 log|Sigma_q~^{-1} - 2 S_t| + k/2]

where ``phi(S)`` is the least expected cost of the soft-optimal policy for the state cost
``(Ds)' S_t (Ds)``: one backward pass.  Its gradient is one forward pass,
``dg/dS_t = D Sigma_t D' - (Sigma_q~^{-1} - 2 S_t)^{-1}``, so ``g`` is stationary exactly at the
fixed point ``S_t = 1/2 (Sigma_q~^{-1} - Sigma_p~^{-1})`` of Algorithm 1, unclipped.  Every
``S`` bounds the optimum from below and every policy from above (weak duality):
``g(S) <= J_cov* <= J_cov(pi)``.

:func:`maximise_covariance_dual` climbs ``g`` by L-BFGS with a backtracking line search.
Unlike the fixed-point map, whose linearisation has eigenvalues far below -1 when
``alpha`` is small (``benchmarks/map_spectrum.py``), an ascent method needs no damping
below a stiffness limit.  The state cost it returns is the unconstrained optimum and may
be indefinite where the product's clipped fixed point is not (docs/math.md section 4):
this module is a reference and a research tool, not a step rule of the solver.
"""

from dataclasses import dataclass

from irl_msd_ros.core import kernels
from irl_msd_ros.core.containers import FloatArray
import numpy as np

LINE_SEARCH_FLOOR = 1e-12
"""The line search gives up (status ``'stalled'``) below this step: rounding of ``g``."""
ARMIJO = 1e-4
"""Sufficient increase of the line search, relative to the slope."""
ROUNDING = 1e-10
"""A change of ``g`` below this, relative to ``|g| + 1``, is taken for rounding: the line
search then accepts a step that reduces the slope along its direction by 10%."""


@dataclass(frozen=True)
class DualAscent:
    """The result of :func:`maximise_covariance_dual`."""

    S: FloatArray
    """The state cost, ``(T, k, k)`` (step 1 zero)."""
    value: float
    """``g(S)``."""
    residual: float
    """``|F(S) - S| / |F(S)|`` with ``F(S) = 1/2 (Sigma_q~^{-1} - Sigma_p~^{-1})``, unclipped."""
    iterations: int
    evaluations: int
    """Backward and forward pass pairs, line search included."""
    status: str
    """``'converged'`` (residual below tolerance), ``'stalled'`` or ``'max_iterations'``."""


def covariance_objective(problem, K: FloatArray, policy_cov: FloatArray) -> float:
    """
    ``J_cov`` (module docstring) of the policy ``(K, Sigma_pi)``, by the forward pass.

    :param problem: a :class:`~irl_msd_ros.core.irl_msd.SplitMsd`.
    :param K: gains ``(T-1, m, n)``; :param policy_cov: ``Sigma_pi``, ``(T-1, m, m)``.
    """
    _split(problem)
    _, cov, power = problem.forward(kernels.as_kernel_array(K), problem.zero_k,
                                    kernels.as_kernel_array(policy_cov))
    policy_logdet = np.linalg.slogdet(policy_cov)[1]
    policy = 0.5 * problem.alpha * float(np.sum(
        (np.einsum('tii->t', policy_cov) + power) / problem.sigma0_sq - policy_logdet))
    matched = problem.D @ cov[1:] @ problem.D.T
    trace = np.einsum('tij,tji->t', problem.targets.precision[1:], matched)
    return policy + 0.5 * float(np.sum(trace - np.linalg.slogdet(matched)[1]))


def state_cost(problem, X: FloatArray) -> FloatArray:
    """
    Return ``S_t = L_q^{-T} X_t L_q^{-1}``, ``(T, k, k)`` with step 1 zero.

    :param X: the whitened state cost of steps 2..T, ``(T-1, k, k)``.
    """
    inv = problem.targets.inv_chol[1:]
    S = np.zeros((problem.T, problem.k, problem.k))
    S[1:] = np.swapaxes(inv, 1, 2) @ X @ inv
    return S


def covariance_dual(problem, X: FloatArray):
    """
    ``g`` and its gradient at the whitened state cost ``X_t = L_q' S_t L_q`` (steps 2..T).

    In whitened coordinates ``Sigma_q~^{-1} - 2 S = L_q^{-T} (I - 2 X) L_q^{-1}`` and the
    gradient is ``L_q^{-1} Sigma_p~ L_q^{-T} - (I - 2X)^{-1}``.

    :param problem: a :class:`~irl_msd_ros.core.irl_msd.SplitMsd`.
    :param X: symmetric, ``(T-1, k, k)``.
    :return: ``(g, gradient, proposal)``: ``gradient`` ``(T-1, k, k)`` and ``proposal``, the
        whitened ``F(S) = 1/2 (I - L_q' Sigma_p~^{-1} L_q)``; ``(-inf, None, None)`` outside
        the domain (``I - 2X`` or the soft policy's ``Q_aa`` not positive definite).
    """
    p = _split(problem)
    k, n, alpha = p.k, p.n, p.alpha
    eye = np.eye(k)
    try:
        root = np.linalg.cholesky(eye - 2.0 * X)
    except np.linalg.LinAlgError:
        return -np.inf, None, None
    solution, _, policy_cov, logdet_qaa, W, bad = kernels.riccati(
        p.reference_af, state_cost(p, X), p.zero_linear, p.D, p.transition, p.m, alpha, True)
    if bad >= 0:
        return -np.inf, None, None
    # phi: the value of the soft policy from Sigma_1, the dynamics noise it meets at every
    # later step, and the entropy-regularised action noise (alpha/2)(m - m log(alpha/2)
    # + log|Q_aa|) it pays per step
    values = W[:, :n, :n]
    phi = float(np.einsum('ij,ji->', values[0], p.initial_cov)) + \
        float(np.einsum('tij,ji->', values[1:], p.dynamics.noise)) + \
        0.5 * alpha * float(np.sum(p.m - p.m * np.log(0.5 * alpha) + logdet_qaa))
    conjugates = float(np.sum(np.log(np.einsum('tii->ti', root)))) + \
        0.5 * k * (p.T - 1) - 0.5 * float(np.sum(p.targets.logdet[1:]))
    _, cov, _ = p.forward(-solution[:, :, :n], p.zero_k, policy_cov)
    inv = p.targets.inv_chol[1:]
    white_p = inv @ (p.D @ cov[1:] @ p.D.T) @ np.swapaxes(inv, 1, 2)
    white_p = 0.5 * (white_p + np.swapaxes(white_p, 1, 2))
    gradient = white_p - np.linalg.inv(eye - 2.0 * X)
    proposal = 0.5 * (eye - np.linalg.inv(white_p))
    return phi + conjugates, 0.5 * (gradient + np.swapaxes(gradient, 1, 2)), \
        0.5 * (proposal + np.swapaxes(proposal, 1, 2))


def _split(problem):
    """Return ``problem`` if it is the split formulation, else raise ``ValueError``."""
    if getattr(problem, 'formulation', None) != 'split':
        raise ValueError('the covariance dual is that of the split formulation (MSD-REG '
                         'with exact_mean)')
    if problem.support is not None:
        raise ValueError("the covariance dual is that of support 'all' (every step's "
                         'covariance matched with weight 1)')
    return problem


def _residual(problem, X: FloatArray, proposal: FloatArray) -> float:
    """Return the relative fixed-point residual as the product measures it, in ``S``."""
    S, F = state_cost(problem, X), state_cost(problem, proposal)
    scale = np.linalg.norm(F)
    return float(np.linalg.norm(F - S) / scale) if scale > 0 else float(np.any(S != 0))


def maximise_covariance_dual(problem, X0: FloatArray | None = None, *,
                             tolerance: float = 1e-6, max_iterations: int = 3000,
                             memory: int = 20) -> DualAscent:
    """
    Maximise ``g`` by L-BFGS (two-loop recursion) with an Armijo backtracking line search.

    A step that leaves the domain counts as a failed trial and is halved; where ``g``'s
    change is below its rounding (:data:`ROUNDING`) a step is judged by the slope along
    its direction instead.  Stops when the fixed-point residual of the unclipped map is
    below ``tolerance`` (the product's rule), or when the line search accepts no step of at
    least :data:`LINE_SEARCH_FLOOR` (``'stalled'``).

    :param problem: a :class:`~irl_msd_ros.core.irl_msd.SplitMsd`.
    :param X0: the whitened start ``(T-1, k, k)``; zero when ``None`` (inside the domain).
    """
    shape = (problem.T - 1, problem.k, problem.k)
    X = np.zeros(shape) if X0 is None else np.array(X0, dtype=np.float64)
    value, gradient, proposal = covariance_dual(problem, X)
    if gradient is None:
        raise ValueError('the start is outside the domain of the dual')
    steps, changes = [], []
    evaluations, status, iteration = 1, 'max_iterations', 0
    residual = _residual(problem, X, proposal)
    for iteration in range(1, max_iterations + 1):
        if residual < tolerance:
            status = 'converged'
            iteration -= 1
            break
        direction = _ascent_direction(gradient.ravel(), steps, changes)
        slope = float(direction @ gradient.ravel())
        if not slope > 0.0:
            # curvature pairs gone stale: restart from a short gradient step
            steps, changes = [], []
            direction = _ascent_direction(gradient.ravel(), steps, changes)
            slope = float(direction @ gradient.ravel())
        step = 1.0
        while True:
            trial = X + step * direction.reshape(shape)
            trial_value, trial_gradient, trial_proposal = covariance_dual(problem, trial)
            evaluations += 1
            if trial_gradient is None:
                pass
            elif trial_value >= value + ARMIJO * step * slope:
                break
            elif abs(trial_value - value) <= ROUNDING * (abs(value) + 1.0) and \
                    abs(float(direction @ trial_gradient.ravel())) <= 0.9 * slope:
                # g's change is below its rounding: judge the step by the slope instead
                # (the approximate Wolfe condition of Hager and Zhang)
                break
            step *= 0.5
            if step < LINE_SEARCH_FLOOR:
                break
        if step < LINE_SEARCH_FLOOR:
            status = 'stalled'
            break
        s = (trial - X).ravel()
        y = (gradient - trial_gradient).ravel()     # of the convex -g
        if s @ y > 0.0:
            steps.append(s)
            changes.append(y)
            if len(steps) > memory:
                steps.pop(0)
                changes.pop(0)
        X, value, gradient, proposal = trial, trial_value, trial_gradient, trial_proposal
        residual = _residual(problem, X, proposal)
    if status == 'max_iterations' and residual < tolerance:
        status = 'converged'
    return DualAscent(state_cost(problem, X), value, residual, iteration, evaluations, status)


def _ascent_direction(gradient: FloatArray, steps: list, changes: list) -> FloatArray:
    """Return the L-BFGS direction for ``g`` (the quasi-Newton step of ``-g``, negated)."""
    q = gradient.copy()
    history = []
    for s, y in zip(reversed(steps), reversed(changes)):
        rho = 1.0 / float(y @ s)
        a = rho * float(s @ q)
        history.append((a, rho, s, y))
        q -= a * y
    if steps:
        q *= float(steps[-1] @ changes[-1]) / float(changes[-1] @ changes[-1])
    else:
        # no curvature yet: a step that moves no whitened entry by more than 0.1
        q *= 0.1 / max(float(np.abs(gradient).max()), 1e-300)
    for a, rho, s, y in reversed(history):
        q += s * (a - rho * float(y @ q))
    return q
