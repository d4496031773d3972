# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The interface documentation, generated from the interface table (:mod:`..interfaces`).

``python -m sma_levitation_ros.interfaces`` prints ``docs/INTERFACES.md``; ``--write``
rewrites it and the generated blocks of ``README.md`` (between ``<!-- BEGIN GENERATED:
NAME ... -->`` and ``<!-- END GENERATED -->``); ``--check`` exits with status 1 when
either is out of date. ``test/test_interfaces.py`` checks the files against this
generator and the table against the running nodes.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import re
import sys
from typing import Any, Sequence

from . import (ALWAYS, BUILTIN_PARAMETERS, COMPOSITIONS, Executable, EXECUTABLES,
               LIFECYCLE_PARAMETER, LOCKSTEP, NAMESPACES, PUB, QOS, QOS_POLICIES, REALTIME,
               resolve, SIM_TIME, SUB, SYSTEMS, TOOLS, topic, TopicInfo, TOPICS)
from ..params import ParamSpec, specs

__all__ = ['InterfacesError', 'REGENERATE', 'qos_yaml_example', 'render_interfaces',
           'render_readme_block', 'update_readme', 'main']

INTERFACES_MD = Path('docs') / 'INTERFACES.md'
README_MD = Path('README.md')
REGENERATE = 'python -m sma_levitation_ros.interfaces --write'


class InterfacesError(RuntimeError):
    """A documentation file cannot be generated or updated; the message says why."""


def qos_yaml_example(namespace: str = NAMESPACES['sma']) -> str:
    """
    Return a params file that overrides QoS of two SMA endpoints in ``namespace``.

    sma_ekf takes the angle best-effort with a depth of 5; sma_stress_pid keeps 10
    voltage commands instead of 100 for late-joining readers.
    """
    return (
        '/**/sma_ekf:\n'
        '  ros__parameters:\n'
        '    qos_overrides:\n'
        f'      {resolve("joint_states", namespace)}:\n'
        '        subscription:\n'
        '          reliability: best_effort\n'
        '          depth: 5\n'
        '/**/sma_stress_pid:\n'
        '  ros__parameters:\n'
        '    qos_overrides:\n'
        f'      {resolve("wire_voltage", namespace)}:\n'
        '        publisher:\n'
        '          depth: 10\n')


# ------------------------------------------------------------------------ markdown
def _cell(text: Any) -> str:
    return str(text).replace('\n', ' ').replace('|', '\\|')


def _row(*cells: Any) -> str:
    return '| ' + ' | '.join(_cell(c) for c in cells) + ' |'


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    return [_row(*header), '|' + '---|' * len(header)] + [_row(*r) for r in rows]


def _code(text: str) -> str:
    return f'`{text}`'


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, float):
        if v == 0.0 or 1e-4 <= abs(v) < 1e5:
            return repr(v)
        for digits in range(1, 18):        # the shortest exponent form that reads back
            text = f'{v:.{digits}g}'
            if float(text) == v:
                return text
        return repr(v)
    if isinstance(v, str):
        return f'"{v}"'
    return str(v)


def _when(when: str) -> str:
    return {ALWAYS: 'always', LOCKSTEP: 'lockstep only', REALTIME: 'real time only',
            SIM_TIME: 'with `use_sim_time: true`'}[when]


def _names(exes: Sequence[Executable]) -> str:
    return ', '.join(_code(e.name) for e in exes)


def _from_to(system: str, info: TopicInfo) -> str:
    members = [e for e in EXECUTABLES if e.system == system]
    pubs = [e for e in members if any(p.topic == info.name and p.direction == PUB
                                      for p in e.endpoints)]
    subs = [e for e in members if any(s.topic == info.name and s.direction == SUB
                                      and s.qos != 'time_source' for s in e.endpoints)]
    clock_readers = [e for e in members if any(s.topic == info.name and s.qos == 'time_source'
                                               for s in e.endpoints)]
    src = 'every node' if pubs == members else _names(pubs)
    if info.source_note:
        src += f' ({info.source_note})'
    if clock_readers:
        dst = 'every other node (`use_sim_time`)'
    elif subs:
        dst = _names(subs)
    else:
        dst = 'recorders, monitors'
    if info.sink_note:
        dst += f' ({info.sink_note})'
    return f'{src} → {dst}'


