"""The reproduction's tables from its runs: the feedforward table (seed Table 4
with the benchmark's normalised indices, five variants) and the constraint
test, each as JSON rows and Markdown, with the paper's numbers beside them and
the project's targets checked against the rows' own numbers."""

from __future__ import annotations

import math

import numpy as np

from drake_gh.experiments.reproduce.cases import CONSTRAINT_VARIANTS, VARIANTS

# Seed Table 4 (MVSim): SAE NoFF, SCI NoFF, SAE FF, SCI FF.
PAPER = {("test1", 0): (0.53, 58.30, 0.41, 59.48), ("test1", 70): (0.88, 75.46, 0.76, 75.85),
         ("test2", 0): (0.53, 53.30, 0.44, 53.95), ("test2", 70): (0.63, 62.13, 0.57, 62.95)}
# Seed section 4: reduction of the peak traction force with the adaptive limits.
PAPER_FORCE_REDUCTION_PCT = 17.4
# The robot has driven the Test 2 aisle once its centre reaches this y.
TRAVEL_Y_M = 21.0
INDICES = ("SAE_n", "SAE_n_filtered_ref", "SCI_n", "J")
# Project targets.
TARGET_SAE_FILT_IMP_PCT = 75.0      # static gains and observer: SAE_n (filtered) this much lower
TARGET_SCI_INCREASE_PCT = 5.0       # ... with SCI_n at most this much higher
TARGET_PEAK = 0.90                  # constraint test: peak |F_lon|/F_rmax in every sector
TARGET_LATERAL_M = 0.03
TARGET_TRAVEL_COST_PCT = 15.0


def improvement_pct(noff: float, ff: float) -> float | None:
    """The paper's (NoFF - FF) / NoFF in %; None when NoFF is 0."""
    return None if not noff else 100.0 * (noff - ff) / noff


def travel_time_s(log: dict, y_m: float = TRAVEL_Y_M) -> float | None:
    """First time the robot's y reaches ``y_m``; None if it never does."""
    hit = np.flatnonzero(np.asarray(log["y"]) >= y_m)
    return float(log["t"][hit[0]]) if hit.size else None


def run_summary(metrics: dict, log: dict) -> dict:
    """What the tables take from one run."""
    tr = metrics["tracking"]
    out = {k: tr[k] for k in INDICES}
    out["SAE"] = 0.5 * (tr["SAE_l"] + tr["SAE_r"])
    out["SCI"] = 0.5 * (tr["SCI_l"] + tr["SCI_r"])
    out["time_in_slip_s"] = metrics["time_in_slip_s"]
    out["peak_F_lon_over_F_rmax"] = metrics["peak_F_lon_over_F_max"]
    out["lateral_error_max_m"] = metrics["mpc"]["lateral_error_max_m"]
    out["per_sector"] = metrics["per_sector"]
    out["travel_time_s"] = travel_time_s(log)
    out["wall_time_s"] = metrics["run"]["wall_time_s"]
    return out


def feedforward_rows(runs: dict) -> list:
    """``runs``: (test, payload, variant) -> run summary.  One row per test and
    payload: every variant's numbers and its improvement over ``noff``."""
    rows = []
    for test, p in sorted({(k[0], k[1]) for k in runs}):
        variants = {v: runs[test, p, v] for v in VARIANTS if (test, p, v) in runs}
        base = variants["noff"]
        imp = {v: {k: improvement_pct(base[k], s[k]) for k in INDICES}
               for v, s in variants.items() if v != "noff"}
        row = {"test": test, "payload_kg": p, "variants": variants, "improvement_pct": imp}
        if (test, p) in PAPER:
            a, b, c, d = PAPER[test, p]
            row["paper"] = {"SAE_noff": a, "SCI_noff": b, "SAE_ff": c, "SCI_ff": d,
                            "imp_SAE_pct": improvement_pct(a, c),
                            "imp_SCI_pct": improvement_pct(b, d)}
        rows.append(row)
    return rows


def feedforward_targets(rows: list) -> list:
    """The project's targets for the static gains and the observer, per case."""
    out = []
    for r in rows:
        for v in ("static", "observer"):
            if v not in r["improvement_pct"]:
                continue
            imp = r["improvement_pct"][v]
            sae, sci = imp["SAE_n_filtered_ref"], imp["SCI_n"]
            out.append({"test": r["test"], "payload_kg": r["payload_kg"], "variant": v,
                        "SAE_n_filtered_ref_imp_pct": sae, "SCI_n_increase_pct": -sci,
                        "met": bool(sae >= TARGET_SAE_FILT_IMP_PCT
                                    and -sci <= TARGET_SCI_INCREASE_PCT)})
    return out


