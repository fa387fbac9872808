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
"""benchmarks/kernel_ab.py: two versions of the kernels in one process."""

from pathlib import Path
import re
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
from irl_msd_ros.core import kernels  # noqa: E402
import kernel_ab  # noqa: E402

THIS = Path(kernels.__file__)

# another "version": this tree's kernels, with the forward pass's covariances moved by a
# relative 1e-9, the size of a change of rounding
PERTURBED = f"""
import importlib.util
spec = importlib.util.spec_from_file_location('base_kernels', {str(THIS)!r})
base = importlib.util.module_from_spec(spec)
spec.loader.exec_module(base)
_riccati = base._riccati
_covariance_state_terms = base._covariance_state_terms
_psd_projection = base._psd_projection


def _propagate(*args):
    mean, cov, power = base._propagate(*args)
    return mean, cov * (1.0 + 1e-9), power
"""


def _rows(out: str) -> list[re.Match]:
    pattern = (r'([\w-]+), T = (\d+), N_a = (\d+), (\d+) iterations, best of (\d+): '
               r'other ([\d.]+) ms/it, this ([\d.]+) ms/it, ratio ([\d.]+); reward: '
               r'(equal to the last bit|largest difference ([\d.e+-]+) of the largest entry)')
    return [m for m in (re.match(pattern, line) for line in out.splitlines()) if m]


def test_the_same_kernels_give_the_same_reward(capsys):
    original = {name: getattr(kernels, name) for name in kernel_ab.KERNELS}
    assert kernel_ab.main([str(THIS), '--grid', '20x2', '--rounds', '2']) == 0
    (row,) = _rows(capsys.readouterr().out)
    assert row.group(1, 2, 3, 5) == ('msd-reg', '20', '2', '2')
    assert row.group(9) == 'equal to the last bit' and float(row.group(8)) > 0
    # the product's kernels are back in place afterwards
    assert all(getattr(kernels, name) is kernel for name, kernel in original.items())


def test_the_method_and_matching_are_chosen(capsys):
    assert kernel_ab.main([str(THIS), '--grid', '20x2', '--rounds', '1', '--method', 'msd-acl',
                           '--matching', 'full']) == 0
    (row,) = _rows(capsys.readouterr().out)
    assert row.group(1) == 'msd-acl' and row.group(9) == 'equal to the last bit'


def test_a_changed_kernel_is_swapped_in_and_reported(tmp_path, capsys):
    other = tmp_path / 'kernels.py'
    other.write_text(PERTURBED)
    original = kernels._propagate
    assert kernel_ab.main([str(other), '--grid', '20x2', '--rounds', '1']) == 0
    (row,) = _rows(capsys.readouterr().out)
    # the perturbation scales every covariance by 1 + 1e-9: the reward moves, at that order
    assert 1e-12 < float(row.group(10)) < 1e-6
    assert kernels._propagate is original
