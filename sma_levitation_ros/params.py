# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Parameter dataclasses: the single source of names, units, defaults and ranges.

A parameter group is a frozen dataclass derived from :class:`Params` whose fields are
made with :func:`param` (a leaf value) or :func:`group` (a nested group). Names are
flattened with dots (``arm.inertia``), exactly as ROS 2 flattens nested YAML under
``ros__parameters``, so the same file feeds the core runner and the nodes.

No rclpy here: the node layer reads :func:`specs` to declare ROS parameters.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import functools
import math
from pathlib import Path
from typing import Any, Collection, Iterator, Mapping, Sequence, TypeVar

import yaml

__all__ = [
    'ParamError', 'ParamSpec', 'Params', 'param', 'group', 'specs', 'flatten',
    'from_flat', 'replace_flat', 'load_params_file', 'coerce', 'parse_overrides',
    'load_sections', 'format_params_yaml',
]

P = TypeVar('P', bound='Params')


class ParamError(ValueError):
    """A parameter value, key or file is invalid; the message names it."""


@dataclass(frozen=True)
class ParamSpec:
    """Description of one leaf parameter (flattened name)."""

    name: str
    type: type  # noqa: A003 - the public field name, read as spec.type by every user
    default: Any
    unit: str
    description: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    read_only: bool = False
    choices: tuple[str, ...] | None = None

    def range_text(self) -> str:
        """Human-readable range, e.g. ``(0, 20] V``."""
        if self.choices:
            return 'one of ' + ', '.join(self.choices)
        if self.lo is None and self.hi is None:
            return 'any'
        left = '(' if self.lo_open else '['
        right = ')' if self.hi_open else ']'
        lo = '-inf' if self.lo is None else f'{self.lo:g}'
        hi = 'inf' if self.hi is None else f'{self.hi:g}'
        return f'{left}{lo}, {hi}{right}'

    def check(self, value: Any) -> Any:
        """Return ``value`` coerced to this parameter's type, or raise ParamError."""
        value = coerce(self.name, self.type, value)
        if self.choices is not None and value not in self.choices:
            raise ParamError(f'{self.name}={value!r} is not {self.range_text()}')
        if self.type in (int, float):
            if not math.isfinite(value):
                raise ParamError(f'{self.name}={value!r} is not finite')
            bad = (
                (self.lo is not None
                 and (value < self.lo or (self.lo_open and value == self.lo)))
                or (self.hi is not None
                    and (value > self.hi or (self.hi_open and value == self.hi)))
            )
            if bad:
                unit = f' {self.unit}' if self.unit else ''
                raise ParamError(
                    f'{self.name}={value:g} is outside {self.range_text()}{unit}')
        return value


def coerce(name: str, typ: type, value: Any) -> Any:
    """
    Coerce ``value`` (YAML scalar or command-line string) to ``typ``.

    :raises ParamError: the value cannot be read as ``typ``.
    """
    if isinstance(value, str) and typ is not str:
        text = value.strip()
        try:
            value = float(text) if typ in (int, float) else yaml.safe_load(text)
        except (ValueError, yaml.YAMLError):
            raise ParamError(f'{name}={text!r} is not of type {typ.__name__}') from None
    if typ is bool:
        if isinstance(value, bool):
            return value
    elif typ is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
    elif typ is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif typ is str:
        if isinstance(value, str):
            return value
    raise ParamError(f'{name}={value!r} is not of type {typ.__name__}')


