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

__all__ = ['NodeParameterError', 'Param', 'declare_parameters', 'check_unknown_parameters',
           'existing_file']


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
    double. Anything else that does not fit raises :class:`NodeParameterError`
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
    return values


def check_unknown_parameters(node: Any) -> None:
    """
    Refuse parameter overrides (``-p``, ``--params-file``) the node does not declare.

    Call after every parameter is declared. A misspelt name would otherwise be
    ignored silently and the default used.
    """
    declared = set(node._parameters)
    unknown = sorted(name for name in getattr(node, '_parameter_overrides', {})
                     if name not in declared and not name.startswith('qos_overrides.'))
    if unknown:
        raise NodeParameterError(
            f'parameter(s) {unknown} given but {node.get_name()} has no such parameter; '
            f'it takes: {", ".join(sorted(declared))}')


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
