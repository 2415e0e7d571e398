"""The shipped, grey-wolf-tuned gains: one file, read by the nodes, the demo and the study.

``config/tuned_gains.yaml`` is written by ``run_study`` and holds, per study
profile, the vehicle speed and installation ratio it was tuned for and the
gains of every law. The controller node takes the ``default_profile`` entry
unless told otherwise.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import yaml

from mr_damper_plant.params import ParameterError

from .controllers import DEFAULT_SKYHOOK_DAMPING, PAPER_GAINS

__all__ = ['default_gains_path', 'load_tuned_gains', 'load_gains_file', 'write_gains_file',
           'PAPER_FUZZY_GAINS']

PAPER_FUZZY_GAINS = {'K_a': PAPER_GAINS[0], 'K_v': PAPER_GAINS[1], 'K_u': PAPER_GAINS[2],
                     'skyhook_damping_N_s_per_m': DEFAULT_SKYHOOK_DAMPING}
_LAW_KEYS = {
    'passive': set(),
    'skyhook': {'on_current_A'},
    'fuzzy': {'K_a', 'K_v', 'K_u', 'skyhook_damping_N_s_per_m'},
    'ours': {'skyhook_damping_N_s_per_m', 'groundhook_damping_N_s_per_m'},
    'clipped_optimal': {'skyhook_damping_N_s_per_m'},
}


def default_gains_path() -> Path:
    """``config/tuned_gains.yaml`` of this package (source tree or installed share)."""
    here = Path(__file__).resolve().parent.parent / 'config' / 'tuned_gains.yaml'
    if here.parent.is_dir():  # the source tree (or a symlink install of it)
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('mr_suspension_control')) / 'config' / \
            'tuned_gains.yaml'
    except Exception:  # noqa: BLE001 - not installed with ament: fall back to the source path
        return here


def load_gains_file(path: str | Path | None = None) -> dict[str, Any]:
    """The whole gains file, validated: ``{'default_profile': str, 'profiles': {...}}``."""
    path = default_gains_path() if path is None else Path(path)
    if not path.is_file():
        raise ParameterError(f'{path}: gains file not found; run `make study` to make one or '
                             f'pass an existing file')
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ParameterError(f'{path}: not valid YAML ({exc})') from None
    if not isinstance(data, Mapping) or not isinstance(data.get('profiles'), Mapping):
        raise ParameterError(f'{path}: expected keys default_profile and profiles')
    for profile, entry in data['profiles'].items():
        for law, gains in (entry.get('laws') or {}).items():
            if law not in _LAW_KEYS:
                raise ParameterError(f'{path}: profiles.{profile}.laws: unknown law {law!r}')
            keys = set(gains or {})
            if keys != _LAW_KEYS[law]:
                raise ParameterError(f'{path}: profiles.{profile}.laws.{law} needs keys '
                                     f'{sorted(_LAW_KEYS[law])}, got {sorted(keys)}')
            for key, value in gains.items():
                if not isinstance(value, (int, float)) or value != value or value < 0:
                    raise ParameterError(f'{path}: profiles.{profile}.laws.{law}.{key} must be '
                                         f'a number >= 0, got {value!r}')
    return dict(data)


def load_tuned_gains(profile: str | None = None, path: str | Path | None = None
                     ) -> dict[str, dict[str, float]]:
    """Gains of every law for ``profile`` (default: the file's default profile)."""
    data = load_gains_file(path)
    profile = profile or data.get('default_profile')
    if profile not in data['profiles']:
        raise ParameterError(f'gains profile {profile!r} not in {sorted(data["profiles"])}')
    laws = data['profiles'][profile].get('laws') or {}
    return {law: {k: float(v) for k, v in gains.items()} for law, gains in laws.items()}


def write_gains_file(path: str | Path, profiles: Mapping[str, Mapping[str, Any]],
                     default_profile: str, header: str = '') -> None:
    """Write the gains file that :func:`load_gains_file` reads."""
    text = ''.join(f'# {line}\n' for line in header.splitlines())
    text += yaml.safe_dump({'default_profile': default_profile, 'profiles': dict(profiles)},
                           sort_keys=False)
    Path(path).write_text(text)
