# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Weight files of the inverse networks: a pickle-free ``.npz`` plus a JSON metadata file.

A model ``NAME`` is two files side by side:

``NAME.npz``
    Written with :func:`numpy.savez` and read with ``allow_pickle=False``.
    Arrays (float64, H = 10 hidden units):

    ===============  =======  ==================================================
    name             shape    meaning
    ===============  =======  ==================================================
    ``W1``           (H, 3)   input -> hidden weights (normalised inputs)
    ``W2``           (H, H)   context -> hidden weights (Elman only)
    ``b_h``          (H,)     hidden bias
    ``W3``           (1, H)   hidden -> output weights
    ``b_o``          (1,)     output bias
    ``input_mean``   (3,)     input means: stroke (m), stroke rate (m/s), force (N)
    ``input_std``    (3,)     input standard deviations (same units), > 0
    ``output_mean``  ()       current mean (A)
    ``output_std``   ()       current standard deviation (A), > 0
    ===============  =======  ==================================================

``NAME.json``
    Format name and version, architecture, layer sizes, activations, the
    inputs and output with units, I_max, the sample time, the quasi-static
    force band of the damper the model was trained for, the training seed,
    epochs and data hash, the array shapes and the SHA-256 of ``NAME.npz``
    (so a truncated or altered file is caught before it is parsed). A
    network trained for a Spencer damper also carries ``state_model``
    (:class:`~.state_model.StateModel`: that damper, whose internal state the
    run time reconstructs; see :mod:`.state_model`).

Every failure to load raises :class:`InverseModelError` naming the file and
what is wrong. This module is NumPy only (no torch), so the runtime and the
ROS node load weights without it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import hashlib
import io
import json
import math
from pathlib import Path
from typing import Any, Mapping
import zipfile

import numpy as np
from numpy.typing import NDArray

from .state_model import StateModel

__all__ = [
    'FORMAT_NAME', 'FORMAT_VERSION', 'ARCHITECTURES', 'InverseModelError', 'ForceBandCoefficients',
    'InverseWeights', 'weight_paths', 'save_weights', 'load_weights', 'weights_dir',
    'default_weights_path',
]

FORMAT_NAME = 'mr_inverse_model/weights'
FORMAT_VERSION = 1
#: Architectures and whether they carry a context layer (W2).
ARCHITECTURES = {'elman': True, 'bp': False}
_N_INPUTS = 3
#: Largest file accepted, far above a 3-10-1 network (a few kB): refuses a foreign blob early.
_MAX_FILE_BYTES = 16 * 1024 * 1024


class InverseModelError(ValueError):
    """A weight file is missing, corrupt, truncated or not an inverse-model file."""


@dataclass(frozen=True)
class ForceBandCoefficients:
    """
    Quasi-static force law of the damper at 0 A and at I_max (see :mod:`.runtime`).

    ``F(I) = viscous(I) * rate + stiffness(I) * stroke + friction(I) * sign(rate)``, with
    ``friction = alpha * z_saturation``, the steady hysteretic force.

    Attributes
    ----------
    viscous_N_s_per_m : (float, float)
        c0 at 0 A and at I_max (N s/m).
    stiffness_N_per_m : (float, float)
        k0 at 0 A and at I_max (N/m).
    friction_N : (float, float)
        alpha (A / (gamma + beta))^(1/n) at 0 A and at I_max (N).

    """

    viscous_N_s_per_m: tuple[float, float]
    stiffness_N_per_m: tuple[float, float]
    friction_N: tuple[float, float]

    def to_mapping(self) -> dict[str, list[float]]:
        return {'viscous_N_s_per_m': list(self.viscous_N_s_per_m),
                'stiffness_N_per_m': list(self.stiffness_N_per_m),
                'friction_N': list(self.friction_N)}

    @classmethod
    def from_mapping(cls, data: Any, source: str) -> 'ForceBandCoefficients':
        if not isinstance(data, Mapping):
            raise InverseModelError(f'{source}: force_band must be a mapping, got {data!r}')
        values = {}
        for name in ('viscous_N_s_per_m', 'stiffness_N_per_m', 'friction_N'):
            pair = data.get(name)
            if (not isinstance(pair, (list, tuple)) or len(pair) != 2
                    or not all(isinstance(p, (int, float)) and math.isfinite(p) for p in pair)):
                raise InverseModelError(f'{source}: force_band.{name} must be two finite numbers '
                                        f'(at 0 A and at I_max), got {pair!r}')
            values[name] = (float(pair[0]), float(pair[1]))
        return cls(**values)

    @classmethod
    def from_band(cls, band: Any) -> 'ForceBandCoefficients':
        """
        From a damper's band vector (``BoucWenDamper.quasi_static_band()``, shape (6,)).

        The band is computed by the damper model (one definition); the
        training code, which may import the plant, hands it over here.
        """
        b = [float(v) for v in np.asarray(band, dtype=float).reshape(-1)[:6]]
        return cls(viscous_N_s_per_m=(b[0], b[3]), stiffness_N_per_m=(b[1], b[4]),
                   friction_N=(b[2], b[5]))

    def vector(self) -> NDArray[np.float64]:
        """
        Return the band as the damper's (6,) vector.

        c0, k0, hysteretic force at 0 A, then at I_max.
        """
        return np.array([self.viscous_N_s_per_m[0], self.stiffness_N_per_m[0], self.friction_N[0],
                         self.viscous_N_s_per_m[1], self.stiffness_N_per_m[1],
                         self.friction_N[1]])