def param(default: Any, *, unit: str, description: str, lo: float | None = None,
          hi: float | None = None, lo_open: bool = False, hi_open: bool = False,
          read_only: bool = False, choices: tuple[str, ...] | None = None) -> Any:
    """
    Declare a leaf parameter field.

    :param default: default value; its type (bool, int, float, str) is the parameter type.
    :param unit: SI unit text ('' for dimensionless).
    :param description: one line for docs and ROS descriptors.
    :param lo: lower bound, inclusive unless ``lo_open``.
    :param hi: upper bound, inclusive unless ``hi_open``.
    :param lo_open: ``lo`` itself is out of range.
    :param hi_open: ``hi`` itself is out of range.
    :param read_only: a hardware limit: ROS nodes declare it read_only.
    :param choices: allowed values for a string parameter.
    """
    meta = {'unit': unit, 'description': description, 'lo': lo, 'hi': hi,
            'lo_open': lo_open, 'hi_open': hi_open, 'read_only': read_only,
            'choices': choices}
    return dataclasses.field(default=default, metadata={'param': meta})


def group(cls: type[Params], description: str = '', **defaults: Any) -> Any:
    """
    Declare a nested parameter group field.

    :param cls: the group's Params subclass.
    :param description: one line for docs.
    :param defaults: keyword arguments, this use's own defaults, e.g.
        ``group(PidParams, kp=2e-6)``.
    """
    factory = functools.partial(cls, **defaults) if defaults else cls
    return dataclasses.field(default_factory=factory,
                             metadata={'group': description, 'cls': cls})


@dataclass(frozen=True)
class Params:
    """Base of every parameter group: validates ranges on construction."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            meta = f.metadata.get('param')
            if meta is None:
                continue
            spec = _leaf_spec(f, f.name)
            object.__setattr__(self, f.name, spec.check(getattr(self, f.name)))
        self.validate()

    def validate(self) -> None:
        """Cross-field checks; override and raise ParamError with a reason."""


def _leaf_spec(f: dataclasses.Field, name: str, default: Any = None) -> ParamSpec:
    meta = f.metadata['param']
    default = f.default if default is None else default
    return ParamSpec(name=name, type=type(f.default), default=default, **meta)


def _walk(obj: Params, prefix: str = '') -> Iterator[tuple[str, dataclasses.Field, Any]]:
    for f in dataclasses.fields(obj):
        if 'param' in f.metadata:
            yield prefix + f.name, f, getattr(obj, f.name)
        elif 'group' in f.metadata:
            yield from _walk(getattr(obj, f.name), prefix + f.name + '.')


def specs(cls: type[Params]) -> list[ParamSpec]:
    """
    All leaf parameters of ``cls`` with flattened names, in declaration order.

    Defaults are those of ``cls()``, so a group's per-use defaults are honoured.
    """
    return [_leaf_spec(f, name, value) for name, f, value in _walk(cls())]


def flatten(obj: Params, prefix: str = '') -> dict[str, Any]:
    """Flattened ``{name: value}`` of a parameter object."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if 'param' in f.metadata:
            out[prefix + f.name] = value
        elif 'group' in f.metadata:
            out.update(flatten(value, prefix + f.name + '.'))
    return out


def from_flat(cls: type[P], values: Mapping[str, Any], *, strict: bool = True,
              where: str = '') -> P:
    """
    Build ``cls`` from flattened values; missing keys take the defaults.

    :param cls: a Params subclass.
    :param values: ``{flattened name: value}``.
    :param strict: unknown keys raise ParamError (misspellings are never ignored).
    :param where: context for messages, e.g. ``'config/sma_arm.yaml: sma_ekf'``.
    """
    known = {name for name, _, _ in _walk(cls())}
    unknown = sorted(set(values) - known)
    ctx = f'{where}: ' if where else ''
    if strict and unknown:
        raise ParamError(f'{ctx}unknown parameter {unknown[0]!r}'
                         + (f' (and {len(unknown) - 1} more)' if len(unknown) > 1 else ''))
    try:
        return _build(cls, values)
    except ParamError as exc:
        raise ParamError(f'{ctx}{exc}') from None


