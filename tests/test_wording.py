# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Words that hold: "bound", "optimal", "strongest", "ceiling" only where they are earned.

A figure called a bound, an optimum, the strongest law or a ceiling is a claim of proof
or of measured convergence. README.md, results/report.md and docs/*.md may use those
words (and bounded, bounds, optimum, optima, optimise's "optimal") only inside one of
the exact phrases of :data:`ALLOWED`, each kept with the reason it holds. A new use
fails here: reword it, or add the phrase with the proof or the measurement it cites.
"""
from __future__ import annotations

from pathlib import Path
import re

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / 'README.md', ROOT / 'results' / 'report.md',
         *sorted((ROOT / 'docs').glob('*.md'))]
WORDS = re.compile(r'\b(bound|bounded|bounds|optimal|optimum|optima|strongest|ceiling)\b',
                   re.IGNORECASE)

#: Exact phrases in which the words are allowed, and why each holds.
ALLOWED = {
    # identifiers, not claims
    '`clipped_optimal`': 'a study.json key kept for compatibility; the sentence says it is a '
                         'heuristic',
    '`clipped_optimal`, kept for compatibility': 'the same key, named as a key',
    # negations: the sentence says the thing is NOT a bound / optimum
    'A heuristic, not a bound': 'a negation (the causal MPC beats it)',
    'not a proven causal optimum': 'a negation',
    'it is not a bound on what a semi-active law could reach': 'a negation',
    # what IPOPT reports, measured per window (its success status is tabulated)
    'IPOPT gives a local optimum of each window to its tolerance':
        "IPOPT's own convergence test, whose failures the report counts",
    'the whole-road solve is a local optimum of IPOPT': "the same: IPOPT's convergence status",
    # search boxes of the fits and of GWO: parameter bounds, not claims about a figure
    'only goes as far as the bounds allow': 'the pothole fit stops at its parameter box',
    'same bounds, budget and tuning roads': "GWO's search box",
    # operating-system and timing language, not claims about a figure
    'bounded by complete_timeout_s': 'a wait ended by a timeout, by construction',
    'two CPU-bound processes': 'the load generator of the bench',
    '**Waits are bounded**': 'every wait has a timeout (docs/robustness.md lists them)',
}


def _offences(text: str) -> list[str]:
    covered = []
    for phrase in ALLOWED:
        for m in re.finditer(re.escape(phrase), text):
            covered.append((m.start(), m.end()))
    bad = []
    for m in WORDS.finditer(text):
        if not any(a <= m.start() and m.end() <= b for a, b in covered):
            line = text.count('\n', 0, m.start()) + 1
            start = max(0, m.start() - 60)
            bad.append(f'line {line}: ...{text[start:m.end() + 60]}...'.replace('\n', ' '))
    return bad


def test_claim_words_only_where_earned():
    found = {}
    for page in PAGES:
        bad = _offences(page.read_text())
        if bad:
            found[str(page.relative_to(ROOT))] = bad
    assert not found, 'claim words outside the allow-list (reword, or cite the proof or ' \
        f'the measured convergence and add the exact phrase to ALLOWED): {found}'


def test_the_check_catches_a_claim():
    assert _offences('the clairvoyant figure is an upper bound on any law')
    assert _offences('the strongest causal law measured')
    assert _offences('a ceiling of 12 %')
    assert _offences('the optimal trajectory')
    assert not _offences('A heuristic, not a bound: the causal MPC below beats it.')


def test_every_allowed_phrase_is_in_use():
    """An allow-list entry nothing uses any more is dropped, so the list stays short."""
    text = '\n'.join(page.read_text() for page in PAGES)
    unused = [phrase for phrase in ALLOWED if phrase not in text]
    assert not unused, f'allowed phrases no page uses (remove them): {unused}'
