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
Containers of the numerical core: dynamics, Gaussians, policies, rewards.

Conventions (``docs/math.md`` section 1): steps are ``t = 1..T`` and are stored at
array index ``t - 1``; states ``s`` have ``n`` entries ordered [positions; velocities],
actions ``a`` have ``m`` entries; there is no action at the last step, so per-action
arrays have ``T - 1`` entries.  Every container validates its shapes and finiteness in
``__post_init__`` and raises ``ValueError`` naming the problem.
"""

from dataclasses import dataclass
import functools
import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def as_float_array(value, name: str, shape: tuple) -> FloatArray:
    """
    Convert ``value`` to a finite float64 array of the given shape.

    :param value: array-like input.
    :param name: name used in error messages.
    :param shape: expected shape; ``None`` entries match any size.
    :return: a read-only float64 array.
    :raises ValueError: on a wrong shape or a non-finite entry.
    """
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f'{name}: not a numeric array ({error})') from None
    if array.ndim != len(shape) or any(
            want is not None and got != want for got, want in zip(array.shape, shape)):
        want = tuple('*' if s is None else s for s in shape)
        raise ValueError(f'{name}: expected shape {want}, got {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{name}: contains NaN or Inf')
    array.setflags(write=False)
    return array


def positive_number(value, name: str) -> float:
    """
    Return ``value`` as a float when it is a finite positive number (not a bool).

    :raises ValueError: ``'<name>: expected a positive number, got <value>'`` otherwise.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value <= 0:
        raise ValueError(f'{name}: expected a positive number, got {value!r}')
    return float(value)


def symmetrize(matrices: FloatArray) -> FloatArray:
    """Return ``(X + X') / 2`` over the last two axes."""
    return 0.5 * (matrices + np.swapaxes(matrices, -1, -2))


def check_positive_definite(matrices: FloatArray, name: str) -> None:
    """
    Raise ``ValueError`` unless every matrix in the stack is symmetric positive definite.

    :param matrices: shape ``(..., k, k)``.
    :param name: name used in the error message.
    :raises ValueError: naming the first offending index.
    """
    stack = matrices.reshape((-1,) + matrices.shape[-2:])
    scale = np.maximum(np.abs(stack).max(axis=(1, 2)), 1e-300)
    asym = np.abs(stack - np.swapaxes(stack, 1, 2)).max(axis=(1, 2)) / scale
    bad = np.flatnonzero(asym > 1e-8)
    if bad.size:
        raise ValueError(f'{name}: matrix {int(bad[0])} is not symmetric')
    eigenvalues = np.linalg.eigvalsh(symmetrize(stack))
    bad = np.flatnonzero(eigenvalues[:, 0] <= 0.0)
    if bad.size:
        raise ValueError(
            f'{name}: matrix {int(bad[0])} is not positive definite '
            f'(smallest eigenvalue {eigenvalues[bad[0], 0]:.3g})')


def precision_and_logdet(cov: FloatArray, name: str) -> tuple[FloatArray, FloatArray]:
    """
    Inverses and log-determinants of a stack of covariances.

    :param cov: shape ``(..., k, k)``, symmetric positive definite.
    :param name: used in the error message.
    :return: ``(cov^{-1}`` symmetrised, ``log|cov|)``.
    :raises ValueError: when a covariance is not positive definite.
    """
    try:
        chol = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        raise ValueError(f'{name}: a covariance is not positive definite') from None
    logdet = 2.0 * np.log(np.einsum('...ii->...i', chol)).sum(axis=-1)
    return symmetrize(np.linalg.inv(cov)), logdet


def _unchecked(cls, **fields):
    """Build a frozen dataclass without running its validating ``__post_init__``."""
    instance = object.__new__(cls)
    for name, value in fields.items():
        object.__setattr__(instance, name, value)
    return instance


