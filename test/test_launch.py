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
"""The shipped parameter file and the two launch files agree with the code."""

from pathlib import Path
import xml.etree.ElementTree as ElementTree

from irl_msd_ros.core.options import PARAMETERS
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def node_tables():
    from irl_msd_ros.nodes import controller, demonstrator, inference, recorder
    return {'demonstrator': demonstrator.PARAMETERS,
            'inference': tuple(inference.NODE_PARAMETERS) + tuple(PARAMETERS),
            'controller': controller.PARAMETERS, 'recorder': recorder.PARAMETERS}


def test_parameter_file_holds_the_defaults():
    pytest.importorskip('rclpy')
    config = yaml.safe_load((ROOT / 'config' / 'irl_msd.yaml').read_text())
    tables = node_tables()
    assert set(config) == {f'/**/{name}' for name in tables}
    for name, table in tables.items():
        values = config[f'/**/{name}']['ros__parameters']
        defaults = {p.name: p.default for p in table}
        for key, value in values.items():
            assert key in defaults, (name, key)
            assert value == defaults[key] and type(value) is type(defaults[key]), (name, key)
        # everything else is set by the launch files' arguments
        assert set(defaults) - set(values) <= {'task_file', 'output',
                                               'demonstrations_durability'}, name


def test_python_and_xml_launch_files_declare_the_same_arguments():
    pytest.importorskip('launch_ros')
    import importlib.util
    spec = importlib.util.spec_from_file_location('irl_msd_launch',
                                                  ROOT / 'launch' / 'irl_msd.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    python_args = {name: default for name, default, _ in module.ARGUMENTS}
    tree = ElementTree.parse(ROOT / 'launch' / 'irl_msd.launch.xml')
    xml_args = {arg.get('name'): arg.get('default') for arg in tree.getroot().iter('arg')}
    assert set(python_args) == set(xml_args)
    for name, default in python_args.items():
        if isinstance(default, str):
            assert xml_args[name] == default, name
    nodes = {node.get('exec') for node in tree.getroot().iter('node')}
    assert nodes == {'demonstrator', 'player', 'inference', 'controller', 'recorder', 'rviz2'}
