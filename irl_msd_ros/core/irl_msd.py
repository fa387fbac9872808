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

Problem (``irl-msd-math.md`` section 3, thesis ch. 4): find the policy minimising

    J(pi) = sum_t KL(p_t || q_t) + alpha sum_{t<T} E_{p_t}[KL(pi_t || q0_t)]

where ``p_t`` is the state distribution ``pi`` induces, ``q_t`` the demonstrated one and
``q0_t`` a reference policy.  Its stationarity conditions are a soft Bellman recursion on
``r_t = alpha log q0_t(a|s) + log q_t(s) - log p_t(s) - 1`` (eq. 4.3), which for
Gaussians is quadratic with the *state terms* (marginals over the kept dimensions ``D``,
eq. 4.8)

    S_t = 1/2 D'(Sigma_q~^{-1} - Sigma_p~^{-1}) D,    l_t = D'(Sigma_q~^{-1} mu_q~ -
    Sigma_p~^{-1} mu_p~)

plus the action terms of ``alpha log q0``.  ``S_t`` is the Schur complement of the reward
after maximising out the action, so it is the matrix that must be positive definite:
negative eigenvalues are raised to a small positive floor and ``l_t`` is corrected by
``2 (S_clipped - S_t) mu_p`` so that the change acts on the covariance only
(math section 6).

Variants: **MSD-REG** keeps ``q0 = N(0, sigma0^2 I)`` (a regulariser; learned action cost
``alpha / (2 sigma0^2) I``); **MSD-ACL** sets ``q0`` to the previous iteration's policy
(learns action costs).

Step rules (``step``):

- ``'literal'``: Algorithm 1 as printed.  For MSD-REG it is not a contraction and
  diverges after the first iteration (math section 6); kept to show that.
- ``'fixed'``: ``theta <- theta + damping (theta_new - theta)`` on ``theta = (S, l)``.
- ``'anderson'`` (MSD-REG only): Anderson acceleration (type II, history 6) of the
  damped map with step 0.1.  It reaches the same fixed point in far fewer iterations
  (default task, known statistics: 42 instead of 110; 7 samples with the full state: 39
  instead of 342) but gives no monotonicity in ``J``.  Safeguard: a candidate that cannot
  be evaluated, or whose fixed-point residual is more than 10x the current one, is
  replaced by the plain damped step and the history is cleared (flagged in
  ``history['fallback']``).  The inference node uses it for latency.
- ``'adaptive'`` (default): the same update with a step ``beta`` chosen by backtracking
  so that the closed-form objective never increases: a trial is accepted only if
  ``J`` decreased; ``beta`` doubles (up to 1) after an accepted step and halves after a
  rejected one.  ``J >= 0`` is then a non-increasing sequence, so it converges.

For MSD-ACL the reference policy moves: iteration ``i`` minimises
``J_i(pi) = sum KL(p || q) + alpha E KL(pi || pi_i)``.  With state terms ``beta theta_new``
and ``q0 = pi_i`` the step interpolates between keeping ``pi_i`` (``beta = 0``, exactly:
a reward that is ``alpha log pi_i`` alone reproduces ``pi_i``) and the literal update
(``beta = 1``); accepting only ``J_i(pi) < J_i(pi_i) = sum KL(p_i || q)`` makes the state
mismatch ``sum_t KL(p_t || q_t)`` decrease monotonically.  That guarantee needs the
state terms to be a descent direction, which clipping can break: on the default task
(known statistics, sigma0^2 = 1e3) no step size decreases ``J_i`` at iteration 2, where
the literal step raises ``sum KL(p || q)`` from 44.78 to 45.82 and then converges
steadily (within 1% of the expert's expected reward after 20 iterations, against 51 for
the adaptive rule, which falls back to damped steps 17 times).  MSD-ACL therefore
defaults to the literal step (stable with centred clipping for sigma0^2 in
[10, 1000], math section 6); the literal rule still stops with status ``'diverged'`` if
an iterate cannot be evaluated or its objective is not finite.

