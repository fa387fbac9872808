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
The demonstrator's task: a double-integrator arm and a sparse via-point reward.

A task file (YAML, or JSON) has the keys below; ``DEFAULT_TASK`` is the thesis task of
``docs/math.md`` section 12 (also shipped as ``irl_msd_ros/tasks/default.yaml``)::

    joints: 3                    # N_a
    dt: 0.1                      # seconds per step
    horizon: 50                  # T = number of states; steps are numbered 1..T
    action_cost: 0.01            # scalar or list of N_a (diagonal of H)
    position_variance: 0.05      # dynamics noise per step, scalar or list of N_a
    velocity_variance: 1.0
    initial_mean: [0, 0, 0, 0, 0, 0]   # positions then velocities (default zeros)
    initial_variance: 0.01       # scalar or list of 2 N_a
    projection: [[1, 1, 1], [0.8660254, 0, -0.8660254], [0.5, -1, 0.5]]  # d x N_a
    via_points:                  # the demonstrator's hidden reward
      - {step: 25, goal: [10, -5, 3], weight: 50000}  # weight: scalar, d list, d x d
      - {step: 50, goal: [20, 5, -4], weight: 50000}

The true reward is ``-(P x_t - g_t)' W_t (P x_t - g_t)`` at the via points and
``-a' H a`` at every step ``t < T``.
"""

from dataclasses import dataclass
import functools
import json
from pathlib import Path

from irl_msd_ros.core.containers import (
    as_float_array, check_positive_definite, FloatArray, LinearGaussianDynamics,
    positive_number, QuadraticReward)
from irl_msd_ros.core.matching import influenced_coordinates
import numpy as np

_KNOWN_KEYS = {'joints', 'dt', 'horizon', 'action_cost', 'position_variance',
               'velocity_variance', 'initial_mean', 'initial_variance', 'projection',
               'via_points'}
_REQUIRED_KEYS = ('joints', 'dt', 'horizon', 'action_cost', 'position_variance',
                  'velocity_variance', 'initial_variance', 'projection')


@dataclass(frozen=True)
class ViaPoint:
    """One term of the demonstrator's reward at a 1-based ``step``."""

    step: int
    goal: FloatArray
    """Task-space goal, shape ``(d,)``."""
    weight: FloatArray
    """Task-space weight ``W``, shape ``(d, d)``, symmetric positive definite."""


