# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Packaging checks: package.xml, setup.py, CHANGELOG.rst, requirements.txt, a colcon build."""

import ast
import datetime
import importlib
import importlib.metadata
import importlib.util
import os
from pathlib import Path
import re
import shutil
import stat
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = 'sma_levitation_ros'
EXECUTABLE = 'sma-levitation'
NODE_EXECUTABLES = ('sma_arm_sim', 'sma_ekf', 'sma_sliding_mode', 'sma_stress_pid',
                    'sma_setpoint', 'sma_position_pid', 'plate_sim', 'plate_modal_lqr',
                    'plate_one_dof', 'sma_record', 'sma_start', 'sma_excitation')
LAUNCH_FILES = ('sma_arm.launch.py', 'plate.launch.py')
# What a colcon workspace needs of the package (never .venv, build/, install/ ...).
PACKAGE_FILES = ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'config', 'launch', PKG)

# rosdep key of each <exec_depend> -> the Python module that proves it is installed.
# A new <exec_depend> must be added here (or to NO_PYTHON_MODULE) on purpose.
IMPORT_MODULE = {
    'rclpy': 'rclpy',
    'std_msgs': 'std_msgs.msg',
    'sensor_msgs': 'sensor_msgs.msg',
    'diagnostic_msgs': 'diagnostic_msgs.msg',
    'rosgraph_msgs': 'rosgraph_msgs.msg',
    'std_srvs': 'std_srvs.srv',
    'rcl_interfaces': 'rcl_interfaces.msg',
    'builtin_interfaces': 'builtin_interfaces.msg',
    'ament_index_python': 'ament_index_python.packages',
    'python3-numpy': 'numpy',
    'python3-scipy': 'scipy',
    'python3-numba': 'numba',
    'python3-yaml': 'yaml',
    'python3-matplotlib': 'matplotlib',
    'python3-rosbags-pip': 'rosbags',
    'python3-ruamel.yaml': 'ruamel.yaml',
    'launch': 'launch',
    'launch_ros': 'launch_ros.actions',
}
NO_PYTHON_MODULE = frozenset()
# Not on PyPI (the launch files' imports): checked where a ROS 2 install or a colcon
# workspace provides them, skipped elsewhere.
NOT_ON_PYPI = frozenset({'launch', 'launch_ros'})


def _package_xml():
    return ET.parse(ROOT / 'package.xml').getroot()


def _exec_depends():
    return [e.text.strip() for e in _package_xml().findall('exec_depend')]


def test_package_xml_is_format3_ament_python():
    root = _package_xml()
    assert root.tag == 'package'
    assert root.get('format') == '3'
    assert root.findtext('name') == PKG
    assert root.findtext('export/build_type') == 'ament_python'
    assert root.findtext('license') == 'Apache-2.0'
    maintainer = root.find('maintainer')
    assert maintainer is not None and maintainer.get('email')
    assert [e.text for e in root.findall('test_depend')] == ['python3-pytest']