def _build(cls: type[P], values: Mapping[str, Any]) -> P:
    """Build ``cls`` from relative flattened names; errors carry the full name."""
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if 'param' in f.metadata:
            if f.name in values:
                kwargs[f.name] = _leaf_spec(f, f.name).check(values[f.name])
        elif 'group' in f.metadata:
            # group() always sets default_factory; dataclasses types it as maybe MISSING
            sub = f.default_factory()  # type: ignore[operator]
            dot = f.name + '.'
            sub_values = {k[len(dot):]: v for k, v in values.items() if k.startswith(dot)}
            if sub_values:
                merged = flatten(sub)
                merged.update(sub_values)
                try:
                    sub = _build(f.metadata['cls'], merged)
                except ParamError as exc:
                    raise ParamError(f'{dot}{exc}') from None
            kwargs[f.name] = sub
    return cls(**kwargs)


def replace_flat(obj: P, changes: Mapping[str, Any]) -> P:
    """Copy of ``obj`` with some flattened values changed (validated)."""
    values = flatten(obj)
    values.update(changes)
    return from_flat(type(obj), values)


def _flatten_yaml(tree: Mapping[str, Any], prefix: str, out: dict[str, Any]) -> None:
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            _flatten_yaml(value, name + '.', out)
        else:
            out[name] = value


def load_params_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """
    Read a ROS 2 parameters YAML file.

    :return: ``{node name: {flattened parameter name: value}}``; a node name keeps its
        namespace as written (``/sma_arm/sma_ekf`` stays, ``sma_ekf`` stays).

    :raises ParamError: unreadable file or a section without ``ros__parameters``.
    """
    path = Path(path)
    try:
        tree = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ParamError(f'{path}: cannot read parameters: {exc}') from None
    if not isinstance(tree, Mapping):
        raise ParamError(f'{path}: top level must map node names to sections')
    out: dict[str, dict[str, Any]] = {}
    for node, section in tree.items():
        if not isinstance(section, Mapping) or 'ros__parameters' not in section:
            raise ParamError(f'{path}: section {node!r} has no ros__parameters')
        flat: dict[str, Any] = {}
        _flatten_yaml(section['ros__parameters'] or {}, '', flat)
        out[str(node)] = flat
    return out


def parse_overrides(items: Sequence[str], schema: Mapping[str, type[Params]]
                    ) -> dict[str, dict[str, Any]]:
    """
    Resolve ``KEY=VALUE`` overrides against node sections.

    ``KEY`` is ``SECTION.NAME`` (that node only) or a bare ``NAME``, which applies to
    every section that has it (``arm.inertia`` changes the plant and every model copy).

    :return: ``{section: {name: value as text}}``.

    :raises ParamError: malformed item or a key no section knows.
    """
    names = {sec: {s.name for s in specs(cls)} for sec, cls in schema.items()}
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, value = item.partition('=')
        key = key.strip()
        if not sep or not key:
            raise ParamError(f'--set {item!r}: expected KEY=VALUE')
        sec, dot, rest = key.partition('.')
        if dot and sec in schema:
            if rest not in names[sec]:
                raise ParamError(f'--set {key}: unknown parameter {rest!r} of {sec}')
            out.setdefault(sec, {})[rest] = value
            continue
        hits = [s for s in schema if key in names[s]]
        if not hits:
            raise ParamError(f'--set {key}: unknown parameter (sections: '
                             + ', '.join(schema) + ')')
        for s in hits:
            out.setdefault(s, {})[key] = value
    return out


def _without_node_level(values: dict[str, Any], cls: type[Params], where: str,
                        node_level: Collection[str], notes: list[str] | None
                        ) -> dict[str, Any]:
    """Drop a section's node-level ROS parameters (checked booleans) and say so."""
    known = {spec.name for spec in specs(cls)}
    out: dict[str, Any] = {}
    for key, value in values.items():
        if key in known or key not in node_level:
            if key.startswith('qos_overrides.') and key not in known:
                raise ParamError(f'{where}: {key}: QoS overrides apply to ros2 run only; '
                                 'the runner sets QoS by mode (lockstep: reliable, real '
                                 'time: best effort control topics)')
            out[key] = value
            continue
        if not isinstance(value, bool):
            raise ParamError(f'{where}: {key}={value!r} must be true or false')
        if notes is not None:
            notes.append(f'{where}: {key}: {str(value).lower()} applies to ros2 run only; '
                         'the runner sets it')
    return out


