# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Run one console script's ``main`` on many argument lists in this process; print JSON.

``python file_fuzz_driver.py MODULE:FUNCTION SPEC.json OUT.jsonl``: SPEC is a list of
``{"name": ..., "argv": [...]}``. For each, ``main(argv)`` is called with file
descriptor 2 redirected to a file, so what the script and the ROS libraries print
on stderr is captured whole; an exception that escapes ``main`` is reported as a
traceback (what a user would have seen). One JSON line per case goes to OUT:
``{"name", "code", "stderr", "escaped"}``. Used by ``test_file_fuzz.py``; starting
one interpreter per script (not per case) keeps that test short.
"""
import importlib
import json
import os
import sys
import tempfile
import traceback


def _call(main, argv):
    sys.stderr.flush()
    saved = os.dup(2)
    escaped = ''
    with tempfile.TemporaryFile() as capture:
        os.dup2(capture.fileno(), 2)
        try:
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's parser.error
                code = exc.code if isinstance(exc.code, int) else 1
            except BaseException:  # noqa: BLE001 - exactly what the test looks for
                code = None
                escaped = traceback.format_exc()
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
        capture.seek(0)
        text = capture.read().decode('utf-8', errors='replace')
    return code, text, escaped


def run(target: str, spec_path: str, out_path: str) -> int:
    module, function = target.split(':')
    main = getattr(importlib.import_module(module), function)
    with open(spec_path) as stream:
        cases = json.load(stream)
    with open(out_path, 'w') as out:
        for case in cases:
            code, text, escaped = _call(main, case['argv'])
            out.write(json.dumps({'name': case['name'], 'code': code, 'stderr': text[-4000:],
                                  'escaped': escaped[-4000:]}) + '\n')
            out.flush()
    return 0


if __name__ == '__main__':
    sys.exit(run(sys.argv[1], sys.argv[2], sys.argv[3]))
