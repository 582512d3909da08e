"""What an identification writes: the gain-schedule file, the table, the JSON
and the figure."""

from __future__ import annotations

import json
from pathlib import Path

from drake_gh.files import atomic_write, write_text

HEADERS = {
    "static": ("# K_ff(s, p) identified on this plant (SPEC section 7, static recipe):\n"
               "# K_ff = d u / d tau_slope, u the steady PI torque in closed loop at a held\n"
               "# speed on constant grades, tau_slope the estimator's steady output.\n"),
    "paper": ("# K_ff(s, p) identified on this plant (SPEC section 7): K_ff = -K_s / K_m,\n"
              "# K_s = d w_ss / d tau_slope on constant grades at constant torque,\n"
              "# K_m = d w_ss / d tau of a torque step on flat concrete.\n"),
}


def gain_schedule_yaml(result: dict, source: str) -> str:
    """The identified K_ff as a gain-schedule file (the ``GainSchedule`` schema of
    drake_gh/data/gains/paper.yaml); the default soil's gain at the first payload is also
    ``default_k_ff``.  With both recipes run, the static one's gains."""
    from pydrake.common.yaml import yaml_dump_typed

    from drake_gh.control.feedforward import GainSchedule, SoilGains

    payloads = sorted(result["config"]["payloads_kg"])
    by_soil = {}
    for r in result["gains"]:
        by_soil.setdefault(r["soil"], {})[r["payload_kg"]] = r
    soils = [SoilGains(soil=s, name=rows[payloads[0]]["name"],
                       k_ff=[rows[p]["K_ff"] for p in payloads])
             for s, rows in by_soil.items()]
    default = by_soil.get(result["default_soil"])
    schedule = GainSchedule(name="identified", source=source, payload_breakpoints_kg=payloads,
                            soils=soils,
                            default_k_ff=default[payloads[0]]["K_ff"] if default else 0.0)
    return HEADERS[result.get("recipe", "paper")] + yaml_dump_typed(schedule)


def _paper_table(result: dict) -> str:
    lines = ["| soil | p [kg] | K_m [rad/s per N m] | τ_m [s] | K_s [rad/s per N m] | K_ff | "
             "fit residual [rad/s] |", "|---|---|---|---|---|---|---|"]
    tau = {m["payload_kg"]: m["tau_m_s"] for m in result["motor"]}
    for r in result["gains"]:
        lines.append(f"| {r['soil']} {r['name']} | {r['payload_kg']:g} | {r['K_m']:.4f} | "
                     f"{tau[r['payload_kg']]:.2f} | {r['K_s']:.3f} | {r['K_ff']:.3f} | "
                     f"{r['max_fit_residual_radps']:.1e} |")
    return "\n".join(lines) + "\n"


def _static_table(result: dict) -> str:
    paper = result.get("paper")
    k_paper = ({(r["soil"], r["payload_kg"]): r["K_ff"] for r in paper["gains"]}
               if paper else {})
    head = ("| soil | p [kg] | K_ff = du/dτ_slope | closed form | identified − closed form "
            "| fit residual [N m] |")
    rule = "|---|---|---|---|---|---|"
    if paper:
        head += " paper recipe K_ff |"
        rule += "---|"
    lines = [head, rule]
    for r in result["gains"]:
        cf = r["K_ff_closed_form"]
        cf_text, diff = ("—", "—") if cf is None else (f"{cf:.6f}", f"{r['K_ff'] - cf:+.1e}")
        row = (f"| {r['soil']} {r['name']} | {r['payload_kg']:g} | {r['K_ff']:.6f} | {cf_text} | "
               f"{diff} | {r['max_fit_residual_nm']:.1e} |")
        if paper:
            row += f" {k_paper.get((r['soil'], r['payload_kg']), float('nan')):.3f} |"
        lines.append(row)
    return "\n".join(lines) + "\n"


def table_markdown(result: dict) -> str:
    """The identified gains as a Markdown table (the recipe's own columns)."""
    if result.get("recipe") == "static":
        return _static_table(result)
    return _paper_table(result)


def write_identification(result: dict, out_dir, source: str) -> list:
    """identification.json, table.md, gains.yaml and identification.png in out_dir
    (each written to a temporary name and renamed)."""
    from drake_gh.experiments.identify.figure import plot_identification

    out = Path(out_dir)
    files = [out / "identification.json", out / "table.md", out / "gains.yaml",
             out / "identification.png"]
    write_text(files[0], json.dumps(result, indent=1) + "\n")
    write_text(files[1], table_markdown(result))
    write_text(files[2], gain_schedule_yaml(result, source))
    atomic_write(files[3], lambda tmp: plot_identification(result, tmp))
    return files
