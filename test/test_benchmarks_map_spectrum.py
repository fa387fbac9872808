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
"""benchmarks/map_spectrum.py: the linearised MSD-REG map and the damping it allows."""

from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
from irl_msd_ros.core.expert import make_expert  # noqa: E402
from irl_msd_ros.core.inference import solve  # noqa: E402
from irl_msd_ros.core.options import SolverConfig  # noqa: E402
from irl_msd_ros.evaluation.tasks import suite_tasks  # noqa: E402
import map_spectrum  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

# the map of the thesis' objective (every step's covariance matched)
CONFIG = SolverConfig.from_mapping({'method': 'msd-reg', 'matching': 'task', 'support': 'all'})


@pytest.fixture(scope='module')
def builtin():
    return {suite_task.name: suite_task for suite_task in suite_tasks()}['builtin']


@pytest.fixture(scope='module')
def solved(builtin):
    return map_spectrum.spectrum(builtin, CONFIG)


def test_the_jacobian_predicts_the_map(builtin):
    targets = make_expert(builtin.task).marginals
    _, problem, theta = map_spectrum.solved_problem(builtin.task, targets, CONFIG)
    jacobian, coords = map_spectrum.linearised_map(problem, theta)
    x = coords.vector(theta)
    image = coords.vector(problem.evaluate(theta).proposal)
    delta = np.random.default_rng(0).standard_normal(x.size) * 1e-5 * np.abs(x).max()
    moved = coords.vector(problem.evaluate(coords.matrices(x + delta)).proposal) - image
    predicted = jacobian @ delta
    assert np.linalg.norm(moved - predicted) < 1e-2 * np.linalg.norm(moved)
    # the coordinates are the symmetric entries of S_2..S_T and nothing else
    assert np.array_equal(coords.matrices(x), theta)


def test_the_damping_limit_is_where_the_fixed_step_stops_converging(builtin, solved):
    assert solved.status == 'converged' and solved.residual < CONFIG.tolerance
    limit = solved.damping_limit
    assert 0.0 < limit < 1.0
    targets = make_expert(builtin.task).marginals
    runs = {factor: solve(builtin.task, targets, SolverConfig.from_mapping(
        {'method': 'msd-reg', 'matching': 'task', 'support': 'all', 'step': 'fixed',
         'damping': factor * limit, 'max_iterations': 600})) for factor in (0.95, 1.05)}
    assert runs[0.95].converged
    assert not runs[1.05].converged
    assert runs[1.05].history['residual'][-1] > 100 * CONFIG.tolerance


def test_a_lower_temperature_makes_the_map_stiffer(builtin, solved):
    cold = map_spectrum.spectrum(builtin, SolverConfig.from_mapping(
        {'method': 'msd-reg', 'matching': 'task', 'support': 'all', 'alpha': 0.1,
         'sigma0_sq': 1e4}))
    assert cold.status == 'converged'
    # the same action cost, a tenth of the noise: the most negative eigenvalue grows
    # roughly tenfold (measured 2.2 -> 43)
    assert cold.eigenvalues[0].real < 5 * solved.eigenvalues[0].real < 0
    assert cold.damping_limit < solved.damping_limit / 5


def test_cli_prints_one_row_per_alpha(capsys):
    assert map_spectrum.main(['--alpha', '1']) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith('| 1 ')]
    assert len(rows) == 1 and 'converged' in rows[0]


def test_unknown_task_is_refused():
    with pytest.raises(SystemExit) as refused:
        map_spectrum.main(['--task', 'nope'])
    assert refused.value.code == 2