@dataclass(frozen=True)
class LinearGaussianDynamics:
    """Time-invariant dynamics ``s' = A s + B a + b + eps``, ``eps ~ N(0, noise)``."""

    A: FloatArray
    """State transition, shape ``(n, n)``."""
    B: FloatArray
    """Control matrix, shape ``(n, m)``."""
    b: FloatArray
    """Drift, shape ``(n,)``."""
    noise: FloatArray
    """Covariance ``Sigma_dyn`` of the per-step noise, shape ``(n, n)``, PSD."""
    dt: float | None = None
    """Seconds per step when the model samples a continuous-time system (``None``: not
    known).  Only the rules that read the demonstrations in time use it
    (:func:`irl_msd_ros.core.extraction.reading_stride`)."""

    def __post_init__(self):
        A = as_float_array(self.A, 'A', (None, None))
        n = A.shape[0]
        if A.shape != (n, n):
            raise ValueError(f'A: expected a square matrix, got {A.shape}')
        B = as_float_array(self.B, 'B', (n, None))
        b = as_float_array(self.b, 'b', (n,))
        noise = as_float_array(self.noise, 'noise', (n, n))
        if np.linalg.eigvalsh(symmetrize(noise))[0] < -1e-12 * max(1.0, np.abs(noise).max()):
            raise ValueError('noise: covariance is not positive semi-definite')
        if self.dt is not None:
            object.__setattr__(self, 'dt', positive_number(self.dt, 'dt'))
        for key, value in (('A', A), ('B', B), ('b', b), ('noise', noise)):
            object.__setattr__(self, key, value)

    @property
    def n_state(self) -> int:
        """State dimension ``n``."""
        return self.A.shape[0]

    @property
    def n_action(self) -> int:
        """Return the action dimension ``m``."""
        return self.B.shape[1]

    @functools.cached_property
    def action_noise(self) -> float:
        """
        Return the per-step noise in action units: the mean diagonal of ``B^+ Sigma_dyn B^+'``.

        The variance of the actions that would spread the actuated coordinates as the
        noise does (for the double integrator ``velocity_variance / dt^2``, averaged over
        the joints; 100 on the built-in task).  It scales with the square of the units of
        the state and with the sampling rate as a reference policy's variance must for the
        answer not to depend on either (docs/math.md section 3).  0 without noise on the
        actuated coordinates.
        """
        B_pinv = np.linalg.pinv(self.B)
        return float(np.mean(np.einsum('ij,jk,ik->i', B_pinv, symmetrize(self.noise), B_pinv)))

    @functools.cached_property
    def noise_factor(self) -> tuple[FloatArray, FloatArray] | None:
        """
        ``(R, R^+)`` with ``noise = R R'`` on the noise's support, or ``None`` without noise.

        ``R`` is ``(n, r)``, ``r`` the number of eigenvalues above ``1e-12`` of the largest;
        computed once per dynamics (read-only, like the dynamics' arrays).
        """
        values, vectors = np.linalg.eigh(symmetrize(self.noise))
        active = values > 1e-12 * max(values.max(), 1e-300)
        if not np.any(active):
            return None
        root = vectors[:, active] * np.sqrt(values[active])
        inverse = np.linalg.pinv(root)
        root.setflags(write=False)
        inverse.setflags(write=False)
        return root, inverse