def load_sections(path: str | Path | None, schema: Mapping[str, type[Params]],
                  overrides: Sequence[str] = (), *,
                  node_level: Mapping[str, Collection[str]] | None = None,
                  notes: list[str] | None = None) -> dict[str, Params]:
    """
    Parameter objects of every section of a params file, with overrides applied.

    A section missing from the file takes its defaults; a section or key the schema
    does not know is an error (named), never ignored. ``node_level`` names per section
    the ROS parameters a node takes besides its Params (``use_sim_time``, a lifecycle
    node's ``autostart``): a file meant for ``ros2 run`` may carry them, the runner sets
    them itself, so they are checked (booleans), left out and reported in ``notes``.
    ``qos_overrides.*`` keys are refused with the reason.
    """
    tree = load_params_file(path) if path is not None else {}
    unknown = [n for n in tree if n.split('/')[-1] not in schema]
    if unknown:
        raise ParamError(f'{path}: unknown node section {unknown[0]!r} (known: '
                         + ', '.join(schema) + ')')
    by_name = {n.split('/')[-1]: v for n, v in tree.items()}
    extra = parse_overrides(overrides, schema)
    out: dict[str, Params] = {}
    for sec, cls in schema.items():
        where = f'{path}: {sec}'
        values = _without_node_level(dict(by_name.get(sec, {})), cls, where,
                                     (node_level or {}).get(sec, ()), notes)
        base = from_flat(cls, values, where=where)
        if sec in extra:
            values.update(extra[sec])
            base = from_flat(cls, values, where=f'--set {sec}')
        out[sec] = base
    return out


def _yaml_scalar(v: Any) -> str:
    """Return a YAML scalar that rcl and PyYAML both read back with the same type."""
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, float):
        text = repr(v)
        if 'e' in text:
            mant, exp = text.split('e')
            mant = mant if '.' in mant else mant + '.0'
            return f"{mant}e{'-' if exp.startswith('-') else '+'}{int(exp.lstrip('+-')):02d}"
        return text if '.' in text else text + '.0'
    if isinstance(v, int):
        return str(v)
    return '"' + str(v).replace('\\', '\\\\').replace('"', '\\"') + '"'


def format_params_yaml(sections: Mapping[str, Params], *, comments: bool = True,
                       key: str = '/**/{}') -> str:
    """
    ROS 2 params-file text for ``{node name: Params}``.

    :param sections: node name -> parameter object (its values are written).
    :param comments: precede each value with its description, unit and range.
    :param key: section key pattern; the default matches the node in any namespace.
    """
    lines: list[str] = []
    for node, obj in sections.items():
        lines += [key.format(node) + ':', '  ros__parameters:']
        values = flatten(obj)
        open_groups: list[str] = []
        for spec in specs(type(obj)):
            *groups, leaf = spec.name.split('.')
            common = 0
            while (common < min(len(open_groups), len(groups))
                   and open_groups[common] == groups[common]):
                common += 1
            del open_groups[common:]
            for g in groups[common:]:
                lines.append('    ' + '  ' * len(open_groups) + f'{g}:')
                open_groups.append(g)
            indent = '    ' + '  ' * len(open_groups)
            if comments:
                unit = f' [{spec.unit}]' if spec.unit else ''
                ro = ', read-only' if spec.read_only else ''
                lines.append(f'{indent}# {spec.description}{unit}; range '
                             f'{spec.range_text()}{ro}')
            lines.append(f'{indent}{leaf}: {_yaml_scalar(values[spec.name])}')
        lines.append('')
    return '\n'.join(lines)
