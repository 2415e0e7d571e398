# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The CAN database of the corner and its end-to-end protection, free of ROS.

Three frames (``config/mr_damper.dbc``, read with cantools):

==============  ======  ===  ===================================================
frame           id      dlc  content
==============  ======  ===  ===================================================
DamperCommand   0x110   4    coil current command (mA), mode normal/fail-safe
DamperStatus    0x120   8    measured coil current (mA), fault bits, coil temp
CornerSensors   0x130   8    body and wheel acceleration, stroke: 12-bit counts
==============  ======  ===  ===================================================

Each frame has the usual end-to-end protection of a chassis bus (AUTOSAR E2E
profile 1 style): byte 0 is a CRC-8 SAE J1850 (polynomial 0x1D, initial value
and final XOR 0xFF) over the data id (the frame id, 2 bytes little-endian)
followed by bytes 1..DLC-1, and the low nibble of byte 1 a 4-bit rolling
counter. A receiver drops a frame whose CRC is wrong, whose counter repeats
or skips (it then resynchronises on it), whose length is wrong, whose id it
does not know, or whose sensor counts are 0 or 4095 (the converter is
saturated or the wire broken). No frame carries body velocity or damper
force: the bridge estimates them (:mod:`.estimator`).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path
import stat
from typing import Any

__all__ = ['crc8_j1850', 'CounterCheck', 'CanCodec', 'FrameCounts', 'default_dbc_path',
           'current_to_mA', 'COMMAND', 'STATUS', 'SENSORS', 'MODE_NORMAL', 'MODE_FAILSAFE',
           'RAW_MIN', 'RAW_MAX', 'FAULT_BITS', 'MAX_DBC_BYTES', 'SENSOR_LIMITS', 'read_dbc']

COMMAND, STATUS, SENSORS = 'DamperCommand', 'DamperStatus', 'CornerSensors'
MODE_NORMAL, MODE_FAILSAFE = 0, 1
#: Valid converter counts of a 12-bit sensor signal; 0 and 4095 mean out of range.
RAW_MIN, RAW_MAX = 1, 4094
#: Fault signals of DamperStatus.
FAULT_BITS = ('FaultOpenCoil', 'FaultOverTemp', 'FaultCmdTimeout', 'FaultCmdInvalid')
SENSOR_SIGNALS = ('BodyAccel', 'WheelAccel', 'Stroke')
#: Largest CAN database read (bytes): a damper corner's is 2.5 kB; a vehicle's a few 100 kB.
MAX_DBC_BYTES = 1 << 20
#: Largest physical value (absolute) a sensor signal may decode to: the widest parts a
#: damper corner uses (a +-20 g body and +-200 g wheel accelerometer, 0.5 m of stroke), so
#: a scale slip (1e308, mm for m) is refused at configure, not met as inf in the loop.
SENSOR_LIMITS = {'BodyAccel': 20 * 9.80665, 'WheelAccel': 200 * 9.80665, 'Stroke': 0.5}


