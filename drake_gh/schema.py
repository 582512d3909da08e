"""Config dataclasses that check themselves, and raw YAML checked against them.

Every system's config is a dataclass declared beside the system.  Each has a
``check(self, path)`` method that raises :class:`ConfigError` naming the dotted
key path of the first bad field (``control.mpc.horizon``); the scenario
composes the configs and adds the file name to the message.

This module knows no system: it holds the generic parts only (the YAML files
themselves are read by ``drake_gh.yaml_files``) --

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
    """A bad config value: the dotted key path and what is wrong with it.

    ``source`` is the file at fault when it is not the one being loaded (a
    ``base`` file of it); None otherwise.
    """

    def __init__(self, key: str, message: str, source=None):
        self.key = key
        self.message = message
        self.source = None if source is None else str(source)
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


# A number as YAML 1.2 writes it.  PyYAML follows YAML 1.1, where a float needs
# a dot, so ``1e-3`` and ``1e9`` reach the schema as strings.
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
_NON_FINITE = re.compile(r"[-+]?\.?(nan|inf|infinity)", re.IGNORECASE)


def check_raw(value, tp, key: str = ""):
    """Checks one raw YAML value against the schema type ``tp``; raises
    ConfigError with the key path of the first unknown key or wrong type.

    Returns the value, with numbers that PyYAML left as strings (``1e-3``)
    turned into floats where the schema wants a float; mappings and lists are
    changed in place."""
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(key or "(top level)", f"expected a mapping, got {show(value)}")
        hints = typing.get_type_hints(tp)
        names = schema_fields(tp)
        for k, v in value.items():
            sub = f"{key}.{k}" if key else str(k)
            if k not in names:
                raise ConfigError(sub, "unknown key (expected one of: " + ", ".join(names) + ")")
            value[k] = check_raw(v, hints[k], sub)
        return value
    if typing.get_origin(tp) is list:
        if not isinstance(value, list):
            raise ConfigError(key, f"expected a list, got {show(value)}")
        (item_tp,) = typing.get_args(tp)
        for i, item in enumerate(value):
            value[i] = check_raw(item, item_tp, f"{key}[{i}]")
        return value
    if tp is float and isinstance(value, str):
        text = value.strip()
        if _NUMBER.fullmatch(text):
            value = float(text)
        elif _NON_FINITE.fullmatch(text):
            raise ConfigError(key, f"must be finite, got {text}")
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
    return value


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

_PART = re.compile(r"^(\w+)((?:\[[^\[\]]*\])*)$")
_BRACKETS = re.compile(r"\[([^\[\]]*)\]")


class ListIndex:
    """A list index of a --set key as written (``[1]``, or ``.1``); ``value``
    is the index, or None when the text is not a whole number >= 0."""

    def __init__(self, text: str):
        self.text = text.strip()
        self.value = int(self.text) if self.text.isdigit() else None

    def __repr__(self) -> str:
        return f"ListIndex({self.text!r})"


def split_key(dotted: str) -> list:
    """``a.b[1].c`` as ``['a', 'b', ListIndex('1'), 'c']`` (also ``a.b.1.c``)."""
    parts = []
    for p in re.split(r"\.(?![^\[]*\])", dotted):  # dots outside brackets
        m = _PART.match(p)
        if p.isdigit():
            parts.append(ListIndex(p))
        elif m:
            parts.append(m.group(1))
            parts += [ListIndex(t) for t in _BRACKETS.findall(m.group(2))]
        else:
            parts.append(p)
    return parts


def _prefix(parts) -> str:
    """The dotted key of the first parts (``terrain.soils``)."""
    out = ""
    for p in parts:
        if isinstance(p, ListIndex):
            out += f"[{p.text}]"
        else:
            out += f".{p}" if out else str(p)
    return out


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
        if typing.get_origin(schema) is list and not isinstance(p, ListIndex):
            p = ListIndex(p)  # a.soils.x.mu: x stands where a list index must
        if isinstance(p, ListIndex):
            where = _prefix(parts[:i])
            if typing.get_origin(schema) is not list or not isinstance(node, list):
                raise ConfigError(key, f"--set: {where} is not a list, [{p.text}] cannot index it")
            n = len(node)
            size = f"{where} has {n} item{'s' if n != 1 else ''}"
            if p.value is None:
                raise ConfigError(key, f"list index must be a whole number >= 0, got "
                                       f"{p.text!r} ({size})")
            if p.value >= n:
                raise ConfigError(key, f"--set: no list item [{p.value}]: {size}"
                                       + (f" (indices 0..{n - 1})" if n else ""))
            if last:
                node[p.value] = parse_scalar(text)
                return
            node = node[p.value]
            schema = typing.get_args(schema)[0]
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
