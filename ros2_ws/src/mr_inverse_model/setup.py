# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
from glob import glob

from setuptools import find_packages, setup

package_name = 'mr_inverse_model'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/weights', glob('weights/*.*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='mrsus maintainers',
    maintainer_email='maintainers@mrsus.dev',
    description=('Elman and BP neural inverse models of the MR damper (force request to coil '
                 'current), inverse node.'),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'inverse_node = mr_inverse_model.inverse_node:main',
        ],
    },
)