@dataclass(frozen=True)
class InverseWeights:
    """
    A loaded (or freshly trained) network: its arrays in the paper's form and metadata.

    Attributes
    ----------
    architecture : {'elman', 'bp'}
    W1 : ndarray, shape (H, 3)
    b_h : ndarray, shape (H,)
    W3 : ndarray, shape (1, H)
    b_o : ndarray, shape (1,)
    W2 : ndarray, shape (H, H), or None for 'bp'
    input_mean, input_std : ndarray, shape (3,)
    output_mean, output_std : float
    current_max_A : float
        I_max (A); outputs are clamped to [0, I_max].
    force_band : ForceBandCoefficients or None
        Quasi-static band of the damper the model was trained for.
    state_model : StateModel or None
        The Spencer damper whose state the run time reconstructs (None: the network alone).
    metadata : dict
        The JSON metadata (training seed, data hash, ...).
    source : str
        Where it came from (a path, or 'memory').

    """

    architecture: str
    W1: NDArray[np.float64]
    b_h: NDArray[np.float64]
    W3: NDArray[np.float64]
    b_o: NDArray[np.float64]
    W2: NDArray[np.float64] | None
    input_mean: NDArray[np.float64]
    input_std: NDArray[np.float64]
    output_mean: float
    output_std: float
    current_max_A: float = 1.0
    force_band: ForceBandCoefficients | None = None
    metadata: dict = field(default_factory=dict)
    source: str = 'memory'
    state_model: StateModel | None = None

    def __post_init__(self) -> None:
        self.validate()

    @property
    def hidden_units(self) -> int:
        return int(self.W1.shape[0])

    @classmethod
    def from_arrays(cls, architecture: str, arrays: Mapping[str, Any], current_max_A: float = 1.0,
                    force_band: ForceBandCoefficients | None = None,
                    metadata: dict | None = None, source: str = 'memory',
                    state_model: StateModel | None = None) -> 'InverseWeights':
        """Build from the array mapping of the weight-file layout (see the module docstring)."""
        expected = _expected_names(architecture, source)
        missing = sorted(expected - set(arrays))
        if missing:
            raise InverseModelError(f'{source}: missing array(s) {missing}; a {architecture} '
                                    f'weight file holds {sorted(expected)}')
        extra = sorted(set(arrays) - expected)
        if extra:
            raise InverseModelError(f'{source}: unexpected array(s) {extra}; a {architecture} '
                                    f'weight file holds only {sorted(expected)}')

        def arr(name: str) -> NDArray[np.float64]:
            value = np.asarray(arrays[name])
            if value.dtype.kind not in 'fiu':
                raise InverseModelError(f'{source}: array {name} has dtype {value.dtype}, '
                                        f'expected float64')
            return np.array(value, dtype=np.float64)
        return cls(architecture=architecture, W1=arr('W1'), b_h=arr('b_h'), W3=arr('W3'),
                   b_o=arr('b_o'), W2=arr('W2') if ARCHITECTURES[architecture] else None,
                   input_mean=arr('input_mean'), input_std=arr('input_std'),
                   output_mean=_scalar(arr('output_mean'), 'output_mean', source),
                   output_std=_scalar(arr('output_std'), 'output_std', source),
                   current_max_A=float(current_max_A), force_band=force_band,
                   metadata=dict(metadata or {}), source=source, state_model=state_model)

    def arrays(self) -> dict[str, NDArray[np.float64]]:
        """
        Return copies of the weight-file arrays, in the paper's form.

        W1, [W2], b_h, W3, b_o, then the scaling.
        """
        out = {'W1': self.W1.copy(), 'b_h': self.b_h.copy(), 'W3': self.W3.copy(),
               'b_o': self.b_o.copy(), 'input_mean': self.input_mean.copy(),
               'input_std': self.input_std.copy(), 'output_mean': np.asarray(self.output_mean),
               'output_std': np.asarray(self.output_std)}
        if self.W2 is not None:
            out['W2'] = self.W2.copy()
        return out

    def validate(self) -> None:
        """Raise :class:`InverseModelError` if a shape or value is wrong."""
        source = self.source
        _expected_names(self.architecture, source)
        hidden = self.W1.shape[0] if self.W1.ndim == 2 else -1
        shapes = {'W1': (hidden, _N_INPUTS), 'b_h': (hidden,), 'W3': (1, hidden), 'b_o': (1,),
                  'input_mean': (_N_INPUTS,), 'input_std': (_N_INPUTS,)}
        if ARCHITECTURES[self.architecture]:
            shapes['W2'] = (hidden, hidden)
        elif self.W2 is not None:
            raise InverseModelError(f'{source}: a bp network has no W2 (context) array')
        if hidden < 1:
            raise InverseModelError(f'{source}: W1 must have shape (H, 3), got {self.W1.shape}')
        for name, shape in shapes.items():
            value = getattr(self, name)
            if value is None or value.shape != shape:
                got = None if value is None else value.shape
                raise InverseModelError(f'{source}: array {name} has shape {got}, expected '
                                        f'{shape} for a 3-{hidden}-1 {self.architecture} network')
            if not np.all(np.isfinite(value)):
                raise InverseModelError(f'{source}: array {name} holds NaN or inf values')
        for name in ('output_mean', 'output_std', 'current_max_A'):
            if not math.isfinite(getattr(self, name)):
                raise InverseModelError(f'{source}: {name} must be finite')
        if np.any(self.input_std <= 0) or self.output_std <= 0:
            raise InverseModelError(f'{source}: input_std and output_std must be > 0, got '
                                    f'{self.input_std.tolist()} and {self.output_std}')
        if self.current_max_A <= 0:
            raise InverseModelError(f'{source}: current_max_A must be > 0 A, got '
                                    f'{self.current_max_A}')
        if (self.state_model is not None
                and abs(self.state_model.current_max - self.current_max_A) > 1e-9):
            raise InverseModelError(f"{source}: the state model's damper goes to "
                                    f'{self.state_model.current_max:g}, the network to '
                                    f'{self.current_max_A:g}')


