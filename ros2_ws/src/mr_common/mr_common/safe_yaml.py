# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
YAML files as untrusted input: no aliases, bounded size and node count, one-line errors.

A 477-byte "billion laughs" document expands into gigabytes through aliases under
``yaml.safe_load``. Configuration files of mrsus never need aliases, so :func:`load` refuses
them outright, and caps the file size and the number of nodes, before building anything.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

__all__ = ['YamlFileError', 'load', 'loads', 'MAX_BYTES', 'MAX_NODES']

#: Largest configuration file read (bytes).
MAX_BYTES = 1 << 20
#: Most YAML nodes in one document.
MAX_NODES = 200_000


class YamlFileError(ValueError):
    """A YAML file that is too large, uses aliases, or is not valid YAML (one line)."""


class _Loader(yaml.SafeLoader):
    """SafeLoader that refuses aliases and counts the nodes it composes."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._nodes = 0

    def compose_node(self, parent, index):  # noqa: D102 - PyYAML's hook
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise YamlFileError(f'line {event.start_mark.line + 1}: YAML aliases (*name) are '
                                'not accepted in configuration files; write the value out')
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise YamlFileError(f'more than {MAX_NODES} YAML nodes; not a configuration file')
        return super().compose_node(parent, index)


def loads(text: str, source: str = '<text>') -> Any:
    """Parse ``text`` (see the module); :class:`YamlFileError` names ``source``."""
    if len(text.encode('utf-8', errors='replace')) > MAX_BYTES:
        raise YamlFileError(f'{source}: larger than {MAX_BYTES} bytes; not a configuration '
                            'file')
    loader = _Loader(text)
    try:
        data = loader.get_single_data()
    except YamlFileError as exc:
        raise YamlFileError(f'{source}: {exc}') from None
    except yaml.YAMLError as exc:
        raise YamlFileError(f'{source}: not valid YAML ({" ".join(str(exc).split())[:200]})'
                            ) from None
    except RecursionError:  # PyYAML's parser recurses once per nesting level
        raise YamlFileError(f'{source}: nested too deeply; not a configuration file') from None
    finally:
        loader.dispose()
    _check_keys(data, source)
    return data


def _check_keys(data: Any, source: str) -> None:
    """Refuse a mapping key that is not a string: configuration keys are names."""
    stack = [data]
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            for key, value in item.items():
                if not isinstance(key, str):
                    raise YamlFileError(f'{source}: key {str(key)[:40]!r} is a '
                                        f'{type(key).__name__}, not a name; configuration '
                                        'keys are strings (quote it)')
                stack.append(value)
        elif isinstance(item, list):
            stack.extend(item)


def load(path: str | Path) -> Any:
    """Read and parse a YAML file (see the module); OSError for an unreadable file."""
    path = Path(path)
    size = path.stat().st_size
    if size > MAX_BYTES:
        raise YamlFileError(f'{path}: {size} bytes, larger than {MAX_BYTES}; not a '
                            'configuration file')
    try:
        text = path.read_text(encoding='utf-8')
    except UnicodeDecodeError:
        raise YamlFileError(f'{path}: not text (binary data)') from None
    return loads(text, str(path))
