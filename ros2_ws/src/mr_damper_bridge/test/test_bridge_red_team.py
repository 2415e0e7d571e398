# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The vehicle side's red-team cases (issue 26), one test each.

Lifecycle requests in any state and in a burst, an untrusted DBC, floods on the bus,
counters per activation, the virtual ECU's options and its line (one client, the
shared-secret challenge), ``--params-file`` that is no file, ``bridge_node --help``.
Wall-clock limits here are hang bounds only.
"""
import os
from pathlib import Path
import signal
import socket
import subprocess
import sys
import time

from bridge_support import FakeAdapter, kill, spin_for, start
from mr_damper_bridge import codec as c
import pytest

rclpy = pytest.importorskip('rclpy')


@pytest.fixture
def ros():
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes = []

    def make(**params):
        from mr_damper_bridge.bridge_node import BridgeNode
        from rclpy.parameter import Parameter
        base = {'min_subscribers': 0, 'settle_s': 0.0, 'duration_s': 0.0,
                'mode': 'realtime', 'diagnostics_period_s': 0.1}
        base.update(params)
        node = BridgeNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in base.items()])
        executor.add_node(node)
        nodes.append(node)
        return node

    yield make, executor, context, nodes
    for node in nodes:
        node.destroy_node()
    executor.shutdown()
    rclpy.try_shutdown(context=context)


def _state(node) -> str:
    return node._state_machine.current_state[1]


def _ask(client_node, executor, node_name, transition_id=0, label=''):
    """Call change_state; return success (None: no answer in 60 s, a hang bound)."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    client = client_node.create_client(ChangeState, f'/{node_name}/change_state')
    try:
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(ChangeState.Request(
            transition=Transition(id=transition_id, label=label)))
        spin_for(executor, 60.0, future.done)  # configure compiles the estimator
        return future.result().success if future.done() else None
    finally:
        client_node.destroy_client(client)


def test_every_lifecycle_request_is_answered_and_none_crashes(ros):
    from lifecycle_msgs.msg import Transition as T
    from lifecycle_msgs.srv import ChangeState
    make, executor, context, nodes = ros
    fake = FakeAdapter()
    try:
        node = make(channel=fake.path)
        other = rclpy.create_node('operator', context=context)
        executor.add_node(other)
        nodes.append(other)
        name = node.get_name()
        # unconfigured: activate, deactivate, the inactive and active shutdown ids
        for tid in (T.TRANSITION_ACTIVATE, T.TRANSITION_DEACTIVATE,
                    T.TRANSITION_INACTIVE_SHUTDOWN, T.TRANSITION_ACTIVE_SHUTDOWN, 99):
            assert _ask(other, executor, name, tid) is False, tid
        assert _ask(other, executor, name, label='activate') is False
        assert _state(node) == 'unconfigured'
        assert _ask(other, executor, name, T.TRANSITION_CONFIGURE) is True
        assert _ask(other, executor, name, T.TRANSITION_CONFIGURE) is False  # again
        assert _ask(other, executor, name, label='activate') is True
        assert _ask(other, executor, name, T.TRANSITION_CONFIGURE) is False  # while active
        assert _ask(other, executor, name, T.TRANSITION_CLEANUP) is False
        # a burst of 10 requests at once (the service's queue depth), valid and not:
        # every one answered
        client = other.create_client(ChangeState, f'/{name}/change_state')
        ids = [T.TRANSITION_CONFIGURE, T.TRANSITION_ACTIVATE, T.TRANSITION_CLEANUP,
               T.TRANSITION_UNCONFIGURED_SHUTDOWN, 77] * 2
        futures = [client.call_async(ChangeState.Request(transition=T(id=i))) for i in ids]
        assert spin_for(executor, 20.0, lambda: all(f.done() for f in futures))
        assert not any(f.result().success for f in futures)
        assert _state(node) == 'active' and not node.done.done()
        # lifecycle_drive's shutdown from active: the id valid there (7), the run ends
        from mr_damper_bridge.lifecycle_drive import change_state
        ok, state = change_state(other, name, ['shutdown'], 10.0, executor)
        assert ok and state == 'finalized', state
        assert spin_for(executor, 5.0, node.done.done) and node.exit_code == 0
        commands = [fake.codec.check(i, d, c.FrameCounts(), {}) for i, d in fake.frames]
        assert commands[-1][1]['Mode'] == c.MODE_FAILSAFE  # the last word: fail-safe
    finally:
        fake.close()


