# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
mr_common: the mrsus topic contract and the plumbing every node shares.

Modules, one job each:

================  ==============================================================
``topics``        names, types, roles, field meaning, QoS and value limits
``wire``          stamps and the CDR bytes of the loop topics
``params``        node parameters with descriptors, ranges and one-line errors
``stamp_join``    pairing the messages of one sample by stamp
``publishing``    a counting publisher
``faults``        test-only fault injection on answers
``diagnostics``   the status each node publishes; throttled refusal logs
``runner``        a node process's ``main`` and its signal-safe spin loop
``answering``     the base of the nodes that answer the plant sample by sample
``loop_timing``   the loop's scheduler, free of ROS: realtime hold, watchdog,
                  fail-safe, stale/late/fallback counts, round trips, lockstep gate
================  ==============================================================

This package depends on no other package of mrsus. Importing it imports
nothing; ``loop_timing`` imports no rclpy, so a hardware bridge or a test can
use it alone.
"""
