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
"""benchmarks/eigen_sizes.py: the eigen kernel against LAPACK and Jacobi per matrix size."""

from pathlib import Path
import re
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import eigen_sizes  # noqa: E402


def test_prints_a_row_per_size_with_a_rounding_level_error(capsys):
    assert eigen_sizes.main(['--largest', '3', '--count', '20', '--rounds', '1']) == 0
    rows = re.findall(r'k = (\d+): kernel ([\d.]+) us, LAPACK ([\d.]+) us, Jacobi ([\d.]+) us; '
                      r'kernel/LAPACK ([\d.]+), kernel/Jacobi ([\d.]+); '
                      r'largest error ([\d.e+-]+) of the largest entry',
                      capsys.readouterr().out)
    assert [int(row[0]) for row in rows] == [1, 2, 3]
    assert all(float(row[6]) < 1e-13 for row in rows)
