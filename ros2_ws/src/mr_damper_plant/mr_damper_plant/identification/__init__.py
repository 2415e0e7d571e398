# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Damper identification: the virtual bench, bench records and the fits of both families."""
