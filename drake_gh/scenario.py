"""Scenario files: dataclasses, loading, command-line overrides and validation.

A scenario is one YAML file that fully describes a run: the robot, the ground
(soil table, sectors, elevation), the sensors, the command and the timing.
It is loaded with pydrake's ``yaml_load_typed`` into the ``Scenario``
dataclass below.  Because ``yaml_load_typed`` reports an unknown key without
its path, the raw YAML is first checked here against the dataclass schema so
that every error names the file and the dotted key path::

    scenarios/x.yaml: robot.payload_kg: must be in [0, 75], got 90

Units are part of every field name (``_kg``, ``_m``, ``_s``, ``_pct``, ...).
Numbers default to the seed paper and SPEC (benchmark greenhouse, AgriCobIoT I).
"""



import dataclasses
import math
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.common.yaml import yaml_dump, yaml_dump_typed, yaml_load_typed

from drake_gh.control.mpc.config import MpcConfig
from drake_gh.schema import ConfigError, apply_override, check_raw, fmt, in_range, load_yaml_file


class ScenarioError(ValueError):
    """A scenario that cannot be run: one line naming the file and the key."""

    def __init__(self, source: str, key: str, message: str):
        self.source = source
        self.key = key
        self.message = message
        super().__init__(f"{source}: {key}: {message}" if key else f"{source}: {message}")


# --------------------------------------------------------------------------
# Schema
# --------------------------------------------------------------------------


@dataclass
class RobotConfig:
    """AgriCobIoT I (Husky A200 base), the benchmark's ``agricobiot`` vehicle."""

    chassis_mass_kg: float = 70.0
    payload_kg: float = 0.0
    wheel_mass_kg: float = 3.0
    wheel_radius_m: float = 0.16
    wheel_width_m: float = 0.1
    # Wheel centres at (+-wheel_x_m, +-wheel_y_m) in the body frame.
    wheel_x_m: float = 0.265
    wheel_y_m: float = 0.3
    # Chassis footprint used for the yaw inertia (uniform box) and drawings.
    body_length_m: float = 0.99
    body_width_m: float = 0.67
    # Box2D velocity damping, v <- v / (1 + c*h).
    linear_damping_per_s: float = 0.1
    angular_damping_per_s: float = 0.1


@dataclass
class SoilConfig:
    """One soil type s of seed Table 3."""

    id: int = 0
    name: str = ""
    mu: float = 0.2
    c_rr: float = 0.0
    c_d_nms_per_rad: float = 1.25


@dataclass
class SectorConfig:
    """An axis-aligned zone of the greenhouse floor with one soil."""

    name: str = ""
    soil: int = 0
    x_min_m: float = 0.0
    x_max_m: float = 0.0
    y_min_m: float = 0.0
    y_max_m: float = 0.0


@dataclass
class ElevationConfig:
    """Where the ground height comes from.

    kind: ``flat`` | ``ramp`` | ``procedural`` | ``image``.
    """

    kind: str = "flat"
    # ramp
    grade_pct: float = 0.0
    uphill_heading_deg: float = 90.0
    origin_x_m: float = 0.0
    origin_y_m: float = 0.0
    # procedural
    grade_cap_pct: float = 5.0
    wavelength_m: float = 6.0
    n_modes: int = 6
    seed: int = 0
    # image (MVSim elevation_map); a relative path is taken from the scenario file
    image_path: str = ""
    resolution_m: float = 0.3
    corner_min_x_m: float = -2.5
    corner_min_y_m: float = -5.0
    min_z_m: float = -0.3
    max_z_m: float = 0.3


def _paper_soils() -> list[SoilConfig]:
    # Seed Table 3.  The benchmark code uses mu 0.9 for concrete; the paper's
    # 0.8 is the default here.
    return [
        SoilConfig(id=1, name="gravel_sand", mu=0.2, c_rr=0.10, c_d_nms_per_rad=1.25),
        SoilConfig(id=2, name="concrete", mu=0.8, c_rr=0.01, c_d_nms_per_rad=0.75),
        SoilConfig(id=3, name="compact_sand", mu=0.5, c_rr=0.05, c_d_nms_per_rad=1.00),
    ]


def _benchmark_sectors() -> list[SectorConfig]:
    return [
        SectorConfig("compact_sand", 3, 2.0, 24.7, 1.09, 12.7),
        SectorConfig("concrete", 2, 2.0, 24.7, 12.7, 15.0),
        SectorConfig("gravel_sand", 1, 2.0, 24.7, 15.0, 21.6),
    ]


