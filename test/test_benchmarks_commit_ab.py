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
"""benchmarks/commit_ab.py: two trees timed in alternating processes."""

from pathlib import Path
import re
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import commit_ab  # noqa: E402, I100
import pytest  # noqa: E402, I100

TREE = Path(__file__).resolve().parents[1]


def test_the_same_tree_against_itself(capsys):
    assert commit_ab.main([str(TREE), '--cases', 'acl', '--rounds', '1',
                           '--repeat', '1']) == 0
    out = capsys.readouterr().out
    rows = {m.group(1).strip(): (float(m.group(2)), float(m.group(3)), float(m.group(4)))
            for m in re.finditer(r'^(msd-acl [\w ]+?)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)$',
                                 out, re.M)}
    assert set(rows) == {'msd-acl 2 iterations', 'msd-acl 22 iterations',
                         'msd-acl 222 iterations', 'msd-acl per iteration'}
    for other, this, ratio in rows.values():
        assert other > 0 and this > 0 and ratio == pytest.approx(this / other, abs=0.01)
    # more iterations take longer, in both processes
    assert rows['msd-acl 222 iterations'][0] > rows['msd-acl 2 iterations'][0]


def test_the_update_case_times_both_matchings():
    times = commit_ab.run_tree(TREE, ['update'], 1)
    assert set(times) == {'update, full', 'update, positions'}
    assert all(value > 0 for value in times.values())


def test_a_directory_without_the_package_is_refused(tmp_path):
    with pytest.raises(SystemExit):
        commit_ab.main([str(tmp_path)])


def test_the_full_state_case_has_its_own_rows():
    times = commit_ab.run_tree(TREE, ['acl-full'], 1)
    assert set(times) == {f'msd-acl full {what}' for what in
                          ('2 iterations', '22 iterations', '222 iterations', 'per iteration')}
    assert times['msd-acl full 222 iterations'] > times['msd-acl full 2 iterations'] > 0