Convergence: the relative fixed-point residual ``|theta_new - theta| / |theta_new|``
(max over ``S`` and ``l``) below ``tolerance`` for MSD-REG; for MSD-ACL, whose iterates
move by design, the relative decrease of ``sum_t KL(p_t || q_t)`` below ``tolerance``.
"""

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from irl_msd_ros.core.lqg import (
    expected_rewards, LOG_2PI, soft_backward_pass, state_marginals)
from irl_msd_ros.core.types import (
    as_float_array, FloatArray, GaussianSequence, LinearGaussianDynamics,
    LinearGaussianPolicy, precision_and_logdet, QuadraticReward, symmetrize)

METHODS = ('msd-reg', 'msd-acl')
STEP_RULES = ('adaptive', 'fixed', 'literal', 'anderson')
ANDERSON_DEPTH = 6
ANDERSON_MIXING = 0.1
"""Anderson acceleration: history length and the damping of the map it accelerates."""
STEP_GROWTH = 1.25
FALLBACK_MIN_STEP = 1e-4
"""The smallest damped step the fallback of the adaptive rule tries."""
"""Factor on the adaptive step after an accepted trial (a rejected one halves it)."""


@dataclass(frozen=True)
class MsdOptions:
    """Solver options (see the module docstring)."""

    method: str = 'msd-reg'
    """``'msd-reg'`` or ``'msd-acl'``."""
    sigma0_sq: float = 1e4
    """Variance of the initial reference policy ``q0 = N(0, sigma0^2 I)``."""
    alpha: float = 1.0
    """Weight of the policy KL (the temperature of the soft backward pass)."""
    ignore_velocities: bool = False
    """Match only the marginals of the positions (eq. 4.8)."""
    step: str | None = None
    """``'adaptive'``, ``'fixed'`` or ``'literal'``; ``None`` picks ``'adaptive'`` for
    MSD-REG and ``'literal'`` for MSD-ACL (module docstring)."""
    damping: float = 0.05
    """Step for ``step='fixed'``; initial step for ``'adaptive'`` MSD-REG."""
    min_step: float = 0.01
    """Below this step the adaptive line search gives up for the iteration and takes a
    damped fixed-point step instead (module docstring; flagged in ``history['fallback']``)."""
    clip_floor: float = 1e-9
    """Eigenvalue floor of ``S_t``, relative to the largest eigenvalue of
    ``Sigma_q~^{-1}`` at that step."""
    max_iterations: int = 1000
    tolerance: float = 1e-8
    """Convergence threshold (module docstring)."""

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f'unknown method {self.method!r}; expected one of '
                             f'{", ".join(METHODS)}')
        if self.step is None:
            object.__setattr__(self, 'step',
                               'adaptive' if self.method == 'msd-reg' else 'literal')
        if self.step not in STEP_RULES:
            raise ValueError(f'unknown step rule {self.step!r}; expected one of '
                             f'{", ".join(STEP_RULES)}')
        if self.step == 'anderson' and self.method != 'msd-reg':
            raise ValueError("step 'anderson' is for msd-reg only")
        for name in ('sigma0_sq', 'alpha', 'damping', 'min_step', 'tolerance'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not np.isfinite(value) or value <= 0:
                raise ValueError(f'{name} must be a positive number, got {value!r}')
        if self.damping > 1.0:
            raise ValueError(f'damping must be in (0, 1], got {self.damping}')
        if not (np.isfinite(self.clip_floor) and self.clip_floor >= 0):
            raise ValueError(f'clip_floor must be non-negative, got {self.clip_floor}')
        if isinstance(self.max_iterations, bool) or int(self.max_iterations) != \
                self.max_iterations or self.max_iterations < 0:
            raise ValueError(f'max_iterations must be a non-negative integer, got '
                             f'{self.max_iterations!r}')


@dataclass(frozen=True)
class MsdState:
    """What a later solve needs to continue (warm start)."""

    S: FloatArray
    """State cost on the kept dimensions, shape ``(T, k, k)``."""
    linear: FloatArray
    """Linear state term ``l_t`` on the kept dimensions, shape ``(T, k)``."""
    reference: LinearGaussianPolicy
    """The ``q0`` that produced the last iterate (for MSD-ACL the policy before it; MSD-REG
    rebuilds ``q0`` from ``sigma0_sq``, so a warm start may change it)."""
    step: float
    """The adaptive step the solve ended with."""


@dataclass(frozen=True)
class MsdResult:
    """Result of :func:`irl_msd`."""

    reward: QuadraticReward
    """The learned reward (state terms plus the action terms of ``alpha log q0``)."""
    state_cost: FloatArray
    """``S_t`` embedded in the full state, shape ``(T, n, n)``: the state reward after
    maximising out the action is ``-s'S_t s + s'l_t``."""
    state_linear: FloatArray
    """``l_t``, shape ``(T, n)``."""
    policy: LinearGaussianPolicy
    """Soft policy of the learned reward (temperature ``alpha``)."""
    marginals: GaussianSequence
    """State distribution ``p_t`` of that policy."""
    iterations: int
    converged: bool
    status: str
    """``'converged'``, ``'max_iterations'`` or ``'diverged'``."""
    history: dict = field(default_factory=dict)
    """Per accepted iterate ``0..iterations``: ``objective``, ``residual``, ``step`` and,
    when the true reward was given, ``expected_true_reward`` and
    ``expected_learned_reward`` of the hard controller of each learned reward."""
    state: MsdState | None = None
    """Warm start for a later call."""


@dataclass(frozen=True)
class _Targets:
    keep: np.ndarray
    mean: FloatArray          # (T, k)
    precision: FloatArray     # (T, k, k)
    logdet: FloatArray        # (T,)
    floor: FloatArray         # (T,) absolute clip floor


@dataclass
class _Evaluation:
    S: FloatArray
    lin: FloatArray
    reference: 'ReferenceTerms'
    reward: QuadraticReward | None = None
    policy: LinearGaussianPolicy | None = None
    marginals: GaussianSequence | None = None
    objective: float = np.inf
    state_mismatch: float = np.inf
    proposal: tuple | None = None
    error: str = ''


def _prepare_targets(targets: GaussianSequence, keep: np.ndarray,
                     clip_floor: float) -> _Targets:
    marginal = targets.marginal(keep)
    precision, logdet = precision_and_logdet(marginal.cov, 'targets')
    floor = clip_floor * np.linalg.eigvalsh(precision)[:, -1]
    return _Targets(keep, marginal.mean, precision, logdet, floor)


def reference_policy(horizon: int, n_state: int, n_action: int,
                     sigma0_sq: float) -> LinearGaussianPolicy:
    """``q0 = N(0, sigma0^2 I)`` for every step."""
    return LinearGaussianPolicy(np.zeros((horizon - 1, n_action, n_state)),
                                np.zeros((horizon - 1, n_action)),
                                np.broadcast_to(sigma0_sq * np.eye(n_action),
                                                (horizon - 1, n_action, n_action)))


def state_terms(targets: _Targets, marginals: GaussianSequence, *, clip: bool = True,
                skip_first: bool = True) -> tuple[FloatArray, FloatArray, FloatArray]:
    """
    ``(S_t, l_t, c_t)`` of ``log q_t - log p_t`` on the kept dimensions (eq. 4.8).

    With ``clip`` the negative eigenvalues of ``S_t`` are raised to the floor, centred at
    the mean of ``p_t`` (module docstring).  ``c_t`` is the constant, so that
    ``-s'S s + s'l + c == log q~(s) - log p~(s)`` when nothing is clipped.  With
    ``skip_first`` the terms of step 1 are zero: ``p_1 = mu_1`` is fixed, so that term is a
    constant of ``J`` and cannot change the policy, and with sampled targets it would
    only report the sampling error of ``q_1`` as a (meaningless) weight.
    """
    keep = targets.keep
    mean_p = marginals.mean[:, keep]
    cov_p = marginals.cov[:, keep][:, :, keep]
    precision_p = symmetrize(np.linalg.inv(cov_p))
    logdet_p = np.linalg.slogdet(cov_p)[1]
    S = 0.5 * (targets.precision - precision_p)
    l_q = np.einsum('tij,tj->ti', targets.precision, targets.mean)
    l_p = np.einsum('tij,tj->ti', precision_p, mean_p)
    lin = l_q - l_p
    c = 0.5 * (logdet_p - targets.logdet
               - np.einsum('ti,ti->t', targets.mean, l_q) + np.einsum('ti,ti->t', mean_p, l_p))
    if clip and not _all_above_floor(S, targets.floor):
        eigenvalues, vectors = np.linalg.eigh(S)
        low = eigenvalues < targets.floor[:, None]
        if np.any(low):
            eigenvalues = np.where(low, targets.floor[:, None], eigenvalues)
            clipped = symmetrize((vectors * eigenvalues[:, None, :]) @
                                 np.swapaxes(vectors, 1, 2))
            shift = ((clipped - S) @ mean_p[..., None])[..., 0]
            lin = lin + 2.0 * shift
            c = c - np.einsum('ti,ti->t', mean_p, shift)
            S = clipped
    if skip_first:
        S[0], lin[0], c[0] = 0.0, 0.0, 0.0
    return S, lin, c


@dataclass(frozen=True)
class ReferenceTerms:
    """The part of the reward that comes from ``alpha log q0`` (computed once per ``q0``)."""

    policy: LinearGaussianPolicy
    M: FloatArray
    """``alpha log q0`` as ``-z'Mz``, shape ``(T, n+m+1, n+m+1)`` (zero at step ``T``)."""
    precision: FloatArray
    """``Sigma_0^{-1}``, shape ``(T-1, m, m)``."""
    logdet: FloatArray
    """``log|Sigma_0|``, shape ``(T-1,)``."""