def _expected_names(architecture: str, source: str) -> set[str]:
    if architecture not in ARCHITECTURES:
        raise InverseModelError(f'{source}: architecture must be one of {sorted(ARCHITECTURES)}, '
                                f'got {architecture!r}')
    names = {'W1', 'b_h', 'W3', 'b_o', 'input_mean', 'input_std', 'output_mean', 'output_std'}
    return names | {'W2'} if ARCHITECTURES[architecture] else names


def _scalar(value: NDArray[np.float64], name: str, source: str) -> float:
    if value.size != 1:
        raise InverseModelError(
            f'{source}: array {name} must be a scalar, got shape {value.shape}')
    return float(value.reshape(()))


def weight_paths(path: str | Path) -> tuple[Path, Path]:
    """(npz, json) paths of a model given either file or the common stem."""
    path = Path(path)
    stem = path.with_suffix('') if path.suffix in ('.npz', '.json') else path
    return stem.with_name(stem.name + '.npz'), stem.with_name(stem.name + '.json')


def save_weights(path: str | Path, weights: InverseWeights, extra_metadata: dict | None = None
                 ) -> tuple[Path, Path]:
    """
    Write ``weights`` as ``path.npz`` + ``path.json`` (see the module docstring).

    Parameters
    ----------
    path : str or Path
        Stem, or either file name.
    weights : InverseWeights
        The model to write.
    extra_metadata : dict, optional
        Merged into the JSON (e.g. ``{'training': {...}}``).

    Returns
    -------
    (Path, Path)
        The npz and json paths written.

    """
    npz_path, json_path = weight_paths(path)
    npz_path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    arrays = weights.arrays()
    np.savez(buffer, **arrays)
    payload = buffer.getvalue()
    npz_path.write_bytes(payload)
    hidden = weights.hidden_units
    metadata: dict[str, Any] = dict(weights.metadata)
    metadata.update({
        'format': FORMAT_NAME,
        'format_version': FORMAT_VERSION,
        'architecture': weights.architecture,
        'layers': [_N_INPUTS, hidden, 1],
        'hidden_activation': 'sigmoid',
        'output_activation': 'linear',
        'context': ('previous hidden state h_{t-1}; zeros after reset'
                    if weights.W2 is not None else 'none'),
        'equations': ('u_t = (input_t - input_mean) / input_std; '
                      + ('h_t = sigmoid(W1 u_t + W2 h_{t-1} + b_h); ' if weights.W2 is not None
                         else 'h_t = sigmoid(W1 u_t + b_h); ')
                      + 'current_t = clip((W3 h_t + b_o) * output_std + output_mean, 0, I_max)'),
        'inputs': ['stroke_m', 'stroke_rate_m_per_s', 'force_N'],
        'output': 'current_A',
        'current_max_A': weights.current_max_A,
        'arrays': {name: list(value.shape) for name, value in arrays.items()},
        'arrays_file': npz_path.name,
        'arrays_sha256': hashlib.sha256(payload).hexdigest(),
    })
    if weights.force_band is not None:
        metadata['force_band'] = weights.force_band.to_mapping()
    metadata.pop('state_model', None)
    if weights.state_model is not None:
        metadata['state_model'] = weights.state_model.to_mapping()
    if extra_metadata:
        metadata.update(extra_metadata)
    json_path.write_text(json.dumps(metadata, indent=2, sort_keys=True) + '\n')
    return npz_path, json_path