def render_readme_block(name: str) -> str:
    """
    Return the text of README's generated block ``name`` (``topics sma``, ``topics plate``).

    :raises InterfacesError: an unknown block name.
    """
    kind, _, system = name.partition(' ')
    if kind != 'topics' or system not in TOPICS:
        raise InterfacesError(f'README.md: unknown generated block {name!r} (known: '
                              + ', '.join(f'topics {s}' for s in TOPICS) + ')')
    rows = [(_code(t.name), t.type, t.content, _from_to(system, t)) for t in TOPICS[system]]
    return '\n'.join(_table(('topic', 'type', 'content, units', 'from → to'), rows)) + '\n'


def _parameter_rows(exe: Executable) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = []
    for s in specs(exe.config):
        rows.append((_code(s.name), s.type.__name__, _code(_value(s.default)), s.unit or '–',
                     _range(s), 'yes' if s.read_only else '', 'yes' if exe.is_live(s.name)
                     else '', s.description))
    return rows


def _range(s: ParamSpec) -> str:
    if s.choices:
        return 'one of ' + ', '.join(_code(c) for c in s.choices)
    return s.range_text()


def _endpoint_rows(exe: Executable, direction: str) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = []
    kind = 'publisher' if direction == PUB else 'subscription'
    for e in exe.endpoints:
        if e.direction != direction:
            continue
        q = QOS[e.qos]
        override = (_code(f'qos_overrides.{resolve(e.topic, exe.namespace)}.{kind}.<policy>')
                    if q.overridable else 'none')
        rows.append((_code(e.topic), topic(exe.system, e.topic).type, q.summary(),
                     _when(e.when), override))
    return rows


def _executable_section(exe: Executable) -> list[str]:
    _, ns, params_file = SYSTEMS[exe.system]
    out = [f'### `{exe.name}`', '',
           f'{exe.role}. Node `{exe.node_name}`, class `{exe.module}.{exe.node_class}`, '
           f'default namespace `{ns}`:', '',
           '```sh',
           f'ros2 run sma_levitation_ros {exe.name} --ros-args -r __ns:={ns} \\',
           f'    --params-file install/sma_levitation_ros/share/sma_levitation_ros/'
           f'{params_file}',
           '```', '',
           f'Lockstep: `{exe.lockstep_parameter}: true`'
           + (' and `use_sim_time: true`.' if exe.lockstep_uses_sim_time
              else ' (it keeps wall time and publishes `/clock`).'), '']
    for direction, label in ((PUB, 'Publishes'), (SUB, 'Subscribes')):
        rows = _endpoint_rows(exe, direction)
        out += [f'{label}:', ''] + _table(('topic', 'type', 'QoS', 'when', 'QoS override'),
                                          rows) + ['']
    if exe.services:
        out += ['Services:', '']
        out += _table(('service', 'full name', 'type', 'what it does'),
                      [(_code(s.name), _code(resolve(s.name, ns, exe.node_name)), s.type,
                        s.description) for s in exe.services]) + ['']
    else:
        out += ['Services: none besides the parameter services every node has.', '']
    if exe.lifecycle:
        lp = LIFECYCLE_PARAMETER
        out += [f'Lifecycle: a managed node (see "Lifecycle" above), parameter `{lp.name}` '
                f'(bool, default `{_value(lp.default)}`, read-only: {lp.description}). '
                f'Deactivate {exe.deactivate}.', '']
    n = len(specs(exe.config))
    out += [f'Parameters ({n}, class `{exe.config.__module__}.{exe.config.__name__}`, '
            f'section `/**/{exe.node_name}` of `{params_file}`, which holds these defaults):',
            '']
    out += _table(('name', 'type', 'default', 'unit', 'range', 'read-only', 'live',
                   'description'), _parameter_rows(exe)) + ['']
    return out