def reference_terms(reference: LinearGaussianPolicy, alpha: float,
                    n_state: int) -> ReferenceTerms:
    """
    ``alpha log q0(a|s)`` as a quadratic (math section 3).

    ``H = (alpha/2) Sigma_0^{-1}``, ``F = -(alpha/2) K0' Sigma_0^{-1}``,
    ``h = alpha Sigma_0^{-1} k0``, ``R += (alpha/2) K0' Sigma_0^{-1} K0``,
    ``r -= alpha K0' Sigma_0^{-1} k0``.
    """
    T = reference.horizon
    m = reference.K.shape[1]
    n = n_state
    precision0, logdet = precision_and_logdet(reference.cov, 'reference policy')
    K0, k0 = reference.K, reference.k
    PK = precision0 @ K0                                   # (T-1, m, n)
    Pk = np.einsum('tij,tj->ti', precision0, k0)           # (T-1, m)
    M = np.zeros((T, n + m + 1, n + m + 1))
    M[:-1, :n, :n] = 0.5 * alpha * np.swapaxes(K0, 1, 2) @ PK
    linear = -alpha * np.einsum('tji,tj->ti', K0, Pk)
    M[:-1, :n, -1] = M[:-1, -1, :n] = -0.5 * linear
    F = -0.5 * alpha * np.swapaxes(PK, 1, 2)               # (T-1, n, m)
    M[:-1, :n, n:-1] = F
    M[:-1, n:-1, :n] = np.swapaxes(F, 1, 2)
    M[:-1, n:-1, n:-1] = 0.5 * alpha * precision0
    M[:-1, n:-1, -1] = M[:-1, -1, n:-1] = -0.5 * alpha * Pk
    M[:-1, -1, -1] = alpha * (0.5 * (m * LOG_2PI + logdet)
                              + 0.5 * np.einsum('ti,ti->t', k0, Pk))
    return ReferenceTerms(reference, symmetrize(M), precision0, logdet)


