# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
from setuptools import find_packages, setup

package_name = 'mr_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='mrsus maintainers',
    maintainer_email='maintainers@mrsus.dev',
    description='The mrsus topic contract and the plumbing every node shares.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={'console_scripts': []},
)
