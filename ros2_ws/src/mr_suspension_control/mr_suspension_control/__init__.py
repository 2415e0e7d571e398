# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""mr_suspension_control: skyhook and fuzzy-skyhook control, grey wolf tuning, the study, nodes."""
