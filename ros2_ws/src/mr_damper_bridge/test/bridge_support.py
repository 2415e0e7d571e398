# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Helpers of the bridge tests: a scripted slcan adapter on a pty, processes, spinning.

:class:`FakeAdapter` is the device end of a pseudo-terminal that answers the
slcan commands as an adapter does and lets a test write any bytes (good
frames, garbage, truncated lines) the bridge then reads.
"""
import os
from pathlib import Path
import select
import signal
import subprocess
import sys
import threading
import time
import tty

from mr_damper_bridge import codec as c
from mr_damper_bridge.slcan import frame_line, SlcanDevice


class FakeAdapter:
    """A pty whose device end speaks slcan (``answer=False``: says nothing, no adapter)."""

    def __init__(self, answer: bool = True) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        self.device = SlcanDevice()
        self.answer = answer
        self.frames = []
        self.codec = c.CanCodec()
        self.counter = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.02)
            if not ready:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            frames, reply = self.device.feed(data)
            self.frames.extend(frames)
            if self.answer and reply:
                os.write(self.master, reply)

    def write(self, data: bytes) -> None:
        os.write(self.master, data)

    def sensors(self, raw=None, counter=None) -> bytes:
        """Return one CornerSensors line (next counter unless given)."""
        values = {'BodyAccel': 2050, 'WheelAccel': 2040, 'Stroke': 2048}
        values.update(raw or {})
        if counter is None:
            counter = self.counter
            self.counter = (self.counter + 1) & 0x0F
        data = self.codec.encode(c.SENSORS, values, counter)
        return frame_line(self.codec.ids[c.SENSORS], data)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(1.0)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass


def spin_for(executor, seconds: float, until=None) -> bool:
    """Spin ``executor`` for ``seconds`` or until ``until()`` is true (returned)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
        if until is not None and until():
            return True
    return until() if until is not None else True


def start(cmd, log: Path, env=None) -> subprocess.Popen:
    """Start a process in its own process group, output to ``log``."""
    with open(log, 'w') as out:
        return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)


def kill(proc: subprocess.Popen, sig=signal.SIGKILL) -> None:
    """Signal the process group of ``proc`` and reap it."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(5)


def ecu_command(link: Path, *extra: str) -> list:
    """Run the virtual ECU with this interpreter (realtime, 60 s of road)."""
    return [sys.executable, '-m', 'mr_damper_bridge.virtual_ecu', '--duration', '60',
            '--link', str(link), *extra]


def wait_for(path: Path, seconds: float = 20.0) -> None:
    deadline = time.monotonic() + seconds
    while not path.is_symlink():
        if time.monotonic() > deadline:
            raise TimeoutError(f'{path} did not appear')
        time.sleep(0.05)
