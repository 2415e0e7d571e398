# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The bridge node's parameters: one table, read by the node, its ``--help`` and the docs."""
from __future__ import annotations

from mr_common import params as cp
from mr_common.plant_role import MAX_COMMAND_PUBLISHERS
from mr_common.publishing import WAIT_FOR_SUBSCRIBERS
from mr_common.runner import REALTIME_PARAMS

__all__ = ['BRIDGE_PARAMS', 'MODES']

MODES = ('realtime', 'lockstep')

BRIDGE_PARAMS = (
    cp.Param('interface', 'slcan', 'python-can interface (slcan, socketcan, pcan, kvaser, ...)'),
    cp.Param('channel', '', 'python-can channel: a device path or pyserial URL for slcan '
             '(socket://HOST:PORT; unix:///PATH for a Unix socket), an interface name for '
             'socketcan'),
    cp.Param('bitrate', 500000, 'CAN bitrate (bit/s); 0 = leave the adapter as it is',
             range=(0, 1000000)),
    cp.Param('slcan_sleep_after_open_s', 0.0, 'slcan: wait after opening the serial port (s); '
             'some adapters need 2 s', range=(0.0, 10.0)),
    cp.Param('dbc_file', '', "CAN database ('' = the shipped mr_damper.dbc; a regular file of "
             'at most 1 MiB whose sensor signals decode to finite, rated values)'),
    cp.Param('ecu_secret_file', '', 'slcan over a TCP or Unix socket (virtual_ecu '
             "--secret-file): the shared secret that answers the line's challenge, a file of "
             "mode 0600 ('' = none)"),
    cp.Param('mode', 'realtime', 'realtime: the ECU clocks the loop; lockstep: the ECU steps on '
             'each answer (deterministic)', choices=MODES),
    cp.Param('loop_rate_hz', 1000.0, "the ECU's sample rate (Hz)", range=(10.0, 5000.0)),
    cp.Param('duration_s', 10.0, 'samples to run (s); 0 = until stopped', range=(0.0, 86400.0)),
    cp.Param('command_timeout_ms', 20.0, 'realtime: no valid command this long -> fail-safe '
             'command (ms)', range=(0.1, 60000.0)),
    cp.Param('lockstep_timeout_ms', 2000.0, 'lockstep: wait this long for an answer, then the '
             'fail-safe command (resend at half)', range=(1.0, 600000.0)),
    cp.Param('failsafe_current_A', 0.0, 'current of the fail-safe command (A)',
             range=(0.0, 100.0)),
    cp.Param('ecu_timeout_ms', 100.0, 'while the loop runs, no sensor frame this long: the '
             'ECU is silent (ERROR); before or after it, a gap this long is a WARN',
             range=(1.0, 60000.0)),
    cp.Param('ecu_idle_timeout_ms', 2000.0, 'before or after the loop (nothing depends on the '
             "ECU's frames then), no frame this long: the ECU is silent (ERROR; at least "
             'ecu_timeout_ms)', range=(1.0, 600000.0)),
    cp.Param('reconnect_period_s', 0.5, 'reopen a lost device this often (s)',
             range=(0.01, 60.0)),
    cp.Param('road', 'iso8608_C', "road class the estimator assumes ('iso8608_A'..'H')"),
    cp.Param('speed_m_per_s', 20.0, 'vehicle speed the estimator assumes (m/s)',
             range=(0.1, 100.0)),
    cp.Param('damper_yaml', '', 'damper model of the estimator, either family (its model: '
             "bouc_wen or spencer; '' = the shipped one)"),
    cp.Param('quarter_car_yaml', '', "vehicle of the estimator ('' = the shipped one)"),
    cp.Param('installation_ratio', 0.0, '0 = the value of quarter_car_yaml', range=(0.0, 5.0)),
    cp.Param('min_subscribers', 1, 'subscribers of damper/state to wait for', range=(0, 1000)),
    WAIT_FOR_SUBSCRIBERS,
    cp.Param('start_timeout_s', 30.0, 'how long to wait for them (s)', range=(0.0, 3600.0)),
    cp.Param('settle_s', 0.2, 'extra wait after the peers are matched (s)', range=(0.0, 60.0)),
    cp.Param('diagnostics_period_s', 1.0, 'period of the diagnostics report (s)',
             range=(0.05, 3600.0)),
    cp.Param('stats_file', '', "write the final report as JSON here ('' = no)"),
    cp.OVERWRITE,
    MAX_COMMAND_PUBLISHERS,
) + REALTIME_PARAMS
