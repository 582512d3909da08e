"""The paper's results, reproduced in one call: the feedforward table (seed
Table 4, five variants per test and payload), the constraint test and the
figures of both (``drake-gh reproduce --out DIR``).

Every case is loaded before anything runs (a bad ``--set`` is one
ScenarioError and nothing is written).  The two identifications (static and
paper recipe, on the base scenario ``test2_sectors.yaml``) run once and write
their outputs, ``gains.yaml`` among them, to ``DIR/identify_static/`` and
``DIR/identify_paper/``; the ``static`` and ``paper_recipe`` variants read
those files.  Writes ``DIR/table4.md/json``, ``DIR/constraints.md/json`` and
the figures ``DIR/test1.png``, ``DIR/test2.png``, ``DIR/constraints.png``
(each file under a temporary name, then renamed), and with ``write_runs``
every run's outputs in ``DIR/<case>/``.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from drake_gh.experiments.identify import identify, write_identification
from drake_gh.experiments.reproduce.cases import (CONSTRAINT_VARIANTS, IDENTIFY_BASE, PAYLOADS,
                                                  RECIPE_OF_VARIANT, SCENARIOS, VARIANTS, Case,
                                                  constraint_cases, feedforward_cases,
                                                  identification_settings, needed_files,
                                                  validate_cases)
from drake_gh.experiments.reproduce.tables import (PAPER, constraint_markdown, constraint_rows,
                                                   constraint_targets, feedforward_markdown,
                                                   feedforward_rows, feedforward_targets,
                                                   run_summary, sector_order)
from drake_gh.files import atomic_write, write_text
from drake_gh.scenario import dump_scenario, load_scenario
from drake_gh.simulate import run_scenario, write_outputs

__all__ = ["PAPER", "SCENARIOS", "VARIANTS", "CONSTRAINT_VARIANTS", "Plan", "plan", "reproduce",
           "needed_files"]

# Log columns the figures and tables read.
_KEPT = ("t", "y", "vx", "soil", "grade_pct", "w_side_l", "w_side_r", "w_ref_l", "w_ref_r",
         "w_ref_f_l", "w_ref_f_r", "tau_l", "tau_r", "F_lon_lf", "F_lon_rf", "F_lon_lr",
         "F_lon_rr", "F_max", "F_max_lf", "F_max_rf", "F_max_lr", "F_max_rr", "slip_lf",
         "slip_rf", "slip_lr", "slip_rr")


@dataclass
class Plan:
    scenario_dir: Path
    overrides: tuple
    feedforward: list = field(default_factory=list)
    constraints: list = field(default_factory=list)


def plan(scenario_dir, overrides=(), tests=tuple(SCENARIOS), payloads=PAYLOADS,
         constraints: bool = True) -> Plan:
    """Every case of the reproduction, each loaded once to check it (raises
    ScenarioError for a bad override, before anything runs)."""
    d = Path(scenario_dir)
    p = Plan(d, tuple(overrides), feedforward_cases(overrides, tests, payloads),
             constraint_cases(overrides, payloads) if constraints else [])
    load_scenario(d / IDENTIFY_BASE, list(overrides))
    validate_cases(d, p.feedforward + p.constraints)
    return p


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _identify(p: Plan, out: Path, settings: dict, say) -> dict:
    """recipe -> absolute path of its gains.yaml (and the identification's numbers)."""
    base = load_scenario(p.scenario_dir / IDENTIFY_BASE, list(p.overrides))
    recipes = sorted({RECIPE_OF_VARIANT[c.variant] for c in p.feedforward
                      if c.variant in RECIPE_OF_VARIANT})
    out_files = {}
    for recipe in recipes:
        t0 = time.perf_counter()
        say(f"identification, {recipe} recipe, on {IDENTIFY_BASE} ...")
        result = identify(base, settings[recipe], recipe=recipe, progress=say)
        folder = out / f"identify_{recipe}"
        write_identification(result, folder, f"drake-gh reproduce ({recipe} recipe, "
                                             f"{IDENTIFY_BASE})")
        gains = {(g["soil"], g["payload_kg"]): g["K_ff"] for g in result["gains"]}
        out_files[recipe] = {"gains_file": str((folder / "gains.yaml").resolve()),
                             "K_ff": {f"{s}/{pl:g}": k for (s, pl), k in gains.items()},
                             "wall_time_s": round(time.perf_counter() - t0, 2)}
    return out_files


def _kept(log: dict) -> dict:
    return {k: log[k] for k in _KEPT if k in log}


def reproduce(scenario_dir, out_dir, overrides=(), progress=True, write_runs=False,
              tests=tuple(SCENARIOS), payloads=PAYLOADS, constraints: bool = True,
              identification: dict | None = None, the_plan: Plan | None = None) -> dict:
    """Runs the plan (``plan``'s arguments, or ``the_plan`` already checked) and
    writes the tables and figures.  ``identification``: recipe ->
    IdentificationConfig (default: the identify command's settings)."""
    from drake_gh.viz.compare import plot_constraints, plot_feedforward
    from drake_gh.viz.plots import soil_names

    t_start = time.perf_counter()
    say = _stderr if progress else (lambda msg: None)
    p = the_plan or plan(scenario_dir, overrides, tests, payloads, constraints)
    out = Path(out_dir)
    ident = _identify(p, out, identification or identification_settings(), say)

    logs, summaries, scenarios, dumps = {}, {}, {}, {}

    def run(case: Case, key):
        gains = ident[RECIPE_OF_VARIANT[case.variant]]["gains_file"] \
            if case.variant in RECIPE_OF_VARIANT else None
        sc = case.load(p.scenario_dir, gains)
        text = dump_scenario(sc)
        same = next((k for k, (d, _) in dumps.items() if d == text), None)
        if same is not None:  # the same scenario, already run (deterministic)
            say(f"{case.name}: the same scenario as {dumps[same][1]}, not run again")
            if write_runs:  # the same outputs in this case's folder too
                for f in sorted((out / dumps[same][1]).iterdir()):
                    if f.is_file():
                        atomic_write(out / case.name / f.name,
                                     lambda tmp, f=f: shutil.copyfile(f, tmp))
            logs[key], summaries[key] = logs[same], summaries[same]
            scenarios[key] = scenarios[same]
            return
        label = (VARIANTS.get(case.variant) or CONSTRAINT_VARIANTS[case.variant])[0]
        first = (" (with the first run without limits that finds F_long,max per sector)"
                 if sc.control.limits.needs_first_run and not sc.control.limits.offline_log else "")
        say(f"{case.name}: {case.file}, {label}, {case.payload_kg:g} kg{first} ...")
        res = run_scenario(sc)
        if write_runs:
            write_outputs(res, out / case.name)
        logs[key], summaries[key] = _kept(res.log), run_summary(res.metrics, res.log)
        scenarios[key], dumps[key] = res.scenario, (text, case.name)

    for c in p.feedforward:
        run(c, (c.test, c.payload_kg, c.variant))
    for c in p.constraints:
        run(c, ("constraints", c.payload_kg, c.variant))

    files = []
    ff_runs = {k: v for k, v in summaries.items() if k[0] != "constraints"}
    rows = feedforward_rows(ff_runs)
    targets = feedforward_targets(rows)
    table = {"rows": rows, "targets": targets, "identification": ident,
             "overrides": list(p.overrides)}
    files += [out / "table4.json", out / "table4.md"]
    write_text(files[-2], json.dumps(table, indent=1) + "\n")
    write_text(files[-1], feedforward_markdown(rows, targets))
    for test in sorted({k[0] for k in ff_runs}):
        panels = [(pl, {VARIANTS[v][0]: logs[test, pl, v] for v in VARIANTS
                        if (test, pl, v) in logs and v != "paper_recipe"})
                  for pl in sorted({k[1] for k in ff_runs if k[0] == test})]
        sc = scenarios[test, panels[0][0], "noff"]
        f = out / f"{test}.png"
        atomic_write(f, lambda tmp, sc=sc, panels=panels: plot_feedforward(
            f"Test {test[-1]} ({sc.name}): feedforward off and on", sc, panels, tmp))
        files.append(f)

    c_runs = {k[1:]: v for k, v in summaries.items() if k[0] == "constraints"}
    if c_runs:
        p0 = min(k[0] for k in c_runs)
        sc = scenarios["constraints", p0, "free"]
        sectors = sector_order(logs["constraints", p0, "free"])
        names = soil_names(sc)
        c_rows = constraint_rows(c_runs, sectors)
        c_targets = constraint_targets(c_rows)
        files += [out / "constraints.json", out / "constraints.md"]
        write_text(files[-2], json.dumps({"rows": c_rows, "targets": c_targets,
                                          "sectors": sectors,
                                          "sector_names": {str(k): v for k, v in names.items()},
                                          "overrides": list(p.overrides)}, indent=1) + "\n")
        write_text(files[-1], constraint_markdown(c_rows, c_targets, sectors, names))
        panels = [(pl, {CONSTRAINT_VARIANTS[v][0]: logs["constraints", pl, v]
                        for v in CONSTRAINT_VARIANTS if ("constraints", pl, v) in logs})
                  for pl in sorted({k[0] for k in c_runs})]
        f = out / "constraints.png"
        atomic_write(f, lambda tmp: plot_constraints(
            "Constraint test (Test 2): traction force with and without the limits", sc,
            panels, tmp))
        files.append(f)
    wall = time.perf_counter() - t_start
    say(f"reproduce: {len(logs)} cases in {wall:.0f} s")
    return {"rows": rows, "files": files, "wall_time_s": wall,
            "constraints": c_rows if c_runs else []}