def _lifecycle_section() -> list[str]:
    managed = [e for e in EXECUTABLES if e.lifecycle]
    plain = [e for e in EXECUTABLES if not e.lifecycle]
    name = LIFECYCLE_PARAMETER.name
    ns = NAMESPACES['sma']
    return [
        '### Lifecycle', '',
        f'{_names(managed)} are lifecycle (managed) nodes; {_names(plain)} are plain '
        f'nodes. With `{name}: true` (the default) a lifecycle node configures and '
        'activates itself at start-up, so `ros2 run` behaves as for a plain node and a bad '
        'params file stops it with one line (exit status 2). With '
        f'`{name}: false` it waits unconfigured, with no parameters but `{name}` and '
        "rclpy's, and no topics, for a lifecycle manager or `ros2 lifecycle set`:", '',
        '```sh',
        f'ros2 run sma_levitation_ros sma_stress_pid --ros-args -r __ns:={ns} '
        f'-p {name}:=false &',
        f'ros2 lifecycle set {ns}/sma_stress_pid configure   # parameters, topics',
        f'ros2 lifecycle set {ns}/sma_stress_pid activate    # output on',
        f'ros2 lifecycle set {ns}/sma_stress_pid deactivate  # 0 V once, then nothing',
        f'ros2 lifecycle set {ns}/sma_stress_pid cleanup     # topics, parameters gone',
        '```', '',
        '- **configure** declares the parameters (from the params file and `-p`, read '
        'anew each time), validates them, builds the controller or filter and creates '
        'the topics and timers. A bad value or unknown key fails the transition, with the '
        'reason in the log, and the node stays unconfigured.',
        '- **activate** starts fresh (PID, estimator and input pairing reset) and turns '
        'the output on.',
        "- **deactivate** commands the node's safe output (below, per node); inputs are "
        'then ignored and counted (`ignored_inputs` in the diagnostics) and nothing is '
        'published on the output topics. `/diagnostics` keeps reporting, with the '
        'lifecycle state (`lifecycle_state`).',
        '- **cleanup** destroys the topics and timers and undeclares the parameters; '
        '**shutdown** does the same, after a deactivate when active. A node process '
        'takes the shutdown transition when it gets SIGINT (Ctrl-C) or SIGTERM, so an '
        'active `sma_stress_pid` or `sma_position_pid` leaves 0 V behind before it '
        "exits (status 0); after SIGKILL only the amplifier's command timeout is left.",
        '',
        'Besides the services listed, rclpy publishes each transition on '
        '`~/transition_event` (`lifecycle_msgs/msg/TransitionEvent`).', '',
    ]


