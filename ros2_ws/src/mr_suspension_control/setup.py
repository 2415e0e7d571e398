# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
from glob import glob

from setuptools import find_packages, setup

package_name = 'mr_suspension_control'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.json')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
        # the shipped paper damper as a damper profile (scripts/paper_profile.py writes it)
        ('share/' + package_name + '/config/damper_profiles/paper',
         glob('config/damper_profiles/paper/*.*')),
        ('share/' + package_name + '/config/damper_profiles/paper/reports',
         glob('config/damper_profiles/paper/reports/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='mrsus maintainers',
    maintainer_email='maintainers@mrsus.dev',
    description=('Passive, skyhook and fuzzy-skyhook control of an MR suspension, grey wolf '
                 'tuning, the study, controller and recorder nodes, graph runner.'),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'controller_node = mr_suspension_control.nodes.controller_node:main',
            'modal_controller_node = mr_suspension_control.nodes.modal_controller_node:main',
            'recorder_node = mr_suspension_control.nodes.recorder_node:main',
            'run_graph = mr_suspension_control.graph.run_graph:main',
            'run_study = mr_suspension_control.study.pipeline:main',
            'tune_gwo = mr_suspension_control.tuning.tune_gwo:main',
            'train_inverse = mr_suspension_control.tuning.train_inverse:main',
            'calibrate_damper = mr_suspension_control.tuning.calibrate:main',
            'recover_mcap = mr_suspension_control.recording.recover:recover_main',
            'live_view = mr_suspension_control.recording.live_view:main',
            'mrsus_container = mr_suspension_control.graph.container:main',
        ],
    },
)
