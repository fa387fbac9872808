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
"""The report pipeline (``irl-msd reproduce --quick``): files, figures and key numbers."""

import json
import sys

import numpy as np
import pytest

pytest.importorskip('matplotlib')
from irl_msd_ros.cli import main  # noqa: E402,I100
from irl_msd_ros.report import FIGURES, summary, THESIS  # noqa: E402

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(scope='module')
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp('results')
    assert main(['reproduce', '--quick', '--out', str(out)]) == 0
    return out, json.loads((out / 'results.json').read_text(encoding='utf-8'))


def test_every_figure_is_a_png_and_linked_from_the_readme(report):
    out, _ = report
    readme = (out / 'README.md').read_text(encoding='utf-8')
    for name in FIGURES:
        data = (out / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000, name
        assert f']({name})' in readme, name


def test_readme_quotes_the_thesis_numbers_beside_ours(report):
    out, data = report
    readme = (out / 'README.md').read_text(encoding='utf-8')
    for mean, sd in THESIS['table_5_2'].values():
        assert str(mean) in readme and str(sd) in readme
    assert '9.9893' in readme and '20.7220' in readme
    assert f"{data['expert_expected_reward']:.2f}" in readme
    assert 'nan' not in readme.lower().replace('n/a', '')


def test_known_statistics_numbers(report):
    _, data = report
    known = data['known']
    # the literal first MSD-REG iteration recovers both via points (docs/math.md section
    # 12: goals 10.00202, 19.99888 and gap 0.12325 at sigma0^2 = 1000)
    first = next(entry for entry in known['literal_iteration_1']
                 if entry['sigma0_sq'] == 1000)
    assert first['goals'] == pytest.approx([10.00202, 19.99888], abs=1e-4)
    assert first['gap'] == pytest.approx(0.12325, abs=1e-4)
    head = summary(data)
    # MSD-REG's weights are sparse at the via points (the full run gives about 94x)
    assert head['sparsity']['msd-reg']['velocity_maximised'] > 50
    assert head['sparsity']['msd-reg']['via_share_velocity_maximised'] > 0.3
    # and MSD reaches MaxCausalEnt-IRL's final gap faster (same run, wall time)
    for entry in head['time_to_target']['runs']:
        assert entry['speedup'] > 1, entry
    # curves have one entry per iteration and wall times are increasing
    for curve in known['curves']:
        assert np.all(np.diff(curve['seconds']) >= 0)
        assert np.all(np.isfinite(curve['expected_true_reward']))


def test_sample_numbers(report):
    _, data = report
    samples = data['samples']
    table = samples['table_5_2']
    expert = data['expert_expected_reward']
    # ignoring the noisy velocities is the better MSD-REG variant (thesis Table 5.2)
    assert table['ignoring velocities']['mean'] > table['matching velocities']['mean']
    # no learned controller beats the true reward's own optimum
    for key in ('ignoring velocities', 'matching velocities', 'maxcausalent'):
        assert table[key]['mean'] <= expert
    goals = samples['goals']['msd-reg positions']['median']
    assert goals[24] == pytest.approx(10.0, rel=0.05)
    assert goals[49] == pytest.approx(20.0, rel=0.05)


def test_reproduce_without_matplotlib_says_how_to_install_it(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, 'matplotlib', None)
    assert main(['reproduce', '--quick', '--out', str(tmp_path / 'x')]) == 2
    assert 'irl_msd_ros[report]' in capsys.readouterr().err
    assert not (tmp_path / 'x').exists()
