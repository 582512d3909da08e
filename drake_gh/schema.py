"""Config dataclasses that check themselves, and raw YAML checked against them.

Every system's config is a dataclass declared beside the system.  Each has a
``check(self, path)`` method that raises :class:`ConfigError` naming the dotted
key path of the first bad field (``control.mpc.horizon``); the scenario
composes the configs and adds the file name to the message.

This module knows no system: it holds the generic parts only --

- :class:`ConfigError` and the small checks every ``check`` uses
  (:func:`require`, :func:`in_range`, :func:`positive`, :func:`one_of`, ...);
- :func:`check_raw`: a raw YAML value against a dataclass schema (unknown keys,
  wrong types) with the key path, which pydrake's ``yaml_load_typed`` does not
  give;
- :func:`apply_override`: ``--set dotted.key=value`` on raw YAML.

It imports nothing of ``drake_gh``.
"""

import dataclasses
import math
import re
import typing


class ConfigError(ValueError):
    """A bad config value: the dotted key path and what is wrong with it."""

    def __init__(self, key: str, message: str):
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}" if key else message)


# --------------------------------------------------------------------------
# Checks used by the configs' check(path) methods
# --------------------------------------------------------------------------


def fmt(x) -> str:
    """A number as a person writes it (90, not 90.0)."""
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return str(x)


def require(cond: bool, key: str, message: str) -> None:
    if not cond:
        raise ConfigError(key, message)


def in_range(value, lo, hi, key: str, lo_open: bool = False, hi_open: bool = False) -> None:
    ok_lo = value > lo if lo_open else value >= lo
    ok_hi = value < hi if hi_open else value <= hi
    lb = "(" if lo_open else "["
    rb = ")" if hi_open else "]"
    require(ok_lo and ok_hi, key, f"must be in {lb}{fmt(lo)}, {fmt(hi)}{rb}, got {fmt(value)}")


def positive(cfg, names, path: str) -> None:
    """Each named field of ``cfg`` > 0."""
    for name in names:
        v = getattr(cfg, name)
        require(v > 0, f"{path}.{name}", f"must be > 0, got {fmt(v)}")


def non_negative(cfg, names, path: str) -> None:
    """Each named field of ``cfg`` >= 0."""
    for name in names:
        v = getattr(cfg, name)
        require(v >= 0, f"{path}.{name}", f"must be >= 0, got {fmt(v)}")


def one_of(value, options, key: str) -> None:
    require(value in options, key, f"must be one of {', '.join(options)}, got {value!r}")


def at_least_period(value: float, period_s: float, key: str, what: str = "physics_period_s") -> None:
    require(value >= period_s, key, f"must be >= {what} ({fmt(period_s)}), got {fmt(value)}")


def increasing_times(breakpoints, key: str) -> None:
    """Breakpoints' ``t_s`` strictly increasing; at least one."""
    require(len(breakpoints) > 0, key, "needs at least one breakpoint")
    last = -math.inf
    for i, bp in enumerate(breakpoints):
        require(bp.t_s > last, f"{key}[{i}].t_s",
                f"breakpoint times must increase, got {fmt(bp.t_s)} after {fmt(last)}")
        last = bp.t_s


# --------------------------------------------------------------------------
# Raw YAML against a dataclass schema
# --------------------------------------------------------------------------


def _type_name(tp) -> str:
    if dataclasses.is_dataclass(tp):
        return "mapping"
    if typing.get_origin(tp) is list:
        return "list"
    return getattr(tp, "__name__", str(tp))


def show(value) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return str(value)


def schema_fields(tp) -> list[str]:
    """The YAML keys of a config dataclass (``ClassVar``s are not fields)."""
    return [f.name for f in dataclasses.fields(tp)]