def test_setup_py_version_matches_package_xml():
    proc = subprocess.run(
        [sys.executable, 'setup.py', '--version'], cwd=ROOT, capture_output=True, text=True,
        timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    reported = proc.stdout.strip().splitlines()[-1]
    assert reported == _package_xml().findtext('version').strip()


def test_installed_version_matches_package_xml():
    """The environment's install of the package (./dev reinstalls on a change) agrees."""
    assert importlib.metadata.version(PKG) == _package_xml().findtext('version').strip()


CHANGELOG_TITLE = f'Changelog for package {PKG}'
CHANGELOG_SECTION = re.compile(r'(\d+)\.(\d+)\.(\d+) \((\d{4}-\d{2}-\d{2})\)')


def changelog_sections(text):
    """
    Check CHANGELOG.rst text in the ROS format (REP 132, catkin_generate_changelog).

    :return: ``[(version tuple, date, bullet count)]``, newest first.
    :raises AssertionError: naming the first line that breaks the format.
    """
    lines = [line for line in text.splitlines() if not line.startswith('.. ')]
    while lines and not lines[0].strip():
        lines.pop(0)
    bar = '^' * len(CHANGELOG_TITLE)
    assert lines[:3] == [bar, CHANGELOG_TITLE, bar], (
        f'CHANGELOG.rst must open with the title {CHANGELOG_TITLE!r} over- and underlined '
        f'with ^: {lines[:3]}')
    sections = []
    for i, line in enumerate(lines[3:], start=3):
        m = CHANGELOG_SECTION.fullmatch(line)
        if m:
            assert i + 1 < len(lines) and lines[i + 1] == '-' * len(line), (
                f'{line!r} is not underlined with {len(line)} dashes')
            date = datetime.date.fromisoformat(m.group(4))
            sections.append([tuple(int(g) for g in m.groups()[:3]), date, 0])
        elif line.startswith('* '):
            assert sections, f'bullet before any version section: {line!r}'
            sections[-1][2] += 1
        elif line.strip() and not line.startswith('  ') and set(line) != {'-'}:
            raise AssertionError(f'CHANGELOG.rst line {i}: neither a section, a bullet nor '
                                 f'its continuation: {line!r}')
    return [tuple(s) for s in sections]


def test_changelog_format_and_newest_version():
    sections = changelog_sections((ROOT / 'CHANGELOG.rst').read_text(encoding='utf-8'))
    assert sections, 'CHANGELOG.rst has no version section'
    assert all(n > 0 for _, _, n in sections), f'a version without bullet items: {sections}'
    versions = [v for v, _, _ in sections]
    assert versions == sorted(versions, reverse=True) and len(set(versions)) == len(versions)
    dates = [d for _, d, _ in sections]
    assert dates == sorted(dates, reverse=True), 'dates must not rise going down'
    newest = '.'.join(map(str, versions[0]))
    assert newest == _package_xml().findtext('version').strip(), (
        f'CHANGELOG.rst newest {newest} != package.xml <version>')


def test_changelog_reads_as_catkin_pkg_reads_it():
    """Bloom's reader (catkin_pkg.changelog) sees the same package and versions."""
    from catkin_pkg.changelog import get_changelog_from_path

    changelog = get_changelog_from_path(str(ROOT / 'CHANGELOG.rst'), PKG)
    assert changelog is not None and changelog.package_name == PKG
    # catkin_pkg keeps the versions oldest first; the file lists them newest first
    versions = [version for version, _, _ in changelog.foreach_version(reverse=True)]
    ours = ['.'.join(map(str, v)) for v, _, _ in
            changelog_sections((ROOT / 'CHANGELOG.rst').read_text(encoding='utf-8'))]
    assert versions == ours


@pytest.mark.parametrize('edit', [
    lambda s: s.replace('Changelog for package', 'Changes of'),
    lambda s: s.replace('------------------\n', '-----\n', 1),
    lambda s: s.replace(' (20', ' (twenty', 1),
    lambda s: s.replace('\n* ', '\n+ ', 1),
])
def test_changelog_check_catches(edit):
    text = edit((ROOT / 'CHANGELOG.rst').read_text(encoding='utf-8'))
    with pytest.raises(AssertionError):
        sections = changelog_sections(text)
        assert sections and all(n > 0 for _, _, n in sections)


def test_every_exec_depend_is_mapped():
    unmapped = set(_exec_depends()) - set(IMPORT_MODULE) - NO_PYTHON_MODULE
    assert not unmapped, f'add these <exec_depend> keys to IMPORT_MODULE: {sorted(unmapped)}'


def test_every_third_party_import_of_the_package_has_an_exec_depend():
    """A module the installed package imports is declared, so rosdep installs it."""
    declared = {IMPORT_MODULE[k].split('.')[0] for k in _exec_depends() if k in IMPORT_MODULE}
    imported = set()
    for path in (ROOT / PKG).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.Import):
                imported.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                imported.add(node.module.split('.')[0])
    third_party = imported - set(sys.stdlib_module_names) - {PKG, '__future__'}
    assert 'numpy' in third_party and 'rclpy' in third_party
    assert third_party <= declared, f'no <exec_depend> for: {sorted(third_party - declared)}'


@pytest.mark.parametrize('key', [k for k in _exec_depends() if k in IMPORT_MODULE])
def test_exec_depend_imports(key):
    try:
        importlib.import_module(IMPORT_MODULE[key])
    except ImportError as exc:
        if key not in NOT_ON_PYPI:
            raise
        pytest.skip(f'{key} is not on PyPI and cannot be imported here ({exc})')


def test_requirements_are_all_pinned():
    lines = [line.split('#', 1)[0].strip()
             for line in (ROOT / 'requirements.txt').read_text().splitlines()]
    reqs = [line for line in lines if line]
    assert reqs
    unpinned = [r for r in reqs if '==' not in r]
    assert not unpinned, f'requirements.txt pins every version with ==: {unpinned}'


@pytest.mark.parametrize('script', ['dev', '.ci/run'])
def test_entry_scripts_are_executable(script):
    mode = (ROOT / script).stat().st_mode
    assert mode & stat.S_IXUSR, f'{script} is not executable (git update-index --chmod=+x)'


def _copy_package(dest):
    dest.mkdir(parents=True)
    ignore = shutil.ignore_patterns('__pycache__', '*.pyc', '*.egg-info')
    for name in PACKAGE_FILES:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=ignore)
        elif src.exists():
            shutil.copy2(src, dest / name)


def _run(cmd, **kwargs):
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False,
                          **kwargs)
    assert proc.returncode == 0, (
        f'{cmd} exited {proc.returncode}\n--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}')
    return proc


@pytest.mark.skipif(importlib.util.find_spec('colcon_core') is None,
                    reason='colcon is not installed (colcon-common-extensions, requirements.txt)')