def _all_above_floor(S: FloatArray, floor: FloatArray) -> bool:
    """Whether every ``S_t - floor_t I`` is positive definite (a cheap pre-test for eigh)."""
    try:
        np.linalg.cholesky(S - floor[:, None, None] * np.eye(S.shape[1]))
    except np.linalg.LinAlgError:
        return False
    return True


def build_reward(S: FloatArray, lin: FloatArray, c: FloatArray, keep: np.ndarray,
                 reference: ReferenceTerms, n_state: int) -> QuadraticReward:
    """
    The quadratic reward of ``theta = (S, l, c)`` plus ``alpha log q0`` (math section 3).

    :param S: shape ``(T, k, k)``; :param lin: shape ``(T, k)``; :param c: shape ``(T,)``.
    :param keep: the kept state dimensions, shape ``(k,)``.
    :param reference: :func:`reference_terms` of ``q0``.
    """
    M = reference.M.copy()
    T = M.shape[0]
    M[np.ix_(np.arange(T), keep, keep)] += S
    M[:, keep, -1] -= 0.5 * lin
    M[:, -1, keep] -= 0.5 * lin
    M[:, -1, -1] -= c
    if not np.all(np.isfinite(M)):
        raise ValueError('the reward is not finite')
    return QuadraticReward.trusted(M, n_state)