@dataclass(frozen=True)
class GaussianSequence:
    """Per-step Gaussians ``N(mean[t-1], cov[t-1])`` for ``t = 1..T``."""

    mean: FloatArray
    """Means, shape ``(T, n)``."""
    cov: FloatArray
    """Covariances, shape ``(T, n, n)``, symmetric PSD."""
    samples: int | None = None
    """How many demonstrations the statistics were estimated from; ``None`` for statistics
    without sampling noise (an expert's or a model's own marginals).  The critical steps of
    the covariance support weigh the spread's differences against this noise."""

    def __post_init__(self):
        mean = as_float_array(self.mean, 'mean', (None, None))
        cov = as_float_array(self.cov, 'cov', mean.shape + (mean.shape[1],))
        object.__setattr__(self, 'mean', mean)
        object.__setattr__(self, 'cov', cov)
        if self.samples is not None:
            if isinstance(self.samples, bool) or \
                    not isinstance(self.samples, (int, np.integer)) or self.samples < 1:
                raise ValueError(
                    f'samples: expected a count >= 1 or None, got {self.samples!r}')
            object.__setattr__(self, 'samples', int(self.samples))

    @classmethod
    def trusted(cls, mean: FloatArray, cov: FloatArray,
                samples: int | None = None) -> 'GaussianSequence':
        """Wrap arrays the core computed itself (consistent shapes), skipping validation."""
        return _unchecked(cls, mean=mean, cov=cov, samples=samples)

    @property
    def horizon(self) -> int:
        """Return the number of steps ``T``."""
        return self.mean.shape[0]

    @property
    def dim(self) -> int:
        """Dimension of each Gaussian."""
        return self.mean.shape[1]

    def marginal(self, keep: NDArray[np.intp]) -> 'GaussianSequence':
        """Marginals over the dimensions ``keep``."""
        keep = np.asarray(keep)
        return GaussianSequence(self.mean[:, keep], self.cov[:, keep][:, :, keep],
                                self.samples)

    def project(self, D: FloatArray) -> 'GaussianSequence':
        """Return the distributions of ``D s``, ``D`` of shape ``(k, n)`` (thesis eq. 4.8)."""
        return GaussianSequence(self.mean @ D.T, symmetrize(D @ self.cov @ D.T), self.samples)


@dataclass(frozen=True)
class LinearGaussianPolicy:
    """Time-varying policy ``pi_t(a|s) = N(K_t s + k_t, cov_t)`` for ``t = 1..T-1``."""

    K: FloatArray
    """Feedback gains, shape ``(T-1, m, n)``."""
    k: FloatArray
    """Feed-forward terms, shape ``(T-1, m)``."""
    cov: FloatArray
    """Action noise, shape ``(T-1, m, m)``; zeros for a deterministic controller."""

    def __post_init__(self):
        K = as_float_array(self.K, 'K', (None, None, None))
        k = as_float_array(self.k, 'k', K.shape[:2])
        cov = as_float_array(self.cov, 'policy cov', K.shape[:2] + (K.shape[1],))
        for key, value in (('K', K), ('k', k), ('cov', cov)):
            object.__setattr__(self, key, value)

    @classmethod
    def trusted(cls, K: FloatArray, k: FloatArray, cov: FloatArray) -> 'LinearGaussianPolicy':
        """Wrap arrays the core computed itself (consistent shapes), skipping validation."""
        return _unchecked(cls, K=K, k=k, cov=cov)

    @property
    def horizon(self) -> int:
        """Return the number of state steps ``T`` the policy is defined for."""
        return self.K.shape[0] + 1

    def deterministic(self) -> 'LinearGaussianPolicy':
        """Return the same gains without action noise (the hard controller)."""
        return LinearGaussianPolicy(self.K, self.k, np.zeros_like(self.cov))


