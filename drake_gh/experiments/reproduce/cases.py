"""The cases of the reproduction: which scenario, payload and controller each
run uses, and the identifications whose gain files two of them read.

Feedforward table (seed Table 4), per test and payload, five variants:

- ``noff``: no feedforward;
- ``paper_table``: the slope estimator with the seed's K_ff table (Table 3,
  ``package://drake_gh/gains/paper.yaml``);
- ``paper_recipe``: the slope estimator with the gains of the paper's
  identification recipe run on this plant (``identify``, ``recipe="paper"``);
- ``static``: the slope estimator with the static recipe's gains;
- ``observer``: the load observer (``control.feedforward.source=load_observer``).

Constraint test (Test 2, payload 0 and 70):

- ``free``: ``test2_sectors.yaml``, no limits (the Test 2 ``noff`` run);
- ``adaptive``: ``constraints.yaml`` with the paper's adaptive MPC limits only
  (traction limit and yaw channel off);
- ``traction``: ``constraints.yaml`` as shipped (the full traction safety).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from drake_gh.experiments.identify import IdentificationConfig
from drake_gh.scenario import Scenario, load_scenario

SCENARIOS = {"test1": "test1_concrete.yaml", "test2": "test2_sectors.yaml"}
CONSTRAINTS_SCENARIO = "constraints.yaml"
PAYLOADS = (0, 70)
PAPER_GAINS = "package://drake_gh/gains/paper.yaml"
IDENTIFY_BASE = "test2_sectors.yaml"
RECIPE_OF_VARIANT = {"paper_recipe": "paper", "static": "static"}

# variant -> (label, overrides after the user's).
VARIANTS = {
    "noff": ("no FF", ["control.feedforward.enabled=false"]),
    "paper_table": ("FF, paper's K_ff table", [
        "control.feedforward.enabled=true", "control.feedforward.source=slope_estimator",
        "control.feedforward.uniform_k_ff=-1", f"control.feedforward.gains_file={PAPER_GAINS}"]),
    "paper_recipe": ("FF, paper recipe's K_ff", [
        "control.feedforward.enabled=true", "control.feedforward.source=slope_estimator",
        "control.feedforward.uniform_k_ff=-1"]),
    "static": ("FF, static K_ff", [
        "control.feedforward.enabled=true", "control.feedforward.source=slope_estimator",
        "control.feedforward.uniform_k_ff=-1"]),
    "observer": ("FF, load observer", [
        "control.feedforward.enabled=true", "control.feedforward.source=load_observer",
        "control.feedforward.uniform_k_ff=-1"]),
}
CONSTRAINT_VARIANTS = {
    "free": ("(a) no limits", SCENARIOS["test2"], []),
    "adaptive": ("(b) adaptive MPC limits", CONSTRAINTS_SCENARIO,
                 ["control.traction.enabled=false", "control.limits.yaw_channel=false"]),
    "traction": ("(c) full traction safety", CONSTRAINTS_SCENARIO, []),
}


@dataclass(frozen=True)
class Case:
    """One run: the file, its overrides (the user's, the payload's, the
    variant's) and where its results go."""

    test: str
    payload_kg: float
    variant: str
    file: str
    overrides: tuple

    @property
    def name(self) -> str:
        return f"{self.test}_p{self.payload_kg:g}_{self.variant}"

    def load(self, scenario_dir, gains_file: str | None = None) -> Scenario:
        extra = [f"control.feedforward.gains_file={gains_file}"] if gains_file else []
        return load_scenario(Path(scenario_dir) / self.file, list(self.overrides) + extra)


def feedforward_cases(overrides=(), tests=tuple(SCENARIOS), payloads=PAYLOADS) -> list:
    return [Case(test, p, v, SCENARIOS[test],
                 tuple(overrides) + (f"robot.payload_kg={p:g}",) + tuple(VARIANTS[v][1]))
            for test in tests for p in payloads for v in VARIANTS]


def constraint_cases(overrides=(), payloads=PAYLOADS) -> list:
    return [Case("constraints", p, v, f, tuple(overrides) + (f"robot.payload_kg={p:g}",)
                 + tuple(extra))
            for p in payloads for v, (_, f, extra) in CONSTRAINT_VARIANTS.items()]


def needed_files(tests=tuple(SCENARIOS), constraints: bool = True) -> list:
    names = [SCENARIOS[t] for t in SCENARIOS if t in tests]
    names += [IDENTIFY_BASE] + ([SCENARIOS["test2"], CONSTRAINTS_SCENARIO] if constraints else [])
    return list(dict.fromkeys(names))


def validate_cases(scenario_dir, cases) -> None:
    """Loads every case (a bad ``--set`` raises ScenarioError naming the file
    and the key) before anything runs.  The identified gain files do not
    exist yet: those cases are checked with the paper's table in their place
    (the same keys)."""
    for c in cases:
        c.load(scenario_dir, PAPER_GAINS if c.variant in RECIPE_OF_VARIANT else None)


def identification_settings() -> dict:
    """recipe -> IdentificationConfig: the identify command's defaults (Test 2's
    soils and payloads 0 and 70 on -4 ... 4 %)."""
    return {"static": IdentificationConfig(), "paper": IdentificationConfig()}
