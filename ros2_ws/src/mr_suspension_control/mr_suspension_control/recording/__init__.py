# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Recordings (MCAP, rosbag2 metadata), reading them back, live view, Foxglove layouts."""
