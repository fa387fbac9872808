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
The tasks of the evaluation suite: the built-in task, a 7-joint arm, generated tasks.

Beside them the built-in task in millimetres and at 100 Hz (:func:`rescaled`,
:func:`resampled`): the same task in other units and at another rate, whose answers a
default must not lose.

A generated task comes from a seed and varies everything the issue that introduced the
suite lists: 1-7 joints, horizon 20-200, 1-4 via points at any step from 2 to ``T``
(adjacent steps included), a task space of dimension 1 to ``N_a`` with orthonormal,
non-orthogonal or rank-deficient projections, via-point weights that differ by up to
100x within a task, and dynamics noise anywhere in a 10x range.  Goals are reachable
(``g = P x`` for some joint position ``x``) and lie 5-25 units from the start in task
space, like the thesis task's.
"""

import dataclasses
from dataclasses import dataclass

from irl_msd_ros.core.task import default_projection, DEFAULT_TASK, Task, task_from_dict
import numpy as np

GENERATED_SEEDS = tuple(range(12))
"""Seeds of the generated tasks in the full suite."""
WEIGHT_RANGE = (5e2, 5e4)
"""Via-point weights (per task-space unit) are drawn log-uniformly from this range."""
NOISE_RANGE = (10 ** -0.5, 10 ** 0.5)
"""The thesis task's noise is scaled by a factor drawn log-uniformly from this range."""


@dataclass(frozen=True)
class SuiteTask:
    """A named task of the suite."""

    name: str
    task: Task
    description: str
    seeded_as: str | None = None
    """The task whose demonstration seeds this one draws (``None``: its own name's)."""

    @property
    def seed_name(self) -> str:
        """Return the name its demonstrations are seeded by (``suite.demonstration_seed``)."""
        return self.seeded_as or self.name


def _projection(rng: np.random.Generator, dims: int, joints: int) -> tuple[np.ndarray, str]:
    if dims == 1:
        return rng.standard_normal((1, joints)), 'one row'
    kind = rng.choice(['orthonormal', 'non-orthogonal', 'rank-deficient'])
    if kind == 'orthonormal':
        q, _ = np.linalg.qr(rng.standard_normal((joints, dims)))
        return q.T, kind
    P = rng.standard_normal((dims, joints))
    if kind == 'non-orthogonal':
        # rows close to each other: strongly correlated task coordinates
        P[1:] = P[0] + 0.5 * P[1:]
        return P, kind
    rank = int(rng.integers(1, dims))
    return rng.standard_normal((dims, rank)) @ rng.standard_normal((rank, joints)), kind


def _via_steps(rng: np.random.Generator, horizon: int, count: int) -> list[int]:
    steps = set()
    while len(steps) < count:
        step = int(rng.integers(2, horizon + 1))
        steps.add(step)
        if len(steps) < count and rng.random() < 0.3 and step < horizon:
            steps.add(step + 1)   # adjacent via points
    return sorted(steps)


def generated_task(seed: int) -> SuiteTask:
    """Return the generated task of ``seed`` (module docstring)."""
    rng = np.random.default_rng([20261215, seed])
    joints = int(rng.integers(1, 8))
    horizon = int(rng.integers(20, 201))
    dims = int(rng.integers(1, joints + 1))
    P, kind = _projection(rng, dims, joints)
    steps = _via_steps(rng, horizon, int(rng.integers(1, 5)))
    weights = np.exp(rng.uniform(*np.log(WEIGHT_RANGE), size=len(steps)))
    if len(steps) > 1:
        weights[rng.permutation(len(steps))[:2]] = WEIGHT_RANGE   # 100x apart
    noise = float(np.exp(rng.uniform(*np.log(NOISE_RANGE))))
    via_points = []
    for step, weight in zip(steps, weights):
        x = rng.standard_normal(joints)
        y = P @ x
        scale = rng.uniform(5.0, 25.0) / max(np.linalg.norm(y), 1e-9)
        via_points.append({'step': step, 'goal': (scale * y).tolist(),
                           'weight': float(weight)})
    task = task_from_dict({
        'joints': joints, 'dt': 0.1, 'horizon': horizon, 'action_cost': 0.01,
        'position_variance': 0.05 * noise, 'velocity_variance': 1.0 * noise,
        'initial_variance': 0.01, 'projection': P.tolist(), 'via_points': via_points})
    description = (f'{joints} joints, T={horizon}, d={dims} ({kind}), via points at '
                   f'{steps}, noise x{noise:.2f}')
    return SuiteTask(f'gen-{seed:02d}', task, description)


ARM7_TASK_DICT = {
    'joints': 7, 'dt': 0.1, 'horizon': 100, 'action_cost': 0.01,
    'position_variance': 0.05, 'velocity_variance': 1.0, 'initial_variance': 0.01,
    'projection': default_projection(7).round(7).tolist(),
    'via_points': [{'step': 40, 'goal': [10.0, -5.0, 3.0], 'weight': 50000.0},
                   {'step': 100, 'goal': [20.0, 5.0, -4.0], 'weight': 50000.0}]}
