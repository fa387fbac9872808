from glob import glob

from setuptools import find_packages, setup

package_name = 'irl_msd_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/tasks', glob('irl_msd_ros/tasks/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py') +
         glob('launch/*.launch.xml')),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/rviz', glob('rviz/*.rviz')),
    ],
    package_data={package_name: ['tasks/*.yaml']},
    install_requires=['setuptools', 'numpy', 'scipy', 'PyYAML', 'mcap', 'numba'],
    zip_safe=True,
    maintainer='irl_msd_ros authors',
    maintainer_email='irl-msd-ros@users.noreply.github.com',
    description='Online intention inference for robot arms by IRL-MSD (inverse '
                'reinforcement learning by matching state distributions), with a '
                'MaxCausalEnt-IRL baseline.',
    license='Apache-2.0',
    extras_require={
        'test': ['pytest', 'hypothesis', 'flake8', 'rosbags', 'mcap-ros2-support',
                 'matplotlib'],
        'report': ['matplotlib'],
    },
    entry_points={
        'console_scripts': [
            'irl-msd = irl_msd_ros.cli:main',
            'demonstrator = irl_msd_ros.nodes.demonstrator:main',
            'inference = irl_msd_ros.nodes.inference:main',
            'controller = irl_msd_ros.nodes.controller:main',
            'recorder = irl_msd_ros.nodes.recorder:main',
            'player = irl_msd_ros.nodes.player:main',
        ],
    },
)
