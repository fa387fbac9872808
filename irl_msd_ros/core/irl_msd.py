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
IRL-MSD: inverse reinforcement learning by matching state distributions.

Problem (``docs/math.md`` section 3, thesis ch. 4): find the policy minimising

    J(pi) = sum_t KL(p~_t || q~_t) + alpha sum_{t<T} E_{p_t}[KL(pi_t || q0_t)]

where ``p_t`` is the state distribution ``pi`` induces, ``q_t`` the demonstrated one
(``~``: the marginal over the matched dimensions ``D``) and ``q0_t`` a reference policy.
Its stationarity conditions are a soft Bellman recursion on the reward of eq. (4.3),
``alpha log q0_t(a|s) + log q_t(s) - log p_t(s) - 1``, quadratic for Gaussians with the
*state terms* (eq. 4.8)

    S_t = 1/2 D'(Sigma_q~^{-1} - Sigma_p~^{-1}) D,    l_t = 2 S_t mu_p + D' Sigma_q~^{-1}
    (mu_q~ - mu_p~)

(``l_t`` written as the centred form of ``D'(Sigma_q~^{-1} mu_q~ - Sigma_p~^{-1} mu_p~)``,
which it equals).  ``S_t`` is the matrix that must stay positive semi-definite
(``docs/math.md`` section 4): it is clipped in ``Sigma_q~``-whitened coordinates,
smoothly by default (:func:`kernels.covariance_state_terms`), and ``l_t`` keeps the
force ``D' Sigma_q~^{-1}(mu_q~ - mu_p~)`` at the current mean, so clipping acts on the
covariance only.

