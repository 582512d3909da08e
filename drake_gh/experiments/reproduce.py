"""Seed Table 4: Tests 1 and 2, payload 0 and 70 kg, feedforward off and on.

Runs the eight cases from the shipped scenarios and writes a table of the
seed's sums (SAE, SCI per side), the benchmark's normalised indices (SAE_n,
SCI_n, J) and the improvement (NoFF - FF) / NoFF beside the paper's numbers.
"""

import json
from pathlib import Path

from drake_gh.scenario import load_scenario
from drake_gh.files import write_text
from drake_gh.simulate import run_scenario, write_outputs

# Seed Table 4 (MVSim): SAE NoFF, SCI NoFF, SAE FF, SCI FF.
PAPER = {("test1", 0): (0.53, 58.30, 0.41, 59.48), ("test1", 70): (0.88, 75.46, 0.76, 75.85),
         ("test2", 0): (0.53, 53.30, 0.44, 53.95), ("test2", 70): (0.63, 62.13, 0.57, 62.95)}
SCENARIOS = {"test1": "test1_concrete.yaml", "test2": "test2_sectors.yaml"}


def reproduce(scenario_dir, out_dir, overrides=(), progress=True, write_runs=False) -> dict:
    out = Path(out_dir)
    rows = []
    for test, fname in SCENARIOS.items():
        for payload in (0, 70):
            case = {"test": test, "payload_kg": payload}
            for ff in (False, True):
                sc = load_scenario(Path(scenario_dir) / fname, list(overrides) + [
                    f"robot.payload_kg={payload}", f"control.feedforward.enabled={str(ff).lower()}"])
                if progress:
                    print(f"  {test}, payload {payload} kg, feedforward {'on' if ff else 'off'} ...",
                          flush=True)
                res = run_scenario(sc)
                if write_runs:
                    write_outputs(res, out / f"{test}_p{payload}_{'ff' if ff else 'noff'}")
                tr = res.metrics["tracking"]
                key = "ff" if ff else "noff"
                case[key] = {"SAE": 0.5 * (tr["SAE_l"] + tr["SAE_r"]),
                             "SCI": 0.5 * (tr["SCI_l"] + tr["SCI_r"]),
                             "SAE_n": tr["SAE_n"], "SCI_n": tr["SCI_n"], "J": tr["J"],
                             "SAE_n_filtered_ref": tr["SAE_n_filtered_ref"],
                             "lateral_error_max_m": res.metrics["mpc"]["lateral_error_max_m"],
                             "time_in_slip_s": res.metrics["time_in_slip_s"]}
            for k in ("SAE_n", "SCI_n", "SAE", "SCI"):
                a, b = case["noff"][k], case["ff"][k]
                case[f"imp_{k}_pct"] = round(100 * (a - b) / a, 3) if a else None
            p = PAPER[test, payload]
            case["paper"] = {"SAE_noff": p[0], "SCI_noff": p[1], "SAE_ff": p[2], "SCI_ff": p[3],
                             "imp_SAE_pct": round(100 * (p[0] - p[2]) / p[0], 2),
                             "imp_SCI_pct": round(100 * (p[1] - p[3]) / p[1], 2)}
            rows.append(case)
    write_text(out / "table4.json", json.dumps(rows, indent=2) + "\n")
    write_text(out / "table4.md", table_markdown(rows))
    return {"rows": rows, "files": [out / "table4.json", out / "table4.md"]}


def table_markdown(rows) -> str:
    lines = ["| test | p [kg] | SAE_n NoFF | SCI_n NoFF | SAE_n FF | SCI_n FF | Imp. SAE_n | "
             "Imp. SCI_n | paper SAE NoFF/FF | paper SCI NoFF/FF | paper Imp. SAE / SCI |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        n, f, p = r["noff"], r["ff"], r["paper"]
        lines.append(
            f"| {r['test'][-1]} | {r['payload_kg']} | {n['SAE_n']:.3f} | {n['SCI_n']:.2f} | "
            f"{f['SAE_n']:.3f} | {f['SCI_n']:.2f} | {r['imp_SAE_n_pct']:+.2f} % | "
            f"{r['imp_SCI_n_pct']:+.2f} % | {p['SAE_noff']} / {p['SAE_ff']} | "
            f"{p['SCI_noff']} / {p['SCI_ff']} | {p['imp_SAE_pct']:+.2f} % / {p['imp_SCI_pct']:+.2f} % |")
    lines.append("")
    lines.append("SAE_n = ∫|e|/3.2 dt, SCI_n = ∫|u|/20 dt (benchmark), e = raw wheel-speed "
                 "reference − side speed [rad/s], u = motor torque [N m], averaged over both sides.")
    return "\n".join(lines) + "\n"