@dataclass(frozen=True)
class Task:
    """A double-integrator task; build it with :func:`task_from_dict` or load a file."""

    joints: int
    dt: float
    horizon: int
    action_cost: FloatArray
    """Diagonal of ``H``, shape ``(N_a,)``, positive."""
    position_variance: FloatArray
    """Per-step noise on each position, shape ``(N_a,)``."""
    velocity_variance: FloatArray
    """Per-step noise on each velocity, shape ``(N_a,)``."""
    initial_mean: FloatArray
    """``m_1``, shape ``(2 N_a,)``, positions then velocities."""
    initial_variance: FloatArray
    """Diagonal of ``S_1``, shape ``(2 N_a,)``."""
    projection: FloatArray
    """Task-space map ``P_ts``, shape ``(d, N_a)``."""
    via_points: tuple[ViaPoint, ...]

    @property
    def n_state(self) -> int:
        """``n = 2 N_a``."""
        return 2 * self.joints

    @property
    def task_dims(self) -> int:
        """``d``, the number of task-space coordinates."""
        return self.projection.shape[0]

    @property
    def initial_cov(self) -> FloatArray:
        """``S_1``, shape ``(n, n)``."""
        return np.diag(self.initial_variance)

    def dynamics(self) -> LinearGaussianDynamics:
        """
        Double integrator (thesis eq. 5.1): ``x' = x + dt v``, ``v' = v + dt a``.

        Built and validated once per task (its arrays are read-only, so every caller may
        share them): a node asks for it twice per update.
        """
        return self._dynamics

    @functools.cached_property
    def _dynamics(self) -> LinearGaussianDynamics:
        N, dt = self.joints, self.dt
        eye = np.eye(N)
        A = np.block([[eye, dt * eye], [np.zeros((N, N)), eye]])
        B = np.vstack([np.zeros((N, N)), dt * eye])
        noise = np.diag(np.concatenate([self.position_variance, self.velocity_variance]))
        return LinearGaussianDynamics(A, B, np.zeros(2 * N), noise, dt=dt)

    @functools.cached_property
    def reachable_positions(self) -> np.ndarray:
        """
        ``(T,)`` bool: whether the actions before step ``t`` reach every joint position.

        False at steps 1 and 2 of the double integrator
        (:func:`~irl_msd_ros.core.matching.influenced_coordinates`).  Computed once per
        task (read-only): goal extraction asks for it at every update.
        """
        positions = np.eye(self.n_state)[:self.joints]
        reachable = influenced_coordinates(self.dynamics(), self.horizon,
                                           positions).all(axis=1)
        reachable.setflags(write=False)
        return reachable

    def true_reward(self) -> QuadraticReward:
        """Return the demonstrator's reward; raises ``ValueError`` if there are no via points."""
        if not self.via_points:
            raise ValueError('the task has no via points: its true reward is unknown')
        T, n, N = self.horizon, self.n_state, self.joints
        R = np.zeros((T, n, n))
        r = np.zeros((T, n))
        c = np.zeros(T)
        P = self.projection
        for via in self.via_points:
            i = via.step - 1
            # -(P x - g)' W (P x - g) = -x'P'WP x + 2 x'P'W g - g'W g
            R[i, :N, :N] += P.T @ via.weight @ P
            r[i, :N] += 2.0 * P.T @ via.weight @ via.goal
            c[i] -= via.goal @ via.weight @ via.goal
        H = np.broadcast_to(np.diag(self.action_cost), (T - 1, N, N))
        return QuadraticReward.from_terms(R, r, H, c=c)

    def task_positions(self, states: FloatArray) -> FloatArray:
        """Map states ``(..., n)`` to task space ``(..., d)``."""
        return states[..., :self.joints] @ self.projection.T


def _vector(value, name: str, size: int, *, positive: bool = False,
            nonnegative: bool = False) -> FloatArray:
    if isinstance(value, bool) or value is None:
        raise ValueError(f'{name}: expected a number or a list of {size} numbers')
    array = np.asarray(value, dtype=object)
    if array.ndim == 0:
        array = np.full(size, value)
    try:
        array = as_float_array(array.astype(np.float64), name, (size,))
    except (TypeError, ValueError) as error:
        raise ValueError(str(error) if str(error).startswith(name)
                         else f'{name}: {error}') from None
    if positive and np.any(array <= 0.0):
        raise ValueError(f'{name}: every entry must be positive')
    if nonnegative and np.any(array < 0.0):
        raise ValueError(f'{name}: every entry must be non-negative')
    return array


def _integer(data: dict, key: str, minimum: int) -> int:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not float(value).is_integer():
        raise ValueError(f'{key}: expected an integer, got {value!r}')
    if value < minimum:
        raise ValueError(f'{key}: must be at least {minimum}, got {value}')
    return int(value)