"""The 7-joint arm as a task file's contents (the benchmarks write it for the node)."""


def arm7_task() -> SuiteTask:
    """Return the 7-joint arm: T = 100, two via points in a 3-d task space."""
    return SuiteTask('arm7', task_from_dict(ARM7_TASK_DICT),
                     '7 joints, T=100, d=3, via points at [40, 100]')


def builtin_task() -> SuiteTask:
    """Return the thesis task (``--task default``)."""
    return SuiteTask('builtin', DEFAULT_TASK, '3 joints, T=50, d=3, via points at [25, 50]')


def rescaled(task: Task, scale: float) -> Task:
    """
    Return ``task`` with its lengths in other units: every position ``x -> scale x``.

    Goals and the initial mean scale by ``scale``, every variance by ``scale^2``, the
    via-point weights and the action cost by ``1 / scale^2``: the same task, whose expert
    has the same expected reward and whose answer must not change.
    """
    square = scale * scale
    vias = tuple(dataclasses.replace(via, goal=scale * via.goal, weight=via.weight / square)
                 for via in task.via_points)
    return dataclasses.replace(
        task, action_cost=task.action_cost / square,
        position_variance=task.position_variance * square,
        velocity_variance=task.velocity_variance * square,
        initial_mean=scale * task.initial_mean, initial_variance=task.initial_variance * square,
        via_points=vias)


def resampled(task: Task, dt: float) -> Task:
    """
    Return ``task`` sampled every ``dt`` seconds (a rate ``task.dt / dt`` times as high).

    Step ``t`` at time ``(t - 1) task.dt`` becomes step ``(t - 1) task.dt / dt + 1``; the
    noise and the action cost per step scale with ``dt`` (a noise and a cost per second), the
    via points' weights do not (they are paid once).

    :raises ValueError: if the horizon or a via point does not fall on the new grid.
    """
    ratio = task.dt / dt
    steps = round(ratio)
    if steps < 1 or abs(steps - ratio) > 1e-9 * ratio:
        raise ValueError(f'dt: {task.dt:g} is not a whole multiple of {dt:g}')
    k = dt / task.dt
    vias = tuple(dataclasses.replace(via, step=(via.step - 1) * steps + 1)
                 for via in task.via_points)
    return dataclasses.replace(
        task, dt=dt, horizon=(task.horizon - 1) * steps + 1, action_cost=task.action_cost * k,
        position_variance=task.position_variance * k,
        velocity_variance=task.velocity_variance * k, via_points=vias)


def at_rate(suite_task: SuiteTask, dt: float) -> SuiteTask:
    """
    Return ``suite_task`` sampled every ``dt`` seconds as ``NAME@DTs``, or as it is.

    A task already sampled at ``dt`` or faster is returned unchanged; otherwise
    :func:`resampled` (the same times, noise and costs per second), its demonstrations
    seeded by the new name, its description followed by its horizon and via points in
    the new steps.

    :raises ValueError: if ``dt`` does not divide the task's step.
    """
    if suite_task.task.dt <= dt:
        return suite_task
    task = resampled(suite_task.task, dt)
    steps = [via.step for via in task.via_points]
    return SuiteTask(f'{suite_task.name}@{dt:g}s', task,
                     f'{suite_task.description}; at {dt:g} s: T={task.horizon}, via points '
                     f'at {steps}')


def builtin_in_millimetres() -> SuiteTask:
    """Return the built-in task with its lengths x1000 (metres to millimetres)."""
    return SuiteTask('builtin-mm', rescaled(DEFAULT_TASK, 1e3),
                     "the built-in task, lengths x1000 (mm), drawn with the built-in task's "
                     'seeds', seeded_as='builtin')


def builtin_at_100hz() -> SuiteTask:
    """Return the built-in task sampled at 100 Hz (dt = 0.01, T = 491)."""
    return SuiteTask('builtin-100hz', resampled(DEFAULT_TASK, 0.01),
                     'the built-in task at 100 Hz: T=491, via points at [241, 491]')


def named_task(name: str) -> SuiteTask:
    """
    Return the suite task called ``name``, or ``gen-N``: the generated task of any seed N.

    :raises KeyError: naming the suite's tasks, for any other name.
    """
    seed = name.removeprefix('gen-')
    if seed != name and seed.isdigit():
        return generated_task(int(seed))
    for suite_task in suite_tasks(()):
        if suite_task.name == name:
            return suite_task
    raise KeyError(f'{name}: a task is {", ".join(t.name for t in suite_tasks(()))} or gen-N '
                   '(N a generator seed)')


def suite_tasks(generated=GENERATED_SEEDS) -> list[SuiteTask]:
    """
    Return the suite's tasks.

    The built-in task, the 7-joint arm, the built-in task in other units and at another
    rate, and the generated tasks of ``generated``.
    """
    return [builtin_task(), arm7_task(), builtin_in_millimetres(), builtin_at_100hz()] + [
        generated_task(seed) for seed in generated]
