# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Launch the mrsus graph on a full ROS 2 install (launch / launch_ros are not on PyPI).

    ros2 launch mr_suspension_control mrsus.launch.py law:=fuzzy mode:=lockstep
    ros2 launch mr_suspension_control mrsus.launch.py params_file:=$(ros2 pkg prefix \
        mr_suspension_control)/share/mr_suspension_control/config/graph_realtime.yaml

Starts plant_node, controller_node, inverse_node and recorder_node (the same
executables ``run_graph`` starts here) with one parameter file and a few
overrides; the launch ends when the recorder has finished its file (it stops
by itself once the plant's run is complete) or when the plant fails. Every
node may be put in a namespace (``namespace:=front_left``): the contract's
topic names are relative.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare
from mr_common.topics import PLANT_TOPICS


def generate_launch_description() -> LaunchDescription:
    law = LaunchConfiguration('law')
    mode = LaunchConfiguration('mode')
    duration = LaunchConfiguration('duration_s')
    output = LaunchConfiguration('output')
    namespace = LaunchConfiguration('namespace')
    params_file = LaunchConfiguration('params_file')
    default_params = PathJoinSubstitution(
        [FindPackageShare('mr_suspension_control'), 'config', 'graph_lockstep.yaml'])

    arguments = [
        DeclareLaunchArgument('law', default_value='fuzzy',
                              description='passive | skyhook | fuzzy | band_skyhook'),
        DeclareLaunchArgument('mode', default_value='lockstep',
                              description='lockstep | realtime'),
        DeclareLaunchArgument('duration_s', default_value='10.0',
                              description='simulated seconds'),
        DeclareLaunchArgument('output', default_value='mrsus.mcap',
                              description='MCAP file the recorder writes'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the graph (one per wheel corner)'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS parameter file with a block per node'),
    ]
    common = {'namespace': namespace, 'output': 'screen', 'emulate_tty': True}
    plant = Node(package='mr_damper_plant', executable='plant_node', name='plant_node',
                 parameters=[params_file, {'mode': mode, 'duration_s': duration,
                                           'min_subscribers': 3,
                                           # the recorder on each, not only on damper/state
                                           # (/clock not: the mode is chosen at launch)
                                           'wait_for_subscribers': list(PLANT_TOPICS)}],
                 **common)
    controller = Node(package='mr_suspension_control', executable='controller_node',
                      name='controller_node', parameters=[params_file, {'law': law}], **common)
    inverse = Node(package='mr_inverse_model', executable='inverse_node', name='inverse_node',
                   parameters=[params_file], **common)
    recorder = Node(package='mr_suspension_control', executable='recorder_node',
                    name='recorder_node',
                    parameters=[params_file, {'output': output, 'stop_on_complete': True}],
                    **common)
    end_when_recorded = RegisterEventHandler(OnProcessExit(
        target_action=recorder, on_exit=[EmitEvent(event=Shutdown(reason='recording done'))]))
    return LaunchDescription(arguments + [recorder, controller, inverse, plant,
                                          end_when_recorded])
