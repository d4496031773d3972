# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Setuptools script for the ``sma_levitation_ros`` ament_python package.

The version is read from ``package.xml``, the single place it is written.
"""

from glob import glob
import os
import xml.etree.ElementTree as ET

from setuptools import find_packages, setup

PACKAGE_NAME = 'sma_levitation_ros'
HERE = os.path.dirname(os.path.abspath(__file__))


def read_package_version(path=os.path.join(HERE, 'package.xml')):
    """Return the ``<version>`` text of the package.xml at ``path``."""
    version = ET.parse(path).getroot().findtext('version')
    if not version or not version.strip():
        raise RuntimeError(f'{path}: no <version> element')
    return version.strip()


setup(
    name=PACKAGE_NAME,
    version=read_package_version(),
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml']),
        ('share/' + PACKAGE_NAME + '/config',
         sorted(glob('config/*.yaml') + glob('config/*.xml'))),
        ('share/' + PACKAGE_NAME + '/launch', sorted(glob('launch/*.launch.py'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='sma_levitation_ros developers',
    maintainer_email='dev@sma-levitation.local',
    description='Control-system simulators, controllers and ROS 2 nodes for SMA actuator '
                'and magnetic levitation plants.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'sma-levitation = sma_levitation_ros.cli:main',
            'sma_arm_sim = sma_levitation_ros.nodes.sma_arm_sim:main',
            'sma_ekf = sma_levitation_ros.nodes.sma_ekf:main',
            'sma_sliding_mode = sma_levitation_ros.nodes.sma_sliding_mode:main',
            'sma_stress_pid = sma_levitation_ros.nodes.sma_stress_pid:main',
            'sma_setpoint = sma_levitation_ros.nodes.sma_setpoint:main',
            'sma_position_pid = sma_levitation_ros.nodes.sma_position_pid:main',
            'sma_excitation = sma_levitation_ros.nodes.sma_excitation:main',
            'plate_sim = sma_levitation_ros.nodes.plate_sim:main',
            'plate_modal_lqr = sma_levitation_ros.nodes.plate_modal_lqr:main',
            'plate_one_dof = sma_levitation_ros.nodes.plate_one_dof:main',
            'sma_record = sma_levitation_ros.nodes.sma_record:main',
            'sma_start = sma_levitation_ros.nodes.sma_start:main',
            'sma_composed = sma_levitation_ros.nodes.sma_composed:main',
        ],
    },
)