def _default_soil() -> SoilConfig:
    # The benchmark vehicle's own friction outside every zone (mu 0.2,
    # C_D 1.25).  Its file also writes Crr 0.02, which MVSim's default
    # friction ignores, hence 0 here.
    return SoilConfig(id=0, name="default", mu=0.2, c_rr=0.0, c_d_nms_per_rad=1.25)


@dataclass
class GreenhouseConfig:
    """Crop rows of the benchmark greenhouse (obstacles for the MPC and maps)."""

    enabled: bool = True
    n_aisles: int = 5
    aisle_pitch_m: float = 4.0
    plant_jitter_m: float = 0.35


@dataclass
class TerrainConfig:
    soils: list[SoilConfig] = field(default_factory=_paper_soils)
    sectors: list[SectorConfig] = field(default_factory=_benchmark_sectors)
    default_soil: SoilConfig = field(default_factory=_default_soil)
    # What to do where two sectors overlap: error | first | last.
    sector_overlap: str = "error"
    # MVSim >= 2026 rolling resistance T_rr = C_rr*m_p*g*R*tanh(100*w);
    # false gives strict MVSim-classic parity.
    rolling_resistance: bool = True
    elevation: ElevationConfig = field(default_factory=ElevationConfig)
    greenhouse: GreenhouseConfig = field(default_factory=GreenhouseConfig)


@dataclass
class ImuConfig:
    period_s: float = 0.005
    pitch_noise_std_rad: float = 0.0
    roll_noise_std_rad: float = 0.0
    pitch_bias_rad: float = 0.0
    roll_bias_rad: float = 0.0


@dataclass
class EstimatorConfig:
    """Slope-torque estimator (seed eq. 11-12, SPEC section 4)."""

    period_s: float = 0.005
    # Speed in the damping term C_D*w: ``measured`` side speed (paper code)
    # or ``reference``.
    speed_source: str = "measured"
    # tau_slope is zeroed below this body speed (paper code).
    min_speed_mps: float = 0.01


@dataclass
class TorqueBreakpoint:
    """Motor torque per side from t_s on (zero-order hold)."""

    t_s: float = 0.0
    left_nm: float = 0.0
    right_nm: float = 0.0


@dataclass
class TwistBreakpoint:
    """Twist reference from t_s on (zero-order hold)."""

    t_s: float = 0.0
    v_mps: float = 0.0
    omega_radps: float = 0.0


@dataclass
class ProfileConfig:
    """Speed profile of the reference (twist_profile and mpc modes).

    kind: ``step`` (0 before t_step_s, v_mps after: the paper's velocity
    step), ``benchmark`` (the benchmark's command profile, SPEC section 7),
    ``piecewise`` (``breakpoints``).
    """

    kind: str = "step"
    t_step_s: float = 1.0
    v_mps: float = 0.5
    omega_radps: float = 0.0
    breakpoints: list[TwistBreakpoint] = field(default_factory=list)


@dataclass
class PathConfig:
    """Reference path of the MPC, from the initial pose.

    kind: ``aisle`` (straight ahead for length_m) or ``serpentine`` (up the
    aisle, a row-end U-turn into the next one, and back).
    """

    kind: str = "aisle"
    length_m: float = 18.0
    n_aisles: int = 2
    turn_radius_m: float = 2.0
    # Speed cap on the row-end turns (reached at 0.5 m/s^2 before each turn); 0 = none.
    turn_speed_mps: float = 0.0


@dataclass
class CommandConfig:
    """What drives the robot.

    mode: ``torque_profile`` (open loop, per side), ``twist_profile`` (PI
    loops on wheel-speed references from ``profile``), ``mpc`` (the cascade:
    MPC on ``path`` at the ``profile`` speed, PI inner loops).
    """

    mode: str = "torque_profile"
    torque_profile: list[TorqueBreakpoint] = field(
        default_factory=lambda: [TorqueBreakpoint(0.0, 1.0, 1.0)]
    )
    profile: ProfileConfig = field(default_factory=ProfileConfig)
    path: PathConfig = field(default_factory=PathConfig)


@dataclass
class PiConfig:
    """Inner PI loops, one per side (seed Table 2)."""

    kp: float = 70.0
    ki: float = 40.0
    # Back-calculation gain; Table 2 gives K_aw = K_P/K_I.
    k_aw: float = 1.75
    anti_windup: bool = True
    # Reference filter time constant; Table 2 gives tau_f = K_P/K_I; 0 = pass-through.
    ref_filter_tau_s: float = 1.75
    max_torque_nm: float = 25.0
    # rad_per_s: the paper's design (default); m_per_s: MVSim's twist_pid.
    error_unit: str = "rad_per_s"


