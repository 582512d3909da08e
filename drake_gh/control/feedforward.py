"""GainScheduledFeedforward: u_ff = K_ff(s, p) tau_slope (SPEC section 5),
and the config of the feedforward whatever its source.

K_ff comes from a gain-schedule YAML file (``package://drake_gh/gains/paper.yaml``,
shipped with the package, is the seed's Table 3),
linear in the payload p between the file's breakpoints and clamped outside
them.  The soil s is the sector the estimator saw under the robot.  An
optional first-order filter (time constant ``filter_tau_s``) smooths u_ff.

``source: load_observer`` feeds forward the load observer's estimate instead
(``control/load_observer.py``): u_ff = K tau_load, K = ``uniform_k_ff`` when
it is >= 0, else 1, on every soil and payload (the observer sees the real
load, so there is nothing to schedule).
"""

import dataclasses
import math
from pathlib import Path

import numpy as np

from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.framework import LeafSystem

from drake_gh.constants import MAX_PAYLOAD_KG
from drake_gh.resources import read_once
from drake_gh.schema import fmt, in_range, non_negative, one_of, require

SOURCES = ("slope_estimator", "load_observer")
OBSERVER_SPLITS = ("common_mode", "per_side")
# Above this the loop of the Table 2 PI, the observer and a slipping wheel at
# h = 1 ms loses stability (about 370 rad/s, control/load_observer.py).
MAX_OBSERVER_BANDWIDTH_RADPS = 200.0


@dataclasses.dataclass
class FeedforwardConfig:
    """u_ff added to the PI output: K_ff(s, p) tau_slope (``slope_estimator``,
    the paper's) or K tau_load (``load_observer``)."""

    enabled: bool = False
    # slope_estimator: the IMU's slope torque, gain-scheduled (the paper);
    # load_observer: the observer's whole load torque from tau and w.
    source: str = "slope_estimator"
    # Gain-schedule file (relative to the scenario file; package://drake_gh/... is shipped data).
    gains_file: str = "package://drake_gh/gains/paper.yaml"
    # >= 0: this K_ff on every soil instead of the file (1 = the ideal static
    # feedforward of a torque disturbance at the plant input).
    uniform_k_ff: float = -1.0
    # First-order filter of u_ff (slope_estimator only: the observer's
    # bandwidth is its filter).
    filter_tau_s: float = 0.0
    # load_observer: the observer's bandwidth w_o (both eigenvalues at
    # exp(-w_o h); 95 % of a load step in 4.74 / w_o), in (0, 200] rad/s.
    observer_bandwidth_radps: float = 50.0
    # load_observer: which part of the estimate is fed forward: common_mode,
    # the mean of both sides' loads to both (the yaw mode is left to the PI:
    # the tyres' lateral friction holds it like a blocked wheel, which a fed-
    # back load estimate integrates, control/load_observer.py); per_side,
    # each side its own.
    observer_feedforward: str = "common_mode"
    # load_observer: the payload of its nominal model J_n = Iyy + m_pw R^2
    # (the real payload is never read).
    observer_nominal_payload_kg: float = 0.0

    @property
    def uses_gains_file(self) -> bool:
        return self.enabled and self.source == "slope_estimator" and self.uniform_k_ff < 0

    @property
    def uses_load_observer(self) -> bool:
        return self.enabled and self.source == "load_observer"

    @property
    def observer_gain(self) -> float:
        """K of u_ff = K tau_load."""
        return self.uniform_k_ff if self.uniform_k_ff >= 0 else 1.0

    def observer_matrix(self) -> np.ndarray:
        """(2 x 2): u_ff = this times tau_load (L, R)."""
        split = np.full((2, 2), 0.5) if self.observer_feedforward == "common_mode" else np.eye(2)
        return self.observer_gain * split

    def check(self, path: str = "control.feedforward") -> None:
        non_negative(self, ("filter_tau_s",), path)
        one_of(self.source, SOURCES, f"{path}.source")
        in_range(self.observer_bandwidth_radps, 0, MAX_OBSERVER_BANDWIDTH_RADPS,
                 f"{path}.observer_bandwidth_radps", lo_open=True)
        one_of(self.observer_feedforward, OBSERVER_SPLITS, f"{path}.observer_feedforward")
        in_range(self.observer_nominal_payload_kg, 0, MAX_PAYLOAD_KG,
                 f"{path}.observer_nominal_payload_kg")
        if self.source == "load_observer":
            require(self.filter_tau_s == 0, f"{path}.filter_tau_s",
                    "must be 0 with source: load_observer (its bandwidth filters it), "
                    f"got {fmt(self.filter_tau_s)}")


