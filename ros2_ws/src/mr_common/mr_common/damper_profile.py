# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
A damper profile: one folder with everything the graph needs to run a damper.

Layout (file names fixed, so a profile is self-describing)::

    DIR/damper.yaml          the damper file (either family, mr_damper_plant.params)
    DIR/inverse.npz          the inverse model trained on that damper's data
    DIR/inverse.json         its metadata (mr_inverse_model.weight_files)
    DIR/gains.yaml           the tuned gains (a gains file, one profile, laws.gains)
    DIR/reports/...          the reports that produced them (any files)
    DIR/manifest.json        {"format": 1, "gains_profile": NAME,
                              "files": {relative path: sha256, ...},
                              "inputs": {name: sha256, ...}, "notes": {...}}

:func:`write_manifest` hashes every file of the folder but the manifest;
:func:`read_profile` checks that every listed file exists with its SHA-256 and
that the four required files are listed, and returns a :class:`DamperProfile`
with their paths. A missing, corrupt or extra-but-unlisted required file is a
:class:`ProfileError` (a ``ValueError``) of one line saying which file and what
to do. Checking the *contents* (a damper file that loads, weights for that
damper) is left to each file's own loader: this module knows only files and
hashes, so every package may use it. Nothing here imports ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import json
import os
from pathlib import Path
from typing import Any, Mapping

from .provenance import file_sha256

__all__ = ['ProfileError', 'DamperProfile', 'DAMPER_FILE', 'WEIGHTS_BASE', 'GAINS_FILE',
           'MANIFEST_FILE', 'REPORTS_DIR', 'REQUIRED_FILES', 'write_manifest', 'read_profile',
           'atomic_write_text', 'assemble_profile', 'profile_into_args']

DAMPER_FILE = 'damper.yaml'
#: Base name of the inverse's two files (``inverse.npz`` and ``inverse.json``).
WEIGHTS_BASE = 'inverse'
GAINS_FILE = 'gains.yaml'
MANIFEST_FILE = 'manifest.json'
REPORTS_DIR = 'reports'
REQUIRED_FILES = (DAMPER_FILE, f'{WEIGHTS_BASE}.npz', f'{WEIGHTS_BASE}.json', GAINS_FILE)
FORMAT = 1


class ProfileError(ValueError):
    """A profile folder that cannot be used as it is (one line: which file, what to do)."""