@dataclass
class FeedforwardConfig:
    """u_ff = K_ff(s, p) tau_slope added to the PI output."""

    enabled: bool = False
    # Gain-schedule file (relative to the scenario file).
    gains_file: str = "gains/paper.yaml"
    # >= 0: this K_ff on every soil instead of the file (1 = the ideal static
    # feedforward of a torque disturbance at the plant input).
    uniform_k_ff: float = -1.0
    filter_tau_s: float = 0.0


@dataclass
class SectorPeak:
    soil: int = 0
    f_long_max_n: float = 0.0


@dataclass
class LimitsConfig:
    """Adaptive MPC limits, beta = safety_factor F_rmax / F_long,max (seed 3.4).

    mode ``offline``: F_long,max per sector from an earlier run without
    limits (``peaks``, or ``offline_log`` = that run's log.csv; with neither,
    the run first simulates itself without limits, the paper's way);
    ``online``: from the current estimate, the traction one wheel needs to
    accelerate at a_max on the IMU's slope.
    """

    enabled: bool = False
    mode: str = "offline"
    safety_factor: float = 0.9
    offline_log: str = ""
    peaks: list[SectorPeak] = field(default_factory=list)


@dataclass
class ControlConfig:
    pi: PiConfig = field(default_factory=PiConfig)
    feedforward: FeedforwardConfig = field(default_factory=FeedforwardConfig)
    mpc: MpcConfig = field(default_factory=MpcConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)


@dataclass
class InitialPose:
    x_m: float = 10.1
    y_m: float = 3.0
    heading_deg: float = 90.0


