# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
r"""
Launch the loop on a vehicle: the bridge (a lifecycle node) and controller, inverse, recorder.

On a full ROS 2 install (launch / launch_ros are not on PyPI; here ``run_graph --plant
bridge`` does the same with the virtual ECU)::

    ros2 launch mr_suspension_control bridge.launch.py interface:=socketcan \
        channel:=can0 law:=fuzzy duration_s:=0.0 output:=drive.mcap

Starts ``bridge_node`` unconfigured, then drives it ``configure`` and, once it is
inactive, ``activate`` (the lifecycle events ``lifecycle_drive`` sends); controller,
inverse and recorder are the nodes and parameters the simulated graph uses. A configure
that fails (no adapter, a refused DBC) ends the launch. ``duration_s:=0`` runs until
Ctrl-C: the bridge then sends the fail-safe command and the recorder closes its file.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import matches_action, Shutdown
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from launch_ros.substitutions import FindPackageShare
from lifecycle_msgs.msg import Transition
from mr_common.topics import PLANT_TOPICS, SENSOR_TOPICS, TOPICS


def generate_launch_description() -> LaunchDescription:
    arg = LaunchConfiguration
    params_file = arg('params_file')
    default_params = PathJoinSubstitution(
        [FindPackageShare('mr_suspension_control'), 'config', 'graph_realtime.yaml'])
    arguments = [
        DeclareLaunchArgument('interface', default_value='slcan',
                              description='python-can interface: slcan | socketcan | ...'),
        DeclareLaunchArgument('channel', default_value='/dev/ttyACM0',
                              description='the adapter: a device path, or can0 for socketcan'),
        DeclareLaunchArgument('bitrate', default_value='500000', description='CAN bit/s'),
        DeclareLaunchArgument('dbc_file', default_value='',
                              description="CAN database ('' = the shipped mr_damper.dbc)"),
        DeclareLaunchArgument('law', default_value='fuzzy',
                              description='passive | skyhook | fuzzy | band_skyhook'),
        DeclareLaunchArgument('mode', default_value='realtime', description='realtime'),
        DeclareLaunchArgument('duration_s', default_value='0.0',
                              description='seconds of samples; 0 = until stopped'),
        DeclareLaunchArgument('output', default_value='drive.mcap',
                              description='MCAP file the recorder writes'),
        DeclareLaunchArgument('realtime_priority', default_value='0',
                              description='SCHED_FIFO priority of the loop (0 = off)'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS parameter file with a block per node'),
    ]
    common = {'output': 'screen', 'emulate_tty': True}
    rt = {'realtime_priority': arg('realtime_priority'), 'lock_memory': True}
    bridge = LifecycleNode(
        package='mr_damper_bridge', executable='bridge_node', name='bridge_node',
        namespace='', parameters=[{
            'interface': arg('interface'), 'channel': arg('channel'),
            'bitrate': arg('bitrate'), 'dbc_file': arg('dbc_file'), 'mode': arg('mode'),
            'duration_s': arg('duration_s'), 'min_subscribers': 3,
            'wait_for_subscribers': list(PLANT_TOPICS), **rt}], **common)
    controller = Node(package='mr_suspension_control', executable='controller_node',
                      name='controller_node', parameters=[params_file, {'law': arg('law'),
                                                                        **rt}], **common)
    inverse = Node(package='mr_inverse_model', executable='inverse_node', name='inverse_node',
                   parameters=[params_file, rt], **common)
    recorder = Node(package='mr_suspension_control', executable='recorder_node',
                    name='recorder_node',
                    parameters=[params_file, {'output': arg('output'), 'topics':
                                              [t.name for t in (*TOPICS, *SENSOR_TOPICS)]}],
                    **common)
    configure = EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(bridge),
                                            transition_id=Transition.TRANSITION_CONFIGURE))
    activate = RegisterEventHandler(OnStateTransition(
        target_lifecycle_node=bridge, start_state='configuring', goal_state='inactive',
        entities=[EmitEvent(event=ChangeState(
            lifecycle_node_matcher=matches_action(bridge),
            transition_id=Transition.TRANSITION_ACTIVATE))]))
    failed = RegisterEventHandler(OnStateTransition(
        target_lifecycle_node=bridge, start_state='configuring', goal_state='unconfigured',
        entities=[EmitEvent(event=Shutdown(reason='bridge_node: configure failed (see its '
                                                  'error line)'))]))
    ended = RegisterEventHandler(OnProcessExit(
        target_action=recorder, on_exit=[EmitEvent(event=Shutdown(reason='recording done'))]))
    return LaunchDescription([*arguments, controller, inverse, recorder, bridge, activate,
                              failed, ended, configure])