def render_interfaces() -> str:
    """Return the text of docs/INTERFACES.md."""
    out = [
        '<!-- Copyright 2026 sma_levitation_ros developers -->',
        '<!-- SPDX-License-Identifier: Apache-2.0 -->',
        f'<!-- Generated by `{REGENERATE}` from sma_levitation_ros/interfaces/ and the '
        'Params classes: edit those, not this file. test/test_interfaces.py fails when it '
        'is out of date, or when the table differs from what the nodes create. -->',
        '',
        '# Interfaces of sma_levitation_ros',
        '',
        'Every executable with its topics, services and parameters. Topic names are '
        "relative to the node's namespace unless they start with `/`; the runner "
        '(`sma-levitation run`) uses the default namespaces below, and '
        '`-r __ns:=/other` moves a node. SI units and radians everywhere (REP 103); '
        'temperatures in °C. Types are as `ros2 topic type` prints them.',
        '',
        "Two ways to run: **real time** (the default: timers on each node's monotonic clock, "
        'stamps from its ROS clock) and **lockstep** '
        '(the simulator advances one sample per command and publishes `/clock`; every '
        'other node sets `use_sim_time: true` and its lockstep parameter). Endpoints '
        'marked "lockstep only" or "with `use_sim_time: true`" exist only then.',
        '',
        '## Executables',
        '',
    ]
    out += _table(('executable', 'node', 'default namespace', 'parameters', 'role'),
                  [(_code(e.name), _code(e.node_name), _code(e.namespace),
                    _code(e.config.__name__), e.role) for e in EXECUTABLES])
    out += ['', 'Tools (console scripts whose topics are chosen on the command line):', '']
    out += _table(('executable', 'node', 'role', 'interfaces'),
                  [(_code(t.name), _code(t.node_name), t.role, t.interfaces) for t in TOOLS])
    out += ['', 'Compositions (several of the nodes above in one process):', '']
    out += _table(('executable', 'nodes (default first)', 'role'),
                  [(_code(c.name), ', '.join(_code(n) for n in c.default) + '; also '
                    + ', '.join(_code(n) for n in c.composable if n not in c.default),
                    c.role) for c in COMPOSITIONS])
    out += ['', '## Topics', '']
    for system, (title, ns, _) in SYSTEMS.items():
        out += [f'### {title} (namespace `{ns}`)', '', render_readme_block(f'topics {system}')]
    out += ['## QoS profiles', '',
            'Every endpoint uses one of these. "Overridable" ones declare the standard '
            'rclpy QoS parameters (see "Overriding QoS" below).', '']
    out += _table(('profile', 'reliability', 'durability', 'history, depth', 'overridable',
                   'what for'),
                  [(_code(k), q.reliability, q.durability, q.history_depth(),
                    'yes' if q.overridable else 'no', q.why)
                   for k, q in QOS.items()])
    out += ['', '## Nodes', '',
            "Besides the parameters listed, every node has rclpy's "
            + ', '.join(_code(p) for p in BUILTIN_PARAMETERS)
            + ' and its parameter services (`~/describe_parameters`, `~/get_parameters`, '
            '`~/set_parameters`, …). "live" parameters may change while the node runs '
            '(`ros2 param set`); every other change is refused with a reason. A value '
            'outside its range is refused; an unknown key stops the node at start-up.', '']
    out += _lifecycle_section()
    for exe in EXECUTABLES:
        out += _executable_section(exe)
    ex_ns = NAMESPACES['sma']
    out += [
        '## Overriding QoS', '',
        'Each overridable endpoint declares three read-only parameters, '
        '`qos_overrides.<fully qualified topic>.<publisher|subscription>.<policy>` with '
        '`<policy>` one of ' + ', '.join(_code(p) for p in QOS_POLICIES) + ' '
        "(rclpy's `QoSOverridingOptions.with_default_policies()`); the topic is the "
        'resolved name, namespace included. Values: `reliability`: `reliable`, '
        '`best_effort` or `system_default`; `history`: `keep_last`, `keep_all` or '
        '`system_default`; `depth`: an integer. Durability is not overridable. They are '
        'read once, when the endpoint is created: set them in a params file or with `-p`, '
        'not with `ros2 param set`.', '',
        'A params file (here for namespace `' + ex_ns + '`):', '',
        '```yaml',
        qos_yaml_example(ex_ns).rstrip('\n'),
        '```', '',
        'or on the command line:', '',
        '```sh',
        f'ros2 run sma_levitation_ros sma_stress_pid --ros-args -r __ns:={ex_ns} \\',
        f'    -p qos_overrides.{ex_ns}/wire_voltage.publisher.reliability:=best_effort',
        '```', '',
        'A best-effort publisher does not match a reliable subscription: make the '
        "readers (the other nodes' control subscriptions are reliable) best-effort too. "
        'The runner (`sma-levitation run --engine ros`) sets '
        "`qos_overrides.<topic>.publisher.depth` itself to the run's length so that its "
        "recorder loses nothing. `/diagnostics` and rclpy's own `/clock` subscription "
        'have no override parameters.', '',
        'A `qos_overrides.*` key that names no endpoint or policy of the node (a '
        'misspelled topic) is refused at start-up by name, like any unknown parameter. '
        "The runner's `--params` file "
        'takes the parameters of the Params classes and refuses `qos_overrides` '
        'keys, with the reason (it sets QoS by mode); give them to `ros2 run` (or a '
        "launch file) instead. It accepts `use_sim_time` and a lifecycle node's "
        '`autostart`, which it sets itself, and prints a note for each.', '',
    ]
    return '\n'.join(out)


