"""Defaults of the controller node and the graph runner, from the shipped tuned gains.

The gains file (``config/tuned_gains.yaml``, read only through
:mod:`mr_suspension_control.gains`) holds per profile the vehicle speed and
installation ratio it was tuned for and the gains of every law. When the
shipped file is absent (a fresh checkout before ``make study``), the paper's
gains are used and the plant's own defaults stand.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mr_damper_plant.params import ParameterError

from .controllers import DEFAULT_SKYHOOK_DAMPING, PAPER_GAINS

__all__ = ['TunedDefaults', 'tuned_defaults', 'PAPER_DEFAULTS', 'NODE_LAWS']

#: Laws the controller node runs (clipped_optimal needs the hidden state z: simulation only).
NODE_LAWS = ('passive', 'skyhook', 'fuzzy', 'ours')

PAPER_DEFAULTS: dict[str, dict[str, float]] = {
    'passive': {},
    'skyhook': {'on_current_A': 1.0},
    'fuzzy': {'K_a': PAPER_GAINS[0], 'K_v': PAPER_GAINS[1], 'K_u': PAPER_GAINS[2],
              'skyhook_damping_N_s_per_m': DEFAULT_SKYHOOK_DAMPING},
    'ours': {'skyhook_damping_N_s_per_m': 4000.0, 'groundhook_damping_N_s_per_m': 0.0},
}


@dataclass(frozen=True)
class TunedDefaults:
    """Gains per law and the vehicle the profile was tuned for (None: not given)."""

    laws: dict[str, dict[str, float]]
    profile: str | None = None
    speed_m_per_s: float | None = None
    installation_ratio: float | None = None
    source: str = 'paper gains (no tuned_gains.yaml)'
    notes: list[str] = field(default_factory=list)

    def gain(self, law: str, key: str) -> float:
        return float(self.laws.get(law, {}).get(key, PAPER_DEFAULTS[law][key]))


def tuned_defaults(path: str | Path | None = None, profile: str | None = None
                   ) -> TunedDefaults:
    """Read the gains file through :mod:`.gains`.

    ``path`` None or '' means the shipped file; if that is absent the paper's
    gains are returned. A file the caller named that is missing or invalid
    raises :class:`~mr_damper_plant.params.ParameterError`.
    """
    from . import gains as gains_module

    explicit = bool(path)
    file_path = Path(path) if explicit else gains_module.default_gains_path()
    if not explicit and not file_path.is_file():
        return TunedDefaults(laws={k: dict(v) for k, v in PAPER_DEFAULTS.items()})
    data = gains_module.load_gains_file(file_path)
    name = profile or data.get('default_profile')
    if name not in data['profiles']:
        raise ParameterError(f'gains profile {name!r} not in {sorted(data["profiles"])} '
                             f'({file_path})')
    entry: dict[str, Any] = data['profiles'][name] or {}
    laws = gains_module.load_tuned_gains(name, file_path)
    merged = {law: {**PAPER_DEFAULTS[law], **laws.get(law, {})} for law in PAPER_DEFAULTS}
    speed = entry.get('speed_m_per_s')
    ratio = entry.get('installation_ratio')
    return TunedDefaults(laws=merged, profile=name,
                         speed_m_per_s=None if speed is None else float(speed),
                         installation_ratio=None if ratio is None else float(ratio),
                         source=f'{file_path} profile {name}')
