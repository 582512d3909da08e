"""The identification's settings and its cases: the base scenario on an open
plane of one soil at one constant grade, heading uphill, driven either open
loop by a held torque (the paper's recipe) or in closed loop at a held speed
(the static recipe)."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from drake_gh.control.profile import ProfileConfig, TwistBreakpoint
from drake_gh.control.torque_profile import TorqueBreakpoint
from drake_gh.scenario import InitialPose, Scenario, validate
from drake_gh.terrain.elevation_config import ElevationConfig
from drake_gh.terrain.greenhouse import GreenhouseConfig

RECIPES = ("static", "paper", "both")


@dataclass
class IdentificationConfig:
    payloads_kg: list[float] = field(default_factory=lambda: [0.0, 70.0])
    grades_pct: list[float] = field(default_factory=lambda: [-4.0, -2.0, 0.0, 2.0, 4.0])
    # Paper recipe: held torque on every wheel for (b); high enough that the
    # robot moves on every soil, grade and payload (C_rr 0.1 with 70 kg takes 6 N m).
    torque_nm: float = 10.0
    # Paper recipe: step of (a), on the soil named ``step_soil``.
    step_torque_nm: tuple[float, float] = (2.0, 4.0)
    step_soil: str = "concrete"
    settle_s: float = 15.0      # paper recipe: run time of a case (and before and after the step)
    window_s: float = 2.0       # steady state: mean over the last window
    settle_tol_radps: float = 1e-3  # change over the window that counts as settled
    # Static recipe: the forward speed the PI loops hold on every grade, the
    # run time of a case, and the change of the PI torque over the last window
    # that counts as settled.
    speed_mps: float = 0.5
    hold_s: float = 20.0
    settle_tol_nm: float = 2e-3


def check_config(cfg: IdentificationConfig, recipe: str, base: Scenario) -> None:
    """Raises ValueError("<field>: message") for a setting the recipe cannot use."""
    if recipe not in RECIPES:
        raise ValueError(f"recipe: must be one of {', '.join(RECIPES)}, got {recipe!r}")
    if len(set(cfg.grades_pct)) < 2:
        raise ValueError(f"grades_pct: needs at least two different grades, got {cfg.grades_pct}")
    if any(abs(g) > 30.0 for g in cfg.grades_pct):
        raise ValueError(f"grades_pct: must be within +-30 %, got {cfg.grades_pct}")
    if not cfg.payloads_kg:
        raise ValueError("payloads_kg: needs at least one payload")
    if any(not 0.0 <= p <= 75.0 for p in cfg.payloads_kg):
        raise ValueError(f"payloads_kg: must be in [0, 75] kg, got {cfg.payloads_kg}")
    if recipe in ("paper", "both"):
        if not cfg.torque_nm > 0:
            raise ValueError(f"torque_nm: must be > 0, got {cfg.torque_nm}")
        names = [s.name for s in soils_of(base)]
        if cfg.step_soil not in names:
            raise ValueError(f"step_soil: {cfg.step_soil!r} is not a soil of the scenario "
                             f"({', '.join(names)})")
    if recipe in ("static", "both"):
        gate = base.estimator.min_speed_mps
        if not cfg.speed_mps > gate:
            raise ValueError(f"speed_mps: must be above the estimator's speed gate "
                             f"({gate:g} m/s, estimator.min_speed_mps), got {cfg.speed_mps:g}")
        if not cfg.hold_s > cfg.window_s:
            raise ValueError(f"hold_s: must be longer than the {cfg.window_s:g} s window, "
                             f"got {cfg.hold_s:g}")


def case_scenario(base: Scenario, soil, payload_kg: float, grade_pct: float,
                  torque_profile=None, duration_s: float = 15.0,
                  speed_mps: float | None = None) -> Scenario:
    """The base scenario on an open plane of one soil and constant grade, heading
    uphill (+x); driven open loop by ``torque_profile`` [(t, left, right)], or,
    with ``speed_mps``, in closed loop (``twist_profile``: the PI per side with
    the base scenario's gains and reference filter, feedforward off) at that
    forward speed from t = 0."""
    if (torque_profile is None) == (speed_mps is None):
        raise ValueError("case_scenario: give either a torque profile or a speed")
    sc = copy.deepcopy(base)
    sc.name = f"identify_{soil.name or soil.id}_p{payload_kg:g}_g{grade_pct:+g}"
    sc.description = "identification case"
    sc.duration_s = float(duration_s)
    sc.robot.payload_kg = float(payload_kg)
    sc.terrain.soils = []
    sc.terrain.sectors = []
    sc.terrain.default_soil = copy.deepcopy(soil)
    sc.terrain.greenhouse = GreenhouseConfig(enabled=False)
    sc.terrain.elevation = (ElevationConfig(kind="ramp", grade_pct=float(grade_pct),
                                            uphill_heading_deg=0.0)
                            if grade_pct else ElevationConfig(kind="flat"))
    sc.initial_pose = InitialPose(x_m=0.0, y_m=0.0, heading_deg=0.0)
    if speed_mps is None:
        sc.command.mode = "torque_profile"
        sc.command.torque_profile = [TorqueBreakpoint(float(t), float(a), float(b))
                                     for t, a, b in torque_profile]
    else:
        sc.command.mode = "twist_profile"
        sc.command.profile = ProfileConfig(
            kind="piecewise", breakpoints=[TwistBreakpoint(0.0, float(speed_mps), 0.0)])
    sc.control.limits.enabled = False
    sc.control.feedforward.enabled = False
    validate(sc, f"<{sc.name}>")
    return sc


def steady(t, y, t_end, cfg: IdentificationConfig, what: str, tol: float | None = None) -> float:
    """Mean of y over the last window before t_end; raises if y is still moving
    by more than ``tol`` (default ``settle_tol_radps``) over that window."""
    tol = cfg.settle_tol_radps if tol is None else tol
    win = (t > t_end - cfg.window_s - 1e-9) & (t <= t_end + 1e-9)
    first, last = y[win][0], y[win][-1]
    if abs(last - first) > tol:
        raise RuntimeError(f"{what}: not settled after {t_end:g} s "
                           f"(changed by {last - first:.4g} over the last {cfg.window_s:g} s)")
    return float(np.mean(y[win]))


def soils_of(base: Scenario) -> list:
    """The soils identified: the base scenario's table and its default soil."""
    return list(base.terrain.soils) + [base.terrain.default_soil]


def least_squares(x, y) -> tuple:
    """(slope, intercept, largest residual) of the least-squares line y = k x + c."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    k, c = np.polyfit(x, y, 1)
    return float(k), float(c), float(np.max(np.abs(y - (k * x + c))))
