# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The shipped docs stand alone and their parameter tables say what the code ships."""

from __future__ import annotations

from pathlib import Path
import re
import subprocess

import pytest

from sma_levitation_ros.levitation.params import PlateSimConfig
from sma_levitation_ros.params import flatten, specs
from sma_levitation_ros.sma.params import SmaSimConfig

ROOT = Path(__file__).resolve().parents[1]
#: what lies outside the package: a pointer to it cannot be followed by a user
OUTSIDE = ('../shared', '/work/', 'REFERENCE.md', 'DESIGN.md')


def tracked_files() -> list[Path]:
    out = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:                       # an sdist or install: walk instead
        return [p for p in ROOT.rglob('*') if p.is_file() and '.venv' not in p.parts
                and '.git' not in p.parts]
    return [ROOT / line for line in out.stdout.splitlines()]


def test_nothing_points_outside_the_package():
    here = Path(__file__).resolve()
    hits = []
    for path in tracked_files():
        if path.resolve() == here or path.suffix not in ('.md', '.py', '.yaml', '.rst',
                                                         '.xml', '.cfg', '.txt', ''):
            continue
        try:
            text = path.read_text()
        except (UnicodeDecodeError, OSError):
            continue
        for n, line in enumerate(text.splitlines(), 1):
            hits += [f'{path.relative_to(ROOT)}:{n}: {word}' for word in OUTSIDE
                     if word in line]
    assert not hits, '\n'.join(hits)


def test_relative_links_of_readme_and_docs_resolve():
    broken = []
    for page in [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]:
        for target in re.findall(r'\]\(([^)#\s]+)(?:#[^)]*)?\)', page.read_text()):
            if '://' not in target and not (page.parent / target).exists():
                broken.append(f'{page.relative_to(ROOT)} -> {target}')
    assert not broken, broken


@pytest.mark.parametrize('page, section', [('sma_model.md', SmaSimConfig),
                                           ('plate_model.md', PlateSimConfig)])
def test_parameter_tables_match_the_shipped_values(page, section):
    values = flatten(section())
    units = {s.name: s.unit for s in specs(section)}
    rows = 0
    for line in (ROOT / 'docs' / page).read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        keys = re.findall(r'`([a-z_0-9.]+)`', cells[1]) if len(cells) == 5 else []
        if not keys:
            continue
        rows += 1
        shown = [float(v) for v in cells[2].split(',')]
        assert len(shown) == len(keys), line
        for key, value in zip(keys, shown):
            assert value == values[key], f'{page}: {key} = {value}, the code ships ' \
                                         f'{values[key]}'
            assert cells[3] == units[key], f'{page}: {key} in {cells[3]!r}, code {units[key]!r}'
    assert rows >= 15
