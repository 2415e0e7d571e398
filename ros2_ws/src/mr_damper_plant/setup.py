# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
from glob import glob

from setuptools import find_packages, setup

package_name = 'mr_damper_plant'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='mrsus maintainers',
    maintainer_email='maintainers@mrsus.dev',
    description=('Bouc-Wen MR damper, quarter-car plant, ISO 8608 roads, damper bench and '
                 'identification, plant node.'),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'damper_bench = mr_damper_plant.identification.bench:main',
            'damper_bench_records = mr_damper_plant.identification.bench_records:main',
            'identify_damper = mr_damper_plant.identification.identify:main',
            'validate_damper = mr_damper_plant.identification.validate:main',
            'plant_node = mr_damper_plant.nodes.plant_node:main',
            'full_vehicle_node = mr_damper_plant.nodes.full_vehicle_node:main',
        ],
    },
)
