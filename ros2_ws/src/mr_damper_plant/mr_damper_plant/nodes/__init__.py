# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The plant-role ROS 2 nodes of this package: quarter car and full vehicle."""
