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
The compiled state-terms kernel against numpy formulas (``docs/math.md`` sections 3-4).

The backward and forward kernels are tested through :mod:`irl_msd_ros.core.lqg` against
closed-form truths (``test_core_lqg.py``: the DARE, the stationary Lyapunov solution,
Monte Carlo).  Here the clipping: ``S_t = 1/2 (Sigma_q~^{-1} - Sigma_p~^{-1})`` where
nothing is clipped, the smooth clip ``f(e) = eps exp(e / eps - 1)`` on the whitened
eigenvalues below ``eps``, the hard floor on the eigenvalues of ``S`` itself, and the
log-determinants and traces.  The policy KL kernel: ``E_p KL(pi || q0)`` against a
Monte Carlo average of the closed-form KL.
"""

from irl_msd_ros.core import kernels
import numpy as np
import pytest


def random_spd(rng, k, scale=1.0):
    a = rng.standard_normal((k, k))
    return scale * (a @ a.T + k * np.eye(k))


def inputs(rng, T=6, k=3, n=4, shrink=None):
    """Targets q, model covariances p and a (k, n) matching matrix."""
    D = rng.standard_normal((k, n))
    cov_q = np.array([random_spd(rng, k) for _ in range(T)])
    # Sigma_p chosen in matched coordinates: Sigma_p = D^+ Sigma_p~ D^+' + null-space part
    pinv = np.linalg.pinv(D)
    null = np.eye(n) - pinv @ D
    cov_p_matched = np.array([c * (shrink if shrink is not None else 2.0) for c in cov_q])
    if shrink is None:
        cov_p_matched = np.array([random_spd(rng, k, 3.0) for _ in range(T)])
    cov_p = np.array([pinv @ c @ pinv.T + null @ null.T for c in cov_p_matched])
    chol = np.linalg.cholesky(cov_q)
    return D, cov_q, cov_p_matched, cov_p, chol, np.linalg.inv(chol)


def run(D, cov_p, chol, inv_chol, *, eps=1e-3, floors=None, mode=kernels.SMOOTH,
        influenced=None):
    T, k = chol.shape[0], D.shape[0]
    floors = np.zeros(T) if floors is None else floors
    influenced = np.ones((T, k)) if influenced is None else influenced
    return kernels.covariance_state_terms(cov_p, np.ascontiguousarray(D), chol, inv_chol,
                                          eps, floors, mode, influenced)


def smooth_clip_reference(cov_q, cov_p, eps):
    """numpy: whiten with L_q, clip the eigenvalues, unwhiten."""
    out = []
    for q, p in zip(cov_q, cov_p):
        L = np.linalg.cholesky(q)
        white = 0.5 * (np.eye(len(q)) - L.T @ np.linalg.inv(p) @ L)
        e, V = np.linalg.eigh(white)
        f = np.where(e >= eps, e, eps * np.exp(np.minimum(e / eps - 1.0, 0.0)))
        inv_L = np.linalg.inv(L)
        out.append(inv_L.T @ (V * f) @ V.T @ inv_L)
    return np.array(out)


def test_unclipped_terms_are_the_half_precision_difference():
    rng = np.random.default_rng(0)
    # Sigma_p~ = 2 Sigma_q~: S = 1/4 Sigma_q~^{-1} > 0, whitened eigenvalues 1/4 >> eps
    D, cov_q, cov_pm, cov_p, chol, inv_chol = inputs(rng, shrink=2.0)
    S, logdet, trace, clipped, bad = run(D, cov_p, chol, inv_chol)
    assert bad == -1 and not clipped.any()
    want = 0.5 * (np.linalg.inv(cov_q) - np.linalg.inv(cov_pm))
    np.testing.assert_allclose(S, want, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(logdet, np.linalg.slogdet(cov_pm)[1], rtol=1e-12)
    np.testing.assert_allclose(trace, np.einsum('tij,tji->t', np.linalg.inv(cov_q), cov_pm),
                               rtol=1e-12)


@pytest.mark.parametrize('eps', [1e-3, 0.05])
def test_smooth_clip_matches_the_whitened_formula(eps):
    rng = np.random.default_rng(1)
    D, cov_q, cov_pm, cov_p, chol, inv_chol = inputs(rng)   # mixed signs: clipping acts
    S, _, _, clipped, bad = run(D, cov_p, chol, inv_chol, eps=eps)
    assert bad == -1 and clipped.any()
    np.testing.assert_allclose(S, smooth_clip_reference(cov_q, cov_pm, eps), rtol=1e-8,
                               atol=1e-12)
    # positive semi-definite (a far negative e maps to eps exp(e / eps - 1), which
    # underflows to 0)
    for s, L in zip(S, chol):
        values = np.linalg.eigvalsh(L.T @ s @ L)
        assert values.min() >= -1e-12 * values.max()


def test_smooth_clip_is_continuously_differentiable_at_eps():
    eps = 1e-3
    f = (lambda e: e if e >= eps else eps * np.exp(e / eps - 1.0))
    h = 1e-9
    assert f(eps - h) == pytest.approx(eps - h, abs=1e-14)
    slope_below = (f(eps) - f(eps - h)) / h
    assert slope_below == pytest.approx(1.0, abs=1e-5)


def test_hard_clip_floors_the_eigenvalues_of_s():
    rng = np.random.default_rng(2)
    D, cov_q, cov_pm, cov_p, chol, inv_chol = inputs(rng)
    floors = np.full(len(cov_q), 0.01)
    S, _, _, clipped, bad = run(D, cov_p, chol, inv_chol, floors=floors, mode=kernels.HARD)
    assert bad == -1 and clipped.any()
    for s, q, p in zip(S, cov_q, cov_pm):
        raw = 0.5 * (np.linalg.inv(q) - np.linalg.inv(p))
        e, V = np.linalg.eigh(raw)
        np.testing.assert_allclose(s, (V * np.maximum(e, 0.01)) @ V.T, rtol=1e-8,
                                   atol=1e-12)


def test_blocks_between_uninfluenced_coordinates_are_dropped():
    rng = np.random.default_rng(3)
    D, cov_q, cov_pm, cov_p, chol, inv_chol = inputs(rng, shrink=2.0)
    influenced = np.ones((len(cov_q), 3))
    influenced[0] = 0.0          # a step no action reaches: skipped
    influenced[1, 2] = 0.0       # one coordinate: only its own block goes
    S, *_ = run(D, cov_p, chol, inv_chol, influenced=influenced)
    full, *_ = run(D, cov_p, chol, inv_chol)
    assert np.all(S[0] == 0)
    assert S[1, 2, 2] == 0 and S[1, 0, 2] == full[1, 0, 2]
    np.testing.assert_array_equal(S[2:], full[2:])


def test_reports_the_first_step_without_a_positive_definite_model_covariance():
    rng = np.random.default_rng(4)
    D, cov_q, cov_pm, cov_p, chol, inv_chol = inputs(rng, shrink=2.0)
    cov_p = cov_p.copy()
    cov_p[3] = -np.eye(cov_p.shape[1])
    assert run(D, cov_p, chol, inv_chol)[4] == 3


def _eigen(M):
    k = M.shape[0]
    values, vectors, off = np.empty(k), np.empty((k, k)), np.empty(k)
    kept = M.copy()
    kernels._symmetric_eigen(M, k, values, vectors, off)
    np.testing.assert_array_equal(M, kept)                    # the input is not touched
    return values, vectors


def symmetric_cases(rng, k):
    X = rng.standard_normal((k, k))
    Q = np.linalg.qr(X)[0]
    spread = (Q * np.logspace(-12, 3, k)) @ Q.T               # 15 decades
    repeated = (Q * np.r_[np.ones(k - k // 2), -np.ones(k // 2)]) @ Q.T
    clustered = (Q * (1.0 + 1e-15 * np.arange(k))) @ Q.T        # eigenvalues 1 ulp apart
    zero_row = X + X.T
    zero_row[k // 2, :] = zero_row[:, k // 2] = 0.0            # tridiagonalisation skips it
    tridiagonal = np.diag(np.full(k, 2.0)) - np.eye(k, k=1) - np.eye(k, k=-1)
    return {'random': X + X.T, 'spread': 0.5 * (spread + spread.T),
            'repeated': 0.5 * (repeated + repeated.T), 'diagonal': np.diag(np.arange(k) - 1.0),
            'zero': np.zeros((k, k)), 'tiny': 1e-300 * (X + X.T), 'huge': 1e300 * (X + X.T),
            'clustered': 0.5 * (clustered + clustered.T), 'zero row': zero_row,
            'tridiagonal': tridiagonal}


@pytest.mark.parametrize('k', [1, 2, 3, 4, 5, 6, 7, 8, 11, 14, 21])
def test_symmetric_eigen_is_an_orthonormal_decomposition(k):
    """Tridiagonal QL at every size (1 to an arm's full state, 14, and beyond): vs eigvalsh."""
    rng = np.random.default_rng(k)
    for name, M in symmetric_cases(rng, k).items():
        values, V = _eigen(M)
        scale = max(np.abs(M).max(), 1e-300)
        np.testing.assert_allclose(V.T @ V, np.eye(k), atol=1e-14, err_msg=name)
        np.testing.assert_allclose((V * values) @ V.T, M, atol=1e-14 * scale, err_msg=name)
        np.testing.assert_allclose(np.sort(values), np.linalg.eigvalsh(M),
                                   atol=1e-14 * scale, err_msg=name)


def test_symmetric_eigen_of_graded_matrices_is_finite_and_accurate():
    """Tiny leading entries beside a unit one: deflation reads the norm, not the rows so far."""
    for M in (np.array([[1e-300, 1e-310], [1e-310, 1.0]]),
              np.diag([1e-300, 1e-200, 1e-100, 1.0]) + 1e-305 * (np.eye(4, k=1) + np.eye(4, k=-1)),
              np.array([[1e-20, 1e-25, 0.0], [1e-25, 1e-10, 1e-12], [0.0, 1e-12, 1.0]])):
        values, V = _eigen(M)
        k = len(M)
        assert np.isfinite(values).all() and np.isfinite(V).all()
        np.testing.assert_allclose(V.T @ V, np.eye(k), atol=1e-14)
        np.testing.assert_allclose((V * values) @ V.T, M, atol=1e-14)
        np.testing.assert_allclose(np.sort(values), np.linalg.eigvalsh(M), atol=1e-14)


def _structured_symmetric(rng, family: int, k: int):
    Q = np.linalg.qr(rng.standard_normal((k, k)))[0]
    X = rng.standard_normal((k, k))
    if family == 0:                                             # graded eigenvalues
        return (Q * np.logspace(-rng.uniform(0, 300), 0, k) * rng.choice([-1, 1], k)) @ Q.T
    if family == 1:                                             # low rank
        v = np.zeros(k)
        v[:rng.integers(0, k + 1)] = 1.0
        return (Q * v * rng.standard_normal(k)) @ Q.T
    if family == 2:                                             # clustered
        return (Q * (1.0 + 1e-14 * rng.standard_normal(k))) @ Q.T
    if family == 3:                                             # graded entries
        d = np.logspace(-rng.uniform(0, 150), 0, k)
        return d[:, None] * (X + X.T) * d[None, :]
    return (X + X.T) * 10.0 ** rng.uniform(-300, 300)           # any scale


def test_symmetric_eigen_on_random_structured_matrices():
    """1000 matrices of sizes 1-15 in five families: within 1e-13 of their largest entry."""
    rng = np.random.default_rng(12)
    for trial in range(1000):
        k = int(rng.integers(1, 16))
        M = _structured_symmetric(rng, trial % 5, k)
        M = 0.5 * (M + M.T)
        values, V = _eigen(M)
        scale = max(np.abs(M).max(), 1e-300)
        assert np.isfinite(values).all() and np.isfinite(V).all(), (trial, k)
        assert np.abs(V.T @ V - np.eye(k)).max() < 1e-13, (trial, k)
        assert np.abs((V * values) @ V.T - M).max() < 1e-13 * scale, (trial, k)
        assert np.abs(np.sort(values) - np.linalg.eigvalsh(M)).max() < 1e-13 * scale, (trial, k)


@pytest.mark.parametrize('bad', [np.nan, np.inf])
def test_symmetric_eigen_of_non_finite_input_is_nan_not_a_hang(bad):
    M = np.eye(4)
    M[1, 2] = M[2, 1] = bad
    values, V = _eigen(M)
    assert np.isnan(values).all() and np.isnan(V).all()


@pytest.mark.parametrize('k', [3, 7, 14])
def test_smooth_and_hard_clips_agree_with_numpy(k):
    rng = np.random.default_rng(10 + k)
    D, cov_q, cov_pm, cov_p, chol, inv_chol = inputs(rng, k=k, n=k + 2)
    S, _, _, clipped, bad = run(D, cov_p, chol, inv_chol, eps=0.05)
    assert bad == -1 and clipped.any()
    np.testing.assert_allclose(S, smooth_clip_reference(cov_q, cov_pm, 0.05), rtol=1e-8,
                               atol=1e-12)
    floors = np.full(len(cov_q), 0.01)
    S, _, _, clipped, bad = run(D, cov_p, chol, inv_chol, floors=floors, mode=kernels.HARD)
    assert bad == -1 and clipped.any()
    for s, q, p in zip(S, cov_q, cov_pm):
        e, V = np.linalg.eigh(0.5 * (np.linalg.inv(q) - np.linalg.inv(p)))
        np.testing.assert_allclose(s, (V * np.maximum(e, 0.01)) @ V.T, rtol=1e-8,
                                   atol=1e-12)


def test_psd_projection_floors_negative_eigenvalues_and_keeps_the_rest():
    rng = np.random.default_rng(5)
    positive = np.array([random_spd(rng, 3) for _ in range(4)])
    indefinite = positive - 8.0 * np.eye(3)
    S = np.concatenate([positive, indefinite])
    out = kernels.psd_projection(S, 1e-12)
    np.testing.assert_array_equal(out[:4], positive)          # no eigendecomposition
    for got, raw in zip(out[4:], indefinite):
        e, V = np.linalg.eigh(raw)
        np.testing.assert_allclose(got, (V * np.maximum(e, 0.0)) @ V.T, atol=1e-12)
    singular = np.zeros((1, 3, 3))
    singular[0, 0, 0] = 2.0                                   # PSD, not PD: kept
    np.testing.assert_allclose(kernels.psd_projection(singular, 1e-12), singular)


def test_solves_use_the_specialisations_warm_up_compiled():
    """A second process that ran warm_up() loads everything it needs: nothing compiles."""
    from irl_msd_ros.core.expert import make_expert
    from irl_msd_ros.core.inference import solve
    from irl_msd_ros.core.options import SolverConfig
    from irl_msd_ros.core.task import DEFAULT_TASK
    kernels.warm_up()
    compiled = [kernels._riccati, kernels._propagate, kernels._covariance_state_terms,
                kernels._psd_projection,
                kernels._expected_policy_kl]
    before = [len(kernel.signatures) for kernel in compiled]
    targets = make_expert(DEFAULT_TASK).marginals
    for method in ('msd-reg', 'msd-acl', 'maxcausalent'):
        for matching in ('task', 'full'):
            solve(DEFAULT_TASK, targets, SolverConfig(method=method, matching=matching,
                                                      max_iterations=5))
    assert [len(kernel.signatures) for kernel in compiled] == before


def random_policy(rng, T=5, m=2, n=4):
    """Gains, offsets and the Cholesky factors of ``Q_aa`` of a soft policy."""
    K = rng.standard_normal((T - 1, m, n))
    k = rng.standard_normal((T - 1, m))
    chol = np.linalg.cholesky(np.array([random_spd(rng, m) for _ in range(T - 1)]))
    return K, k, chol


def test_expected_policy_kl_against_monte_carlo():
    rng = np.random.default_rng(5)
    T, m, n = 4, 2, 3
    K, k, chol = random_policy(rng, T, m, n)
    K0, k0, chol0 = random_policy(rng, T, m, n)
    cov_pi = np.linalg.inv(chol @ np.swapaxes(chol, 1, 2))
    cov0 = np.linalg.inv(chol0 @ np.swapaxes(chol0, 1, 2))
    mean = rng.standard_normal((T, n))
    cov = np.array([random_spd(rng, n, 0.2) for _ in range(T)])
    logdet_pi, logdet0 = np.linalg.slogdet(cov_pi)[1], np.linalg.slogdet(cov0)[1]
    kl = kernels.expected_policy_kl(K, k, cov_pi, logdet_pi, K0, k0, np.linalg.inv(cov0),
                                    logdet0, mean, cov)
    for t in range(T - 1):
        states = rng.multivariate_normal(mean[t], cov[t], size=200_000)
        # KL of two Gaussians with the same covariances at every state: only the mean moves
        d = states @ (K[t] - K0[t]).T + k[t] - k0[t]
        p0 = np.linalg.inv(cov0[t])
        per_state = 0.5 * (np.trace(p0 @ cov_pi[t]) - m + logdet0[t] - logdet_pi[t]
                           + np.einsum('si,ij,sj->s', d, p0, d))
        error = 4 * per_state.std() / np.sqrt(len(states))
        assert abs(kl[t] - per_state.mean()) < error


def test_noise_floor_lift_raises_eigenvalues_below_one_and_leaves_the_rest_at_zero():
    rng = np.random.default_rng(8)
    above = np.array([np.eye(4) + random_spd(rng, 4) for _ in range(3)])
    below = np.array([0.3 * random_spd(rng, 4) for _ in range(3)])   # some eigenvalues < 1
    Q = np.linalg.qr(rng.standard_normal((4, 4)))[0]
    boundary = (Q * np.array([1.0, 1.0, 2.0, 5.0])) @ Q.T              # exactly 1 twice
    W = np.concatenate([above, below, 0.5 * (boundary + boundary.T)[None]])
    lift = kernels.noise_floor_lift(W)
    np.testing.assert_array_equal(lift[:3], 0.0)                       # no eigendecomposition
    for got, w in zip(lift[3:], W[3:]):
        values, V = np.linalg.eigh(w)
        np.testing.assert_allclose(got, (V * np.maximum(1.0 - values, 0.0)) @ V.T, atol=1e-14)
        assert np.linalg.eigvalsh(w + got).min() >= 1.0 - 1e-12
