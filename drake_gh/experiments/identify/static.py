"""The static recipe (SPEC section 7, ``--recipe static``, the default): the
feedforward gain of a torque disturbance at the plant input.

For each soil and payload, in closed loop (``twist_profile``: the PI per side,
feedforward off, the base scenario's reference filter) the robot holds a
constant forward speed v (``speed_mps``, default 0.5 m/s) straight up a
plane of that soil at each constant grade phi (default -4, -2, 0, 2, 4 %).
At the steady state the PI output u (per side, all of it PI since the
feedforward is off) is the torque the motors need there, and the estimator's
tau_slope is what the feedforward would see.  K_ff(s, p) = d u / d tau_slope,
the least-squares slope of u against tau_slope over the grades (both sides'
points): with u_ff = K_ff tau_slope the feedforward supplies, at every
grade, the change of torque the PI would otherwise have to integrate.

Closed form.  Steady state with the speed held: the PI's integral removes
the error, so every wheel turns at w = v / R (the longitudinal impulse keeps
the wheel rolling while |F_lon| < mu m_pw g) and w, v are the same on every
grade.  Per wheel (the four carry the same load m_pw = M / 4 on a plane,
M the robot's total mass):

    wheel    0 = u - C_D w - T_rr - R F_lon,   T_rr = C_rr m_pw g R tanh(100 w)
    chassis  Box2D's step v <- (v + h a) / (1 + 0.1 h) is steady for a = 0.1 v:
             4 F_lon = M g sin(phi) + 0.1 M v

    u(phi)         = R m_pw g sin(phi) + [C_D w + T_rr(w) + 0.1 R m_pw v]
    tau_slope(phi) = R m_pw g z(phi)   + C_D w,
    z(phi)         = clamp(sin(phi) + C_rr cos(phi), +-mu)      (v above the gate)

The brackets do not depend on the grade (same w, same v), so C_D, T_rr with its
tanh, the Box2D damping, the speed, the payload and R m_pw g all drop out of the
slope: with x_i = sin(phi_i), z_i = z(phi_i) over the grades,

    K_ff = sum (x_i - x_mean)(z_i - z_mean) / sum (z_i - z_mean)^2

(``closed_form_k_ff``).  Unclamped, with y_i = cos(phi_i) and S the centred sums,
K_ff = (S_xx + C_rr S_xy) / (S_xx + 2 C_rr S_xy + C_rr^2 S_yy); between two
nearby grades it is cos(phi) / (cos(phi) - C_rr sin(phi)) ~ 1 + C_rr tan(phi),
and for grades symmetric about 0 (S_xy = 0) it is 1 / (1 + C_rr^2 S_yy / S_xx),
1 - 1.4e-6 on gravel sand (C_rr 0.1) for -4 ... 4 %.  So K_ff ~ 1 on every soil
and payload.  It departs from 1
- by C_rr tan(phi) for grades off-centre (0.4 % on gravel sand around 4 %);
- where the estimator clamps F_slope at F_rmax = mu m_pw g, sin(phi) + C_rr cos(phi)
  > mu (gravel sand: above ~10 %): tau_slope stops following the grade and K_ff
  rises (the plant itself slips only above sin(phi) + 0.1 v / g > mu);
- below the estimator's speed gate (``estimator.min_speed_mps``, 0.01 m/s)
  tau_slope is 0 on every grade and there is no slope to fit: the speed must
  be above it.
"""

from __future__ import annotations

import math

import numpy as np

from drake_gh.experiments.identify.cases import (IdentificationConfig, case_scenario,
                                                 least_squares, soils_of, steady)
from drake_gh.scenario import Scenario
from drake_gh.simulate import run_scenario


def closed_form_k_ff(grades_pct, c_rr: float, mu: float, speed_mps: float,
                     gate_mps: float) -> float:
    """d u / d tau_slope of the module docstring over these grades (MVSim's soil
    law, the estimator of SPEC section 4); NaN when there is no slope to fit
    (speed below the gate, or every grade clamped)."""
    if speed_mps < gate_mps:
        return math.nan
    phi = np.arctan(np.asarray(grades_pct, float) / 100.0)
    x = np.sin(phi)
    z = np.clip(x + c_rr * np.cos(phi), -mu, mu)
    dz = z - z.mean()
    szz = float(np.sum(dz * dz))
    if szz <= 1e-15 * max(1.0, float(np.sum(x * x))):
        return math.nan
    return float(np.sum((x - x.mean()) * dz) / szz)


