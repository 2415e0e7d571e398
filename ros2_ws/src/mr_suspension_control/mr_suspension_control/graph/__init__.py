# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Running the ROS 2 graph: configuration, node processes, container, ``run_graph``."""
