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
"""benchmarks/maxent_sensitivity.py: MaxCausalEnt-IRL under rounding-level target changes."""

from pathlib import Path
import re
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import maxent_sensitivity  # noqa: E402


def test_prints_each_seed_with_its_gaps_and_spread(capsys):
    assert maxent_sensitivity.main(['--seeds', '1', '--perturbations', '1',
                                    '--iterations', '20']) == 0
    (row,) = re.findall(r'seed 0: gap ([\d.]+)% unperturbed, perturbed ([\d.]+)%; spread '
                        r'([\d.]+)% of the gap; accepted steps (\d+), (\d+)',
                        capsys.readouterr().out)
    assert float(row[0]) > 0 and 0 <= int(row[3]) <= 20


def test_an_unperturbed_repeat_is_identical():
    rng = maxent_sensitivity.np.random.default_rng(0)
    found, _ = maxent_sensitivity.gaps(0, 7, 0, 20, rng)
    again, _ = maxent_sensitivity.gaps(0, 7, 0, 20, rng)
    assert found == again