def read_dbc(path: Path, limit: int = MAX_DBC_BYTES) -> str:
    """
    Return the text of a CAN database, or raise ValueError saying why not (one line).

    Opened without blocking and checked to be a regular file of at most ``limit`` bytes
    before a byte is read: a FIFO, a device or a 50 MB file is refused at once instead of
    hanging the configure transition.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, 'O_CLOEXEC', 0))
    except OSError as exc:
        raise ValueError(f'cannot open the CAN database {str(path)!r}: {exc.strerror}'
                         ) from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ValueError(f'the CAN database {str(path)!r} is not a regular file')
        if info.st_size > limit:
            raise ValueError(f'the CAN database {str(path)!r} has {info.st_size} bytes, more '
                             f'than the {limit} allowed')
        data = os.read(fd, limit + 1)
    finally:
        os.close(fd)
    if len(data) > limit:  # grew while read
        raise ValueError(f'the CAN database {str(path)!r} is over {limit} bytes')
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError:
        return data.decode('latin-1')  # DBC files from vendor tools are often cp1252


def _check_signals(messages: dict[str, Any], path: Path) -> None:
    """Refuse a database whose signals decode to non-finite or out-of-rating values."""
    for message in messages.values():
        for sig in message.signals:
            scale, offset = float(sig.scale), float(sig.offset)
            top = float(2 ** sig.length - 1)
            ends = (offset, top * scale + offset)
            if not all(math.isfinite(v) for v in (scale, offset, *ends)) or scale == 0.0:
                raise ValueError(f'CAN database {str(path)!r}: signal {message.name}.'
                                 f'{sig.name} has scale {scale!r}, offset {offset!r}: its '
                                 'values are not finite (or it has no scale)')
            limit = SENSOR_LIMITS.get(sig.name) if message.name == SENSORS else None
            if limit is not None:
                low, high = (RAW_MIN * scale + offset, RAW_MAX * scale + offset)
                if max(abs(low), abs(high)) > limit:
                    raise ValueError(f'CAN database {str(path)!r}: signal {sig.name} decodes '
                                     f'to [{min(low, high):g}, {max(low, high):g}], beyond '
                                     f'the rated +-{limit:g} of the sensor: check its scale '
                                     'and offset (SI units)')


def _table() -> tuple[int, ...]:
    out = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        out.append(crc)
    return tuple(out)


_CRC_TABLE = _table()


def crc8_j1850(data: bytes, crc: int = 0xFF) -> int:
    """CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xorout 0xFF) of ``data``; '123456789' -> 0x4B."""
    for byte in data:
        crc = _CRC_TABLE[crc ^ byte]
    return crc ^ 0xFF


def current_to_mA(current_A: float) -> int:
    """Round a current (A) to the whole milliamperes a command carries (half away from 0)."""
    value = float(current_A) * 1000.0
    return int(value + 0.5) if value >= 0 else -int(-value + 0.5)


def default_dbc_path() -> Path:
    """``mr_damper.dbc``: in the source tree, else the installed share directory."""
    here = Path(__file__).resolve().parent.parent / 'config' / 'mr_damper.dbc'
    if here.is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('mr_damper_bridge')) / 'config' / 'mr_damper.dbc'
    except Exception:  # noqa: BLE001 - not installed with ament: the source path says why
        return here


class CounterCheck:
    """
    A receiver's view of one rolling counter: 'ok', 'repeated' or 'skipped'.

    The first frame, and the frame after a repeated or skipped one, set the
    expectation (resynchronisation), so a restarted sender costs one drop.
    """

    def __init__(self, modulo: int = 16) -> None:
        self.modulo = modulo
        self.last: int | None = None

    def check(self, counter: int) -> str:
        last, self.last = self.last, counter
        if last is None:
            return 'ok'
        if counter == last:
            return 'repeated'
        return 'ok' if counter == (last + 1) % self.modulo else 'skipped'

    def reset(self) -> None:
        self.last = None


@dataclass
class FrameCounts:
    """Frames a receiver dropped, by reason (every field a count)."""

    rx: int = 0
    accepted: int = 0
    unknown_id: int = 0
    bad_length: int = 0
    crc_errors: int = 0
    counter_repeated: int = 0
    counter_skipped: int = 0
    out_of_range: int = 0

    @property
    def counter_errors(self) -> int:
        return self.counter_repeated + self.counter_skipped

    @property
    def dropped(self) -> int:
        return self.rx - self.accepted

    def as_dict(self) -> dict[str, int]:
        return {'frames_rx': self.rx, 'accepted': self.accepted, 'unknown_id': self.unknown_id,
                'bad_length': self.bad_length, 'crc_errors': self.crc_errors,
                'counter_errors': self.counter_errors,
                'counter_repeated': self.counter_repeated,
                'counter_skipped': self.counter_skipped, 'out_of_range': self.out_of_range,
                'dropped': self.dropped}


class CanCodec:
    """
    Encode and check the corner's frames with the DBC (cantools).

    Parameters
    ----------
    dbc_path : str or Path, optional
        Database to load (default: the shipped ``mr_damper.dbc``). Another
        damper driver's database works if it names the same frames and
        signals (see the README, "On a vehicle").

    """

    def __init__(self, dbc_path: str | Path | None = None) -> None:
        import cantools  # the DBC parser: loaded with the codec only
        path = Path(dbc_path) if dbc_path else default_dbc_path()
        text = read_dbc(path)
        try:
            self.db = cantools.database.load_string(text, database_format='dbc')
        except Exception as exc:  # noqa: BLE001 - cantools raises many kinds on a bad file
            raise ValueError(f'cannot load the CAN database {str(path)!r}: '
                             f'{type(exc).__name__}: {" ".join(str(exc).split())[:200]}'
                             ) from None
        self.path = path
        try:
            self.messages = {name: self.db.get_message_by_name(name)
                             for name in (COMMAND, STATUS, SENSORS)}
        except KeyError as exc:
            raise ValueError(f'CAN database {str(path)!r} lacks frame {exc}') from None
        _check_signals(self.messages, path)
        self.by_id = {m.frame_id: m for m in self.messages.values()}
        self.ids = {name: m.frame_id for name, m in self.messages.items()}
        self._data_id = {m.frame_id: m.frame_id.to_bytes(2, 'little')
                         for m in self.messages.values()}
        sensors = self.messages[SENSORS]
        #: (scale, offset) of each sensor signal: physical = raw * scale + offset.
        self.sensor_scale = {name: (float(sensors.get_signal_by_name(name).scale),
                                    float(sensors.get_signal_by_name(name).offset))
                             for name in SENSOR_SIGNALS}

    def encode(self, name: str, raw: dict[str, int], counter: int) -> bytes:
        """Frame ``name`` from raw (integer) signal values, with counter and CRC."""
        message = self.messages[name]
        values = {s.name: 0 for s in message.signals}
        values.update(raw)
        values['Counter'] = counter & 0x0F
        values['CRC'] = 0
        data = bytearray(message.encode(values, scaling=False, strict=False))
        data[0] = crc8_j1850(self._data_id[message.frame_id] + bytes(data[1:]))
        return bytes(data)

    def check(self, frame_id: int, data: bytes, counts: FrameCounts,
              counters: dict[int, CounterCheck]) -> tuple[str, dict[str, int]] | None:
        """
        (frame name, raw signal values) of a valid frame, or None (counted in ``counts``).

        The counter is checked after the CRC, so a corrupted frame does not
        move the expectation.
        """
        counts.rx += 1
        message = self.by_id.get(frame_id)
        if message is None:
            counts.unknown_id += 1
            return None
        data = bytes(data)
        if len(data) != message.length:
            counts.bad_length += 1
            return None
        if crc8_j1850(self._data_id[frame_id] + data[1:]) != data[0]:
            counts.crc_errors += 1
            return None
        raw: dict[str, Any] = message.decode(data, scaling=False, decode_choices=False)
        verdict = counters.setdefault(frame_id, CounterCheck()).check(int(raw['Counter']))
        if verdict == 'repeated':
            counts.counter_repeated += 1
            return None
        if verdict == 'skipped':
            counts.counter_skipped += 1
            return None
        if message.name == SENSORS and not all(RAW_MIN <= raw[s] <= RAW_MAX
                                               for s in SENSOR_SIGNALS):
            counts.out_of_range += 1
            return None
        counts.accepted += 1
        return message.name, {k: int(v) for k, v in raw.items()}

    def physical(self, raw: dict[str, int]) -> tuple[float, float, float]:
        """(body acceleration m/s^2, wheel acceleration m/s^2, stroke m) of sensor counts."""
        out = []
        for name in SENSOR_SIGNALS:
            scale, offset = self.sensor_scale[name]
            out.append(raw[name] * scale + offset)
        return out[0], out[1], out[2]
