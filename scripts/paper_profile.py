# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Write the shipped paper damper's profile folder from the shipped files it is made of.

``python scripts/paper_profile.py`` (after ``. scripts/env.sh``) copies the paper's damper
file, the shipped Elman inverse and its report, and the shipped gains file into
``ros2_ws/src/mr_suspension_control/config/damper_profiles/paper/`` with their SHA-256 in
its manifest; ``tests/test_damper_profile.py`` holds the folder equal to those files.
"""
from pathlib import Path
import sys

from mr_common.damper_profile import assemble_profile
from mr_damper_plant.params import default_damper_path
from mr_inverse_model.weight_files import default_weights_path
from mr_suspension_control.laws.gains import default_gains_path, DEFAULT_PROFILE

ROOT = Path(__file__).resolve().parents[1]
FOLDER = ROOT / 'ros2_ws/src/mr_suspension_control/config/damper_profiles/paper'


def main() -> int:
    weights = Path(default_weights_path('elman'))
    profile = assemble_profile(
        FOLDER, default_damper_path(), weights, default_gains_path(), DEFAULT_PROFILE,
        reports={'inverse_report.json': weights.parent / 'report.json'},
        notes={'what': "the paper's damper (Table 2), its shipped Elman inverse and the "
                       'shipped gains (profile paper_calibrated)',
               'written_by': 'python scripts/paper_profile.py'})
    print(f'wrote {profile.root}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