def hold_point(base: Scenario, soil, payload_kg: float, grade_pct: float,
               cfg: IdentificationConfig) -> dict:
    """One grade: steady PI torque and tau_slope per side at the held speed."""
    sc = case_scenario(base, soil, payload_kg, grade_pct, duration_s=cfg.hold_s,
                       speed_mps=cfg.speed_mps)
    log = run_scenario(sc).log
    t, end = log["t"], sc.duration_s
    point = {"grade_pct": float(grade_pct)}
    for side in ("l", "r"):
        point[f"u_{side}_nm"] = steady(t, log[f"u_{side}"], end, cfg, f"{sc.name} (u_{side})",
                                       cfg.settle_tol_nm)
        point[f"tau_slope_{side}_nm"] = steady(t, log[f"tau_slope_{side}"], end, cfg,
                                               f"{sc.name} (tau_slope_{side})", cfg.settle_tol_nm)
        e = steady(t, log[f"e_{side}"], end, cfg, f"{sc.name} (e_{side})")
        if abs(e) > cfg.settle_tol_radps:
            raise RuntimeError(f"{sc.name}: the speed is not held at {cfg.speed_mps:g} m/s "
                               f"(steady error {e:.3g} rad/s on the {side} side)")
        point[f"e_{side}_radps"] = e
        u_max = sc.control.pi.max_torque_nm
        if abs(point[f"u_{side}_nm"]) >= u_max:
            raise RuntimeError(f"{sc.name}: the PI torque saturates at {u_max:g} N m; "
                               "lower the speed or the grades")
    point["w_side_radps"] = float(np.mean(0.5 * (log["w_side_l"] + log["w_side_r"])[-5:]))
    return point


def static_gain(base: Scenario, soil, payload_kg: float, cfg: IdentificationConfig) -> dict:
    """K_ff = d u / d tau_slope of one soil and payload over the grades, and its
    closed form (module docstring)."""
    points = [hold_point(base, soil, payload_kg, g, cfg) for g in cfg.grades_pct]
    ts = [p[f"tau_slope_{s}_nm"] for p in points for s in ("l", "r")]
    u = [p[f"u_{s}_nm"] for p in points for s in ("l", "r")]
    if max(ts) - min(ts) < 1e-9:
        raise RuntimeError(f"{soil.name or soil.id}, payload {payload_kg:g} kg: the "
                           "estimator's tau_slope is the same on every grade; no slope to fit")
    k, c, resid = least_squares(ts, u)
    k_cf = closed_form_k_ff(cfg.grades_pct, soil.c_rr, soil.mu, cfg.speed_mps,
                            base.estimator.min_speed_mps)
    return {"soil": soil.id, "name": soil.name, "payload_kg": payload_kg, "K_ff": k,
            "K_ff_closed_form": None if math.isnan(k_cf) else k_cf, "intercept_nm": c, "max_fit_residual_nm": resid,
            "points": points}


def identify_static(base: Scenario, cfg: IdentificationConfig, progress=None) -> dict:
    """The static recipe for every soil of the base scenario (its table and its
    default soil) and every payload.  The settings are checked by the caller
    (``cases.check_config``)."""
    say = progress or (lambda msg: None)
    gains = []
    for s in soils_of(base):
        for p in cfg.payloads_kg:
            say(f"  static gain: {s.name or s.id}, payload {p:g} kg, {cfg.speed_mps:g} m/s held "
                f"on grades {', '.join(f'{g:g}' for g in cfg.grades_pct)} % ...")
            gains.append(static_gain(base, s, p, cfg))
    return {"recipe": "static", "config": {k: getattr(cfg, k) for k in cfg.__dataclass_fields__},
            "gains": gains, "default_soil": base.terrain.default_soil.id,
            "speed_gate_mps": base.estimator.min_speed_mps}
