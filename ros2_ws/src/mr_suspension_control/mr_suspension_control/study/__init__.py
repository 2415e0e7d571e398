# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The study (``run_study``): cells, tables, Pareto grid, full-vehicle section, report."""
