"""The cases of a sweep: the Cartesian product of ``--vary`` lists, each grid case
run with each of ``--samples`` seeded draws of the ``--sample`` keys; and the key
that identifies a run (a hash of its resolved scenario and the contents of the
files it names)."""

from __future__ import annotations

import hashlib
import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_gh.scenario import ScenarioError, dump_scenario, file_fields, load_scenario, with_changes

__all__ = ["SweepCase", "parse_vary", "parse_sample", "draw_samples", "sweep_cases",
           "case_key", "validate_cases"]


@dataclass(frozen=True)
class SweepCase:
    index: int
    values: tuple          # ((key, text), ...) of the varied keys
    overrides: tuple       # base --set assignments, then the case's
    grid: int = 0          # index of the grid case
    sample: int | None = None   # index of the sample, None without --sample
    sampled: tuple = ()    # ((key, text), ...) of the sampled keys

    @property
    def name(self) -> str:
        base = f"case_{self.grid:03d}"
        return base if self.sample is None else f"{base}_s{self.sample:03d}"

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.values + self.sampled)


def parse_vary(spec: str) -> tuple[str, list[str]]:
    """``key=v1,v2,...`` -> (key, [v1, v2, ...]); the values stay text, parsed like --set."""
    if "=" not in spec:
        raise ValueError(f"--vary {spec!r}: expected dotted.key=value1,value2,...")
    key, text = spec.split("=", 1)
    key = key.strip()
    values = [v.strip() for v in text.split(",")]
    if not key or not values or any(v == "" for v in values):
        raise ValueError(f"--vary {spec!r}: expected dotted.key=value1,value2,...")
    return key, values


def _number(spec: str, text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise ValueError(f"--sample {spec!r}: {text!r} is not a number") from None
    if not np.isfinite(x):
        raise ValueError(f"--sample {spec!r}: {text!r} is not finite")
    return x


def parse_sample(spec: str) -> tuple[str, str, tuple]:
    """``key=uniform:a:b``, ``key=normal:mean:std`` or ``key=choice:v1,v2,...`` ->
    (key, kind, parameters)."""
    usage = f"--sample {spec!r}: expected dotted.key=uniform:a:b, normal:mean:std or choice:v1,v2,..."
    if "=" not in spec:
        raise ValueError(usage)
    key, text = (s.strip() for s in spec.split("=", 1))
    kind, _, rest = text.partition(":")
    if not key or not rest:
        raise ValueError(usage)
    if kind == "choice":
        values = [v.strip() for v in rest.split(",")]
        if any(v == "" for v in values):
            raise ValueError(usage)
        return key, kind, tuple(values)
    if kind in ("uniform", "normal"):
        parts = rest.split(":")
        if len(parts) != 2:
            raise ValueError(usage)
        a, b = (_number(spec, p.strip()) for p in parts)
        if kind == "uniform" and not a < b:
            raise ValueError(f"--sample {spec!r}: uniform needs a < b")
        if kind == "normal" and not b >= 0:
            raise ValueError(f"--sample {spec!r}: normal needs std >= 0")
        return key, kind, (a, b)
    raise ValueError(usage)


def draw_samples(samples, n: int, seed: int) -> list[tuple]:
    """``n`` draws of the parsed ``--sample`` keys from ``numpy.random.default_rng(seed)``:
    [((key, text), ...), ...].  Key by key, all ``n`` values of one before the next, so
    the draws depend only on the specs, ``n`` and ``seed``."""
    rng = np.random.default_rng(seed)
    columns = []
    for key, kind, params in samples:
        if kind == "uniform":
            vals = [repr(float(x)) for x in rng.uniform(params[0], params[1], n)]
        elif kind == "normal":
            vals = [repr(float(x)) for x in rng.normal(params[0], params[1], n)]
        else:
            vals = [params[int(i)] for i in rng.integers(0, len(params), n)]
        columns.append([(key, v) for v in vals])
    return [tuple(col[i] for col in columns) for i in range(n)]


def sweep_cases(varies, overrides=(), samples=(), n_samples: int = 0,
                seed: int = 0) -> list[SweepCase]:
    """The Cartesian product of the --vary lists, in their order (last varies fastest),
    each grid case with each of the ``n_samples`` draws of ``samples`` (--sample specs)."""
    parsed = [parse_vary(v) for v in varies]
    drawn = [parse_sample(s) for s in samples]
    keys = [k for k, _ in parsed] + [k for k, _, _ in drawn]
    if len(set(keys)) != len(keys):
        raise ValueError(f"--vary/--sample: a key is given twice ({', '.join(keys)})")
    if drawn and n_samples < 1:
        raise ValueError(f"--samples: must be >= 1 with --sample, got {n_samples}")
    if n_samples and not drawn:
        raise ValueError("--samples: needs at least one --sample KEY=...")
    if not parsed and not drawn:
        raise ValueError("--vary/--sample: nothing to vary")
    draws = draw_samples(drawn, n_samples, seed) if drawn else [None]
    cases = []
    for g, combo in enumerate(itertools.product(*[vals for _, vals in parsed])):
        values = tuple(zip([k for k, _ in parsed], combo))
        for s, sampled in enumerate(draws):
            sampled = sampled or ()
            cases.append(SweepCase(
                len(cases), values,
                tuple(overrides) + tuple(f"{k}={v}" for k, v in values + sampled),
                grid=g, sample=None if not drawn else s, sampled=sampled))
    return cases


def _file_digest(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return "sha256:" + h.hexdigest()


def case_key(sc) -> str:
    """A run's identity: the SHA-256 of its resolved scenario with every file it names
    replaced by the hash of the file's contents (the same files elsewhere give the
    same key; a changed file gives another)."""
    changes = {}
    for field, cfg, name in file_fields(sc):
        node = getattr(cfg, name)
        if node and Path(node).is_file():
            changes[field] = _file_digest(node)
    text = dump_scenario(with_changes(sc, **changes) if changes else sc)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def validate_cases(scenario_path, cases) -> dict:
    """Loads every case (nothing has run yet): {case index: key}.  A case that does not
    load raises ScenarioError naming the case and its values."""
    keys = {}
    for case in cases:
        try:
            sc = load_scenario(scenario_path, case.overrides)
        except ScenarioError as err:
            raise ScenarioError(err.source, err.key,
                                f"{err.message} (sweep {case.name}: {case.label})") from None
        keys[case.index] = case_key(sc)
    return keys
