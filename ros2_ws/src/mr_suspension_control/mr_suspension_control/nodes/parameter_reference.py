# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The parameter reference (``docs/parameters.md``), generated from the nodes' declarations.

``python -m mr_suspension_control.nodes.parameter_reference --write docs/parameters.md`` rewrites
it; ``--check docs/parameters.md`` exits 1 when the file is out of date (a test runs the
same comparison). Every row comes from the ``Param`` tuples the nodes declare (found through
:mod:`.catalogue`), so the reference cannot drift from the code.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Sequence

from .catalogue import NODES, parameter_table

__all__ = ['render', 'main']


def _cell(text: object) -> str:
    return str(text).replace('|', '\\|').replace('\n', ' ')


def render() -> str:
    """Return the whole reference as Markdown."""
    out = ['# Node parameters', '',
           "Generated from the nodes' declarations by `python -m "
           'mr_suspension_control.nodes.parameter_reference --write docs/parameters.md`; a test '
           'fails when this file is out of date. Pass them as `--ros-args -p NAME:=VALUE` or '
           'in a `--params-file`; `NODE --help` prints the same list. Read-only parameters '
           'are fixed for the life of the node (they shape its topics, its model or its '
           "process); the controller's gains (`<law>.<gain>`) can be changed while it "
           'runs.', '']
    for node in NODES:
        out += [f'## `{node.name}` ({node.package}): {node.summary}', '',
                '| parameter | default | allowed | read-only | description |',
                '|---|---|---|---|---|']
        for p in parameter_table(node.name):
            out.append(f'| `{p.name}` | `{p.default!r}` | {_cell(p.allowed())} | '
                       f"{'yes' if p.read_only else 'no'} | {_cell(p.description)} |")
        out.append('')
    return '\n'.join(out)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='parameter_reference',
                                     description='Write or check docs/parameters.md.')
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument('--write', type=Path, metavar='FILE')
    group.add_argument('--check', type=Path, metavar='FILE')
    args = parser.parse_args(argv)
    text = render()
    if args.write is not None:
        args.write.write_text(text)
        print(f'wrote {args.write}')
        return 0
    if not args.check.is_file() or args.check.read_text() != text:
        print(f'{args.check} is out of date; run python -m '
              f'mr_suspension_control.nodes.parameter_reference --write {args.check}',
              file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
