"""Scenario files as raw YAML: duplicate keys refused, ``base:`` files merged.

The raw data (plain dicts and lists) then goes through ``drake_gh.schema``'s
checks and pydrake's ``yaml_load_typed``.  Imports nothing of drake_gh but
``drake_gh.schema``.
"""

from drake_gh.schema import ConfigError, show



BASE_KEY = "base"


def _first_line(err: Exception) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def _duplicate_keys(node, path: str = ""):
    """The first key written twice in one mapping of a composed YAML document,
    as (dotted key path, line of the second), or None."""
    import yaml

    if isinstance(node, yaml.MappingNode):
        seen = set()
        for k, v in node.value:
            if k.tag == "tag:yaml.org,2002:merge":
                continue
            name = k.value if isinstance(k, yaml.ScalarNode) else None
            sub = f"{path}.{name}" if path else str(name)
            if name is not None:
                if name in seen:
                    return sub, k.start_mark.line + 1
                seen.add(name)
            found = _duplicate_keys(v, sub)
            if found:
                return found
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            found = _duplicate_keys(v, f"{path}[{i}]")
            if found:
                return found
    return None


def _read_one_file(p) -> dict:
    """The raw data of one YAML file, read by pydrake's loader (its tags and
    private ``_`` keys); ConfigError for a missing, unreadable, empty or
    non-mapping file and for a key written twice in one mapping."""
    import yaml

    from pydrake.common.yaml import yaml_load_data

    if not p.is_file():
        raise ConfigError("", "no such scenario file")
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError("", f"cannot read: {_first_line(err)}") from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as err:
        raise ConfigError("", f"not valid YAML: {_first_line(err)}") from None
    if node is None:
        raise ConfigError("", "empty scenario file")
    dup = _duplicate_keys(node)
    if dup:
        raise ConfigError(dup[0], f"duplicate key (line {dup[1]})")
    try:
        raw = yaml_load_data(text)
    except Exception as err:  # constructor errors of PyYAML
        raise ConfigError("", f"not valid YAML: {_first_line(err)}") from None
    if not isinstance(raw, dict):
        raise ConfigError("(top level)", f"expected a mapping, got {show(raw)}")
    return raw


def deep_merge(base, own):
    """``own`` over ``base``: mappings merged key by key, anything else
    (lists, scalars) replaced.  Neither argument is changed."""
    import copy

    if isinstance(base, dict) and isinstance(own, dict):
        out = copy.deepcopy(base)
        for k, v in own.items():
            out[k] = deep_merge(base[k], v) if k in base else copy.deepcopy(v)
        return out
    return copy.deepcopy(own)


def load_yaml_file(path) -> dict:
    """The raw YAML data of a config file (a mapping).

    A top-level ``base: OTHER.yaml`` (relative to the file) names a file whose
    data lies under this one's (:func:`deep_merge`); bases may chain.
    ConfigError when a file is missing, empty or not valid YAML, has a key
    twice in one mapping, or a base is missing or leads back to itself; its
    ``source`` names the base file at fault, when it is not ``path``."""
    from pathlib import Path

    top = Path(path)
    chain = []
    layers = []
    p = top
    while True:
        here = None if p == top else p
        chain.append(p.resolve())
        try:
            raw = _read_one_file(p)
        except ConfigError as err:
            raise ConfigError(err.key, err.message, here) from None
        base = raw.pop(BASE_KEY, None)
        layers.append(raw)
        if base is None:
            break
        if not isinstance(base, str) or not base.strip():
            raise ConfigError(BASE_KEY, f"expected a file name, got {show(base)}", here)
        nxt = Path(base)
        if not nxt.is_absolute():
            nxt = p.parent / nxt
        if not nxt.is_file():
            raise ConfigError(BASE_KEY, f"no such base file: {nxt}", here)
        if nxt.resolve() in chain:
            names = " -> ".join(str(c) for c in chain + [nxt.resolve()])
            raise ConfigError(BASE_KEY, f"base files form a cycle: {names}", here)
        p = nxt
    raw = layers.pop()
    while layers:
        raw = deep_merge(raw, layers.pop())
    return raw