def test_deactivate_then_activate_counts_per_activation(ros):
    from rclpy.lifecycle import TransitionCallbackReturn as R
    make, executor, _context, _nodes = ros
    fake = FakeAdapter()
    try:
        node = make(channel=fake.path)
        assert node.trigger_configure() == R.SUCCESS and node.trigger_activate() == R.SUCCESS
        assert spin_for(executor, 5.0, lambda: node.phase == 'running')

        def feed(n):
            for _ in range(n):
                fake.write(fake.sensors())
                spin_for(executor, 0.003)

        feed(40)
        assert spin_for(executor, 5.0, lambda: node.counts.accepted == 40)
        sent = len(fake.frames)
        assert node.trigger_deactivate() == R.SUCCESS
        assert spin_for(executor, 2.0, lambda: len(fake.frames) > sent)
        last = fake.codec.check(*fake.frames[-1], c.FrameCounts(), {})
        assert last[1]['Mode'] == c.MODE_FAILSAFE
        assert node.trigger_activate() == R.SUCCESS
        assert spin_for(executor, 5.0, lambda: node.phase == 'running')
        feed(25)
        assert spin_for(executor, 5.0, lambda: node.counts.accepted == 25)
        r = node.report()
        assert r['activations'] == 2 and r['counters_since'] == 'activation'
        assert r['bridge.frames_rx'] == 25 and r['steps'] == 24  # this activation's only
    finally:
        fake.close()


def _dbc_cases(tmp_path: Path) -> dict:
    shipped = c.default_dbc_path().read_text()
    scale = tmp_path / 'scale.dbc'
    scale.write_text(shipped.replace('(0.0095768066406250,-19.61330)', '(1e308,0)'))
    milli = tmp_path / 'milli.dbc'  # stroke in mm where the contract says m
    milli.write_text(shipped.replace('(0.0000366210937500,-0.0750)', '(0.0366210937500,-75.0)'))
    fifo = tmp_path / 'fifo.dbc'
    os.mkfifo(fifo)
    big = tmp_path / 'big.dbc'
    with open(big, 'wb') as out:
        out.truncate(50 * 2 ** 20)  # 50 MB (sparse)
    return {scale: 'not finite', milli: 'beyond the rated', fifo: 'not a regular file',
            big: 'more than the'}


def test_an_untrusted_dbc_is_refused_at_configure_in_one_line(ros, tmp_path):
    from rclpy.lifecycle import TransitionCallbackReturn as R
    make, _executor, _context, _nodes = ros
    for path, words in _dbc_cases(tmp_path).items():
        node = make(channel='/dev/null', dbc_file=str(path))
        begun = time.monotonic()
        assert node.trigger_configure() == R.FAILURE
        assert time.monotonic() - begun < 10.0  # a FIFO once hung here for good
        assert words in node.configure_error and '\n' not in node.configure_error, \
            node.configure_error
        assert _state(node) == 'unconfigured'


def test_a_flood_of_sensor_frames_cannot_speed_up_the_loop_and_is_visible(ros):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.lifecycle import TransitionCallbackReturn as R
    make, executor, context, nodes = ros
    fake = FakeAdapter()
    try:
        # 10 Hz: a burst of 300 frames is a flood on any host
        node = make(channel=fake.path, loop_rate_hz=10.0, ecu_timeout_ms=60000.0)
        messages = []
        watcher = rclpy.create_node('watcher', context=context)
        watcher.create_subscription(DiagnosticArray, '/diagnostics', lambda m: messages.extend(
            s.message for s in m.status), 50)
        executor.add_node(watcher)
        nodes.append(watcher)
        assert node.trigger_configure() == R.SUCCESS and node.trigger_activate() == R.SUCCESS
        assert spin_for(executor, 5.0, lambda: node.phase == 'running')
        begun = time.monotonic()
        fake.write(b''.join(fake.sensors() for _ in range(300)))
        fake.write(b't7FF80000000000000000\r' * 300)  # and foreign ids
        assert spin_for(executor, 10.0, lambda: node.counts.rx >= 600)
        elapsed = time.monotonic() - begun
        spin_for(executor, 0.5)
        steps = node.stats.steps
        assert steps <= 8 + (elapsed + 0.5) * 10 / 0.95 + 1, (steps, elapsed)
        r = node.bridge_report()
        assert r['overrun'] >= 300 - steps - 9 and r['unknown_id'] == 300
        # the level is raised (WARN at least: here ERROR already, no controller answers)
        assert spin_for(executor, 5.0, lambda: any('over the rate' in m and 'dropped' in m
                                                   for m in messages)), messages[-3:]
    finally:
        fake.close()