@dataclasses.dataclass
class SoilGains:
    soil: int = 0
    name: str = ""
    k_ff: list[float] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class GainSchedule:
    name: str = ""
    source: str = ""
    payload_breakpoints_kg: list[float] = dataclasses.field(default_factory=list)
    soils: list[SoilGains] = dataclasses.field(default_factory=list)
    default_k_ff: float = 0.0

    def gain(self, soil: int, payload_kg: float) -> float:
        for g in self.soils:
            if g.soil == soil:
                return float(np.interp(payload_kg, self.payload_breakpoints_kg, g.k_ff))
        return self.default_k_ff

    def table(self, payload_kg: float) -> dict:
        """soil -> K_ff at this payload (what a run uses)."""
        return {g.soil: self.gain(g.soil, payload_kg) for g in self.soils}


class GainScheduleError(ValueError):
    pass


@read_once
def load_gain_schedule(path) -> GainSchedule:
    """Reads and checks a gain-schedule file; errors name the file and key."""
    p = Path(path)
    if not p.is_file():
        raise GainScheduleError(f"{p}: no such gain-schedule file")
    try:
        gs = yaml_load_typed(schema=GainSchedule, filename=str(p))
    except Exception as err:  # unknown keys, wrong types
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise GainScheduleError(f"{p}: {first}") from None
    bp = gs.payload_breakpoints_kg
    if not bp or any(b2 <= b1 for b1, b2 in zip(bp, bp[1:])):
        raise GainScheduleError(f"{p}: payload_breakpoints_kg: must be a non-empty increasing list")
    for i, g in enumerate(gs.soils):
        if len(g.k_ff) != len(bp):
            raise GainScheduleError(
                f"{p}: soils[{i}].k_ff: needs {len(bp)} values (one per payload breakpoint), "
                f"got {len(g.k_ff)}")
        if not all(math.isfinite(k) for k in g.k_ff):
            raise GainScheduleError(f"{p}: soils[{i}].k_ff: must be finite")
    return gs


class GainScheduledFeedforward(LeafSystem):
    """Inputs ``tau_slope`` (2) and ``soil`` (1); output ``u_ff`` (2) [N m].

    Without the filter the output is recomputed only when its inputs change
    (the estimator's samples); with it, u_ff is a state updated at
    ``period_s``."""

    def __init__(self, gains_by_soil: dict, default_k_ff: float = 0.0,
                 filter_tau_s: float = 0.0, period_s: float = 0.005):
        super().__init__()
        self._k = dict(gains_by_soil)
        self._k_default = default_k_ff
        self._tau_slope = self.DeclareVectorInputPort("tau_slope", 2)
        self._soil = self.DeclareVectorInputPort("soil", 1)
        if filter_tau_s > 0.0:
            self._a = math.exp(-period_s / filter_tau_s)
            u = self.DeclareDiscreteState(2)
            self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._filter)
            self.DeclareForcedDiscreteUpdateEvent(self._filter)
            self.DeclareStateOutputPort("u_ff", u)
        else:
            tickets = {self.input_port_ticket(p.get_index()) for p in (self._tau_slope, self._soil)}
            self.DeclareVectorOutputPort("u_ff", 2, self._calc, prerequisites_of_calc=tickets)

    def gain(self, soil: int) -> float:
        return self._k.get(soil, self._k_default)

    def _target(self, context):
        k = self.gain(int(round(self._soil.Eval(context)[0])))
        t = self._tau_slope.Eval(context)
        return [k * t[0], k * t[1]]

    def _calc(self, context, output):
        output.SetFromVector(self._target(context))

    def _filter(self, context, discrete_state):
        u = context.get_discrete_state_vector().value()
        target = self._target(context)
        a = self._a
        discrete_state.set_value([a * u[0] + (1 - a) * target[0], a * u[1] + (1 - a) * target[1]])


def feedforward_gains(config: FeedforwardConfig, soil_ids, payload_kg: float,
                      gains_path=None) -> tuple[dict, float]:
    """(soil -> K_ff, K_ff elsewhere) a run uses: ``uniform_k_ff`` on every soil,
    or the gain schedule of ``gains_path`` at the payload."""
    if config.uniform_k_ff >= 0:
        return {s: config.uniform_k_ff for s in soil_ids}, config.uniform_k_ff
    gs = load_gain_schedule(gains_path)
    return gs.table(payload_kg), gs.default_k_ff
