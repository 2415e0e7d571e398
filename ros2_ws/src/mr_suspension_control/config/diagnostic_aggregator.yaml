# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
#
# diagnostic_aggregator analyzers for the mrsus graph (ROS 2 Jazzy):
#   ros2 run diagnostic_aggregator aggregator_node --ros-args --params-file \
#     $(ros2 pkg prefix mr_suspension_control)/share/mr_suspension_control/config/diagnostic_aggregator.yaml
# then rqt_robot_monitor shows /diagnostics_agg as mrsus/Loop/... and mrsus/Corners/<corner>/...
# Every node reports on /diagnostics with the status name mrsus/<namespace or graph>/<role>
# (mr_common.diagnostics.status_name): plant (the simulated plant or the hardware bridge),
# controller, inverse, recorder, live_view. A test checks that each name the nodes publish
# falls under exactly one analyzer here.
analyzers:
  ros__parameters:
    path: mrsus
    loop:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Loop
      startswith: ['mrsus/graph/']
      expected: ['mrsus/graph/plant']
      timeout: 5.0
    corners:
      type: diagnostic_aggregator/AnalyzerGroup
      path: Corners
      analyzers:
        front_left:
          type: diagnostic_aggregator/GenericAnalyzer
          path: front_left
          startswith: ['mrsus/front_left/']
          timeout: 5.0
        front_right:
          type: diagnostic_aggregator/GenericAnalyzer
          path: front_right
          startswith: ['mrsus/front_right/']
          timeout: 5.0
        rear_left:
          type: diagnostic_aggregator/GenericAnalyzer
          path: rear_left
          startswith: ['mrsus/rear_left/']
          timeout: 5.0
        rear_right:
          type: diagnostic_aggregator/GenericAnalyzer
          path: rear_right
          startswith: ['mrsus/rear_right/']
          timeout: 5.0