@dataclass
class Scenario:
    name: str = "scenario"
    description: str = ""
    seed: int = 0
    duration_s: float = 10.0
    physics_period_s: float = 0.001
    log_period_s: float = 0.01
    # fused: TerrainFriction, WheelMotors and Chassis stepped in one system
    # (fast, the default); modular: as separate Drake systems (same numbers).
    plant_wiring: str = "fused"
    robot: RobotConfig = field(default_factory=RobotConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    initial_pose: InitialPose = field(default_factory=InitialPose)
    imu: ImuConfig = field(default_factory=ImuConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    command: CommandConfig = field(default_factory=CommandConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    # Folder of the scenario file (for relative paths); not part of the YAML.
    source_dir: typing.ClassVar[str] = "."

    def soil(self, soil_id: int) -> SoilConfig:
        if soil_id == self.terrain.default_soil.id:
            return self.terrain.default_soil
        for s in self.terrain.soils:
            if s.id == soil_id:
                return s
        raise KeyError(soil_id)


PLANT_WIRINGS = ("fused", "modular")
ELEVATION_KINDS = ("flat", "ramp", "procedural", "image")
OVERLAP_RULES = ("error", "first", "last")
COMMAND_MODES = ("torque_profile", "twist_profile", "mpc")
PROFILE_KINDS = ("step", "benchmark", "piecewise")
PATH_KINDS = ("aisle", "serpentine")
ERROR_UNITS = ("rad_per_s", "m_per_s")
LIMIT_MODES = ("offline", "online")
SPEED_SOURCES = ("measured", "reference")


# --------------------------------------------------------------------------
# Range checks on the typed scenario
# --------------------------------------------------------------------------


def _require(cond: bool, source: str, key: str, message: str) -> None:
    if not cond:
        raise ScenarioError(source, key, message)


def _in_range(value, lo, hi, source, key, lo_open=False, hi_open=False):
    try:
        in_range(value, lo, hi, key, lo_open, hi_open)
    except ConfigError as err:
        raise ScenarioError(source, err.key, err.message) from None


_fmt = fmt


def validate(sc: Scenario, source: str) -> None:
    """Range and consistency checks; raises ScenarioError naming the key."""
    r = sc.robot
    _in_range(r.payload_kg, 0, 75, source, "robot.payload_kg")
    for name in ("chassis_mass_kg", "wheel_mass_kg", "wheel_radius_m", "wheel_width_m",
                 "wheel_x_m", "wheel_y_m", "body_length_m", "body_width_m"):
        _require(getattr(r, name) > 0, source, f"robot.{name}",
                 f"must be > 0, got {_fmt(getattr(r, name))}")
    for name in ("linear_damping_per_s", "angular_damping_per_s"):
        _require(getattr(r, name) >= 0, source, f"robot.{name}",
                 f"must be >= 0, got {_fmt(getattr(r, name))}")

    _require(sc.duration_s > 0, source, "duration_s", f"must be > 0, got {_fmt(sc.duration_s)}")
    _in_range(sc.physics_period_s, 0, 0.01, source, "physics_period_s", lo_open=True)
    _require(sc.plant_wiring in PLANT_WIRINGS, source, "plant_wiring",
             f"must be one of {', '.join(PLANT_WIRINGS)}, got {sc.plant_wiring!r}")
    _require(sc.log_period_s >= sc.physics_period_s, source, "log_period_s",
             f"must be >= physics_period_s ({_fmt(sc.physics_period_s)}), got {_fmt(sc.log_period_s)}")

    t = sc.terrain
    ids = set()
    for i, s in enumerate(t.soils + [t.default_soil]):
        key = f"terrain.soils[{i}]" if i < len(t.soils) else "terrain.default_soil"
        _require(s.mu > 0, source, f"{key}.mu", f"must be > 0, got {_fmt(s.mu)}")
        _require(s.c_rr >= 0, source, f"{key}.c_rr", f"must be >= 0, got {_fmt(s.c_rr)}")
        _require(s.c_d_nms_per_rad >= 0, source, f"{key}.c_d_nms_per_rad",
                 f"must be >= 0, got {_fmt(s.c_d_nms_per_rad)}")
        _require(s.id not in ids, source, f"{key}.id", f"duplicate soil id {s.id}")
        ids.add(s.id)
    for i, z in enumerate(t.sectors):
        key = f"terrain.sectors[{i}]"
        _require(z.soil in ids, source, f"{key}.soil",
                 f"no soil with id {z.soil} in terrain.soils")
        _require(z.x_max_m > z.x_min_m, source, f"{key}.x_max_m",
                 f"must be > x_min_m ({_fmt(z.x_min_m)}), got {_fmt(z.x_max_m)}")
        _require(z.y_max_m > z.y_min_m, source, f"{key}.y_max_m",
                 f"must be > y_min_m ({_fmt(z.y_min_m)}), got {_fmt(z.y_max_m)}")
    _require(t.sector_overlap in OVERLAP_RULES, source, "terrain.sector_overlap",
             f"must be one of {', '.join(OVERLAP_RULES)}, got {t.sector_overlap!r}")
    if t.sector_overlap == "error":
        for i, a in enumerate(t.sectors):
            for j in range(i + 1, len(t.sectors)):
                b = t.sectors[j]
                if (min(a.x_max_m, b.x_max_m) > max(a.x_min_m, b.x_min_m)
                        and min(a.y_max_m, b.y_max_m) > max(a.y_min_m, b.y_min_m)):
                    raise ScenarioError(
                        source, f"terrain.sectors[{j}]",
                        f"overlaps terrain.sectors[{i}] ({a.name or i}); "
                        "set terrain.sector_overlap to first or last to allow it")

    e = t.elevation
    _require(e.kind in ELEVATION_KINDS, source, "terrain.elevation.kind",
             f"must be one of {', '.join(ELEVATION_KINDS)}, got {e.kind!r}")
    if e.kind == "ramp":
        _in_range(e.grade_pct, -30, 30, source, "terrain.elevation.grade_pct")
    if e.kind == "procedural":
        _in_range(e.grade_cap_pct, 0, 30, source, "terrain.elevation.grade_cap_pct")
        _require(e.wavelength_m > 0, source, "terrain.elevation.wavelength_m",
                 f"must be > 0, got {_fmt(e.wavelength_m)}")
        _require(e.n_modes >= 1, source, "terrain.elevation.n_modes",
                 f"must be >= 1, got {e.n_modes}")
    if e.kind == "image":
        _require(e.resolution_m > 0, source, "terrain.elevation.resolution_m",
                 f"must be > 0, got {_fmt(e.resolution_m)}")
        _require(e.max_z_m >= e.min_z_m, source, "terrain.elevation.max_z_m",
                 f"must be >= min_z_m ({_fmt(e.min_z_m)}), got {_fmt(e.max_z_m)}")
        _require(bool(e.image_path), source, "terrain.elevation.image_path",
                 "required when kind is image")
        path = resolve_path(sc, e.image_path)
        from drake_gh.terrain.elevation import ElevationImageError, ImageElevation

        try:
            ImageElevation(path, e.resolution_m, e.corner_min_x_m, e.corner_min_y_m,
                           e.min_z_m, e.max_z_m)
        except ElevationImageError as err:
            raise ScenarioError(source, "terrain.elevation.image_path", str(err)) from None

    g = t.greenhouse
    _require(g.n_aisles >= 1, source, "terrain.greenhouse.n_aisles", f"must be >= 1, got {g.n_aisles}")
    _require(g.aisle_pitch_m > 0, source, "terrain.greenhouse.aisle_pitch_m",
             f"must be > 0, got {_fmt(g.aisle_pitch_m)}")
    _require(g.plant_jitter_m >= 0, source, "terrain.greenhouse.plant_jitter_m",
             f"must be >= 0, got {_fmt(g.plant_jitter_m)}")

    imu = sc.imu
    _require(imu.period_s >= sc.physics_period_s, source, "imu.period_s",
             f"must be >= physics_period_s ({_fmt(sc.physics_period_s)}), got {_fmt(imu.period_s)}")
    for name in ("pitch_noise_std_rad", "roll_noise_std_rad"):
        _require(getattr(imu, name) >= 0, source, f"imu.{name}",
                 f"must be >= 0, got {_fmt(getattr(imu, name))}")

    est = sc.estimator
    _require(est.period_s >= sc.physics_period_s, source, "estimator.period_s",
             f"must be >= physics_period_s ({_fmt(sc.physics_period_s)}), got {_fmt(est.period_s)}")
    _require(est.speed_source in SPEED_SOURCES, source, "estimator.speed_source",
             f"must be one of {', '.join(SPEED_SOURCES)}, got {est.speed_source!r}")
    _require(est.min_speed_mps >= 0, source, "estimator.min_speed_mps",
             f"must be >= 0, got {_fmt(est.min_speed_mps)}")

    c = sc.command
    _require(c.mode in COMMAND_MODES, source, "command.mode",
             f"must be one of {', '.join(COMMAND_MODES)}, got {c.mode!r}")
    if c.mode == "torque_profile":
        _require(len(c.torque_profile) > 0, source, "command.torque_profile",
                 "needs at least one breakpoint")
        last = -math.inf
        for i, bp in enumerate(c.torque_profile):
            _require(bp.t_s > last, source, f"command.torque_profile[{i}].t_s",
                     f"breakpoint times must increase, got {_fmt(bp.t_s)} after {_fmt(last)}")
            last = bp.t_s
    pr = c.profile
    _require(pr.kind in PROFILE_KINDS, source, "command.profile.kind",
             f"must be one of {', '.join(PROFILE_KINDS)}, got {pr.kind!r}")
    if pr.kind == "piecewise":
        _require(len(pr.breakpoints) > 0, source, "command.profile.breakpoints",
                 "needs at least one breakpoint")
        last = -math.inf
        for i, bp in enumerate(pr.breakpoints):
            _require(bp.t_s > last, source, f"command.profile.breakpoints[{i}].t_s",
                     f"breakpoint times must increase, got {_fmt(bp.t_s)} after {_fmt(last)}")
            last = bp.t_s
    pa = c.path
    _require(pa.kind in PATH_KINDS, source, "command.path.kind",
             f"must be one of {', '.join(PATH_KINDS)}, got {pa.kind!r}")
    _require(pa.length_m > 0, source, "command.path.length_m", f"must be > 0, got {_fmt(pa.length_m)}")
    _require(pa.n_aisles >= 1, source, "command.path.n_aisles", f"must be >= 1, got {pa.n_aisles}")
    _require(pa.turn_radius_m > 0, source, "command.path.turn_radius_m",
             f"must be > 0, got {_fmt(pa.turn_radius_m)}")
    _require(pa.turn_speed_mps >= 0, source, "command.path.turn_speed_mps",
             f"must be >= 0, got {_fmt(pa.turn_speed_mps)}")
    if c.mode == "mpc" and pa.kind == "serpentine":
        gh = sc.terrain.greenhouse
        _require(gh.enabled, source, "command.path.kind",
                 "a serpentine path runs through the greenhouse aisles: "
                 "terrain.greenhouse.enabled must be true")
        _require(pa.turn_radius_m <= 0.5 * gh.aisle_pitch_m, source, "command.path.turn_radius_m",
                 f"must be <= half the aisle pitch ({_fmt(0.5 * gh.aisle_pitch_m)}), "
                 f"got {_fmt(pa.turn_radius_m)}")
        from drake_gh.terrain.greenhouse import GreenhouseLayout

        # The path starts in the aisle nearest to the initial pose (closed_loop.make_path).
        layout = GreenhouseLayout.from_config(gh)
        first = layout.nearest_aisle(sc.initial_pose.x_m)
        _require(first + pa.n_aisles <= gh.n_aisles, source, "command.path.n_aisles",
                 f"{pa.n_aisles} aisles from aisle {first} (x = "
                 f"{_fmt(layout.aisle_centres_x()[first])}, nearest to the initial pose) run past "
                 f"the last of the greenhouse's {gh.n_aisles}")

    pi = sc.control.pi
    for name in ("kp", "ki", "k_aw", "ref_filter_tau_s"):
        _require(getattr(pi, name) >= 0, source, f"control.pi.{name}",
                 f"must be >= 0, got {_fmt(getattr(pi, name))}")
    _require(pi.max_torque_nm > 0, source, "control.pi.max_torque_nm",
             f"must be > 0, got {_fmt(pi.max_torque_nm)}")
    _require(pi.error_unit in ERROR_UNITS, source, "control.pi.error_unit",
             f"must be one of {', '.join(ERROR_UNITS)}, got {pi.error_unit!r}")
    ff = sc.control.feedforward
    _require(ff.filter_tau_s >= 0, source, "control.feedforward.filter_tau_s",
             f"must be >= 0, got {_fmt(ff.filter_tau_s)}")
    if ff.enabled and ff.uniform_k_ff < 0:
        from drake_gh.control.feedforward import GainScheduleError, load_gain_schedule

        try:
            load_gain_schedule(resolve_path(sc, ff.gains_file))
        except GainScheduleError as err:
            raise ScenarioError(source, "control.feedforward.gains_file", str(err)) from None
    m = sc.control.mpc
    _require(m.period_s >= sc.physics_period_s, source, "control.mpc.period_s",
             f"must be >= physics_period_s ({_fmt(sc.physics_period_s)}), got {_fmt(m.period_s)}")
    try:
        sc.control.mpc.check("control.mpc")
    except ConfigError as err:
        raise ScenarioError(source, err.key, err.message) from None
    lim = sc.control.limits
    _require(lim.mode in LIMIT_MODES, source, "control.limits.mode",
             f"must be one of {', '.join(LIMIT_MODES)}, got {lim.mode!r}")
    _in_range(lim.safety_factor, 0, 1, source, "control.limits.safety_factor", lo_open=True)
    for i, pk in enumerate(lim.peaks):
        _require(pk.f_long_max_n > 0, source, f"control.limits.peaks[{i}].f_long_max_n",
                 f"must be > 0, got {_fmt(pk.f_long_max_n)}")
    if lim.enabled and lim.mode == "offline" and lim.offline_log:
        _require(resolve_path(sc, lim.offline_log).is_file(), source, "control.limits.offline_log",
                 f"no such log file: {resolve_path(sc, lim.offline_log)}")


# --------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------


def resolve_path(sc: Scenario, path: str) -> Path:
    p = Path(path)
    return p if p.is_absolute() else Path(sc.source_dir) / p


def load_scenario(path, overrides: typing.Sequence[str] = ()) -> Scenario:
    """Loads, overrides and validates a scenario file.

    Raises ScenarioError (one line: file, key path, problem) for anything
    that would make the run meaningless.
    """
    source = str(path)
    p = Path(path)
    try:
        raw = load_yaml_file(p)
    except ConfigError as err:
        raise ScenarioError(source, err.key, err.message) from None
    return scenario_from_raw(raw, source, str(p.resolve().parent), overrides)


def scenario_from_raw(raw: dict, source: str, source_dir: str = ".",
                      overrides: typing.Sequence[str] = ()) -> Scenario:
    try:
        check_raw(raw, Scenario)
        for assignment in overrides:
            apply_override(raw, assignment, Scenario)
        check_raw(raw, Scenario)
    except ConfigError as err:
        raise ScenarioError(source, err.key, err.message) from None
    try:
        sc = yaml_load_typed(schema=Scenario, data=yaml_dump(raw) if raw else "{}")
    except Exception as err:  # should not happen after _check_raw
        raise ScenarioError(source, "", f"cannot load: {str(err).splitlines()[0]}") from None
    sc.source_dir = source_dir
    validate(sc, source)
    return sc


def dump_scenario(sc: Scenario) -> str:
    """The fully resolved scenario as YAML (loads back to the same run)."""
    text = yaml_dump_typed(sc)
    return text