@dataclass(frozen=True)
class QuadraticReward:
    """
    Time-varying quadratic reward ``r_t(s, a) = -z' M_t z`` with ``z = [s; a; 1]``.

    In the thesis' terms (``docs/math.md`` section 1)
    ``M_t = [[R, F, -r/2], [F', H, -h/2], [-r'/2, -h'/2, -c]]``, i.e.
    ``r_t = -s'Rs - 2 s'Fa - a'Ha + s'r + a'h + c``.  The last step has no action: the
    action rows and columns of ``M_T`` are zero.
    """

    M: FloatArray
    """Symmetric block matrices, shape ``(T, n + m + 1, n + m + 1)``."""
    n_state: int
    """State dimension ``n`` (the split of ``z``)."""

    def __post_init__(self):
        M = as_float_array(self.M, 'reward M', (None, None, None))
        n = int(self.n_state)
        size = M.shape[1]
        if M.shape[2] != size or size < n + 2 or n < 1:
            raise ValueError(f'reward M: shape {M.shape} does not fit n_state={n}')
        if M.shape[0] < 2:
            raise ValueError(f'reward M: horizon must be at least 2, got {M.shape[0]}')
        scale = max(1.0, float(np.abs(M).max()))
        if np.abs(M - np.swapaxes(M, 1, 2)).max() > 1e-9 * scale:
            raise ValueError('reward M: matrices are not symmetric')
        if np.any(M[-1, n:-1, :] != 0.0) or np.any(M[-1, :, n:-1] != 0.0):
            raise ValueError('reward M: the last step must not have action terms')
        object.__setattr__(self, 'M', M)
        object.__setattr__(self, 'n_state', n)

    @classmethod
    def trusted(cls, M: FloatArray, n_state: int) -> 'QuadraticReward':
        """Wrap ``M`` built by the core itself (already symmetric), skipping validation."""
        return _unchecked(cls, M=M, n_state=n_state)

    @classmethod
    def from_terms(cls, R, r, H, F=None, h=None, c=None) -> 'QuadraticReward':
        """
        Build from the thesis' terms.

        :param R: state cost, shape ``(T, n, n)``.
        :param r: linear state term, shape ``(T, n)``.
        :param H: action cost, shape ``(T-1, m, m)``.
        :param F: state-action cross term, shape ``(T-1, n, m)``; zeros when omitted.
        :param h: linear action term, shape ``(T-1, m)``; zeros when omitted.
        :param c: constant, shape ``(T,)``; zeros when omitted.
        :return: the reward.
        """
        R = as_float_array(R, 'R', (None, None, None))
        T, n = R.shape[:2]
        r = as_float_array(r, 'r', (T, n))
        H = as_float_array(H, 'H', (T - 1, None, None))
        m = H.shape[1]
        F = np.zeros((T - 1, n, m)) if F is None else as_float_array(F, 'F', (T - 1, n, m))
        h = np.zeros((T - 1, m)) if h is None else as_float_array(h, 'h', (T - 1, m))
        c = np.zeros(T) if c is None else as_float_array(c, 'c', (T,))
        M = np.zeros((T, n + m + 1, n + m + 1))
        M[:, :n, :n] = R
        M[:-1, :n, n:-1] = F
        M[:-1, n:-1, :n] = np.swapaxes(F, 1, 2)
        M[:-1, n:-1, n:-1] = H
        M[:, :n, -1] = M[:, -1, :n] = -0.5 * r
        M[:-1, n:-1, -1] = M[:-1, -1, n:-1] = -0.5 * h
        M[:, -1, -1] = -c
        return cls(symmetrize(M), n)

    @property
    def horizon(self) -> int:
        """Return the number of steps ``T``."""
        return self.M.shape[0]

    @property
    def n_action(self) -> int:
        """Return the action dimension ``m``."""
        return self.M.shape[1] - self.n_state - 1

    @property
    def R(self) -> FloatArray:
        """State cost, shape ``(T, n, n)``."""
        return self.M[:, :self.n_state, :self.n_state]

    @property
    def r(self) -> FloatArray:
        """Linear state term, shape ``(T, n)``."""
        return -2.0 * self.M[:, :self.n_state, -1]

    @property
    def F(self) -> FloatArray:
        """Cross term, shape ``(T-1, n, m)``."""
        return self.M[:-1, :self.n_state, self.n_state:-1]

    @property
    def H(self) -> FloatArray:
        """Return the action cost, shape ``(T-1, m, m)``."""
        return self.M[:-1, self.n_state:-1, self.n_state:-1]

    @property
    def h(self) -> FloatArray:
        """Linear action term, shape ``(T-1, m)``."""
        return -2.0 * self.M[:-1, self.n_state:-1, -1]

    @property
    def c(self) -> FloatArray:
        """Constant, shape ``(T,)``."""
        return -self.M[:, -1, -1]

    def evaluate(self, states: FloatArray, actions: FloatArray) -> FloatArray:
        """
        Evaluate the reward pointwise.

        :param states: shape ``(N, T, n)``.
        :param actions: shape ``(N, T-1, m)``.
        :return: rewards, shape ``(N, T)`` (the last step has no action term).
        """
        N = states.shape[0]
        actions = np.concatenate([actions, np.zeros((N, 1, self.n_action))], axis=1)
        z = np.concatenate([states, actions, np.ones(states.shape[:2] + (1,))], axis=2)
        return -np.einsum('nti,tij,ntj->nt', z, self.M, z)