def check_raw(value, tp, key: str = "") -> None:
    """Checks one raw YAML value against the schema type ``tp``; raises
    ConfigError with the key path of the first unknown key or wrong type."""
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(key or "(top level)", f"expected a mapping, got {show(value)}")
        hints = typing.get_type_hints(tp)
        names = schema_fields(tp)
        for k, v in value.items():
            sub = f"{key}.{k}" if key else str(k)
            if k not in names:
                raise ConfigError(sub, "unknown key (expected one of: " + ", ".join(names) + ")")
            check_raw(v, hints[k], sub)
        return
    if typing.get_origin(tp) is list:
        if not isinstance(value, list):
            raise ConfigError(key, f"expected a list, got {show(value)}")
        (item_tp,) = typing.get_args(tp)
        for i, item in enumerate(value):
            check_raw(item, item_tp, f"{key}[{i}]")
        return
    if tp is bool:
        ok = isinstance(value, bool)
    elif tp is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif tp is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok and not math.isfinite(float(value)):
            raise ConfigError(key, f"must be finite, got {value}")
    elif tp is str:
        ok = isinstance(value, str)
    else:  # pragma: no cover - the schemas use only the types above
        ok = True
    if not ok:
        raise ConfigError(key, f"expected {_type_name(tp)}, got {show(value)}")


def to_raw(obj):
    """A config dataclass (or list of them) as plain YAML data."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_raw(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, list):
        return [to_raw(x) for x in obj]
    return obj


# --------------------------------------------------------------------------
# Overrides: --set dotted.key=value
# --------------------------------------------------------------------------

_INDEX = re.compile(r"^(\w+)\[(\d+)\]$")


def split_key(dotted: str) -> list:
    parts = []
    for p in dotted.split("."):
        m = _INDEX.match(p)
        if m:
            parts += [m.group(1), int(m.group(2))]
        elif p.isdigit():
            parts.append(int(p))
        else:
            parts.append(p)
    return parts


def parse_scalar(text: str):
    import yaml  # PyYAML ships with drake's dependencies

    try:
        return yaml.safe_load(text) if text.strip() else ""
    except yaml.YAMLError:
        return text


def apply_override(raw: dict, assignment: str, root) -> None:
    """Applies ``dotted.key=value`` (list items as ``a.b[1].c``) to raw YAML
    data of the schema ``root``; ConfigError naming the key otherwise."""
    if "=" not in assignment:
        raise ConfigError(assignment, "--set expects dotted.key=value")
    key, text = assignment.split("=", 1)
    key = key.strip()
    parts = split_key(key)
    if not parts or parts[0] == "":
        raise ConfigError(key, "--set expects dotted.key=value")
    schema = root
    node = raw
    for i, p in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(p, int):
            if not isinstance(node, list) or p >= len(node):
                raise ConfigError(key, f"--set: no list item [{p}] here")
            if last:
                node[p] = parse_scalar(text)
            else:
                node = node[p]
                schema = typing.get_args(schema)[0] if typing.get_origin(schema) is list else schema
            continue
        if not dataclasses.is_dataclass(schema):
            raise ConfigError(key, f"--set: '{p}' is not inside a mapping")
        hints = typing.get_type_hints(schema)
        names = schema_fields(schema)
        if p not in names:
            raise ConfigError(key, "unknown key (expected one of: " + ", ".join(names) + ")")
        if last:
            node[p] = parse_scalar(text)
            return
        if p not in node:
            # Materialise the default so that list items can be addressed.
            node[p] = to_raw(getattr(schema(), p))
        node = node[p]
        schema = hints[p]


# --------------------------------------------------------------------------
# YAML files
# --------------------------------------------------------------------------


def load_yaml_file(path) -> dict:
    """The raw YAML data of a config file (a mapping); ConfigError (no key)
    when the file is missing or is not valid YAML."""
    from pathlib import Path

    from pydrake.common.yaml import yaml_load_file

    p = Path(path)
    if not p.is_file():
        raise ConfigError("", "no such scenario file")
    try:
        raw = yaml_load_file(str(p))
    except Exception as err:  # YAML syntax errors come from PyYAML
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ConfigError("", f"not valid YAML: {first}") from None
    return {} if raw is None else raw
