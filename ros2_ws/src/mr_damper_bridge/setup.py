# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Package set-up of mr_damper_bridge."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'mr_damper_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.dbc') + glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='mrsus maintainers',
    maintainer_email='maintainers@mrsus.dev',
    description='Hardware bridge: a damper ECU and sensors on a CAN bus (slcan, python-can, '
                'cantools), state estimation, a lifecycle node in place of the plant node.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={'console_scripts': [
        'bridge_node = mr_damper_bridge.bridge_node:main',
        'virtual_ecu = mr_damper_bridge.virtual_ecu:main',
        'lifecycle_drive = mr_damper_bridge.lifecycle_drive:main',
    ]},
)
