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
The documentation is true to the code: citations resolve, parameter tables are current.

``python test/test_docs.py`` prints the README's parameter tables as the nodes declare
them (paste them into README section "Nodes and parameters" after changing a parameter).
"""

import importlib
from pathlib import Path
import re
import subprocess

import pytest

ROOT = Path(__file__).resolve().parents[1]
NODES = ('demonstrator', 'inference', 'controller', 'recorder', 'player')


def tracked_text_files() -> list[Path]:
    names = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    files = []
    for name in names:
        path = ROOT / name
        if path.suffix in {'.py', '.md', '.yaml', '.xml', '.cfg', '.txt', '.rviz'} and \
                path.is_file():
            files.append(path)
    return files


def _cell(parameter) -> str:
    default = parameter.default
    if parameter.kind is str:
        shown = repr(default)
    elif parameter.kind is bool:
        shown = str(default).lower()
    else:
        shown = f'{default:g}'
    if parameter.choices:
        admissible = ', '.join(f'`{c}`' if c else "`''`" for c in parameter.choices)
    elif parameter.high is not None and parameter.high >= 2 ** 62:
        admissible = f'>= {parameter.low:g}'
    elif parameter.low is not None or parameter.high is not None:
        admissible = parameter.range_text()
    else:
        admissible = ''
    methods = '' if len(parameter.methods) == 3 else f' ({", ".join(parameter.methods)})'
    return f'| `{parameter.name}` | `{shown}` | {admissible} | {parameter.description}{methods} |'


def parameter_tables() -> str:
    """Markdown: one table per node, then the inference node's solver options."""
    from irl_msd_ros.core.options import PARAMETERS
    header = ['| parameter | default | admissible | description |', '|---|---|---|---|']
    parts = []
    for node in NODES:
        module = importlib.import_module(f'irl_msd_ros.nodes.{node}')
        declared = getattr(module, 'NODE_PARAMETERS', None) or module.PARAMETERS
        parts.append('\n'.join([f'**{node}**', ''] + header + [_cell(p) for p in declared]))
    parts.append('\n'.join(['**inference: solver options** (the same as the CLI flags)', '']
                           + header + [_cell(p) for p in PARAMETERS]))
    return '\n\n'.join(parts)


def test_no_document_the_repository_lacks_is_cited():
    # the names are assembled from pieces so that this file does not cite them either
    lacking = re.compile('|'.join(re.escape(a + b) for a, b in (
        ('irl-msd-', 'math'), ('math ', 'file'), ('math ', 'section'),
        ('../sha', 'red/docs'))))
    found = [f'{path.relative_to(ROOT)}:{number}'
             for path in tracked_text_files()
             for number, line in enumerate(path.read_text().splitlines(), 1)
             if lacking.search(line)]
    assert not found, found


def test_math_sections_cited_in_the_code_exist():
    headings = set(re.findall(r'^## (\d+)\.', (ROOT / 'docs/math.md').read_text(), re.M))
    cited = set()
    for path in tracked_text_files():
        for match in re.finditer(r'docs/math\.md`{0,2},? (?:sections? )?(\d+)(?:-(\d+))?',
                                 path.read_text()):
            cited.update(str(n) for n in range(int(match[1]), int(match[2] or match[1]) + 1))
    assert cited and cited <= headings, sorted(cited - headings)


def test_readme_lists_every_parameter_as_declared():
    pytest.importorskip('rclpy')
    readme = (ROOT / 'README.md').read_text()
    assert parameter_tables() in readme, 'README parameter tables are stale: run ' \
        'python test/test_docs.py and paste its output'


if __name__ == '__main__':
    print(parameter_tables())