def task_from_dict(data: dict) -> Task:
    """
    Validate a task description (the schema in the module docstring).

    :param data: parsed YAML/JSON.
    :return: the task.
    :raises ValueError: naming the first missing or invalid field.
    """
    if not isinstance(data, dict):
        raise ValueError('task: expected a mapping of fields')
    unknown = sorted(set(data) - _KNOWN_KEYS)
    if unknown:
        raise ValueError(f'task: unknown field(s) {", ".join(map(str, unknown))}')
    for key in _REQUIRED_KEYS:
        if key not in data:
            raise ValueError(f'task: missing field {key!r}')
    N = _integer(data, 'joints', 1)
    T = _integer(data, 'horizon', 2)
    dt = positive_number(data['dt'], 'dt')
    action_cost = _vector(data['action_cost'], 'action_cost', N, positive=True)
    position_variance = _vector(data['position_variance'], 'position_variance', N,
                                nonnegative=True)
    velocity_variance = _vector(data['velocity_variance'], 'velocity_variance', N,
                                nonnegative=True)
    initial_mean = _vector(data.get('initial_mean', 0.0), 'initial_mean', 2 * N)
    initial_variance = _vector(data['initial_variance'], 'initial_variance', 2 * N,
                               nonnegative=True)
    try:
        projection = as_float_array(data['projection'], 'projection', (None, N))
    except ValueError as error:
        raise ValueError(f'{error} (rows: task dimensions, columns: {N} joints)') from None
    if projection.shape[0] < 1:
        raise ValueError('projection: needs at least one row')
    d = projection.shape[0]
    via_points = []
    raw_via = data.get('via_points') or []
    if not isinstance(raw_via, list):
        raise ValueError('via_points: expected a list')
    for index, item in enumerate(raw_via):
        label = f'via_points[{index}]'
        if not isinstance(item, dict) or not {'step', 'goal', 'weight'} <= set(item):
            raise ValueError(f'{label}: expected a mapping with step, goal and weight')
        extra = sorted(set(item) - {'step', 'goal', 'weight'})
        if extra:
            raise ValueError(f'{label}: unknown field(s) {", ".join(map(str, extra))}')
        step = _integer(item, 'step', 1)
        if step > T:
            raise ValueError(f'{label}.step: {step} is beyond the horizon {T}')
        goal = as_float_array(item['goal'], f'{label}.goal', (d,))
        weight = np.asarray(item['weight'], dtype=object)
        if weight.ndim == 2:
            weight = as_float_array(item['weight'], f'{label}.weight', (d, d))
        else:
            weight = np.diag(_vector(item['weight'], f'{label}.weight', d))
        check_positive_definite(weight, f'{label}.weight')
        via_points.append(ViaPoint(step, goal, weight))
    return Task(N, dt, T, action_cost, position_variance, velocity_variance,
                initial_mean, initial_variance, projection, tuple(via_points))


def load_task(path: str | Path) -> Task:
    """
    Load a task file (YAML or JSON).

    :raises ValueError: when the file cannot be read or parsed, or a field is invalid.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as error:
        raise ValueError(f'task file {path}: {error.strerror or error}') from None
    except UnicodeDecodeError:
        raise ValueError(f'task file {path}: not a text file') from None
    try:
        if path.suffix.lower() == '.json':
            data = json.loads(text)
        else:
            import yaml
            data = yaml.safe_load(text)
    except Exception as error:  # noqa: B902 - any parser error is a user error here
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ValueError(f'task file {path}: cannot parse ({first})') from None
    try:
        return task_from_dict(data)
    except ValueError as error:
        raise ValueError(f'task file {path}: {error}') from None


def default_projection(joints: int, dims: int = 3) -> FloatArray:
    """``P[i, j] = cos(pi i (2j + 1) / (2 N_a))`` (``docs/math.md`` section 12)."""
    i = np.arange(dims)[:, None]
    j = np.arange(joints)[None, :]
    return np.cos(np.pi * i * (2 * j + 1) / (2 * joints))


DEFAULT_TASK_DICT = {
    'joints': 3,
    'dt': 0.1,
    'horizon': 50,
    'action_cost': 0.01,
    'position_variance': 0.05,
    'velocity_variance': 1.0,
    'initial_mean': [0.0] * 6,
    'initial_variance': 0.01,
    'projection': default_projection(3).round(7).tolist(),
    'via_points': [
        {'step': 25, 'goal': [10.0, -5.0, 3.0], 'weight': 50000.0},
        {'step': 50, 'goal': [20.0, 5.0, -4.0], 'weight': 50000.0},
    ],
}

DEFAULT_TASK = task_from_dict(DEFAULT_TASK_DICT)


def resolve_task(spec: str | None) -> Task:
    """Return :data:`DEFAULT_TASK` for ``'default'``, ``''`` or ``None``, else load a file."""
    if spec in (None, '', 'default'):
        return DEFAULT_TASK
    return load_task(spec)