def load_weights(path: str | Path) -> InverseWeights:
    """
    Load and validate a model written by :func:`save_weights`.

    Parameters
    ----------
    path : str or Path
        Stem, ``.npz`` or ``.json`` path.

    Raises
    ------
    InverseModelError
        Missing file, unreadable or foreign JSON, a hash mismatch (truncated or
        altered arrays), a pickle or a file that is not an npz archive, missing,
        extra or mis-shaped arrays, or non-finite values. The message names the file.

    """
    npz_path, json_path = weight_paths(path)
    for file in (npz_path, json_path):
        if not file.is_file():
            raise InverseModelError(
                f'{file}: file not found; an inverse model is a pair '
                f'{npz_path.name} + {json_path.name} (train_inverse writes it)')
    metadata = _read_metadata(json_path)
    source = str(npz_path)
    size = npz_path.stat().st_size
    if size > _MAX_FILE_BYTES:
        raise InverseModelError(f'{source}: {size} bytes is far too large for an inverse model '
                                f'file (a 3-10-1 network is a few kB)')
    payload = npz_path.read_bytes()
    digest = hashlib.sha256(payload).hexdigest()
    if digest != metadata['arrays_sha256']:
        raise InverseModelError(
            f'{source}: SHA-256 {digest[:16]}... does not match {json_path.name} '
            f"({metadata['arrays_sha256'][:16]}...): the file is truncated, corrupt or not the "
            f'one the metadata describes')
    arrays = _read_npz(payload, source)
    band = (ForceBandCoefficients.from_mapping(metadata['force_band'], str(json_path))
            if 'force_band' in metadata else None)
    try:
        model = (StateModel.from_mapping(metadata['state_model'], str(json_path))
                 if 'state_model' in metadata else None)
    except ValueError as exc:
        raise InverseModelError(str(exc)) from None
    return InverseWeights.from_arrays(metadata['architecture'], arrays,
                                      current_max_A=metadata['current_max_A'], force_band=band,
                                      metadata=metadata, source=source, state_model=model)


