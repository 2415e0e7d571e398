# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Schemas of the recordings: the ros2msg text of a message type and its Python class.

Files follow what independent readers accept (docs/architecture.md, section 5): profile
``ros2``, schema encoding ``ros2msg``, schema name ``pkg/msg/Type``, schema
text = the type's ``.msg`` file, then each message type it depends on after a
line of 80 ``=`` and ``MSG: pkg/Type`` (built from the ``.msg`` files
installed under ``share/<pkg>/msg``), message encoding ``cdr``.
"""
from __future__ import annotations

from functools import lru_cache
import importlib
import os
from pathlib import Path
import re
import sys

__all__ = ['message_definition', 'message_class', 'RecordingError']

_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_SEPARATOR = '=' * 80


class RecordingError(ValueError):
    """A recording cannot be read or written; the message names the file."""


def _split_type(type_name: str) -> tuple[str, str]:
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise RecordingError(f'{type_name!r} is not a message type name (pkg/msg/Type)')


def _share_dirs() -> list[Path]:
    dirs = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / 'share')
    venv = os.environ.get('VIRTUAL_ENV')
    if venv:
        dirs.append(Path(venv) / 'share')
    dirs.append(Path(sys.prefix) / 'share')
    return dirs


@lru_cache(maxsize=None)
def _msg_text(package: str, name: str) -> str:
    for share in _share_dirs():
        candidate = share / package / 'msg' / f'{name}.msg'
        if candidate.is_file():
            return candidate.read_text()
    try:
        from ament_index_python.packages import get_package_share_directory
        candidate = Path(get_package_share_directory(package)) / 'msg' / f'{name}.msg'
        if candidate.is_file():
            return candidate.read_text()
    except Exception:  # noqa: BLE001 - fall through to the error below
        pass
    raise RecordingError(f'no {package}/msg/{name}.msg under the share directories of '
                         f'AMENT_PREFIX_PATH; is the message package installed?')


def _dependencies(package: str, text: str) -> list[tuple[str, str]]:
    deps = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2 or '=' in tokens[1] or (len(tokens) > 2 and tokens[2].startswith('=')):
            continue  # a constant
        base = re.sub(r'\[.*\]$', '', tokens[0])
        base = re.sub(r'<=\d+$', '', base)
        if base in _PRIMITIVES:
            continue
        if '/' in base:
            pkg, typ = _split_type(base)
        elif base == 'Header':
            pkg, typ = 'std_msgs', 'Header'
        else:
            pkg, typ = package, base
        deps.append((pkg, typ))
    return deps


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """Return the ros2msg schema text of ``pkg/msg/Type`` with all its dependencies."""
    package, name = _split_type(type_name)
    root = _msg_text(package, name)
    order: list[tuple[str, str]] = []
    seen = {(package, name)}

    def visit(pkg: str, text: str) -> None:
        for dep in _dependencies(pkg, text):
            if dep not in seen:
                seen.add(dep)
                order.append(dep)
                visit(dep[0], _msg_text(*dep))

    visit(package, root)
    parts = [root.rstrip('\n')]
    for pkg, typ in order:
        parts.append(f'{_SEPARATOR}\nMSG: {pkg}/{typ}\n{_msg_text(pkg, typ).rstrip(chr(10))}')
    return '\n'.join(parts) + '\n'


@lru_cache(maxsize=None)
def message_class(type_name: str) -> type:
    """Return the generated Python class of ``pkg/msg/Type``."""
    package, name = _split_type(type_name)
    return getattr(importlib.import_module(f'{package}.msg'), name)
