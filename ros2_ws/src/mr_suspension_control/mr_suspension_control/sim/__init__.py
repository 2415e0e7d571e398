# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Offline closed loops (NumPy and compiled) and the study's reference loops."""