def test_colcon_build_installs_package(tmp_path):
    _copy_package(tmp_path / 'src' / PKG)
    install = tmp_path / 'install'
    env = dict(os.environ)
    env.update(
        COLCON_HOME=str(tmp_path / 'colcon_home'),  # no user defaults.yaml or mixins
        COLCON_EXTENSION_BLOCKLIST='colcon_core.event_handler.desktop_notification',
    )
    _run([sys.executable, '-m', 'colcon', '--log-base', str(tmp_path / 'log'), 'build',
          '--base-paths', str(tmp_path / 'src'),
          '--build-base', str(tmp_path / 'build'),
          '--install-base', str(install)],
         cwd=tmp_path, env=env)

    prefix = install / PKG
    exe = prefix / 'lib' / PKG / EXECUTABLE
    assert exe.is_file(), f'{exe} missing'
    assert os.access(exe, os.X_OK), f'{exe} is not executable'
    assert (prefix / 'share/ament_index/resource_index/packages' / PKG).is_file()
    assert (prefix / 'share' / PKG / 'package.xml').is_file()
    for cfg in sorted((ROOT / 'config').iterdir()):
        assert (prefix / 'share' / PKG / 'config' / cfg.name).is_file(), cfg.name
    assert sorted(p.name for p in (ROOT / 'launch').glob('*.launch.py')) == sorted(LAUNCH_FILES)
    for name in LAUNCH_FILES:      # where `ros2 launch sma_levitation_ros NAME` looks
        assert (prefix / 'share' / PKG / 'launch' / name).is_file(), name

    # Run it as a ROS user would, after sourcing the workspace, and make sure the package
    # comes from the install tree rather than from the editable copy in the venv.
    sourced = f'. "{install}/setup.sh" && '
    where = _run(['sh', '-c', sourced + 'exec "$0" -c "$1"', sys.executable,
                  f'import {PKG}; print({PKG}.__file__)'], cwd=tmp_path, env=env)
    assert Path(where.stdout.strip()).resolve().is_relative_to(install.resolve())
    assert (ROOT / PKG / 'cli.py').is_file(), (
        f'{PKG}/cli.py (console_scripts {EXECUTABLE} = {PKG}.cli:main) does not exist')
    _run(['sh', '-c', sourced + 'exec "$0" --help', str(exe)], cwd=tmp_path, env=env)

    # Every node executable is where `ros2 run` looks, and starts from there: with a
    # misspelled parameter it refuses to start, naming the key (exit 2, no hang).
    for name in NODE_EXECUTABLES:
        node_exe = prefix / 'lib' / PKG / name
        assert node_exe.is_file() and os.access(node_exe, os.X_OK), f'{node_exe} missing'
    bad = subprocess.run(
        ['sh', '-c', sourced + 'exec "$0" --ros-args -p smc.gian:=1.0',
         str(prefix / 'lib' / PKG / 'sma_sliding_mode')],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60, check=False)
    assert bad.returncode == 2, bad.stderr
    assert "unknown parameter 'smc.gian'" in bad.stderr


def test_node_processes_get_the_fastdds_profile_unless_one_is_named(monkeypatch):
    """ros_env gives the shipped profile (5 s of announcements, 50 ms heartbeat), or the user's."""
    from sma_levitation_ros.engine.processes import ros_env
    from sma_levitation_ros.resources import DDS_PROFILE_VARIABLES
    for var in DDS_PROFILE_VARIABLES:
        monkeypatch.delenv(var, raising=False)
    path = Path(ros_env(7)['FASTRTPS_DEFAULT_PROFILES_FILE'])
    assert path.samefile(ROOT / 'config' / 'fastdds.xml')
    ns = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    writer = ET.parse(path).getroot().find('f:data_writer', ns)
    assert writer.get('is_default_profile') == 'true'
    period = writer.find('f:times/f:heartbeatPeriod', ns)
    assert int(period.findtext('f:sec', namespaces=ns)) == 0
    assert int(period.findtext('f:nanosec', namespaces=ns)) == 50_000_000
    participant = ET.parse(path).getroot().find('f:participant', ns)
    assert participant.get('is_default_profile') == 'true'
    announce = participant.find('f:rtps/f:builtin/f:discovery_config/f:initialAnnouncements', ns)
    assert int(announce.findtext('f:count', namespaces=ns)) == 50
    assert int(announce.findtext('f:period/f:nanosec', namespaces=ns)) == 100_000_000
    for var in DDS_PROFILE_VARIABLES:
        monkeypatch.setenv(var, '/etc/my_profiles.xml')
        env = ros_env(7)
        assert env[var] == '/etc/my_profiles.xml'
        assert all(env.get(v) in (None, '/etc/my_profiles.xml') for v in DDS_PROFILE_VARIABLES)
        monkeypatch.delenv(var)
