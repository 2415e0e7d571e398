# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
mr_damper_bridge: the plant node's swap for a damper ECU and sensors on a CAN bus.

================  ==============================================================
``codec``         the CAN database (``mr_damper.dbc``), CRC-8 SAE J1850, rolling
                  counters, frame checks (no rclpy)
``slcan``         the serial-line CAN protocol, device side (no rclpy)
``sensors``       accelerometers and stroke sensor: noise, bias, 12-bit counts
``estimator``     Kalman filter on the quarter car, Bouc-Wen force, tyre load
``ecu``           the damper driver's logic: watchdog, fail-safe, status, faults
``offline``       the sensing loop without ROS (ECU, codec, estimator, a policy)
``virtual_ecu``   console script: the ECU and sensors of one corner on slcan
``bridge_node``   the lifecycle node that replaces ``plant_node``
``lifecycle_drive``  console script: drive a lifecycle node's transitions
================  ==============================================================
"""
