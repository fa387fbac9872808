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
The live graph: demonstrator (or a bag played instead), inference, controller.

    ros2 launch irl_msd_ros irl_msd.launch.py
    ros2 launch irl_msd_ros irl_msd.launch.py namespace:=arm1 record:=true output:=/tmp/b
    ros2 launch irl_msd_ros irl_msd.launch.py bag:=/path/to/bag
    ros2 launch irl_msd_ros irl_msd.launch.py --show-args

``irl_msd.launch.xml`` is the same graph in XML.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, GroupAction
from launch.conditions import IfCondition
from launch.substitutions import (
    EqualsSubstitution, LaunchConfiguration, NotEqualsSubstitution, PathJoinSubstitution)
from launch_ros.actions import Node, PushRosNamespace
from launch_ros.substitutions import FindPackageShare

ARGUMENTS = (
    ('namespace', '', 'Namespace of every node and topic'),
    ('task_file', '', "Task file for the demonstrator, inference and controller ('' = "
                      'the built-in task)'),
    ('params_file', PathJoinSubstitution([FindPackageShare('irl_msd_ros'), 'config',
                                          'irl_msd.yaml']),
     'Parameter file of the nodes'),
    ('bag', '', "A bag to replay instead of running the demonstrator ('' = demonstrator)"),
    ('record', 'false', 'Record the graph with the recorder node'),
    ('output', '', "Bag directory of the recording ('' = irl_msd_<time> in the working "
                   'directory)'),
    ('rviz', 'false', 'Start RViz with the goal markers (needs rviz2)'),
    ('demonstrations_durability', 'transient_local',
     'Durability the inference node requests: transient_local receives what the '
     'demonstrator published before discovery matched them; volatile also accepts '
     'volatile publishers (ros2 topic pub)'),
)


def generate_launch_description():
    config = {name: LaunchConfiguration(name) for name, _, _ in ARGUMENTS}
    params = config['params_file']
    task = {'task_file': config['task_file']}
    nodes = [
        PushRosNamespace(config['namespace']),
        Node(package='irl_msd_ros', executable='demonstrator', name='demonstrator',
             parameters=[params, task],
             condition=IfCondition(EqualsSubstitution(config['bag'], ''))),
        # a bag stores absolute names: play its /demonstrations into the namespace; wait
        # for the inference node, which may come up after a short bag has played (the
        # recorder, with record:=true, subscribes too: it must not start the playback)
        Node(package='irl_msd_ros', executable='player', name='player',
             parameters=[params, {'bag': config['bag'], 'topics': ['/demonstrations'],
                                  'wait_for_subscribers': True,
                                  'wait_for_nodes': ['inference']}],
             remappings=[('/demonstrations', 'demonstrations')],
             condition=IfCondition(NotEqualsSubstitution(config['bag'], ''))),
        Node(package='irl_msd_ros', executable='inference', name='inference',
             parameters=[params, task, {'demonstrations_durability':
                                        config['demonstrations_durability']}]),
        Node(package='irl_msd_ros', executable='controller', name='controller',
             parameters=[params, task]),
        Node(package='irl_msd_ros', executable='recorder', name='recorder',
             parameters=[params, {'output': config['output']}],
             condition=IfCondition(config['record'])),
        Node(package='rviz2', executable='rviz2', name='rviz2',
             arguments=['-d', PathJoinSubstitution([FindPackageShare('irl_msd_ros'), 'rviz',
                                                    'irl_msd.rviz'])],
             condition=IfCondition(config['rviz'])),
    ]
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=description)
         for name, default, description in ARGUMENTS] + [GroupAction(nodes)])
