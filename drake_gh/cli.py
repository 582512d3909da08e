"""Command line: ``drake-gh run SCENARIO --out DIR [--set key=value ...]``.

Thin: parsing, error reporting and printing only; the work is in
``drake_gh.simulate``.  A bad scenario gives one line naming the file and the
key, exit status 2, and nothing written.
"""

import argparse
import sys
from pathlib import Path


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set robot.payload_kg=70 "
                        "(list items as terrain.soils[1].mu=0.9); repeatable")


def _closed_loop_summary(m: dict) -> str:
    out = ""
    if "tracking" in m:
        t = m["tracking"]
        out += f"; SAE_n {t['SAE_n']:.3f}, SCI_n {t['SCI_n']:.2f}, J {t['J']:.2f}"
    if "mpc" in m:
        c = m["mpc"]
        out += (f"; lateral error max {100 * c['lateral_error_max_m']:.1f} cm, "
                f"MPC step median {c['step_time_median_us']:.0f} us, fallbacks {c['fallbacks']}")
    return out


def _cmd_run(args) -> int:
    from drake_gh.scenario import load_scenario
    from drake_gh.simulate import SimulationError, run_scenario, write_outputs

    sc = load_scenario(args.scenario, args.overrides)
    try:
        result = run_scenario(sc, progress=not args.quiet)
    except SimulationError as err:
        print(f"{args.scenario}: simulation failed: {err}", file=sys.stderr)
        return 1
    files = write_outputs(result, args.out, plot=not args.no_plot)
    m = result.metrics
    pose = m["final_pose"]
    print(f"{sc.name}: {sc.duration_s:g} s simulated in {result.wall_time_s:.2f} s "
          f"({m['run']['real_time_factor']:.0f}x real time); final pose "
          f"({pose['x_m']:.2f}, {pose['y_m']:.2f}) m, heading {pose['heading_deg']:.1f} deg; "
          f"distance {m['distance_m']:.2f} m; peak |F_lon|/F_max {m['peak_F_lon_over_F_max']:.2f}; "
          f"slip {m['time_in_slip_s']:.2f} s" + _closed_loop_summary(m)
          + f" -> {Path(args.out)}/ ({', '.join(f.name for f in files)})")
    return 0


def _cmd_diagram(args) -> int:
    from drake_gh.scenario import load_scenario
    from drake_gh.viz.diagram_export import DiagramExportError, DiagramFormatError, export_diagram

    sc = load_scenario(args.scenario, args.overrides)
    try:
        files = export_diagram(sc, args.out, args.depth)
    except DiagramFormatError as err:
        print(f"{args.scenario}: {err}", file=sys.stderr)
        return 2
    except DiagramExportError as err:
        print(f"{args.scenario}: {err}", file=sys.stderr)
        return 1
    print(f"{sc.name}: diagram -> {', '.join(str(f) for f in files)}")
    return 0


def _cmd_reproduce(args) -> int:
    from drake_gh.experiments.reproduce import reproduce

    scen_dir = Path(args.scenarios)
    out = reproduce(scen_dir, args.out, args.overrides, progress=not args.quiet,
                    write_runs=args.write_runs)
    print(Path(out["files"][1]).read_text(), end="")
    print(f"-> {', '.join(str(f) for f in out['files'])}")
    return 0


def _cmd_identify(args) -> int:
    from drake_gh.experiments.identify import (IdentificationConfig, identify, table_markdown,
                                               write_identification)
    from drake_gh.scenario import load_scenario

    base = load_scenario(args.scenario, args.overrides)
    cfg = IdentificationConfig()
    if args.payloads is not None:
        cfg.payloads_kg = args.payloads
    if args.grades is not None:
        cfg.grades_pct = args.grades
    if args.torque_nm is not None:
        cfg.torque_nm = args.torque_nm
    say = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    try:
        result = identify(base, cfg, progress=say)
    except ValueError as err:  # a bad option: "<field>: message"
        field, _, msg = str(err).partition(": ")
        option = {"grades_pct": "--grades", "payloads_kg": "--payloads",
                  "torque_nm": "--torque-nm"}.get(field, field)
        print(f"drake-gh identify: {option}: {msg}", file=sys.stderr)
        return 2
    except RuntimeError as err:
        print(f"{args.scenario}: identification failed: {err}", file=sys.stderr)
        return 1
    files = write_identification(result, args.out, f"drake-gh identify {args.scenario}")
    print(table_markdown(result), end="")
    print(f"-> {', '.join(str(f) for f in files)}")
    return 0