def msd_reward(targets: GaussianSequence, marginals: GaussianSequence,
               reference: LinearGaussianPolicy, *, alpha: float = 1.0,
               keep=None, clip: bool = True) -> QuadraticReward:
    """
    The MSD reward ``alpha log q0(a|s) + log q(s) - log p(s) - 1`` as a quadratic.

    :param targets: ``q_t``; :param marginals: ``p_t``; :param reference: ``q0``.
    :param keep: indices of the matched state dimensions (all when ``None``).
    :param clip: clip ``S_t`` as the solver does (the identity then no longer holds
        pointwise where clipping acted).
    """
    n = targets.dim
    keep = np.arange(n) if keep is None else np.asarray(keep)
    prepared = _prepare_targets(targets, keep, 0.0)
    S, lin, c = state_terms(prepared, marginals, clip=clip, skip_first=False)
    return build_reward(S, lin, c - 1.0, keep, reference_terms(reference, alpha, n), n)


def _relative_change(new: FloatArray, old: FloatArray) -> float:
    scale = np.linalg.norm(new)
    return float(np.linalg.norm(new - old) / scale) if scale > 0 else \
        float(np.linalg.norm(new - old) > 0)


def irl_msd(dynamics: LinearGaussianDynamics, initial_mean, initial_cov,
            targets: GaussianSequence, options: MsdOptions = MsdOptions(), *,
            warm_start: MsdState | None = None, true_reward: QuadraticReward | None = None,
            callback: Callable[[int, dict], None] | None = None) -> MsdResult:
    """
    Learn a reward whose soft-optimal policy matches ``targets`` (module docstring).

    :param dynamics: the system.
    :param initial_mean: ``m_1``, shape ``(n,)``; :param initial_cov: ``S_1``, ``(n, n)``.
    :param targets: ``q_t``, horizon ``T >= 2``, covariances positive definite on the
        matched dimensions.
    :param options: :class:`MsdOptions`.
    :param warm_start: continue from an earlier result's ``state``.
    :param true_reward: when known, every iterate is also scored on it (history).
    :param callback: called as ``callback(iteration, record)`` after each accepted
        iterate (progress reporting).
    :return: :class:`MsdResult`.
    :raises ValueError: on inconsistent shapes, non-finite or non-PD inputs.
    """
    n, m = dynamics.n_state, dynamics.n_action
    if not isinstance(targets, GaussianSequence):
        raise ValueError('targets: expected a GaussianSequence')
    T = targets.horizon
    if targets.dim != n:
        raise ValueError(f'targets have dimension {targets.dim}, the state has {n}')
    if T < 2:
        raise ValueError(f'horizon must be at least 2, got {T}')
    initial_mean = as_float_array(initial_mean, 'initial_mean', (n,))
    initial_cov = as_float_array(initial_cov, 'initial_cov', (n, n))
    if true_reward is not None and (true_reward.horizon != T or
                                    true_reward.n_state != n):
        raise ValueError(f'true reward has horizon {true_reward.horizon} and n='
                         f'{true_reward.n_state}; the targets have {T} and {n}')
    keep = np.arange(n // 2) if options.ignore_velocities else np.arange(n)
    prepared = _prepare_targets(targets, keep, options.clip_floor)
    alpha = float(options.alpha)
    acl = options.method == 'msd-acl'
    k_dim = keep.size

    if warm_start is not None:
        if warm_start.S.shape != (T, k_dim, k_dim) or warm_start.linear.shape != (T, k_dim) \
                or warm_start.reference.K.shape != (T - 1, m, n):
            raise ValueError('warm_start does not fit this problem (horizon, state size '
                             'or ignore_velocities changed)')
        S0, l0 = warm_start.S, warm_start.linear
        reference = warm_start.reference if acl else reference_policy(
            T, n, m, options.sigma0_sq)
        reference = reference_terms(reference, alpha, n)
        beta = float(np.clip(warm_start.step, options.min_step, 1.0))
    else:
        S0, l0 = np.zeros((T, k_dim, k_dim)), np.zeros((T, k_dim))
        reference = reference_terms(reference_policy(T, n, m, options.sigma0_sq), alpha, n)
        beta = 1.0 if acl else options.damping

    def evaluate(S, lin, c, ref: ReferenceTerms) -> _Evaluation:
        ev = _Evaluation(S, lin, ref)
        try:
            ev.reward = build_reward(S, lin, c, keep, ref, n)
            ev.policy = soft_backward_pass(dynamics, ev.reward, alpha).policy
            ev.marginals = state_marginals(dynamics, ev.policy, initial_mean, initial_cov)
            ev.state_mismatch, policy_kl = _objective_parts(prepared, ev.marginals,
                                                            ev.policy, ref)
            ev.objective = ev.state_mismatch + alpha * policy_kl
            ev.proposal = state_terms(prepared, ev.marginals)
        except (ValueError, np.linalg.LinAlgError, FloatingPointError) as error:
            ev.error = str(error)
            ev.objective = ev.state_mismatch = np.inf
        if not np.isfinite(ev.objective):
            ev.objective = ev.state_mismatch = np.inf
            ev.error = ev.error or 'non-finite objective'
        return ev

    history = {'objective': [], 'residual': [], 'step': [], 'state_mismatch': [],
               'fallback': []}
    if true_reward is not None:
        history['expected_true_reward'] = []
        history['expected_learned_reward'] = []

    def record(i: int, ev: _Evaluation, residual: float, step: float,
               fallback: bool = False) -> None:
        history['fallback'].append(bool(fallback))
        history['objective'].append(float(ev.objective))
        history['state_mismatch'].append(float(ev.state_mismatch))
        history['residual'].append(float(residual))
        history['step'].append(float(step))
        entry = {key: values[-1] for key, values in history.items()
                 if key not in ('expected_true_reward', 'expected_learned_reward',
                                'fallback')}
        if true_reward is not None:
            true_value, learned_value = _hard_controller_scores(
                dynamics, ev, true_reward, initial_mean, initial_cov)
            history['expected_true_reward'].append(true_value)
            history['expected_learned_reward'].append(learned_value)
            entry['expected_true_reward'] = true_value
        if callback is not None:
            callback(i, entry)

    zero_c = np.zeros(T)
    fallbacks = recorded_fallbacks = 0
    accepted_step = beta
    memory = {'G': [], 'R': []}
    current = evaluate(S0, l0, zero_c, reference)
    if current.error:
        raise ValueError(f'the initial reward cannot be evaluated: {current.error}')
    record(0, current, np.nan, 0.0)
    status = 'max_iterations'
    iterations = 0
    for iteration in range(1, options.max_iterations + 1):
        S_new, l_new, c_new = current.proposal
        if acl:
            residual = np.nan
            anchor_S, anchor_l, anchor_c = (np.zeros_like(S_new), np.zeros_like(l_new),
                                            np.zeros_like(c_new))
            ref = reference_terms(current.policy, alpha, n)
            reference_value = current.state_mismatch
        else:
            residual = max(_relative_change(S_new, current.S),
                           _relative_change(l_new, current.lin))
            if residual < options.tolerance:
                status = 'converged'
                break
            anchor_S, anchor_l, anchor_c = current.S, current.lin, zero_c
            ref = current.reference
            reference_value = current.objective
        if options.step == 'anderson':
            trial, step, restarted = _anderson_step(current, evaluate, c_new, ref, memory,
                                                    residual)
            fallbacks += restarted
            if trial.error:
                status = 'diverged'
                current = trial
                break
        elif options.step == 'literal':
            trial = evaluate(S_new, l_new, c_new, ref)
            step = 1.0
            if trial.error:
                status = 'diverged'
                current = trial
                break
        else:
            step = options.damping if options.step == 'fixed' else beta
            while True:
                trial = evaluate(anchor_S + step * (S_new - anchor_S),
                                 anchor_l + step * (l_new - anchor_l),
                                 anchor_c + step * (c_new - anchor_c), ref)
                if options.step == 'fixed':
                    break
                tolerance = 1e-13 * abs(reference_value)
                if trial.objective <= reference_value + tolerance:
                    beta = min(1.0, STEP_GROWTH * step)
                    break
                step *= 0.5
                if step < options.min_step:
                    trial = None
                    break
            if trial is None:
                # No step decreases J: where clipping acts, the clipped proposal need not
                # be a descent direction, and near the fixed point the decrease falls below
                # J's round-off.  Take a damped fixed-point step instead (flagged): the
                # largest of min(damping, last accepted step) / 2^k that reduces the
                # fixed-point residual, or the smallest one tried.
                fallbacks += 1
                step = min(options.damping, accepted_step)
                while True:
                    trial = evaluate(anchor_S + step * (S_new - anchor_S),
                                     anchor_l + step * (l_new - anchor_l), c_new, ref)
                    if acl or trial.error or step <= FALLBACK_MIN_STEP or \
                            _residual(trial) < residual:
                        break
                    step *= 0.5
            else:
                accepted_step = step
            if trial.error:
                status = 'diverged'
                current = trial
                break
        previous_mismatch = current.state_mismatch
        current = trial
        iterations = iteration
        record(iteration, current, residual, step, fallback=fallbacks > recorded_fallbacks)
        recorded_fallbacks = fallbacks
        if acl:
            decrease = previous_mismatch - current.state_mismatch
            if abs(decrease) <= options.tolerance * max(current.state_mismatch, 1e-300):
                status = 'converged'
                break

    if current.error:
        # keep the solver's last good answer out of reach: report what diverged
        return MsdResult(current.reward, *_embed(current.S, current.lin, keep, n),
                         current.policy, current.marginals, iterations, False, 'diverged',
                         history, None)
    S_full, l_full = _embed(current.S, current.lin, keep, n)
    state = MsdState(current.S, current.lin,
                     current.reference.policy, beta)
    return MsdResult(current.reward, S_full, l_full, current.policy, current.marginals,
                     iterations, status == 'converged', status, history, state)


def _anderson_step(current: '_Evaluation', evaluate, c_new, ref, memory: dict,
                   residual: float):
    """One safeguarded Anderson step on ``theta = (S, l)``; returns (trial, step, restarted)."""
    S_new, l_new, _ = current.proposal
    size = current.S.size
    theta = np.concatenate([current.S.ravel(), current.lin.ravel()])
    image = np.concatenate([S_new.ravel(), l_new.ravel()])
    difference = image - theta
    damped = theta + ANDERSON_MIXING * difference
    # weigh the blocks by their size, so that S and l count alike in the least squares
    weights = np.empty_like(theta)
    weights[:size] = 1.0 / max(np.linalg.norm(S_new), 1e-300)
    weights[size:] = 1.0 / max(np.linalg.norm(l_new), 1e-300)
    memory['G'].append(damped)
    memory['R'].append(ANDERSON_MIXING * difference * weights)
    if len(memory['G']) > ANDERSON_DEPTH + 1:
        memory['G'].pop(0)
        memory['R'].pop(0)
    candidate = damped
    if len(memory['G']) > 1:
        dR = np.diff(np.stack(memory['R'], axis=1), axis=1)
        dG = np.diff(np.stack(memory['G'], axis=1), axis=1)
        gamma = np.linalg.lstsq(dR, memory['R'][-1], rcond=None)[0]
        candidate = damped - dG @ gamma

    def unpack(vector):
        S = symmetrize(vector[:size].reshape(current.S.shape))
        return S, vector[size:].reshape(current.lin.shape)

    trial = evaluate(*unpack(candidate), c_new, ref)
    if trial.error or not _residual(trial) < 10.0 * residual:
        memory['G'].clear()
        memory['R'].clear()
        return evaluate(*unpack(damped), c_new, ref), ANDERSON_MIXING, True
    return trial, 1.0, False


def _residual(ev: _Evaluation) -> float:
    """Relative fixed-point residual of an evaluated iterate (inf if it failed)."""
    if ev.proposal is None:
        return np.inf
    return max(_relative_change(ev.proposal[0], ev.S), _relative_change(ev.proposal[1], ev.lin))


def _embed(S: FloatArray, lin: FloatArray, keep: np.ndarray,
           n: int) -> tuple[FloatArray, FloatArray]:
    T = S.shape[0]
    S_full = np.zeros((T, n, n))
    S_full[np.ix_(np.arange(T), keep, keep)] = S
    l_full = np.zeros((T, n))
    l_full[:, keep] = lin
    return S_full, l_full


def _objective_parts(targets: _Targets, marginals: GaussianSequence,
                     policy: LinearGaussianPolicy,
                     terms: 'ReferenceTerms') -> tuple[float, float]:
    """``(sum_t KL(p~_t || q~_t), sum_{t<T} E_p KL(pi_t || q0_t))`` in closed form."""
    keep = targets.keep
    k_dim = keep.size
    mean_p = marginals.mean[:, keep]
    cov_p = marginals.cov[:, keep][:, :, keep]
    diff = targets.mean - mean_p
    state_kl = 0.5 * (np.einsum('tij,tji->t', targets.precision, cov_p)
                      + np.einsum('ti,ti->t', (targets.precision @ diff[..., None])[..., 0],
                                  diff)
                      - k_dim + targets.logdet - np.linalg.slogdet(cov_p)[1])
    m = policy.K.shape[1]
    reference = terms.policy
    precision0 = terms.precision
    dK = policy.K - reference.K
    dmean = np.einsum('tij,tj->ti', dK, marginals.mean[:-1]) + policy.k - reference.k
    spread = dK @ marginals.cov[:-1] @ np.swapaxes(dK, 1, 2)
    policy_kl = 0.5 * (np.einsum('tij,tji->t', precision0, policy.cov + spread)
                       + np.einsum('ti,ti->t', (precision0 @ dmean[..., None])[..., 0],
                                   dmean) - m
                       + terms.logdet - np.linalg.slogdet(policy.cov)[1])
    return float(state_kl.sum()), float(policy_kl.sum())


def _hard_controller_scores(dynamics, ev: _Evaluation, true_reward: QuadraticReward,
                            initial_mean, initial_cov) -> tuple[float, float]:
    """Expected true and learned return of the hard controller of ``ev.reward``."""
    if ev.policy is None:
        return float('nan'), float('nan')
    hard = ev.policy.deterministic()
    marginals = state_marginals(dynamics, hard, initial_mean, initial_cov)
    return (float(expected_rewards(true_reward, marginals, hard).sum()),
            float(expected_rewards(ev.reward, marginals, hard).sum()))