def _ecu(tmp_path, *extra, timeout=30):
    return subprocess.run([sys.executable, '-m', 'mr_damper_bridge.virtual_ecu', *extra],
                          capture_output=True, text=True, timeout=timeout, cwd=tmp_path)


@pytest.mark.parametrize('args,words', [
    (['--tcp', '99999'], '--tcp 99999 is not allowed'),
    (['--duration', '1e12'], '--duration'),
    (['--status-every', '0'], '--status-every 0 is not allowed'),
    (['--rate', 'nan'], '--rate nan is not allowed'),
    (['--flood-hz', '-5'], '--flood-hz -5.0 is not allowed'),
    (['--secret-file', 'x'], 'applies to --tcp or --unix only'),
    (['--unix', 'ecu.sock'], 'must be absolute'),
    (['--unix', '/no/such/folder/ecu.sock'], "no folder '/no/such/folder'"),
    (['--unix', '/tmp/' + 'x' * 120], 'at most 107 bytes'),
    (['--tcp', '5000', '--unix', '/tmp/ecu.sock'], 'give one')])
def test_virtual_ecu_refuses_bad_options_in_one_line(tmp_path, args, words):
    out = _ecu(tmp_path, *args)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and words in lines[0], out.stderr


def test_virtual_ecu_never_removes_a_file_it_did_not_create(tmp_path):
    precious = tmp_path / 'precious.txt'
    precious.write_text('keep me')
    other = tmp_path / 'other_link'
    other.symlink_to(precious)
    for option in ('--link', '--unix'):
        out = _ecu(tmp_path, option, str(precious))
        assert out.returncode == 2 and 'never removed' in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1, out.stderr
        assert precious.read_text() == 'keep me'
        out = _ecu(tmp_path, option, str(other))
        assert out.returncode == 2 and other.is_symlink() and precious.read_text() == 'keep me'


def test_the_unix_line_replaces_only_a_stale_socket_and_removes_only_its_own():
    """A crashed ECU's socket is replaced; at close a file that took its place stays."""
    import stat
    import tempfile
    from mr_damper_bridge.ecu_port import EcuPort, unix_path_problem
    folder = Path(tempfile.mkdtemp(prefix='ecu'))
    path = folder / 'ecu.sock'
    try:
        crashed = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        crashed.bind(str(path))  # its file stays after close, as after a SIGKILL
        crashed.close()
        assert unix_path_problem(str(path)) is None
        port = EcuPort(unix_path=str(path))
        assert port.path == f'unix://{path}'
        assert stat.S_IMODE(os.lstat(path).st_mode) == 0o600
        assert 'another process serves' in unix_path_problem(str(path))
        port.close()
        assert not path.exists()                        # its own socket: removed
        port = EcuPort(unix_path=str(path))
        path.unlink()
        path.write_text('kept')                        # someone else's file took its place
        port.close()
        assert path.read_text() == 'kept'
    finally:
        for entry in folder.iterdir():
            entry.unlink()
        folder.rmdir()


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def _connect(address, seconds=20.0) -> socket.socket:
    """Connect to a TCP port (an int) or a Unix socket (a path), retrying while it starts."""
    deadline = time.monotonic() + seconds
    while True:
        try:
            if isinstance(address, int):
                return socket.create_connection(('127.0.0.1', address), timeout=5.0)
            sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            sock.settimeout(5.0)
            try:
                sock.connect(str(address))
            except OSError:
                sock.close()
                raise
            return sock
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def _line(sock) -> bytes:
    """Return one line from ``sock`` (b'' or what came if the peer closed it)."""
    data = b''
    while not data.endswith(b'\r'):
        try:
            chunk = sock.recv(1)
        except ConnectionResetError:  # closed with our bytes unread: a reset
            chunk = b''
        if not chunk:
            return data
        data += chunk
    return data


def _closed(sock) -> bool:
    """Return whether the peer closed ``sock`` (within 5 s)."""
    sock.settimeout(5.0)
    try:
        return sock.recv(100) == b''
    except ConnectionResetError:
        return True


