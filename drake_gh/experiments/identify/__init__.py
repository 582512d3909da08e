"""SPEC section 7, identification: K_ff(s, p) of this plant as a gain-schedule
file that ``control.feedforward.gains_file`` takes in place of the seed's table.

Two recipes on the plant of a base scenario (its vehicle, soils, estimator,
rolling resistance, physics period; by default the shipped Test 2), each case
the robot driving straight up an open plane of one soil at a constant grade:

- ``static`` (the default, ``static.py``): in closed loop at a held speed,
  K_ff = d u / d tau_slope, the steady PI torque against the estimator's
  steady output; about 1 on every soil and payload (closed form there).
- ``paper`` (``paper.py``): open loop at a held torque, K_ff = -K_s / K_m from
  the steady speed against tau_slope and a torque step; 15 / 9 on this plant,
  a positive feedback of speed (explained there).

``both`` runs the two and writes the static gains, with the paper recipe's
beside them in the table, the JSON and the figure.
"""

from __future__ import annotations

from drake_gh.experiments.identify.cases import (RECIPES, IdentificationConfig, case_scenario,
                                                 check_config)
from drake_gh.experiments.identify.output import (gain_schedule_yaml, table_markdown,
                                                  write_identification)
from drake_gh.experiments.identify.paper import identify_paper, motor_model, slope_gain
from drake_gh.experiments.identify.static import (closed_form_k_ff, hold_point, identify_static,
                                                  static_gain)
from drake_gh.scenario import Scenario

__all__ = ["RECIPES", "IdentificationConfig", "identify", "case_scenario", "gain_schedule_yaml",
           "table_markdown", "write_identification", "motor_model", "slope_gain",
           "static_gain", "hold_point", "closed_form_k_ff", "identify_static", "identify_paper"]


def identify(base: Scenario, cfg: IdentificationConfig | None = None, recipe: str = "static",
             progress=None) -> dict:
    """Runs ``recipe`` (static, paper or both) for every soil of the base scenario
    (its table and its default soil) and every payload of ``cfg``.  A bad
    setting raises ValueError("<field>: message") before anything runs."""
    cfg = cfg or IdentificationConfig()
    check_config(cfg, recipe, base)
    if recipe == "paper":
        return identify_paper(base, cfg, progress)
    result = identify_static(base, cfg, progress)
    if recipe == "both":
        result["paper"] = identify_paper(base, cfg, progress)
    return result
