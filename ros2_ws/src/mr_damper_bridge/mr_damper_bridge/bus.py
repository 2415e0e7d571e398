# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The CAN bus of the bridge, free of ROS: open a python-can bus, read it on a thread.

:func:`open_bus` opens any python-can interface (an slcan adapter must answer the
version request); :class:`BusReader` reads frames on a thread of its own, hands each
data frame to a callback, counts lines that are no frame (*garbage*) and bus errors,
and reopens a lost device every ``reconnect_period_s``. Frames are never interpreted
here: the DBC and its end-to-end checks are :mod:`.codec`'s.
"""
from __future__ import annotations

import threading
import time
from typing import Any, Callable

__all__ = ['open_bus', 'BusReader', 'one_line']


def one_line(exc: BaseException) -> str:
    """Return an exception's text on one line (its type's name if it has none)."""
    return ' '.join(str(exc).split()) or type(exc).__name__


def open_bus(interface: str, channel: str, bitrate: int = 0, sleep_after_open_s: float = 0.0,
             handshake_s: float = 1.0, secret: bytes | None = None) -> Any:
    """
    Open a python-can bus, or raise ValueError with one line saying why not.

    An slcan channel must answer the version request (``V``) within
    ``handshake_s``: a path that exists but is no CAN adapter is refused. Besides a
    device path and pyserial's URLs, an slcan channel may be ``unix://PATH`` (a Unix
    socket, :mod:`.protocol_unix`). ``secret``: answer the line's challenge first
    (:mod:`.line_auth`; slcan only).
    """
    import can  # python-can: loaded by the bridge only, not by every mr_damper_bridge user
    if interface not in can.VALID_INTERFACES:
        raise ValueError(f'unknown CAN interface {interface!r}: one of '
                         f"{', '.join(sorted(can.VALID_INTERFACES))}")
    if not channel:
        raise ValueError(f'no channel given for interface {interface!r} (parameter channel)')
    kwargs: dict[str, Any] = {'interface': interface, 'channel': channel}
    if bitrate:
        kwargs['bitrate'] = bitrate
    if interface == 'slcan':
        kwargs['sleep_after_open'] = sleep_after_open_s
        kwargs['secret'] = secret
    elif secret is not None:
        raise ValueError('a line secret applies to slcan over a socket (TCP or Unix) only, '
                         f'not to {interface}')
    try:
        if interface == 'slcan':  # python-can's slcan bus with a chunked reader (slcan_host)
            from .protocol_unix import register
            from .slcan_host import BulkSlcanBus
            register()  # pyserial opens unix:// URLs
            bus = BulkSlcanBus(**{k: v for k, v in kwargs.items() if k != 'interface'})
        else:
            bus = can.Bus(**kwargs)
    except Exception as exc:  # noqa: BLE001 - python-can raises many kinds; one line for all
        raise ValueError(f'cannot open {interface} channel {channel!r}: {one_line(exc)}'
                         ) from None
    if interface == 'slcan':
        try:
            version = bus.get_version(handshake_s)
        except Exception as exc:  # noqa: BLE001 - the line is not an adapter
            version = (None, None)
            why = one_line(exc)
        else:
            why = f'no answer to the version request within {handshake_s:g} s'
        if version[0] is None:
            _close(bus)
            raise ValueError(f'{channel!r} is not an slcan CAN adapter: {why}')
    return bus


def _close(bus: Any) -> None:
    try:
        bus.shutdown()
    except Exception:  # noqa: BLE001 - the device may be gone already
        pass


class BusReader:
    """
    Read a bus on a thread; reopen it when it is lost.

    Parameters
    ----------
    bus : python-can bus
        Opened by :func:`open_bus`.
    reopen : callable
        ``reopen()`` returns a new bus or raises ValueError (the device is still gone).
    on_frame : callable
        ``on_frame(frame_id, data)`` for each data frame (called on the reader thread).
    on_event : callable
        ``on_event(kind, text)`` with kind ``'garbage'``, ``'error'`` or ``'reopened'``.
    reconnect_period_s : float
        How often a lost device is reopened (s).

    """

    def __init__(self, bus: Any, reopen: Callable[[], Any],
                 on_frame: Callable[[int, bytes], None], on_event: Callable[[str, str], None],
                 reconnect_period_s: float) -> None:
        self.bus: Any = bus
        self._reopen = reopen
        self._on_frame = on_frame
        self._on_event = on_event
        self._period_s = reconnect_period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='can_reader', daemon=True)
        self._thread.start()

    def send(self, message: Any) -> bool:
        """Send a ``can.Message``; False if the bus is lost or the send failed (say why)."""
        bus = self.bus
        if bus is None:
            return False
        try:
            bus.send(message)
        except Exception as exc:  # noqa: BLE001 - counted; the reader reopens a lost device
            self._on_event('send_error', one_line(exc))
            return False
        return True

    def close(self, timeout_s: float = 2.0) -> bool:
        """Stop the thread and close the bus; False if the thread did not stop in time."""
        self._stop.set()
        stopped = True
        if self._thread is not threading.current_thread():
            self._thread.join(timeout_s)
            stopped = not self._thread.is_alive()
        bus, self.bus = self.bus, None
        if bus is not None:
            _close(bus)
        return stopped

    def _run(self) -> None:
        import can  # python-can: see open_bus
        next_try = 0.0
        while not self._stop.is_set():
            bus = self.bus
            if bus is None:
                now = time.monotonic()
                if now < next_try:
                    self._stop.wait(min(0.05, next_try - now))
                    continue
                next_try = now + self._period_s
                try:
                    bus = self._reopen()
                except ValueError:
                    continue
                if self._stop.is_set():  # closed while reopening: the new bus is ours
                    _close(bus)
                    return
                self.bus = bus
                self._on_event('reopened', '')
                continue
            try:
                msg = bus.recv(0.05)
            except (ValueError, IndexError, UnicodeDecodeError) as exc:
                self._on_event('garbage', f'a line that is no CAN frame ({one_line(exc)})')
                continue
            except (can.CanError, OSError) as exc:
                if isinstance(exc.__cause__, UnicodeDecodeError) and hasattr(bus, '_buffer'):
                    # python-can 4.6.1's slcan reader keeps an undecodable byte in its line
                    # buffer and fails on every later read; drop the line and go on.
                    bus._buffer.clear()
                    self._on_event('garbage', 'a line with non-ASCII bytes')
                    continue
                if self._stop.is_set():
                    return
                self.bus = None
                _close(bus)
                self._on_event('error', one_line(exc))
                continue
            if msg is None or msg.is_error_frame or msg.is_remote_frame:
                continue
            self._on_frame(msg.arbitration_id, bytes(msg.data))
