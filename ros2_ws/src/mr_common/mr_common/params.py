# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Node parameters: declaration with descriptors and ranges, one-line errors.

:func:`declare_parameters` declares a node's :class:`Param` set and turns
every wrong value into one :class:`NodeParameterError` line naming the
parameter and what is allowed; :func:`check_unknown_parameters` refuses
misspelt names, which ROS would otherwise ignore silently.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from . import safe_yaml

__all__ = ['NodeParameterError', 'Param', 'check_params_files', 'declare_parameters',
           'check_unknown_parameters', 'existing_file', 'node_key_matches',
           'check_params_file_keys', 'params_files',
           'OVERWRITE', 'output_file', 'freeze_use_sim_time', 'USE_SIM_TIME_FIXED']


class NodeParameterError(ValueError):
    """A node parameter is invalid; the message is one line naming it and what is allowed."""


@dataclass(frozen=True)
class Param:
    """
    A node parameter: name, default, description, and a range or allowed strings.

    The default's type is the parameter's type; the range is numeric (inclusive), the
    allowed strings a tuple.
    """

    name: str
    default: Any
    description: str
    range: tuple[float, float] | None = None  # noqa: A003 - public field name (Param(range=...))
    choices: tuple[str, ...] | None = None
    read_only: bool = True

    def descriptor(self) -> ParameterDescriptor:
        desc = ParameterDescriptor(name=self.name, description=self.description,
                                   read_only=self.read_only)
        if self.range is not None:
            lo, hi = self.range
            if isinstance(self.default, bool):
                raise TypeError(f'{self.name}: a bool parameter takes no range')
            if isinstance(self.default, int):
                desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
            else:
                desc.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                                to_value=float(hi), step=0.0)]
            desc.additional_constraints = f'in [{lo}, {hi}]'
        if self.choices is not None:
            desc.additional_constraints = 'one of: ' + ', '.join(self.choices)
        if self.read_only:  # say why a `ros2 param set` is refused
            desc.additional_constraints = (desc.additional_constraints + '; ' if
                                           desc.additional_constraints else '') + \
                "read-only: set at start (it shapes the node's topics, model or process)"
        return desc

    def allowed(self) -> str:
        if self.choices is not None:
            return 'one of [' + ', '.join(self.choices) + ']'
        if self.range is not None:
            return f'in [{self.range[0]}, {self.range[1]}]'
        return f'a {type(self.default).__name__}'


_TYPE_WORDS = {bool: 'a bool', int: 'an integer', float: 'a double', str: 'a string'}