@dataclass(frozen=True)
class DamperProfile:
    """
    A verified profile folder: the paths of its files and its manifest.

    Attributes
    ----------
    root : Path
        The folder.
    gains_profile : str
        The profile of ``gains.yaml`` the graph runs.
    manifest : dict
        The manifest as read.

    """

    root: Path
    gains_profile: str
    manifest: dict = field(default_factory=dict)

    @property
    def damper(self) -> Path:
        """Return the damper file."""
        return self.root / DAMPER_FILE

    @property
    def weights(self) -> Path:
        """Return the inverse's base name (``inverse``, as ``load_weights`` takes it)."""
        return self.root / WEIGHTS_BASE

    @property
    def gains(self) -> Path:
        """Return the gains file."""
        return self.root / GAINS_FILE


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write a file through a temporary file and a rename: all of ``text`` or nothing."""
    path = Path(path)
    tmp = path.with_name(f'.{path.name}.tmp{os.getpid()}')
    tmp.write_text(text)
    os.replace(tmp, path)
    return path


def _listed(root: Path) -> list[str]:
    """Every file under ``root`` but the manifest and what is hidden (a name or folder ``.*``)."""
    names = []
    for path in root.rglob('*'):
        rel = path.relative_to(root)
        if (path.is_file() and rel.as_posix() != MANIFEST_FILE
                and not any(part.startswith('.') for part in rel.parts)):
            names.append(rel.as_posix())
    return sorted(names)


def write_manifest(root: str | Path, gains_profile: str,
                   inputs: Mapping[str, str] | None = None,
                   notes: Mapping[str, Any] | None = None) -> Path:
    """
    Hash every file of ``root`` (but the manifest and hidden files) into ``manifest.json``.

    Parameters
    ----------
    root : str or Path
        The profile folder; it must hold every file of :data:`REQUIRED_FILES`.
    gains_profile : str
        The profile of ``gains.yaml`` to run.
    inputs : mapping, optional
        SHA-256 of the inputs the profile was made from (the record, ...), by name.
    notes : mapping, optional
        Anything JSON-serialisable worth keeping (commands, figures).

    Returns
    -------
    Path
        The manifest written.

    """
    root = Path(root)
    missing = [name for name in REQUIRED_FILES if not (root / name).is_file()]
    if missing:
        raise ProfileError(f'{root}: cannot write a profile without {", ".join(missing)}')
    manifest = {'format': FORMAT, 'gains_profile': str(gains_profile),
                'files': {name: file_sha256(root / name) for name in _listed(root)},
                'inputs': dict(inputs or {}), 'notes': dict(notes or {})}
    return atomic_write_text(root / MANIFEST_FILE, json.dumps(manifest, indent=2) + '\n')


def assemble_profile(root: str | Path, damper: str | Path, weights: str | Path,
                     gains: str | Path, gains_profile: str,
                     reports: Mapping[str, str | Path] | None = None,
                     inputs: Mapping[str, str] | None = None,
                     notes: Mapping[str, Any] | None = None) -> DamperProfile:
    """
    Copy a damper file, an inverse, a gains file and reports into ``root``; write the manifest.

    Parameters
    ----------
    root : str or Path
        The profile folder (made if absent; files of the same names are replaced).
    damper, gains : str or Path
        The damper file and the gains file.
    weights : str or Path
        Base name of the inverse (``BASE.npz`` and ``BASE.json``).
    gains_profile : str
        The profile of the gains file to run.
    reports : mapping, optional
        ``{name under reports/: source file}``.
    inputs, notes : mapping, optional
        As :func:`write_manifest`.

    Returns
    -------
    DamperProfile
        The profile as :func:`read_profile` reads it back.

    """
    root = Path(root)
    (root / REPORTS_DIR).mkdir(parents=True, exist_ok=True)
    base = Path(weights)
    base = base.with_suffix('') if base.suffix in ('.npz', '.json') else base
    copies = {DAMPER_FILE: Path(damper), GAINS_FILE: Path(gains),
              f'{WEIGHTS_BASE}.npz': base.with_name(base.name + '.npz'),
              f'{WEIGHTS_BASE}.json': base.with_name(base.name + '.json')}
    copies.update({f'{REPORTS_DIR}/{name}': Path(src) for name, src in (reports or {}).items()})
    for name, src in copies.items():
        try:
            data = src.read_bytes()
        except OSError as exc:
            raise ProfileError(f'{src}: cannot be read for the profile ({exc.strerror})') from None
        target = root / name
        tmp = target.with_name(f'.{target.name}.tmp{os.getpid()}')
        tmp.write_bytes(data)
        os.replace(tmp, target)
    write_manifest(root, gains_profile, inputs, notes)
    return read_profile(root)


def read_profile(root: str | Path) -> DamperProfile:
    """
    Read and verify a profile folder; raise :class:`ProfileError` naming what is wrong.

    Every file the manifest lists must exist with its SHA-256, and the
    manifest must list every required file.
    """
    root = Path(root)
    if not root.is_dir():
        raise ProfileError(f'{root}: no such profile folder; give the folder calibrate_damper '
                           'wrote (or the shipped one)')
    path = root / MANIFEST_FILE
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise ProfileError(f'{path}: missing; a profile folder needs its manifest (rerun '
                           'calibrate_damper, or write_manifest after editing)') from None
    except (OSError, ValueError) as exc:
        raise ProfileError(f'{path}: unreadable ({exc}); rerun calibrate_damper') from None
    files = manifest.get('files') if isinstance(manifest, dict) else None
    if (not isinstance(files, dict) or manifest.get('format') != FORMAT
            or not isinstance(manifest.get('gains_profile'), str)):
        raise ProfileError(f'{path}: not a format-{FORMAT} profile manifest (keys format, '
                           'gains_profile, files); rerun calibrate_damper')
    for name in REQUIRED_FILES:
        if name not in files:
            raise ProfileError(f'{path}: does not list {name}; a profile needs '
                               f'{", ".join(REQUIRED_FILES)}')
    for name, digest in files.items():
        if '..' in Path(name).parts or Path(name).is_absolute():
            raise ProfileError(f'{path}: file name {name!r} leaves the folder')
        actual = file_sha256(root / name)
        if not actual:
            raise ProfileError(f'{root / name}: listed in the manifest but missing or '
                               'unreadable; restore it or rerun calibrate_damper')
        if actual != digest:
            raise ProfileError(f'{root / name}: SHA-256 {actual[:12]}... does not match the '
                               f'manifest ({str(digest)[:12]}...): the file changed or is '
                               'corrupt; restore it or rerun calibrate_damper')
    return DamperProfile(root, manifest['gains_profile'], manifest)


def profile_into_args(args: Any, parser: Any, option: str) -> DamperProfile:
    """
    Read the verified profile folder a command line names and take its files into ``args``.

    ``args.damper``, ``args.weights`` and ``args.gains`` become the profile's files; a
    profile that cannot be used is ``parser.error`` (one line, exit 2). The caller refuses
    the options the profile replaces and takes the gains profile as its options define.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options; ``option``'s value (``--damper-profile`` -> ``damper_profile``)
        is the folder.
    parser : argparse.ArgumentParser
        Says what is wrong.
    option : str
        The option that named the folder, as the user typed it.

    Returns
    -------
    DamperProfile
        The verified profile.

    """
    try:
        profile = read_profile(getattr(args, option.lstrip('-').replace('-', '_')))
    except ProfileError as exc:
        parser.error(f'{option}: {" ".join(str(exc).split())}')
    args.damper, args.weights, args.gains = (str(profile.damper), str(profile.weights),
                                             str(profile.gains))
    return profile
