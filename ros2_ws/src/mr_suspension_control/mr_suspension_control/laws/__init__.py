# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The control laws: the registry, their NumPy and compiled forms, fuzzy surface, gains."""