def _pct(x, digits=1) -> str:
    return "—" if x is None else f"{x:+.{digits}f} %"


def feedforward_markdown(rows: list, targets: list) -> str:
    lines = ["Feedforward (seed Table 4): SAE_n = ∫|e|/3.2 dt against the raw and the filtered "
             "wheel-speed reference, SCI_n = ∫|u|/20 dt, J = SAE_n + SCI_n (benchmark; e, u the "
             "mean of both sides, rad/s and N m); Imp. = (NoFF − FF)/NoFF; peak = max |F_lon|/F_rmax.",
             "",
             "| test | p [kg] | variant | SAE_n | Imp. | SAE_n filt. | Imp. | SCI_n | Imp. | J | "
             "Imp. | slip [s] | peak |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        for v, s in r["variants"].items():
            imp = r["improvement_pct"].get(v, {})
            lines.append(
                f"| {r['test'][-1]} | {r['payload_kg']:g} | {VARIANTS[v][0]} | {s['SAE_n']:.4f} | "
                f"{_pct(imp.get('SAE_n'))} | {s['SAE_n_filtered_ref']:.4f} | "
                f"{_pct(imp.get('SAE_n_filtered_ref'))} | {s['SCI_n']:.3f} | "
                f"{_pct(imp.get('SCI_n'), 2)} | {s['J']:.3f} | {_pct(imp.get('J'), 2)} | "
                f"{s['time_in_slip_s']:.2f} | {s['peak_F_lon_over_F_rmax']:.3f} |")
    ff = [v for v in VARIANTS if v != "noff"]
    lines += ["", "Beside the paper (MVSim; its SAE, SCI are normalised like SAE_n, SCI_n):", "",
              "| test | p [kg] | paper SAE NoFF → FF | paper Imp. SAE | paper SCI NoFF → FF | "
              "paper Imp. SCI | " + " | ".join(f"Imp. SAE_n, {VARIANTS[v][0][4:]}" for v in ff)
              + " | " + " | ".join(f"Imp. SAE_n filt., {VARIANTS[v][0][4:]}" for v in ff) + " |",
              "|---|---|---|---|---|---|" + "---|" * (2 * len(ff))]
    for r in rows:
        p = r.get("paper")
        if p is None:
            continue
        imp = r["improvement_pct"]
        lines.append(
            f"| {r['test'][-1]} | {r['payload_kg']:g} | {p['SAE_noff']} → {p['SAE_ff']} | "
            f"{_pct(p['imp_SAE_pct'], 2)} | {p['SCI_noff']} → {p['SCI_ff']} | "
            f"{_pct(p['imp_SCI_pct'], 2)} | "
            + " | ".join(_pct(imp[v]["SAE_n"]) if v in imp else "—" for v in ff) + " | "
            + " | ".join(_pct(imp[v]["SAE_n_filtered_ref"]) if v in imp else "—" for v in ff)
            + " |")
    lines += ["", f"Targets (static gains and observer): SAE_n against the filtered reference at "
              f"least {TARGET_SAE_FILT_IMP_PCT:g} % lower than no FF, SCI_n at most "
              f"{TARGET_SCI_INCREASE_PCT:g} % higher:", ""]
    for t in targets:
        lines.append(f"- Test {t['test'][-1]}, {t['payload_kg']:g} kg, {VARIANTS[t['variant']][0]}: "
                     f"SAE_n filt. {_pct(-t['SAE_n_filtered_ref_imp_pct'])}, SCI_n "
                     f"{_pct(t['SCI_n_increase_pct'], 2)}: {'met' if t['met'] else 'NOT met'}")
    return "\n".join(lines) + "\n"


def sector_order(log: dict) -> list:
    """Soil ids in the order the robot first drives onto them."""
    seen = []
    for s in np.asarray(log["soil"]).astype(int).tolist():
        if s not in seen:
            seen.append(s)
    return seen


def constraint_rows(runs: dict, sectors: list) -> list:
    """``runs``: (payload, variant) -> run summary.  Per payload and variant:
    peak |F_lon|/F_rmax, the reduction of the peak traction force against the
    free run per sector, time in slip, lateral error, travel time and its cost."""
    rows = []
    for p in sorted({k[0] for k in runs}):
        free = runs[p, "free"]
        for v in CONSTRAINT_VARIANTS:
            if (p, v) not in runs:
                continue
            s = runs[p, v]
            per = {}
            for sec in sectors:
                a, b = free["per_sector"].get(str(sec)), s["per_sector"].get(str(sec))
                if b is None:
                    continue
                per[str(sec)] = {
                    "peak_F_lon_over_F_rmax": b["peak_F_lon_over_F_max"],
                    "peak_abs_F_lon_N": b["peak_abs_F_lon_N"], "F_rmax_N": b["F_rmax_N"],
                    "time_in_slip_s": b["time_in_slip_s"],
                    "force_reduction_pct": None if a is None else
                    improvement_pct(a["peak_abs_F_lon_N"], b["peak_abs_F_lon_N"])}
            peak_all = max(x["peak_abs_F_lon_N"] for x in s["per_sector"].values())
            peak_free = max(x["peak_abs_F_lon_N"] for x in free["per_sector"].values())
            t_a, t_b = free["travel_time_s"], s["travel_time_s"]
            rows.append({
                "payload_kg": p, "variant": v, "per_sector": per,
                "peak_F_lon_over_F_rmax": s["peak_F_lon_over_F_rmax"],
                "force_reduction_pct": improvement_pct(peak_free, peak_all),
                "time_in_slip_s": s["time_in_slip_s"],
                "lateral_error_max_m": s["lateral_error_max_m"],
                "travel_time_s": t_b,
                "travel_time_cost_pct": (None if t_a is None or t_b is None
                                         else 100.0 * (t_b - t_a) / t_a)})
    return rows


def constraint_targets(rows: list) -> list:
    out = []
    for r in rows:
        if r["variant"] == "free":
            continue
        peak = max(x["peak_F_lon_over_F_rmax"] for x in r["per_sector"].values())
        cost = r["travel_time_cost_pct"]
        checks = {"time_in_slip_zero": r["time_in_slip_s"] == 0.0,
                  "peak_within_target": peak <= TARGET_PEAK,
                  "lateral_within_target": r["lateral_error_max_m"] <= TARGET_LATERAL_M,
                  "travel_cost_within_target": cost is not None and cost <= TARGET_TRAVEL_COST_PCT}
        out.append({"payload_kg": r["payload_kg"], "variant": r["variant"],
                    "max_sector_peak": peak, **checks, "met": all(checks.values())})
    return out


def _num(x, fmt) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def constraint_markdown(rows: list, targets: list, sectors: list, names: dict) -> str:
    head = [f"{s} {names.get(s, '?')}" for s in sectors]
    lines = [f"Constraint test (Test 2): peak |F_lon|/F_rmax per sector (soil under the robot, "
             f"in the order driven), time in slip, lateral error, travel time to "
             f"y = {TRAVEL_Y_M:g} m.", "",
             "| p [kg] | case | " + " | ".join(head) + " | slip [s] | lateral max [cm] | "
             "travel time [s] | cost vs (a) |",
             "|---|---|" + "---|" * len(head) + "---|---|---|---|"]
    for r in rows:
        per = r["per_sector"]
        lines.append(
            f"| {r['payload_kg']:g} | {CONSTRAINT_VARIANTS[r['variant']][0]} | "
            + " | ".join(_num(per.get(str(s), {}).get("peak_F_lon_over_F_rmax"), ".3f")
                         for s in sectors)
            + f" | {r['time_in_slip_s']:.2f} | {100 * r['lateral_error_max_m']:.2f} | "
            f"{_num(r['travel_time_s'], '.2f')} | "
            f"{'—' if r['variant'] == 'free' else _pct(r['travel_time_cost_pct'])} |")
    lines += ["", f"Reduction of the peak traction force max |F_lon| against (a), per sector "
              f"and over the run (the paper: {PAPER_FORCE_REDUCTION_PCT:g} %):", "",
              "| p [kg] | case | " + " | ".join(head) + " | whole run |",
              "|---|---|" + "---|" * len(head) + "---|"]
    for r in rows:
        if r["variant"] == "free":
            continue
        per = r["per_sector"]
        lines.append(f"| {r['payload_kg']:g} | {CONSTRAINT_VARIANTS[r['variant']][0]} | "
                     + " | ".join(_pct(per.get(str(s), {}).get("force_reduction_pct"))
                                  for s in sectors)
                     + f" | {_pct(r['force_reduction_pct'])} |")
    lines += ["", f"Targets: time in slip 0.00 s, peak ≤ {TARGET_PEAK:.2f} in every sector, "
              f"lateral ≤ {100 * TARGET_LATERAL_M:g} cm, travel-time cost ≤ "
              f"{TARGET_TRAVEL_COST_PCT:g} %:", ""]
    for t in targets:
        failed = [k for k in ("time_in_slip_zero", "peak_within_target", "lateral_within_target",
                              "travel_cost_within_target") if not t[k]]
        lines.append(f"- {t['payload_kg']:g} kg, {CONSTRAINT_VARIANTS[t['variant']][0]}: "
                     + ("met" if t["met"] else "NOT met (" + ", ".join(failed) + ")"))
    return "\n".join(lines) + "\n"
