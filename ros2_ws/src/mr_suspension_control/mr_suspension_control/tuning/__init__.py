# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Grey wolf optimiser and the ``tune_gwo`` command."""
