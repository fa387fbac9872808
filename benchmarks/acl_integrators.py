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
Whether a better integrator traces MSD-ACL's path in fewer evaluations.

MSD-ACL is explicit Euler on the flow ``d theta / ds = F(theta)`` in the summed step
``s`` (``theta + b F(theta)``, docs/math.md section 6), and where it ends up depends on
the path.  This integrates that flow with the solver's own map ``F`` (the problem's
``evaluate``) by three schemes and prints, per task, the gap of the learned controller
to the expert at summed steps ``--at`` and the evaluations of ``F`` spent to get there:

- ``euler B``: MSD-ACL itself at ``acl_step = B`` (one evaluation per step);
- ``heun B``: Heun's method (two per step), second order;
- ``adaptive TOL``: Heun with its embedded Euler error (the slopes' relative
  disagreement ``|F2 - F1| / |F1 + F2|``, the larger over ``S`` and ``l``) held below
  ``TOL``, the step starting at 0.25 and growing by at most 2x (``0.9 sqrt(TOL / e)``).

Tasks: the built-in task on its exact statistics at ``sigma0^2 = 1e3`` (the ratio to
MaxCausalEnt-IRL, ``bench_core.py``) and generated suite tasks on the suite's first set
of ``--demos`` demonstrations with the defaults (task matching).  About 20 s.

    python benchmarks/acl_integrators.py
    python benchmarks/acl_integrators.py --generated 0 6 --at 5 20
"""

import argparse

from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import targets_from_states
from irl_msd_ros.core.irl_msd import make_problem
from irl_msd_ros.core.lqg import soft_backward_pass
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.results import hard_controller_scores, relative_gap
from irl_msd_ros.core.targets import reachable_targets
from irl_msd_ros.evaluation.suite import demonstration_seed
from irl_msd_ros.evaluation.tasks import builtin_task, generated_task
import numpy as np

SCHEMES = (('euler', 0.05), ('euler', 0.25), ('euler', 1.0), ('heun', 1.0),
           ('euler', 2.5), ('heun', 2.5), ('adaptive', 0.05), ('adaptive', 0.2))
"""(scheme, its step or tolerance) pairs the script runs by default."""
FIRST_ADAPTIVE_STEP = 0.25
MAX_EVALUATIONS = 2000


class Flow:
    """MSD-ACL's map ``F`` on one problem, and the gap of an iterate's controller."""

    def __init__(self, suite_task, demos: int, sigma0_sq: float | None):
        task = self.task = suite_task.task
        self.expert = make_expert(task)
        values = {'method': 'msd-acl'}
        if sigma0_sq is not None:
            values['sigma0_sq'] = sigma0_sq
        config = SolverConfig.from_mapping(values)
        if demos:
            states = sample_demonstrations(self.expert, demos, demonstration_seed(
                suite_task.name, 0)).states
            targets = targets_from_states(states, config)
        else:
            targets = self.expert.marginals
        dynamics = self.dynamics = task.dynamics()
        self.problem = make_problem(dynamics, task.initial_mean, task.initial_cov,
                                    reachable_targets(targets, dynamics), config, None,
                                    task.projection)
        self.evaluations = 0

    def evaluate(self, theta):
        """Return the problem's evaluation of ``theta`` (counted); ``ValueError`` if it fails."""
        self.evaluations += 1
        ev = self.problem.evaluate(theta)
        if ev.error:
            raise ValueError(ev.error)
        return ev

    def gap(self, ev) -> float:
        """Relative gap of the hard controller of ``ev``'s reward to the expert."""
        reward = self.problem.reward_of(ev)[0]
        policy = soft_backward_pass(self.dynamics, reward, self.problem.alpha).policy
        value = hard_controller_scores(self.dynamics, policy, [self.task.true_reward()],
                                       self.task.initial_mean, self.task.initial_cov)[0]
        return relative_gap(value, self.expert.expected_reward)


def _disagreement(problem, first, second) -> float:
    size = problem.size
    parts = [(first[:size], second[:size]), (first[size:], second[size:])]
    return max(np.linalg.norm(b - a) / max(np.linalg.norm(a + b), 1e-300) for a, b in parts)


def integrate(flow: Flow, scheme: str, value: float, at) -> dict:
    """
    ``{s: (gap, evaluations)}`` at each summed step of ``at`` (ascending) reached.

    Stops early (fewer entries) when an evaluation fails or after ``MAX_EVALUATIONS``.
    """
    problem = flow.problem
    current = flow.evaluate(np.zeros(problem.size + problem.T * problem.k))
    s, out, pending = 0.0, {}, list(at)
    step = value if scheme != 'adaptive' else FIRST_ADAPTIVE_STEP
    try:
        while pending and flow.evaluations < MAX_EVALUATIONS:
            slope = current.proposal
            if scheme == 'euler':
                current, s = flow.evaluate(current.theta + step * slope), s + step
            else:
                middle = flow.evaluate(current.theta + step * slope)
                error = _disagreement(problem, slope, middle.proposal)
                if scheme == 'adaptive' and error > value:
                    step *= max(0.2, 0.9 * np.sqrt(value / error))
                    continue
                current = flow.evaluate(current.theta + 0.5 * step * (slope + middle.proposal))
                s += step
                if scheme == 'adaptive':
                    step *= min(2.0, 0.9 * np.sqrt(value / max(error, 1e-12)))
            while pending and s >= pending[0] - 1e-9:
                out[pending.pop(0)] = (flow.gap(current), flow.evaluations)
    except ValueError:
        pass
    return out


def table(rows: list[tuple[str, str, dict]], at) -> str:
    """Markdown: one row per (task, scheme), a column per summed step."""
    lines = ['| task | scheme | ' + ' | '.join(f's = {s:g}' for s in at) + ' |',
             '|---|---|' + '---|' * len(at)]
    for task, scheme, out in rows:
        cells = [f'{100 * out[s][0]:.2f}% ({out[s][1]})' if s in out else '-' for s in at]
        lines.append(f'| {task} | {scheme} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--generated', type=int, nargs='*', default=[0, 1, 2, 6],
                        help='generator seeds of the sampled tasks')
    parser.add_argument('--demos', type=int, default=20)
    parser.add_argument('--at', type=float, nargs='+', default=[5.0, 10.0, 20.0, 75.0],
                        help='summed steps at which the gap is read')
    args = parser.parse_args(argv)
    at = sorted(args.at)
    cases = [('builtin, exact, sigma0^2 = 1e3', builtin_task(), 0, 1e3)] + [
        (f'gen-{seed:02d}, {args.demos} demonstrations', generated_task(seed), args.demos,
         None) for seed in args.generated]
    rows = []
    for name, suite_task, demos, sigma0_sq in cases:
        for scheme, value in SCHEMES:
            out = integrate(Flow(suite_task, demos, sigma0_sq), scheme, value, at)
            rows.append((name, f'{scheme} {value:g}', out))
    print('gap to the expert at summed step s (evaluations of F):\n')
    print(table(rows, at))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