def declare_parameters(node: Any, params: Sequence[Param]) -> dict[str, Any]:
    """
    Declare ``params`` on ``node`` with descriptors; return {name: value}.

    An integer given for a double parameter (``-p rate:=500``) is taken as a
    double, and for a string parameter (``-p cpu_affinity:=1``, which YAML reads as
    a number) as its text. Anything else that does not fit raises :class:`NodeParameterError`
    with one line: ``parameter 'NAME' = VALUE is not allowed: ALLOWED``.
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    from rclpy.parameter import Parameter

    overrides = getattr(node, '_parameter_overrides', {})
    values: dict[str, Any] = {}
    for p in params:
        given = overrides.get(p.name)
        if (given is not None and isinstance(p.default, float)
                and given.type_ == Parameter.Type.INTEGER):
            overrides[p.name] = Parameter(p.name, Parameter.Type.DOUBLE, float(given.value))
            given = overrides[p.name]
        elif (given is not None and isinstance(p.default, str)
                and given.type_ == Parameter.Type.INTEGER):
            overrides[p.name] = Parameter(p.name, Parameter.Type.STRING, str(given.value))
            given = overrides[p.name]
        try:
            value = node.declare_parameter(p.name, p.default, p.descriptor()).value
        except InvalidParameterTypeException:
            shown = given.value if given is not None else '?'
            raise NodeParameterError(
                f"parameter '{p.name}' = {shown!r} is not allowed: expected "
                f'{_TYPE_WORDS.get(type(p.default), type(p.default).__name__)}, '
                f'{p.allowed()}') from None
        except InvalidParameterValueException:
            shown = given.value if given is not None else p.default
            raise NodeParameterError(
                f"parameter '{p.name}' = {shown!r} is not allowed: {p.allowed()}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise NodeParameterError(
                f"parameter '{p.name}' = {value!r} is not allowed: a finite number "
                f'{p.allowed()}')
        if p.choices is not None and value not in p.choices:
            raise NodeParameterError(
                f"parameter '{p.name}' = {value!r} is not allowed: {p.allowed()}")
        values[p.name] = value
    freeze_use_sim_time(node)
    _take_integers_for_doubles(node, frozenset(p.name for p in params
                                               if isinstance(p.default, float)))
    return values


def _take_integers_for_doubles(node: Any, doubles: frozenset[str]) -> None:
    """
    Take an integer set on a running node for a double parameter as that double.

    ``ros2 param set /controller_node fuzzy.k_u 3`` sends an integer; rclpy refuses a
    type change before any callback could see it. A pre-set callback converts it first, as
    :func:`declare_parameters` does for a value given at start.
    """
    from rclpy.parameter import Parameter

    def convert(parameters: list) -> list:
        return [Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
                if p.name in doubles and p.type_ == Parameter.Type.INTEGER else p
                for p in parameters]

    if doubles and hasattr(node, 'add_pre_set_parameters_callback'):
        node.add_pre_set_parameters_callback(convert)


#: Why ``use_sim_time`` cannot change on a running node (shown to ``ros2 param set``).
USE_SIM_TIME_FIXED = ('read-only: set at start; switching a running loop between wall and '
                      'simulated time would collapse its stamps (give -p use_sim_time:=... '
                      'when the node starts)')


def freeze_use_sim_time(node: Any) -> None:
    """
    Make rclpy's ``use_sim_time`` read-only once the node is built.

    rclpy lets any peer flip it at run time (``ros2 param set``, a parameter service
    call); on a realtime node that has no ``/clock`` its stamps would then all collapse
    to one instant. A value given at start still applies; later sets are refused with
    :data:`USE_SIM_TIME_FIXED` as the reason, before any callback sees them.
    """
    from rcl_interfaces.msg import ParameterType
    name = 'use_sim_time'
    if not node.has_parameter(name) or node.describe_parameter(name).read_only:
        return
    node.set_descriptor(name, ParameterDescriptor(
        name=name, type=ParameterType.PARAMETER_BOOL, read_only=True,
        description='use the /clock topic as the time source',
        additional_constraints=USE_SIM_TIME_FIXED))


def check_unknown_parameters(node: Any, argv: Sequence[str] | None = None) -> None:
    """
    Refuse parameter overrides (``-p``, ``--params-file``) the node does not declare.

    Call after every parameter is declared. A misspelt name would otherwise be
    ignored silently and the default used. Also refuses a parameter file block meant for
    this node that rcl would ignore (:func:`check_params_file_keys`, on ``argv``, default
    the process's command line).
    """
    check_params_file_keys(node, argv)
    declared = set(node._parameters)
    unknown = sorted(name for name in getattr(node, '_parameter_overrides', {})
                     if name not in declared and not name.startswith('qos_overrides.'))
    if unknown:
        raise NodeParameterError(
            f'parameter(s) {unknown} given but {node.get_name()} has no such parameter; '
            f'it takes: {", ".join(sorted(declared))}')


#: Every node that writes files takes this: an existing output is refused unless it is true.
OVERWRITE = Param('overwrite', False, 'replace output files that exist (by default a node '
                  'refuses to start rather than overwrite one)')


def output_file(name: str, value: str, overwrite: bool) -> Path:
    """
    Check file parameter ``name`` = ``value`` before the node does any work.

    Raises :class:`NodeParameterError` if the file exists and ``overwrite`` is false
    (:data:`OVERWRITE`), or it cannot be a file.
    """
    from .outputs import check_output_file
    try:
        return check_output_file(value, overwrite, how='-p overwrite:=true')
    except ValueError as exc:
        raise NodeParameterError(f"parameter '{name}' = {value!r} is not allowed: {exc}") from None


def existing_file(name: str, value: str, what: str = 'file') -> Path | None:
    """'' -> None (use the shipped default); else the path, which must exist."""
    if value == '':
        return None
    path = Path(value).expanduser()
    if not path.is_file():
        raise NodeParameterError(
            f"parameter '{name}' = {value!r} is not allowed: no such {what}; pass the path of "
            f"an existing {what} or '' for the shipped one")
    return path


def params_files(argv: Sequence[str]) -> list[str]:
    """Return the ``--params-file`` paths inside ``--ros-args`` of a command line, in order."""
    out: list[str] = []
    inside = False
    args = list(argv)
    for i, arg in enumerate(args):
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside and arg == '--params-file' and i + 1 < len(args):
            out.append(args[i + 1])
    return out


#: Largest ``--params-file`` a node reads (bytes); the repository's largest is 3 kB.
MAX_PARAMS_FILE_BYTES = 1 << 20


def check_params_files(argv: Sequence[str]) -> None:
    """
    Refuse each ``--params-file`` that is not a regular file or is over 1 MiB (ValueError).

    rcl reads the file whole with no limit: ``/dev/zero`` grew the process by 2.7 GB in 4 s
    and a FIFO blocked it for good. Checked before ``rclpy.init`` hands the arguments to rcl
    (``os.stat`` neither opens nor reads: a FIFO does not block it).
    """
    import os
    import stat
    for path in params_files(argv):
        try:
            info = os.stat(path)
        except OSError as exc:
            raise ValueError(f'--params-file {path!r}: {exc.strerror}') from None
        if not stat.S_ISREG(info.st_mode):
            raise ValueError(f'--params-file {path!r} is not a regular file: pass a YAML file')
        if info.st_size > MAX_PARAMS_FILE_BYTES:
            raise ValueError(f'--params-file {path!r} has {info.st_size} bytes, more than the '
                             f'{MAX_PARAMS_FILE_BYTES} allowed')


def node_key_matches(key: str, fully_qualified_name: str) -> bool:
    """
    Whether a parameter-file key applies to a node, as rcl matches it.

    A key is a node name with optional wildcards: ``*`` one name token, ``/**`` any number
    of namespace tokens (``/**/plant_node`` is ``plant_node`` in every namespace); a key
    without a leading ``/`` is taken from the root, so ``plant_node`` matches only
    ``/plant_node``, never ``/front_left/plant_node``.
    """
    import re
    key = key if key.startswith('/') else '/' + key
    pattern = ''
    for token in key.split('/')[1:]:
        if token == '**':
            pattern += '(/[^/]+)*'
        else:
            pattern += '/' + '[^/]+'.join(re.escape(part) for part in token.split('*'))
    return re.fullmatch(pattern, fully_qualified_name) is not None


def check_params_file_keys(node: Any, argv: Sequence[str] | None = None) -> None:
    """
    Refuse a parameter-file block named for this node that rcl would silently ignore.

    Under ``-r __ns:=/front_left`` a file keyed ``plant_node:`` does not apply to
    ``/front_left/plant_node`` (rcl resolves it from the root), so its values were dropped
    without a word and the defaults used (a ``seed: 7`` became 0). A top-level key whose
    last token is this node's name (or matches it through wildcards) but that does not
    match the node's fully qualified name raises :class:`NodeParameterError` with the fix.
    """
    import sys

    fqn = node.get_fully_qualified_name()
    name = node.get_name()
    for path in params_files(sys.argv if argv is None else argv):
        try:
            data = safe_yaml.load(path) or {}
        except OSError:
            continue  # rcl reports an unreadable file itself
        except safe_yaml.YamlFileError as exc:
            raise NodeParameterError(str(exc)) from None
        if not isinstance(data, dict):
            continue
        # Blocks named for a node called like this one; one of them must reach it (a file
        # with a block per corner is fine for every corner).
        meant = [str(k) for k in data
                 if node_key_matches('/**/' + str(k).rstrip('/').split('/')[-1], '/' + name)]
        if meant and not any(node_key_matches(k, fqn) for k in meant):
            raise NodeParameterError(
                f'parameter file {path}: block {meant[0]!r} does not apply to node {fqn} '
                '(a key without wildcards is resolved from the root namespace); key it '
                f"'/**/{name}' (every namespace) or '{fqn}'")