def _read_metadata(json_path: Path) -> dict:
    source = str(json_path)
    try:
        text = json_path.read_text(encoding='utf-8')
        metadata = json.loads(text)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InverseModelError(f'{source}: not a JSON metadata file ({str(exc)[:200]})'
                                ) from None
    except RecursionError:
        raise InverseModelError(f'{source}: nested too deeply; not a metadata file') from None
    if not isinstance(metadata, dict):
        raise InverseModelError(f'{source}: metadata must be a JSON object')
    if metadata.get('format') != FORMAT_NAME:
        raise InverseModelError(f'{source}: format is {metadata.get("format")!r}, expected '
                                f'{FORMAT_NAME!r} (not an inverse-model file)')
    if metadata.get('format_version') != FORMAT_VERSION:
        raise InverseModelError(f'{source}: format_version {metadata.get("format_version")!r} '
                                f'is not supported (this code reads version {FORMAT_VERSION})')
    for key in ('architecture', 'arrays_sha256', 'current_max_A'):
        if key not in metadata:
            raise InverseModelError(f'{source}: metadata lacks the key {key!r}')
    if not isinstance(metadata['arrays_sha256'], str):
        raise InverseModelError(f'{source}: arrays_sha256 must be a hex string')
    current_max = metadata['current_max_A']
    if not (isinstance(current_max, (int, float)) and math.isfinite(current_max)
            and current_max > 0):
        raise InverseModelError(f'{source}: current_max_A must be a number > 0, got '
                                f'{current_max!r}')
    _expected_names(metadata['architecture'], source)
    return metadata


def _read_npz(payload: bytes, source: str) -> dict[str, NDArray[np.float64]]:
    if payload[:1] == b'\x80':
        raise InverseModelError(f'{source}: is a Python pickle, refused; weight files must be '
                                f'.npz archives of plain float arrays')
    if payload[:4] != b'PK\x03\x04' and payload[:6] != b'\x93NUMPY':
        raise InverseModelError(f'{source}: not an .npz archive (starts with {payload[:8]!r})')
    try:
        archive = np.load(io.BytesIO(payload), allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise InverseModelError(f'{source}: a single .npy array, not an .npz archive')
        with archive:
            return {name: archive[name] for name in archive.files}
    except InverseModelError:
        raise
    except ValueError as exc:
        # numpy refuses pickled content (object arrays, a pickle file) with ValueError.
        raise InverseModelError(f'{source}: refused to load ({exc}); weight files must hold '
                                f'plain float arrays, never pickles') from None
    except (zipfile.BadZipFile, OSError, EOFError, KeyError) as exc:
        raise InverseModelError(f'{source}: not a readable .npz archive ({exc})') from None


def weights_dir() -> Path:
    """Directory of the shipped weights: the source tree, else the installed share directory."""
    here = Path(__file__).resolve().parent.parent / 'weights'
    if here.is_dir() and any(here.glob('*.npz')):
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('mr_inverse_model')) / 'weights'
    except Exception:  # noqa: BLE001 - any failure means: not installed with ament
        return here


def default_weights_path(architecture: str = 'elman') -> Path:
    """Stem of the shipped default model of ``architecture`` ('elman' or 'bp')."""
    if architecture not in ARCHITECTURES:
        raise ValueError(f'architecture must be one of {sorted(ARCHITECTURES)}, got '
                         f'{architecture!r}')
    return weights_dir() / f'{architecture}_default'
