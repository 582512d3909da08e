"""A controller of your own on the station, from Python.

Drives the robot up the Test 2 aisle with a hand-written LeafSystem instead
of the shipped stacks: a proportional wheel-speed controller per side that
also steers the heading back to the aisle's.  It reads the station's wheel
speeds and chassis state and writes the motor torques; the station (plant,
IMU, slope-torque estimator) is the same one every shipped scenario uses,
and its log columns come for free.  Run it from anywhere:

    python scenarios/custom_controller.py --out results/custom [--speed 0.5] [--set KEY=VALUE ...]

It writes the run's log.csv, metrics.json, scenario.yaml and plot.png, plus
custom_controller.png (the controller's own signals).
"""

import argparse
import math
import sys
from pathlib import Path

from pydrake.systems.framework import LeafSystem

import drake_gh

HERE = Path(__file__).resolve().parent


class HeadingSpeedController(LeafSystem):
    """tau_side = k_w (w_ref_side - w_side) -/+ k_heading (heading - heading_ref),
    clamped at +-max_torque_nm.  Inputs ``w`` (4 wheel speeds, LF RF LR RR) and
    ``state`` (x, y, theta, vx, vy, omega); output ``tau`` (left, right)."""

    def __init__(self, speed_mps: float, heading_rad: float, wheel_radius_m: float,
                 k_w: float = 20.0, k_heading: float = 40.0, max_torque_nm: float = 25.0):
        super().__init__()
        self.w_ref = speed_mps / wheel_radius_m
        self.heading_ref = heading_rad
        self.k_w, self.k_heading, self.max_torque = k_w, k_heading, max_torque_nm
        self._w = self.DeclareVectorInputPort("w", 4)
        self._state = self.DeclareVectorInputPort("state", 6)
        self.DeclareVectorOutputPort("tau", 2, self._calc)

    def torques(self, w, theta) -> tuple:
        w_left, w_right = 0.5 * (w[0] + w[2]), 0.5 * (w[1] + w[3])
        e_heading = math.remainder(theta - self.heading_ref, 2.0 * math.pi)
        left = self.k_w * (self.w_ref - w_left) + self.k_heading * e_heading
        right = self.k_w * (self.w_ref - w_right) - self.k_heading * e_heading
        clamp = self.max_torque
        return max(-clamp, min(clamp, left)), max(-clamp, min(clamp, right))

    def _calc(self, context, output):
        theta = self._state.Eval(context)[2]
        output.SetFromVector(self.torques(self._w.Eval(context), theta))


def heading_speed_stack(speed_mps: float):
    """A controller stack: adds the controller around the station."""

    def add_to(builder, station, scenario):
        ctrl = builder.AddNamedSystem("heading_speed", HeadingSpeedController(
            speed_mps, math.radians(scenario.initial_pose.heading_deg),
            scenario.robot.wheel_radius_m))
        builder.Connect(station.GetOutputPort("w"), ctrl.GetInputPort("w"))
        builder.Connect(station.GetOutputPort("state"), ctrl.GetInputPort("state"))
        return drake_gh.Stack(tau=ctrl.GetOutputPort("tau"), systems={"controller": ctrl})

    return add_to


def plot(result, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = result.log
    t = log["t"]
    fig, (ax_w, ax_tau) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for side, wheels in (("left", ("lf", "lr")), ("right", ("rf", "rr"))):
        ax_w.plot(t, 0.5 * (log[f"w_{wheels[0]}"] + log[f"w_{wheels[1]}"]), label=f"{side} side")
    ax_w.set_ylabel("wheel speed [rad/s]")
    ax_w.legend()
    ax_tau.plot(t, log["tau_l"], label="left")
    ax_tau.plot(t, log["tau_r"], label="right")
    ax_tau.set_ylabel("motor torque [N m]")
    ax_tau.set_xlabel("t [s]")
    ax_tau.legend()
    fig.suptitle("HeadingSpeedController on the Test 2 aisle")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--speed", type=float, default=0.5, help="forward speed [m/s] (default 0.5)")
    ap.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="KEY=VALUE", help="override a key of the Test 2 scenario")
    args = ap.parse_args(argv)
    try:
        sc = drake_gh.load_scenario(HERE / "test2_sectors.yaml", args.overrides)
    except drake_gh.ScenarioError as err:
        print(err, file=sys.stderr)
        return 2
    result = drake_gh.run_scenario(sc, stack=heading_speed_stack(args.speed))
    files = drake_gh.write_outputs(result, args.out)
    plot(result, Path(args.out) / "custom_controller.png")
    m = result.metrics
    print(f"{sc.name} with HeadingSpeedController: distance {m['distance_m']:.2f} m, "
          f"mean speed {m['mean_forward_speed_mps']:.3f} m/s, time in slip "
          f"{m['time_in_slip_s']:.2f} s -> {', '.join(str(f) for f in files)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