# ------------------------------------------------------------------------ README blocks
_BLOCK = re.compile(
    r'(?P<begin>^<!-- BEGIN GENERATED: (?P<name>[a-z]+ [a-z]+)\b[^\n]*-->\n)'
    r'(?P<body>.*?)'
    r'(?P<end>^<!-- END GENERATED -->$)', re.S | re.M)

#: the blocks README.md must hold
README_BLOCKS = tuple(f'topics {system}' for system in TOPICS)


def update_readme(text: str) -> str:
    """
    Return README text with every generated block rewritten.

    :raises InterfacesError: an unknown block, or a block of README_BLOCKS missing.
    """
    found = [m.group('name') for m in _BLOCK.finditer(text)]
    missing = [b for b in README_BLOCKS if b not in found]
    if missing:
        raise InterfacesError(f'README.md has no generated block {missing[0]!r}: add '
                              f'"<!-- BEGIN GENERATED: {missing[0]} -->" and '
                              '"<!-- END GENERATED -->" lines where it belongs')
    return _BLOCK.sub(lambda m: m.group('begin') + render_readme_block(m.group('name'))
                      + m.group('end'), text)


def _root() -> Path:
    return Path(__file__).resolve().parents[2]


def _outputs(root: Path) -> dict[Path, str]:
    readme = root / README_MD
    if not readme.is_file() or not (root / 'package.xml').is_file():
        raise InterfacesError(f'{root} is not the source tree (no README.md and '
                              'package.xml): pass --root')
    return {root / INTERFACES_MD: render_interfaces(),
            readme: update_readme(readme.read_text(encoding='utf-8'))}


def main(argv: Sequence[str] | None = None) -> int:
    """
    Print docs/INTERFACES.md, or write / check it and README's generated blocks.

    :param argv: command-line arguments (default: ``sys.argv[1:]``).
    :return: exit status: 0, 1 when ``--check`` finds a file out of date, 2 on an error.
    """
    parser = argparse.ArgumentParser(
        prog='python -m sma_levitation_ros.interfaces',
        description='Generate the interface documentation from the code.')
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument('--write', action='store_true',
                      help='rewrite docs/INTERFACES.md and the generated README.md blocks')
    mode.add_argument('--check', action='store_true',
                      help='exit 1 if docs/INTERFACES.md or README.md is out of date')
    parser.add_argument('--root', type=Path, default=None,
                        help='source tree (default: the one this module is in)')
    args = parser.parse_args(argv)
    if not (args.write or args.check):
        sys.stdout.write(render_interfaces())
        return 0
    try:
        outputs = _outputs(args.root or _root())
    except InterfacesError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    stale = [p for p, text in outputs.items()
             if not p.is_file() or p.read_text(encoding='utf-8') != text]
    if args.check:
        for p in stale:
            print(f'{p} is out of date: run {REGENERATE}', file=sys.stderr)
        return 1 if stale else 0
    for p in stale:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(outputs[p], encoding='utf-8')
        print(f'wrote {p}', file=sys.stderr)
    return 0
