# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The shipped, grey-wolf-tuned gains: one file, read by the nodes, the demo and the study.

``config/tuned_gains.yaml`` is written by ``run_study`` and holds, per study
profile, the vehicle speed and installation ratio it was tuned for and the
gains of every law (keys and ranges from the registry, :mod:`.laws`). The
controller node takes the ``default_profile`` entry unless told otherwise;
:func:`tuned_defaults` merges it over the registry's defaults. When the
shipped file is absent (a fresh checkout before ``make study``) the
registry's defaults (the paper's gains) stand.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from mr_common import safe_yaml
from mr_damper_plant.params import ParameterError
import yaml

from .registry import canonical_name, get_law, LAWS, UnknownLawError

__all__ = ['DEFAULT_PROFILE', 'NODE_DEFAULT_PROFILE', 'default_gains_path', 'load_tuned_gains',
           'load_gains_file', 'write_gains_file', 'TunedDefaults', 'tuned_defaults']

#: The profile the commands run unless told otherwise (``run_graph``, ``tune_gwo``): the
#: calibrated vehicle of the README's headline figures and ``make demo``. They pass its
#: speed and installation ratio to every node, so plant and controller agree.
DEFAULT_PROFILE = 'paper_calibrated'
#: The gains file's ``default_profile``: what a controller_node started by hand takes. It
#: stays the vehicle as printed (ratio 1), which a plant_node started by hand simulates
#: (the plant package cannot read this file); the calibrated one would give the two nodes
#: different installation ratios.
NODE_DEFAULT_PROFILE = 'as_printed'


def default_gains_path() -> Path:
    """``config/tuned_gains.yaml`` of this package (source tree or installed share)."""
    here = Path(__file__).resolve().parents[2] / 'config' / 'tuned_gains.yaml'
    if here.parent.is_dir():  # the source tree (or a symlink install of it)
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('mr_suspension_control')) / 'config' / \
            'tuned_gains.yaml'
    except Exception:  # noqa: BLE001 - not installed with ament: fall back to the source path
        return here


def load_gains_file(path: str | Path | None = None) -> dict[str, Any]:
    """
    Load the whole gains file, validated: ``{'default_profile': str, 'profiles': {...}}``.

    Law names are resolved through the registry's aliases (``ours`` is
    ``band_skyhook``); each law's gains must be exactly its registry gains,
    each within its range.
    """
    path = default_gains_path() if path is None else Path(path)
    if not path.is_file():
        raise ParameterError(f'{path}: gains file not found; run `make study` to make one or '
                             f'pass an existing file')
    try:
        data = safe_yaml.load(path)
    except (safe_yaml.YamlFileError, OSError) as exc:
        raise ParameterError(' '.join(str(exc).split())[:300]) from None
    if not isinstance(data, Mapping) or not isinstance(data.get('profiles'), Mapping):
        raise ParameterError(f'{path}: expected keys default_profile and profiles')
    profiles: dict[str, Any] = {}
    for profile, entry in data['profiles'].items():
        if not isinstance(entry, Mapping):
            raise ParameterError(f'{path}: profiles.{profile} must be a mapping')
        laws = entry.get('laws') or {}
        if not isinstance(laws, Mapping):
            raise ParameterError(f'{path}: profiles.{profile}.laws must be a mapping')
        checked: dict[str, dict[str, float]] = {}
        for name, gains in laws.items():
            where = f'{path}: profiles.{profile}.laws.{name}'
            try:
                law = get_law(str(name))
                checked[law.name] = law.check_gains(gains or {}, where)
            except UnknownLawError as exc:
                raise ParameterError(f'{path}: profiles.{profile}.laws: {exc}') from None
            except ValueError as exc:
                raise ParameterError(str(exc)) from None
        profiles[profile] = {**entry, 'laws': checked}
    return {**data, 'profiles': profiles}


def load_tuned_gains(profile: str | None = None, path: str | Path | None = None
                     ) -> dict[str, dict[str, float]]:
    """Gains of every law the file lists for ``profile`` (default: its default profile)."""
    data = load_gains_file(path)
    profile = profile or data.get('default_profile')
    if profile not in data['profiles']:
        raise ParameterError(f'gains profile {profile!r} not in {sorted(data["profiles"])}')
    return {law: dict(gains) for law, gains in data['profiles'][profile]['laws'].items()}


class _NoAliasDumper(yaml.SafeDumper):
    """SafeDumper writing every value out (configuration files carry no aliases)."""

    def ignore_aliases(self, data):  # noqa: D102 - PyYAML's hook
        return True


def write_gains_file(path: str | Path, profiles: Mapping[str, Mapping[str, Any]],
                     default_profile: str, header: str = '') -> None:
    """Write the gains file that :func:`load_gains_file` reads."""
    text = ''.join(f'# {line}\n' for line in header.splitlines())
    # No anchors/aliases (a profile used twice would get them): the loader refuses aliases.
    text += yaml.dump({'default_profile': default_profile, 'profiles': dict(profiles)},
                      Dumper=_NoAliasDumper, sort_keys=False)
    Path(path).write_text(text)


@dataclass(frozen=True)
class TunedDefaults:
    """
    Gains of every registered law and the vehicle the profile was tuned for.

    None: not given.
    """

    laws: dict[str, dict[str, float]]
    profile: str | None = None
    speed_m_per_s: float | None = None
    installation_ratio: float | None = None
    source: str = 'registry defaults (no tuned_gains.yaml)'
    notes: list[str] = field(default_factory=list)

    def gain(self, law: str, key: str) -> float:
        return float(self.laws[canonical_name(law)][key])


def tuned_defaults(path: str | Path | None = None, profile: str | None = None
                   ) -> TunedDefaults:
    """
    Return the gains file's profile merged over the registry's defaults.

    ``path`` None or '' means the shipped file; if that is absent the
    registry's defaults are returned. A file the caller named that is missing
    or invalid raises :class:`~mr_damper_plant.params.ParameterError`.
    """
    explicit = bool(path)
    file_path = Path(path) if explicit else default_gains_path()
    registry = {name: law.defaults() for name, law in LAWS.items()}
    if not explicit and not file_path.is_file():
        return TunedDefaults(laws=registry)
    data = load_gains_file(file_path)
    name = profile or data.get('default_profile')
    if name not in data['profiles']:
        raise ParameterError(f'gains profile {name!r} not in {sorted(data["profiles"])} '
                             f'({file_path})')
    entry: dict[str, Any] = data['profiles'][name]
    merged = {law: {**registry[law], **entry['laws'].get(law, {})} for law in registry}
    speed = entry.get('speed_m_per_s')
    ratio = entry.get('installation_ratio')
    return TunedDefaults(laws=merged, profile=name,
                         speed_m_per_s=None if speed is None else float(speed),
                         installation_ratio=None if ratio is None else float(ratio),
                         source=f'{file_path} profile {name}')