def _cmd_sweep(args) -> int:
    from drake_gh.experiments.sweep import run_sweep
    from drake_gh.scenario import ScenarioError

    if args.jobs < 1:
        print(f"drake-gh sweep: --jobs: must be >= 1, got {args.jobs}", file=sys.stderr)
        return 2
    say = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    try:
        out = run_sweep(args.scenario, args.vary, args.out, args.overrides, jobs=args.jobs,
                        write_runs=args.write_runs, progress=say)
    except ScenarioError:
        raise  # one line naming the file, the key and the case (main)
    except ValueError as err:  # a malformed --vary
        print(f"drake-gh sweep: {err}", file=sys.stderr)
        return 2
    failed = [c["case"] for c in out["cases"] if c["error"]]
    print(f"{len(out['cases'])} cases, {len(failed)} failed"
          + (f" ({', '.join(failed)})" if failed else "")
          + f" -> {', '.join(str(f) for f in out['files'])}")
    return 1 if failed else 0


def _cmd_replay(args) -> int:
    from drake_gh.viz.replay import ReplayError, write_replay

    try:
        out = write_replay(args.run_dir, args.out, fps=args.fps)
    except ReplayError as err:
        print(str(err), file=sys.stderr)
        return 2
    print(f"replay -> {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drake-gh",
        description="Greenhouse robot on Drake: MVSim-faithful skid-steer plant, "
                    "slope-torque feedforward and MPC/PI cascade.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate one scenario and write log, metrics and plot")
    _add_scenario_args(run)
    run.add_argument("--out", required=True, help="output folder (created)")
    run.add_argument("--no-plot", action="store_true", help="skip plot.png")
    run.add_argument("--quiet", action="store_true", help="no progress lines")
    run.set_defaults(func=_cmd_run)
    dia = sub.add_parser("diagram", help="export the wired Drake diagram (.dot, .svg, .png)")
    _add_scenario_args(dia)
    dia.add_argument("--out", required=True, help="picture file: .svg, .png or .dot")
    dia.add_argument("--depth", type=int, default=3, help="sub-diagram depth to expand (1: station and controllers, 2: the plant inside the station, 3: its systems)")
    dia.set_defaults(func=_cmd_diagram)
    rep = sub.add_parser("reproduce", help="seed Table 4: Tests 1 and 2, payload 0/70, FF off/on")
    rep.add_argument("--scenarios", default="scenarios", help="folder of the shipped scenarios")
    rep.add_argument("--out", required=True, help="output folder")
    rep.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a key in every case")
    rep.add_argument("--write-runs", action="store_true", help="also write each run's outputs")
    rep.add_argument("--quiet", action="store_true")
    rep.set_defaults(func=_cmd_reproduce)
    ide = sub.add_parser("identify", help="SPEC section 7 identification: K_m, tau_m, K_s(s, p) "
                                          "and K_ff(s, p) as a gain-schedule file")
    ide.add_argument("scenario", nargs="?", default="scenarios/test2_sectors.yaml",
                     help="base scenario: vehicle, soils, estimator (default: %(default)s)")
    ide.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a key of the base scenario")
    ide.add_argument("--out", required=True, help="output folder")
    ide.add_argument("--payloads", type=float, nargs="+", metavar="KG",
                     help="payloads [kg] (default 0 70)")
    ide.add_argument("--grades", type=float, nargs="+", metavar="PCT",
                     help="constant grades [%%] (default -4 -2 0 2 4)")
    ide.add_argument("--torque-nm", type=float, help="held torque per wheel (default 10)")
    ide.add_argument("--quiet", action="store_true")
    ide.set_defaults(func=_cmd_identify)
    swp = sub.add_parser("sweep", help="run the Cartesian product of --vary lists of one "
                                       "scenario; writes sweep.csv and sweep.json")
    _add_scenario_args(swp)
    swp.add_argument("--vary", action="append", required=True, metavar="KEY=V1,V2,...",
                     help="a key and its values, e.g. --vary robot.payload_kg=0,35,70; repeatable")
    swp.add_argument("--out", required=True, help="output folder")
    swp.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    swp.add_argument("--write-runs", action="store_true",
                     help="also write each case's run outputs in DIR/case_NNN/")
    swp.add_argument("--quiet", action="store_true")
    swp.set_defaults(func=_cmd_sweep)
    rpl = sub.add_parser("replay", help="a run in 3D: Meshcat static HTML of the terrain, "
                                        "the plants, the paths and the animated robot")
    rpl.add_argument("run_dir", help="output folder of a run (scenario.yaml, log.csv)")
    rpl.add_argument("--out", help="HTML file (default RUN_DIR/replay.html)")
    rpl.add_argument("--fps", type=float, default=20.0, help="animation frames per second")
    rpl.set_defaults(func=_cmd_replay)
    return parser


def main(argv=None) -> int:
    from drake_gh.scenario import ScenarioError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as err:
        print(str(err), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