Variants: **MSD-REG** keeps ``q0 = N(0, sigma0^2 I)`` (a regulariser; learned action
cost ``alpha / (2 sigma0^2) I``) and looks for ``theta = F(theta)``; **MSD-ACL** (the thesis:
``q0`` set to the previous iteration's policy) adds each proposal to the state terms,
``theta + b F(theta)``, on the same ``q0``: the same policies (:class:`CoupledMsd`).

Formulations (``docs/math.md`` section 5):

- **split** (MSD-REG with ``exact_mean``, the default): for a fixed reference without
  state feedback, ``J`` separates into a mean part, a deterministic LQ tracking problem
  solved exactly once, and a covariance part; only ``theta = S`` is iterated.  The mean
  loop is what makes the thesis' iteration diverge at long horizons.
- **coupled** (the thesis' Algorithm 1; MSD-ACL always): ``theta = (S, l)`` is iterated.

Step rules (:mod:`steps`) decide how to move from ``theta`` to its proposal.
Convergence (``docs/math.md`` section 6): MSD-REG stops when the relative fixed-point
residual ``|F(theta) - theta| / |F(theta)|`` is below ``tolerance``, or, once it has stalled,
within twice the map's own rounding level (long horizons); MSD-ACL, whose
iterates move by design, when the relative change of the learned state terms,
extrapolated to the limit with the observed rate, is.
"""

from dataclasses import dataclass
import functools
import math
import statistics
from typing import Callable

from irl_msd_ros.core import kernels
from irl_msd_ros.core.containers import (
    as_float_array, FloatArray, GaussianSequence, LinearGaussianDynamics, LinearGaussianPolicy,
    precision_and_logdet, QuadraticReward, symmetrize)
from irl_msd_ros.core.extraction import (
    covariance_support, demonstrated_shape, DemonstratedShape, MEAN_MATCH_FLOOR, reading_stride)
from irl_msd_ros.core.lqg import action_first, homogeneous_transition, LOG_2PI
from irl_msd_ros.core.matching import matching_matrix
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.results import embed, hard_controller_scores, SolverResult
from irl_msd_ros.core.steps import Evaluation, RULES
import numpy as np

RATE_WINDOW = 5
"""Number of recent changes from which MSD-ACL's convergence rate is estimated."""
MAX_RATE = 0.999
STALL_ITERATIONS = 10
"""MSD-REG iterations without a new smallest residual after which the map's rounding
level is measured (``rounding_level``; docs/math.md section 6)."""
ROUNDING_PERTURBATION = 1e-13
"""Relative size of the per-step scaling of ``S_t`` that measures the map's rounding."""
ROUNDING_MARGIN = 2.0
"""A stalled MSD-REG solve whose residual is within this factor of the map's rounding
level has converged: its residual is the map's rounding, not a distance to the answer."""
PSD_TOLERANCE = 1e-12
"""An Anderson candidate's ``S_t`` with eigenvalues above ``-PSD_TOLERANCE tr|S_t|`` is
kept as it is; below, its negative eigenvalues are set to zero."""


@dataclass(frozen=True)
class Targets:
    """``q_t`` on the matched dimensions, with the factorisations every iteration uses."""

    D: FloatArray
    """The matching matrix, ``(k, n)`` with orthonormal rows."""
    mean: FloatArray
    """``mu_q~``, shape ``(T, k)``."""
    cov: FloatArray
    """``Sigma_q~``, shape ``(T, k, k)``."""
    chol: FloatArray
    """Lower Cholesky factors ``L_q`` of ``Sigma_q~``, shape ``(T, k, k)``."""
    inv_chol: FloatArray
    """``L_q^{-1}``, shape ``(T, k, k)``."""
    precision: FloatArray
    """``Sigma_q~^{-1}``, shape ``(T, k, k)``."""
    logdet: FloatArray
    """``log|Sigma_q~|``, shape ``(T,)``."""


def prepare_targets(targets: GaussianSequence, D: FloatArray) -> Targets:
    """
    Factorise the matched marginals of ``targets``, the distributions of ``D s``.

    :raises ValueError: when a matched covariance is not positive definite.
    """
    marginal = targets.project(D)
    try:
        chol = np.linalg.cholesky(marginal.cov)
    except np.linalg.LinAlgError:
        raise ValueError('targets: a covariance is not positive definite') from None
    eye = np.broadcast_to(np.eye(D.shape[0]), chol.shape)
    # an LU solve leaves rounding-level entries above the diagonal of what is lower
    # triangular (4e-16 of a unit one); the kernels skip that triangle
    inv_chol = np.tril(np.linalg.solve(chol, eye))
    precision = symmetrize(np.swapaxes(inv_chol, 1, 2) @ inv_chol)
    logdet = 2.0 * np.log(np.einsum('tii->ti', chol)).sum(axis=1)
    return Targets(np.ascontiguousarray(D), marginal.mean, marginal.cov, chol, inv_chol,
                   precision, logdet)


def reference_policy(horizon: int, n_state: int, n_action: int,
                     sigma0_sq: float) -> LinearGaussianPolicy:
    """``q0 = N(0, sigma0^2 I)`` for every step."""
    return LinearGaussianPolicy(np.zeros((horizon - 1, n_action, n_state)),
                                np.zeros((horizon - 1, n_action)),
                                np.broadcast_to(sigma0_sq * np.eye(n_action),
                                                (horizon - 1, n_action, n_action)))


@dataclass(frozen=True)
class ReferenceTerms:
    """The part of the reward that comes from ``alpha log q0`` (computed once per ``q0``)."""

    policy: LinearGaussianPolicy
    M: FloatArray
    """``alpha log q0`` as ``-z'Mz``, shape ``(T, n+m+1, n+m+1)`` (zero at step ``T``)."""
    M_af: FloatArray
    """``M`` in the backward pass' action-first order ``[a; s; 1]``."""
    precision: FloatArray
    """``Sigma_0^{-1}``, shape ``(T-1, m, m)``."""
    logdet: FloatArray
    """``log|Sigma_0|``, shape ``(T-1,)``."""


def reference_terms(reference: LinearGaussianPolicy, alpha: float,
                    n_state: int) -> ReferenceTerms:
    """
    ``alpha log q0(a|s)`` as a quadratic (``docs/math.md`` section 3).

    ``H = (alpha/2) Sigma_0^{-1}``, ``F = -(alpha/2) K0' Sigma_0^{-1}``,
    ``h = alpha Sigma_0^{-1} k0``, ``R += (alpha/2) K0' Sigma_0^{-1} K0``,
    ``r -= alpha K0' Sigma_0^{-1} k0`` (thesis eq. 4.6a-e with the sign of 4.6d corrected):
    together ``M = (alpha/2) E' Sigma_0^{-1} E`` with ``E = [-K0, I, -k0]``, since
    ``a - K0 s - k0 = E [s; a; 1]``, plus the normaliser in the constant.
    """
    T = reference.horizon
    m = reference.K.shape[1]
    n = n_state
    E = np.empty((T - 1, m, n + m + 1))
    E[:, :, :n] = -reference.K
    E[:, :, n:-1] = np.eye(m)
    E[:, :, -1] = -reference.k
    precision0, logdet = precision_and_logdet(reference.cov, 'reference policy')
    M = np.zeros((T, n + m + 1, n + m + 1))
    M[:-1] = (0.5 * alpha) * (np.swapaxes(E, 1, 2) @ (precision0 @ E))
    M[:-1, -1, -1] += alpha * (0.5 * (m * LOG_2PI + logdet))
    M = symmetrize(M)
    return ReferenceTerms(reference, M, action_first(M, n), precision0, logdet)


@functools.lru_cache(maxsize=32)
def regulariser_terms(horizon: int, n_state: int, n_action: int, sigma0_sq: float,
                      alpha: float) -> ReferenceTerms:
    """
    :func:`reference_terms` of ``q0 = N(0, sigma0^2 I)``, once per shape and constants.

    Every MSD-REG solve and every MSD-ACL start uses it, and an online node solves the
    same problem sizes again and again.  Its arrays are read-only (shared).
    """
    terms = reference_terms(reference_policy(horizon, n_state, n_action, sigma0_sq), alpha,
                            n_state)
    for array in (terms.M, terms.M_af, terms.precision, terms.logdet, terms.policy.K,
                  terms.policy.k):
        array.setflags(write=False)
    return terms


def build_reward(S: FloatArray, lin: FloatArray, c: FloatArray, D: FloatArray,
                 reference: ReferenceTerms, n_state: int) -> QuadraticReward:
    """
    Build the quadratic reward ``-(Ds)'S(Ds) + (Ds)'l + c + alpha log q0``.

    :param S: shape ``(T, k, k)``; :param lin: shape ``(T, k)``; :param c: shape ``(T,)``.
    :param D: the matching matrix, shape ``(k, n)``.
    :param reference: :func:`reference_terms` of ``q0``.
    """
    M = reference.M.copy()
    n = n_state
    cost, linear = embed(S, lin, D)
    M[:, :n, :n] += cost
    M[:, :n, -1] -= 0.5 * linear
    M[:, -1, :n] -= 0.5 * linear
    M[:, -1, -1] -= c
    if not np.all(np.isfinite(M)):
        raise ValueError('the reward is not finite')
    return QuadraticReward.trusted(M, n_state)


def log_density_terms(targets: Targets, mean_p: FloatArray,
                      cov_p: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """
    ``(S, l, c)`` with ``-s'S s + s'l + c = log q~(s) - log p~(s)`` exactly (unclipped).

    :param mean_p: ``mu_p~``, ``(T, k)``; :param cov_p: ``Sigma_p~``, ``(T, k, k)``.
    """
    precision_p, logdet_p = precision_and_logdet(cov_p, 'model covariance')
    S = 0.5 * (targets.precision - precision_p)
    l_q = np.einsum('tij,tj->ti', targets.precision, targets.mean)
    l_p = np.einsum('tij,tj->ti', precision_p, mean_p)
    c = 0.5 * (logdet_p - targets.logdet - np.einsum('ti,ti->t', targets.mean, l_q)
               + np.einsum('ti,ti->t', mean_p, l_p))
    return S, l_q - l_p, c


def msd_reward(targets: GaussianSequence, marginals: GaussianSequence,
               reference: LinearGaussianPolicy, *, alpha: float = 1.0,
               D: FloatArray | None = None) -> QuadraticReward:
    """
    Return the MSD reward ``alpha log q0(a|s) + log q(s) - log p(s) - 1`` as a quadratic (eq. 4.3).

    Unclipped, so that it equals the log-density expression pointwise.

    :param targets: ``q_t``; :param marginals: ``p_t``; :param reference: ``q0``.
    :param D: the matching matrix (the identity when ``None``).
    """
    n = targets.dim
    D = np.eye(n) if D is None else np.asarray(D, dtype=np.float64)
    prepared = prepare_targets(targets, D)
    projected = marginals.project(D)
    S, lin, c = log_density_terms(prepared, projected.mean, projected.cov)
    return build_reward(S, lin, c - 1.0, D, reference_terms(reference, alpha, n), n)


@dataclass(frozen=True)
class WarmStart:
    """What a later solve on similar data can continue from."""

    formulation: str
    """``'split'`` or ``'coupled'``."""
    theta: FloatArray
    """The iterated parameters (flat)."""
    shape: tuple
    """``(T, k)`` of the problem they belong to."""


class _MsdProblem:
    """What both formulations share: the targets, q0, the kernels' inputs, clipping."""

    formulation = ''

    def __init__(self, dynamics: LinearGaussianDynamics, initial_mean: FloatArray,
                 initial_cov: FloatArray, targets: Targets, config: SolverConfig):
        self.dynamics = dynamics
        self.initial_mean = initial_mean
        self.initial_cov = initial_cov
        self.targets = targets
        self.config = config
        self.alpha = float(config.alpha)
        self.T = targets.mean.shape[0]
        self.n, self.m = dynamics.n_state, dynamics.n_action
        self.D = targets.D
        self.k = self.D.shape[0]
        # step 1 is fixed (p_1 = mu_1): its state terms are constants of J.  The other
        # coordinates no action reaches (the positions at step 2) are left in: their
        # block is a constant too but their cross terms are not, and a PSD state cost
        # needs the block; goal extraction ignores them (docs/math.md sections 3, 8).
        self.influenced = np.ones((self.T, self.k))
        self.influenced[0] = 0.0
        self.mean_weight: FloatArray | None = None
        """``(T,)``: the weight of each step's mean match (``SplitMsd``); ``None``: 1."""
        self.transition = homogeneous_transition(dynamics)
        # the kernels take writeable C-contiguous arrays; the dynamics' are read-only, so
        # they are converted once here instead of copied in every iteration
        self._forward_inputs = tuple(kernels.as_kernel_array(value) for value in (
            dynamics.A, dynamics.B, dynamics.b, dynamics.noise))
        self._initial = (kernels.as_kernel_array(initial_mean),
                         kernels.as_kernel_array(initial_cov))
        self.clip_mode = kernels.SMOOTH if config.clip == 'smooth' else kernels.HARD
        self.clip_level = float(config.clip_level)
        # the thesis' floor: relative to the largest target precision of each step (the
        # smooth clip does not read it, and an online update need not eigendecompose)
        self.floors = (self.clip_level * np.linalg.eigvalsh(targets.precision)[:, -1]
                       if self.clip_mode == kernels.HARD else np.zeros(self.T))
        self.zero_linear = np.zeros((self.T, self.k))
        self.zero_k = np.zeros((self.T - 1, self.m))
        self.sigma0_sq = config.reference_variance(dynamics)
        # alpha log q0 of q0 = N(0, sigma0^2 I), the reference of every formulation; the
        # kernels take writeable arrays, so the cached (read-only) ones are copied once
        # here, not by every evaluation
        self.reference = regulariser_terms(self.T, self.n, self.m, self.sigma0_sq, self.alpha)
        self.reference_af = kernels.as_kernel_array(self.reference.M_af)
        q0 = self.reference.policy
        self.reference_policy = tuple(kernels.as_kernel_array(value) for value in (
            q0.K, q0.k, self.reference.precision, self.reference.logdet))
        """``q0``'s ``(K0, k0, Sigma_0^{-1}, log|Sigma_0|)`` as the policy-KL kernel takes them."""

    def soft_policy(self, reward_af: FloatArray, S: FloatArray, lin: FloatArray):
        """
        Gains, noise, ``log|Q_aa|`` and ``Q_aa``'s Cholesky factors, or a failure reason.

        :return: ``((K, k, policy_cov, logdet_qaa, chol_qaa), '')`` with ``K`` ``(T-1, m, n)``
            and ``k`` ``(T-1, m)`` contiguous (every kernel that takes them would copy a
            slice again), or ``(None, reason)``.
        """
        solution, chol_qaa, policy_cov, logdet_qaa, _, bad = kernels.riccati(
            reward_af, S, lin, self.D, self.transition, self.m, self.alpha, True)
        if bad >= 0:
            return None, f'Q_aa is not positive definite at step {bad + 1}'
        if not np.isfinite(solution).all():
            return None, 'the gains are not finite'
        K = np.negative(solution[:, :, :self.n], order='C')
        k = np.negative(solution[:, :, self.n], order='C')
        return (K, k, policy_cov, logdet_qaa, chol_qaa), ''

    def forward(self, K: FloatArray, k: FloatArray, policy_cov: FloatArray):
        """Means, covariances and feedback power of ``p_t``."""
        return kernels.propagate(*self._forward_inputs, K, k, policy_cov, *self._initial)

    def covariance_terms(self, cov: FloatArray):
        """Clipped ``S_t`` and the pieces of ``KL(p~ || q~)`` (:mod:`kernels`)."""
        t = self.targets
        return kernels.covariance_state_terms(cov, self.D, t.chol, t.inv_chol,
                                              self.clip_level, self.floors, self.clip_mode,
                                              self.influenced)

    def mean_mismatch(self, mean_p: FloatArray) -> FloatArray:
        """Return ``w_mu,t |mu_q~ - mu_p~|^2_{Sigma_q~^{-1}}`` ``(T,)`` of ``mu_p~`` ``(T, k)``."""
        t = self.targets
        diff = t.mean - mean_p
        maha = np.einsum('ti,tij,tj->t', diff, t.precision, diff)
        if self.mean_weight is not None:
            maha = maha * self.mean_weight
        return maha

    def state_kl(self, trace_qp: FloatArray, logdet_p: FloatArray, mean_p: FloatArray,
                 support: FloatArray | None = None, maha: FloatArray | None = None) -> float:
        """
        ``sum_t KL(p~_t || q~_t)`` from the kernel's pieces and ``mu_p~`` ``(T, k)``.

        With ``support`` ``(T,)`` each step's covariance terms are weighted by it (the means'
        terms count fully at every step): the objective of ``support = 'critical'``.
        ``maha``: :meth:`mean_mismatch` of ``mean_p``, when the caller has it already.
        """
        t = self.targets
        if maha is None:
            maha = self.mean_mismatch(mean_p)
        spread = trace_qp - self.k + t.logdet - logdet_p
        if support is not None:
            spread = spread * support
        return float(0.5 * (spread + maha).sum())

    def admissible(self, theta: FloatArray) -> FloatArray:
        """Return ``theta`` with each ``S_t`` symmetric positive semi-definite (step 1 zero)."""
        S = kernels.psd_projection(symmetrize(self.unpack_cost(theta)), PSD_TOLERANCE)
        S[0] = 0.0
        return self.with_cost(theta, S)

    def rounding_level(self, ev: Evaluation) -> float:
        """
        Return how much ``F`` moves when ``theta`` moves by its own rounding (relative).

        Each ``S_t`` is scaled by ``1 + delta_t``, ``delta_t ~ ROUNDING_PERTURBATION N(0, 1)``
        (seeded: the solve stays deterministic; a scaling keeps ``S_t`` symmetric and
        positive semi-definite), and the two proposals are compared in the residual's norm.
        At long horizons ``F`` is so ill-conditioned (the Riccati recursion over hundreds of
        nearly uncontrolled steps) that this is far above the machine's epsilon: 2e-6 to
        4e-6 at T = 2000 with 7 joints, whatever the perturbation from 1e-14 to 1e-10, so a
        residual below ``tolerance`` = 1e-6 is reached there by chance only.  ``inf`` when
        the perturbed iterate cannot be evaluated (and the solve goes on).
        """
        S = self.unpack_cost(ev.theta)
        rng = np.random.default_rng(0)
        S *= 1.0 + ROUNDING_PERTURBATION * rng.standard_normal(self.T)[:, None, None]
        other = self.evaluate(self.with_cost(ev.theta, S))
        if other.error or ev.proposal is None:
            return np.inf
        return self.residual(Evaluation(ev.proposal, other.proposal))

    def final_terms(self, S: FloatArray, mean_p: FloatArray,
                    logdet_p: FloatArray) -> tuple[FloatArray, FloatArray]:
        """
        ``l_t`` and ``c_t`` that go with ``S_t`` at the model mean ``mu_p~`` (module docstring).

        ``l = 2 S mu_p + Sigma_q~^{-1}(mu_q~ - mu_p~)`` keeps the log-density difference's
        gradient at ``mu_p``; ``c`` makes the state reward equal ``log q~ - log p~`` there
        (``docs/math.md`` section 4), which needs ``log|Sigma_p~|`` ``(T,)`` and no inverse.
        """
        lin = self.linear_terms(S, mean_p)
        return lin, self.constant_terms(S, lin, mean_p, logdet_p)

    def constant_terms(self, S: FloatArray, lin: FloatArray, mean_p: FloatArray,
                       logdet_p: FloatArray) -> FloatArray:
        """
        ``c_t``, ``(T,)``: the state reward of ``(S, l)`` equals ``log q~ - log p~`` at ``mu_p~``.

        ``S`` ``(T, k, k)``, ``lin`` and ``mean_p`` ``(T, k)``, ``logdet_p`` ``(T,)``.
        """
        t = self.targets
        diff = t.mean - mean_p
        maha = np.einsum('ti,tij,tj->t', diff, t.precision, diff)
        log_ratio = 0.5 * (logdet_p - t.logdet - maha)
        c = log_ratio - (np.einsum('ti,ti->t', lin, mean_p) -
                         np.einsum('ti,tij,tj->t', mean_p, S, mean_p))
        c[~self.influenced.any(axis=1)] = 0.0
        return c

    def linear_terms(self, S: FloatArray, mean_p: FloatArray) -> FloatArray:
        """
        ``l = 2 S mu_p + w_mu Sigma_q~^{-1}(mu_q~ - mu_p~)`` on the influenced coordinates.

        ``w_mu`` is each step's mean weight (:attr:`mean_weight`, 1 where ``None``).
        """
        t = self.targets
        pull = np.einsum('tij,tj->ti', t.precision, t.mean - mean_p)
        if self.mean_weight is not None:
            pull *= self.mean_weight[:, None]
        return (2.0 * np.einsum('tij,tj->ti', S, mean_p) + pull) * self.influenced


class SplitMsd(_MsdProblem):
    """MSD-REG with the mean part solved exactly (module docstring); ``theta = S``."""

    formulation = 'split'

    def __init__(self, dynamics, initial_mean, initial_cov, targets: Targets,
                 config: SolverConfig, support: FloatArray | None = None,
                 shape: DemonstratedShape | None = None):
        super().__init__(dynamics, initial_mean, initial_cov, targets, config)
        self.support = support
        """``(T,)``: the weight of each step's covariance match; ``None``: 1 everywhere."""
        self.shape = shape
        """The demonstrations' spread and bends the support read, for the reported steps."""
        if support is not None and not np.any(self.D[:, self.n // 2:]):
            # positions only: each step's mean counts with the larger of its covariance
            # weight and MEAN_MATCH_FLOOR.  Matching velocities too, the sampled mean
            # velocity at a via point would be a target of its own that the path around
            # it no longer smooths (docs/math.md section 5)
            self.mean_weight = np.maximum(support, MEAN_MATCH_FLOOR)
        self._solve_mean()

    def _solve_mean(self) -> None:
        """
        Solve the mean part once: a deterministic LQ tracking problem (docs/math.md 5).

        ``min sum_t w_mu,t/2 |mu_q~ - mu~_t|^2_{Sigma_q~^{-1}} + alpha/2 sum_t |a_t|^2 /
        sigma0^2`` subject to the mean dynamics, ``w_mu`` the mean weights (1 where
        :attr:`mean_weight` is ``None``).
        """
        t = self.targets
        mask = self.influenced
        cost = 0.5 * t.precision * (1.0 - (1.0 - mask[:, :, None]) * (1.0 - mask[:, None, :]))
        linear = np.einsum('tij,tj->ti', t.precision, t.mean) * mask
        if self.mean_weight is not None:
            cost *= self.mean_weight[:, None, None]
            linear *= self.mean_weight[:, None]
        solution, _, _, _, _, bad = kernels.riccati(
            self.reference_af, cost, linear, self.D, self.transition, self.m,
            self.alpha, False)
        if bad >= 0:
            raise ValueError(f'the mean problem is not concave in the action at step {bad + 1}')
        gains = -solution
        mean, _, _ = self.forward(gains[:, :, :self.n], gains[:, :, self.n],
                                  np.zeros((self.T - 1, self.m, self.m)))
        self.mean_path = mean                                       # (T, n)
        self.mean_actions = np.einsum('tij,tj->ti', gains[:, :, :self.n], mean[:-1]) + \
            gains[:, :, self.n]                                     # (T-1, m)
        self.mean_kept = mean @ self.D.T
        # the mean part is fixed: its terms of the objective are the same at every iterate
        self.mean_kept_mismatch = self.mean_mismatch(self.mean_kept)
        self.mean_action_power = np.einsum('ti,ti->t', self.mean_actions, self.mean_actions)

    def initial_theta(self, warm_start: WarmStart | None) -> FloatArray:
        """
        Return zero state cost, or the warm start's in the current targets' scale.

        The warm start holds the whitened cost ``L_q' S L_q`` of the targets it was solved
        for; a new demonstration changes the per-step precisions by tens of percent (most
        at the via points, where the variances are smallest), while the whitened cost
        barely moves, so it is unwhitened with the new ``L_q``.
        """
        if warm_start is not None:
            white = warm_start.theta.reshape(self.T, self.k, self.k)
            inv = self.targets.inv_chol
            return symmetrize(np.swapaxes(inv, 1, 2) @ white @ inv).ravel()
        return np.zeros(self.T * self.k * self.k)

    def unpack_cost(self, theta: FloatArray) -> FloatArray:
        """``S``, shape ``(T, k, k)``."""
        return theta.reshape(self.T, self.k, self.k).copy()

    def with_cost(self, theta: FloatArray, S: FloatArray) -> FloatArray:
        """``theta`` with its cost replaced by ``S``."""
        del theta
        return S.ravel()

    def scaled(self, vector: FloatArray) -> FloatArray:
        """Return the vector in the norm of the residual (plain)."""
        return vector

    def damped(self, current: Evaluation, beta: float) -> FloatArray:
        """``theta + beta (F(theta) - theta)``."""
        return current.theta + beta * (current.proposal - current.theta)

    def residual(self, ev: Evaluation) -> float:
        """``|F(theta) - theta| / |F(theta)|`` (inf for a failed evaluation)."""
        if ev.proposal is None:
            return np.inf
        if ev.residual is None:
            ev.residual = _relative_change(ev.proposal, ev.theta)
        return ev.residual

    def evaluate(self, theta: FloatArray) -> Evaluation:
        """Return the soft policy of ``S``, its covariances and the proposal ``F(S)``."""
        ev = Evaluation(theta)
        S = theta.reshape(self.T, self.k, self.k)
        policy, error = self.soft_policy(self.reference_af, S, self.zero_linear)
        if policy is None:
            ev.error = error
            return ev
        K, _, policy_cov, logdet_qaa, _ = policy
        _, cov, power = self.forward(K, self.zero_k, policy_cov)
        proposal, logdet_p, trace_qp, _, bad = self.covariance_terms(cov)
        if bad >= 0 or not np.isfinite(proposal).all():
            ev.error = f'the model covariance is not positive definite at step {bad + 1}'
            return ev
        state_kl = self.state_kl(trace_qp, logdet_p, self.mean_kept, self.support,
                                 self.mean_kept_mismatch)
        m, s2 = self.m, self.sigma0_sq
        logdet_pi = m * np.log(0.5 * self.alpha) - logdet_qaa
        policy_kl = 0.5 * ((np.einsum('tii->t', policy_cov) + power + self.mean_action_power) / s2
                           - m + m * np.log(s2) - logdet_pi)
        ev.state_mismatch = state_kl
        ev.objective = state_kl + self.alpha * float(policy_kl.sum())
        if not np.isfinite(ev.objective):
            ev.error, ev.objective = 'non-finite objective', np.inf
            return ev
        if self.support is not None:
            # the covariance is matched on the support (weight 1), barely elsewhere
            proposal *= self.support[:, None, None]
        ev.proposal = proposal.ravel()
        ev.payload = (cov, logdet_p)
        return ev

    def reward_of(self, ev: Evaluation) -> tuple[QuadraticReward, FloatArray, FloatArray]:
        """Return the complete learned reward of an evaluated iterate and its state terms."""
        S = ev.theta.reshape(self.T, self.k, self.k)
        lin, c = self.final_terms(S, self.mean_kept, ev.payload[1])
        return build_reward(S, lin, c, self.D, self.reference, self.n), S, lin

    def warm_start(self, ev: Evaluation) -> WarmStart:
        """Continue from ``S``, stored whitened (:meth:`initial_theta`)."""
        S = ev.theta.reshape(self.T, self.k, self.k)
        chol = self.targets.chol
        white = symmetrize(np.swapaxes(chol, 1, 2) @ S @ chol)
        return WarmStart('split', white.ravel(), (self.T, self.k))


class CoupledMsd(_MsdProblem):
    """
    Algorithm 1 of the thesis on ``theta = (S, l)``: MSD-REG and MSD-ACL.

    Both keep the reference ``q0 = N(0, sigma0^2 I)``.  MSD-REG looks for the fixed point
    ``theta = F(theta)``; MSD-ACL adds each proposal to the state terms so far,
    ``theta_{i+1} = theta_i + b F(theta_i)``, which is the thesis' moving reference
    ``alpha log pi_i + b F(theta_i)`` written without it: ``alpha log pi_i`` is the reward
    that made ``pi_i`` less its soft value's potential, so both rewards have the same soft
    policy and the same hard controller at every iterate (docs/math.md section 6, tested).
    """

    formulation = 'coupled'

    def __init__(self, dynamics, initial_mean, initial_cov, targets: Targets,
                 config: SolverConfig):
        super().__init__(dynamics, initial_mean, initial_cov, targets, config)
        self.acl = config.method == 'msd-acl'
        self.acl_step = float(config.acl_step_in_effect)
        self.size = self.T * self.k * self.k

    def initial_theta(self, warm_start: WarmStart | None) -> FloatArray:
        """Zero state terms, or the warm start's."""
        if warm_start is not None:
            return warm_start.theta.copy()
        return np.zeros(self.size + self.T * self.k)

    def unpack_cost(self, theta: FloatArray) -> FloatArray:
        """``S``, shape ``(T, k, k)``."""
        return theta[:self.size].reshape(self.T, self.k, self.k).copy()

    def with_cost(self, theta: FloatArray, S: FloatArray) -> FloatArray:
        """``theta`` with its cost replaced by ``S``."""
        return np.concatenate([S.ravel(), theta[self.size:]])

    def _split(self, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        return (theta[:self.size].reshape(self.T, self.k, self.k),
                theta[self.size:].reshape(self.T, self.k))

    def scaled(self, vector: FloatArray) -> FloatArray:
        """Weigh ``S`` and ``l`` alike in Anderson's least squares (they differ in units)."""
        out = vector.copy()
        out[:self.size] /= max(self._scale[0], 1e-300)
        out[self.size:] /= max(self._scale[1], 1e-300)
        return out

    def damped(self, current: Evaluation, beta: float) -> FloatArray:
        """
        MSD-REG: ``theta + beta (F(theta) - theta)``.  MSD-ACL: ``theta + beta b F(theta)``.

        For MSD-ACL the step interpolates between keeping the policy (``beta = 0``) and the
        update with its step ``b = acl_step`` (``beta = 1``; ``b = 1`` is the thesis',
        docs/math.md section 6).
        """
        if self.acl:
            return current.theta + (beta * self.acl_step) * current.proposal
        return current.theta + beta * (current.proposal - current.theta)

    def residual(self, ev: Evaluation) -> float:
        """``max`` over ``S`` and ``l`` of ``|F - theta| / |F|`` (inf for a failed one)."""
        if ev.proposal is None:
            return np.inf
        if ev.residual is None:
            S_new, l_new = self._split(ev.proposal)
            S, lin = self._split(ev.theta)
            ev.residual = max(_relative_change(S_new, S), _relative_change(l_new, lin))
        return ev.residual

    def evaluate(self, theta: FloatArray) -> Evaluation:
        """Return the soft policy of ``(S, l)`` and the proposal."""
        ev = Evaluation(theta)
        S, lin = self._split(theta)
        policy, error = self.soft_policy(self.reference_af, S, lin)
        if policy is None:
            ev.error = error
            return ev
        K, k, policy_cov, logdet_qaa, _ = policy
        mean, cov, _ = self.forward(K, k, policy_cov)
        S_new, logdet_p, trace_qp, _, bad = self.covariance_terms(cov)
        if bad >= 0 or not np.isfinite(S_new).all():
            ev.error = f'the model covariance is not positive definite at step {bad + 1}'
            return ev
        mean_p = mean @ self.D.T
        l_new = self.linear_terms(S_new, mean_p)
        state_kl = self.state_kl(trace_qp, logdet_p, mean_p)
        policy_kl = _policy_kl(K, k, policy_cov, logdet_qaa, self.alpha, mean, cov,
                               self.reference_policy)
        ev.state_mismatch = state_kl
        ev.objective = state_kl + self.alpha * policy_kl
        if not (np.isfinite(ev.objective) and np.isfinite(l_new).all()):
            ev.error, ev.objective = 'non-finite objective', np.inf
            return ev
        ev.proposal = np.concatenate([S_new.ravel(), l_new.ravel()])
        self._scale = (_norm(S_new), _norm(l_new))
        ev.payload = (mean, cov, logdet_p)
        return ev

    def reward_of(self, ev: Evaluation) -> tuple[QuadraticReward, FloatArray, FloatArray]:
        """
        Return the complete learned reward of an evaluated iterate and its state terms.

        MSD-REG's linear term and constant are those of its ``S`` at the model mean
        (:meth:`final_terms`; at the fixed point its own ``l``); MSD-ACL's state terms are
        the sum of its steps, and only the constant is set so that the state reward is
        ``log q~ - log p~`` at the model mean (it moves no policy).
        """
        S, lin = self._split(ev.theta)
        mean, _, logdet_p = ev.payload
        mean_p = mean @ self.D.T
        if self.acl:
            c = self.constant_terms(S, lin, mean_p, logdet_p)
        else:
            _, c = self.final_terms(S, mean_p, logdet_p)
        return build_reward(S, lin, c, self.D, self.reference, self.n), S, lin

    def warm_start(self, ev: Evaluation) -> WarmStart:
        """Continue from ``(S, l)``."""
        return WarmStart('coupled', ev.theta.copy(), (self.T, self.k))


def _policy_kl(K, k, policy_cov, logdet_qaa, alpha, mean, cov, reference_policy: tuple):
    """
    ``sum_{t<T} E_p KL(pi_t || q0_t)`` in closed form (:func:`kernels.expected_policy_kl`).

    ``reference_policy``: ``q0``'s ``(K0, k0, Sigma_0^{-1}, log|Sigma_0|)``
    (:attr:`_MsdProblem.reference_policy`).
    """
    logdet_pi = K.shape[1] * np.log(0.5 * alpha) - logdet_qaa
    return float(kernels.expected_policy_kl(K, k, policy_cov, logdet_pi, *reference_policy,
                                            mean, cov).sum())


def _norm(x: FloatArray) -> float:
    """
    Return ``np.linalg.norm(x)`` of a real array, the same number, without its dispatch.

    ``np.linalg.norm`` computes ``sqrt(x . x)`` of ``x`` raveled in memory order too; its
    generic path cost 3 us a call, six calls per MSD iteration (a cProfile of the built-in
    task's full-state MSD-ACL solve).
    """
    flat = x.ravel(order='K')
    return math.sqrt(flat.dot(flat))


def _relative_change(new: FloatArray, old: FloatArray) -> float:
    scale = _norm(new)
    difference = _norm(new - old)
    return float(difference / scale) if scale > 0 else float(difference > 0)


def make_problem(dynamics: LinearGaussianDynamics, initial_mean, initial_cov,
                 targets: GaussianSequence, config: SolverConfig,
                 warm_start: WarmStart | None = None,
                 projection: FloatArray | None = None,
                 spread_cov: FloatArray | None = None) -> _MsdProblem:
    """
    Validate the inputs and build the formulation the configuration asks for.

    ``spread_cov`` ``(T, n, n)``: the demonstrated covariances whose funnels choose the
    steps of ``support = 'critical'``, with the bends of the targets' mean path
    (:func:`~irl_msd_ros.core.extraction.covariance_support`); the targets' when ``None``.

    :raises ValueError: on inconsistent shapes, non-finite or non-PD inputs, or a warm
        start of another problem.
    """
    n = dynamics.n_state
    if not isinstance(targets, GaussianSequence):
        raise ValueError('targets: expected a GaussianSequence')
    if targets.dim != n:
        raise ValueError(f'targets have dimension {targets.dim}, the state has {n}')
    if targets.horizon < 2:
        raise ValueError(f'horizon must be at least 2, got {targets.horizon}')
    initial_mean = as_float_array(initial_mean, 'initial_mean', (n,))
    initial_cov = as_float_array(initial_cov, 'initial_cov', (n, n))
    D = matching_matrix(config.matching, n, projection)
    prepared = prepare_targets(targets, D)
    formulation = 'split' if config.uses_exact_mean else 'coupled'
    if warm_start is not None and (warm_start.formulation != formulation or
                                   warm_start.shape != (targets.horizon, D.shape[0])):
        raise ValueError('warm_start does not fit this problem (horizon, state size, '
                         'matching or the formulation changed)')
    if formulation == 'split':
        support = shape = None
        if config.support == 'critical':
            cov = targets.cov if spread_cov is None else spread_cov
            task_projection = np.eye(n // 2) if projection is None else projection
            stride = reading_stride(dynamics.dt)
            shape = demonstrated_shape(targets.mean, cov, task_projection, stride=stride)
            support = covariance_support(
                cov, task_projection, config.support_margin, config.off_support_weight,
                samples=targets.samples, mean=targets.mean, stride=stride, shape=shape)
        return SplitMsd(dynamics, initial_mean, initial_cov, prepared, config, support,
                        shape)
    return CoupledMsd(dynamics, initial_mean, initial_cov, prepared, config)


class _History:
    """The per-iterate record of a solve (see :func:`irl_msd`)."""

    KEYS = ('objective', 'residual', 'step', 'state_mismatch', 'fallback')

    def __init__(self, problem, true_reward, callback):
        self.problem = problem
        self.true_reward = true_reward
        self.callback = callback
        self.data = {key: [] for key in self.KEYS}
        if true_reward is not None:
            self.data['expected_true_reward'] = []
            self.data['expected_learned_reward'] = []

    def record(self, iteration: int, ev: Evaluation, residual: float, step: float,
               fallback: bool) -> None:
        data = self.data
        data['objective'].append(float(ev.objective))
        data['residual'].append(float(residual))
        data['step'].append(float(step))
        data['state_mismatch'].append(float(ev.state_mismatch))
        data['fallback'].append(bool(fallback))
        entry = {key: data[key][-1] for key in ('objective', 'residual', 'step')}
        if self.true_reward is not None:
            problem = self.problem
            reward, _, _ = problem.reward_of(ev)
            policy = _final_policy(problem, reward)
            true_value, learned_value = hard_controller_scores(
                problem.dynamics, policy, [self.true_reward, reward], problem.initial_mean,
                problem.initial_cov)
            data['expected_true_reward'].append(true_value)
            data['expected_learned_reward'].append(learned_value)
            entry['expected_true_reward'] = true_value
        if self.callback is not None:
            self.callback(iteration, entry)


def _final_policy(problem: _MsdProblem, reward: QuadraticReward) -> LinearGaussianPolicy:
    """Return the soft policy of a complete learned reward."""
    solution, _, policy_cov, _, _, bad = kernels.riccati(
        action_first(reward.M, problem.n), np.zeros((problem.T, 0, 0)),
        np.zeros((problem.T, 0)), np.zeros((0, problem.n)), problem.transition, problem.m,
        problem.alpha, True)
    if bad >= 0:
        raise ValueError(f'Q_aa is not positive definite at step {bad + 1}')
    return LinearGaussianPolicy(-solution[:, :, :problem.n], -solution[:, :, problem.n],
                                policy_cov)


class _RateEstimate:
    """MSD-ACL's stopping rule: the change per iteration, extrapolated with its rate."""

    def __init__(self):
        self.changes: list[float] = []

    def distance(self, change: float) -> float:
        """Estimated total remaining change (inf until the rate is known)."""
        self.changes.append(change)
        recent = self.changes[-(RATE_WINDOW + 1):]
        if len(recent) < 3:
            return np.inf
        ratios = [b / a for a, b in zip(recent, recent[1:]) if a > 0]
        if not ratios:
            return 0.0
        # a handful of floats: statistics.median is the same number as numpy's, 20x faster
        rate = min(statistics.median(ratios), MAX_RATE)
        return np.inf if rate >= MAX_RATE else change * max(rate, 0.0) / (1.0 - rate) + \
            change


def irl_msd(dynamics: LinearGaussianDynamics, initial_mean, initial_cov,
            targets: GaussianSequence, config: SolverConfig = SolverConfig(), *,
            projection: FloatArray | None = None, warm_start: WarmStart | None = None,
            true_reward: QuadraticReward | None = None,
            callback: Callable[[int, dict], None] | None = None,
            spread_cov: FloatArray | None = None) -> SolverResult:
    """
    Learn a reward whose soft-optimal policy matches ``targets`` (module docstring).

    :param dynamics: the system.
    :param initial_mean: ``m_1``, shape ``(n,)``; :param initial_cov: ``S_1``, ``(n, n)``.
    :param targets: ``q_t``, horizon ``T >= 2``, covariances positive definite on the
        matched dimensions.
    :param config: :class:`~irl_msd_ros.core.options.SolverConfig` (method ``msd-reg`` or
        ``msd-acl``).
    :param projection: the task-space map ``P``, shape ``(d, N_a)`` (needed by the
        ``'task'`` matching).
    :param warm_start: continue from an earlier result's ``warm_start``.
    :param true_reward: when known, every iterate is also scored on it (history).
    :param callback: called as ``callback(iteration, record)`` after each iterate.
    :param spread_cov: ``(T, n, n)``, the demonstrated covariances that choose the steps of
        ``support = 'critical'`` (the targets' when ``None``; :func:`make_problem`).
    :return: a :class:`~irl_msd_ros.core.results.SolverResult`; its ``extras`` hold the
        matched steps (1-based) as ``'support'`` and every step's weight ``(T,)`` as
        ``'support_weights'`` when not every step is matched; with ``support =
        'critical'`` the demonstrations' spread and bends it read as ``'demonstrated_shape'``
        (:class:`~irl_msd_ros.core.extraction.DemonstratedShape`, for the reported
        critical steps), and ``'rounding_level'`` when MSD-REG stopped at the map's
        rounding level above ``tolerance`` (:data:`STALL_ITERATIONS`); its ``history`` has, per
        iterate ``0..iterations``, ``objective`` (``J``), ``residual``, ``step``,
        ``state_mismatch``, ``fallback`` and, with a true reward,
        ``expected_true_reward`` / ``expected_learned_reward`` of the hard controller.
    :raises ValueError: on inconsistent shapes, non-finite or non-PD inputs.
    """
    if config.method not in ('msd-reg', 'msd-acl'):
        raise ValueError(f'irl_msd solves msd-reg and msd-acl, not {config.method}')
    if true_reward is not None and (true_reward.horizon != targets.horizon or
                                    true_reward.n_state != dynamics.n_state):
        raise ValueError(f'true reward has horizon {true_reward.horizon} and n='
                         f'{true_reward.n_state}; the targets have {targets.horizon} and '
                         f'{dynamics.n_state}')
    problem = make_problem(dynamics, initial_mean, initial_cov, targets, config, warm_start,
                           projection, spread_cov)
    rule = RULES[config.step_rule](config)
    history = _History(problem, true_reward, callback)
    current = problem.evaluate(problem.initial_theta(warm_start))
    if current.error:
        raise ValueError(f'the initial reward cannot be evaluated: {current.error}')
    acl = config.method == 'msd-acl'
    rate = _RateEstimate()
    status, iterations = 'max_iterations', 0
    residual = problem.residual(current)
    history.record(0, current, np.nan if acl else residual, 0.0, False)
    smallest, stalled, rounding = residual, 0, None
    for iteration in range(1, config.iteration_limit + 1):
        if not acl and residual < config.tolerance:
            status = 'converged'
            break
        if not acl and stalled >= STALL_ITERATIONS:
            # no progress for a while: below the map's own rounding no step can make any
            stalled, level = 0, problem.rounding_level(current)
            if np.isfinite(level) and residual <= ROUNDING_MARGIN * level:
                status, rounding = 'converged', level
                break
        outcome = rule.step(problem, current)
        trial = outcome.trial
        if trial.error:
            status, current = 'diverged', trial
            break
        if acl:
            # how far the learned state terms moved, in the residual's norm (the rest of
            # the reward is q0's, which stays)
            change = problem.residual(Evaluation(current.theta, trial.theta))
        current, iterations = trial, iteration
        residual = change if acl else problem.residual(current)
        history.record(iteration, current, residual, outcome.step, outcome.fallback)
        if acl:
            if rate.distance(change) < config.tolerance:
                status = 'converged'
                break
        elif residual < smallest:
            smallest, stalled = residual, 0
        else:
            stalled += 1
    return _result(problem, current, iterations, status, history.data, rounding)


def _result(problem: _MsdProblem, ev: Evaluation, iterations: int, status: str,
            history: dict, rounding: float | None = None) -> SolverResult:
    config = problem.config
    if ev.error:
        empty = np.zeros((problem.T, problem.n, problem.n))
        return SolverResult(config.method, None, empty, np.zeros((problem.T, problem.n)),
                            None, None, iterations, False, 'diverged', history, None)
    reward, S, lin = problem.reward_of(ev)
    policy = _final_policy(problem, reward)
    marginals = GaussianSequence.trusted(*problem.forward(policy.K, policy.k,
                                                          policy.cov)[:2])
    state_cost, state_linear = embed(S, lin, problem.D)
    support = getattr(problem, 'support', None)
    extras = {} if support is None else \
        {'support': tuple(int(t) + 1 for t in np.flatnonzero(support[2:] == 1.0) + 2),
         'support_weights': support.copy()}
    shape = getattr(problem, 'shape', None)
    if shape is not None:
        extras['demonstrated_shape'] = shape
    if rounding is not None:
        extras['rounding_level'] = rounding
    return SolverResult(config.method, reward, state_cost, state_linear, policy, marginals,
                        iterations, status == 'converged', status, history,
                        problem.warm_start(ev), extras)
