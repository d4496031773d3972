# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Linters as tests, the ament way, run by ``./dev test``.

- flake8 with ament_flake8's settings and plugins (setup.cfg ``[flake8]``);
- pydocstyle with ament_pep257's default ("ament") convention;
- the project's two-line copyright and SPDX licence header on every Python file;
- package.xml checked as ament_xmllint and bloom would (well-formed, format 3, the
  schema's required elements in the schema's order), without the network;
- mypy on the core (setup.cfg ``[mypy]``).

Each test prints every violation, one per line, with a per-file count.
"""

from collections import Counter
import configparser
import os
from pathlib import Path
import re
import subprocess
import sys
import xml.dom.minidom
import xml.etree.ElementTree as ET

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Folders never linted: tools' output and the virtual environment (setup.cfg's exclude).
EXCLUDED_DIRS = frozenset({'.git', '.venv', '__pycache__', 'build', 'install', 'log', 'out'})

# ament_flake8/configuration/ament_flake8.ini (ament_lint, Jazzy).
AMENT_FLAKE8 = {
    'extend-ignore': 'C816,D100,D101,D102,D103,D104,D105,D106,D107,D203,D212,D404,I202',
    'import-order-style': 'google',
    'max-line-length': '99',
    'show-source': 'true',
    'statistics': 'true',
}
# The plugins ament_flake8 runs with (its package.xml's exec_depends).
AMENT_FLAKE8_PLUGINS = ('flake8-builtins', 'flake8-comprehensions', 'flake8-docstrings',
                        'flake8_import_order', 'flake8-quotes')
# ament_pep257's "ament" convention: every pydocstyle check but these.
AMENT_PEP257_IGNORE = ('D100', 'D101', 'D102', 'D103', 'D104', 'D105', 'D106', 'D107',
                       'D203', 'D212', 'D404')

HEADER = ('# Copyright 2026 sma_levitation_ros developers',
          '# SPDX-License-Identifier: Apache-2.0')


def python_files():
    """Return every .py file of the checkout, relative to ROOT, sorted."""
    found = []
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in EXCLUDED_DIRS and not d.startswith('.')
                   and not d.endswith('.egg-info')]
        found.extend(Path(folder, f).relative_to(ROOT) for f in files if f.endswith('.py'))
    return sorted(found)


def _report(violations, what):
    """Return a message listing ``violations`` (``path:...`` lines) with per-file counts."""
    per_file = Counter(v.split(':', 1)[0] for v in violations)
    counts = '\n'.join(f'{n:5d}  {path}' for path, n in sorted(per_file.items()))
    return (f'{len(violations)} {what} in {len(per_file)} files:\n' + '\n'.join(violations)
            + f'\n--- per file\n{counts}')


def test_python_files_are_found():
    files = python_files()
    assert Path('setup.py') in files
    assert Path('test/test_lint.py') in files
    assert not [f for f in files if f.parts[0] in EXCLUDED_DIRS]


def test_flake8_config_is_ament_flake8s():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / 'setup.cfg')
    ours = dict(cfg['flake8'])
    differs = {k: (ours.get(k), v) for k, v in AMENT_FLAKE8.items() if ours.get(k) != v}
    assert not differs, f'setup.cfg [flake8] is not ament_flake8.ini (ours, ament): {differs}'
    assert set(ours) - set(AMENT_FLAKE8) == {'exclude'}, 'only exclude may be added'


def test_flake8_runs_with_ament_plugins():
    proc = subprocess.run([sys.executable, '-m', 'flake8', '--version'], cwd=ROOT,
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    missing = [p for p in AMENT_FLAKE8_PLUGINS if p + ':' not in proc.stdout]
    assert not missing, f'flake8 runs without {missing} (requirements.txt):\n{proc.stdout}'


def test_flake8():
    # Only setup.cfg, as ament_flake8 passes --config (no user or tox configuration).
    proc = subprocess.run(
        [sys.executable, '-m', 'flake8', '--config', 'setup.cfg', '--no-show-source',
         '--format', '%(path)s:%(row)d:%(col)d: %(code)s %(text)s',
         *map(str, python_files())],
        cwd=ROOT, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode in (0, 1), proc.stderr
    violations = [line for line in proc.stdout.splitlines() if re.match(r'\S+\.py:\d+:', line)]
    assert proc.returncode == 0 and not violations, _report(violations, 'flake8 violations')


def test_pep257():
    from pydocstyle import check
    from pydocstyle.violations import Error

    violations = []
    for path in python_files():
        for error in check([str(path)], ignore=list(AMENT_PEP257_IGNORE)):
            if isinstance(error, Error):
                violations.append(f'{path}:{error.line}: {error.code} {error.short_desc}'
                                  f' ({error.definition})')
            else:  # a file pydocstyle cannot parse
                violations.append(f'{path}:0: {error}')
    assert not violations, _report(violations, 'pep257 violations')


def test_pep257_reports_a_violation(tmp_path):
    """The pep257 check is live: a multi-line docstring on its first line fails."""
    from pydocstyle import check

    bad = tmp_path / 'bad.py'
    bad.write_text('def f():\n    """Do it.\n\n    More.\n    """\n')
    codes = {e.code for e in check([str(bad)], ignore=list(AMENT_PEP257_IGNORE))}
    assert 'D213' in codes


def _header_violation(text):
    lines = text.splitlines()
    if lines and lines[0].startswith('#!'):
        lines = lines[1:]
    if tuple(lines[:2]) != HEADER:
        got = ' / '.join(lines[:2]) or '(empty file)'
        return f'the first lines are not the two-line header: {got!r}'
    return None


def test_copyright_and_licence_headers():
    violations = []
    for path in python_files():
        problem = _header_violation((ROOT / path).read_text(encoding='utf-8'))
        if problem:
            violations.append(f'{path}:1: {problem}')
    assert not violations, _report(violations, 'files without the header') + (
        '\nexpected, after an optional #! line:\n' + '\n'.join(HEADER))


@pytest.mark.parametrize('text,ok', [
    ('\n'.join(HEADER) + '\n"""Doc."""\n', True),
    ('#!/usr/bin/env python3\n' + '\n'.join(HEADER) + '\n', True),
    ('"""Doc."""\n' + '\n'.join(HEADER) + '\n', False),
    (HEADER[0] + '\n', False),
    ('', False),
])
def test_header_check_itself(text, ok):
    assert (_header_violation(text) is None) == ok


# package_format3.xsd: the first three children in this order, export last, and only these.
FORMAT3_HEAD = ('name', 'version', 'description')
FORMAT3_ELEMENTS = frozenset(FORMAT3_HEAD + (
    'maintainer', 'license', 'url', 'author', 'build_depend', 'build_export_depend',
    'buildtool_depend', 'buildtool_export_depend', 'exec_depend', 'depend', 'doc_depend',
    'test_depend', 'conflict', 'replace', 'group_depend', 'member_of_group', 'export'))
FORMAT3_XSD = 'http://download.ros.org/schema/package_format3.xsd'


def package_xml_violations(path):
    """Return what ament_xmllint / the format 3 schema would reject in ``path``."""
    try:
        dom = xml.dom.minidom.parse(str(path))
    except Exception as exc:  # expat's ExpatError, or an unreadable file
        return [f'not well-formed: {exc}']
    problems = []
    models = [n for n in dom.childNodes
              if n.nodeType == n.PROCESSING_INSTRUCTION_NODE and n.target == 'xml-model']
    if not any(FORMAT3_XSD in n.data for n in models):
        problems.append(f'no <?xml-model href="{FORMAT3_XSD}" ...?> schema reference')
    root = ET.parse(path).getroot()
    if root.tag != 'package' or root.get('format') != '3':
        problems.append(f'root is <{root.tag} format={root.get("format")!r}>, '
                        'not <package format="3">')
    tags = [child.tag for child in root if isinstance(child.tag, str)]
    if tuple(tags[:3]) != FORMAT3_HEAD:
        problems.append(f'the first elements are {tags[:3]}, not {list(FORMAT3_HEAD)}')
    unknown = sorted(set(tags) - FORMAT3_ELEMENTS)
    if unknown:
        problems.append(f'elements not in format 3: {unknown}')
    if 'export' in tags and tags.index('export') != len(tags) - 1:
        problems.append('<export> is not the last element')
    for tag in ('name', 'version', 'description', 'maintainer', 'license'):
        if not [e for e in root.findall(tag) if (e.text or '').strip()]:
            problems.append(f'no non-empty <{tag}>')
    for maintainer in root.findall('maintainer'):
        if not maintainer.get('email'):
            problems.append(f'<maintainer> {maintainer.text!r} has no email attribute')
    if not re.fullmatch(r'[a-z][a-z0-9_]*', root.findtext('name', '').strip()):
        problems.append('<name> is not a valid package name')
    if not re.fullmatch(r'\d+\.\d+\.\d+', root.findtext('version', '').strip()):
        problems.append('<version> is not MAJOR.MINOR.PATCH')
    if not problems:
        # What colcon and bloom themselves read (errors raise, warnings are collected).
        from catkin_pkg.package import InvalidPackage, parse_package
        warnings = []
        try:
            parse_package(str(path), warnings=warnings)
        except InvalidPackage as exc:
            problems.append(f'catkin_pkg: {exc}')
        problems.extend(f'catkin_pkg warning: {w}' for w in warnings)
    return problems


def test_package_xml_lint():
    problems = package_xml_violations(ROOT / 'package.xml')
    assert not problems, 'package.xml:\n' + '\n'.join(problems)


@pytest.mark.parametrize('edit,expected', [
    (lambda s: s.replace('</package>', ''), 'not well-formed'),
    (lambda s: s.replace('format="3"', 'format="2"'), 'not <package format="3">'),
    (lambda s: re.sub(r'<version>.*?</version>', '', s), 'the first elements are'),
    (lambda s: re.sub(r'<license>.*?</license>', '', s), 'no non-empty <license>'),
    (lambda s: s.replace('<maintainer email="dev@sma-levitation.local">', '<maintainer>'),
     'has no email'),
    (lambda s: s.replace('<version>', '<version>v'), 'not MAJOR.MINOR.PATCH'),
    (lambda s: s.replace('<export>', '<exprot/><export>'), 'not in format 3'),
])
def test_package_xml_lint_catches(tmp_path, edit, expected):
    broken = tmp_path / 'package.xml'
    broken.write_text(edit((ROOT / 'package.xml').read_text()))
    problems = package_xml_violations(broken)
    assert any(expected in p for p in problems), problems


def _mypy(*args, cwd=ROOT):
    return subprocess.run([sys.executable, '-m', 'mypy', *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300, check=False)


def test_mypy_core():
    """Mypy on the core: setup.cfg [mypy] names the files and the settings."""
    proc = _mypy()
    violations = [line for line in proc.stdout.splitlines()
                  if re.match(r'\S+\.py:\d+: error:', line)]
    assert proc.returncode in (0, 1), proc.stdout + proc.stderr
    assert proc.returncode == 0 and not violations, _report(violations, 'mypy errors')


def test_mypy_reports_an_error(tmp_path):
    bad = tmp_path / 'bad.py'
    bad.write_text('def f(x: int) -> str:\n    return x\n')
    proc = _mypy('--config-file', os.devnull, '--cache-dir', str(tmp_path / 'cache'),
                 str(bad), cwd=tmp_path)
    assert proc.returncode == 1 and 'bad.py:2: error:' in proc.stdout, proc.stdout