@pytest.mark.parametrize('line', ['tcp', 'unix'])
def test_the_ecu_line_serves_one_client_and_checks_the_secret(tmp_path, line):
    """TCP and Unix socket alike: one client keeps the line; the secret is checked."""
    import stat
    import tempfile
    from mr_damper_bridge.bus import open_bus
    from mr_damper_bridge.line_auth import answer_line
    # a socket path has at most 107 bytes: a short folder of its own, not tmp_path
    folder = Path(tempfile.mkdtemp(prefix='ecu'))
    if line == 'tcp':
        address = _free_port()
        option, url = ['--tcp', str(address)], f'socket://127.0.0.1:{address}'
    else:
        address = folder / 'ecu.sock'
        option, url = ['--unix', str(address)], f'unix://{address}'
    secret_file = tmp_path / 'secret'
    secret_file.write_bytes(b'0123456789abcdef0123456789abcdef')
    secret_file.chmod(0o644)
    refused = _ecu(tmp_path, *option, '--secret-file', str(secret_file))
    assert refused.returncode == 2 and 'chmod 600' in refused.stderr
    secret_file.chmod(0o600)
    ecu = start([sys.executable, '-m', 'mr_damper_bridge.virtual_ecu', *option,
                 '--secret-file', str(secret_file), '--duration', '60'], tmp_path / 'ecu.log')
    try:
        first = _connect(address)
        if line == 'unix':  # its owner's only, and not to be taken by a second ECU
            assert stat.S_IMODE(os.lstat(address).st_mode) == 0o600
            again = _ecu(tmp_path, *option)
            assert again.returncode == 2 and 'another process serves' in again.stderr
        first.sendall(b'H\r')
        nonce = _line(first)
        assert nonce.startswith(b'N') and len(nonce) == 34
        first.sendall(answer_line(secret_file.read_bytes(), nonce[1:-1]) + b'V\r')
        assert _line(first).startswith(b'V')           # authenticated: an slcan adapter
        second = _connect(address)                      # the line is taken: closed at once
        assert _closed(second)
        first.sendall(b'V\r')
        assert _line(first).startswith(b'V')           # the first keeps the line
        first.close()
        deadline = time.monotonic() + 20.0  # until the ECU has seen the first one go
        while True:
            wrong = _connect(address)
            try:
                wrong.sendall(b'H\r')
            except OSError:
                pass
            nonce = _line(wrong)
            if nonce.startswith(b'N') or time.monotonic() > deadline:
                break
            wrong.close()
        assert nonce.startswith(b'N'), nonce
        wrong.sendall(answer_line(b'not the secret at all!', nonce[1:-1]) + b'V\r')
        assert _closed(wrong)                           # a wrong answer: closed
        with pytest.raises(ValueError):                 # the bridge without the secret
            open_bus('slcan', url, handshake_s=1.0)
        bus = open_bus('slcan', url, handshake_s=2.0, secret=secret_file.read_bytes())
        assert bus.recv(2.0) is not None                # frames flow
        bus.shutdown()
    finally:
        kill(ecu, signal.SIGTERM)
    log = (tmp_path / 'ecu.log').read_text()
    assert 'refused a second client' in log and 'wrong answer' in log
    assert list(folder.iterdir()) == []                 # the ECU removed its own socket
    folder.rmdir()


@pytest.mark.parametrize('prog', ['mr_damper_bridge.bridge_node',
                                  'mr_damper_plant.nodes.plant_node'])
@pytest.mark.parametrize('kind', ['zero', 'fifo', 'big'])
def test_a_params_file_that_is_no_file_is_refused_before_rcl(tmp_path, prog, kind):
    path = {'zero': Path('/dev/zero'), 'fifo': tmp_path / 'p.yaml',
            'big': tmp_path / 'big.yaml'}[kind]
    if kind == 'fifo':
        os.mkfifo(path)
    elif kind == 'big':
        path.write_text('a: 1\n' * 300000)
    out = subprocess.run([sys.executable, '-m', prog, '--ros-args', '--params-file',
                          str(path)], capture_output=True, text=True, timeout=60)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and '--params-file' in lines[0], out.stderr


def test_bridge_node_help_lists_its_parameters():
    out = subprocess.run([sys.executable, '-m', 'mr_damper_bridge.bridge_node', '--help'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    for name in ('interface', 'channel', 'dbc_file', 'ecu_secret_file', 'mode',
                 'max_command_publishers', 'realtime_priority'):
        assert f'  {name} (default' in out.stdout, name
