# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The package's ROS 2 nodes (thin shells over the core) and their parameter reference."""
